"""The boom's mechanism: its bodies, the body each linkage point is fixed to, the pins, the
cylinders' end points, and the D-H frame of each body and pin axis."""

BODIES = ("chassis", "pitch", "column", "main", "jib", "extension", "link_GJ", "link_JK")
#: every linkage point and the body it is fixed to in this mechanism
POINT_BODY = {
    "A": "chassis",  # pitch cylinder base
    "B": "pitch",  # pitch cylinder eye
    "C": "column",  # main cylinder base
    "M": "main",  # main cylinder eye
    "D": "main",  # jib cylinder base
    "E": "link_GJ",  # jib cylinder eye on the rocker
    "G": "main",  # rocker pivot
    "H": "jib",  # extension cylinder base
    "I": "extension",  # extension cylinder eye
    "J": "link_GJ",  # rocker-coupler pin
    "K": "jib",  # coupler-jib pin
    "O1": "chassis",  # pitch pivot
    "O2": "pitch",  # slew bearing centre
    "O3": "column",  # main pivot
    "O4": "main",  # jib pivot
}
#: revolute pins: point -> (body, body); the axis of every pin is :meth:`joint_axes_world`
PINS = {
    "O1": ("chassis", "pitch"),
    "O2": ("pitch", "column"),
    "O3": ("column", "main"),
    "O4": ("main", "jib"),
    "G": ("main", "link_GJ"),
    "J": ("link_GJ", "link_JK"),
    "K": ("link_JK", "jib"),
}
#: cylinder force elements: name -> (point on the barrel body, point on the rod body)
CYLINDER_POINTS = {"L_AB": ("A", "B"), "L_CM": ("C", "M"), "L_DE": ("D", "E"), "L_HI": ("H", "I")}
#: bodies whose points are given in D-H frame i (chassis points are given in {0})
DH_FRAME = {"pitch": 1, "column": 2, "main": 3, "jib": 4, "extension": 5}
PIN_AXIS_FRAME = {"O1": 0, "O2": 1, "O3": 2, "O4": 3, "G": 3, "J": 3, "K": 3}
