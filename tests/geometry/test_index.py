import numpy as np

from affordances.geometry import PointIndex


def test_point_index_crops_exactly_the_points_in_a_box():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 3, (50000, 3))
    pts[::7] = np.nan  # an organised cloud's missing pixels
    index = PointIndex(pts, np.flatnonzero(np.isfinite(pts[:, 0])))
    sizes = []
    # a small box, one off the cloud's corner, one beside it, and one holding most of
    # the cloud (its rows are sorted by a mask, the others by a sort)
    for lo, hi in (([-1.0, 0.5, -2.0], [0.7, 2.2, 1.5]), ([2.9, 2.9, -3], [5, 5, 5]),
                   ([-9, -9, -9], [-8, -8, -8]), ([-2.5, -2.9, -3], [3, 2.5, 2.9])):
        lo, hi = np.array(lo), np.array(hi)
        with np.errstate(invalid="ignore"):
            ref = np.flatnonzero(np.all((pts >= lo) & (pts <= hi), axis=1))
        got = index.crop(lo, hi)
        assert got.dtype == np.int64 and np.array_equal(got, ref)
        sizes.append(len(ref))
    assert sizes[2] == 0 and sizes[3] > len(pts) // 2 and 0 < sizes[1] < 100


def test_point_index_of_every_finite_row_by_default():
    pts = np.array([[0.1, 0.1, 0.0], [np.nan, 0.1, 0.0], [0.2, 0.3, 1.0], [5.0, 5.0, 0.0]])
    index = PointIndex(pts)
    assert index.crop([0, 0, -1], [10, 10, 10]).tolist() == [0, 2, 3]
    assert index.crop([4.9, 4.9, -1], [5.0, 5.0, 0.0]).tolist() == [3]   # inclusive
