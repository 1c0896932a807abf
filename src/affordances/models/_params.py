"""The affordance models' parameters (the paper's alpha, beta, gamma, D_min, D_max)."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace

from ..errors import ParameterError

__all__ = ["AffordanceParams", "PAPER_DEFAULTS"]


@dataclass(frozen=True)
class AffordanceParams:
    """Parameters of the sitting affordance models.

    The first five are the paper's; their defaults are its best values (Tab. 4:
    alpha = beta = 30 deg, gamma = 35 deg, D_min = 0.5, D_max = 1.4).

    Attributes
    ----------
    alpha_deg : float
        How far the hip joints may deviate from the sitting pose (90 deg flexion).
    beta_deg : float
        How far the knee joints may deviate from the sitting pose (90 deg flexion).
    gamma_deg : float
        How far the seated agent may recline its back to meet a backrest.
    d_min, d_max : float
        A plane's extent is valid between ``d_min`` and ``d_max`` times the body
        dimension it is compared with (seat: hip breadth and thigh length; backrest:
        back height and shoulder breadth).
    ankle_tol_deg : float
        Not in the paper, which only asks for both feet on the floor "for comfortable
        sitting": how far the ankles may leave neutral (shank square to the flat
        foot) in a sitting pose. It rules out lounging poses with the feet far out in
        front (the ankle's anatomical range alone allows 45 deg of plantarflexion).
    multi_seat : bool
        Not in the paper. A seat plane wider than ``d_max`` body widths whose depth
        still fits the thigh is read as a row of seats (a bench, a sofa) instead of
        being rejected as too large. ``False`` is the paper's rule exactly.
    horizontal_tol_deg : float
        A plane is horizontal (a seat candidate) when its normal is within this of up.
    vertical_tol_deg : float
        A plane is vertical (a backrest candidate) when it is within this of vertical;
        wide on purpose, so that ``gamma_deg`` decides about inclined backrests.
    forward_tilt_tol_deg : float
        How far a backrest may lean *towards* the seat (sensor noise, upright backs).
    knee_slack_m : float
        Not in the paper. With its back against the backrest, the agent's knees
        (the back of the knee, ``knee_back``) must reach past the seat's front edge,
        less this slack (cushions give, calves tolerate an edge): a seat deeper than
        the thighs (a 0.7 m deep bench before a footboard) is sat on without leaning
        back. 0.15 m lets a sofa's 0.55-0.65 m deep soft seat count for a body with
        0.49 m thighs (adult-50), as people do lean back on sofas; 0.08 m rejected
        a third of the synthetic sofas' backrests and changed nothing on the ``paper``
        set. ``inf`` turns the rule off.
    clearance_m : (float, float)
        Not in the paper. The seated trunk needs room: between these heights above
        the seat, a column of ``clearance_radius_m`` around the seat's centre must be
        (nearly) empty. A shelf board under the next board, the lower shelf of a desk,
        the underside of a table top seen from below are not seats. The lower bound
        leaves room for a bag or a cushion lying on the seat; ``(0, 0)`` is off.
    clearance_radius_m : float
    backrest_gap_m : float
        How far (horizontally) a backrest may be from the seat's box to be "close".
    reach_tol_m : float
        How far a backrest surface may lie from the reclined agent's back and still
        be reached (the agent shifts on the seat by this much).
    """

    alpha_deg: float = 30.0
    beta_deg: float = 30.0
    gamma_deg: float = 35.0
    d_min: float = 0.5
    d_max: float = 1.4
    ankle_tol_deg: float = 20.0
    multi_seat: bool = True
    horizontal_tol_deg: float = 15.0
    vertical_tol_deg: float = 60.0
    forward_tilt_tol_deg: float = 10.0
    knee_slack_m: float = 0.15
    clearance_m: tuple = (0.25, 0.75)
    clearance_radius_m: float = 0.10
    backrest_gap_m: float = 0.25
    reach_tol_m: float = 0.15

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name == "multi_seat":
                if not isinstance(value, bool):
                    raise ParameterError(f"multi_seat must be true or false, got {value!r}")
                continue
            if f.name == "knee_slack_m" and value == math.inf:
                continue
            if f.name == "clearance_m":
                try:
                    lo, hi = (float(v) for v in value)
                except (TypeError, ValueError):
                    raise ParameterError(f"clearance_m must be two heights, got {value!r}") \
                        from None
                if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
                    raise ParameterError(f"clearance_m must be 0 <= low <= high, got {value!r}")
                object.__setattr__(self, "clearance_m", (lo, hi))
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ParameterError(f"{f.name} must be a finite number, got {value!r}")
        for name in ("alpha_deg", "beta_deg", "gamma_deg", "ankle_tol_deg", "horizontal_tol_deg",
                     "vertical_tol_deg", "forward_tilt_tol_deg"):
            value = getattr(self, name)
            if not 0 <= value <= 90:
                raise ParameterError(f"{_flag(name)} must be between 0 and 90 degrees, got {value}")
        for name in ("d_min", "d_max", "backrest_gap_m", "reach_tol_m", "knee_slack_m",
                     "clearance_radius_m"):
            if getattr(self, name) < 0:
                raise ParameterError(
                    f"{_flag(name)} must not be negative, got {getattr(self, name)}")
        if self.d_max <= 0:
            raise ParameterError(f"d_max must be positive, got {self.d_max}")
        if self.d_min > self.d_max:
            raise ParameterError(
                f"d_min ({self.d_min}) must not be larger than d_max ({self.d_max})")

    def replace(self, **changes):
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def to_dict(self):
        return asdict(self)

    def paper_dict(self):
        """The five parameters of the paper, with the names of the JSON output."""
        return {"alpha": self.alpha_deg, "beta": self.beta_deg, "gamma": self.gamma_deg,
                "d_min": self.d_min, "d_max": self.d_max}


def _flag(name):
    return {"alpha_deg": "alpha", "beta_deg": "beta", "gamma_deg": "gamma"}.get(name, name)


PAPER_DEFAULTS = AffordanceParams(multi_seat=False, knee_slack_m=math.inf, clearance_m=(0.0, 0.0))
"""The paper's best parameters and rules, without this package's extensions."""
