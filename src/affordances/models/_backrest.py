"""Sitting with backrest (the paper's f2): can a vertical plane next to a seat hold the back?

For a seat s that affords sitting and a near-vertical plane v close to it:

* Facing. The agent sits with its back to v: its forward direction is v's
  horizontal normal, turned towards the seat.
* Inclination. The seated agent reclines its trunk about the hips by any angle in
  [0, gamma]; v must lean back by such an angle (``forward_tilt_tol_deg`` allows
  upright backs that lean slightly forward, as noise makes them).
* Control area. At that recline, the agent's back contact segment (from the lumbar
  contact to the shoulder-blade contact, from forward kinematics) must lie on v, up
  to ``reach_tol_m`` (the agent may shift on the seat by that much), and v's points
  must cover part of that segment's height, across the seat.
* Size. v's extents must lie between D_min and D_max times the body's back height
  (seat to shoulder) and shoulder breadth.
* Knees over the edge (not in the paper, ``knee_slack_m``): leaning back, the agent's
  knees must still reach the seat's front edge, or its feet cannot stay on the floor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._array import column_bounds, quantiles
from ..agent import forward_kinematics, sitting_pose
from ._check import Check

__all__ = ["seat_frame", "near_seat", "check_backrest", "back_contacts", "buttock_offset_m",
           "BackrestGeometry", "backrest_geometry"]

UP = np.array([0.0, 0.0, 1.0])


_CONTACTS: dict = {}


def _cached(key, body, compute):
    hit = _CONTACTS.get(key)
    if hit is not None and hit[0] is body:
        return hit[1]
    if len(_CONTACTS) > 4096:
        _CONTACTS.clear()
    value = compute()
    _CONTACTS[key] = (body, value)
    return value


def back_contacts(body, recline_deg):
    """Back contact points of the seated agent relative to its buttocks.

    Returns
    -------
    (2, 2) float64
        Rows: lumbar and shoulder-blade contact; columns: x forward of the buttocks'
        rear surface, z above the seat contact. The buttocks' rear is the point that
        touches a backrest's foot. Cached per body and recline (0.1 deg).

    Examples
    --------
    >>> from affordances.agent import load_body
    >>> c = back_contacts(load_body("adult-50"), 0.0)
    >>> bool(c[1, 1] > c[0, 1] > 0.1)
    True
    """
    recline_deg = round(float(recline_deg), 1)
    return _cached(("contacts", id(body), recline_deg), body,
                   lambda: _back_contacts(body, recline_deg))


def _back_contacts(body, recline_deg):
    pose = sitting_pose(body, trunk_recline_deg=recline_deg)
    pos = forward_kinematics(body, pose)
    upright = forward_kinematics(body, sitting_pose(body))
    seat = upright["seat_contact"]
    rear_x = upright["buttock_rear"][0]
    out = np.empty((2, 2))
    for i, name in enumerate(("back_lower", "back_upper")):
        out[i] = (pos[name][0] - rear_x, pos[name][2] - seat[2])
    return out


def buttock_offset_m(body):
    """How far the seat contact lies in front of the buttocks' rear surface (upright)."""
    def compute():
        pos = forward_kinematics(body, sitting_pose(body))
        return float(pos["seat_contact"][0] - pos["buttock_rear"][0])

    return _cached(("buttock", id(body)), body, compute)


def seat_frame(seat_plane, seat_points_world, forward_world):
    """The ``seat`` frame: origin at the seat's rear edge, x forward, z up.

    Parameters
    ----------
    seat_plane : Plane
        In the world frame.
    seat_points_world : (K, 3) float64
    forward_world : (3,) float64
        Horizontal unit vector the seated agent faces.

    Returns
    -------
    seat2world : (4, 4) float64
    """
    f = np.asarray(forward_world, dtype=np.float64)
    f = f - np.dot(f, UP) * UP
    f /= np.linalg.norm(f)
    y = np.cross(UP, f)
    c = seat_plane.centroid
    # quantiles, not extremes: a few stray points must not move the seat's edge
    along = (seat_points_world - c) @ f
    lateral = (seat_points_world - c) @ y
    if len(along) >= 50:
        # _array.quantiles: np.quantile's numbers from one partition (this runs for
        # every seat and upright plane near it)
        rear = float(quantiles(along, (0.02,))[0])
        mid = float(np.mean(np.array(quantiles(lateral, (0.02, 0.98)))))
    else:
        rear = float(along.min())
        mid = (lateral.min() + lateral.max()) / 2
    origin = c + rear * f + mid * y
    origin[2] = c[2]
    s2w = np.eye(4)
    s2w[:3, :3] = np.stack([f, y, UP], axis=1)
    s2w[:3, 3] = origin
    return s2w


