"""cosim.control"""
