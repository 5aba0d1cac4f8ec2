"""The boom model's layout, shared by its parts: the actuator order (arrays: pitch, slew,
main, jib, extension) and the cylinder force element of each linear actuator."""

ACTUATORS = ("pitch", "slew", "main", "jib", "ext")
#: cylinder force element of each linear actuator, by actuator index
LINEAR_CYLINDERS = {0: "L_AB", 2: "L_CM", 3: "L_DE", 4: "L_HI"}
