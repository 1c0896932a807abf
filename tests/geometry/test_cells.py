"""The cell-grid segmentation: cell moments and fits, planes, ground, detections.

Unit tests check the cells on analytic planes (exact normals, RMS 0, depth edges). The
planes and detections of ``build_environment(method="cells")`` are checked against the
reference, region growing (``method="region-growing"``), on rendered and real frames.

Tolerances, and why:

* detections: :func:`compare_detections` (the fast path's rule): the same affordances,
  seats matched one to one with heights within 3 cm and centres within 10 cm. The cell
  grid measures a plane on other pixels than the voxels of region growing (cells, and
  the pixels around them); 3 cm is the seat-height step the paper's sweep resolves.
* planes: the large planes a detection rests on (floor, seats, backrests) overlap the
  reference's with a pixel IoU of at least 0.8 (their rims differ by a cell or two);
* ground: up within 1 deg and the floor within 1 cm of :func:`estimate_ground`, as for
  the other organised path.
"""

import numpy as np
import pytest

from affordances import io
from affordances.cloud import Intrinsics, PointCloud
from affordances.detect import SEGMENTATION_METHODS, build_environment, detect_in_environment
from affordances.errors import InputError, NoFloorError, ParameterError
from affordances.evaluation import compare_detections
from affordances.geometry import (
    CellParams,
    cell_grid,
    estimate_ground,
    estimate_ground_cells,
    move_points,
    segment_cells,
)
from affordances.synth import CATALOG, PlacedObject, Scene, look_at, pose_2d, render_view

from .test_organized import BODY, PARAMS, _cloud, _real, _view

K = Intrinsics.kinect()


def _iou(a, b):
    a, b = set(a.tolist()), set(b.tolist())
    return len(a & b) / len(a | b)


# ---------------------------------------------------------------------------
# cells on analytic planes


def test_cells_of_a_fronto_parallel_and_a_tilted_plane():
    k = Intrinsics.kinect(160, 120)
    cells = cell_grid(k.backproject(np.full((120, 160), 2.0)), (120, 160))
    assert cells.shape == (15, 20) and len(cells) == 300
    np.testing.assert_array_equal(cells.counts, 64.0)
    np.testing.assert_allclose(np.abs(cells.normals[:, 2]), 1.0, atol=1e-9)
    np.testing.assert_allclose(cells.rms_m, 0.0, atol=1e-6)
    np.testing.assert_allclose(cells.centroids[:, 2], 2.0, atol=1e-12)
    assert not cells.edges.any()
    # a plane tilted 30 deg about the x axis: z = 2 + tan(30) y
    t = np.tan(np.radians(30))
    y_ray = (np.arange(120)[:, None] - k.cy) / k.fy
    z = np.broadcast_to(2.0 / (1.0 - t * y_ray), (120, 160))
    cells = cell_grid(k.backproject(z), (120, 160))
    want = np.array([0.0, -t, 1.0]) / np.hypot(1.0, t)
    np.testing.assert_allclose(np.abs(cells.normals @ want), 1.0, atol=1e-9)
    np.testing.assert_allclose(cells.rms_m, 0.0, atol=1e-6)


def test_cells_count_depth_edges_also_across_missing_pixels():
    k = Intrinsics.kinect(160, 120)
    depth = np.full((120, 160), 2.0)
    depth[:, 84:] = 3.0  # a step inside the 11th column of 8-pixel cells
    edges = cell_grid(k.backproject(depth), (120, 160)).edges.reshape(15, 20)
    assert (edges[:, 10] == 8).all() and edges[:, :10].sum() == 0 and edges[:, 11:].sum() == 0
    depth[:, 82:84] = 0.0  # the sensor's shadow: missing pixels before the step
    edges = cell_grid(k.backproject(depth), (120, 160)).edges.reshape(15, 20)
    assert (edges[:, 10] == 8).all()


