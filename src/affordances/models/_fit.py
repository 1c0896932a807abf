"""The body fit: the posed agent placed into the scan, seats and backrests decided by its
support and by free space.

For one candidate seat (:func:`~affordances.models.seat_candidates`) the fit tries the
seated agent in many placements: facing each of several directions, at several positions
across the seat and along its facing (from the buttocks at the seat's rear to the knees
over its front edge), with the leg poses whose seat height is the seat's (hips within
alpha, knees within beta of 90 deg, feet flat on the floor). A placement affords

* **sitting without backrest** (f1) when none of its capsules (buttocks, thighs, shanks,
  feet, trunk, head) lies in occupied space, when the seat under the buttocks and thighs
  is supported (the supported fraction of the observed footprint at least D_min, the
  buttocks' part at least ``min_buttock_support``), when the support is no deeper along
  the thighs than D_max thigh lengths (a bed is not a seat), and when the floor under the
  feet is not seen empty;
* **sitting with backrest** (f2) when, in addition, reclining by at most gamma and sliding
  back on the seat, the agent's back-contact segment (lumbar to shoulder blades) is
  supported by occupied space over at least D_min of its observed length, whatever the
  support's shape (slats, cushions, a curved or low back; gaps up to ``slat_gap_m``
  between supported parts count), and the connected surface that supports it is at most
  D_max back heights tall and D_max shoulder breadths wide per place on the seat (a wall
  behind a stool is not a backrest). Parts of the back that are out of view or occluded
  are left out of the fraction; where none is observed the seat is f1 with the reason
  "backrest not observed".

Space comes from two sources: a distance field of the points around the seat (collisions
and contacts, :func:`~affordances.geometry.distance_field`) and the sensor's observed space
(:mod:`affordances.geometry._space`: free, occupied, unknown), which tells a hole in a seat
from a part hidden behind a backrest, and counts what the sensor did not see.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree

from .._array import column_bounds, quantiles
from ..agent import GROUPS
from ..geometry import FREE, UNKNOWN, PointIndex, distance_field
from ._check import Check
from ._fit_body import COLLISION_GROUPS, SEAT_GROUPS, pose_template
from ._fit_params import FitParams

__all__ = ["SeatFit", "BackFit", "fit_seat", "ROW_UNKNOWN", "ROW_FREE",
           "ROW_SUPPORTED"]

UP = np.array([0.0, 0.0, 1.0])
LOWER_GROUPS = ("thigh", "shank", "foot")
UPPER_GROUPS = ("buttocks", "trunk", "head")
"""The legs are tested once per placement, the upper body once per recline."""
ROW_UNKNOWN, ROW_FREE, ROW_SUPPORTED = 0, 1, 2
"""States of a row of the back-contact segment."""


@dataclass(frozen=True, eq=False)
class BackFit:
    """The back support of a fitted seated pose (world frame).

    Attributes
    ----------
    check : Check
        Passed when the back is supported (f2); its reasons say why not.
    recline_deg : float
    rows : (R,) int
        ``ROW_SUPPORTED``, ``ROW_FREE`` or ``ROW_UNKNOWN`` per row of the back-contact
        segment, lumbar first.
    support : float
        Supported fraction of the observed rows (slat gaps filled).
    observed : float
        Observed fraction of the rows.
    height_m, width_m : float
        Extent of the connected surface that gives the support: its top above the seat
        and its width across the agent (NaN where there is none).
    top_m : float
        The surface's top above the floor.
    points_rows : (K,) int64
        Rows of the input cloud on that surface.
    agent2world : (4, 4) float64
    template : PoseTemplate
    """

    check: Check
    recline_deg: float
    rows: np.ndarray
    support: float
    observed: float
    height_m: float
    width_m: float
    top_m: float
    points_rows: np.ndarray
    agent2world: np.ndarray
    template: object

    @property
    def ok(self):
        return self.check.ok


@dataclass(frozen=True, eq=False)
class SeatFit:
    """The best seated pose on one candidate seat.

    Attributes
    ----------
    check : Check
        f1: passed when a collision-free pose with seat and feet supported exists.
        ``values`` hold what was measured (``n_hypotheses``, ``n_valid``, the failure
        counts per test).
    score : float
        In [0, 1]: support of the seat times how much of it was observed, times how much
        of the body stands in observed space (for f2 also the back's support and
        observed share). 0 where the check failed.
    agent2world : (4, 4) float64 or None
    template : PoseTemplate or None
        The upright pose (f1); ``back.template`` is the one leaning back.
    facing_world : (3,) float64 or None
    seat_support, seat_observed, body_unknown : float
    places : int
        Agents side by side on the seat along the chosen placement.
    width_m, depth_m : float
        The support's extent across and along the agent at its placement.
    back : BackFit or None
        The back evaluated for the best pose (None where f1 failed).
    """

    check: Check
    score: float = 0.0
    agent2world: np.ndarray | None = None
    template: object = None
    facing_world: np.ndarray | None = None
    seat_support: float = 0.0
    seat_observed: float = 0.0
    body_unknown: float = 1.0
    places: int = 1
    width_m: float = float("nan")
    depth_m: float = float("nan")
    back: BackFit | None = None
    counts: dict = field(default_factory=dict)

    @property
    def ok(self):
        return self.check.ok

    @property
    def with_backrest(self):
        return self.back is not None and self.back.ok


def _rotations(angles):
    c, s = np.cos(angles), np.sin(angles)
    R = np.zeros((len(angles), 3, 3))
    R[:, 0, 0], R[:, 1, 0] = c, s          # forward
    R[:, 0, 1], R[:, 1, 1] = -s, c         # left
    R[:, 2, 2] = 1.0
    return R


def _place(R, t, pts):
    """(H, S, 3) world points of agent-frame ``pts`` (S, 3) under H placements.

    The placements only turn about the vertical (``_rotations``), so the product is
    written out: several times faster than a general batched matrix product.
    """
    pts = np.asarray(pts, dtype=np.float64)
    c, s = R[:, 0, 0][:, None], R[:, 1, 0][:, None]
    out = np.empty((len(R), len(pts), 3))
    out[..., 0] = c * pts[:, 0] - s * pts[:, 1] + t[:, 0:1]
    out[..., 1] = s * pts[:, 0] + c * pts[:, 1] + t[:, 1:2]
    out[..., 2] = pts[:, 2] + t[:, 2:3]
    return out


def _leg_poses(kin, height_m, tol_m):
    near = np.flatnonzero(np.abs(kin.seat_height_m - height_m) <= tol_m)
    if not len(near):
        return []
    effort = np.abs(kin.hip_flexion_deg[near] - 90) + np.abs(kin.knee_flexion_deg[near] - 90)
    order = near[np.argsort(effort, kind="stable")]
    # the least effort, and the legs stretched farthest (feet forward, clear of a front)
    picks = [order[0], near[np.argmin(kin.knee_flexion_deg[near])]]
    out = []
    for i in picks:
        key = (kin.hip_flexion_deg[i], kin.knee_flexion_deg[i], kin.ankle_deg[i])
        if key not in out:
            out.append(key)
    return out


def _facing_angles(cand, n, extra):
    a0 = np.arctan2(cand.axes[0][1], cand.axes[0][0])
    angles = [a0 + 2 * np.pi * k / n for k in range(n)]
    for f in extra:
        angles.append(float(np.arctan2(f[1], f[0])))
    out = []
    for a in angles:
        a = (a + np.pi) % (2 * np.pi) - np.pi
        if all(abs((a - b + np.pi) % (2 * np.pi) - np.pi) > np.radians(5) for b in out):
            out.append(a)
    return np.array(out)


def _support_map(points_xyz, lo_xy, cell_m, shape, z_lo, z_hi, above_m=0.12):
    """(X, Y) bool: cells of upward-facing surface at seat height (dilated by one cell).

    A cell supports when it holds points at seat height and none just above them: the
    points of an upright surface (a cabinet's front, a backrest's foot) run on upwards
    and do not hold a body up.
    """
    x, y, z = (np.ascontiguousarray(points_xyz[:, k]) for k in range(3))

    def cells(z_a, z_b):
        sel = (z >= z_a) & (z <= z_b)
        grid = np.zeros(shape, dtype=bool)
        if sel.any():
            i = np.floor((np.compress(sel, x) - lo_xy[0]) / cell_m).astype(np.int64)
            j = np.floor((np.compress(sel, y) - lo_xy[1]) / cell_m).astype(np.int64)
            ok = (i >= 0) & (i < shape[0]) & (j >= 0) & (j < shape[1])
            grid[i[ok], j[ok]] = True
        return grid

    grid = cells(z_lo, z_hi) & ~cells(z_hi + 1e-6, z_hi + above_m)
    return ndimage.binary_dilation(grid, iterations=1)


def _widest_inside(grid, cell_m):
    """Connected parts of a support map and, per part, the diameter of the widest disk
    inside it (metres; part 0, the background, has 0).

    Returns
    -------
    parts : (X, Y) int32
    width_m : (n_parts + 1,) float64
    """
    parts, n = ndimage.label(grid)
    inside = ndimage.distance_transform_edt(grid)
    width = np.zeros(n + 1)
    if n:
        width[1:] = ndimage.maximum(inside, parts, np.arange(1, n + 1))
    return parts, 2.0 * width * cell_m


def _lookup2d(grid, lo_xy, cell_m, xy):
    """The grid's value under each point, in the grid's dtype (0 / False outside)."""
    nx, ny = grid.shape
    i = np.floor((xy[..., 0] - lo_xy[0]) * (1.0 / cell_m)).astype(np.int64)
    j = np.floor((xy[..., 1] - lo_xy[1]) * (1.0 / cell_m)).astype(np.int64)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    return np.where(ok, grid.ravel().take(np.where(ok, i * ny + j, 0)), np.zeros((), grid.dtype))


class _Neighbourhood:
    """What the seated body can reach around one candidate seat: the points, their
    distance field, and the maps of upward-facing surface at seat height (and, built on
    first use, the deeper band a bed's duvet and pillows lie in)."""

    def __init__(self, rows, points, lo, hi, dist, support, cell_m, h, fit):
        self.rows, self.points, self.lo, self.hi = rows, points, lo, hi
        self.dist, self.support, self.cell_m = dist, support, cell_m
        self._h, self._fit, self._deep, self._exact = h, fit, None, None
        self._occupied = None

    @classmethod
    def around(cls, cand, points_world, index, body, fit):
        d = body.dimensions
        h = float(cand.height_m)
        reach = d.buttock_knee_length_m + d.foot_length_m + 0.1
        cxy_lo, cxy_hi = column_bounds(cand.points_world[:, :2])
        lo = np.r_[cxy_lo - reach, fit.floor_band_m]
        hi = np.r_[cxy_hi + reach, h + d.sitting_height_m + 0.2]
        rows = index.crop(lo, hi)
        local = points_world.take(rows, axis=0)
        dist = distance_field(local, lo, hi, voxel_m=fit.voxel_m,
                              min_count=fit.min_voxel_points)
        cell = fit.support_cell_m / 2
        support = _support_map(local, lo[:2], cell, cls._map_shape(lo, hi, cell),
                               h + fit.seat_band_m[0], h + fit.seat_band_m[1])
        return cls(rows, local, lo, hi, dist, support, cell, h, fit)

    @staticmethod
    def _map_shape(lo, hi, cell):
        return tuple(np.maximum(np.ceil((hi[:2] - lo[:2]) / cell).astype(int), 1))

    def occupied_centres(self):
        """(V, 3) centres of the distance field's occupied voxels (computed once)."""
        if self._occupied is None:
            self._occupied = self.dist.centres(np.argwhere(self.dist.occupied))
        return self._occupied

    def exact(self, top_z):
        """A k-d tree of the points, at least of all up to ``top_z`` (None: none is).

        The legs' exact distances (see _collisions) are decided by the points up to the
        legs' top; a tree of more points decides the same, so one tree serves every leg
        pose whose top is not higher than the one it was built for.
        """
        if self._exact is None or self._exact[0] < top_z:
            below = self.points[:, 2] <= top_z
            self._exact = (top_z, cKDTree(self.points[below]) if below.any() else None)
        return self._exact[1]

    def deep(self):
        """The deep-support map, its connected parts and each part's widest disk (m)."""
        if self._deep is None:
            # a bed's duvet lies a little above the mattress and goes on behind, a pillow
            # on it a little above the duvet
            fit, h = self._fit, self._h
            grid = _support_map(self.points, self.lo[:2], self.cell_m,
                                self._map_shape(self.lo, self.hi, self.cell_m),
                                h + fit.seat_band_m[0] - fit.cover_m,
                                h + fit.seat_band_m[1] + fit.cover_m)
            self._deep = (grid, *_widest_inside(grid, self.cell_m))
        return self._deep


def fit_seat(cand, points_world, space, body, params, kin, *, fit=None, extra_facings=(),
             index=None, noise_m=0.0, cache=None):
    """Fit the seated agent onto one candidate seat.

    Parameters
    ----------
    cand : SeatCandidate
    points_world : (N, 3) float64
        The whole cloud in the world frame (NaN rows allowed).
    space : Space or None
        Observed space, queried with world-frame points; None: everything not occupied
        is unknown.
    body : Body
    params : AffordanceParams
        alpha, beta (through ``kin``), gamma, D_min, D_max, ``knee_slack_m``,
        ``multi_seat``.
    kin : SittingKinematics
    fit : FitParams, optional
    extra_facings : sequence of (3,) float
        Horizontal directions to try besides the evenly spaced ones (away from backrest
        candidates).
    index : PointIndex or (M,) int64, optional
        The rows of ``points_world`` to consider (the finite ones), as a
        :class:`PointIndex` when several seats of one cloud are fitted; default: all
        finite rows.
    noise_m : float
        The sensor's depth noise at this seat (metres; it grows with the square of the
        range): added to every tolerance, to the seat band and to the contact distance.
    cache : dict, optional
        Keeps what no paper parameter changes, so that fitting the same seat again with
        other alpha .. D_max (a sweep) does not redo it: the seat's neighbourhood (its
        points, distance field and support maps), its placements under the widest D_max,
        and what each placement gives per leg pose (legs, upper body per recline, depth
        per D_max, the gaps behind the back, the back's surface frame). A parameter set
        then filters the placements it tries and decides on the kept rows.

    Returns
    -------
    list of SeatFit
        One per place on the seat (placements at least a hip breadth apart: the places of
        a bench or a sofa, or a seat and a coffee table that touch it), best first; one
        failed SeatFit, with the reasons, where the body fits nowhere.
    """
    fit = fit or FitParams()
    if noise_m > 0:
        lo_b, hi_b = fit.seat_band_m
        fit = fit.replace(tol_seat_m=fit.tol_seat_m + noise_m,
                          tol_legs_m=fit.tol_legs_m + noise_m,
                          tol_trunk_m=fit.tol_trunk_m + noise_m,
                          tol_head_m=fit.tol_head_m + noise_m,
                          contact_m=fit.contact_m + noise_m,
                          seat_band_m=(lo_b - noise_m, hi_b + noise_m))
    d = body.dimensions
    h = float(cand.height_m)
    legs = _leg_poses(kin, h, fit.height_tol_m)
    lo_h, hi_h = kin.min_height_m, kin.max_height_m
    if not legs:
        what = "too low" if h < lo_h else "too high"
        return [SeatFit(Check(False, (f"{what}: {h:.2f} m, the agent sits at {lo_h:.2f}-"
                                      f"{hi_h:.2f} m with feet on the floor (alpha "
                                      f"{params.alpha_deg:g}, beta {params.beta_deg:g})",),
                              {"height_m": h}))]
    L_bp = d.buttock_popliteal_length_m
    hb = d.hip_breadth_sitting_m
    reclines = np.arange(0.0, params.gamma_deg + 1e-9, fit.recline_step_deg)
    if reclines[-1] < params.gamma_deg - 1e-9:
        reclines = np.r_[reclines, params.gamma_deg]

    if not isinstance(index, PointIndex):
        index = PointIndex(points_world, index)
    key = ("fit-neighbourhood", tuple(cand.plane_ids), h, id(body), fit)
    near = _kept(cache, key, lambda: _Neighbourhood.around(cand, points_world, index, body,
                                                           fit))
    lo = near.lo
    dist, support, cell = near.dist, near.support, near.cell_m

    # the placements under the widest D_max: a sweep's sets pick theirs from one list,
    # and what a placement gives is kept per placement (_per_placement)
    slack = float(params.knee_slack_m)
    seat_key = (key, tuple(tuple(float(v) for v in f) for f in extra_facings), slack)
    every = _kept(cache, ("fit-placements", *seat_key),
                  lambda: _placements(cand, fit, slack, extra_facings, L_bp, hb))
    n_all = len(every.angle)
    idx, too_deep = every.select(params, L_bp, hb)
    counts = {"too_deep": too_deep}
    if not len(idx):
        reason = (f"too deep: more than {params.d_max * L_bp:.2f} m along the thighs in every "
                  f"direction (D_max {params.d_max:g} x thigh length {L_bp:.2f} m)"
                  if too_deep else "no room for the body on it")
        return [SeatFit(Check(False, (reason,), {"height_m": h}), counts=counts)]
    # exact distances for the legs (see _collisions); a point higher than every shank and
    # foot sample by more than their radius cannot decide a collision
    legs_top = max(_legs_top(pose_template(body, *leg, spacing_m=fit.sample_spacing_m), fit)
                   for leg in legs) + h
    R = _rotations(every.angle[idx])
    fwd, left = R[:, :, 0], R[:, :, 1]
    XB, Y0 = every.xb[idx], every.y0[idx]
    n_h = len(idx)
    fail = {"legs": 0, "support": 0, "deep": 0, "observed": 0, "feet": 0, "collision": 0}
    group_hits = np.zeros(len(GROUPS), dtype=np.int64)
    found = []  # per leg pose, its valid placements' evaluation
    for li, leg in enumerate(legs):
        up_tmpl = pose_template(body, *leg, spacing_m=fit.sample_spacing_m)
        bx = up_tmpl.sites["buttock_rear"][0]
        t = (XB - bx)[:, None] * fwd + Y0[:, None] * left + (h - up_tmpl.seat_z_m) * UP
        leg_key = (*seat_key, leg)
        # what no parameter decides per placement: the legs' collisions, the seat's
        # support under the thighs, the feet over seen-free floor

        def legs_stage(rows, tmpl=up_tmpl, t=t):
            low, groups = _collisions(tmpl, R[rows], t[rows], dist, fit, LOWER_GROUPS,
                                      seat_h=h, exact=near.exact(legs_top))
            return (low.sum(axis=1), _group_any(low, groups),
                    *_seat_support(tmpl, R[rows], t[rows], support, lo, cell, space, fit, L_bp,
                                   hb), _feet_free(tmpl, R[rows], t[rows], space))

        n_low, low_any, frac, observed, rear_frac, extent, feet_free = _per_placement(
            cache, "fit-legs", leg_key, n_all, idx, legs_stage)
        # the paper's D_min: the seat carries at least D_min of the observed footprint and
        # reaches D_min of the thigh length under both thighs, with both buttocks on it
        supported = (frac >= params.d_min) & (rear_frac >= fit.min_buttock_support) \
            & (extent >= params.d_min * L_bp - 1e-9)
        # the paper's D_max: the seat is no deeper than D_max thigh lengths (a bed is)
        deep = np.zeros(n_h, dtype=bool)
        if supported.any():
            si = np.flatnonzero(supported)
            deep_support, deep_parts, deep_width = near.deep()
            reach = params.d_max * L_bp

            def depth_stage(rows, tmpl=up_tmpl, t=t, si=si, reach=reach, grid=deep_support,
                            parts=deep_parts):
                r = si[rows]
                # the length of the support under the buttocks, looked for up to D_max
                # thigh lengths behind them; and the deep surface's part under them
                under = _place(R[r], t[r], np.array([[tmpl.sites["buttock_rear"][0] +
                                                      L_bp / 6, 0.0, 0.0]]))[:, 0, :2]
                return (_support_depth(tmpl, R[r], t[r], grid, lo, cell, fit, L_bp, hb,
                                       reach), _lookup2d(parts, lo[:2], cell, under))

            depth, part = _per_placement(cache, "fit-depth", (*leg_key, reach), n_all, idx[si],
                                         depth_stage)
            deep[si] = depth > reach + 1e-9
            # a surface that is deeper than D_max thigh lengths in every direction somewhere
            # (a bed, a pillow or a notch beside the agent notwithstanding)
            deep[si] |= deep_width[part] > reach + 1e-9
        supported &= ~deep
        seen = observed >= fit.min_observed
        base = (n_low <= fit.max_colliding_samples) & supported & seen & ~feet_free
        # the upper body may lean back (up to gamma) to stay out of a backrest's way: here
        # only the least recline that is free counts (the backs of the placements at the
        # chosen places are swept over every recline below, in _sweep_reclines)
        upper_free = np.zeros((n_h, len(reclines)), dtype=bool)
        n_up_best = np.full(n_h, np.iinfo(np.int64).max)
        up_hits = np.zeros((n_h, len(GROUPS)), dtype=bool)
        todo = np.flatnonzero(base)
        for k, rec in enumerate(reclines):
            if not len(todo):
                break
            n_up, up_any = _upper(cache, leg_key, n_all, idx[todo], body, leg, rec, R[todo],
                                  t[todo], dist, fit, h)
            ok = n_low[todo] + n_up <= fit.max_colliding_samples
            upper_free[todo, k] = ok
            better = n_up < n_up_best[todo]
            n_up_best[todo[better]] = n_up[better]
            up_hits[todo[better]] = up_any[better]
            todo = todo[~ok]
        free_any = upper_free.any(axis=1)
        valid = base & free_any
        # why each placement failed, the first test it fails in this order
        low_hit = n_low > fit.max_colliding_samples
        fail["legs"] += int(low_hit.sum())
        rest = ~low_hit
        fail["support"] += int((rest & ~supported & ~deep).sum())
        fail["deep"] += int((rest & deep).sum())
        rest &= supported
        fail["observed"] += int((rest & ~seen).sum())
        rest &= seen
        fail["feet"] += int((rest & feet_free).sum())
        rest &= ~feet_free
        collides = low_hit | (rest & ~free_any)
        fail["collision"] += int((rest & ~free_any).sum())
        group_hits += (low_any | up_hits)[collides].sum(axis=0)
        vi = np.flatnonzero(valid)
        if not len(vi):
            continue
        first = np.argmax(upper_free[vi], axis=1)  # smallest recline that fits
        unknown = np.ones(len(vi))
        if space is not None:
            for k in np.unique(first):
                sel = np.flatnonzero(first == k)
                tmpl = pose_template(body, *leg, reclines[k], spacing_m=fit.sample_spacing_m)

                def unknown_stage(rows, tmpl=tmpl, at=vi[sel], t=t):
                    pts = _group_samples(tmpl, COLLISION_GROUPS)[0]
                    r = at[rows]
                    st = space.classify(_place(R[r], t[r], pts).reshape(-1, 3))
                    return ((st.reshape(len(r), -1) == UNKNOWN).mean(axis=1),)

                unknown[sel] = _per_placement(cache, "fit-unknown", (*leg_key, float(reclines[k])),
                                              n_all, idx[vi[sel]], unknown_stage)[0]
        score = frac[vi] * (0.5 + 0.5 * observed[vi]) * (1 - 0.5 * unknown)
        seat_xy = (np.einsum("hij,j->hi", R[vi], up_tmpl.sites["seat_contact"]) + t[vi])[:, :2]
        found.append({"score": score, "leg": np.full(len(vi), li), "i": vi, "seat_xy": seat_xy,
                      "t": t[vi], "support": frac[vi], "observed": observed[vi],
                      "unknown": unknown, "recline_index": first, "n_low": n_low[vi]})
    counts.update(fail)
    counts.update({f"collide_{g}": int(group_hits[i]) for i, g in enumerate(GROUPS)
                   if group_hits[i]})
    counts["n_hypotheses"] = n_h * len(legs)
    n_found = sum(len(f["i"]) for f in found)
    counts["n_valid"] = n_found
    if not n_found:
        return [SeatFit(Check(False, (_why_not(fail, group_hits, params, n_h * len(legs)),),
                              {"height_m": h}), counts=counts)]
    found = {k: np.concatenate([f[k] for f in found]) for k in found[0]}
    order = np.argsort(-found["score"], kind="stable")          # best first, then found
    found = {k: v[order] for k, v in found.items()}
    entries = {}

    def entry(p):
        """The evaluation of the p-th best valid placement (kept: the back's search
        adds to it)."""
        if p not in entries:
            i, leg = int(found["i"][p]), legs[int(found["leg"][p])]
            entries[p] = {
                "score": float(found["score"][p]), "leg": leg, "at": int(idx[i]),
                "R": R[i], "t": found["t"][p], "seat_xy": found["seat_xy"][p],
                "places": max(1, int(float(every.width[idx[i]]) // hb))
                if params.multi_seat else 1,
                "support": float(found["support"][p]), "observed": float(found["observed"][p]),
                "unknown": float(found["unknown"][p]),
                "recline_index": int(found["recline_index"][p]),
                "n_low": int(found["n_low"][p])}
        return entries[p]

    memo = (cache, seat_key, n_all)
    out = []
    for p in _places(found["seat_xy"], hb, fit.max_places):
        e = entry(p)
        # the back is searched among the placements at this place
        here = [entry(q) for q in np.flatnonzero(_apart(found["seat_xy"], e["seat_xy"]) < hb / 2)]
        tmpl = pose_template(body, *e["leg"], reclines[e["recline_index"]],
                             spacing_m=fit.sample_spacing_m)
        width, depth = float(every.width[e["at"]]), float(every.depth[e["at"]])
        _sweep_reclines(here, reclines, dist, body, fit, h, memo)
        back = _fit_back(here, reclines, near, space, body, params, fit, h, memo)
        values = {"height_m": h, "support": e["support"], "observed": e["observed"],
                  "unknown": e["unknown"], "places": e["places"], "width_m": width,
                  "depth_m": depth}
        out.append(SeatFit(Check(True, (), values), e["score"], _a2w(e["R"], e["t"]), tmpl,
                           e["R"][:, 0].copy(), e["support"], e["observed"], e["unknown"],
                           e["places"], width, depth, back, counts))
    return out


def _upper(cache, leg_key, n_all, at, body, leg, rec, R, t, dist, fit, h):
    """Per placement (``R``, ``t``; ``at`` in the seat's placements): the upper body's
    colliding samples at recline ``rec``, and which groups collide."""
    tmpl = pose_template(body, *leg, rec, spacing_m=fit.sample_spacing_m)

    def upper_stage(rows):
        up, groups = _collisions(tmpl, R[rows], t[rows], dist, fit, UPPER_GROUPS, seat_h=h)
        return up.sum(axis=1), _group_any(up, groups)

    return _per_placement(cache, "fit-upper", (*leg_key, float(rec)), n_all, at, upper_stage)


def _apart(xy, p):
    """(N,) distances of (N, 2) points from the point ``p``."""
    dx, dy = xy[:, 0] - p[0], xy[:, 1] - p[1]
    return np.sqrt(dx * dx + dy * dy)


class _RowMemo:
    """One stage's results for every placement of a seat (:class:`_Placements`), filled
    in as parameter sets ask for them: the stage's arrays over all placements and which
    rows are done."""

    def __init__(self, n):
        self.done = np.zeros(n, dtype=bool)
        self.arrays = None

    def get(self, idx, compute):
        """``compute(rows)`` for the placements ``idx`` (``rows`` index ``idx``): the
        rows already done are looked up, the others computed and kept."""
        miss = np.flatnonzero(~self.done[idx])
        if not len(miss):
            return tuple(a[idx] for a in self.arrays)
        block = compute(miss)
        if self.arrays is None:
            self.arrays = tuple(np.zeros((len(self.done), *a.shape[1:]), dtype=a.dtype)
                                for a in block)
        at = idx[miss]
        for full, a in zip(self.arrays, block, strict=True):
            full[at] = a
        self.done[at] = True
        if len(miss) == len(idx):
            return block
        return tuple(a[idx] for a in self.arrays)


def _per_placement(cache, stage, key, n, idx, compute):
    """``compute(rows)``, a tuple of arrays whose first axis runs over ``rows`` (indices
    into ``idx``, the placements asked for, of the seat's ``n``).

    Each placement's rows depend on it alone, so with ``cache`` (the detection's cache) a
    placement already evaluated under another parameter set, for the same seat (``key``)
    and stage, is looked up, not evaluated again.
    """
    if cache is None:
        return compute(np.arange(len(idx)))
    return _kept(cache, (stage, *key), lambda: _RowMemo(n)).get(idx, compute)


def _kept(store, key, make):
    """``store[key]``, made by ``make()`` on first use (``store`` None: made, not kept)."""
    if store is None:
        return make()
    hit = store.get(key)
    if hit is None:
        hit = store[key] = make()
    return hit


def _sweep_reclines(entries, reclines, dist, body, fit, h, memo):
    """Per placement (an entry of ``found`` that has none yet): the gaps behind its
    back-contact rows at each recline (``gaps``, ``contacts``) and whether the upper body
    is free there (``free``), for the back's search. ``memo``: (cache, seat key, number
    of the seat's placements), see _per_placement.

    Freedom is tested only where it can matter: below the least free recline (the
    search's ``recline_index``) the body collided, at it it is free, and a recline whose
    back touches nothing, or tips over, is no option for :func:`_back_option` anyway.
    """
    cache, seat_key, n_all = memo
    todo = [e for e in entries if "free" not in e]
    legs = {}
    for e in todo:
        legs.setdefault(e["leg"], []).append(e)
    thr = fit.contact_m / 2 + 0.005
    for leg, group in legs.items():
        R = np.stack([e["R"] for e in group])
        t = np.stack([e["t"] for e in group])
        at = np.array([e["at"] for e in group], dtype=np.int64)
        n_low = np.array([e["n_low"] for e in group])
        first = np.array([e["recline_index"] for e in group])
        gaps = np.full((len(group), len(reclines), fit.back_rows, fit.back_cols), np.inf,
                       dtype=np.float32)
        for k, rec in enumerate(reclines):
            tmpl = pose_template(body, *leg, rec, spacing_m=fit.sample_spacing_m)

            def gaps_stage(rows, tmpl=tmpl, R=R, t=t):
                grid, n_out = _back_grid(tmpl, body, fit)
                # touching: a surface behind the back within contact_m (probed from half
                # of that behind it, so that an edge below or beside the row does not count)
                probe = grid.reshape(-1, 3) + n_out * (fit.contact_m / 2)
                return (dist.distance(_place(R[rows], t[rows], probe).reshape(-1, 3)).reshape(
                    len(rows), fit.back_rows, fit.back_cols).astype(np.float32),)

            gaps[:, k] = _per_placement(cache, "fit-gaps", (*seat_key, leg, float(rec)), n_all,
                                        at, gaps_stage)[0]
        contacts = gaps <= thr
        held = _held(contacts)
        tips = _tips_over(held, reclines, fit)
        ks = np.arange(len(reclines))[None, :]
        free = ks == first[:, None]
        need = (ks > first[:, None]) & held.any(axis=-1) & ~tips
        for k in np.flatnonzero(need.any(axis=0)):
            rows = np.flatnonzero(need[:, k])
            n_up, _ = _upper(cache, (*seat_key, leg), n_all, at[rows], body, leg, reclines[k],
                             R[rows], t[rows], dist, fit, h)
            free[rows, k] = n_low[rows] + n_up <= fit.max_colliding_samples
        for j, e in enumerate(group):
            e["free"], e["gaps"], e["contacts"] = free[j], gaps[j], contacts[j]


def _places(seat_xy, spacing_m, at_most):
    """Positions (into ``seat_xy``, (N, 2), best first) of the best placements at least
    ``spacing_m`` apart, best first: each the best one far enough from those before."""
    chosen = []
    far = np.ones(len(seat_xy), dtype=bool)
    while len(chosen) < at_most:
        p = int(np.argmax(far))
        if not far[p]:
            break
        chosen.append(p)
        far &= _apart(seat_xy, seat_xy[p]) >= spacing_m
    return chosen


def _a2w(R, t):
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, t
    return out


@dataclass(frozen=True, eq=False)
class _Placements:
    """Every placement the fit may try on one seat, whatever D_max and ``multi_seat``
    say: (H,) facing angle, lateral y0, buttocks' rear x_b, and the depth and width of
    the strip each lies in; (S,) depth and width of every strip that holds enough of the
    seat. A parameter set tries a subset (:meth:`select`): a sweep's sets share the
    placements and every result kept per placement."""

    angle: np.ndarray
    y0: np.ndarray
    xb: np.ndarray
    depth: np.ndarray
    width: np.ndarray
    strip_depth: np.ndarray
    strip_width: np.ndarray

    def select(self, params, L_bp, hb):
        """The placements ``params`` tries (indices, in order) and how many strips it
        finds deeper than D_max thigh lengths."""
        facing_ok = params.multi_seat | ~(self.width > params.d_max * hb)
        strip_ok = params.multi_seat | ~(self.strip_width > params.d_max * hb)
        too_deep = int((strip_ok & (self.strip_depth > params.d_max * L_bp)).sum())
        idx = np.flatnonzero(facing_ok & ~(self.depth > params.d_max * L_bp))
        return idx, too_deep


def _placements(cand, fit, knee_slack_m, extra_facings, L_bp, hb):
    """The :class:`_Placements` of a seat.

    Per facing the seat's points are cut into strips one hip breadth wide; in each strip
    the agent sits anywhere from as far back as its knees allow (its knees at most
    ``knee_slack_m`` behind the front edge) to as far forward as its buttocks stay on the
    seat.
    """
    angles = _facing_angles(cand, fit.facings, extra_facings)
    cxy = cand.points_world[:, :2]
    sub = cxy[::max(1, len(cxy) // 3000)]
    hyps, strips_dw = [], []
    slack = knee_slack_m if np.isfinite(knee_slack_m) else 10.0
    for ang in angles:
        f = np.array([np.cos(ang), np.sin(ang)])
        a, b = sub @ f, sub @ np.array([-f[1], f[0]])
        b0, b1 = quantiles(b, (0.02, 0.98))
        width = float(b1 - b0)
        if width <= hb:
            lats = np.array([(b0 + b1) / 2])
        else:
            n = min(fit.max_lateral_positions,
                    int(np.floor((width - hb) / fit.lateral_step_m)) + 1)
            lats = np.linspace(b0 + hb / 2, b1 - hb / 2, max(n, 1))
        strips = np.abs(b[None, :] - lats[:, None]) <= hb / 2
        fronts, rears = _masked_quantiles(a, strips, (0.98, 0.02))
        for y0, n_in, a_f, a_r in zip(lats, strips.sum(axis=1), fronts, rears, strict=True):
            if n_in < 5:
                continue
            depth = float(a_f - a_r)
            strips_dw.append((depth, width))
            x_lo = max(min(a_f - L_bp - slack, a_r), a_r - 0.1) - 0.02
            x_hi = max(a_f - L_bp + 0.10, a_r + 0.15)
            n_x = int(np.floor((x_hi - x_lo) / fit.depth_step_m)) + 1
            for x_b in np.linspace(x_lo, x_hi, max(2, min(n_x, fit.max_depth_positions))):
                hyps.append((float(ang), float(y0), float(x_b), depth, width))
    cols = np.array(hyps, dtype=np.float64).reshape(-1, 5).T
    dw = np.array(strips_dw, dtype=np.float64).reshape(-1, 2).T
    return _Placements(*(np.ascontiguousarray(c) for c in cols), *dw)


def _masked_quantiles(values, masks, qs):
    """``np.quantile(values[m], q)`` (its default, linear method) for every row ``m`` of
    ``masks`` (L, N) and every q, to the bit: a tuple of (L,) arrays (NaN for an empty
    row). One partition per row: a few strips of a few thousand values each."""
    out = tuple(np.full(len(masks), np.nan) for _ in qs)
    for k, m in enumerate(masks):
        v = np.compress(m, values)
        if len(v):
            for o, val in zip(out, quantiles(v, qs), strict=True):
                o[k] = val
    return out


def _seat_support(tmpl, R, t, support, lo, cell, space, fit, L_bp, hb):
    """Per placement, how well the seat holds the buttocks and thighs.

    The footprint (buttocks' rear to the backs of the knees, one hip breadth across) is
    a grid of cells, each supported (upward-facing surface at seat height), seen
    unsupported (free, or a surface that is not a seat top) or not observed.

    Returns
    -------
    frac : (H,) supported share of the observed cells
    observed : (H,) observed share of the cells
    rear : (H,) supported share of the observed cells under the buttocks (the rear third),
        the worse of the left and right half: both sitting bones need support
    extent : (H,) how far the support reaches along the thighs (the worse half), or its
        width across the hips scaled to the thigh length if that is the tighter (metres
        of thigh length): both must reach D_min
    """
    bx = tmpl.sites["buttock_rear"][0]
    n_x = max(2, int(round(L_bp / fit.support_cell_m)))
    n_y = max(2, 2 * int(round(hb / fit.support_cell_m / 2)))
    fx = np.linspace(bx + fit.support_cell_m / 2, bx + L_bp - fit.support_cell_m / 2, n_x)
    fy = np.linspace(-hb / 2 + fit.support_cell_m / 2, hb / 2 - fit.support_cell_m / 2, n_y)
    fp = np.stack(np.meshgrid(fx, fy, indexing="ij"), axis=-1).reshape(-1, 2)
    W = _place(R, t, np.c_[fp, np.full(len(fp), tmpl.seat_z_m - 0.02)])
    sup = _lookup2d(support, lo[:2], cell, W[..., :2])
    seen_not = np.zeros_like(sup)
    if space is not None and (~sup).any():
        # free space, or a surface that is not a seat top (an upright face)
        seen_not[~sup] = space.classify(W[~sup]) != UNKNOWN
    n_s, n_f = sup.sum(axis=1), seen_not.sum(axis=1)
    frac = np.where(n_s + n_f > 0, n_s / np.maximum(n_s + n_f, 1), 0.0)
    g_s = sup.reshape(len(sup), n_x, n_y)
    g_n = seen_not.reshape(len(sup), n_x, n_y)
    rear_rows = max(1, n_x // 3)
    rear, extent = [], []
    for half in (slice(0, n_y // 2), slice(n_y // 2, n_y)):
        bs = g_s[:, :rear_rows, half].sum(axis=(1, 2))
        bn = g_n[:, :rear_rows, half].sum(axis=(1, 2))
        rear.append(np.where(bs + bn > 0, bs / np.maximum(bs + bn, 1), 0.0))
        extent.append(_span(g_s[:, :, half].any(axis=2)) * (L_bp / n_x))
    # across the hips: the median supported width of the rows that have support
    per_row = np.sort(g_s.sum(axis=2), axis=1)       # zeros (rows without support) first
    k = (per_row > 0).sum(axis=1)
    pick = np.clip(n_x - k + k // 2, 0, n_x - 1)        # the median of the non-zero rows
    width = np.where(k > 0, per_row[np.arange(len(per_row)), pick], 0) * (hb / n_y)
    return (frac, (n_s + n_f) / sup.shape[1], np.minimum(*rear),
            np.minimum(np.minimum(*extent), width * (L_bp / hb)))


def _support_depth(tmpl, R, t, support, lo, cell, fit, L_bp, hb, reach_m):
    """Per placement, the length of the support the buttocks rest on, along the thighs.

    Along the agent's facing, in a strip half a hip breadth wide under its middle, the
    rows of supported cells are followed from the buttocks forwards and backwards (a
    one-row gap is bridged) up to ``reach_m`` behind the buttocks: a seat ends where the
    thighs leave it, a bed goes on behind the agent.
    """
    step = fit.support_cell_m
    bx = tmpl.sites["buttock_rear"][0]
    xs = np.arange(bx - reach_m, bx + L_bp + 0.1 + 1e-9, step)
    ys = np.linspace(-hb / 4, hb / 4, 5)
    grid = np.stack(np.meshgrid(xs, ys, indexing="ij"), axis=-1).reshape(-1, 2)
    W = _place(R, t, np.c_[grid, np.zeros(len(grid))])
    rows = _lookup2d(support, lo[:2], cell, W[..., :2]).reshape(len(R), len(xs), len(ys))
    row_ok = rows.mean(axis=2) >= 0.5
    # bridge one-row gaps
    row_ok[:, 1:-1] |= row_ok[:, :-2] & row_ok[:, 2:]
    start = int(np.searchsorted(xs, bx + L_bp / 6))
    n = row_ok.shape[1]
    idx = np.arange(n)
    # the last unsupported row at or before the start, the first one after it
    last_gap = np.maximum.accumulate(np.where(~row_ok, idx, -1), axis=1)[:, start]
    next_gap = n - 1 - np.maximum.accumulate(np.where(~row_ok[:, ::-1], idx, -1),
                                             axis=1)[:, n - 1 - start]
    return np.where(row_ok[:, start], (next_gap - last_gap - 1) * step, 0.0)


def _span(mask):
    """(H,) number of cells from the first to the last True of each row (0 if none)."""
    any_ = mask.any(axis=1)
    first = np.argmax(mask, axis=1)
    last = mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)
    return np.where(any_, last - first + 1, 0)


def _feet_free(tmpl, R, t, space):
    """Per placement: is the floor under both heels, or under both toes, seen empty?"""
    if space is None:
        return np.zeros(len(R), dtype=bool)
    feet = np.stack([tmpl.sites[n] for n in ("heel_l", "heel_r", "foot_l", "foot_r")])
    Wf = _place(R, t, feet)
    Wf[..., 2] = 0.0
    st = space.classify(Wf.reshape(-1, 3)).reshape(len(R), -1)
    return (st[:, :2] == FREE).all(axis=1) | (st[:, 2:] == FREE).all(axis=1)


def _legs_top(tmpl, fit):
    """Highest reach of the shanks' and feet's capsules above the seat (agent frame):
    their radius, or the least core of a leg's collision (see _collisions) if larger."""
    legs = tmpl.group_mask(("shank", "foot"))
    reach = np.maximum(tmpl.radius_m[legs], fit.sample_spacing_m / 2 + 1e-3)
    return float(np.max(tmpl.samples[legs, 2] + reach) - tmpl.seat_z_m)


def _group_any(hit, group):
    """(H, len(GROUPS)) bool: some sample of each group collides, of (H, S) ``hit`` and
    the (S,) group of each sample."""
    out = np.zeros((len(hit), len(GROUPS)), dtype=bool)
    for g in np.unique(group):
        out[:, g] = hit[:, group == g].any(axis=1)
    return out


def _group_samples(tmpl, groups):
    """A template's samples of some groups: points, radii, groups, and which are legs
    (shank, foot) and which rest on the seat; kept on the (cached, immutable) template."""
    def make():
        mask = tmpl.group_mask(groups)
        grp = tmpl.group[mask]
        return (tmpl.samples[mask], tmpl.radius_m[mask], grp,
                np.isin(grp, [GROUPS.index("shank"), GROUPS.index("foot")]),
                np.isin(grp, [GROUPS.index(g) for g in SEAT_GROUPS]))

    return _kept(tmpl.__dict__.setdefault("_group_samples", {}), tuple(groups), make)


def _collisions(tmpl, R, t, dist, fit, groups=COLLISION_GROUPS, seat_h=None, exact=None):
    """(H, S) bool: sample s of placement h collides; and the (S,) group of each sample.

    With ``seat_h``, the buttocks and thighs rest on the seat: a surface at seat height
    (in the seat band) below them is what holds them, not an obstacle (on a seat above
    popliteal height the thighs slope down to the knees and press into it).
    """
    pts, rad, grp, legs, on_seat = _group_samples(tmpl, groups)
    tol = np.array([_tolerance(g, fit) for g in GROUPS])[grp]
    W = _place(R, t, pts)
    dd, near_z = dist.nearest_z(W.reshape(-1, 3))
    dd = dd.reshape(W.shape[:2])
    if exact is not None:
        # the voxel field is coarse: a shank crossing a thin surface (a mattress under a
        # pillow, a table top) can pass between voxel means; near ones get the true distance
        # however noisy the surface, one the leg's axis passes through collides: some
        # sample lies within half the sample spacing of it
        core = np.where(legs, np.maximum(rad - tol, fit.sample_spacing_m / 2 + 1e-3), rad - tol)
        # a sample already closer than its core collides whatever the exact distance
        close = legs[None, :] & (dd < (rad + dist.voxel_m)[None, :]) & (dd >= core[None, :])
        if close.any():
            near_w = np.compress(close.ravel(), W.reshape(-1, 3), axis=0)
            dd[close] = np.minimum(dd[close], exact.query(near_w, workers=1)[0])
        hit = dd < core[None, :]
    else:
        hit = dd < (rad - tol)[None, :]
    if seat_h is not None:
        if on_seat.any():
            nz = near_z.reshape(W.shape[:2])
            with np.errstate(invalid="ignore"):
                # the seat itself, not a surface below it (the mattress a pillow lies on)
                seat = (nz >= seat_h + fit.seat_band_m[0]) & (nz <= seat_h + fit.seat_band_m[1]) \
                    & (nz < W[..., 2])
            hit &= ~(seat & on_seat[None, :])
    return hit, grp


def _tolerance(group, fit):
    if group in SEAT_GROUPS:
        return fit.tol_seat_m
    if group in ("shank", "foot"):
        return fit.tol_legs_m
    if group == "trunk":
        return fit.tol_trunk_m
    return fit.tol_head_m


def _why_not(fail, group_hits, params, n):
    """Why the placements failed, in one sentence: the test that failed the placements
    which passed the most tests (in the order legs, support, observed, feet, upper body)."""
    kind = [k for k in fail if fail[k]][-1]
    if kind in ("legs", "collision"):
        groups = [GROUPS[i] for i in np.argsort(-group_hits, kind="stable") if group_hits[i]][:2]
        return (f"no room for the body: {fail[kind]} of {n} placements collide "
                f"(mostly the {' and '.join(groups)})")
    if kind == "support":
        return (f"not enough support: the seat carries less than D_min {params.d_min:g} of the "
                f"buttocks and thighs in {fail[kind]} of {n} placements")
    if kind == "deep":
        return (f"too deep: the surface goes on more than D_max {params.d_max:g} thigh lengths "
                f"along the thighs, as a bed's does ({fail[kind]} of {n} placements)")
    if kind == "observed":
        return (f"seat not observed: under the buttocks and thighs less than half the seat was "
                f"seen ({fail[kind]} of {n} placements)")
    return f"feet over empty space: the floor under the feet is seen empty ({fail[kind]} of {n})"


def _back_grid(tmpl, body, fit):
    """(R, C, 3) back-contact samples and the (3,) outward back normal (agent frame).

    The back-contact segment runs on the back surface from the sacrum (``sacrum_height``
    of the sitting height above the seat, the lowest part of the back a backrest meets
    above the buttocks) to the shoulder blades (``back_upper``). Kept on the (cached,
    immutable) template.
    """
    def make():
        grid, n_out = _back_grid_of(tmpl, body, fit)
        grid.setflags(write=False)
        n_out.setflags(write=False)
        return grid, n_out

    return _kept(tmpl.__dict__.setdefault("_back_grid", {}),
                 (id(body), fit.back_rows, fit.back_cols, fit.sacrum_height), make)


def _back_grid_of(tmpl, body, fit):
    d = body.dimensions
    rear, lumbar, upper = (tmpl.joints["buttock_rear"], tmpl.sites["back_lower"],
                           tmpl.sites["back_upper"])
    # rear is at hip height, lumbar above it, both on the back surface
    f = (fit.sacrum_height * d.sitting_height_m - d.hip_height_sitting_m) / max(
        float(np.linalg.norm(lumbar - rear)), 1e-6)
    lower = rear + f * (lumbar - rear)
    t = np.linspace(0.0, 1.0, fit.back_rows)[:, None, None]
    half = 0.4 * body.dimensions.shoulder_breadth_m
    y = np.linspace(-half, half, fit.back_cols)[None, :, None] * np.array([0.0, 1.0, 0.0])
    grid = lower + t * (upper - lower) + y
    u = (upper - lower) / np.linalg.norm(upper - lower)
    n_out = np.cross(u, np.array([0.0, 1.0, 0.0]))
    return grid, n_out / np.linalg.norm(n_out)


def _fit_back(found, reclines, near, space, body, params, fit, h, memo):
    """The back support of the best placement that leans on something.

    Among all collision-free (placement, recline) pairs of the f1 placements, those holding
    nearly the most rows of the back compete: the one squarest to its support wins, then
    the one reclined least; its rows are then classified supported, free or unknown.
    What does not depend on D_min and D_max is kept per placement and recline in the
    cache of ``memo`` (see _sweep_reclines).
    """
    e, k = _back_option(found, reclines, fit)
    tmpl = pose_template(body, *e["leg"], reclines[k], spacing_m=fit.sample_spacing_m)
    contact = e["contacts"][k]
    R, t, places = e["R"], e["t"], e["places"]
    cache, seat_key, _ = memo
    kept = _kept(cache, ("fit-back", *seat_key, e["leg"], e["at"], float(reclines[k])), dict)
    a2w = _a2w(R, t)
    grid, n_out = _back_grid(tmpl, body, fit)
    Wg = grid @ R.T + t
    n_world = R @ n_out
    rows = np.full(fit.back_rows, ROW_UNKNOWN)
    row_contact = _held(contact)
    rows[row_contact] = ROW_SUPPORTED
    if space is not None:
        if "seen" not in kept:
            offs = np.arange(0.0, fit.reach_m + 1e-9, 0.04)
            layers = Wg[:, :, None, :] + offs[None, None, :, None] * n_world
            st = space.classify(layers.reshape(-1, 3)).reshape(fit.back_rows, -1)
            # a row the sensor saw through (most of the space behind it empty) holds nothing
            kept["seen"] = (st == FREE).mean(axis=1) >= 0.5
        rows[~row_contact & kept["seen"]] = ROW_FREE
    filled = _fill_gaps(rows, fit.slat_gap_m, np.linalg.norm(grid[-1, 0] - grid[0, 0]))
    # upright, a backrest that holds the lower half of the back (a lumbar backrest) or its
    # upper half (above a gap over the seat) holds the trunk; leaning back farther, the
    # whole back is judged
    upright = tmpl.recline_deg <= fit.upright_deg + 1e-9
    judged = filled
    if upright:
        halves = (filled[: len(filled) // 2], filled[len(filled) // 2:])
        judged = max(halves, key=_held_share)
    n_s = int((judged == ROW_SUPPORTED).sum())
    n_f = int((judged == ROW_FREE).sum())
    support = _held_share(judged)
    observed = (n_s + n_f) / len(judged)
    reasons = []
    height = width = top = float("nan")
    back_rows = np.zeros(0, dtype=np.int64)
    d = body.dimensions
    gamma = params.gamma_deg
    if n_s == 0:
        if n_f == 0:
            reasons.append("backrest not observed: the space behind the back is out of view "
                           "or occluded")
        else:
            reasons.append(f"no backrest: nothing behind the back within reach in the "
                           f"observed {n_f} of {len(rows)} rows (reclined up to gamma "
                           f"{gamma:g} deg)")
    else:
        if support < params.d_min:
            part = "either half of the back" if upright else "the back"
            reasons.append(f"backrest too small: it holds {support:.0%} of the observed "
                           f"rows of {part} (sacrum to shoulder blades), less than D_min "
                           f"{params.d_min:g}")
        if "frame" not in kept:
            kept["frame"] = _back_frame(Wg, R, n_world, near, h)
        height, width, top, back_rows, depth = _surface_extent(
            kept["frame"], Wg, contact, near.dist, near.rows, body, params, places)
        h_max = params.d_max * d.acromion_height_sitting_m
        w_max = params.d_max * d.shoulder_breadth_m * places
        depth_max = params.d_max * d.buttock_popliteal_length_m
        if depth > depth_max:
            reasons.append(f"no backrest: the surface behind the back goes on {depth:.2f} m "
                           f"behind it at its top, more than D_max {params.d_max:g} x thigh "
                           f"length ({depth_max:.2f} m): the side of a bed or a table")
        elif not height <= h_max:
            reasons.append(f"backrest too tall: the surface behind the back rises more than "
                           f"{h_max:.2f} m above the seat (D_max {params.d_max:g} x back "
                           f"height {d.acromion_height_sitting_m:.2f} m): a wall, not a backrest")
        elif not width <= w_max:
            reasons.append(f"backrest too wide: the surface behind the back is wider than "
                           f"{w_max:.2f} m (D_max {params.d_max:g} x shoulder breadth "
                           f"{d.shoulder_breadth_m:.2f} m x {places} place(s))")
    check = Check(not reasons, tuple(reasons), {"support": support, "observed": observed,
                                                "rows": rows.tolist(),
                                                "recline_deg": tmpl.recline_deg})
    return BackFit(check, tmpl.recline_deg, rows, support, observed, height, width, top,
                   back_rows, a2w, tmpl)


def _back_option(found, reclines, fit):
    """The (placement, recline index) whose back leans on something best.

    Among all collision-free (placement, recline) pairs, those holding nearly the most
    rows of the back (within two) compete: the squarest to its support wins, then the
    least reclined, the most rows held, the best seat score, the first found. Where
    nothing holds the back: the best seat, upright as it fits.
    """
    free = np.stack([e["free"] for e in found])                 # (F, K)
    contact = np.stack([e["contacts"] for e in found])          # (F, K, R, C)
    gaps = np.stack([e["gaps"] for e in found])
    held = _held(contact)                                       # (F, K, R)
    n_held = held.sum(axis=-1)
    ok = free & ~_tips_over(held, reclines, fit) & (n_held > 0)
    if not ok.any():
        return found[0], found[0]["recline_index"]
    near = ok & (n_held >= n_held[ok].max() - 2)
    f_i, k_i = np.nonzero(near)                                 # placement order, then recline
    sq = _squareness(contact[f_i, k_i], gaps[f_i, k_i], held[f_i, k_i])
    score = np.array([found[f]["score"] for f in f_i])
    best = np.lexsort((-score, -n_held[f_i, k_i], reclines[k_i] * 1.0, -sq))[0]
    return found[f_i[best]], int(k_i[best])


def _tips_over(held, reclines, fit):
    """(P, K) bool of (P, K, R) held rows at K reclines: leaning back farther than
    ``upright_deg``, a trunk held only below the middle of its back tips over."""
    rec = np.asarray(reclines, dtype=np.float64)[None, :]
    return (rec > fit.upright_deg) & ~held[..., held.shape[-1] // 2:].any(axis=-1)


def _held(contact):
    """(..., R) bool: rows of the back held across their middle, of (..., R, C) contacts.

    A row is held where it touches in its middle column, or on both sides of it: a
    surface that touches only one edge of the back (a wall or a bed's side at an angle)
    does not hold it.
    """
    c = contact.shape[-1] // 2
    left, right = contact[..., :c].any(axis=-1), contact[..., c + 1:].any(axis=-1)
    middle = contact[..., c] if contact.shape[-1] % 2 else np.zeros(contact.shape[:-1], bool)
    return middle | (left & right)


def _squareness(contact, gaps, held):
    """(N,) minus the difference (m, to 1 cm) between the gaps behind the left and the
    right side of the back in the held rows, of (N, R, C) contacts and gaps and (N, R)
    held rows: 0 for a back square to its support."""
    half = contact.shape[-1] // 2
    sides = []
    for cols in (slice(0, half), slice(contact.shape[-1] - half, None)):
        use = contact[..., cols] & held[..., None]
        n = use.sum(axis=(1, 2))
        total = np.where(use, gaps[..., cols], 0.0).sum(axis=(1, 2))
        sides.append(np.where(n > 0, total / np.maximum(n, 1), 0.0))
    return -np.round(np.abs(sides[0] - sides[1]), 2)


def _held_share(rows):
    """Supported share of the observed rows (0 where none is observed)."""
    s, f = int((rows == ROW_SUPPORTED).sum()), int((rows == ROW_FREE).sum())
    return s / (s + f) if s + f else 0.0


def _fill_gaps(rows, gap_m, length_m):
    """Free rows between two supported rows, within ``gap_m``, count as supported."""
    out = rows.copy()
    sup = np.flatnonzero(rows == ROW_SUPPORTED)
    if len(sup) < 2:
        return out
    step = length_m / max(len(rows) - 1, 1)
    for a, b in zip(sup[:-1], sup[1:], strict=True):
        if b - a > 1 and (b - a - 1) * step <= gap_m + 1e-9:
            seg = out[a + 1:b]
            seg[seg == ROW_FREE] = ROW_SUPPORTED
    return out


def _row_width(comp, rows, cols):
    """Median width (cells) of the surface across the rows where it touches the back.

    Per touching row, the run of surface cells (gaps of up to two cells bridged: a
    closing with three cells) that holds the contact: the arms of an armchair or a sofa
    widen the surface only in the rows at their height, a wall widens every row.
    """
    # the closing of every row at once (outside the image is empty, as in ndimage's)
    dil = comp.copy()
    dil[:, 1:] |= comp[:, :-1]
    dil[:, :-1] |= comp[:, 1:]
    ero = dil.copy()
    ero[:, 1:] &= dil[:, :-1]
    ero[:, :-1] &= dil[:, 1:]
    ero[:, [0, -1]] = False
    line = comp | ero
    # the runs of each row, numbered through the image (a run never crosses a row)
    start = line.copy()
    start[:, 1:] &= ~line[:, :-1]
    run = np.cumsum(start.ravel()).reshape(line.shape) * line
    hit = run[rows, cols]
    keep = hit > 0
    if not keep.any():
        jj = np.nonzero(comp)[1]
        return int(jj.max() - jj.min() + 1)
    length = np.bincount(run.ravel())[hit[keep]]
    r = rows[keep]
    order = np.argsort(r, kind="stable")
    r, length = r[order], length[order]
    firsts = np.flatnonzero(np.r_[True, r[1:] != r[:-1]])
    return float(np.median(np.maximum.reduceat(length, firsts)))


def _no_surface():
    """What ``_surface_extent`` says where nothing touches the back."""
    return float("nan"), float("nan"), float("nan"), np.zeros(0, dtype=np.int64), 0.0


def _back_frame(Wg, R, n_world, near, h):
    """What :func:`_surface_extent` reads of a back whatever D_max is: the back's
    frame, the occupied voxels in it, and the points of the neighbourhood in the slab
    around the back's contact plane (not yet cut to D_max's height and width). None
    where nothing is occupied.
    """
    c = near.occupied_centres()
    if not len(c):
        return None
    origin = Wg[0].mean(axis=0)            # lumbar row, centre
    up_b = Wg[-1].mean(axis=0) - origin
    up_b /= np.linalg.norm(up_b)
    lat = R[:, 1]
    rel = c - origin
    back = np.r_[np.asarray(n_world, dtype=np.float64)[:2], 0.0]
    back /= max(np.linalg.norm(back), 1e-9)     # behind the back, level (it may recline)
    z_lumbar = origin[2] - h
    relp = near.points - origin
    sp = relp @ up_b + z_lumbar
    yp = relp @ lat
    npn = relp @ (-n_world)
    pre = np.flatnonzero((npn >= -0.05) & (npn <= 0.04) & (sp >= 0.08))
    return {"origin": origin, "up_b": up_b, "lat": lat, "z_lumbar": z_lumbar, "back": back,
            "h": h,
            "s": rel @ up_b, "y": rel @ lat,
            "n": rel @ (-n_world),           # positive: in front of the back (into the body)
            "dz": c[:, 2] - h, "behind": rel @ back,
            "pre": pre, "sp": sp[pre], "yp": yp[pre]}


def _surface_extent(frame, Wg, contact, dist, local_rows, body, params, places):
    """Top above the seat, width and depth at the top of the connected surface that
    touches the back (``frame``: :func:`_back_frame`).

    The occupied voxels in a slab around the back's contact plane are projected onto
    that plane (height along the back x width across it); the connected pieces that hold
    a contact make the surface. A curved part (a wingback's wings, a sofa's arms) leaves
    the slab within a few centimetres; a wall does not.
    """
    if frame is None:
        return _no_surface()
    d = body.dimensions
    origin, up_b, lat, z_lumbar = frame["origin"], frame["up_b"], frame["lat"], frame["z_lumbar"]
    s, y, n = frame["s"], frame["y"], frame["n"]
    cellm = dist.voxel_m
    s_top = params.d_max * d.acromion_height_sitting_m + 0.15
    half_w = params.d_max * d.shoulder_breadth_m * places / 2 + 0.15
    slab = (n >= -0.05) & (n <= 0.04) & (s + z_lumbar >= 0.08) & (s + z_lumbar <= s_top) \
        & (np.abs(y) <= half_w)
    if not slab.any():
        return _no_surface()
    si = np.floor((s[slab] + z_lumbar) / cellm).astype(np.int64)
    yi = np.floor((y[slab] + half_w) / cellm).astype(np.int64)
    shape = (int(np.ceil(s_top / cellm)) + 2, int(np.ceil(2 * half_w / cellm)) + 2)
    img = np.zeros(shape, dtype=bool)
    img[np.clip(si, 0, shape[0] - 1), np.clip(yi, 0, shape[1] - 1)] = True
    lab, _ = ndimage.label(img, structure=np.ones((3, 3)))
    pts = Wg[contact]
    if not len(pts):
        return _no_surface()
    rp = pts - origin
    ps = np.clip(np.floor((rp @ up_b + z_lumbar) / cellm).astype(np.int64), 0, shape[0] - 1)
    py = np.clip(np.floor((rp @ lat + half_w) / cellm).astype(np.int64), 0, shape[1] - 1)
    # the pieces within two cells of a contact
    mark = np.zeros(shape, dtype=bool)
    mark[ps, py] = True
    near = np.unique(lab[ndimage.binary_dilation(mark, structure=np.ones((5, 5), dtype=bool))])
    near = near[near > 0]
    if not len(near):
        return _no_surface()
    comp = np.isin(lab, near)
    ii, jj = np.nonzero(comp)
    height = (ii.max() + 1) * cellm
    width = _row_width(comp, ps, py) * cellm
    # the cloud's points on it
    sp, yp = frame["sp"], frame["yp"]
    inslab = (sp <= s_top) & (np.abs(yp) <= half_w)
    a_ = np.clip(np.floor(sp[inslab] / cellm).astype(np.int64), 0, shape[0] - 1)
    b_ = np.clip(np.floor((yp[inslab] + half_w) / cellm).astype(np.int64), 0, shape[1] - 1)
    on = comp[a_, b_]
    back_rows = np.sort(local_rows[frame["pre"][inslab][on]])
    top = float(frame["h"] + height)
    # how far the surface's top goes on behind the back: a sofa's back ends within a few
    # tens of centimetres, a bed's side or foot carries the mattress behind it
    back, dz, behind = frame["back"], frame["dz"], frame["behind"]
    near_top = (np.abs(y) <= d.shoulder_breadth_m / 2) & (behind >= -0.04) \
        & (dz >= height - 0.10) & (dz <= height + 0.10)
    k = np.unique(np.floor(np.maximum(behind[near_top], 0.0) / cellm).astype(np.int64))
    end = -1
    for b in k:                                # from the back on, gaps of two voxels bridged
        if b > end + 3:
            break
        end = b
    depth = (end + 1) * cellm
    # a run that reaches the edge of the neighbourhood goes on beyond it
    lo_g = dist.origin_m
    hi_g = dist.origin_m + np.asarray(dist.shape) * cellm
    with np.errstate(divide="ignore"):
        to_edge = np.where(back > 1e-6, (hi_g - origin) / back,
                           np.where(back < -1e-6, (lo_g - origin) / back, np.inf))
    if depth > 0 and depth >= float(np.min(to_edge[:2])) - 2 * cellm:
        depth = np.inf
    return float(height), float(width), top, back_rows, float(depth)
