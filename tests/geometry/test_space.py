"""Observed space (free, occupied, unknown) and local distance fields."""

import numpy as np
import pytest

from affordances.cloud import Intrinsics, PointCloud
from affordances.errors import InputError
from affordances.geometry import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    DepthSpace,
    OccupancySpace,
    TransformedSpace,
    depth_space,
    distance_field,
    space_from_cloud,
    virtual_depth_space,
)

K = Intrinsics(160, 120, 130.0, 130.0, 79.5, 59.5)


def _wall_and_box_depth():
    """A wall 3 m away with a box 1.5 m away in the left half, a hole of no depth."""
    depth = np.full((K.height, K.width), 3.0)
    depth[30:90, 20:70] = 1.5
    depth[100:, 140:] = 0.0  # no return
    return depth


def test_depth_space_free_before_a_surface_occupied_on_it_unknown_behind():
    space = DepthSpace(_wall_and_box_depth(), K, np.eye(4))
    # a ray through the middle of the image hits the wall at z = 3
    ray = np.array([0.0, 0.0, 1.0])
    states = space.classify(np.outer([1.0, 2.97, 3.0, 3.5], ray))  # margin 5 cm at 3 m
    assert states.tolist() == [FREE, OCCUPIED, OCCUPIED, UNKNOWN]
    # behind the box (pixel (45, 60) looks at it) it is unknown, in front free
    u, v = 45, 60
    d = np.array([(u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0])
    assert space.classify(np.outer([1.0, 1.5, 2.2], d)).tolist() == [FREE, OCCUPIED, UNKNOWN]
    # where no depth came back, and outside the image, nothing is known
    hole = np.array([(150 - K.cx) / K.fx, (110 - K.cy) / K.fy, 1.0])
    assert space.classify(np.outer([1.0], hole)).tolist() == [UNKNOWN]
    assert space.classify([[5.0, 0.0, 1.0], [0.0, 0.0, -1.0]]).tolist() == [UNKNOWN, UNKNOWN]


def test_depth_space_takes_queries_in_another_frame():
    cam2world = np.eye(4)
    cam2world[:3, 3] = [10.0, 0.0, 0.0]
    space = DepthSpace(_wall_and_box_depth(), K, cam2world)
    assert space.classify([[10.0, 0.0, 1.0], [10.0, 0.0, 3.0]]).tolist() == [FREE, OCCUPIED]
    shifted = TransformedSpace(space, cam2world)  # queries in the camera frame
    assert shifted.classify([[0.0, 0.0, 1.0]]).tolist() == [FREE]


def test_depth_space_of_an_organised_cloud_fits_missing_intrinsics():
    depth = _wall_and_box_depth()
    pts = K.backproject(depth)
    with_k = depth_space(PointCloud(pts, grid_shape=depth.shape, intrinsics=K))
    without_k = depth_space(PointCloud(pts, grid_shape=depth.shape))
    k = without_k.intrinsics
    assert (k.fx, k.fy, k.cx, k.cy) == pytest.approx((K.fx, K.fy, K.cx, K.cy), abs=1e-6)
    probes = np.random.default_rng(0).uniform([-1.5, -1.2, 0.5], [1.5, 1.2, 4.0], (2000, 3))
    assert np.array_equal(with_k.classify(probes), without_k.classify(probes))
    with pytest.raises(InputError, match="organised cloud in the camera frame"):
        depth_space(PointCloud(pts[np.isfinite(pts[:, 0])]))


def test_virtual_depth_space_of_a_single_view_cloud_matches_its_depth_image():
    rng = np.random.default_rng(1)
    depth = _wall_and_box_depth()
    pts = K.backproject(depth)
    pts = pts[np.isfinite(pts[:, 0])]
    pts = pts[rng.permutation(len(pts))]  # unorganised: order lost
    true = DepthSpace(depth, K, np.eye(4))
    virtual = virtual_depth_space(pts)
    assert virtual is not None
    probes = np.concatenate([pts[::40] * s for s in (0.6, 1.0, 1.3)])
    agree = np.mean(virtual.classify(probes) == true.classify(probes))
    assert agree > 0.95
    cloud = PointCloud(pts, frame="gravity")
    assert space_from_cloud(cloud)[1] == "virtual-depth"


def test_a_cloud_of_two_views_has_no_single_view_space():
    depth = _wall_and_box_depth()
    a = K.backproject(depth)
    a = a[np.isfinite(a[:, 0])]
    # the same scene seen from 1.5 m to the side, merged into one cloud
    b = a.copy()
    b[:, 0] += 1.5
    merged = np.concatenate([a, b * [1.0, 1.0, 0.7]])
    assert virtual_depth_space(merged) is None
    space, kind = space_from_cloud(PointCloud(merged, frame="gravity"))
    assert kind == "occupancy" and isinstance(space, OccupancySpace)


def test_occupancy_space_knows_only_where_points_are():
    pts = np.c_[np.linspace(0, 1, 101), np.zeros(101), np.zeros(101)]
    space = OccupancySpace(pts, voxel_m=0.04)
    assert space.classify([[0.5, 0.0, 0.0], [0.5, 0.03, 0.0], [0.5, 0.5, 0.0]]).tolist() == \
        [OCCUPIED, OCCUPIED, UNKNOWN]
    # a scan that samples every surface: empty within its bounds, unknown beyond them
    box = np.random.default_rng(0).uniform(0, 1, (2000, 3))
    box[:, 2] = np.round(box[:, 2])  # a floor and a ceiling
    scan = OccupancySpace(box, voxel_m=0.04, free_inside=True)
    assert scan.classify([[0.5, 0.5, 0.5], [0.5, 0.5, 1.5], [0.5, 0.5, 0.0]]).tolist() == \
        [FREE, UNKNOWN, OCCUPIED]


def test_distance_field_measures_the_distance_to_the_nearest_surface():
    grid = np.mgrid[0:1:0.01, 0:1:0.01].reshape(2, -1).T
    wall = np.c_[np.full(len(grid), 0.5), grid]          # the plane x = 0.5
    f = distance_field(wall, [0, 0, 0], [1, 1, 1], voxel_m=0.02)
    d = f.distance([[0.1, 0.5, 0.5], [0.45, 0.5, 0.5], [0.5, 0.5, 0.5], [2.0, 0.5, 0.5]])
    assert d[:3] == pytest.approx([0.4, 0.06, 0.0], abs=0.021)
    assert d[3] == np.inf  # off the grid: nothing known to be there
    # a single stray point is not a surface when two are asked for
    stray = distance_field(np.array([[0.5, 0.5, 0.5]]), [0, 0, 0], [1, 1, 1], voxel_m=0.05,
                           min_count=2)
    assert not stray.occupied.any() and np.isinf(stray.distance([[0.5, 0.5, 0.5]])[0])


def test_distance_field_holds_the_nearest_occupied_voxels_mean_point():
    # brute force: for every voxel, the nearest occupied voxel by centres, and the mean
    # of that voxel's points (a tie is broken by the transform, so voxels with a tie are
    # compared by their distance only)
    rng = np.random.default_rng(4)
    pts = np.r_[rng.uniform([0.1, 0.1, 0.1], [0.3, 0.5, 0.2], (300, 3)),
                rng.uniform([0.5, 0.2, 0.3], [0.52, 0.4, 0.5], (200, 3))]
    f = distance_field(pts, [0, 0, 0], [0.6, 0.6, 0.6], voxel_m=0.05, min_count=1)
    cells, inside = f.cells(pts)
    assert inside.all()
    flat = np.ravel_multi_index(cells.T, f.shape)
    occ = np.unique(flat)
    mean = np.array([pts[flat == v].mean(axis=0) for v in occ])
    centres = f.centres(np.argwhere(np.ones(f.shape, dtype=bool)))
    occ_centres = f.centres(np.array(np.unravel_index(occ, f.shape)).T)
    d2 = ((centres[:, None, :] - occ_centres[None, :, :]) ** 2).sum(axis=-1)
    best = d2.min(axis=1)
    unique = (np.abs(d2 - best[:, None]) < 1e-12).sum(axis=1) == 1
    got = f.nearest_m.reshape(-1, 3)
    want = mean[d2.argmin(axis=1)].astype(np.float32)
    assert unique.sum() > 100
    assert np.array_equal(got[unique], want[unique])
    # every voxel's point is one of the means, at its nearest occupied voxel's distance
    owner = np.argmin(np.abs(got[:, None, :] - mean[None].astype(np.float32)).sum(-1), axis=1)
    assert np.allclose(got, mean[owner].astype(np.float32))
    assert np.allclose(d2[np.arange(len(owner)), owner], best)
    # the columns are what lookups read: the same numbers
    assert all(np.array_equal(f.nearest_xyz_m[k], got[:, k].astype(np.float64))
               for k in range(3))


def test_distance_field_nearest_points_heights_and_distances_agree():
    grid = np.mgrid[0:1:0.01, 0:1:0.01].reshape(2, -1).T
    floor = np.c_[grid, np.full(len(grid), 0.2)]         # the plane z = 0.2
    f = distance_field(floor, [0, 0, 0], [1, 1, 1], voxel_m=0.04)
    q = np.array([[0.5, 0.5, 0.7], [0.3, 0.6, 0.2], [-0.5, 0.5, 0.5], [0.5, 1.5, 0.5],
                  [np.nan, 0.5, 0.5]])
    d, near = f.nearest(q)
    dz, z = f.nearest_z(q)
    assert np.array_equal(d, dz) and np.array_equal(d, f.distance(q))
    assert np.array_equal(near[:, 2], z, equal_nan=True)
    assert near[0, 2] == pytest.approx(0.2, abs=1e-6) and d[0] == pytest.approx(0.5, abs=0.03)
    assert np.isinf(d[2:]).all() and np.isnan(near[2:]).all()
    assert np.isfinite(near[:2]).all()