def test_moved_cells_are_the_cells_of_the_moved_points():
    rng = np.random.default_rng(0)
    k = Intrinsics.kinect(80, 64)
    depth = 2.0 + 0.3 * rng.random((64, 80))
    depth[rng.random((64, 80)) < 0.1] = 0.0
    pts = k.backproject(depth)
    a2b = np.eye(4)
    a2b[:3, :3] = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    a2b[:3, 3] = [0.3, -1.0, 2.0]
    moved = move_points(pts, a2b)
    np.testing.assert_allclose(moved, pts @ a2b[:3, :3].T + a2b[:3, 3], atol=1e-12)
    assert np.isnan(moved[depth.ravel() == 0]).all()
    ref = cell_grid(moved, (64, 80), origin=a2b[:3, 3])
    got = cell_grid(pts, (64, 80)).moved(a2b)
    np.testing.assert_allclose(got.moments, ref.moments, atol=1e-9)
    np.testing.assert_allclose(got.centroids, ref.centroids, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", got.normals, ref.normals)), 1.0,
                               atol=1e-9)
    np.testing.assert_array_equal(got.edges, ref.edges)


def test_closed_form_fits_agree_with_lapack():
    from affordances.geometry._cells import _fit_many

    rng = np.random.default_rng(1)
    pts = rng.normal(size=(200, 40, 3)) * [1.0, 0.5, 0.01]
    pts = pts @ np.linalg.qr(rng.normal(size=(3, 3)))[0]
    mom = np.concatenate([np.full((200, 1), 40.0), pts.sum(axis=1)] + [
        np.einsum("ki,ki->k", pts[..., i], pts[..., j])[:, None]
        for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))], axis=1)
    centroids, normals, evals = _fit_many(mom, np.zeros(3))
    cov = np.einsum("kni,knj->kij", pts - pts.mean(axis=1, keepdims=True),
                    pts - pts.mean(axis=1, keepdims=True)) / 40
    w, v = np.linalg.eigh(cov)
    np.testing.assert_allclose(evals, w, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum("ki,ki->k", normals, v[:, :, 0])), 1.0,
                               atol=1e-7)
    np.testing.assert_allclose(centroids, pts.mean(axis=1), atol=1e-12)


def test_cell_params_and_inputs_are_checked():
    with pytest.raises(ParameterError, match="cell_px"):
        CellParams(cell_px=1)
    with pytest.raises(ParameterError, match="min_fill"):
        CellParams(min_fill=0.0)
    with pytest.raises(InputError, match="needs 12 rows"):
        cell_grid(np.zeros((10, 3)), (3, 4))
    k = Intrinsics.kinect(64, 48)
    pts = k.backproject(np.full((48, 64), 2.0))
    with pytest.raises(InputError, match="not those of a 64x48 cloud"):
        segment_cells(pts, (48, 64), cells=cell_grid(pts, (48, 64), cell_px=4))


# ---------------------------------------------------------------------------
# planes


def _floor_and_wall(k):
    """A floor 1.2 m below the camera and a wall 3 m ahead (analytic depth)."""
    v = np.arange(k.height)[:, None] - k.cy
    floor = np.where(v > 0, 1.2 * k.fy / np.maximum(v, 1e-9), np.inf)
    return np.broadcast_to(np.minimum(floor, 3.0), (k.height, k.width))


def test_a_floor_and_a_wall_are_two_planes_with_every_pixel():
    k = Intrinsics.kinect(320, 240)
    pts = k.backproject(_floor_and_wall(k))
    planes = segment_cells(pts, (240, 320), up=np.array([0.0, -1.0, 0.0]))
    assert len(planes) == 2
    by_normal = {int(np.argmax(np.abs(p.normal))): p for p in planes}
    np.testing.assert_allclose(by_normal[1].normal, [0.0, -1.0, 0.0], atol=1e-9)  # up
    np.testing.assert_allclose(np.abs(by_normal[2].normal), [0.0, 0.0, 1.0], atol=1e-9)
    assert by_normal[2].normal[2] < 0  # towards the sensor
    assert by_normal[1].n_points + by_normal[2].n_points == 240 * 320
    assert all(np.all(np.diff(p.index) > 0) for p in planes)
    assert max(p.rms_m for p in planes) < 1e-6


def test_cell_planes_match_region_growing_on_the_demo_scene():
    view = _view("demo")
    cloud = _cloud(view)
    ref = build_environment(cloud, up=view.up_cam, method="region-growing")
    env = build_environment(cloud, up=view.up_cam, method="cells")
    assert env.method == "cells"
    r_ref = detect_in_environment(ref, PARAMS, BODY)
    r_env = detect_in_environment(env, PARAMS, BODY)
    for a in r_ref.detections:  # the seats and backrests the detections rest on
        b = min(r_env.detections, key=lambda d: np.linalg.norm(d.seat.center - a.seat.center))
        assert _iou(ref.planes[a.seat.plane_id].index, env.planes[b.seat.plane_id].index) >= 0.8
        if a.backrest is not None:
            assert _iou(ref.planes[a.backrest.plane_id].index,
                        env.planes[b.backrest.plane_id].index) >= 0.8
    assert _iou(ref.planes[0].index, env.planes[0].index) >= 0.95  # the floor
    valid = cloud.valid
    for plane in env.planes:
        assert plane.index.dtype == np.int64 and valid[plane.index].all()
        if plane.tilt_deg([0, 0, 1]) < 30:
            assert plane.normal[2] > 0


