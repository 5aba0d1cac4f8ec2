"""cosim.studies"""
