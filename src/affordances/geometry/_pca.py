"""PCA boxes: the oriented bounding box the paper derives from an eigen-decomposition.

This is deliberately not Open3D's ``get_oriented_bounding_box`` (a minimum-volume
box): the paper's box axes are the eigenvectors of the points' covariance, and the
plane normal is the eigenvector of the smallest eigenvalue.

One refinement, on by default: for a square or round plane the two largest
eigenvalues are (nearly) equal, so the in-plane eigenvectors are arbitrary and may
run along the diagonal, which makes a 0.40 m square seat measure 0.57 m. The
in-plane axes are therefore turned to the minimum-area rectangle of the points
(``in_plane="min-area"``), which for an elongated plane is the eigenvector box
anyway. ``in_plane="eigen"`` gives the paper's box unchanged.

The box is measured from the ``trim`` and ``1 - trim`` quantiles along each axis
(default 1 %, the range stretched by ``1 / (1 - 2 trim)`` so that an evenly sampled
surface keeps its size), not from the minimum and maximum: depth sensors scatter a
few mixed pixels beyond every edge, and one stray point would otherwise widen a seat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from .._array import quantiles
from ..cloud import check_points
from ..errors import InputError

__all__ = ["PcaBox", "pca_box"]


@dataclass(frozen=True)
class PcaBox:
    """An eigenvector-aligned box around a set of points.

    Attributes
    ----------
    centroid : (3,) float64
        Mean of the points.
    eigenvalues : (3,) float64
        Covariance eigenvalues, descending (m^2).
    axes : (3, 3) float64
        Columns are unit box axes: the two in-plane axes (larger extent first) and
        the normal, the eigenvector of the smallest eigenvalue; right-handed.
    center : (3,) float64
        Centre of the box (not the centroid: the box is the min/max extent).
    extents_m : (3,) float64
        Box size along each axis.
    """

    centroid: np.ndarray
    eigenvalues: np.ndarray
    axes: np.ndarray
    center: np.ndarray
    extents_m: np.ndarray

    @property
    def normal(self):
        """(3,) eigenvector of the smallest eigenvalue (sign as computed)."""
        return self.axes[:, 2]

    def corners(self):
        """(8, 3) box corners in the points' frame."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)],
                         dtype=np.float64)
        return self.center + (signs * (self.extents_m / 2)) @ self.axes.T


def _hull_candidates(uv):
    """The points that may be convex-hull vertices (Akl-Toussaint heuristic).

    The extreme points along x, y, x + y and x - y span a convex polygon; a point
    strictly inside it is no hull vertex, so dropping it leaves the hull unchanged
    (and Qhull has far fewer points to look at: a plane of 20 000 points keeps a few
    hundred).
    """
    if len(uv) < 64:
        return uv
    u, v = uv[:, 0], uv[:, 1]
    s, d = u + v, u - v
    picks = [np.argmin(u), np.argmin(s), np.argmin(v), np.argmax(d), np.argmax(u),
             np.argmax(s), np.argmax(v), np.argmin(d)]
    # counter-clockwise, possibly with repeats; eight corners are plain Python's work
    corners = [tuple(c) for c in uv[picks].tolist()]
    poly = [corners[0]] + [c for prev, c in zip(corners[:-1], corners[1:], strict=True)
                           if c != prev]
    if len(poly) > 1 and poly[-1] == poly[0]:
        poly = poly[:-1]
    if len(poly) < 3:
        return uv
    # all edges at once: (E, N) cross products of edge and point, not a loop of E passes
    a = np.array(poly)
    b = np.concatenate((a[1:], a[:1]))
    cross = (b[:, 0:1] - a[:, 0:1]) * (v[None, :] - a[:, 1:2]) - \
        (b[:, 1:2] - a[:, 1:2]) * (u[None, :] - a[:, 0:1])
    scale = np.abs(uv).max()
    inside = np.all(cross > 1e-9 * scale * scale, axis=0)  # strictly inside, with a margin
    return uv[~inside]