# the rendered frames of the fast-path tests, and soft and curved furniture (a sofa's
# padded cushions, an office chair's curved backrest, an armchair)
RENDERED = ["demo", "tiny-0-0", "tiny-0-1", "tiny-1-0", "tiny-2-0", "round_stool",
            "dining_table", "office_chair", "square_stool"]


@pytest.mark.parametrize("name", RENDERED)
def test_cells_detect_what_region_growing_detects_on_rendered_frames(name):
    view = _view(name)
    cloud = _cloud(view)
    ref = detect_in_environment(build_environment(cloud, up=view.up_cam,
                                                  method="region-growing"), PARAMS, BODY)
    got = detect_in_environment(build_environment(cloud, up=view.up_cam, method="cells"),
                                PARAMS, BODY)
    ok, why = compare_detections(ref, got)
    assert ok, why


@pytest.mark.parametrize("kind,yaw", [("sofa", 200.0), ("armchair", 190.0),
                                      ("office_chair", 180.0)])
def test_cells_on_soft_seats_and_curved_backrests(kind, yaw):
    obj = CATALOG[kind](np.random.default_rng(5), name="obj")
    scene = Scene((PlacedObject(obj, pose_2d(2.0, 0.0, yaw)),))
    view = render_view(scene, look_at((0.0, 0.0, 1.3), (2.0, 0.0, 0.4)), K,
                       np.random.default_rng(6))
    cloud = _cloud(view)
    ref = detect_in_environment(build_environment(cloud, up=view.up_cam,
                                                  method="region-growing"), PARAMS, BODY)
    got = detect_in_environment(build_environment(cloud, up=view.up_cam, method="cells"),
                                PARAMS, BODY)
    assert ref.affordances["sitting_with_backrest"]  # the scene shows what it should
    ok, why = compare_detections(ref, got)
    assert ok, why


def test_cells_need_an_organised_cloud_and_say_so():
    assert "cells" in SEGMENTATION_METHODS
    view = _view("tiny-1-0")
    flat = PointCloud(_cloud(view).valid_points, None, "camera")
    with pytest.raises(InputError, match="'cells' needs an organised cloud"):
        build_environment(flat, method="cells")


# ---------------------------------------------------------------------------
# ground


@pytest.mark.parametrize("name", ["demo", "tiny-0-0", "tiny-2-0"])
def test_ground_from_cells_agrees_with_estimate_ground(name):
    view = _view(name)
    cloud = _cloud(view)
    cells = cell_grid(cloud.points, cloud.grid_shape)
    for up in (None, view.up_cam):
        ref = estimate_ground(cloud.valid_points, up=up)
        got = estimate_ground_cells(cells, cloud.points, cloud.grid_shape, up=up)
        assert np.degrees(np.arccos(min(1.0, ref.up @ got.up))) < 1.0
        assert abs(ref.floor_height_m - got.floor_height_m) < 0.01


def test_ground_from_cells_without_a_floor_says_what_to_pass():
    k = Intrinsics.kinect(160, 120)
    wall = k.backproject(np.full((120, 160), 2.0))
    cells = cell_grid(wall, (120, 160))
    with pytest.raises(NoFloorError, match="--floor-height"):
        estimate_ground_cells(cells, wall, (120, 160))
    g = estimate_ground_cells(cells, wall, (120, 160), up=[0, -1, 0], floor_height_m=-1.2)
    assert g.floor_height_m == -1.2 and g.floor_source == "given"


# ---------------------------------------------------------------------------
# real organised frames


REAL = [("tum_office", "tum_office_0"), ("pcl_office", "office1"),
        ("pcl_office", "region_growing"), ("nyu_dining", "nyu_1407")]


