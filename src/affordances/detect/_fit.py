"""The body-fit detector: Algorithm 1's outputs, decided by fitting the posed agent.

The same results as :func:`~affordances.detect.detect_in_environment` (P1, P2, one
:class:`Detection` per place to sit, a report per candidate), but each seat is decided by
:func:`affordances.models.fit_seat`: the seated body placed into the scan, its capsules
out of occupied space, its seat and feet supported, its back supported by whatever the
space behind it holds.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .._array import column_bounds
from ..geometry import PointIndex
from ..models import Check, FitParams, fit_seat, seat_candidates, sitting_kinematics
from ._algorithm import _memo
from ._result import (
    WITH_BACKREST,
    WITHOUT_BACKREST,
    AgentPose,
    Backrest,
    Detection,
    DetectionResult,
    PlaneReport,
    Seat,
)

__all__ = ["detect_fit_in_environment"]

UP = np.array([0.0, 0.0, 1.0])
MIN_SEAT_POINTS = 50
"""Least points of a seat's own surface under the fitted body."""


def _backrest_facings(env, cands, params, reach_m=0.45):
    """Per candidate, the horizontal normals (towards it) of upright planes close to it."""
    out = [[] for _ in cands]
    vertical = [p for p in env.planes if p.tilt_deg(UP) >= 90.0 - params.vertical_tol_deg]
    for k, c in enumerate(cands):
        centre = c.center
        lo, hi = column_bounds(c.points_world[:, :2])
        lo, hi = lo - reach_m, hi + reach_m
        for v in vertical:
            bc = v.box.center
            if not (np.all(bc[:2] >= lo) and np.all(bc[:2] <= hi)):
                continue
            n = v.normal - np.dot(v.normal, UP) * UP
            if np.linalg.norm(n) < 1e-6:
                continue
            n /= np.linalg.norm(n)
            if np.dot(n, centre - bc) < 0:
                n = -n
            out[k].append(n)
    return out