def _horizontal_distance_to_box(points_xy, plane):
    """Distance in the floor plane from points to a seat's PCA rectangle."""
    c = plane.box.center[:2]
    axes = []
    for j in (0, 1):
        a = plane.box.axes[:2, j]
        axes.append(a / max(np.linalg.norm(a), 1e-12))
    half = plane.extents_m / 2
    d = points_xy - c
    u = np.abs(d @ axes[0]) - half[0]
    v = np.abs(d @ axes[1]) - half[1]
    return np.hypot(np.maximum(u, 0), np.maximum(v, 0))


def near_seat(seat_plane, plane, plane_points_world, params, *, back_height_m, bounds=None):
    """Is a vertical plane "close to" a seat (Algorithm 1, line 9)?

    Close means: some of its points lie within ``backrest_gap_m`` of the seat's box
    in the floor plane, and it rises above the seat but starts below the top of the
    seated agent's back. ``bounds`` is the (lo, hi) corners of the points' bounding
    box, where already known (one plane is tested against every seat).
    """
    z_seat = seat_plane.centroid[2]
    if bounds is None:
        bounds = column_bounds(plane_points_world)
    lo, hi = bounds
    if hi[2] < z_seat + 0.1 or lo[2] > z_seat + back_height_m:
        return False
    # cheap next, and without the vertical plane's PCA box (a hull and quantiles, for
    # every wall and cupboard side of a cluttered room): the seat's rectangle lies in
    # a disk of its half diagonal (a tenth wider, for axes tilted off the floor), so
    # points outside that disk grown by the gap cannot be within the gap of it
    reach = 1.1 * np.linalg.norm(seat_plane.extents_m) / 2 + params.backrest_gap_m
    c = seat_plane.box.center[:2]
    nearest = np.clip(c, lo[:2], hi[:2])  # the points' bounding box, nearest to c
    if np.linalg.norm(nearest - c) > reach:
        return False
    d = _horizontal_distance_to_box(plane_points_world[:, :2], seat_plane)
    return bool(np.min(d) <= params.backrest_gap_m)


@dataclass(frozen=True, eq=False)
class BackrestGeometry:
    """What :func:`check_backrest` measures of a seat and a plane before any parameter.

    A sweep checks the same seat and plane for every parameter set; this part of the
    check does not depend on them (see :func:`backrest_geometry`).

    Attributes
    ----------
    normal : (3,) float64
        The plane's normal, turned towards the seat.
    forward : (3,) float64
        Horizontal unit vector the agent faces with its back to the plane.
    recline_deg : float
        How far the plane leans back (negative: towards the seat).
    seat2world : (4, 4) float64
        The seat frame for that facing (:func:`seat_frame`).
    local : (K, 3) float64
        The plane's points in the seat frame.
    half_width_m : float
        Half the seat's width across the facing.
    front_m : float
        The seat's front edge along the facing (98 % quantile), from the frame's origin.
    height_m, width_m : float
        The plane's upright extents (:func:`_upright_extents`).
    """

    normal: np.ndarray
    forward: np.ndarray
    recline_deg: float
    seat2world: np.ndarray
    local: np.ndarray
    half_width_m: float
    front_m: float
    height_m: float
    width_m: float


def backrest_geometry(seat_plane, seat_points_world, plane, plane_points_world):
    """The parameter-free part of :func:`check_backrest`, or None for a horizontal plane."""
    n = plane.normal
    n_h = n - np.dot(n, UP) * UP
    if np.linalg.norm(n_h) < 1e-6:
        return None
    to_seat = seat_plane.centroid - plane.centroid
    if np.dot(n_h, to_seat) < 0:
        n, n_h = -n, -n_h
    forward = n_h / np.linalg.norm(n_h)
    # a backrest leaning back has its seat-facing normal pointing up as well
    recline = float(np.degrees(np.arcsin(np.clip(np.dot(n, UP), -1, 1))))
    s2w = seat_frame(seat_plane, seat_points_world, forward)
    local = (plane_points_world - s2w[:3, 3]) @ s2w[:3, :3]
    seat_lat = (seat_points_world - s2w[:3, 3]) @ s2w[:3, 1]
    half_w = float(max(abs(seat_lat.min()), abs(seat_lat.max())))
    seat_x = (seat_points_world - s2w[:3, 3]) @ forward
    front = float(quantiles(seat_x, (0.98,))[0]) if len(seat_x) >= 20 else float(seat_x.max())
    height, width = _upright_extents(plane)
    return BackrestGeometry(n, forward, recline, s2w, local, half_w, front, height, width)


