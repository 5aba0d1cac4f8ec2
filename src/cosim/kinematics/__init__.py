"""cosim.kinematics"""
