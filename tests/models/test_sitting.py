import numpy as np
import pytest

from affordances.agent import load_body
from affordances.errors import ParameterError
from affordances.geometry import make_plane
from affordances.models import AffordanceParams, check_sitting, sitting_kinematics

BODY = load_body("adult-50")
UP = np.array([0.0, 0.0, 1.0])


def seat_points(width, depth, height, yaw_deg=0.0, n=3000, seed=0):
    rng = np.random.default_rng(seed)
    local = np.c_[rng.uniform(-width / 2, width / 2, n), rng.uniform(-depth / 2, depth / 2, n)]
    a = np.radians(yaw_deg)
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return np.c_[local @ rot.T + [1.0, 0.3], np.full(n, height)]


def seat_plane(width, depth, height, yaw_deg=0.0, n=3000, seed=0):
    pts = seat_points(width, depth, height, yaw_deg, n, seed)
    return make_plane(pts, np.arange(len(pts)), up=UP)


def test_height_range_comes_from_the_kinematics_and_grows_with_alpha_beta():
    narrow = sitting_kinematics(BODY, 20, 20)
    paper = sitting_kinematics(BODY, 30, 30)
    wide = sitting_kinematics(BODY, 50, 50)
    assert narrow.min_height_m > paper.min_height_m >= wide.min_height_m - 1e-9
    assert narrow.max_height_m < paper.max_height_m < wide.max_height_m
    # the 90/90 pose sits at the popliteal height
    assert paper.nominal_height_m == pytest.approx(BODY.dimensions.popliteal_height_m, abs=0.005)
    # and a taller body sits higher
    tall = sitting_kinematics(load_body("male-95"), 30, 30)
    assert tall.max_height_m > paper.max_height_m + 0.05


def test_every_sampled_pose_keeps_the_feet_flat_and_within_limits():
    from affordances.agent import forward_kinematics, sitting_pose

    kin = sitting_kinematics(BODY, 30, 30)
    for i in range(0, len(kin.seat_height_m), 37):
        pose = sitting_pose(BODY, hip_flexion_deg=kin.hip_flexion_deg[i],
                            knee_flexion_deg=kin.knee_flexion_deg[i], ankle_deg=kin.ankle_deg[i])
        assert BODY.check_pose(pose) == ()
        pos = forward_kinematics(BODY, pose)
        assert pos["foot_l"][2] == pytest.approx(pos["heel_l"][2], abs=0.03)  # sole level
        h = pos["seat_contact"][2] - pos["heel_l"][2]
        assert h == pytest.approx(kin.seat_height_m[i], abs=1e-9)


@pytest.mark.parametrize("yaw", [0.0, 37.0, 90.0])
def test_a_chair_sized_seat_at_chair_height_affords_sitting(yaw):
    chk = check_sitting(seat_plane(0.42, 0.40, 0.45, yaw), BODY, AffordanceParams())
    assert chk.ok, chk.reasons
    assert chk.values["height_m"] == pytest.approx(0.45, abs=1e-6)
    assert chk.values["places"] == 1


@pytest.mark.parametrize("height, word", [(0.08, "too low"), (0.76, "too high")])
def test_heights_outside_the_reach_of_the_legs_are_rejected_with_a_reason(height, word):
    chk = check_sitting(seat_plane(0.42, 0.40, height), BODY, AffordanceParams())
    assert not chk
    assert chk.reason.startswith(word)
    assert "feet on the floor" in chk.reason


def test_larger_alpha_beta_reach_a_lower_seat():
    low = seat_plane(0.42, 0.40, 0.22)
    assert not check_sitting(low, BODY, AffordanceParams(alpha_deg=20, beta_deg=20))
    assert check_sitting(low, BODY, AffordanceParams(alpha_deg=30, beta_deg=30))


def test_sizes_between_d_min_and_d_max_of_the_body():
    params = AffordanceParams()
    small = check_sitting(seat_plane(0.15, 0.12, 0.45), BODY, params)
    assert not small and "too small" in small.reason and "D_min 0.5" in small.reason
    # the paper's example: a tighter D range rejects a seat the default accepts
    stool = seat_plane(0.30, 0.30, 0.45)
    assert check_sitting(stool, BODY, params)
    assert not check_sitting(stool, BODY, params.replace(d_min=0.8, d_max=1.1))


def test_bench_is_a_row_of_seats_but_not_in_the_papers_strict_rule():
    pts = seat_points(1.5, 0.40, 0.45, yaw_deg=20, n=8000)
    bench = make_plane(pts, np.arange(len(pts)), up=UP)
    chk = check_sitting(bench, BODY, AffordanceParams(), points_world=pts)
    assert chk and chk.values["places"] == 3
    assert chk.values["width_m"] == pytest.approx(1.5, abs=0.06)
    assert chk.values["depth_m"] == pytest.approx(0.40, abs=0.02)
    strict = check_sitting(bench, BODY, AffordanceParams(multi_seat=False), points_world=pts)
    assert not strict and "too large" in strict.reason


