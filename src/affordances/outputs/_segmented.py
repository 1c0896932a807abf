"""The segmented cloud: P1 and P2 coloured, optionally extended down to the floor."""

from __future__ import annotations

import numpy as np

from .._array import finite_rows

__all__ = ["P1_COLOR", "P2_COLOR", "REST_COLOR", "segment_colors", "extend_to_floor"]

P1_COLOR = np.array([0.12, 0.35, 0.95])  # sitting without backrest: blue, as in the paper
P2_COLOR = np.array([0.10, 0.80, 0.20])  # sitting with backrest: green
REST_COLOR = np.array([0.62, 0.62, 0.62])


def segment_colors(n_points, p1, p2):
    """(N, 3) float colours: P2 green, P1 blue, everything else grey.

    Examples
    --------
    >>> segment_colors(3, np.array([0]), np.array([2]))[:, 2].round(2).tolist()
    [0.95, 0.62, 0.2]
    """
    colors = np.tile(REST_COLOR, (n_points, 1))
    colors[np.asarray(p1, dtype=np.int64)] = P1_COLOR
    colors[np.asarray(p2, dtype=np.int64)] = P2_COLOR
    return colors


def extend_to_floor(points_world, result, *, floor_clearance_m=0.03):
    """P1 and P2 with the points under each seat box added, down to the floor.

    This is how the paper draws its results (Fig. 2): the seat's PCA box is
    extended to the ground plane and every point inside joins the seat's set. The
    floor itself (points within ``floor_clearance_m`` of it) is left out.

    Parameters
    ----------
    points_world : (N, 3) float64
        The cloud in the world frame (NaN rows allowed).
    result : DetectionResult

    Returns
    -------
    p1, p2 : (K,) int64
        Rows of the cloud.
    """
    p1, p2 = [result.p1], [result.p2]
    finite = finite_rows(points_world)
    rows = np.flatnonzero(finite)
    pts = points_world[rows]
    c2w = result.cloud2world
    for det in result.detections:
        centre_world = c2w[:3, :3] @ det.seat.center + c2w[:3, 3]
        axis_major = c2w[:3, :3] @ det.seat.major_axis
        axis_major[2] = 0.0
        axis_major /= max(np.linalg.norm(axis_major), 1e-12)
        axis_minor = np.array([-axis_major[1], axis_major[0], 0.0])
        d = pts[:, :2] - centre_world[:2]
        half = np.asarray(det.seat.extents_m[:2]) / 2
        inside = ((np.abs(d @ axis_major[:2]) <= half[0]) & (np.abs(d @ axis_minor[:2]) <= half[1])
                  & (pts[:, 2] > floor_clearance_m) & (pts[:, 2] <= det.seat.height_m + 0.03))
        (p2 if det.backrest is not None else p1).append(rows[inside])
    p1 = np.unique(np.concatenate(p1))
    p2 = np.unique(np.concatenate(p2))
    return np.setdiff1d(p1, p2), p2
