"""The fast path for organised clouds: the pixel grid instead of searches.

A depth image already says which points lie next to each other, and a robot needs
its answer at frame rate, so this module replaces the expensive steps of the
generic path (:func:`segment_planes`, :func:`estimate_ground`) by cheaper ones that
use the grid:

* **Grid normals** (:func:`grid_normals`). The image is cut into square cells of
  ``cell_px`` pixels (8: 80 x 60 cells for VGA), sampled every ``sample_px`` pixels.
  Each cell keeps the count, sum and sum of outer products of its samples; a cell's
  normal and surface variation come from the moments of the cells around it
  (a box sum over the cell grid, as integral images do for pixels), leaving out
  cells that hold a depth edge (two neighbouring samples whose ranges jump), in the
  spirit of the block statistics of agglomerative hierarchical clustering (Feng,
  Taguchi and Kamat, ICRA 2014). No neighbour search at all.
* **Planes** (:func:`segment_organized`). The same decisions as
  :func:`segment_planes` (the same range-adaptive voxels, the same two region-growing
  passes with the same tests and thresholds, the same plane fits and point
  tolerances), made on less data: the voxels are built from every
  ``sample_px``-th pixel in each direction (a quarter of the pixels), and every pixel
  then takes the plane of the voxel of the sample that stands for it (the pixel
  grid says which), where it lies within the point tolerance; no per-point voxel
  lookup. A plane's PCA box is measured on at most ``max_box_points`` of its
  points, evenly spread over its rows.
* **Ground** (:func:`estimate_ground_organized`). Floor hypotheses come from the grid
  normals (each sampled flat cell proposes the plane through it: one-point
  RANSAC) instead of RANSAC over a voxel grid; the floor is then picked and refined
  as :func:`estimate_ground` does, on a pixel subsample.

Planes are :class:`Plane` objects in the frame of the points given, their ``index``
rows of the organised cloud, so everything downstream is unchanged.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .._array import row_norms
from ..cloud import check_points
from ..errors import InputError, ParameterError
from ._gravity import (
    _ground_along_up,
    _ground_from_candidates,
    normalize_up,
)
from ._planes import (
    SegmentationParams,
    _absorb_boundary,
    _grow,
    _grow_horizontal,
    make_plane,
    voxel_downsample,
    voxel_levels,
)

__all__ = ["GridParams", "GridCells", "grid_normals", "segment_organized",
           "estimate_ground_organized"]


@dataclass(frozen=True)
class GridParams:
    """Settings of the organised fast path (the plane tests are :class:`SegmentationParams`).

    Attributes
    ----------
    sample_px : int
        Pixel stride, in both directions, of the samples that make the voxels and
        the cells (1 uses every pixel; Kinect-style depth is correlated over several
        pixels, so 2 loses little).
    cell_px : int
        Edge of a grid-normal cell in pixels (a multiple of ``sample_px``).
    window_cells : int
        Half-width of a cell's normal window, in cells (1: the 3 x 3 cells around).
    min_samples : int
        A cell with fewer valid samples is empty.
    jump_m, jump_rel : float
        A cell holds a depth edge where two neighbouring samples in it differ in range
        by more than ``jump_m + jump_rel * range``; it then has no normal of its own
        and lends no moments to its neighbours.
    max_box_points : int
        A plane's PCA box is measured on at most this many of its points.
    """

    sample_px: int = 2
    cell_px: int = 8
    window_cells: int = 1
    min_samples: int = 4
    jump_m: float = 0.03
    jump_rel: float = 0.03
    max_box_points: int = 3000

    def __post_init__(self):
        if self.sample_px < 1 or self.cell_px < 2 * self.sample_px or \
                self.cell_px % self.sample_px:
            raise ParameterError(
                f"cell_px ({self.cell_px}) must be a multiple of sample_px ({self.sample_px}) "
                "and at least twice it; sample_px must be at least 1")
        if self.window_cells < 0:
            raise ParameterError(f"window_cells must be at least 0, got {self.window_cells}")
        if self.min_samples < 3:
            raise ParameterError(f"min_samples must be at least 3, got {self.min_samples}")
        if self.max_box_points < 100:
            raise ParameterError(f"max_box_points must be at least 100, got "
                                 f"{self.max_box_points}")


@dataclass(frozen=True, eq=False)
class GridCells:
    """Cells of an organised cloud and their normals.

    Per-cell arrays have one row per cell of the ``shape`` cell grid, row-major.

    Attributes
    ----------
    shape : (int, int)
        Cell rows and columns.
    cell_px : int
    counts : (M,) float64
        Valid samples per cell.
    centroids : (M, 3) float64
        Mean of each cell's samples, in the frame of the points, metres; NaN for
        cells with fewer than ``min_samples``.
    normals : (M, 3) float64
        Unit normals of the cells' windows (sign arbitrary); NaN where there is none.
    variation : (M,) float64
        Surface variation of the window, ``lambda_min / sum(lambda)``: 0 flat,
        1/3 isotropic; 1 where there is no normal.
    pure : (M,) bool
        Occupied cells without a depth edge inside.
    moments : (M, 10) float64
        Per cell: count, sums (3) and sums of ``xx, xy, xz, yy, yz, zz`` of its
        samples, relative to ``origin``.
    origin : (3,) float64
        The point the moments are taken from, in the frame of the points.
    """

    shape: tuple
    cell_px: int
    counts: np.ndarray
    centroids: np.ndarray
    normals: np.ndarray
    variation: np.ndarray
    pure: np.ndarray
    moments: np.ndarray
    origin: np.ndarray

    def __len__(self):
        return len(self.counts)

    @property
    def occupied(self):
        """(M,) bool: cells with enough samples."""
        return np.isfinite(self.centroids[:, 0])


# ---------------------------------------------------------------------------
# small vectorised helpers


def _pack_sq(sq):
    return np.stack([sq[:, 0, 0], sq[:, 0, 1], sq[:, 0, 2], sq[:, 1, 1], sq[:, 1, 2],
                     sq[:, 2, 2]], axis=1)


def _unpack_sq(m6):
    out = np.empty((len(m6), 3, 3))
    out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = m6[:, 0], m6[:, 1], m6[:, 2]
    out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = m6[:, 1], m6[:, 3], m6[:, 4]
    out[:, 2, 0], out[:, 2, 1], out[:, 2, 2] = m6[:, 2], m6[:, 4], m6[:, 5]
    return out


def _block_sum(x, b):
    """Sum non-overlapping ``b x b`` blocks of the last two axes (sizes multiples of b)."""
    y = x[..., 0::b]
    for i in range(1, b):
        y = y + x[..., i::b]
    z = y[..., 0::b, :]
    for i in range(1, b):
        z = z + y[..., i::b, :]
    return z


def _smallest_eigen(cov6):
    """Smallest eigenvalue's unit eigenvector and the eigenvalues of symmetric 3x3 matrices.

    Parameters
    ----------
    cov6 : (M, 6) float64
        ``xx, xy, xz, yy, yz, zz`` of each matrix.

    Returns
    -------
    normal : (M, 3) float64
    evals : (M, 3) float64
        Ascending, clipped at 0.

    Closed form (Smith 1961) instead of ``numpy.linalg.eigh``, which costs about 1 us
    of call overhead per 3x3 matrix; the eigenvector is the largest cross product of
    two rows of ``A - lambda_min I``.
    """
    a, b, c, d, e, f = (cov6[:, i] for i in range(6))  # [[a b c] [b d e] [c e f]]
    q = (a + d + f) / 3.0
    p1 = b * b + c * c + e * e
    aq, dq, fq = a - q, d - q, f - q
    p2 = aq * aq + dq * dq + fq * fq + 2.0 * p1
    p = np.sqrt(np.maximum(p2, 0.0) / 6.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv = np.where(p > 0, 1.0 / p, 0.0)
    ba, bb, bc = aq * inv, b * inv, c * inv
    bd, be, bf = dq * inv, e * inv, fq * inv
    det = ba * (bd * bf - be * be) - bb * (bb * bf - be * bc) + bc * (bb * be - bd * bc)
    phi = np.arccos(np.clip(det / 2.0, -1.0, 1.0)) / 3.0
    l_max = q + 2.0 * p * np.cos(phi)
    l_min = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    l_mid = 3.0 * q - l_max - l_min
    evals = np.clip(np.stack([l_min, l_mid, l_max], axis=1), 0.0, None)
    r0 = np.stack([a - l_min, b, c], axis=1)
    r1 = np.stack([b, d - l_min, e], axis=1)
    r2 = np.stack([c, e, f - l_min], axis=1)
    crosses = np.stack([np.cross(r0, r1), np.cross(r0, r2), np.cross(r1, r2)], axis=1)
    norms = np.einsum("mki,mki->mk", crosses, crosses)
    best = np.argmax(norms, axis=1)
    normal = crosses[np.arange(len(best)), best]
    length = np.sqrt(norms[np.arange(len(best)), best])
    bad = ~(length > 1e-30 * np.maximum(q, 1e-300) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = normal / length[:, None]
    if bad.any():  # a double smallest eigenvalue (a line) or an empty window
        sel = np.flatnonzero(bad & np.isfinite(a))
        if len(sel):
            w, v = np.linalg.eigh(_unpack_sq(cov6[sel]))
            normal[sel] = v[:, :, 0]
            evals[sel] = np.clip(w, 0.0, None)
    return normal, evals


def _cov6(moments):
    """(M, 6) covariances from (M, 10) moments (count, sums, sums of products)."""
    n = np.maximum(moments[:, 0], 1.0)
    mean = moments[:, 1:4] / n[:, None]
    return np.stack([
        moments[:, 4] / n - mean[:, 0] * mean[:, 0],
        moments[:, 5] / n - mean[:, 0] * mean[:, 1],
        moments[:, 6] / n - mean[:, 0] * mean[:, 2],
        moments[:, 7] / n - mean[:, 1] * mean[:, 1],
        moments[:, 8] / n - mean[:, 1] * mean[:, 2],
        moments[:, 9] / n - mean[:, 2] * mean[:, 2],
    ], axis=1)


def _box_sum(x, r):
    """Sum over the ``(2r + 1)``-square window around each cell of the first two axes."""
    if r == 0:
        return x.copy()
    h, w = x.shape[:2]
    c = np.zeros((h + 1, w + 1) + x.shape[2:])
    np.cumsum(np.cumsum(x, axis=0), axis=1, out=c[1:, 1:])
    y0 = np.clip(np.arange(h) - r, 0, h)
    y1 = np.clip(np.arange(h) + r + 1, 0, h)
    x0 = np.clip(np.arange(w) - r, 0, w)
    x1 = np.clip(np.arange(w) + r + 1, 0, w)
    return (c[y1][:, x1] - c[y0][:, x1] - c[y1][:, x0] + c[y0][:, x0])


def _check_grid(points, grid_shape):
    pts = check_points(points, allow_nan=True)
    try:
        h, w = (int(s) for s in grid_shape)
    except (TypeError, ValueError):
        raise InputError(f"grid_shape must be (H, W), got {grid_shape!r}") from None
    if h < 1 or w < 1 or h * w != len(pts):
        raise InputError(f"an organised {w}x{h} cloud needs {h * w} rows, got {len(pts)}")
    return pts, h, w


_SAMPLE_CACHE: dict = {}


def _sample_maps(h, w, s):
    """Rows of the sample pixels, the samples standing for each pixel (3, H * W), the grid."""
    key = (h, w, s)
    out = _SAMPLE_CACHE.get(key)
    if out is None:
        if len(_SAMPLE_CACHE) > 8:
            _SAMPLE_CACHE.clear()
        vs, us = np.arange(0, h, s), np.arange(0, w, s)
        sample_rows = (vs[:, None] * w + us[None, :]).ravel()
        sv, su = np.arange(h) // s, np.arange(w) // s
        pixel_sample = np.stack([
            (sv[:, None] * len(us) + su[None, :]).ravel(),
            # where that sample has no depth: the next one down, then the next right
            (np.minimum(sv + 1, len(vs) - 1)[:, None] * len(us) + su[None, :]).ravel(),
            (sv[:, None] * len(us) + np.minimum(su + 1, len(us) - 1)[None, :]).ravel()])
        sample_rows.setflags(write=False)
        pixel_sample.setflags(write=False)
        out = (sample_rows, pixel_sample, (len(vs), len(us)))
        _SAMPLE_CACHE[key] = out
    return out


# ---------------------------------------------------------------------------
# grid normals


def grid_normals(points, grid_shape, *, grid=None, origin=(0.0, 0.0, 0.0), check=True):
    """Normals of an organised cloud from its pixel grid: per cell, no search.

    Parameters
    ----------
    points : (H * W, 3) float64
        Row-major pixels, NaN rows where there is no measurement, metres, any frame.
    grid_shape : (int, int)
        ``(H, W)``.
    grid : GridParams, optional
    origin : (3,) float64
        The sensor, in the frame of ``points`` (depth edges are range jumps from it).
    check : bool
        Validate the input (internal callers pass False).

    Returns
    -------
    GridCells

    Examples
    --------
    >>> from affordances.cloud import Intrinsics
    >>> K = Intrinsics.kinect(64, 48)
    >>> cells = grid_normals(K.backproject(np.full((48, 64), 2.0)), (48, 64))
    >>> cells.shape, bool(np.allclose(np.abs(cells.normals[:, 2]), 1.0))
    ((6, 8), True)
    """
    grid = grid or GridParams()
    if check:
        points, h, w = _check_grid(points, grid_shape)
    else:
        h, w = grid_shape
    origin = np.asarray(origin, dtype=np.float64)
    s, b = grid.sample_px, grid.cell_px // grid.sample_px
    sub = points.reshape(h, w, 3)[::s, ::s]
    hs, ws = sub.shape[:2]
    rows, cols = -(-hs // b), -(-ws // b)
    valid = ~np.isnan(sub).any(axis=2)
    feats = np.zeros((10, rows * b, cols * b))
    feats[0, :hs, :ws] = valid
    for d in range(3):
        np.copyto(feats[1 + d, :hs, :ws], sub[..., d] - origin[d], where=valid)
    fx, fy, fz = feats[1], feats[2], feats[3]
    for k, (u, v) in enumerate(((fx, fx), (fx, fy), (fx, fz), (fy, fy), (fy, fz), (fz, fz))):
        np.multiply(u, v, out=feats[4 + k])
    mom = np.moveaxis(_block_sum(feats, b), 0, -1)  # (rows, cols, 10)
    # depth edges: neighbouring samples of one cell whose ranges jump
    rng_m = np.sqrt(feats[4] + feats[7] + feats[9])
    lim = grid.jump_m + grid.jump_rel * rng_m
    present = feats[0] > 0
    edges = np.zeros_like(rng_m)
    jump = (np.abs(np.diff(rng_m, axis=1)) > lim[:, 1:]) & present[:, 1:] & present[:, :-1]
    jump[:, b - 1::b] = False  # a pair across a cell border belongs to no cell
    edges[:, 1:] += jump
    jump = (np.abs(np.diff(rng_m, axis=0)) > lim[1:, :]) & present[1:, :] & present[:-1, :]
    jump[b - 1::b, :] = False
    edges[1:, :] += jump
    counts = mom[..., 0]
    occupied = counts >= grid.min_samples
    pure = occupied & (_block_sum(edges, b) == 0)
    window = _box_sum(np.where(pure[..., None], mom, 0.0), grid.window_cells)
    m = rows * cols
    normals, evals = _smallest_eigen(_cov6(window.reshape(m, 10)))
    total = evals.sum(axis=1)
    ok = pure.ravel() & (window[..., 0].ravel() >= 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        variation = np.where(ok & (total > 0), evals[:, 0] / total, 1.0)
        centroids = np.where(occupied.ravel()[:, None],
                             mom[..., 1:4].reshape(m, 3) / counts.reshape(m, 1), np.nan)
    normals[~ok] = np.nan
    return GridCells((rows, cols), grid.cell_px, counts.ravel(), centroids + origin, normals,
                     variation, pure.ravel(), mom.reshape(m, 10), origin.copy())


# ---------------------------------------------------------------------------
# planes


def _neighbour_normals(vox, neighbours):
    """Normals and surface variation from each voxel's neighbour centroids.

    The numbers of :func:`knn_normals` (covariance of the neighbour centroids, its
    smallest eigenvector), with the sums taken column by column and the 3 x 3
    eigenproblems in closed form.
    """
    m, k = neighbours.shape
    present = neighbours < m
    counts = present.sum(axis=1).astype(np.float64)
    n = np.maximum(counts, 1.0)
    # centred on the voxel itself: small numbers, no cancellation
    # one coordinate at a time: no (M, K, 3) array to gather, mask and split
    idx, absent = np.minimum(neighbours, m - 1), ~present
    cols = []
    for d in range(3):
        v = np.ascontiguousarray(vox[:, d])
        c = v.take(idx) - v[:, None]
        c[absent] = 0.0
        cols.append(c)
    mean = [c.sum(axis=1) / n for c in cols]
    cov6 = np.stack([(cols[i] * cols[j]).sum(axis=1) / n - mean[i] * mean[j]
                     for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))], axis=1)
    normals, evals = _smallest_eigen(cov6)
    total = evals.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        variation = np.where((counts >= 3) & (total > 0), evals[:, 0] / total, 1.0)
    return normals, variation


def _label_planes(vox, labels, n_lab):
    """Least-squares plane (centre, unit normal) of the voxel centroids of each label."""
    keep = labels >= 0
    lab = labels[keep]
    p = vox[keep]
    n = np.maximum(np.bincount(lab, minlength=n_lab), 1).astype(np.float64)
    mean = np.stack([np.bincount(lab, weights=p[:, i], minlength=n_lab) for i in range(3)],
                    axis=1) / n[:, None]
    d = p - mean[lab]
    cov6 = np.stack([np.bincount(lab, weights=d[:, i] * d[:, j], minlength=n_lab)
                     for i, j in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))], axis=1)
    normals, _ = _smallest_eigen(cov6 / n[:, None])
    return mean, normals


def _plane(pts, rows, up, viewpoint, max_box_points):
    """A Plane of ``rows`` (points ``pts``); a big plane's box comes from an even subset."""
    step = -(-len(rows) // max_box_points)
    if step <= 1:
        return make_plane(pts, rows, up=up, viewpoint=viewpoint)
    p = make_plane(pts[::step], rows[::step], up=up, viewpoint=viewpoint)
    return dataclasses.replace(p, index=np.asarray(rows, dtype=np.int64))


def segment_organized(points, grid_shape, *, params=None, grid=None, up=None,
                      viewpoint=(0.0, 0.0, 0.0), timings=None):
    """Segment connected planar regions of an organised cloud with the help of its grid.

    :func:`segment_planes` on a quarter of the pixels: the same voxels, normals and
    region growing on the voxels of every ``grid.sample_px``-th pixel, then each
    pixel takes the plane of the voxel of its sample where it lies within the same
    point tolerance (see the module docstring).

    Parameters
    ----------
    points : (H * W, 3) float64
        Row-major pixels of the organised cloud, NaN rows where there is no
        measurement, metres, in any frame (``up`` and ``viewpoint`` in the same).
    grid_shape : (int, int)
        ``(H, W)``.
    params : SegmentationParams, optional
        The thresholds of :func:`segment_planes`.
    grid : GridParams, optional
    up : (3,) float64, optional
        Unit vector against gravity: horizontal surfaces get their own pass and
        horizontal normals point up.
    viewpoint : (3,) float64
        The sensor, in the frame of ``points``.
    timings : dict, optional
        Filled with the seconds of ``normals`` (voxels, neighbours, normals) and
        ``segmentation`` (region growing, pixels, planes).

    Returns
    -------
    list of Plane
        Largest first; ``index`` are rows of ``points``.

    Examples
    --------
    >>> from affordances.cloud import Intrinsics
    >>> K = Intrinsics.kinect(320, 240)
    >>> v = np.arange(240)[:, None] - K.cy
    >>> depth = np.where(v > 0, 0.6 * K.fy / np.maximum(v, 1e-9), 0.0)
    >>> depth = np.broadcast_to(np.where(depth < 4.0, depth, 0.0), (240, 320))
    >>> pts = K.backproject(depth)                     # a floor 0.6 m below the camera
    >>> planes = segment_organized(pts, (240, 320), up=np.array([0, -1.0, 0]))
    >>> len(planes), np.round(planes[0].normal, 3).tolist()
    (1, [0.0, -1.0, 0.0])
    """
    t0 = time.perf_counter()
    timings = {} if timings is None else timings
    timings.update(normals=0.0, segmentation=0.0)
    params = params or SegmentationParams()
    grid = grid or GridParams()
    points, h, w = _check_grid(points, grid_shape)
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    sample_rows, pixel_sample, _ = _sample_maps(h, w, grid.sample_px)
    sp = points.take(sample_rows, axis=0)
    # a column at a time: numpy reduces across an (N, 3) array's rows slowly
    valid = ~(np.isnan(sp[:, 0]) | np.isnan(sp[:, 1]) | np.isnan(sp[:, 2]))
    if valid.sum() < params.k_neighbours:
        return []
    pv = np.compress(valid, sp, axis=0)
    level = voxel_levels(row_norms(pv - viewpoint), params)
    vox, vos = voxel_downsample(pv, params.voxel_size_m, level)
    m = len(vox)
    if m < params.k_neighbours:
        return []
    vox_size = params.voxel_size_m * np.exp2(np.bincount(vos, weights=level, minlength=m)
                                             / np.bincount(vos, minlength=m))
    bound = params.neighbour_radius_voxels * vox_size
    dist, neighbours = cKDTree(vox).query(vox, k=min(params.k_neighbours, m),
                                          distance_upper_bound=float(bound.max()), workers=-1)
    neighbours = np.where(dist <= bound[:, None], neighbours, m)
    normals, variation = _neighbour_normals(vox, neighbours)
    t1 = time.perf_counter()
    timings["normals"] = t1 - t0
    area = vox_size ** 2
    range_vox = row_norms(vox - viewpoint)
    tol_vox = params.tolerance_m(range_vox)
    labels = np.full(m, -1)
    n_horizontal = 0
    member = np.ones(m, dtype=bool)
    if up is not None and params.horizontal_angle_deg > 0:
        up = normalize_up(up)
        labels = _grow_horizontal(vox, normals, neighbours, tol_vox, params, up, area)
        n_horizontal = int(labels.max()) + 1
        member = labels < 0
    limit = params.variation_limit(range_vox, vox_size)
    rest = _grow(vox, normals, variation, neighbours, tol_vox, params, member, area, limit)
    labels = np.where(rest >= 0, rest + labels.max() + 1, labels)
    n_lab = int(labels.max()) + 1
    if n_lab <= 0:
        timings["segmentation"] = time.perf_counter() - t1
        return []
    centres, plane_normals = _label_planes(vox, labels, n_lab)
    labels = _absorb_boundary(vox, labels, neighbours, (centres, plane_normals), tol_vox)
    # every pixel: the plane of its sample's voxel, where it lies on that plane
    vox_of_sample = np.full(len(sp), -1, dtype=np.int64)
    vox_of_sample[valid] = vos
    pix_vox = vox_of_sample[pixel_sample[0]]
    for alt in pixel_sample[1:]:
        miss = np.flatnonzero(pix_vox < 0)
        pix_vox[miss] = vox_of_sample[alt[miss]]
    has = pix_vox >= 0
    pix_lab = np.full(len(points), -1, dtype=np.int64)
    pix_lab[has] = labels[pix_vox[has]]
    rows = np.flatnonzero(pix_lab >= 0)
    lab = pix_lab[rows]
    order = np.argsort(lab.astype(np.int16 if n_lab < 2 ** 15 else np.int64), kind="stable")
    rows, lab = rows[order], lab[order]
    bounds = np.searchsorted(lab, np.arange(n_lab + 1))
    offsets = np.einsum("ij,ij->i", centres, plane_normals)
    is_horizontal = np.arange(n_lab) < n_horizontal
    planes = []
    for k in range(n_lab):
        sel = rows[bounds[k]:bounds[k + 1]]
        if len(sel) < 3:
            continue
        # the pixels on the plane: segment_planes' point tolerance (NaN pixels fail)
        pts = points.take(sel, axis=0)
        limit = 1.5 * tol_vox[pix_vox[sel]]
        if is_horizontal[k]:
            limit += params.max_rms_horizontal_m
        on = np.abs(pts @ plane_normals[k] - offsets[k]) < limit
        sel, pts = sel[on], np.compress(on, pts, axis=0)
        if len(sel) < 3:
            continue
        plane = _plane(pts, sel, up, viewpoint, grid.max_box_points)
        some = pts[::-(-len(pts) // 2000)]
        med_r = float(np.median(np.linalg.norm(some - viewpoint, axis=1)))
        rms_max = params.max_rms_horizontal_m if is_horizontal[k] else params.max_rms_m
        if plane.rms_m > rms_max * max(1.0, med_r ** 2):
            continue
        planes.append(plane)
    planes.sort(key=lambda q: -q.n_points)
    timings["segmentation"] = time.perf_counter() - t1
    return planes


# ---------------------------------------------------------------------------
# ground


def _cell_floor_candidates(cells, rng, n_planes=10, n_hypotheses=48, distance_m=0.03,
                           max_angle_deg=10.0):
    """Up to ``n_planes`` (normal, offset, n_samples) by one-point RANSAC over cells.

    Each sampled flat cell proposes the plane through its centroid with its normal;
    support is the number of samples in cells on that plane (within ``distance_m``
    and ``max_angle_deg``). As ``_gravity._ransac_candidates``, the best plane is
    refitted, removed, and the search repeated.
    """
    occ = cells.pure & (cells.variation < 0.05)
    cen, nrm, cnt = cells.centroids, cells.normals, cells.counts
    remaining = np.flatnonzero(occ)
    total = float(cnt[remaining].sum())
    cos_max = np.cos(np.radians(max_angle_deg))
    out = []
    for _ in range(n_planes):
        if len(remaining) < 8 or cnt[remaining].sum() < 0.02 * total:
            break
        hyp = rng.choice(remaining, size=min(n_hypotheses, len(remaining)), replace=False)
        hn = nrm[hyp]
        hd = np.einsum("ij,ij->i", hn, cen[hyp])
        dist = np.abs(cen[remaining] @ hn.T - hd)  # (R, K)
        agree = np.abs(nrm[remaining] @ hn.T) >= cos_max
        inl = (dist < distance_m) & agree
        support = cnt[remaining] @ inl
        best = int(np.argmax(support))
        if support[best] < 0.02 * total:
            break
        members = remaining[inl[:, best]]
        # refit on the members' summed moments
        acc = cells.moments[members].sum(axis=0)
        n = acc[0]
        mean = acc[1:4] / n
        cov6 = acc[4:10] / n - np.array([mean[0] * mean[0], mean[0] * mean[1],
                                          mean[0] * mean[2], mean[1] * mean[1],
                                          mean[1] * mean[2], mean[2] * mean[2]])
        normal, _ = _smallest_eigen(cov6[None, :])
        normal = normal[0]
        centre = mean + cells.origin
        out.append((normal, float(normal @ centre), float(support[best])))
        remaining = remaining[~inl[:, best]]
    return out


def estimate_ground_organized(points, grid_shape, *, up=None, floor_height_m=None,
                              frame="camera", seed=0, cells=None, grid=None,
                              sample_px=2, refine_up_deg=5.0,
                              max_tilt_deg=60.0, min_sensor_height_m=0.2,
                              max_sensor_height_m=3.5):
    """:func:`estimate_ground` for organised clouds, from cells and a pixel subsample.

    The same decisions as :func:`estimate_ground` (a given ``up`` levelled to a floor
    plane within ``refine_up_deg``; otherwise the lowest large plane facing image-up
    with the sensor above it, refined by least squares on its nearer points), made
    on cheaper data: floor hypotheses from the cells' own normals instead of RANSAC
    over a voxel grid, and the histogram and refinements on every ``sample_px``-th
    pixel in each direction.

    Parameters
    ----------
    points : (H * W, 3) float64
        The organised cloud in its own frame (the sensor at the origin), NaN rows
        where there is no measurement.
    grid_shape : (int, int)
    up, floor_height_m, frame, seed, refine_up_deg, max_tilt_deg, min_sensor_height_m,
    max_sensor_height_m
        As :func:`estimate_ground`.
    cells : GridCells, optional
        :func:`grid_normals` of ``points`` (computed when not given).
    grid : GridParams, optional
        For computing the cells (default: every 4th pixel, cells of 16 pixels; floor
        hypotheses need no fine cells).
    sample_px : int
        Pixel stride of the subsample used for the floor histogram and the refinements
        (the floor's height and tilt move seat heights, so they get the finer sample).

    Returns
    -------
    Ground

    Raises
    ------
    NoFloorError
        If no floor is found; the message says which option to pass.
    """
    points, h, w = _check_grid(points, grid_shape)
    sub = points.reshape(h, w, 3)[::sample_px, ::sample_px].reshape(-1, 3)
    sub = sub[~np.isnan(sub[:, 2]) & ~np.isnan(sub[:, 0]) & ~np.isnan(sub[:, 1])]
    if len(sub) == 0:
        raise InputError("the organised cloud has no valid point")
    scale = float(sample_px * sample_px)
    if up is None and frame == "gravity":
        up = (0.0, 0.0, 1.0)
    forward = (0.0, 0.0, 1.0) if frame == "camera" else np.median(sub, axis=0)
    if up is not None:
        return _ground_along_up(sub, up, floor_height_m, forward, refine_up_deg, seed,
                               scale=scale, min_points=max(20, int(200 / scale)),
                               num_iterations=100)

    if cells is None:
        grid = grid or GridParams(sample_px=4, cell_px=16)
        cells = grid_normals(points, (h, w), grid=grid, check=False)
    rng = np.random.default_rng(seed)
    candidates = _cell_floor_candidates(cells, rng)
    return _ground_from_candidates(candidates, sub, forward, floor_height_m, max_tilt_deg,
                                  min_sensor_height_m, max_sensor_height_m, scale=scale)
