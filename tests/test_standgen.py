"""Generated stands: sampling statistics against the distributions' own moments, seeds,
the strip road, Naslund heights and Laasasenaho volumes against the same author's taper
curve."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.stats import weibull_min

from cosim.sensing.stand import load_stand, save_stand_csv
from cosim.sensing.standgen import StandSpec, generate_stand, naslund_height
from cosim.sensing.volume import stem_volume

SPEC = StandSpec(length=100.0, width=100.0, density=800.0, dbh_mean=0.20, dbh_shape=3.5,
                 dbh_min=0.07, height_sd=1.0, min_spacing=1.0, road_width=4.0, seed=3)


def test_density_and_mean_diameter_within_sampling_tolerance() -> None:
    stand = generate_stand(SPEC)
    lam = SPEC.density * SPEC.forest_area / 1e4  # Poisson mean of the stem count
    n = len(stand)
    assert abs(n - lam) < 4.0 * math.sqrt(lam), (n, lam)
    # mean dbh of the Weibull truncated below dbh_min, by quadrature of its density
    c, scale = SPEC.dbh_shape, SPEC.dbh_mean / math.gamma(1 + 1 / SPEC.dbh_shape)
    dist = weibull_min(c, scale=scale)
    tail = dist.sf(SPEC.dbh_min)
    mean = quad(lambda x: x * dist.pdf(x), SPEC.dbh_min, np.inf)[0] / tail
    var = quad(lambda x: (x - mean) ** 2 * dist.pdf(x), SPEC.dbh_min, np.inf)[0] / tail
    dbh = np.array([t.dbh for t in stand.trees])
    assert abs(dbh.mean() - mean) < 4.0 * math.sqrt(var / n), (dbh.mean(), mean)
    assert dbh.min() >= SPEC.dbh_min
    # heights scatter about Naslund's curve by height_sd
    res = np.array([t.height for t in stand.trees]) - naslund_height(dbh, "pine")
    assert abs(res.mean()) < 4.0 * SPEC.height_sd / math.sqrt(n)
    assert abs(res.std() - SPEC.height_sd) < 0.1


def test_same_seed_same_stand_and_the_road_is_clear(tmp_path) -> None:
    small = StandSpec(seed=7)
    a, b = generate_stand(small), generate_stand(small)
    assert a.trees == b.trees
    assert generate_stand(StandSpec(seed=8)).trees != a.trees
    xy = np.array([[t.x, t.y] for t in a.trees])
    assert np.all(np.abs(xy[:, 1]) >= small.road_width / 2)  # nothing on the strip road
    assert np.all(np.abs(xy[:, 1]) <= small.width / 2)
    d = np.hypot(*(xy[:, None, :] - xy[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(len(xy), 1)].min() >= small.min_spacing
    back = load_stand(save_stand_csv(a, tmp_path / "stand.csv"))  # the CSV round trip
    assert [(t.name, t.x, t.dbh, t.height, t.marked) for t in back.trees] == \
        [(t.name, t.x, t.dbh, t.height, t.marked) for t in a.trees]


def test_laasasenaho_volume_agrees_with_his_taper_curve() -> None:
    """The two-variable volume function against the integral of Laasasenaho's (1982)
    polynomial taper curve for pine (d(h) / d_20% in x = 1 - h / H, coefficients of his
    taper model), an independent model from the same data: within 5 %."""
    coef = (2.1288, -0.63157, -1.6082, 2.4886, -2.4147, 2.3619, -1.7539, 1.0817)
    powers = (1, 2, 3, 5, 8, 13, 21, 34)

    def rel(x: float) -> float:
        return sum(c * x**p for c, p in zip(coef, powers, strict=True))

    for dbh, height in ((0.15, 14.0), (0.20, 18.0), (0.30, 22.0)):
        d20 = dbh / rel(1 - 1.3 / height)
        v = quad(lambda h, d20=d20, height=height: math.pi / 4 * (d20 * rel(1 - h / height))
                 ** 2, 0.0, height)[0]
        assert abs(stem_volume(dbh, height, "pine") / v - 1) < 0.05, (dbh, height)
    # species without a function: the form-factor rule
    assert stem_volume(0.2, 18.0, "aspen") == 0.45 * math.pi * 0.1**2 * 18.0
