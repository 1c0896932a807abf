import numpy as np
import pytest

from affordances.errors import InputError
from affordances.geometry import pca_box


def test_box_of_a_rotated_rectangle_recovers_size_and_normal():
    rng = np.random.default_rng(0)
    local = np.c_[rng.uniform(-0.3, 0.3, 4000), rng.uniform(-0.2, 0.2, 4000), np.zeros(4000)]
    a = np.radians(30)
    rot = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    pts = local @ rot.T + [1.0, 2.0, 0.45]
    box = pca_box(pts)
    np.testing.assert_allclose(box.extents_m[:2], [0.6, 0.4], atol=0.01)
    assert abs(abs(box.normal[2]) - 1) < 1e-9
    np.testing.assert_allclose(abs(box.axes[:, 0] @ rot[:, 0]), 1, atol=1e-3)
    np.testing.assert_allclose(box.center, [1.0, 2.0, 0.45], atol=0.01)
    assert np.linalg.det(box.axes) == pytest.approx(1.0)


def test_untrimmed_box_contains_all_points():
    rng = np.random.default_rng(1)
    pts = rng.normal(size=(300, 3)) * [1.0, 0.5, 0.1]
    box = pca_box(pts, trim=0)
    local = (pts - box.center) @ box.axes
    assert np.all(np.abs(local) <= box.extents_m / 2 + 1e-9)
    assert box.corners().shape == (8, 3)


def test_a_stray_point_does_not_widen_the_box():
    rng = np.random.default_rng(5)
    seat = np.c_[rng.uniform(0, 0.4, (3000, 2)), np.zeros(3000)]
    stray = np.array([[0.9, 0.2, 0.0]])  # a mixed pixel half a metre off the edge
    box = pca_box(np.r_[seat, stray])
    np.testing.assert_allclose(box.extents_m[:2], [0.4, 0.4], atol=0.02)
    assert pca_box(np.r_[seat, stray], trim=0).extents_m[0] > 0.85


def test_square_seat_is_not_measured_along_its_diagonal():
    rng = np.random.default_rng(6)
    seat = np.c_[rng.uniform(0, 0.4, (4000, 2)), np.zeros(4000)]
    np.testing.assert_allclose(pca_box(seat).extents_m[:2], [0.4, 0.4], atol=0.02)


def test_rigid_motion_moves_the_box_with_the_points():
    rng = np.random.default_rng(2)
    pts = rng.uniform(-1, 1, (500, 3)) * [0.5, 0.3, 0.01]
    a = np.radians(70)
    rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    b1, b2 = pca_box(pts), pca_box(pts @ rot.T + 5.0)
    np.testing.assert_allclose(b1.extents_m, b2.extents_m, atol=1e-9)
    np.testing.assert_allclose(b2.center, rot @ b1.center + 5.0, atol=1e-9)


def test_too_few_points_is_an_input_error():
    with pytest.raises(InputError, match="at least 3 points"):
        pca_box(np.zeros((2, 3)))


@pytest.mark.parametrize("n", [20, 21, 99, 100, 101, 3000])
def test_trimmed_quantiles_are_numpys_to_the_bit(n):
    from affordances._array import quantiles

    rng = np.random.default_rng(n)
    rows = rng.normal(size=(3, n))
    rows[1] = np.round(rows[1], 1)  # ties
    for qs in ((0.01, 0.99), (0.02, 0.98), (0.5, 0.25)):
        want = np.quantile(rows, list(qs), axis=1)
        got = quantiles(rows, qs)
        for w, g in zip(want, got, strict=True):
            assert np.array_equal(w, g)


def test_hull_candidates_keep_every_hull_vertex():
    from scipy.spatial import ConvexHull

    from affordances.geometry._pca import _hull_candidates

    rng = np.random.default_rng(3)
    for _ in range(20):
        uv = rng.normal(size=(500, 2)) * rng.uniform(0.1, 2.0, size=2)
        cand = _hull_candidates(uv)
        assert len(cand) < len(uv)
        hull = {tuple(p) for p in uv[ConvexHull(uv).vertices]}
        assert hull <= {tuple(p) for p in cand}
