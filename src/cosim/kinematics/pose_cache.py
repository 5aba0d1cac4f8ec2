"""The single-pose caches of the boom's kinematics: a joint vector's cache key and a bounded
cache keeping the last few poses (the controller's measured and desired joints and the
poses of its rate limit)."""

from __future__ import annotations

import numpy as np

#: poses kept by the single-pose caches (the controller's measured and desired joints and
#: the poses of its rate limit)
_CACHE_SIZE = 8
_FLOAT = np.dtype(float)


def pose_key(q: object) -> bytes | None:
    """The cache key of a joint vector that may be in a single-pose cache: its bytes if it is
    a float64 array of shape (5,) (a pose in a cache was checked when it entered), else None."""
    if type(q) is np.ndarray and q.dtype is _FLOAT and q.shape == (5,):
        return q.tobytes()
    return None


def remember(cache: dict, key: bytes, value: object) -> None:
    """Keep ``value`` under ``key``, dropping the oldest entry beyond :data:`_CACHE_SIZE`."""
    if len(cache) >= _CACHE_SIZE:
        del cache[next(iter(cache))]
    cache[key] = value
