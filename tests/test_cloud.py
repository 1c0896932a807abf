import numpy as np

from affordances.cloud import transform_points


def test_transform_points_is_the_matrix_product_to_the_bit():
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(1000, 3))
    pts[::7] = np.nan
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    a2b = np.eye(4)
    a2b[:3, :3], a2b[:3, 3] = q, [0.3, -1.2, 1.5]
    got = transform_points(pts, a2b)
    assert np.array_equal(got, pts @ a2b[:3, :3].T + a2b[:3, 3], equal_nan=True)
    assert np.isnan(got[::7]).all() and np.isfinite(got[1::7]).all()
    back = transform_points(got, np.linalg.inv(a2b))
    assert np.allclose(back[1::7], pts[1::7])


def test_row_norms_are_numpys_to_the_bit():
    from affordances._array import row_norms

    rng = np.random.default_rng(1)
    x = rng.normal(size=(5000, 3)) * rng.uniform(1e-3, 1e3, size=(5000, 1))
    x[::11, 1] = np.nan
    assert np.array_equal(row_norms(x), np.linalg.norm(x, axis=1), equal_nan=True)


def test_finite_rows_are_numpys_to_the_bit():
    from affordances._array import finite_rows

    rng = np.random.default_rng(3)
    x = rng.normal(size=(5000, 3))
    x[rng.random(x.shape) < 0.1] = np.nan
    x[::13, 2] = np.inf
    x[::17, 0] = -np.inf
    want = np.isfinite(x).all(axis=1)
    assert want.sum() < 4000 and want.any()
    assert np.array_equal(finite_rows(x), want)
    assert np.array_equal(finite_rows(x[::3]), want[::3])       # a strided view
    assert finite_rows(np.zeros((0, 3))).shape == (0,)


def test_column_bounds_are_numpys_to_the_bit():
    from affordances._array import column_bounds

    rng = np.random.default_rng(4)
    x = rng.normal(size=(3000, 3)) * 1e3
    ints = rng.integers(-500, 500, size=(3000, 3))
    with_nan = x.copy()
    with_nan[17, 1] = np.nan
    for a in (x, x[:, :2], x[::5], ints, with_nan):
        lo, hi = column_bounds(a)
        assert lo.dtype == a.dtype and lo.shape == (a.shape[1],)
        assert np.array_equal(lo, a.min(axis=0), equal_nan=True)
        assert np.array_equal(hi, a.max(axis=0), equal_nan=True)
    assert np.isnan(column_bounds(with_nan)[0][1]) and not np.isnan(column_bounds(x)[0]).any()


def test_backprojection_is_the_pinhole_formula_and_missing_depth_is_nan():
    from affordances.cloud import Intrinsics

    rng = np.random.default_rng(2)
    depth = rng.uniform(0.4, 6.0, size=(48, 64))
    depth[rng.random(depth.shape) < 0.2] = 0.0
    depth[3, 5] = np.nan
    k = Intrinsics(64, 48, 57.0, 58.5, 31.2, 24.9)
    pts = k.backproject(depth)
    z = np.where(depth > 0, depth, np.nan)
    u, v = np.meshgrid(np.arange(64.0), np.arange(48.0))
    want = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=-1).reshape(-1, 3)
    assert pts.shape == (48 * 64, 3) and pts.flags.c_contiguous
    assert np.array_equal(pts, want, equal_nan=True)
    assert np.isnan(pts[3 * 64 + 5]).all() and np.isnan(pts[(depth == 0).ravel()]).all()


def test_check_points_names_infinite_and_nan_values_and_keeps_nan_rows_where_allowed():
    import pytest

    from affordances.cloud import check_points
    from affordances.errors import InputError

    with pytest.raises(InputError, match="infinite"):
        check_points([[0.0, 0.0, -np.inf]], allow_nan=True)
    with pytest.raises(InputError, match="infinite"):
        check_points([[np.nan, 0.0, np.inf]], allow_nan=True)
    with pytest.raises(InputError, match="NaN"):
        check_points([[np.nan, 0.0, 1.0]])
    with pytest.raises(InputError, match=r"shape \(N, 3\)"):
        check_points([[0.0, 1.0]])
    assert np.isnan(check_points([[np.nan] * 3], allow_nan=True)).all()
    assert check_points(np.zeros((0, 3))).shape == (0, 3)
    big = check_points([[1e308, 1e308, -1e308], [1e308, 1e308, -1e308]])
    assert np.isfinite(big).all()
