"""cosim.mechanics"""
