"""A coarse bucket index over a cloud's floor plane: the points in a box without a pass
over the whole cloud.

The body fit takes each candidate seat's neighbourhood from it: several seats of one
frame share the index, and a seat's box reads only the buckets it overlaps instead of
passing over every point (strided columns of an (N, 3) array) once per seat.
"""

from __future__ import annotations

import numpy as np

__all__ = ["PointIndex"]


class PointIndex:
    """Rows of a cloud bucketed on a coarse grid in the floor plane, so that the points in a
    box come out of a few slices instead of a pass over the whole cloud.

    Parameters
    ----------
    points_world : (N, 3) float64
    rows : (M,) int64, optional
        The rows to index (the finite ones); default: every finite row.
    cell_m : float
        Edge of the buckets.

    Examples
    --------
    >>> pts = np.array([[0.1, 0.1, 0.0], [2.0, 0.1, 0.0], [0.2, 0.3, 1.0], [np.nan] * 3])
    >>> PointIndex(pts).crop([0, 0, -1], [0.5, 0.5, 0.5]).tolist()
    [0]
    """

    def __init__(self, points_world, rows=None, cell_m=0.25):
        if rows is None:
            rows = np.flatnonzero(np.isfinite(points_world[:, 0]))
        rows = np.asarray(rows, dtype=np.int64)
        x, y = points_world[rows, 0], points_world[rows, 1]
        self.cell_m = float(cell_m)
        self.origin = np.array([x.min(), y.min()]) if len(rows) else np.zeros(2)
        i = ((x - self.origin[0]) * (1.0 / self.cell_m)).astype(np.int64)
        j = ((y - self.origin[1]) * (1.0 / self.cell_m)).astype(np.int64)
        self.shape = (int(i.max()) + 1, int(j.max()) + 1) if len(rows) else (1, 1)
        key = i * self.shape[1] + j
        if self.shape[0] * self.shape[1] <= np.iinfo(np.uint16).max:
            key = key.astype(np.uint16)      # a stable sort of 16-bit keys is a radix sort
        order = np.argsort(key, kind="stable")
        self.points = points_world
        self.rows = rows[order]
        self.starts = np.searchsorted(key[order], np.arange(self.shape[0] * self.shape[1] + 1))

    def crop(self, lo, hi):
        """Sorted rows of the points inside the box ``lo`` .. ``hi`` (inclusive)."""
        # the buckets' own arithmetic, so that a point on a bucket's edge is not lost
        a = np.floor((np.asarray(lo[:2]) - self.origin) * (1.0 / self.cell_m)).astype(np.int64)
        b = np.floor((np.asarray(hi[:2]) - self.origin) * (1.0 / self.cell_m)).astype(np.int64)
        a = np.maximum(a, 0)
        b = np.minimum(b, np.asarray(self.shape) - 1)
        if np.any(b < a):
            return np.zeros(0, dtype=np.int64)
        spans = [(self.starts[i * self.shape[1] + a[1]], self.starts[i * self.shape[1] + b[1] + 1])
                 for i in range(a[0], b[0] + 1)]
        rows = np.concatenate([self.rows[s:e] for s, e in spans])
        # the candidates' coordinates are gathered here, for the few buckets of the box,
        # rather than kept for the whole cloud in bucket order (a gather of every point)
        sub = self.points.take(rows, axis=0)
        inside = None
        for k in range(3):
            c = sub[:, k]
            ok = (c >= lo[k]) & (c <= hi[k])
            inside = ok if inside is None else inside & ok
        rows = rows[inside]
        if len(rows) * 16 < len(self.points):
            return np.sort(rows)
        # many rows: marking them in a mask over the cloud is cheaper than sorting them
        # (the same sorted rows: each row is in one bucket once)
        mask = np.zeros(len(self.points), dtype=bool)
        mask[rows] = True
        return np.flatnonzero(mask)
