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
