"""Compiled kernels: :func:`njit`, numba's compiler with the options every kernel of cosim
uses, and the 3 x 3 solve the kernels share (:func:`lu3`, :func:`lu3_solve`).

A kernel is a plain Python function on floats and float arrays that numba compiles to
machine code on its first call and caches on disk (beside its module, or in the user's
cache folder where that is not writable), so a later process loads it in milliseconds.
IEEE semantics are kept (no ``fastmath``: no reassociation, no fused multiply-add
contraction) and a division by zero gives inf or NaN as in NumPy, not an exception. The
kernels compute what the NumPy code they replace computed, in the same order where that
order is NumPy's own; they are not bit-equal to it where NumPy used BLAS or LAPACK
(``docs/performance.md`` states the tolerances and ``tests/test_kernels.py`` tests them).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from typing import TypeVar

import numba
import numpy as np
from numba.core import event

F = TypeVar("F", bound=Callable)


class _FirstCompile(event.Listener):
    """Says once, on a terminal, that the kernels are being compiled: the first run after an
    install or an upgrade compiles them (about half a minute of CPU for a fidelity's set),
    which would otherwise look like a run that hangs before it starts. A kernel loaded from
    the cache does not compile and says nothing."""

    said = False

    def on_start(self, event: event.Event) -> None:
        if not self.said and sys.stderr.isatty():
            _FirstCompile.said = True
            print("cosim: compiling its kernels for this machine, once after an install or "
                  "an upgrade (up to a minute)", file=sys.stderr, flush=True)

    def on_end(self, event: event.Event) -> None:
        pass


event.register("numba:compile", _FirstCompile())


def njit(fn: F) -> F:
    """``fn`` compiled by numba in nopython mode, cached on disk, with NumPy's error model."""
    return numba.njit(cache=True, nogil=True, error_model="numpy")(fn)


@njit
def lu3(g: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
    """LU factors (3, 3) of ``g`` (3, 3) with partial pivoting (LAPACK's getrf), the row
    swaps, and False where a pivot is zero or the factors are not finite (singular)."""
    lu, piv = np.empty((3, 3)), np.arange(3)
    for i in range(3):
        for j in range(3):
            lu[i, j] = g[i, j]
    for k in range(3):
        p = k
        for i in range(k + 1, 3):
            if abs(lu[i, k]) > abs(lu[p, k]):
                p = i
        if lu[p, k] == 0.0 or not math.isfinite(lu[p, k]):
            return lu, piv, False
        if p != k:
            for j in range(3):
                lu[k, j], lu[p, j] = lu[p, j], lu[k, j]
            piv[k], piv[p] = piv[p], piv[k]
        for i in range(k + 1, 3):
            lu[i, k] /= lu[k, k]
            for j in range(k + 1, 3):
                lu[i, j] -= lu[i, k] * lu[k, j]
    return lu, piv, True


@njit
def lu3_solve(lu: np.ndarray, piv: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x (3,) of ``g x = b`` from the factors of :func:`lu3`."""
    x = np.empty(3)
    for i in range(3):
        x[i] = b[piv[i]]
        for j in range(i):
            x[i] -= lu[i, j] * x[j]
    for i in range(2, -1, -1):
        for j in range(i + 1, 3):
            x[i] -= lu[i, j] * x[j]
        x[i] /= lu[i, i]
    return x


@njit
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:
    """The sum of ``a[lo:lo + n]`` (1-D float array) in NumPy's own order (its pairwise
    summation: eight running sums in blocks of up to 128, halves above), so that a kernel's
    sums and means equal NumPy's ``sum`` and ``mean`` of the same contiguous values bit for
    bit."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    if n <= 128:
        r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
        r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
        i = 8
        while i < n - n % 8:
            j = lo + i
            r0, r1, r2, r3 = r0 + a[j], r1 + a[j + 1], r2 + a[j + 2], r3 + a[j + 3]
            r4, r5, r6, r7 = r4 + a[j + 4], r5 + a[j + 5], r6 + a[j + 6], r7 + a[j + 7]
            i += 8
        res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            res += a[lo + i]
            i += 1
        return res
    half = n // 2
    half -= half % 8
    return pairwise_sum(a, lo, half) + pairwise_sum(a, lo + half, n - half)
