"""Small array helpers the hot loops share (numpy only, no frames or units)."""

from __future__ import annotations

import numpy as np

__all__ = ["row_norms"]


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
    c *= c
    return np.sqrt((c[0] + c[1]) + c[2])
