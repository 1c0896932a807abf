"""Algorithm 1 of the paper: fine-grained affordance detection.

    E <- segmentPlanes(P)
    S <- { horizontal p in E | supportsModels(p, H, f1) }
    for s in S:
        V <- vertical planes in E close to s
        if some v in V supports (v, H, f2): the biggest such v and s go to P2
        else: s goes to P1
"""

from __future__ import annotations

import time

import numpy as np

from .._array import column_bounds
from ..agent import DEFAULT_BODY, forward_kinematics, load_body, sitting_pose
from ..errors import InputError
from ..models import (
    AffordanceParams,
    backrest_geometry,
    check_backrest,
    check_clearance,
    check_sitting,
    near_seat,
    seat_slices,
    sitting_kinematics,
)
from ..models._backrest import buttock_offset_m
from ._environment import Environment, build_environment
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

__all__ = ["detect", "detect_in_environment", "resolve_body"]

UP = np.array([0.0, 0.0, 1.0])


def resolve_body(agent):
    """A Body from a Body, a preset name, a body file path, or None (the default)."""
    if agent is None:
        return load_body(DEFAULT_BODY)
    if isinstance(agent, str) or hasattr(agent, "__fspath__"):
        return load_body(agent)
    if hasattr(agent, "dimensions") and hasattr(agent, "joints"):
        return agent
    raise InputError("agent must be a preset name, a body file or a Body, got "
                     f"{type(agent).__name__}")


def detect(cloud, *, params=None, agent=None, up=None, floor_height=None, segmentation=None,
           method="auto", seed=0, input_name=None, detector=None):
    """Find where the agent can sit in a cloud, and how.

    Parameters
    ----------
    cloud : PointCloud
        Metres; organised or not.
    params : AffordanceParams, optional
        The paper's alpha, beta, gamma, D_min, D_max (defaults: its best values).
    agent : str, path or Body, optional
        The body model; a preset name such as ``"adult-50"`` (default), or a body file.
    up : (3,) array_like, optional
        Up in the cloud's frame; estimated from the data where not given.
    floor_height : float, optional
        Floor offset along up; found from the data where not given.
    segmentation : SegmentationParams, optional
    method : str
        Plane segmentation method (see :func:`build_environment`).
    seed : int
        Seed of the random steps.
    detector : {"planes", "fit", "rules"}, optional
        Which detector decides (see :mod:`affordances.detect._methods`); default
        ``DEFAULT_METHOD``.

    Returns
    -------
    DetectionResult

    Examples
    --------
    >>> from affordances.synth import demo_cloud  # doctest: +SKIP
    >>> result = detect(demo_cloud())             # doctest: +SKIP
    >>> result.affordances                        # doctest: +SKIP
    {'sitting_without_backrest': True, 'sitting_with_backrest': True}
    """
    body = resolve_body(agent)
    params = params or AffordanceParams()
    from ._methods import DEFAULT_METHOD
    from ._methods import detector as pick

    env = build_environment(cloud, up=up, floor_height=floor_height, segmentation=segmentation,
                            method=method, seed=seed)
    return pick(detector or DEFAULT_METHOD)(env, params, body, input_name=input_name)


def _memo(env, key, compute, *args, **kwargs):
    """``env.cache[key]``, computed on first use as ``compute(*args, **kwargs)``."""
    cache = env.cache
    if key not in cache:
        cache[key] = compute(*args, **kwargs)
    return cache[key]


