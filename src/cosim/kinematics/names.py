"""Names and units of the boom's joints and cylinders, in vector order."""

JOINT_NAMES = ("pitch", "slew", "main", "jib", "extension")
JOINT_SYMBOLS = ("theta1", "theta2", "theta3", "theta4", "d5")
JOINT_UNITS = ("rad", "rad", "rad", "rad", "m")
CYLINDER_NAMES = ("L_AB", "theta2", "L_CM", "L_DE", "d5")
CYLINDER_UNITS = ("m", "rad", "m", "m", "m")
