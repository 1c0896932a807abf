"""Plane segmentation: the environment E of the paper, a set of planar segments.

Each :class:`Plane` carries its points (row indices into the input cloud), its PCA
box (eigen-decomposition, box from the eigenvectors, normal = eigenvector of the
smallest eigenvalue, as the paper defines it) and its fit residual.

:func:`segment_planes` works on any cloud: it voxelises, estimates normals, and grows
regions over the neighbour graph (two neighbours are joined when both are locally
flat, their normals agree and each lies on the other's tangent plane), which gives
*connected* planar segments directly, unlike a global RANSAC plane that may run
through a seat and a table top at the same height. Thresholds grow with the range
from the sensor, because depth noise does (Kinect: sigma_z ~ z^2).

Where ``up`` is known (the detector always knows it by then) horizontal surfaces get
a pass of their own: every voxel whose normal is within ``horizontal_angle_deg`` of
up joins its horizontal neighbours at about the same height, with no flatness test.
Seats are often padded, sagging or seen sparsely at a grazing angle, and their local
normals are too noisy for the strict test; their height is not.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from .._array import column_bounds, norm3, row_norms
from ..errors import InputError, ParameterError
from ._normals import knn_normals
from ._pca import pca_box

__all__ = ["Plane", "SegmentationParams", "segment_planes", "voxel_downsample", "voxel_levels",
           "make_plane"]


def require_positive(params, *names):
    """Raise ParameterError unless each named field of ``params`` is > 0."""
    for name in names:
        if not getattr(params, name) > 0:
            raise ParameterError(f"{name} must be positive, got {getattr(params, name)}")


@dataclass(frozen=True)
class SegmentationParams:
    """Tunable thresholds of the plane segmentation.

    Attributes
    ----------
    voxel_size_m : float
        Edge of the voxels the cloud is reduced to before normals are estimated,
        near the sensor.
    voxel_per_m2 : float
        Farther away the voxels grow with the square of the range, as depth noise
        and disparity quantisation do (Kinect v1: 3 cm steps at 3 m), in steps of
        powers of two of ``voxel_size_m``: edge ~ max(voxel_size_m, voxel_per_m2 r^2).
        Without this, the staircase of quantised depth on a far wall is segmented as
        a stack of thin planes facing the sensor.
    max_voxel_levels : int
        How many doublings of the voxel edge are allowed.
    k_neighbours : int
        Neighbourhood size for normals and the region graph.
    max_angle_deg : float
        Largest angle between the normals of two joined neighbours.
    max_variation : float
        Largest surface variation of a point that may grow a region (flatness), up to
        ``variation_range_m`` from the sensor.
    variation_range_m : float
        Farther away, depth noise (which grows with the square of the range) makes even
        a flat surface look rough at the scale of the voxels: the limit grows with the
        expected noise-to-voxel ratio ``(r^2 / voxel)^2``, to at most three times
        ``max_variation`` (the voxels grow too, and reset it).
    distance_m, distance_per_m2 : float
        Point-to-plane tolerance ``distance_m + distance_per_m2 * range^2``.
    neighbour_radius_voxels : float
        Neighbours farther than this many voxel edges do not count.
    min_area_m2 : float
        Smallest segment kept (summed voxel area).
    max_rms_m : float
        Largest RMS residual of an accepted plane at 1 m range (grows with range^2).
    horizontal_angle_deg : float
        With ``up`` known: voxels whose normal is this close to up form horizontal
        segments by height continuity (0 switches that pass off).
    max_slope : float
        Largest height step per horizontal metre between joined horizontal voxels.
    max_rms_horizontal_m : float
        Largest RMS residual of a horizontal segment at 1 m (soft, uneven seats).
    """

    voxel_size_m: float = 0.02
    voxel_per_m2: float = 0.006
    max_voxel_levels: int = 3
    k_neighbours: int = 16
    max_angle_deg: float = 12.0
    max_variation: float = 0.03
    variation_range_m: float = 1.5
    distance_m: float = 0.01
    distance_per_m2: float = 0.004
    neighbour_radius_voxels: float = 3.5
    min_area_m2: float = 0.01
    max_rms_m: float = 0.012
    horizontal_angle_deg: float = 25.0
    max_slope: float = 0.25
    max_rms_horizontal_m: float = 0.03

    def __post_init__(self):
        require_positive(self, "voxel_size_m", "distance_m", "max_rms_m", "max_variation",
                         "min_area_m2")
        if not 0 < self.max_angle_deg < 90:
            raise ParameterError(f"max_angle_deg must be in (0, 90), got {self.max_angle_deg}")
        if self.k_neighbours < 4:
            raise ParameterError(f"k_neighbours must be at least 4, got {self.k_neighbours}")

    def tolerance_m(self, range_m):
        return self.distance_m + self.distance_per_m2 * np.square(range_m)

    def variation_limit(self, range_m, voxel_m):
        """Per voxel, the largest surface variation that still counts as flat."""
        ratio = (np.square(range_m) / self.variation_range_m**2) * \
            np.square(self.voxel_size_m / np.asarray(voxel_m))
        return self.max_variation * np.clip(ratio, 1.0, 3.0)


@dataclass(frozen=True, eq=False)
class Plane:
    """A planar segment of a cloud.

    Attributes
    ----------
    index : (K,) int64
        Rows of the input cloud that belong to the plane.
    normal : (3,) float64
        Unit normal (eigenvector of the smallest eigenvalue), oriented: against
        gravity for (near-)horizontal planes where ``up`` was known, otherwise
        towards the sensor.
    rms_m : float
        Root mean square point-to-plane distance.
    centroid : (3,) float64
        Mean of the points.
    box : PcaBox
        The PCA box, in the frame the points were given in. Computed on first use
        from ``box_points`` (a convex hull and quantiles: most planes of a scene, the
        floor and the walls among them, are rejected before anyone asks for it).
    """

    index: np.ndarray
    normal: np.ndarray
    rms_m: float
    centroid: np.ndarray
    box_points: np.ndarray = field(default=None, repr=False)

    @cached_property
    def box(self):
        return pca_box(self.box_points, check=False)

    @property
    def n_points(self):
        return len(self.index)

    @property
    def extents_m(self):
        """(2,) in-plane box size, largest first."""
        return self.box.extents_m[:2]

    @property
    def area_m2(self):
        """Area of the in-plane box."""
        return float(self.box.extents_m[0] * self.box.extents_m[1])

    def tilt_deg(self, up):
        """Angle between the plane and the horizontal: 0 horizontal, 90 vertical."""
        c = abs(float(np.dot(self.normal, up)))
        return float(np.degrees(np.arccos(min(1.0, c))))


def make_plane(points, index, *, up=None, viewpoint=None, box_points=None):
    """Build a :class:`Plane` from its points (same frame as ``up`` and ``viewpoint``).

    ``box_points`` (default: all of ``points``) are the points its PCA box will be
    measured on, when it is first needed.
    """
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 3:
        raise InputError(f"a plane needs at least 3 points, got {len(pts)}")
    centroid = pts.mean(axis=0)
    centred = pts - centroid
    evals, evecs = np.linalg.eigh(centred.T @ centred / len(pts))
    normal = evecs[:, 0].copy()
    if up is not None and abs(np.dot(normal, up)) > np.cos(np.radians(45)):
        if np.dot(normal, up) < 0:
            normal = -normal
    elif viewpoint is not None and np.dot(normal, np.asarray(viewpoint) - centroid) < 0:
        normal = -normal
    rms = float(np.sqrt(max(float(evals[0]), 0.0)))
    return Plane(np.asarray(index, dtype=np.int64), normal, rms, centroid,
                 pts if box_points is None else np.asarray(box_points, dtype=np.float64))


def voxel_downsample(points, voxel_size_m, level=None):
    """Average the points of each occupied voxel.

    Parameters
    ----------
    points : (N, 3) float64
        Finite points.
    voxel_size_m : float
        Voxel edge (of level 0).
    level : (N,) int, optional
        Per point, how many times the edge is doubled for it (an adaptive grid:
        voxels of different levels never merge).

    Returns
    -------
    centroids : (M, 3) float64
        One point per occupied voxel.
    voxel_of_point : (N,) int64
        The voxel (row of ``centroids``) of each input point.

    Examples
    --------
    >>> pts = np.array([[0.001, 0, 0], [0.003, 0, 0], [0.05, 0, 0]])
    >>> c, v = voxel_downsample(pts, 0.02)
    >>> len(c), v.tolist()
    (2, [0, 0, 1])
    """
    if level is None:
        level = np.zeros(len(points), dtype=np.int64)
    size = voxel_size_m * np.exp2(level)[:, None]
    keys = np.floor(points / size).astype(np.int64)
    lo, hi = column_bounds(keys)
    keys -= lo
    span = hi - lo + 1
    flat = ((level * span[0] + keys[:, 0]) * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    _, voxel_of_point, counts = np.unique(flat, return_inverse=True, return_counts=True)
    voxel_of_point = voxel_of_point.ravel()
    centroids = np.empty((len(counts), 3))
    for d in range(3):
        centroids[:, d] = np.bincount(voxel_of_point, weights=points[:, d]) / counts
    return centroids, voxel_of_point


def voxel_levels(range_m, params):
    """Per point, the doubling level of its voxel edge (see ``SegmentationParams``)."""
    want = np.maximum(1.0, params.voxel_per_m2 * np.square(range_m) / params.voxel_size_m)
    return np.clip(np.round(np.log2(want)), 0, params.max_voxel_levels).astype(np.int64)


def _edges(neighbours, member):
    """Neighbour pairs (i, j), i != j, with both ends in ``member``."""
    m, k = neighbours.shape
    rows = np.repeat(np.arange(m), k)
    cols = neighbours.ravel()
    keep = cols < m
    rows, cols = rows[keep], cols[keep]
    keep = member[rows] & member[cols] & (rows != cols)
    return rows[keep], cols[keep]


def _components(m, rows, cols, member, area, min_area):
    """Connected components among ``member`` nodes; -1 elsewhere and for small ones."""
    graph = sparse.coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(m, m))
    _, labels = connected_components(graph, directed=False)
    labels = np.where(member, labels, -1)
    if not (labels >= 0).any():
        return labels
    sizes = np.bincount(labels[labels >= 0], weights=area[labels >= 0])
    counts = np.bincount(labels[labels >= 0])
    big = (sizes >= min_area) & (counts >= 8)  # and enough voxels for a plane fit
    keep = (labels >= 0) & big[np.maximum(labels, 0)]
    labels = np.where(keep, labels, -1)
    _, labels[keep] = np.unique(labels[keep], return_inverse=True)
    return labels


def _grow(points, normals, variation, neighbours, tol_m, params, member, area, limit=None):
    """Flat-neighbour region growing over ``member`` voxels; -1 for unassigned."""
    flat = member & (variation < (params.max_variation if limit is None else limit))
    rows, cols = _edges(neighbours, flat)
    cos_max = np.cos(np.radians(params.max_angle_deg))
    # take, not fancy indexing: three times faster for rows of an (N, 3) array
    n_i, n_j = normals.take(rows, axis=0), normals.take(cols, axis=0)
    dots = np.abs(np.einsum("ij,ij->i", n_i, n_j))
    diff = points.take(cols, axis=0) - points.take(rows, axis=0)
    off_i = np.abs(np.einsum("ij,ij->i", diff, n_i))
    off_j = np.abs(np.einsum("ij,ij->i", diff, n_j))
    tol = np.minimum(tol_m[rows], tol_m[cols])
    keep = (dots > cos_max) & (off_i < tol) & (off_j < tol)
    return _components(len(points), rows[keep], cols[keep], flat, area, params.min_area_m2)


def _grow_horizontal(points, normals, neighbours, tol_m, params, up, area):
    """Horizontal segments: up-facing voxels joined by height continuity."""
    facing = np.abs(normals @ up) >= np.cos(np.radians(params.horizontal_angle_deg))
    rows, cols = _edges(neighbours, facing)
    diff = points.take(cols, axis=0) - points.take(rows, axis=0)
    dz = diff @ up
    # the horizontal part a column at a time: row_norms(diff - np.outer(dz, up)) exactly
    dxy = norm3(*(diff[:, k] - dz * up[k] for k in range(3)))
    tol = np.minimum(tol_m[rows], tol_m[cols]) + params.max_slope * dxy
    keep = np.abs(dz) < tol
    return _components(len(points), rows[keep], cols[keep], facing, area, params.min_area_m2)


def _fit(points, mask):
    sel = points[mask]
    c = sel.mean(axis=0)
    _, _, vt = np.linalg.svd(sel - c, full_matrices=False)
    return c, vt[2]


def _absorb_boundary(points, labels, neighbours, planes_fit, tol_m, rounds=2):
    """Give unassigned voxels next to a segment to it when they lie on its plane.

    Edge voxels have curved neighbourhoods and fail the flatness test; without this
    step every plane would shrink by a voxel or two on each side, and plane extents
    are what the size checks compare to the body.
    """
    m = len(points)
    for _ in range(rounds):
        free = np.flatnonzero(labels < 0)
        if len(free) == 0:
            break
        nb = neighbours[free]
        nb_lab = np.where(nb < m, labels[np.minimum(nb, m - 1)], -1)
        # candidate: the most common label among the neighbours (ties: first found)
        cand = np.full(len(free), -1)
        for j in range(nb.shape[1]):
            lab = nb_lab[:, j]
            cand = np.where((cand < 0) & (lab >= 0), lab, cand)
        has = cand >= 0
        if not has.any():
            break
        free, cand = free[has], cand[has]
        centre = planes_fit[0][cand]
        normal = planes_fit[1][cand]
        dist = np.abs(np.einsum("ij,ij->i", points[free] - centre, normal))
        ok = dist < tol_m[free]
        if not ok.any():
            break
        labels = labels.copy()
        labels[free[ok]] = cand[ok]
    return labels


def segment_planes(points, *, params=None, up=None, viewpoint=(0.0, 0.0, 0.0), index=None):
    """Segment connected planar regions from a cloud.

    Parameters
    ----------
    points : (N, 3) float64
        Finite points, metres, in any frame (``up`` and ``viewpoint`` in the same).
    params : SegmentationParams, optional
    up : (3,) float64, optional
        Unit vector against gravity; orients horizontal normals upwards.
    viewpoint : (3,) float64
        The sensor position: thresholds grow with the range from it, and normals of
        non-horizontal planes point towards it.
    index : (N,) int64, optional
        The row of each point in the caller's cloud (default ``arange(N)``); planes
        report these rows.

    Returns
    -------
    list of Plane
        Largest first.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> seat = np.c_[rng.uniform(0, 0.4, (2000, 2)), np.full(2000, 0.45)]
    >>> floor = np.c_[rng.uniform(-1, 1, (8000, 2)), np.zeros(8000)]
    >>> planes = segment_planes(np.r_[seat, floor], up=np.array([0, 0, 1.0]),
    ...                         viewpoint=(0, -2, 1.5))
    >>> [round(float(p.centroid[2]), 2) for p in planes]
    [0.0, 0.45]
    """
    params = params or SegmentationParams()
    points = np.asarray(points, dtype=np.float64)
    index = np.arange(len(points)) if index is None else np.asarray(index, dtype=np.int64)
    if len(points) < params.k_neighbours:
        return []
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    range_pts = row_norms(points - viewpoint)
    level = voxel_levels(range_pts, params)
    vox, voxel_of_point = voxel_downsample(points, params.voxel_size_m, level)
    if len(vox) < params.k_neighbours:
        return []
    vox_size = params.voxel_size_m * np.exp2(np.bincount(voxel_of_point, weights=level)
                                             / np.bincount(voxel_of_point))
    bound = params.neighbour_radius_voxels * vox_size
    normals, variation, neighbours = knn_normals(
        vox, k=params.k_neighbours, max_distance_m=float(bound.max()),
        per_point_bound_m=bound)
    variation = np.nan_to_num(variation, nan=1.0)
    area = vox_size**2
    range_vox = row_norms(vox - viewpoint)
    tol_vox = params.tolerance_m(range_vox)
    labels = np.full(len(vox), -1)
    horizontal = np.zeros(0, dtype=np.int64)
    member = np.ones(len(vox), dtype=bool)
    if up is not None and params.horizontal_angle_deg > 0:
        up = np.asarray(up, dtype=np.float64)
        labels = _grow_horizontal(vox, normals, neighbours, tol_vox, params, up, area)
        horizontal = np.arange(labels.max() + 1)
        member = labels < 0
    limit = params.variation_limit(range_vox, vox_size)
    rest = _grow(vox, normals, variation, neighbours, tol_vox, params, member, area, limit)
    offset = labels.max() + 1
    labels = np.where(rest >= 0, rest + offset, labels)
    n_lab = labels.max() + 1
    if n_lab <= 0:
        return []
    centres = np.zeros((n_lab, 3))
    plane_normals = np.zeros((n_lab, 3))
    for lab in range(n_lab):
        mask = labels == lab
        if mask.any():
            centres[lab], plane_normals[lab] = _fit(vox, mask)
    labels = _absorb_boundary(vox, labels, neighbours, (centres, plane_normals), tol_vox)

    point_label = labels[voxel_of_point]
    tol_pts = params.tolerance_m(range_pts)
    planes = []
    order = np.argsort(point_label, kind="stable")
    sorted_lab = point_label[order]
    starts = np.searchsorted(sorted_lab, np.arange(n_lab))
    ends = np.searchsorted(sorted_lab, np.arange(n_lab), side="right")
    is_horizontal = np.zeros(n_lab, dtype=bool)
    is_horizontal[horizontal] = True
    for lab in range(n_lab):
        rows = order[starts[lab]:ends[lab]]
        if len(rows) < 3:
            continue
        sel = points.take(rows, axis=0)
        dist = np.abs((sel - centres[lab]) @ plane_normals[lab])
        limit = 1.5 * tol_pts[rows]
        if is_horizontal[lab]:
            limit = limit + params.max_rms_horizontal_m
        rows = rows[dist < limit]
        if len(rows) < 3:
            continue
        plane = make_plane(points.take(rows, axis=0), index[rows], up=up, viewpoint=viewpoint)
        scale = max(1.0, float(np.median(range_pts[rows])) ** 2)
        rms_max = params.max_rms_horizontal_m if is_horizontal[lab] else params.max_rms_m
        if plane.rms_m > rms_max * scale:
            continue
        planes.append(plane)
    planes.sort(key=lambda p: -p.n_points)
    return planes


