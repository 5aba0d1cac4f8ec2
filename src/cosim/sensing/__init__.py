"""cosim.sensing"""
