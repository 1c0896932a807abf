"""The Open3D baseline: normals, iterative RANSAC, inliers split into connected pieces."""

import numpy as np
import pytest

from affordances.cloud import Intrinsics, PointCloud
from affordances.detect import build_environment, detect_in_environment, resolve_body
from affordances.errors import ParameterError
from affordances.geometry import RansacParams, connected_pieces, segment_ransac
from affordances.models import AffordanceParams

from .. import scenes

UP = np.array([0.0, 0.0, 1.0])




def test_two_seats_in_one_ransac_plane_are_two_pieces():
    rng = np.random.default_rng(0)
    a = scenes.noisy_rect(rng, (0, 0.4), (0, 0.4), 0.45, 3000)
    b = scenes.noisy_rect(rng, (1.0, 1.4), (0, 0.4), 0.45, 3000)
    floor = scenes.noisy_rect(rng, (-1, 2.5), (-1, 1.5), 0.0, 30000)
    planes = segment_ransac(np.r_[a, b, floor], up=UP, viewpoint=(0.7, -2.0, 1.4))
    seats = [p for p in planes if abs(p.centroid[2] - 0.45) < 0.02]
    assert len(seats) == 2
    assert {tuple(np.sort(p.index)[[0, -1]] // 3000) for p in seats} == {(0, 0), (1, 1)}
    for p in seats:
        np.testing.assert_allclose(p.extents_m, [0.4, 0.4], atol=0.03)
        assert p.normal[2] > 0.99
    assert planes[0].n_points > 29000 and abs(planes[0].centroid[2]) < 0.01


def test_inliers_whose_normal_disagrees_are_left_out():
    # a box standing on the floor: its sides cut the floor's RANSAC plane in a band of
    # inliers whose normals are horizontal
    rng = np.random.default_rng(1)
    floor = scenes.noisy_rect(rng, (-1, 1), (-1, 1), 0.0, 40000)
    side = np.c_[np.full(4000, 0.3), rng.uniform(-0.2, 0.2, 4000), rng.uniform(0, 0.4, 4000)]
    planes = segment_ransac(np.r_[floor, side], up=UP, viewpoint=(-2, 0, 1.5),
                            params=RansacParams(distance_m=0.03))
    ground = planes[0]
    assert abs(ground.centroid[2]) < 0.01
    low_side = np.flatnonzero(np.r_[np.zeros(40000), side[:, 2] < 0.02].astype(bool))
    assert len(np.intersect1d(ground.index, low_side)) < 0.1 * len(low_side)


def test_rows_are_the_callers_and_the_seed_fixes_the_result():
    rng = np.random.default_rng(2)
    pts = np.r_[scenes.noisy_rect(rng, (0, 1), (0, 1), 0.0, 5000),
                scenes.noisy_rect(rng, (0, 0.4), (0, 0.4), 0.5, 2000)]
    rows = np.arange(len(pts)) * 3 + 1
    a = segment_ransac(pts, up=UP, index=rows, seed=5)
    b = segment_ransac(pts, up=UP, index=rows, seed=5)
    assert [p.n_points for p in a] == [p.n_points for p in b]
    for p, q in zip(a, b, strict=True):
        np.testing.assert_array_equal(p.index, q.index)
    assert set(np.concatenate([p.index for p in a])) <= set(rows)


def test_timings_and_too_few_points():
    timings = {}
    assert segment_ransac(np.zeros((10, 3)), timings=timings) == []
    assert timings == {"normals": 0.0, "ransac": 0.0}
    rng = np.random.default_rng(3)
    segment_ransac(scenes.noisy_rect(rng, (0, 1), (0, 1), 0.0, 3000), timings=timings)
    assert timings["normals"] > 0 and timings["ransac"] > 0


def test_connected_pieces_largest_first():
    pts = np.array([[5.0, 0, 0], [0, 0, 0], [0.04, 0, 0], [0.08, 0.04, 0], [5.03, 0, 0],
                    [9.0, 9.0, 9.0]])
    np.testing.assert_array_equal(connected_pieces(pts, 0.05), [1, 0, 0, 0, 1, 2])
    assert connected_pieces(np.zeros((0, 3)), 0.05).shape == (0,)


def test_bad_parameters_are_rejected():
    with pytest.raises(ParameterError, match="distance_m must be positive"):
        RansacParams(distance_m=0)
    with pytest.raises(ParameterError, match="num_iterations must be at least 1"):
        RansacParams(num_iterations=0)
    with pytest.raises(ParameterError, match="max_angle_deg"):
        RansacParams(max_angle_deg=120)


def test_the_ransac_method_of_build_environment_finds_the_stool():
    from affordances.synth import CATALOG, PlacedObject, Scene, look_at, pose_2d, render_view

    k = Intrinsics.kinect(320, 240)  # a quarter of VGA keeps Open3D's normals quick
    stool = CATALOG["square_stool"](np.random.default_rng(3), name="stool")
    scene = Scene((PlacedObject(stool, pose_2d(2.0, 0.0, 0.0)),))
    view = render_view(scene, look_at((0.0, 0.0, 1.2), (2.0, 0.0, 0.4)), k,
                       np.random.default_rng(4))
    cloud = PointCloud(view.points_cam(), None, "camera", (k.height, k.width), k)
    env = build_environment(cloud, up=view.up_cam, method="ransac")
    assert env.method == "ransac"
    assert {"ground", "segmentation", "segmentation_normals", "segmentation_ransac"} <= set(
        env.timings_s)
    result = detect_in_environment(env, AffordanceParams(), resolve_body("adult-50"))
    assert result.affordances["sitting_without_backrest"]
    assert any(0.40 <= d.seat.height_m <= 0.55 for d in result.detections)