def detect_fit_in_environment(env, params, body, *, input_name=None, fit=None):
    """Find where the agent can sit by fitting its body into a segmented environment.

    Parameters
    ----------
    env : Environment
        From :func:`build_environment`; its observed space (``env.observed_space``) is
        derived from the cloud where the caller gave none.
    params : AffordanceParams
        The paper's alpha, beta, gamma, D_min, D_max keep their meaning (see
        :mod:`affordances.models._fit`).
    body : Body
    input_name : str, optional
    fit : FitParams, optional

    Returns
    -------
    DetectionResult
        ``detector == "fit"``; detections carry ``score``, ``evidence`` and ``volumes``.

    Examples
    --------
    >>> from affordances.cli._commands import demo_cloud        # doctest: +SKIP
    >>> from affordances.detect import build_environment, resolve_body
    >>> from affordances.models import AffordanceParams
    >>> env = build_environment(demo_cloud()[0])                 # doctest: +SKIP
    >>> r = detect_fit_in_environment(env, AffordanceParams(), resolve_body(None))  # doctest: +SKIP
    >>> r.affordances                                            # doctest: +SKIP
    {'sitting_without_backrest': True, 'sitting_with_backrest': True}
    """
    fit = fit or FitParams()
    t0 = time.perf_counter()
    space, space_kind = env.observed_space
    t1 = time.perf_counter()
    kin = sitting_kinematics(body, params.alpha_deg, params.beta_deg,
                             ankle_tol_deg=params.ankle_tol_deg)
    pts = env.points_world
    index = _memo(env, "fit-index", PointIndex, pts,
                  env.cloud.valid_index if env.cloud.is_organized else None)
    # the candidates and their backrest facings depend on the agent's height range and
    # the plane tolerances alone: a sweep's sets with the same alpha and beta share them
    heights = (kin.min_height_m, kin.max_height_m)
    cands = _memo(env, ("fit-candidates", heights, params.horizontal_tol_deg),
                  seat_candidates, env.planes, pts, heights,
                  horizontal_tol_deg=params.horizontal_tol_deg)
    facings = _memo(env, ("fit-facings", heights, params.horizontal_tol_deg,
                          params.vertical_tol_deg), _backrest_facings, env, cands, params)
    reports, detections, p1, p2 = [], [], [], []
    for cand, extra in zip(cands, facings, strict=True):
        fits = fit_seat(cand, pts, space, body, params, kin, fit=fit, extra_facings=extra,
                        index=index, noise_m=_noise(env, cand, space_kind), cache=env.cache)
        placed = [(sf, _rows_under(cand, sf, body)) for sf in fits if sf.ok]
        # the support map holds every surface at seat height: a place whose own seat
        # has hardly a point under the body stands on its neighbours (a rail, an arm)
        kept = [(sf, rows) for sf, rows in placed if len(rows) >= MIN_SEAT_POINTS]
        first = fits[0]
        reasons = first.check.reasons
        if placed and not kept:
            first = dataclasses.replace(first, check=Check(False, (
                f"too few seat points under the body: at most "
                f"{max(len(r) for _, r in placed)} (at least {MIN_SEAT_POINTS})",), {}))
            reasons = first.check.reasons
        fits = [sf for sf, _ in kept] or [first]
        if first.ok and not any(f.with_backrest for f in fits) and first.back is not None:
            reasons = tuple(f"sitting without backrest only: {r}"
                            for r in first.back.check.reasons)
        for pid in cand.plane_ids:
            plane = env.planes[pid]
            own = pid == cand.plane_ids[0] or not first.ok
            reports.append(PlaneReport(
                pid, "seat", first.ok,
                reasons if own else (f"part of the seat of plane {cand.plane_ids[0]}",),
                n_points=plane.n_points, height_m=float(plane.centroid[2])))
        if not first.ok:
            continue
        for sf, rows in kept:
            if sf.with_backrest:
                p2.extend((rows, sf.back.points_rows))
            else:
                p1.append(rows)
            detections.append(_detection(env, body, cand, sf, rows))

    def _union(parts):
        if not parts:
            return np.zeros(0, dtype=np.int64)
        mask = np.zeros(len(pts), dtype=bool)
        for rows in parts:
            mask[rows] = True
        return np.flatnonzero(mask).astype(np.int64, copy=False)

    timings = dict(env.timings_s)
    timings["space"] = timings.get("space", 0.0) + (t1 - t0)
    timings["models"] = time.perf_counter() - t1
    g = env.ground
    return DetectionResult(
        detections=tuple(detections), p1=_union(p1), p2=_union(p2), reports=tuple(reports),
        params=params, agent_name=body.name, up=g.up, floor_height_m=g.floor_height_m,
        up_source=g.up_source, floor_source=g.floor_source, cloud2world=g.cloud2world,
        n_planes=len(env.planes), method=env.method, timings_s=timings, input=input_name,
        detector="fit", space=space_kind)


def _noise(env, cand, space_kind):
    """Depth noise at a candidate seat: a single view's grows with the square of the
    range (Kinect-type sensors: about 1.4 cm at 2 m, 3 cm at 3 m, with disparity steps);
    a fused map has averaged it away."""
    if space_kind == "given":
        return 0.0
    r = float(np.linalg.norm(cand.center - env.sensor_world))
    return NOISE_PER_M2 * r * r


NOISE_PER_M2 = 0.0035
"""Depth noise per square metre of range added to the fit's tolerances (about three
standard deviations of a Kinect v1's axial noise, with its disparity quantisation)."""


def _rows_under(cand, sf, body):
    """The candidate's rows under the placed body (buttocks' rear to the knees, one hip
    breadth across): the seat of this place, not of the whole joined surface."""
    a2w = sf.agent2world
    local = (cand.points_world - a2w[:3, 3]) @ a2w[:3, :3]
    d = body.dimensions
    x0 = sf.template.sites["buttock_rear"][0]
    inside = (local[:, 0] >= x0 - 0.05) & (local[:, 0] <= x0 + d.buttock_popliteal_length_m
                                           + 0.05) & (np.abs(local[:, 1])
                                                      <= d.hip_breadth_sitting_m / 2 + 0.05)
    return cand.rows[inside]


