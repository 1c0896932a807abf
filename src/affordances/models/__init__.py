"""Affordance models: the checks that decide what a plane affords to the agent."""

from ._backrest import (
    BackrestGeometry,
    back_contacts,
    backrest_geometry,
    check_backrest,
    near_seat,
    seat_frame,
)
from ._check import Check
from ._params import PAPER_DEFAULTS, AffordanceParams
from ._sitting import (
    SittingKinematics,
    check_clearance,
    check_sitting,
    seat_axes,
    seat_row,
    seat_slices,
    sitting_kinematics,
)

__all__ = [
    "AffordanceParams", "PAPER_DEFAULTS", "Check",
    "SittingKinematics", "sitting_kinematics", "check_sitting", "seat_axes", "seat_row",
    "check_clearance", "seat_slices",
    "check_backrest", "near_seat", "seat_frame", "back_contacts", "BackrestGeometry",
    "backrest_geometry",
]

from ._rules import (
    HOLOTOOLKIT_RULES,
    RulesConstants,
    RuleSeat,
    check_back_rule,
    check_sittable_rule,
    find_rule_seats,
    surface_area_m2,
)

__all__ += ["HOLOTOOLKIT_RULES", "RulesConstants", "RuleSeat", "check_sittable_rule",
            "check_back_rule", "find_rule_seats", "surface_area_m2"]

from ..geometry import PointIndex  # noqa: E402 (re-exported: fit_seat takes one)
from ._fit import (  # noqa: E402
    ROW_FREE,
    ROW_SUPPORTED,
    ROW_UNKNOWN,
    BackFit,
    SeatFit,
    fit_seat,
)
from ._fit_body import PoseTemplate, pose_template  # noqa: E402
from ._fit_params import FitParams  # noqa: E402
from ._support import SeatCandidate, seat_candidates  # noqa: E402

__all__ += ["FitParams", "SeatFit", "BackFit", "fit_seat", "PointIndex", "PoseTemplate",
            "pose_template", "SeatCandidate", "seat_candidates", "ROW_FREE", "ROW_SUPPORTED",
            "ROW_UNKNOWN"]
