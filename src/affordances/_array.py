"""Small array helpers the hot loops share (numpy only, no frames or units)."""

from __future__ import annotations

import numpy as np

__all__ = ["column_bounds", "finite_rows", "norm3", "quantiles", "row_norms"]


def column_bounds(x):
    """``(x.min(axis=0), x.max(axis=0))`` of an (N, K) array, the same values about ten
    times faster for K = 2 or 3: numpy reduces down the columns of a C-ordered (N, K)
    array K elements at a time, so a transposed copy is reduced along its rows instead
    (minima and maxima are exact, so the order does not matter; NaN propagates as in
    numpy).

    Examples
    --------
    >>> lo, hi = column_bounds(np.array([[0.0, 5.0], [2.0, -1.0], [1.0, 3.0]]))
    >>> lo.tolist(), hi.tolist()
    ([0.0, -1.0], [2.0, 5.0])
    """
    t = np.ascontiguousarray(np.asarray(x).T)
    return t.min(axis=1), t.max(axis=1)


def finite_rows(x):
    """``np.isfinite(x).all(axis=1)`` of an (N, 3) array, the same booleans in a tenth
    of the time: numpy reduces across the rows of an (N, 3) array three elements at a
    time, so the columns are tested and joined instead.

    Examples
    --------
    >>> finite_rows(np.array([[0.0, 1.0, 2.0], [0.0, np.nan, 2.0], [np.inf, 0.0, 0.0]])).tolist()
    [True, False, False]
    """
    f = np.isfinite(np.asarray(x).reshape(-1, 3)).view(np.uint8)
    return (f[:, 0] & f[:, 1] & f[:, 2]).view(bool)


def row_norms(x):
    """``np.linalg.norm(x, axis=1)`` of an (N, 3) array, to the bit, in half the time.

    numpy reduces the rows of an (N, 3) array three elements at a time; summing the
    squared columns left to right is the same sum in the same order.

    Examples
    --------
    >>> row_norms(np.array([[3.0, 4.0, 0.0], [np.nan, 0.0, 0.0]])).tolist()
    [5.0, nan]
    """
    c = np.ascontiguousarray(np.asarray(x, dtype=np.float64).T)
    return norm3(c[0], c[1], c[2])


def norm3(x, y, z):
    """Lengths of vectors given as three coordinate arrays: :func:`row_norms` of their
    columns, for callers that already hold the columns (no (N, 3) array to build).

    Examples
    --------
    >>> norm3(np.array([3.0]), np.array([4.0]), np.array([0.0])).tolist()
    [5.0]
    """
    return np.sqrt((x * x + y * y) + z * z)


def quantiles(values, qs):
    """``np.quantile(values, qs, axis=-1)`` (its linear method), to the bit, from one
    partition: np.quantile's own checks and copies cost more than the selection for
    the few thousand values of a plane or a strip of a seat.

    Parameters
    ----------
    values : (..., N) float64, N >= 1
    qs : sequence of float in [0, 1]

    Returns
    -------
    list of (...) float64, one per q

    Examples
    --------
    >>> [float(v) for v in quantiles(np.arange(11.0), (0.1, 0.5))]
    [1.0, 5.0]
    """
    values = np.asarray(values, dtype=np.float64)
    n = values.shape[-1]
    virtual = [(n - 1) * float(q) for q in qs]
    prev = [min(max(int(np.floor(vi)), 0), n - 1) for vi in virtual]
    nxt = [min(i + 1, n - 1) for i in prev]
    part = np.partition(values, sorted(set(prev + nxt)), axis=-1)
    out = []
    for vi, i, j in zip(virtual, prev, nxt, strict=True):
        gamma = vi - np.floor(vi)
        a, b = part[..., i][()], part[..., j][()]  # scalars for 1-D values
        diff = b - a
        out.append(b - diff * (1 - gamma) if gamma >= 0.5 else a + diff * gamma)
    return out