@pytest.mark.parametrize("dataset,frame_id", REAL[:1] + REAL[2:3])
def test_cells_detect_what_region_growing_detects_on_real_frames(real_data, dataset, frame_id):
    frame = _real(real_data, dataset, frame_id)
    ref = detect_in_environment(build_environment(frame.cloud, up=frame.up,
                                                  method="region-growing"), PARAMS, BODY)
    got = detect_in_environment(build_environment(frame.cloud, up=frame.up, method="cells"),
                                PARAMS, BODY)
    ok, why = compare_detections(ref, got)
    assert ok, why


def test_ground_from_cells_falls_back_to_points_where_cells_show_no_floor(monkeypatch):
    # (a shelf filling the view over a strip of floor fills too few whole cells: one
    # frame of the synthetic paper set) then the pixels decide, as on the other
    # organised path
    from affordances.geometry import _cells, estimate_ground_organized

    view = _view("tiny-0-0")
    cloud = _cloud(view)
    monkeypatch.setattr(_cells, "_floor_from_cells", lambda *a, **k: None)
    got = estimate_ground_cells(cell_grid(cloud.points, cloud.grid_shape), cloud.points,
                                cloud.grid_shape, up=view.up_cam)
    ref = estimate_ground_organized(cloud.points, cloud.grid_shape, up=view.up_cam)
    np.testing.assert_allclose(got.up, ref.up, atol=1e-12)
    assert got.floor_height_m == pytest.approx(ref.floor_height_m, abs=1e-12)
    assert abs(got.floor_height_m - view.floor_height) < 0.02


@pytest.mark.parametrize("dataset,frame_id", REAL)
def test_ground_from_cells_agrees_on_real_frames(real_data, dataset, frame_id):
    frame = _real(real_data, dataset, frame_id)
    cloud = frame.cloud
    ref = estimate_ground(cloud.valid_points, up=frame.up, frame=cloud.frame)
    got = estimate_ground_cells(cell_grid(cloud.points, cloud.grid_shape), cloud.points,
                                cloud.grid_shape, up=frame.up, frame=cloud.frame)
    assert np.degrees(np.arccos(min(1.0, ref.up @ got.up))) < 1.0
    assert abs(ref.floor_height_m - got.floor_height_m) < 0.01


def _both(frame):
    ref = build_environment(frame.cloud, up=frame.up, method="region-growing")
    env = build_environment(frame.cloud, up=frame.up, method="cells")
    return (ref, detect_in_environment(ref, PARAMS, BODY), env,
            detect_in_environment(env, PARAMS, BODY))


def test_office1_cells_give_the_affordances_of_region_growing(real_data):
    # office1's chair is a known miss of both (seen from behind, see README): both sit on
    # the storage boxes, on the same box top at 0.53 m; the lower box top region growing
    # takes (0.32 m) the cells take at the same height on a neighbouring box
    frame = _real(real_data, "pcl_office", "office1")
    _, ref, _, got = _both(frame)
    assert got.affordances == ref.affordances
    hr = sorted(round(d.seat.height_m, 1) for d in ref.detections)
    hg = sorted(round(d.seat.height_m, 1) for d in got.detections)
    assert hr == hg == [0.3, 0.5]


def test_nyu_dining_cells_find_the_chairs_with_backrest(real_data):
    # region growing is unstable on this frame and misses the backrests (see
    # test_organized.py); the cells find them, on the chairs, as the labels say
    frame = _real(real_data, "nyu_dining", "nyu_1407")
    _, ref, env, got = _both(frame)
    assert got.affordances == {"sitting_without_backrest": True, "sitting_with_backrest": True}
    assert ref.affordances["sitting_without_backrest"]
    masks = {o.name: io.object_point_mask(frame, o) for o in frame.objects}
    for d in got.detections:  # as tests/test_real_data.py asks of the default path
        rows = env.planes[d.seat.plane_id].index
        hosts = {n for n, m in masks.items() if m[rows].mean() >= 0.5}
        assert "table_1" not in hosts
        if d.affordance == "sitting_with_backrest":
            assert "chairs_all" in hosts


def test_rotated_second_moments_are_einsums_numbers():
    from affordances.geometry._cells import _rotate_sq
    from affordances.geometry._organized import _pack_sq, _unpack_sq

    rng = np.random.default_rng(3)
    for m in (1, 7, 4800):
        sq = _unpack_sq(rng.normal(size=(m, 6)) * rng.uniform(0.1, 10, size=(m, 1)))
        r = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        want = _pack_sq(np.einsum("ij,mjk,lk->mil", r, sq, r))
        assert np.array_equal(_rotate_sq(r, sq), want)
