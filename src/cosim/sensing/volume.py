"""Stem volume of a standing tree from its breast-height diameter and height.

Scots pine, Norway spruce and birch: Laasasenaho's two-variable volume functions (total
stem volume over bark, stump to top), J. Laasasenaho (1982), *Taper curve and volume
functions for pine, spruce and birch*, Communicationes Instituti Forestalis Fenniae 108,
model (2) of its Table 21:

    v = b0 d^b1 b2^d h^b3 (h - 1.3)^b4       v in dm^3, d (dbh) in cm, h in m

(pine 20 cm / 17 m: 0.26 m^3, form factor 0.49 on the breast-height cylinder). Other
species: the cylinder of the breast-height diameter times a form factor 0.45, a common
value for conifers and aspen of harvesting size (Tree.volume's former rule).
"""

from __future__ import annotations

import math

#: b0, b1, b2, b3, b4 of Laasasenaho (1982) model (2), per species name
LAASASENAHO: dict[str, tuple[float, float, float, float, float]] = {
    "pine": (0.036089, 2.01395, 0.99676, 2.07025, -1.07209),
    "spruce": (0.022927, 1.91505, 0.99146, 2.82541, -1.53547),
    "birch": (0.011197, 2.10253, 0.98600, 3.98519, -2.65900),
}
#: form factor (volume over the breast-height cylinder) of species without a function
FORM_FACTOR = 0.45


def stem_volume(dbh: float, height: float, species: str = "") -> float:
    """Stem volume (m^3) of a tree of breast-height diameter ``dbh`` (m) and ``height`` (m):
    Laasasenaho (1982) for "pine", "spruce", "birch" (taller than breast height), else the
    form-factor rule."""
    coef = LAASASENAHO.get(species.lower())
    if coef is None or height <= 1.3:
        return FORM_FACTOR * math.pi * (0.5 * dbh) ** 2 * height
    b0, b1, b2, b3, b4 = coef
    d = 100.0 * dbh
    return 1e-3 * b0 * d**b1 * b2**d * height**b3 * (height - 1.3) ** b4