def test_a_spur_merged_into_a_bench_does_not_make_it_too_deep():
    # a bench whose plane picked up a strip of a neighbouring surface at one end
    bench = seat_points(1.2, 0.45, 0.46, n=9000)
    spur = seat_points(0.10, 0.40, 0.46, n=1000, seed=1) + [0.55, 0.42, 0.0]
    pts = np.r_[bench, spur]
    plane = make_plane(pts, np.arange(len(pts)), up=UP)
    assert not check_sitting(plane, BODY, AffordanceParams(multi_seat=False), points_world=pts)
    chk = check_sitting(plane, BODY, AffordanceParams(), points_world=pts)
    assert chk and chk.values["depth_m"] == pytest.approx(0.45, abs=0.03)
    assert chk.values["places"] == 2
    assert chk.values["center"][0] < 1.0  # the row's middle, away from the spur


def test_bed_is_too_large_in_every_mode():
    pts = seat_points(2.0, 1.6, 0.50, n=20000)
    bed = make_plane(pts, np.arange(len(pts)), up=UP)
    for multi in (True, False):
        chk = check_sitting(bed, BODY, AffordanceParams(multi_seat=multi), points_world=pts)
        assert not chk and "too large" in chk.reason


def test_tilted_plane_is_not_a_seat():
    rng = np.random.default_rng(3)
    uv = rng.uniform(-0.2, 0.2, (2000, 2))
    a = np.radians(30)
    pts = np.c_[uv[:, 0] * np.cos(a), uv[:, 1], 0.45 + uv[:, 0] * np.sin(a)]
    chk = check_sitting(make_plane(pts, np.arange(2000), up=UP), BODY, AffordanceParams())
    assert not chk and "not horizontal" in chk.reason


@pytest.mark.parametrize("kwargs, match", [
    ({"d_min": 1.5, "d_max": 1.4}, "d_min .* must not be larger than d_max"),
    ({"alpha_deg": 95}, "alpha must be between 0 and 90"),
    ({"gamma_deg": -1}, "gamma must be between 0 and 90"),
    ({"d_min": -0.1}, "d_min must not be negative"),
    ({"beta_deg": float("nan")}, "beta_deg must be a finite number"),
])
def test_impossible_parameters_are_refused(kwargs, match):
    with pytest.raises(ParameterError, match=match):
        AffordanceParams(**kwargs)


def test_clearance_rejects_a_board_above_but_not_a_table_edge():
    from affordances.models import check_clearance

    rng = np.random.default_rng(11)
    params = AffordanceParams()
    seat = seat_points(0.4, 0.3, 0.40, n=2000)
    board = seat_points(0.8, 0.3, 0.75, n=4000, seed=2)  # the next shelf board up
    centre = np.array([1.0, 0.3, 0.40])
    assert check_clearance(seat, centre, 0.40, params)
    chk = check_clearance(np.r_[seat, board], centre, 0.40, params)
    assert not chk and "no room above" in chk.reason
    # a table top overhanging only the front 3 cm of the column still leaves room
    edge = np.c_[rng.uniform(1.07, 1.10, 800), rng.uniform(0.2, 0.4, 800), np.full(800, 0.72)]
    assert check_clearance(np.r_[seat, edge], centre, 0.40, params)
    assert check_clearance(np.r_[seat, board], centre, 0.40,
                           params.replace(clearance_m=(0.0, 0.0)))


def test_clearance_counts_the_covered_cells_of_the_column():
    from affordances.models import check_clearance

    params = AffordanceParams()
    r, (lo, hi) = params.clearance_radius_m, params.clearance_m
    centre = np.array([1.0, 0.3, 0.40])
    outcomes = set()
    for seed, n, x_hi in ((0, 1500, 1.0), (1, 3000, 1.2), (2, 800, 1.1), (3, 3000, 0.93)):
        rng = np.random.default_rng(seed)
        # a partial board above the seat: points in part of the trunk's column
        pts = np.c_[rng.uniform(0.9, x_hi, n), rng.uniform(0.1, 0.5, n),
                    np.full(n, 0.40 + (lo + hi) / 2)]
        chk = check_clearance(pts, centre, 0.40, params)
        d = pts[:, :2] - centre[:2]
        inside = (d ** 2).sum(axis=1) <= r ** 2
        want = len(np.unique(np.floor(d[inside] / 0.02).astype(np.int64), axis=0)) \
            * 0.02 ** 2 / (np.pi * r ** 2)
        assert chk.values["n_points"] == inside.sum() >= 30
        assert chk.values["covered"] == pytest.approx(want, rel=1e-12)
        assert bool(chk) == (want < 1 / 3)
        outcomes.add(bool(chk))
    assert outcomes == {True, False}
