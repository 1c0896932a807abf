"""Local distance fields: how far any place near a candidate seat is from the nearest surface.

The body fit tests hundreds of poses per seat. Each pose is a few dozen capsules, and a
capsule of radius r around the segment a-b collides with the scene exactly where some
point of the segment is closer than r to a surface. With the distance to the nearest
occupied voxel precomputed on a small dense grid around the seat (scipy's exact
Euclidean distance transform), a pose costs one lookup per sample of its segments,
whatever the number of scene points.

Only the neighbourhood of a candidate seat is gridded (about 2 x 2 x 1.5 m at 3 cm:
a quarter of a million voxels), never the whole view or room.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import ndimage

from .._array import norm3
from ..errors import ParameterError

__all__ = ["DistanceField", "distance_field"]


@dataclass(frozen=True, eq=False)
class DistanceField:
    """Distances to the nearest occupied voxel on a dense axis-aligned grid.

    Attributes
    ----------
    origin_m : (3,) float64
        Corner of voxel (0, 0, 0), in the frame of the points it was built from.
    voxel_m : float
    occupied : (X, Y, Z) bool
    nearest_xyz_m : tuple of three (X * Y * Z,) float64
        For each voxel (in C order), the x, y and z of the mean of the points in the
        nearest occupied voxel (by voxel centres; NaN everywhere when nothing is
        occupied), rounded to float32. Distances are measured to it, so they are exact to
        the points' spread within a voxel, not to the voxel size. Kept as columns because
        every lookup reads them a column at a time.
    """

    origin_m: np.ndarray
    voxel_m: float
    occupied: np.ndarray
    nearest_xyz_m: tuple

    @cached_property
    def nearest_m(self):
        """(X, Y, Z, 3) float32: :attr:`nearest_xyz_m` as one array."""
        return np.stack(self.nearest_xyz_m, axis=-1).astype(np.float32).reshape(
            self.shape + (3,))

    @property
    def shape(self):
        return self.occupied.shape

    def cells(self, points):
        """(N, 3) int64 voxel indices of points, and (N,) bool: inside the grid."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        idx = np.floor((p - self.origin_m) / self.voxel_m).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=1)
        return idx, inside

    def distance(self, points, outside=np.inf):
        """(N,) float64 distance of points to the nearest occupied voxel (``outside``
        for points off the grid)."""
        return self._lookup(points, outside, ())[0]

    def nearest(self, points, outside=np.inf):
        """Distances (N,) and the nearest surface points (N, 3) (NaN off the grid or where
        nothing is occupied)."""
        d, *q = self._lookup(points, outside, (0, 1, 2))
        return d, np.stack(q, axis=1)

    def nearest_z(self, points, outside=np.inf):
        """Distances (N,) and the heights (N,) of the nearest surface points (NaN off the
        grid or where nothing is occupied): :meth:`nearest` without the other columns."""
        return self._lookup(points, outside, (2,))

    def _lookup(self, points, outside, keep):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        nx, ny, nz = self.shape
        # one column at a time, and take rather than fancy indexing: the same numbers,
        # without the slow passes over (N, 3) rows (this runs for every pose tried)
        inv = 1.0 / self.voxel_m
        cols = [np.ascontiguousarray(p[:, k]) for k in range(3)]
        with np.errstate(invalid="ignore"):                  # NaN points: off the grid
            ix, iy, iz = (np.floor((cols[k] - self.origin_m[k]) * inv).astype(np.int64)
                          for k in range(3))
        # a negative index is a huge unsigned one: one test per axis
        inside = (ix.view(np.uint64) < nx) & (iy.view(np.uint64) < ny) \
            & (iz.view(np.uint64) < nz)
        flat = np.where(inside, (ix * ny + iy) * nz + iz, 0)
        q = [c.take(flat) for c in self.nearest_xyz_m]
        d = norm3(*(q[k] - cols[k] for k in range(3)))
        d = np.where(inside, d, outside)
        out = [np.where(np.isnan(d), np.inf, d)]
        outside_rows = ~inside
        for k in keep:
            q[k][outside_rows] = np.nan
            out.append(q[k])
        return tuple(out)

    def centres(self, cells):
        """(N, 3) float64 centres of voxel indices."""
        return self.origin_m + (np.asarray(cells, dtype=np.float64) + 0.5) * self.voxel_m


def distance_field(points, lo_m, hi_m, *, voxel_m=0.03, min_count=2):
    """Occupancy and its distance transform on a grid spanning ``lo_m`` .. ``hi_m``.

    Parameters
    ----------
    points : (N, 3) float64
        Surface points (NaN rows are ignored), any frame; the grid is axis-aligned in it.
    lo_m, hi_m : (3,) float
        Corners of the box to grid.
    voxel_m : float
    min_count : int
        A voxel is occupied when it holds at least this many points: a stray point
        (a depth sensor's "flying pixel" between a seat's edge and the floor behind it)
        does not block a leg.

    Returns
    -------
    DistanceField

    Examples
    --------
    >>> import numpy as np
    >>> wall = np.array([[0.5, y, z] for y in np.linspace(0, 1, 40) for z in np.linspace(0, 1, 40)])
    >>> f = distance_field(wall, [0, 0, 0], [1, 1, 1], voxel_m=0.05)
    >>> round(float(f.distance([[0.1, 0.5, 0.5]])[0]), 2)
    0.4
    """
    if not voxel_m > 0:
        raise ParameterError(f"voxel_m must be positive, got {voxel_m}")
    lo = np.asarray(lo_m, dtype=np.float64)
    hi = np.asarray(hi_m, dtype=np.float64)
    shape = np.maximum(np.ceil((hi - lo) / voxel_m).astype(np.int64), 1)
    if int(np.prod(shape)) > 20_000_000:
        raise ParameterError(f"a {shape.tolist()} voxel grid is too large; use a coarser voxel "
                             "or a smaller region")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    # a column at a time: reductions across an (N, 3) array's rows are slow
    ok = np.ones(len(p), dtype=bool)
    cols = []
    with np.errstate(invalid="ignore"):
        for k in range(3):
            c = np.floor((p[:, k] - lo[k]) / voxel_m)
            ok &= (c >= 0) & (c < shape[k])
            cols.append(c)
    ix, iy, iz = (c[ok].astype(np.int64) for c in cols)
    flat = (ix * shape[1] + iy) * shape[2] + iz
    n_vox = int(np.prod(shape))
    counts = np.bincount(flat, minlength=n_vox)
    occupied = (counts >= max(1, int(min_count))).reshape(tuple(shape))
    if occupied.any():
        idx = ndimage.distance_transform_edt(~occupied, return_distances=False,
                                             return_indices=True)
        # the owner's flat index by the grid's own arithmetic (int64: a grid holds at
        # most 20 million voxels, but the products are formed before the check would)
        owner = (idx[0].astype(np.int64) * shape[1] + idx[1]) * shape[2] + idx[2]
        owner = owner.reshape(-1)
        denom = np.maximum(counts, 1)
        # each voxel's mean point, rounded to float32 before it is spread to the voxels
        # it owns: the same numbers as rounding after, at a third of the bytes moved
        nearest = tuple(
            (np.bincount(flat, weights=p[ok, k], minlength=n_vox) / denom)
            .astype(np.float32).astype(np.float64).take(owner) for k in range(3))
    else:
        nearest = tuple(np.full(n_vox, np.nan) for _ in range(3))
    occupied.setflags(write=False)
    for c in nearest:
        c.setflags(write=False)
    return DistanceField(lo, float(voxel_m), occupied, nearest)
