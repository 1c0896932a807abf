"""Candidate seats for the body fit: horizontal support at a height the agent can sit at.

A candidate is one horizontal plane, or several that together support a seated body: the
cushions of a sofa, the boards of a slatted bench, a padded seat that the segmentation
broke into pieces. Planes join when they lie at about the same height and touch (in the
floor plane). The fit then reads the support directly from the points at that height, so a
candidate only has to say *where* to try the body, not how big the seat is.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

__all__ = ["SeatCandidate", "seat_candidates"]

UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True, eq=False)
class SeatCandidate:
    """Horizontal support that may carry a seated body (world frame).

    Attributes
    ----------
    plane_ids : tuple of int
        The planes it is made of (indices into the environment's planes).
    rows : (K,) int64
        Their points (rows of the input cloud), sorted.
    points_world : (K, 3) float64
    height_m : float
        Median height of the points above the floor.
    axes : (2, 3) float64
        Horizontal unit vectors of the largest plane's box axes (major first).
    """

    plane_ids: tuple
    rows: np.ndarray
    points_world: np.ndarray
    height_m: float
    axes: np.ndarray

    @cached_property
    def center(self):
        """(3,) the middle of the points' 2-98 % range in the floor plane, at the seat's
        height (read-only; computed once)."""
        lo, hi = np.quantile(self.points_world[:, :2], [0.02, 0.98], axis=0)
        out = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, self.height_m])
        out.setflags(write=False)
        return out


def seat_candidates(planes, points_world, height_range_m, *, horizontal_tol_deg=15.0,
                    join_height_m=0.05, join_gap_m=0.06, margin_m=0.05):
    """Group horizontal planes into candidate seats.

    Parameters
    ----------
    planes : sequence of Plane
        World frame.
    points_world : (N, 3) float64
        The cloud in the world frame (planes index its rows).
    height_range_m : (float, float)
        Seat heights the agent can sit at; planes farther than ``margin_m`` outside are
        not candidates.
    horizontal_tol_deg : float
    join_height_m, join_gap_m : float
        Planes join when their heights differ by at most ``join_height_m`` and some of
        their points come within ``join_gap_m`` of each other in the floor plane.

    Returns
    -------
    list of SeatCandidate
        In the order of their first plane.
    """
    lo, hi = height_range_m
    ids = [i for i, p in enumerate(planes)
           if p.tilt_deg(UP) <= horizontal_tol_deg
           and lo - margin_m <= float(p.centroid[2]) <= hi + margin_m]
    if not ids:
        return []
    heights = np.array([float(planes[i].centroid[2]) for i in ids])
    trees = {}

    def tree(i):
        if i not in trees:
            xy = points_world[planes[i].index, :2]
            step = max(1, len(xy) // 2000)
            trees[i] = cKDTree(xy[::step])
        return trees[i]

    rows, cols = [], []
    for a in range(len(ids)):
        for b in range(a + 1, len(ids)):
            if abs(heights[a] - heights[b]) > join_height_m:
                continue
            pa, pb = planes[ids[a]], planes[ids[b]]
            reach = (np.linalg.norm(pa.extents_m) + np.linalg.norm(pb.extents_m)) / 2
            if np.linalg.norm(pa.box.center[:2] - pb.box.center[:2]) > reach + join_gap_m:
                continue
            if tree(ids[a]).count_neighbors(tree(ids[b]), join_gap_m) > 0:
                rows.append(a)
                cols.append(b)
    n = len(ids)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    out = []
    for lab in np.unique(label):
        members = [ids[k] for k in np.flatnonzero(label == lab)]
        r = np.unique(np.concatenate([planes[i].index for i in members]))
        pts = points_world[r]
        biggest = max(members, key=lambda i: planes[i].n_points)
        axes = []
        for j in (0, 1):
            a = planes[biggest].box.axes[:, j] - np.dot(planes[biggest].box.axes[:, j], UP) * UP
            axes.append(a / max(np.linalg.norm(a), 1e-12))
        out.append(SeatCandidate(tuple(members), r.astype(np.int64), pts,
                                 float(np.median(pts[:, 2])), np.array(axes)))
    out.sort(key=lambda c: c.plane_ids[0])
    return out