def detect_in_environment(env: Environment, params, body, *, input_name=None):
    """Run the affordance checks of Algorithm 1 on an already segmented environment.

    What does not depend on the parameters or the body (each plane's points and tilt,
    a seat's depth slices, a backrest's geometry relative to a seat, the clearance
    above a spot) is kept in ``env.cache``, so a sweep over many parameter sets pays
    for it once per frame.
    """
    t0 = time.perf_counter()
    kin = sitting_kinematics(body, params.alpha_deg, params.beta_deg,
                             ankle_tol_deg=params.ankle_tol_deg)
    pts = env.points_world

    def plane_pts(pid):
        return _memo(env, ("points", pid), pts.__getitem__, env.planes[pid].index)

    def slices(pid):
        return _memo(env, ("slices", pid), seat_slices, plane_pts(pid), env.planes[pid])

    tilts = _memo(env, ("tilts",), lambda: [p.tilt_deg(UP) for p in env.planes])
    reports = []
    horizontal, vertical = [], []
    for pid, tilt in enumerate(tilts):
        if tilt <= params.horizontal_tol_deg:
            horizontal.append(pid)
        elif tilt >= 90.0 - params.vertical_tol_deg:
            vertical.append(pid)

    seats = []
    for pid in horizontal:
        plane = env.planes[pid]
        chk = check_sitting(plane, body, params, kinematics=kin, points_world=plane_pts(pid),
                            slices=lambda pid=pid: slices(pid))
        reports.append(PlaneReport(pid, "seat", chk.ok, chk.reasons, n_points=plane.n_points,
                                   height_m=float(plane.centroid[2])))
        if chk:
            seats.append((pid, chk, len(reports) - 1))

    back_h = body.dimensions.acromion_height_sitting_m
    detections, p1, p2 = [], [], []
    for sid, seat_chk, report_at in seats:
        seat = env.planes[sid]
        seat_pts = plane_pts(sid)
        best = None
        for vid in vertical:
            v = env.planes[vid]
            v_pts = plane_pts(vid)
            bounds = _memo(env, ("bounds", vid), column_bounds, v_pts)
            if not _memo(env, ("near", sid, vid, back_h, params.backrest_gap_m), near_seat,
                         seat, v, v_pts, params, back_height_m=back_h, bounds=bounds):
                continue
            geom = _memo(env, ("backrest", sid, vid), backrest_geometry, seat, seat_pts, v,
                         v_pts)
            chk = check_backrest(seat, seat_pts, v, v_pts, body, params, geometry=geom)
            reports.append(PlaneReport(vid, "backrest", chk.ok, chk.reasons, seat_id=sid,
                                       n_points=v.n_points, height_m=float(v.centroid[2])))
            if chk and (best is None or v.area_m2 > env.planes[best[0]].area_m2):
                best = (vid, chk)
        # room for the trunk where the agent sits: against the backrest, or mid-seat
        if best is None:
            # without a backrest the agent may sit anywhere on the seat: take the
            # middle, or the first clear spot towards an edge (a chair pushed in
            # under a table is clear at its rear)
            trunk, room = _clear_spot(env, seat_chk, params)
        else:
            # the trunk's axis: half a chest depth in front of the back (buttocks' rear)
            s2w = best[1].values["seat2world"]
            x = max(0.0, -best[1].values["gap_m"]) + body.dimensions.chest_depth_m / 2
            trunk = s2w[:3, :3] @ np.array([x, 0.0, 0.0]) + s2w[:3, 3]
            room = _clearance(env, trunk, seat_chk.values["height_m"], params, best[0])
        if room and best is None:
            seat_chk.values["center"] = trunk
        if not room:
            r = reports[report_at]
            reports[report_at] = PlaneReport(r.plane_id, r.role, False, room.reasons,
                                             n_points=r.n_points, height_m=r.height_m)
            continue
        if best is not None:
            p2.extend((seat.index, env.planes[best[0]].index))
        else:
            p1.append(seat.index)
        detections.append(_detection(env, body, kin, sid, seat_chk, best))

    def _union(parts):
        # sorted unique rows, as np.unique(np.concatenate(parts)) but without the sort
        if not parts:
            return np.zeros(0, dtype=np.int64)
        mask = np.zeros(len(pts), dtype=bool)
        for rows in parts:
            mask[rows] = True
        return np.flatnonzero(mask).astype(np.int64, copy=False)

    timings = dict(env.timings_s)
    timings["models"] = time.perf_counter() - t0
    g = env.ground
    return DetectionResult(
        detections=tuple(detections), p1=_union(p1), p2=_union(p2), reports=tuple(reports),
        params=params, agent_name=body.name, up=g.up, floor_height_m=g.floor_height_m,
        up_source=g.up_source, floor_source=g.floor_source, cloud2world=g.cloud2world,
        n_planes=len(env.planes), method=env.method, timings_s=timings, input=input_name)


def _clearance(env, spot, height_m, params, ignore_plane=None):
    """:func:`check_clearance` above ``spot`` (ignoring a plane's rows), kept in ``env.cache``."""
    spot = np.asarray(spot, dtype=np.float64)
    key = ("clear", spot.tobytes(), float(height_m), tuple(params.clearance_m),
           params.clearance_radius_m, ignore_plane)
    rows = None if ignore_plane is None else env.planes[ignore_plane].index
    return _memo(env, key, check_clearance, env.points_world, spot, height_m, params,
                 ignore_rows=rows)


