import numpy as np
import pytest

from affordances.errors import ParameterError
from affordances.geometry import SegmentationParams, knn_normals, segment_planes, voxel_downsample

from .. import scenes

UP = np.array([0.0, 0.0, 1.0])




def _wall(rng, x, y0, y1, z0, z1, n, noise=0.002):
    return np.c_[np.full(n, x) + rng.normal(0, noise, n), rng.uniform(y0, y1, n),
                 rng.uniform(z0, z1, n)]


def test_two_seats_at_one_height_are_two_planes():
    # a global RANSAC plane would join them; region growing must not
    rng = np.random.default_rng(0)
    a = scenes.noisy_rect(rng, (0, 0.4), (0, 0.4), 0.45, 3000)
    b = scenes.noisy_rect(rng, (1.0, 1.4), (0, 0.4), 0.45, 3000)
    floor = scenes.noisy_rect(rng, (-1, 2.5), (-1, 1.5), 0.0, 30000)
    planes = segment_planes(np.r_[a, b, floor], up=UP, viewpoint=(0.7, -2.0, 1.4))
    seats = [p for p in planes if abs(p.centroid[2] - 0.45) < 0.02]
    assert len(seats) == 2
    for p in seats:
        np.testing.assert_allclose(p.extents_m, [0.4, 0.4], atol=0.03)
        assert p.normal[2] > 0.99
    assert {tuple(np.sort(p.index)[[0, -1]] // 3000) for p in seats} == {(0, 0), (1, 1)}


def test_seat_and_backrest_are_separate_planes_with_right_orientation():
    rng = np.random.default_rng(1)
    seat = scenes.noisy_rect(rng, (0, 0.42), (0, 0.42), 0.45, 4000)
    back = _wall(rng, 0.0, 0, 0.42, 0.5, 0.9, 4000)
    planes = segment_planes(np.r_[seat, back], up=UP, viewpoint=(2.0, 0.2, 1.2))
    assert len(planes) == 2
    tilts = sorted(round(p.tilt_deg(UP)) for p in planes)
    assert tilts[0] <= 2 and tilts[1] >= 88
    vertical = [p for p in planes if p.tilt_deg(UP) > 45][0]
    assert vertical.normal[0] > 0.99  # faces the viewpoint
    np.testing.assert_allclose(sorted(vertical.extents_m), [0.40, 0.42], atol=0.03)


def test_plane_indices_refer_to_the_callers_rows():
    rng = np.random.default_rng(2)
    pts = scenes.noisy_rect(rng, (0, 0.5), (0, 0.5), 0.4, 3000)
    rows = np.arange(3000) * 2 + 7
    planes = segment_planes(pts, up=UP, viewpoint=(0, -2, 1), index=rows)
    assert len(planes) == 1
    assert set(planes[0].index) <= set(rows)
    assert planes[0].n_points > 2900


def test_scatter_gives_no_plane():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-0.5, 0.5, (5000, 3))
    assert segment_planes(pts, viewpoint=(0, 0, -3)) == []


def test_voxel_downsample_maps_points_to_voxel_means():
    pts = np.array([[0.001, 0, 0], [0.003, 0, 0], [0.05, 0, 0]])
    centroids, vox = voxel_downsample(pts, 0.02)
    assert len(centroids) == 2
    np.testing.assert_allclose(centroids[vox[0]], [0.002, 0, 0])
    assert vox[0] == vox[1] != vox[2]


def test_knn_normals_on_a_tilted_plane():
    rng = np.random.default_rng(4)
    uv = rng.uniform(-1, 1, (2000, 2))
    n = np.array([0.0, np.sin(0.3), np.cos(0.3)])
    e1 = np.array([1.0, 0, 0])
    e2 = np.cross(n, e1)
    pts = uv[:, :1] * e1 + uv[:, 1:] * e2
    normals, variation, nb = knn_normals(pts, k=12)
    assert np.all(np.abs(normals @ n) > 0.999)
    assert nb.shape == (2000, 12)
    assert np.nanmax(variation) < 1e-6


def test_bad_segmentation_parameters_are_rejected():
    with pytest.raises(ParameterError, match="max_angle_deg"):
        SegmentationParams(max_angle_deg=95)
    with pytest.raises(ParameterError, match="voxel_size_m"):
        SegmentationParams(voxel_size_m=0)
