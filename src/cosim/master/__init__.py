"""cosim.master"""
