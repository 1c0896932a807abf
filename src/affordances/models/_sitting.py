"""Sitting without backrest (the paper's f1): is a horizontal plane a seat?

Two conditions, both derived from the agent model H:

* Height. The agent starts in the sitting pose (hips and knees at 90 deg, shanks
  vertical, feet flat) and varies its hip flexion within +-alpha and its knee
  flexion within +-beta. With both feet flat on the floor (the ankle takes up the
  shank's tilt, within the ankle's joint limits and ``ankle_tol_deg``), forward kinematics gives the
  height of the seat contact above the soles for every such pose; their range is
  the range of sittable heights. Nothing about it is hard-coded: a taller body, or
  larger alpha and beta, give another range.
* Size. The plane's PCA extents must lie between D_min and D_max times the body's
  hip breadth (across) and thigh length (buttock to popliteal, front to back), in
  either orientation of the plane.

One extension (``multi_seat``, on by default; off is the paper's rule): a plane that
fails the size rule as a whole still affords sitting where a stretch of it does.
Along the plane's major axis its depth is measured in 5 cm slices; the longest run
of slices whose depth fits the thigh, and that is at least D_min hip breadths long,
is a row of seats (a bench, a sofa, or a seat with a stray spur of another surface
merged into it), with ``places = length // hip breadth`` agents side by side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._array import column_bounds
from ..agent import forward_kinematics, forward_kinematics_batch, sitting_pose
from ._check import Check

__all__ = ["SittingKinematics", "sitting_kinematics", "check_sitting", "seat_axes", "seat_row",
           "seat_slices", "check_clearance"]


@dataclass(frozen=True, eq=False)
class SittingKinematics:
    """The sitting poses a body can take with feet on the floor.

    Attributes
    ----------
    hip_flexion_deg, knee_flexion_deg, ankle_deg : (P,) float64
        Joint angles of the feasible poses (within +-alpha, +-beta of 90 deg and
        within the body's joint limits).
    seat_height_m : (P,) float64
        Height of the seat contact above the floor for each pose.
    """

    body_name: str
    alpha_deg: float
    beta_deg: float
    hip_flexion_deg: np.ndarray
    knee_flexion_deg: np.ndarray
    ankle_deg: np.ndarray
    seat_height_m: np.ndarray

    @property
    def min_height_m(self):
        return float(self.seat_height_m.min())

    @property
    def max_height_m(self):
        return float(self.seat_height_m.max())

    @property
    def nominal_height_m(self):
        """Seat height of the 90/90 sitting pose."""
        i = np.argmin(np.abs(self.hip_flexion_deg - 90) + np.abs(self.knee_flexion_deg - 90))
        return float(self.seat_height_m[i])

    def pose_for_height(self, height_m):
        """Index of the feasible pose that sits at ``height_m``, closest to 90/90."""
        err = np.abs(self.seat_height_m - height_m)
        near = err <= err.min() + 0.01
        effort = np.abs(self.hip_flexion_deg - 90) + np.abs(self.knee_flexion_deg - 90)
        return int(np.flatnonzero(near)[np.argmin(effort[near])])


_CACHE: dict = {}


def sitting_kinematics(body, alpha_deg, beta_deg, *, ankle_tol_deg=20.0, step_deg=2.0):
    """Sample the feet-on-the-floor sitting poses of ``body`` (cached per body and angles).

    Parameters
    ----------
    body : affordances.agent.Body
    alpha_deg, beta_deg : float
        Allowed deviation of hip and knee flexion from 90 deg.
    ankle_tol_deg : float
        Allowed deviation of the ankles from neutral with the feet flat.
    step_deg : float
        Sampling step of the joint angles (the extremes are always included).

    Returns
    -------
    SittingKinematics

    Examples
    --------
    >>> from affordances.agent import load_body
    >>> kin = sitting_kinematics(load_body("adult-50"), 30, 30)
    >>> 0.2 < kin.min_height_m < kin.nominal_height_m < kin.max_height_m < 0.8
    True
    """
    key = (id(body), float(alpha_deg), float(beta_deg), float(ankle_tol_deg), float(step_deg))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is body:
        return hit[1]
    hips = _samples(90.0, alpha_deg, step_deg, _limits(body, "hip_l"))
    knees = _samples(90.0, beta_deg, step_deg, _limits(body, "knee_l"))
    hip, knee = (a.ravel() for a in np.meshgrid(hips, knees, indexing="ij"))
    # the shank leans forward by (hip - knee); a flat foot takes that up at the ankle
    ankle = knee - hip
    keep = np.abs(ankle) <= ankle_tol_deg + 1e-9
    hip, knee, ankle = hip[keep], knee[keep], ankle[keep]
    rows = []
    if len(hip):
        # all poses at once; those outside the legs' joint limits (either side) are dropped
        pose = {}
        for side in ("l", "r"):
            for joint, angles in (("hip", hip), ("knee", knee), ("ankle", ankle)):
                if f"{joint}_{side}" in body.joint_names:
                    pose[f"{joint}_{side}"] = {"flexion": angles}
        if "pelvis" in body.joint_names and body.joint("pelvis").dofs:
            pose["pelvis"] = {"flexion": np.zeros_like(hip)}
        ok = np.ones(len(hip), dtype=bool)
        for jname, dofs in pose.items():
            lo_deg, hi_deg = body.joint(jname).dof("flexion").limits_deg
            ok &= (dofs["flexion"] >= lo_deg) & (dofs["flexion"] <= hi_deg)
        pos = forward_kinematics_batch(body, pose)
        # the heel sites carry the shoe allowance already
        height = pos["seat_contact"][:, 2] - np.minimum(pos["heel_l"][:, 2], pos["heel_r"][:, 2])
        rows = list(zip(hip[ok], knee[ok], ankle[ok], height[ok], strict=True))
    if not rows:
        # even the 90/90 pose violates the body's limits: keep it, so the range is a point
        pose = sitting_pose(body)
        pos = forward_kinematics(body, pose)
        rows.append((90.0, 90.0, 0.0, pos["seat_contact"][2] - pos["heel_l"][2]))
    arr = np.array(rows, dtype=np.float64)
    kin = SittingKinematics(body.name, float(alpha_deg), float(beta_deg),
                            arr[:, 0], arr[:, 1], arr[:, 2], arr[:, 3])
    if len(_CACHE) > 256:
        _CACHE.clear()
    _CACHE[key] = (body, kin)
    return kin


def _limits(body, joint):
    try:
        return body.joint(joint).dof("flexion").limits_deg
    except KeyError:
        return None


def _samples(centre, half_range, step, limits=None):
    """Angles in centre +- half_range, clipped to the joint's limits, ends included."""
    lo, hi = centre - half_range, centre + half_range
    if limits is not None:
        lo, hi = max(lo, limits[0]), min(hi, limits[1])
    if hi < lo:
        return np.array([centre])
    n = max(1, int(np.ceil((hi - lo) / step)))
    grid = np.linspace(lo, hi, n + 1)
    return np.unique(np.r_[grid, centre] if lo <= centre <= hi else grid)


def seat_axes(plane, up=(0.0, 0.0, 1.0)):
    """Horizontal unit vectors of a seat plane's two PCA box axes (major first)."""
    up = np.asarray(up, dtype=np.float64)
    out = []
    for j in (0, 1):
        a = plane.box.axes[:, j] - np.dot(plane.box.axes[:, j], up) * up
        out.append(a / max(np.linalg.norm(a), 1e-12))
    return out[0], out[1]


def _fits(value, ref, d_min, d_max):
    return d_min * ref <= value <= d_max * ref


def seat_slices(points_world, plane, *, slice_m=0.05):
    """Depth and middle of a plane in ``slice_m`` slices along its major axis.

    The part of :func:`seat_row` that does not depend on the body or the parameters
    (a sweep measures it once per plane).

    Returns
    -------
    dict
        ``u0`` (start of the first slice along the major axis, from the box centre),
        ``depth`` and ``mid`` (per slice, 0 where it has fewer than 5 points),
        ``slice_m``.
    """
    ax_major, ax_minor = seat_axes(plane)
    rel = points_world - plane.box.center
    u, v = rel @ ax_major, rel @ ax_minor
    k = np.floor((u - u.min()) / slice_m).astype(np.int64)
    n_slices = int(k.max()) + 1
    # per slice, the 2 % and 98 % quantiles of v, from one sort by (slice, v)
    order = np.lexsort((v, k))
    ks, vs = k[order], v[order]
    starts = np.searchsorted(ks, np.arange(n_slices))
    counts = np.bincount(k, minlength=n_slices)
    last = np.maximum(counts - 1, 0)
    lo = vs[np.minimum(starts + np.floor(0.02 * last).astype(np.int64), len(vs) - 1)]
    hi = vs[np.minimum(starts + np.ceil(0.98 * last).astype(np.int64), len(vs) - 1)]
    enough = counts >= 5
    return {"u0": float(u.min()), "depth": np.where(enough, (hi - lo) / 0.96, 0.0),
            "mid": np.where(enough, (hi + lo) / 2, 0.0), "slice_m": slice_m}


def seat_row(points_world, plane, width_ref_m, depth_ref_m, d_min, d_max, *, slice_m=0.05,
             slices=None):
    """The longest stretch along a plane's major axis whose depth fits a seated agent.

    Parameters
    ----------
    points_world : (K, 3) float64
        The plane's points, world frame.
    plane : Plane
    width_ref_m, depth_ref_m : float
        Hip breadth and thigh length of the body.
    d_min, d_max : float
    slices : dict, optional
        :func:`seat_slices` of the plane (with this ``slice_m``), where already measured.

    Returns
    -------
    dict or None
        ``length_m``, ``depth_m`` (median over the run), ``center`` (3,) world.
    """
    sl = slices if slices is not None else seat_slices(points_world, plane, slice_m=slice_m)
    slice_m = sl["slice_m"]
    depth, mid = sl["depth"], sl["mid"]
    fits = (depth >= d_min * depth_ref_m) & (depth <= d_max * depth_ref_m)
    best, start = None, None
    for i, f in enumerate(np.r_[fits, False]):
        if f and start is None:
            start = i
        elif not f and start is not None:
            if best is None or i - start > best[1] - best[0]:
                best = (start, i)
            start = None
    if best is None or (best[1] - best[0]) * slice_m < d_min * width_ref_m:
        return None
    a, b = best
    ax_major, ax_minor = seat_axes(plane)
    u0 = sl["u0"] + (a + b) / 2 * slice_m
    centre = plane.box.center + u0 * ax_major + float(np.median(mid[a:b])) * ax_minor
    return {"length_m": (b - a) * slice_m, "depth_m": float(np.median(depth[a:b])),
            "center": centre}


def check_sitting(plane, body, params, *, kinematics=None, points_world=None, slices=None):
    """Check the paper's f1 (sitting without backrest) on a plane in the world frame.

    Parameters
    ----------
    plane : affordances.geometry.Plane
        In the ``world`` frame (z up, floor at z = 0).
    body : affordances.agent.Body
    params : AffordanceParams
    kinematics : SittingKinematics, optional
        Precomputed for ``body`` and ``params`` (else computed and cached).
    points_world : (K, 3) float64, optional
        The plane's points; needed for the row-of-seats rule (``params.multi_seat``).
    slices : dict or callable, optional
        :func:`seat_slices` of the plane for that rule, or a function of no argument
        that returns it (called only where the rule is tried; a sweep measures the
        slices once per plane).

    Returns
    -------
    Check
        ``values``: ``height_m``, ``width_m`` (across the seated body), ``depth_m``
        (along the thighs), ``width_axis`` (3,), ``places`` (agents side by side),
        ``center`` (3,) where the agent sits (world), ``pose_index`` into the
        kinematics, ``height_range_m``.
    """
    kin = kinematics or sitting_kinematics(body, params.alpha_deg, params.beta_deg,
                                           ankle_tol_deg=params.ankle_tol_deg)
    dims = body.dimensions
    width_ref = dims.hip_breadth_sitting_m
    depth_ref = dims.buttock_popliteal_length_m
    reasons = []
    tilt = plane.tilt_deg((0.0, 0.0, 1.0))
    if tilt > params.horizontal_tol_deg:
        reasons.append(f"not horizontal: tilted {tilt:.0f} deg (tolerance "
                       f"{params.horizontal_tol_deg:.0f} deg)")
    height = float(plane.centroid[2])
    lo, hi = kin.min_height_m, kin.max_height_m
    if height < lo:
        reasons.append(f"too low: {height:.2f} m, the agent sits at {lo:.2f}-{hi:.2f} m with "
                       f"feet on the floor (alpha {params.alpha_deg:g}, beta {params.beta_deg:g})")
    elif height > hi:
        reasons.append(f"too high: {height:.2f} m, the agent sits at {lo:.2f}-{hi:.2f} m with "
                       f"feet on the floor (alpha {params.alpha_deg:g}, beta {params.beta_deg:g})")

    e_major, e_minor = (float(e) for e in plane.extents_m)
    ax_major, ax_minor = seat_axes(plane)
    d_min, d_max = params.d_min, params.d_max
    # either box axis may run across the seated body; try the major one across first
    width, depth, width_axis, places = None, None, None, 1
    centre = plane.box.center.copy()
    for across, along, axis in ((e_major, e_minor, ax_major), (e_minor, e_major, ax_minor)):
        if _fits(across, width_ref, d_min, d_max) and _fits(along, depth_ref, d_min, d_max):
            width, depth, width_axis = across, along, axis
            break
    # (a row is only looked for on planes that pass the height and tilt tests: it costs)
    if width is None and params.multi_seat and points_world is not None and not reasons \
            and e_major >= d_min * width_ref:
        sl = slices() if callable(slices) else slices
        row = seat_row(points_world, plane, width_ref, depth_ref, d_min, d_max, slices=sl)
        if row is not None:
            width, depth, width_axis = row["length_m"], row["depth_m"], ax_major
            places = max(1, int(width // width_ref))
            centre = row["center"]
    if width is None:
        width, depth, width_axis = e_major, e_minor, ax_major
        need = (f"{d_min * width_ref:.2f}-{d_max * width_ref:.2f} m across and "
                f"{d_min * depth_ref:.2f}-{d_max * depth_ref:.2f} m deep")
        small = (e_minor < d_min * min(width_ref, depth_ref)
                 or e_major < d_min * max(width_ref, depth_ref))
        what = "too small" if small else "too large"
        reasons.append(f"{what}: {e_major:.2f} x {e_minor:.2f} m, a seat for this body is {need} "
                       f"(D_min {d_min:g}, D_max {d_max:g} x hip breadth {width_ref:.2f} m, "
                       f"thigh length {depth_ref:.2f} m)")
    values = {
        "height_m": height, "width_m": width, "depth_m": depth, "width_axis": width_axis,
        "places": places, "height_range_m": (lo, hi), "center": centre,
        "pose_index": kin.pose_for_height(min(max(height, lo), hi)),
    }
    return Check(not reasons, tuple(reasons), values)


def check_clearance(points_world, center_world, height_m, params, *, ignore_rows=None):
    """Is there room for the seated trunk above a seat (not in the paper)?

    Parameters
    ----------
    points_world : (N, 3) float64
        The whole cloud, world frame (NaN rows allowed).
    center_world : (3,) float64
        Where the agent sits.
    height_m : float
        Seat height.
    params : AffordanceParams
    ignore_rows : (K,) int, optional
        Rows that do not count (the backrest the agent leans on).

    Returns
    -------
    Check
        ``values``: ``n_points`` in the column, ``lowest_m`` the lowest of them above
        the seat.
    """
    lo, hi = params.clearance_m
    if hi <= lo:
        return Check(True, (), {"n_points": 0})
    c = np.asarray(center_world, dtype=np.float64)
    r = params.clearance_radius_m
    # only points in the column's x band can be in the column (a slack of 1e-9 keeps
    # the test below exactly as on the whole cloud); the rest of the cloud is skipped
    with np.errstate(invalid="ignore"):
        rows = np.flatnonzero(np.abs(points_world[:, 0] - c[0]) <= r * (1.0 + 1e-9))
    if ignore_rows is not None and len(ignore_rows):
        rows = rows[~np.isin(rows, ignore_rows)]
    sel = points_world[rows]
    d = sel[:, :2] - c[:2]
    z = sel[:, 2] - height_m
    with np.errstate(invalid="ignore"):
        inside = (np.einsum("ij,ij->i", d, d) <= r ** 2) & (z >= lo) & (z <= hi)
    n = int(inside.sum())
    if n < 30:
        return Check(True, (), {"n_points": n})
    # what blocks the trunk covers much of the column's cross-section (a board, a box,
    # a table top); a table's edge over the seat's front or a stray point does not
    cell = 0.02
    cells = np.floor(d[inside] / cell).astype(np.int64)
    # distinct cells counted by one integer key each (np.unique over rows is slow)
    first, last = column_bounds(cells)
    keys = (cells[:, 0] - first[0]) * (last[1] - first[1] + 1) + (cells[:, 1] - first[1])
    covered = len(np.unique(keys)) * cell**2 / (np.pi * r**2)
    if covered < 1 / 3:
        return Check(True, (), {"n_points": n, "covered": covered})
    lowest = float(np.min(z[inside]))
    return Check(False, (f"no room above: something {lowest:.2f} m above the seat covers "
                         f"{min(covered, 1):.0%} of where the seated trunk goes "
                         f"({lo:g}-{hi:g} m above it)",),
                 {"n_points": n, "lowest_m": lowest, "covered": covered})
