"""What the body fit needs of a posed body, computed once per body and pose.

A seated pose is fixed by the leg angles (hip and knee flexion, the ankle keeping the foot
flat) and the trunk's recline; the scene only decides where it is placed and which way it
faces. So the capsule samples, the sites the fit reads (buttocks, knees, heels, toes, the
back-contact segment) and the grid under the seat are computed here in the agent frame,
cached per body and pose, and moved into the scene by a rigid transform per hypothesis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..agent import GROUPS, body_capsules, capsule_samples, forward_kinematics, sitting_pose

__all__ = ["PoseTemplate", "pose_template", "COLLISION_GROUPS", "SEAT_GROUPS"]

COLLISION_GROUPS = ("buttocks", "thigh", "shank", "foot", "trunk", "head")
"""Groups whose capsules must stay out of occupied space (the arms can move aside)."""
SEAT_GROUPS = ("buttocks", "thigh")
"""Groups that rest on the seat (their tolerance is the cushion's give)."""


@dataclass(frozen=True, eq=False)
class PoseTemplate:
    """One seated pose of one body, in the agent frame (x forward, y left, z up, pelvis).

    Attributes
    ----------
    hip_flexion_deg, knee_flexion_deg, ankle_deg, recline_deg : float
    capsules : tuple of Capsule
    samples : (S, 3) float64
        Points along the capsules' axes.
    radius_m : (S,) float64
    group : (S,) int64
        Index into :data:`affordances.agent.GROUPS`.
    sites : dict
        Name -> (3,) position: ``buttock_rear``, ``seat_contact``, ``knee_back_l/_r``,
        ``heel_l/_r``, ``foot_l/_r`` (toes), ``back_lower``, ``back_upper``.
    seat_z_m : float
        The seat surface (under the buttocks) relative to the pelvis (negative).
    seat_height_m : float
        Seat surface above the soles.
    joints : dict
        Every joint's position.
    """

    hip_flexion_deg: float
    knee_flexion_deg: float
    ankle_deg: float
    recline_deg: float
    capsules: tuple
    samples: np.ndarray
    radius_m: np.ndarray
    group: np.ndarray
    sites: dict
    seat_z_m: float
    seat_height_m: float
    joints: dict

    def group_mask(self, names):
        """(S,) bool: samples of the named groups."""
        idx = [GROUPS.index(n) for n in names]
        return np.isin(self.group, idx)


_CACHE: dict = {}


def pose_template(body, hip_flexion_deg, knee_flexion_deg, ankle_deg, recline_deg=0.0, *,
                  spacing_m=0.03):
    """The :class:`PoseTemplate` of a seated pose (cached per body, angles and spacing).

    The seat surface is where the upright pose's ``seat_contact`` is; reclining turns the
    trunk about the hips (``seat_contact`` drops by under a centimetre) and the seat stays.

    Examples
    --------
    >>> from affordances.agent import load_body
    >>> t = pose_template(load_body("adult-50"), 90, 90, 0)
    >>> round(t.seat_height_m, 3), round(t.sites["back_upper"][2] - t.seat_z_m, 3)
    (0.409, 0.504)
    """
    key = (id(body), round(float(hip_flexion_deg), 2), round(float(knee_flexion_deg), 2),
           round(float(ankle_deg), 2), round(float(recline_deg), 2), round(float(spacing_m), 4))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is body:
        return hit[1]
    pose = sitting_pose(body, hip_flexion_deg=hip_flexion_deg, knee_flexion_deg=knee_flexion_deg,
                        ankle_deg=ankle_deg, trunk_recline_deg=recline_deg)
    frames = forward_kinematics(body, pose, return_frames=True)
    joints = {k: T[:3, 3].copy() for k, T in frames.items()}
    # the upright pose of these legs: this one, or the (cached) template without recline
    upright = joints if float(recline_deg) == 0.0 else pose_template(
        body, hip_flexion_deg, knee_flexion_deg, ankle_deg, 0.0, spacing_m=spacing_m).joints
    capsules = body_capsules(body, frames=frames)
    samples, radius, group, _ = capsule_samples(capsules, spacing_m)
    names = ("buttock_rear", "seat_contact", "knee_back_l", "knee_back_r", "heel_l", "heel_r",
             "foot_l", "foot_r", "back_lower", "back_upper")
    sites = {n: joints[n].copy() for n in names}
    # the buttocks' rear and the seat stay where the upright pose has them
    sites["buttock_rear"] = upright["buttock_rear"].copy()
    seat_z = float(upright["seat_contact"][2])
    soles = min(joints["heel_l"][2], joints["heel_r"][2])
    t = PoseTemplate(float(hip_flexion_deg), float(knee_flexion_deg), float(ankle_deg),
                     float(recline_deg), capsules, samples, radius, group, sites, seat_z,
                     float(seat_z - soles), joints)
    if len(_CACHE) > 4096:
        _CACHE.clear()
    _CACHE[key] = (body, t)
    return t
