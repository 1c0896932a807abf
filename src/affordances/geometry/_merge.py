"""Merging fragments of one surface back into one plane.

Region growing stops where the surface bends or the depth noise is high, so a curved
office backrest comes out as three vertical strips and a seat with a bag on it as two
halves. The affordance models measure a plane's extents, and a strip is "too narrow"
to be a backrest. This step joins neighbouring segments that lie on one gently curved
surface: close together, normals within ``max_angle_deg``, and the union still flat
(its RMS distance to one plane at most ``max_rms_m``). Pairs are tried from the most
similar up, and the flatness test runs on the whole group each time, so a chain of
small bends cannot add up to a corner. Only non-horizontal fragments are merged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .._array import column_bounds
from ..errors import ParameterError
from ._planes import make_plane, require_positive

__all__ = ["MergeParams", "merge_planes"]


@dataclass(frozen=True)
class MergeParams:
    """Thresholds of :func:`merge_planes` (``max_angle_deg = 0`` switches merging off).

    Attributes
    ----------
    max_angle_deg : float
        Largest angle between the normals of two fragments that may join.
    max_gap_m : float
        Largest gap between their points.
    max_rms_m : float
        Largest RMS distance of the joined points to their common plane.
    horizontal_deg : float
        Fragments within this of horizontal are never merged: the up-facing pass
        of the segmentation already joins a seat across its unevenness, and two
        chair seats side by side must stay two seats.
    sample : int
        Points per fragment used for the gap test.
    """

    max_angle_deg: float = 25.0
    max_gap_m: float = 0.05
    max_rms_m: float = 0.02
    horizontal_deg: float = 20.0
    sample: int = 400

    def __post_init__(self):
        if not 0 <= self.max_angle_deg < 90:
            raise ParameterError(f"max_angle_deg must be in [0, 90), got {self.max_angle_deg}")
        require_positive(self, "max_gap_m", "max_rms_m")


def _rms(n, s, ss):
    mean = s / n
    cov = ss / n - np.outer(mean, mean)
    return float(np.sqrt(max(np.linalg.eigvalsh(cov)[0], 0.0)))


def merge_planes(planes, points_world, *, up=(0.0, 0.0, 1.0), viewpoint=(0.0, 0.0, 0.0),
                 params=None):
    """Join plane fragments that lie on one gently curved surface.

    Parameters
    ----------
    planes : sequence of Plane
        Segments of one cloud, in the world frame.
    points_world : (N, 3) float64
        The cloud's points (rows as in ``Plane.index``; NaN rows allowed).
    up, viewpoint : (3,) float64
        As for :func:`segment_planes` (they orient the merged normals).
    params : MergeParams, optional

    Returns
    -------
    list of Plane
        Unmerged planes are returned as they were; largest first.

    Examples
    --------
    >>> from affordances.geometry import make_plane
    >>> rng = np.random.default_rng(0)
    >>> a = np.c_[np.zeros(500), rng.uniform(0, 0.4, 500), rng.uniform(0.5, 0.7, 500)]
    >>> b = a + [0.0, 0.0, 0.22]  # one backrest, split by a 2 cm gap
    >>> pts = np.r_[a, b]
    >>> halves = [make_plane(a, np.arange(500)), make_plane(b, np.arange(500, 1000))]
    >>> [round(float(p.extents_m[0]), 2) for p in merge_planes(halves, pts)]
    [0.42]
    """
    params = params or MergeParams()
    planes = list(planes)
    if params.max_angle_deg == 0 or len(planes) < 2:
        return planes
    up = np.asarray(up, dtype=np.float64)
    cos_h = np.cos(np.radians(params.horizontal_deg))
    normals = np.array([p.normal for p in planes])
    # only upright fragments take part; horizontal ones are returned as they are
    upright = np.flatnonzero(np.abs(normals @ up) < cos_h)
    if len(upright) < 2:
        return planes
    samples = {}

    def sample(i):
        if i not in samples:
            pts = points_world[planes[i].index]
            sub = pts if len(pts) <= params.sample else \
                pts[np.linspace(0, len(pts) - 1, params.sample).astype(np.int64)]
            samples[i] = (sub, cKDTree(sub))
        return samples[i]

    # bounding boxes from a few points per fragment (its box corners would do, but
    # the lazy PCA box is not computed for most fragments)
    lo, hi = [], []
    for i in upright:
        pts = points_world[planes[i].index[:: max(1, planes[i].n_points // 64)]]
        b = column_bounds(pts)
        lo.append(b[0])
        hi.append(b[1])
    lo, hi = np.array(lo) - params.max_gap_m, np.array(hi) + params.max_gap_m
    gap = params.max_gap_m
    overlap = np.all((lo[:, None, :] <= hi[None, :, :]) & (lo[None, :, :] <= hi[:, None, :]),
                     axis=2)
    cosines = np.abs(normals[upright] @ normals[upright].T)
    ok = overlap & (cosines >= np.cos(np.radians(params.max_angle_deg)))
    ai, aj = np.nonzero(np.triu(ok, k=1))
    order = np.argsort(-cosines[ai, aj], kind="stable")
    ii, jj = upright[ai[order]], upright[aj[order]]
    n = len(planes)
    parent = list(range(n))
    group_moments = {}

    def moments(i):
        if i not in group_moments:
            pts = points_world[planes[i].index]
            group_moments[i] = (len(pts), pts.sum(axis=0), pts.T @ pts)
        return group_moments[i]

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    merged_any = False
    for i, j in zip(ii.tolist(), jj.tolist(), strict=True):
        ri, rj = find(i), find(j)
        if ri == rj:
            continue
        d, _ = sample(j)[1].query(sample(i)[0], k=1, distance_upper_bound=gap)
        if not np.isfinite(d).any():
            continue
        mi, mj = moments(ri), moments(rj)
        joined = (mi[0] + mj[0], mi[1] + mj[1], mi[2] + mj[2])
        if _rms(*joined) > max(params.max_rms_m, planes[i].rms_m, planes[j].rms_m):
            continue
        parent[rj] = ri
        group_moments[ri] = joined
        merged_any = True
    if not merged_any:
        return planes
    groups = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    out = []
    for members in groups.values():
        if len(members) == 1:
            out.append(planes[members[0]])
            continue
        index = np.sort(np.concatenate([planes[m].index for m in members]))
        out.append(make_plane(points_world.take(index, axis=0), index, up=up, viewpoint=viewpoint))
    out.sort(key=lambda p: -p.n_points)
    return out
