import numpy as np
import pytest

from affordances.agent import load_body
from affordances.geometry import make_plane
from affordances.models import AffordanceParams, check_backrest, near_seat

from ..scenes import tilted_panel

BODY = load_body("adult-50")
UP = np.array([0.0, 0.0, 1.0])
PARAMS = AffordanceParams()


def _seat(rng, x=1.0, depth=0.40, width=0.42, h=0.45):
    n = 3000
    pts = np.c_[rng.uniform(x - depth / 2, x + depth / 2, n), rng.uniform(-width / 2, width / 2, n),
                np.full(n, h)]
    return make_plane(pts, np.arange(n), up=UP), pts


def _back(rng, recline=8.0, height=0.45, width=0.40, x=1.2, bottom=0.48, facing=(-1, 0, 0)):
    pts = tilted_panel(rng, [x, 0.0, bottom], width, height, recline, facing)
    return make_plane(pts, np.arange(len(pts)), viewpoint=(0, 0, 1.3)), pts


def _check(seat, back, params=PARAMS):
    return check_backrest(seat[0], seat[1], back[0], back[1], BODY, params)


def test_upright_backrest_behind_the_seat_supports_the_back():
    rng = np.random.default_rng(0)
    seat, back = _seat(rng), _back(rng)
    assert near_seat(seat[0], back[0], back[1], PARAMS, back_height_m=0.58)
    chk = _check(seat, back)
    assert chk.ok, chk.reasons
    assert chk.values["recline_deg"] == pytest.approx(8.0, abs=1.5)
    np.testing.assert_allclose(chk.values["forward"], [-1, 0, 0], atol=0.05)


def test_recline_beyond_gamma_is_rejected_and_accepted_with_larger_gamma():
    rng = np.random.default_rng(1)
    seat, back = _seat(rng), _back(rng, recline=40.0)
    chk = _check(seat, back)
    assert not chk and "reclined 40 deg: more than gamma 35" in chk.reason
    assert _check(seat, back, PARAMS.replace(gamma_deg=45))


def test_backrest_leaning_over_the_seat_is_rejected():
    rng = np.random.default_rng(2)
    chk = _check(_seat(rng), _back(rng, recline=-25.0))
    assert not chk and "towards the seat" in chk.reason


def test_backrest_out_of_reach_is_rejected():
    rng = np.random.default_rng(3)
    seat = _seat(rng)
    far = _back(rng, x=1.6)
    assert not near_seat(seat[0], far[0], far[1], PARAMS, back_height_m=0.58)
    chk = _check(seat, far)
    assert not chk and "out of reach" in chk.reason
    high = _back(rng, bottom=1.2, height=0.4)  # a shelf board above the head
    chk = _check(seat, high)
    assert not chk and "out of reach" in chk.reason


def test_wall_behind_a_stool_is_too_large_to_be_a_backrest():
    rng = np.random.default_rng(4)
    seat = _seat(rng, width=0.34, depth=0.34)
    wall = _back(rng, recline=0.0, height=2.4, width=3.0, bottom=0.0, x=1.25)
    chk = _check(seat, wall)
    assert not chk
    assert "too tall" in chk.reason and "too wide" in chk.reason


def test_backrest_size_compared_with_the_back():
    rng = np.random.default_rng(5)
    seat = _seat(rng)
    low = _back(rng, height=0.14, bottom=0.65)  # a lumbar pad only
    chk = _check(seat, low)
    assert not chk and "too short" in chk.reason
    assert _check(seat, low, PARAMS.replace(d_min=0.2)).reasons == ()


def test_near_seat_prune_never_drops_a_plane_within_the_gap():
    # the cheap test ahead of the exact one must only skip planes the exact one rejects
    from affordances.models._backrest import _horizontal_distance_to_box

    rng = np.random.default_rng(11)
    seat = _seat(rng)
    gap, n_near = PARAMS.backrest_gap_m, 0
    for _ in range(60):
        x, y = rng.uniform(0.3, 1.9), rng.uniform(-0.7, 0.7)
        facing = (-np.sign(x - 1.0) or -1.0, 0.0, 0.0)
        back = _back(rng, x=x, facing=facing, width=rng.uniform(0.1, 0.6),
                     bottom=rng.uniform(0.2, 0.9))
        pts = back[1] + [0.0, y, 0.0]
        plane = make_plane(pts, np.arange(len(pts)), viewpoint=(0, 0, 1.3))
        z = pts[:, 2]
        exact = (z.max() >= 0.45 + 0.1 and z.min() <= 0.45 + 0.58 and
                 _horizontal_distance_to_box(pts[:, :2], seat[0]).min() <= gap)
        n_near += exact
        assert near_seat(seat[0], plane, pts, PARAMS, back_height_m=0.58) == exact
    assert 5 < n_near < 55
