"""cosim.hydraulics"""