def check_backrest(seat_plane, seat_points_world, plane, plane_points_world, body, params, *,
                   geometry=None):
    """Check the paper's f2 (sitting with backrest) for seat ``seat_plane`` and plane ``plane``.

    Parameters
    ----------
    seat_plane, plane : Plane
        In the world frame; ``plane`` is a vertical plane close to the seat.
    seat_points_world, plane_points_world : (K, 3) float64
        Their points.
    body : affordances.agent.Body
    params : AffordanceParams
    geometry : BackrestGeometry, optional
        :func:`backrest_geometry` of these planes, where already measured (a sweep
        reuses it for every parameter set).

    Returns
    -------
    Check
        ``values``: ``recline_deg``, ``forward`` (3,) the agent's facing, ``gap_m``
        (backrest behind the reclined back, positive = behind), ``coverage_m`` (height
        of the back segment the plane covers), ``height_m`` and ``width_m`` of the
        backrest, ``seat2world``.
    """
    dims = body.dimensions
    back_h = dims.acromion_height_sitting_m
    back_w = dims.shoulder_breadth_m
    reasons = []
    g = geometry if geometry is not None else backrest_geometry(
        seat_plane, seat_points_world, plane, plane_points_world)
    if g is None:
        return Check(False, ("not vertical: the plane is horizontal",), {})
    forward, recline, s2w, local = g.forward, g.recline_deg, g.seat2world, g.local
    if recline > params.gamma_deg:
        reasons.append(f"reclined {recline:.0f} deg: more than gamma {params.gamma_deg:g} deg")
    elif recline < -params.forward_tilt_tol_deg:
        reasons.append(f"leans {-recline:.0f} deg towards the seat (tolerance "
                       f"{params.forward_tilt_tol_deg:g} deg)")

    theta = float(np.clip(recline, 0.0, params.gamma_deg))
    contacts = back_contacts(body, theta)
    (x_lo, z_lo), (x_hi, z_hi) = contacts
    # back plane at recline theta: x_back(z) = interpolation between the two contacts
    slope = (x_hi - x_lo) / (z_hi - z_lo)
    across = np.abs(local[:, 1]) <= g.half_width_m + 0.1
    band = across & (local[:, 2] >= z_lo - 0.05) & (local[:, 2] <= z_hi + 0.05)
    coverage = 0.0
    gap = float("nan")
    if band.any():
        zb = local[band, 2]
        coverage = float(min(zb.max(), z_hi) - max(zb.min(), z_lo))
        x_back = x_lo + slope * (zb - z_lo)
        gap = float(np.median(x_back - local[band, 0]))
    need = min(0.1, 0.5 * (z_hi - z_lo))
    if coverage < need:
        reasons.append(f"out of reach: covers {max(coverage, 0):.2f} m of the seated back "
                       f"({z_lo:.2f}-{z_hi:.2f} m above the seat, needs {need:.2f} m)")
    elif abs(gap) > params.reach_tol_m:
        where = "behind" if gap > 0 else "in front of"
        reasons.append(f"out of reach: {abs(gap):.2f} m {where} the reclined back "
                       f"(reach tolerance {params.reach_tol_m:g} m)")

    # with the back on the backrest, the buttocks sit `gap` behind the seat's rear
    # edge; the back of the knee lies a buttock-popliteal length ahead of them
    front = g.front_m
    rear = 0.0 if not np.isfinite(gap) else max(0.0, -gap)
    knee = rear + body.dimensions.buttock_popliteal_length_m
    if front > knee + params.knee_slack_m:
        reasons.append(f"seat too deep to lean back: its front edge is {front - rear:.2f} m from "
                       f"the backrest, the thighs reach {knee - rear:.2f} m "
                       f"(+{params.knee_slack_m:g} m slack)")
    height, width = g.height_m, g.width_m
    d_min, d_max = params.d_min, params.d_max
    places = 1
    if params.multi_seat:
        places = max(1, int(seat_plane.extents_m[0] // dims.hip_breadth_sitting_m))
    if not d_min * back_h <= height <= d_max * back_h:
        what = "too short" if height < d_min * back_h else "too tall"
        reasons.append(f"{what}: {height:.2f} m, a backrest for this body is "
                       f"{d_min * back_h:.2f}-{d_max * back_h:.2f} m tall (back height "
                       f"{back_h:.2f} m)")
    w_max = d_max * back_w * places
    if not d_min * back_w <= width <= w_max:
        what = "too narrow" if width < d_min * back_w else "too wide"
        reasons.append(f"{what}: {width:.2f} m, a backrest for this body is "
                       f"{d_min * back_w:.2f}-{w_max:.2f} m wide (shoulder breadth "
                       f"{back_w:.2f} m)")
    values = {"recline_deg": recline, "forward": forward, "gap_m": gap,
              "coverage_m": coverage, "height_m": height, "width_m": width,
              "seat2world": s2w, "area_m2": plane.area_m2}
    return Check(not reasons, tuple(reasons), values)


def _upright_extents(plane):
    """(height, width) of a vertical plane's box: the axis nearer to up is its height."""
    a0, a1 = plane.box.axes[:, 0], plane.box.axes[:, 1]
    e0, e1 = plane.extents_m
    if abs(np.dot(a0, UP)) >= abs(np.dot(a1, UP)):
        return float(e0), float(e1)
    return float(e1), float(e0)