def _back_surface(points_world, forward_world, agent_recline_deg, max_off_deg=20.0):
    """Normal (world frame, towards the seat) and recline of the surface holding a back.

    The plane through the surface's points (PCA), where it faces the agent within
    ``max_off_deg`` of the reclined back; otherwise (a few slats, a curved wing) the
    fitted back's own: its facing tilted back by its recline.
    """
    rec = np.radians(agent_recline_deg)
    fallback = np.cos(rec) * np.asarray(forward_world, dtype=np.float64) + np.sin(rec) * UP
    if len(points_world) >= 30:
        centred = points_world - points_world.mean(axis=0)
        _, vecs = np.linalg.eigh(centred.T @ centred)
        n = vecs[:, 0] * (1.0 if vecs[:, 0] @ forward_world >= 0 else -1.0)
        if n @ fallback >= np.cos(np.radians(max_off_deg)):
            return n, float(np.degrees(np.arcsin(np.clip(n @ UP, -1.0, 1.0))))
    return fallback, float(agent_recline_deg)


def _detection(env, body, cand, sf, rows):
    w2c = env.ground.world2cloud
    r, t = w2c[:3, :3], w2c[:3, 3]

    def to_cloud(p):
        return r @ np.asarray(p, dtype=np.float64) + t

    use_back = sf.with_backrest
    a2w = sf.back.agent2world if use_back else sf.agent2world
    tmpl = sf.back.template if use_back else sf.template
    a2c = w2c @ a2w
    joints = {k: a2c[:3, :3] @ v + a2c[:3, 3] for k, v in tmpl.joints.items()}
    volumes = tuple(c.transformed(a2c) for c in tmpl.capsules)
    forward = a2w[:3, 0]
    main = env.planes[cand.plane_ids[0]]
    seat_xy = a2w[:3, :3] @ tmpl.sites["seat_contact"] + a2w[:3, 3]
    seat = Seat(
        plane_id=cand.plane_ids[0], center=to_cloud(seat_xy), normal=r @ UP,
        extents_m=main.extents_m.copy(), height_m=float(cand.height_m), width_m=sf.width_m,
        depth_m=sf.depth_m, n_points=int(len(rows)), major_axis=r @ cand.axes[0],
        places=sf.places, rows=rows, plane_ids=cand.plane_ids)
    back = sf.back
    backrest = None
    if use_back:
        bp = env.points_world[back.points_rows]
        centre = bp.mean(axis=0) if len(bp) else a2w[:3, :3] @ tmpl.sites["back_upper"] \
            + a2w[:3, 3]
        normal_w, recline = _back_surface(bp, forward, back.recline_deg)
        backrest = Backrest(
            plane_id=None, center=to_cloud(centre), normal=r @ normal_w,
            extents_m=np.array([back.height_m, back.width_m]), height_m=back.height_m,
            width_m=back.width_m, recline_deg=recline, top_m=back.top_m,
            n_points=int(len(back.points_rows)), rows=back.points_rows, support=back.support,
            observed=back.observed)
    pose = AgentPose(
        pelvis=joints["pelvis"], facing=r @ forward, hip_flexion_deg=tmpl.hip_flexion_deg,
        knee_flexion_deg=tmpl.knee_flexion_deg, ankle_deg=tmpl.ankle_deg,
        recline_deg=tmpl.recline_deg if use_back else 0.0, joints=joints)
    score = sf.score
    if use_back:
        score *= back.support * (0.5 + 0.5 * back.observed)
    evidence = {
        "seat_support": sf.seat_support, "seat_observed": sf.seat_observed,
        "body_unknown": sf.body_unknown,
        "back_support": None if back is None else back.support,
        "back_observed": None if back is None else back.observed,
        "back_rows": None if back is None else [
            ("supported", "free", "unknown")[{2: 0, 1: 1, 0: 2}[int(v)]] for v in back.rows],
        "back_reasons": [] if back is None else list(back.check.reasons),
        "placements": sf.counts.get("n_hypotheses", 0),
        "valid_placements": sf.counts.get("n_valid", 0),
    }
    affordance = WITH_BACKREST if use_back else WITHOUT_BACKREST
    return Detection(affordance, seat, backrest, pose, score=float(score), evidence=evidence,
                     volumes=volumes)