def _min_area_angle(uv):
    """Rotation angle of the minimum-area rectangle around 2-D points (rotating calipers)."""
    try:
        cand = _hull_candidates(uv)
        hull = cand[ConvexHull(cand).vertices]
    except (QhullError, ValueError):
        return 0.0
    edges = np.concatenate((hull[1:], hull[:1])) - hull
    angles = np.unique(np.mod(np.arctan2(edges[:, 1], edges[:, 0]), np.pi / 2))
    c, s = np.cos(angles), np.sin(angles)
    x = hull[None, :, 0] * c[:, None] + hull[None, :, 1] * s[:, None]
    y = -hull[None, :, 0] * s[:, None] + hull[None, :, 1] * c[:, None]
    area = (x.max(axis=1) - x.min(axis=1)) * (y.max(axis=1) - y.min(axis=1))
    return float(angles[np.argmin(area)])


def pca_box(points, *, check=True, in_plane="min-area", trim=0.01):
    """Eigen-decomposition and eigenvector-aligned bounding box of ``points``.

    Parameters
    ----------
    points : (N, 3) array_like
        N >= 3 points, metres, any frame.
    check : bool
        Validate the input (internal callers in hot loops pass False).
    in_plane : {"min-area", "eigen"}
        How the two in-plane box axes are chosen (see the module docstring); the
        normal is always the smallest eigenvector.
    trim : float
        Fraction of the points left outside the box on each side of each axis
        (0 gives the min/max box).

    Returns
    -------
    PcaBox

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> pts = rng.uniform([-1, -0.25, 0], [1, 0.25, 0], size=(500, 3))
    >>> box = pca_box(pts)
    >>> np.round(box.extents_m, 1).tolist(), abs(round(float(box.normal[2]), 3))
    ([2.0, 0.5, 0.0], 1.0)
    """
    pts = check_points(points) if check else points
    if len(pts) < 3:
        raise InputError(f"a PCA box needs at least 3 points, got {len(pts)}")
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    cov = centred.T @ centred / len(pts)
    evals, evecs = np.linalg.eigh(cov)
    order = np.argsort(evals)[::-1]
    evals = np.clip(evals[order], 0.0, None)
    axes = evecs[:, order]
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    if in_plane == "min-area" and len(pts) >= 4:
        uv = centred @ np.ascontiguousarray(axes[:, :2])  # a strided operand skips BLAS
        a = _min_area_angle(uv)
        if a != 0.0:
            c, s = np.cos(a), np.sin(a)
            e0 = c * axes[:, 0] + s * axes[:, 1]
            e1 = -s * axes[:, 0] + c * axes[:, 1]
            axes = np.stack([e0, e1, axes[:, 2]], axis=1)
    elif in_plane not in ("min-area", "eigen"):
        raise InputError(f"in_plane must be 'min-area' or 'eigen', got {in_plane!r}")
    # reductions along the rows of a (3, N) copy: the same numbers, far faster than
    # along the columns of the (N, 3) product
    local = np.ascontiguousarray((centred @ axes).T)
    ext = local.max(axis=1) - local.min(axis=1)
    if ext[1] > ext[0]:  # keep the larger in-plane extent first
        axes = np.stack([axes[:, 1], -axes[:, 0], axes[:, 2]], axis=1)
        local = np.stack([local[1], -local[0], local[2]])
    if trim > 0 and len(pts) >= 20:
        lo, hi = quantiles(local, (trim, 1.0 - trim))
        # unbiased for evenly sampled surfaces: stretch the quantile range back
        mid, half = (lo + hi) / 2, (hi - lo) / (2 * (1.0 - 2 * trim))
        lo, hi = mid - half, mid + half
    else:
        lo, hi = local.min(axis=1), local.max(axis=1)
    center = centroid + axes @ ((lo + hi) / 2)
    return PcaBox(centroid, evals, axes, center, hi - lo)
