"""A baseline segmentation from Open3D's generic steps: normals, then iterative RANSAC.

This is what a point-cloud pipeline does without knowing anything about the data:
``estimate_normals`` on every point, then ``segment_plane`` (RANSAC) again and again
on what is left. Each RANSAC plane keeps the inliers whose normal agrees with it
(RANSAC alone would take the edge of every box lying in the plane) and is split into
connected pieces, because one infinite plane runs through a seat and a table top at
the same height. The pieces are the same :class:`Plane` objects as the other
segmentations give, so the same affordance checks run on them.

It exists to be measured against (``benchmarks/run.py``), not to be used: it is slow
(Open3D's normals alone take 0.5-0.9 s for a VGA frame) and it splits surfaces that
bend (padded seats) into many planes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import connected_components

from .._array import column_bounds
from ..errors import ParameterError
from ._planes import make_plane, require_positive

__all__ = ["RansacParams", "segment_ransac", "connected_pieces"]


@dataclass(frozen=True)
class RansacParams:
    """Settings of the RANSAC baseline.

    Attributes
    ----------
    distance_m : float
        Inlier distance of ``segment_plane``.
    num_iterations : int
        RANSAC iterations per plane.
    knn : int
        Neighbours of ``estimate_normals`` (Open3D's default search is 30 nearest).
    max_angle_deg : float
        An inlier is kept when its normal lies within this angle of the plane's.
    max_planes : int
        At most this many RANSAC rounds.
    min_points : int
        A round that finds fewer inliers ends the search; smaller pieces are dropped.
    min_remaining : float
        The search also ends when fewer than this fraction of the points are left.
    piece_gap_m : float
        Inliers closer than this (on a voxel grid of this edge) belong to one piece.
    """

    distance_m: float = 0.03
    num_iterations: int = 500
    knn: int = 30
    max_angle_deg: float = 30.0
    max_planes: int = 20
    min_points: int = 300
    min_remaining: float = 0.01
    piece_gap_m: float = 0.05

    def __post_init__(self):
        require_positive(self, "distance_m", "piece_gap_m")
        for name in ("num_iterations", "knn", "max_planes", "min_points"):
            if getattr(self, name) < 1:
                raise ParameterError(f"{name} must be at least 1, got {getattr(self, name)}")
        if not 0 < self.max_angle_deg <= 90:
            raise ParameterError(f"max_angle_deg must be in (0, 90], got {self.max_angle_deg}")


_FORWARD = np.array([(dx, dy, dz) for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)
                     if (dx, dy, dz) > (0, 0, 0)], dtype=np.int64)


def connected_pieces(points, gap_m):
    """Label the connected pieces of a point set on a voxel grid.

    Parameters
    ----------
    points : (N, 3) float64
        Metres.
    gap_m : float
        Voxel edge; points in the same or touching voxels (26-neighbourhood) are
        connected.

    Returns
    -------
    (N,) int64
        Piece of each point, 0 for the largest piece, then by decreasing size.

    Examples
    --------
    >>> pts = np.array([[0, 0, 0], [0.03, 0, 0], [1.0, 0, 0]])
    >>> connected_pieces(pts, 0.05).tolist()
    [0, 0, 1]
    """
    if len(points) == 0:
        return np.zeros(0, dtype=np.int64)
    keys = np.floor(points / gap_m).astype(np.int64)
    lo, hi = column_bounds(keys)
    keys -= lo - 1  # a margin of one voxel on each side
    span = hi - lo + 3
    flat = (keys[:, 0] * span[1] + keys[:, 1]) * span[2] + keys[:, 2]
    uniq, voxel_of_point = np.unique(flat, return_inverse=True)
    voxel_of_point = voxel_of_point.ravel()
    m = len(uniq)
    cells = np.stack(np.unravel_index(uniq, tuple(span)), axis=1)
    rows, cols = [], []
    for off in _FORWARD:
        nb = cells + off
        nb_flat = (nb[:, 0] * span[1] + nb[:, 1]) * span[2] + nb[:, 2]
        pos = np.searchsorted(uniq, nb_flat)
        pos = np.minimum(pos, m - 1)
        hit = uniq[pos] == nb_flat
        rows.append(np.flatnonzero(hit))
        cols.append(pos[hit])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    graph = sparse.coo_matrix((np.ones(len(rows), dtype=np.int8), (rows, cols)), shape=(m, m))
    _, voxel_label = connected_components(graph, directed=False)
    label = voxel_label[voxel_of_point]
    sizes = np.bincount(label)
    rank = np.empty_like(sizes)
    rank[np.argsort(-sizes, kind="stable")] = np.arange(len(sizes))
    return rank[label]


def segment_ransac(points, *, params=None, up=None, viewpoint=(0.0, 0.0, 0.0), index=None,
                   seed=0, timings=None):
    """Planes by Open3D normals and iterative RANSAC, split into connected pieces.

    Parameters
    ----------
    points : (N, 3) float64
        Finite points, metres, any frame (``up`` and ``viewpoint`` in the same).
    params : RansacParams, optional
    up : (3,) float64, optional
        Unit vector against gravity; orients horizontal normals upwards.
    viewpoint : (3,) float64
        The sensor; other normals point towards it.
    index : (N,) int64, optional
        The row of each point in the caller's cloud (default ``arange(N)``).
    seed : int
        Seed of Open3D's RANSAC (``o3d.utility.random.seed``).
    timings : dict, optional
        Filled with the seconds of ``normals`` and ``ransac``.

    Returns
    -------
    list of Plane
        Largest first.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> seat = np.c_[rng.uniform(0, 0.4, (2000, 2)), np.full(2000, 0.45)]
    >>> floor = np.c_[rng.uniform(-1, 1, (8000, 2)), np.zeros(8000)]
    >>> planes = segment_ransac(np.r_[floor, seat], up=np.array([0, 0, 1.0]),
    ...                         viewpoint=(0, -2, 1.5))
    >>> [round(float(p.centroid[2]), 2) for p in planes]
    [0.0, 0.45]
    """
    import time

    params = params or RansacParams()
    points = np.asarray(points, dtype=np.float64)
    index = np.arange(len(points)) if index is None else np.asarray(index, dtype=np.int64)
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    timings = {} if timings is None else timings
    if len(points) < max(params.min_points, params.knn):
        timings.update(normals=0.0, ransac=0.0)
        return []
    import open3d as o3d  # here, not at import: it takes seconds and only the baseline uses it

    t0 = time.perf_counter()
    o3d.utility.random.seed(int(seed))
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    pcd.estimate_normals(o3d.geometry.KDTreeSearchParamKNN(knn=params.knn))
    normals = np.asarray(pcd.normals)
    t1 = time.perf_counter()
    timings["normals"] = t1 - t0
    cos_max = np.cos(np.radians(params.max_angle_deg))
    remaining = np.arange(len(points))
    planes = []
    for _ in range(params.max_planes):
        if len(remaining) < max(params.min_points, params.min_remaining * len(points)):
            break
        sub = pcd.select_by_index(remaining) if len(remaining) < len(points) else pcd
        model, inliers = sub.segment_plane(distance_threshold=params.distance_m, ransac_n=3,
                                           num_iterations=params.num_iterations)
        inliers = np.asarray(inliers, dtype=np.int64)
        if len(inliers) < params.min_points:
            break
        rows = remaining[inliers]
        n = np.asarray(model[:3], dtype=np.float64)
        n /= np.linalg.norm(n)
        agree = np.abs(normals[rows] @ n) >= cos_max
        keep = rows[agree]
        if len(keep) >= params.min_points:
            piece = connected_pieces(points[keep], params.piece_gap_m)
            for k in range(int(piece.max()) + 1):
                sel = keep[piece == k]
                if len(sel) < params.min_points:
                    break  # pieces come largest first
                planes.append(make_plane(points[sel], index[sel], up=up, viewpoint=viewpoint))
        mask = np.ones(len(remaining), dtype=bool)
        mask[inliers] = False
        remaining = remaining[mask]
    timings["ransac"] = time.perf_counter() - t1
    planes.sort(key=lambda p: -p.n_points)
    return planes