def _clear_spot(env, seat_chk, params):
    """The seat's middle, or the first spot 0.3 of the way to an edge with room above.

    Returns the spot and its clearance check (the middle's, failed, if none is clear).
    """
    centre = np.asarray(seat_chk.values["center"], dtype=np.float64)
    width_axis = seat_chk.values["width_axis"]
    depth_axis = np.cross(UP, width_axis)
    w, d = seat_chk.values["width_m"], seat_chk.values["depth_m"]
    spots = [centre] + [centre + s * 0.3 * size * axis
                        for axis, size in ((depth_axis, d), (width_axis, w)) for s in (1, -1)]
    first = None
    for spot in spots:
        room = _clearance(env, spot, seat_chk.values["height_m"], params)
        if room:
            return spot, room
        if first is None:
            first = room
    return centre, first


def _detection(env, body, kin, sid, seat_chk, best):
    seat = env.planes[sid]
    w2c = env.ground.world2cloud
    r, t = w2c[:3, :3], w2c[:3, 3]

    def to_cloud(p):
        return r @ p + t

    sv = seat_chk.values
    i = sv["pose_index"]
    hip, knee, ankle = (float(kin.hip_flexion_deg[i]), float(kin.knee_flexion_deg[i]),
                        float(kin.ankle_deg[i]))
    width_axis = sv["width_axis"]
    if best is None:
        # no backrest: face across the seat's width, on the side of the sensor; on a
        # square or round seat any side will do, so face the sensor itself
        to_sensor = env.sensor_world - seat.centroid
        to_sensor[2] = 0.0
        forward = np.cross(UP, width_axis)
        if np.dot(forward, to_sensor) < 0:
            forward = -forward
        if sv["width_m"] < 1.25 * sv["depth_m"] and sv["depth_m"] < 1.25 * sv["width_m"] \
                and np.linalg.norm(to_sensor) > 1e-6:
            forward = to_sensor / np.linalg.norm(to_sensor)
        recline = 0.0
        contact_world = np.asarray(sv["center"], dtype=np.float64).copy()
        contact_world[2] = seat.centroid[2]
    else:
        bv = best[1].values
        forward = bv["forward"]
        recline = float(np.clip(bv["recline_deg"], 0.0, None))
        s2w = bv["seat2world"]
        contact_world = s2w[:3, :3] @ np.array([buttock_offset_m(body), 0.0, 0.0]) + s2w[:3, 3]
    forward = forward / np.linalg.norm(forward)
    key = ("pose", id(body), hip, knee, ankle, recline)
    hit = env.cache.get(key)
    if hit is None or hit[0] is not body:
        pose = sitting_pose(body, hip_flexion_deg=hip, knee_flexion_deg=knee, ankle_deg=ankle,
                            trunk_recline_deg=recline)
        hit = env.cache[key] = (body, forward_kinematics(body, pose))
    joints_agent = hit[1]
    left = np.cross(UP, forward)
    agent2world = np.stack([forward, left, UP], axis=1)
    offset = contact_world - agent2world @ joints_agent["seat_contact"]
    joints_cloud = {name: to_cloud(agent2world @ p + offset) for name, p in joints_agent.items()}

    seat_obj = Seat(
        plane_id=sid, center=to_cloud(sv["center"]), normal=r @ seat.normal,
        extents_m=seat.extents_m.copy(), height_m=sv["height_m"], width_m=sv["width_m"],
        depth_m=sv["depth_m"], n_points=seat.n_points, major_axis=r @ seat.box.axes[:, 0],
        places=sv["places"])
    back_obj = None
    if best is not None:
        v = env.planes[best[0]]
        bv = best[1].values
        top = float(np.nanmax(env.cache[("points", best[0])][:, 2]))
        back_obj = Backrest(
            plane_id=best[0], center=to_cloud(v.box.center), normal=r @ v.normal,
            extents_m=v.extents_m.copy(), height_m=bv["height_m"], width_m=bv["width_m"],
            recline_deg=bv["recline_deg"], top_m=top, n_points=v.n_points)
    pose_obj = AgentPose(
        pelvis=joints_cloud["pelvis"], facing=r @ forward, hip_flexion_deg=hip,
        knee_flexion_deg=knee, ankle_deg=ankle, recline_deg=recline, joints=joints_cloud)
    affordance = WITH_BACKREST if best is not None else WITHOUT_BACKREST
    return Detection(affordance, seat_obj, back_obj, pose_obj)
