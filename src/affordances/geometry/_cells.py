"""Cell-grid plane segmentation of organised clouds, in the manner of CAPE and PEAC.

A depth image is cut into square cells of ``cell_px`` pixels (8: 80 x 60 cells for
VGA). Everything that follows works on the cells, and only the boundaries go back to
the pixels (Proença and Gao, "Fast cylinder and plane extraction from depth cameras
for visual odometry", IROS 2018; Feng, Taguchi and Kamat, "Fast plane extraction in
organized point clouds using agglomerative hierarchical clustering", ICRA 2014):

* **Cell moments** (:func:`cell_grid`): one pass over the pixels sums, per cell, the
  count, the coordinates and their products, and counts the depth edges inside
  (neighbouring pixels whose ranges jump). Every cell's plane fit then comes from its
  moments at once (closed-form 3 x 3 eigenproblems): centroid, normal, RMS.
* **Normals**: Kinect-style depth noise is correlated over several pixels, so a
  cell's normal and flatness come from the summed moments of a window of cells around
  it that grows with the range as the voxels of :func:`segment_planes` do (1 to 3
  cells); next to an edge, where that window is not flat, from the cell's own fit.
* **Regions** (:func:`segment_cells`): with ``up`` known, up-facing cells first join
  cells up to 4 cells away at about the same height (the horizontal pass of
  :func:`segment_planes`, which tolerates padded and sagging seats, and its test);
  the other flat cells join neighbours up to 2 cells away whose normals agree and
  that lie on each other's tangent planes (its flat pass and its test). Adjacent
  flat regions on one plane are merged, and free cells next to a region that lie on
  its plane join it (a ring per window cell, as :func:`segment_planes` absorbs
  boundary voxels).
* **Boundary pixels**: a pixel of a cell inside a region takes its region where it
  lies on the plane; any other pixel (region borders, cells with a depth edge or too
  rough to fit) takes the plane of a neighbouring cell it lies closest to, within the
  point tolerance of :func:`segment_planes`. Then each region grows pixel by pixel
  into free pixels on its plane with no depth edge between (across gaps of a few
  pixels): thin parts that fill no cell, such as the posts under a backrest panel.
* **Planes**: each region's fit comes from its pixels' summed moments; its rows from a
  counting sort of the pixel labels. The tests of :func:`segment_planes` (RMS growing
  with the square of the range, smallest area) decide which are kept.
* **Ground** (:func:`estimate_ground_cells`): the floor from the same cells, taken in
  the cloud's frame before levelling and moved rigidly into the world frame after.

The sequential parts (region growing over the cell graph, the boundary refinement and
pixel growth, the moments, the per-cell fits and the counting sort) are compiled with
numba (:mod:`._cell_kernels`,
loaded on first use). Planes are :class:`Plane` objects in the frame of the points
given, their ``index`` rows of the organised cloud, so everything downstream is
unchanged; :func:`segment_planes` stays the reference they are checked against.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .._array import finite_rows, row_norms
from ..errors import InputError, ParameterError
from ._gravity import _ground_along_up, _ground_from_candidates, ground_from, normalize_up
from ._organized import (
    GridCells,
    _cell_floor_candidates,
    _check_grid,
    _unpack_sq,
)
from ._planes import Plane, SegmentationParams

__all__ = ["CellParams", "CellGrid", "cell_grid", "segment_cells", "estimate_ground_cells",
           "move_points"]


@dataclass(frozen=True)
class CellParams:
    """Settings of the cell grid (the plane tests are :class:`SegmentationParams`).

    Attributes
    ----------
    cell_px : int
        Cell edge in pixels.
    min_fill : float
        A cell with fewer valid pixels than this share of ``cell_px ** 2`` is not fit.
    jump_m, jump_rel : float
        Neighbouring pixels of a cell whose ranges differ by more than
        ``jump_m + jump_rel * range`` are a depth edge; a cell with one is not fit.
    window_cells : int
        Largest half-width, in cells, of the window whose summed moments give a cell
        its normal and flatness (1: the 3 x 3 cells around); the window grows with the
        range up to it. Kinect-style depth noise is correlated over several pixels,
        so one cell's own normal is mostly noise a few metres away.
    flat_rms : float
        A cell is flat where the RMS distance of its window's points to their plane
        is below this share of the point tolerance at its range
        (``SegmentationParams.tolerance_m``).
    horizontal_reach_cells : int
        Up-facing cells this many cells apart may join directly (across a seam or
        a fold of a cushion, as the region growing's neighbourhoods reach across a few
        voxels).
    flat_reach_cells : int
        The same for the other flat cells.
    min_cells : int
        Smallest region, in cells, before the boundary pixels are added.
    grow_px : int
        After the boundary refinement, each region grows pixel by pixel into free
        neighbouring pixels on its plane (with no depth edge between), at most this
        many pixels far: thin parts of a surface that fill no cell (the posts of a
        backrest) join it as they do in the region growing (0: off).
    gap_px : int
        That growth steps over gaps of up to this many pixels along a row or column.
    max_box_points : int
        A plane's PCA box is measured on at most this many of its points.
    """

    cell_px: int = 8
    min_fill: float = 0.3
    jump_m: float = 0.03
    jump_rel: float = 0.03
    window_cells: int = 3
    flat_rms: float = 0.5
    horizontal_reach_cells: int = 4
    flat_reach_cells: int = 2
    min_cells: int = 2
    grow_px: int = 64
    gap_px: int = 4
    max_box_points: int = 3000

    def __post_init__(self):
        if self.cell_px < 2:
            raise ParameterError(f"cell_px must be at least 2, got {self.cell_px}")
        if not 0 < self.min_fill <= 1:
            raise ParameterError(f"min_fill must be in (0, 1], got {self.min_fill}")
        if not self.flat_rms > 0:
            raise ParameterError(f"flat_rms must be positive, got {self.flat_rms}")
        if self.window_cells < 0:
            raise ParameterError(f"window_cells must be at least 0, got {self.window_cells}")
        if self.min_cells < 1:
            raise ParameterError(f"min_cells must be at least 1, got {self.min_cells}")
        if self.max_box_points < 100:
            raise ParameterError(f"max_box_points must be at least 100, got "
                                 f"{self.max_box_points}")


@dataclass(frozen=True, eq=False)
class CellGrid:
    """The cells of an organised cloud: moments and plane fits.

    Per-cell arrays have one row per cell of the ``shape`` grid, row-major.

    Attributes
    ----------
    shape : (int, int)
        Cell rows and columns.
    cell_px : int
    origin : (3,) float64
        The sensor, in the frame of the points: moments are taken about it.
    moments : (M, 10) float64
        ``n, sx, sy, sz, sxx, sxy, sxz, syy, syz, szz`` of each cell's points,
        relative to ``origin``, metres.
    edges : (M,) int64
        Depth-edge pixel pairs inside each cell.
    centroids : (M, 3) float64
        Mean of each cell's points (NaN for empty cells), frame of the points.
    normals : (M, 3) float64
        Unit normal of each cell's least-squares plane (sign arbitrary; NaN or
        arbitrary for cells of fewer than 3 points).
    evals : (M, 3) float64
        Covariance eigenvalues, ascending, m^2: ``sqrt(evals[:, 0])`` is the RMS
        distance to the plane.
    """

    shape: tuple
    cell_px: int
    origin: np.ndarray
    moments: np.ndarray
    edges: np.ndarray
    centroids: np.ndarray
    normals: np.ndarray
    evals: np.ndarray

    def __len__(self):
        return len(self.moments)

    @property
    def counts(self):
        """(M,) float64 valid pixels per cell."""
        return self.moments[:, 0]

    @property
    def rms_m(self):
        """(M,) RMS distance of each cell's points to its plane."""
        return np.sqrt(self.evals[:, 0])

    def moved(self, a2b):
        """The same cells in another frame: ``a2b`` (4, 4) maps this frame into it."""
        a2b = np.asarray(a2b, dtype=np.float64)
        r, t = a2b[:3, :3], a2b[:3, 3]
        mom = np.empty_like(self.moments)
        mom[:, 0] = self.moments[:, 0]
        mom[:, 1:4] = self.moments[:, 1:4] @ r.T  # about the moved origin: rotation only
        mom[:, 4:10] = _rotate_sq(r, _unpack_sq(self.moments[:, 4:10]))
        return CellGrid(self.shape, self.cell_px, r @ self.origin + t, mom, self.edges,
                        self.centroids @ r.T + t, self.normals @ r.T, self.evals)


def _rotate_sq(r, sq):
    """(M, 6) the upper triangle (as ``_pack_sq`` packs it) of ``r @ sq[m] @ r.T`` for
    (M, 3, 3) ``sq``: per entry (i, l) the sum over j and k of
    ``(r[i, j] * sq[m, j, k]) * r[l, k]``, j outer, the sums and products of
    ``np.einsum("ij,mjk,lk->mil", r, sq, r)`` (the same numbers) a column at a time,
    several times faster than its three-operand loop."""
    cols = [[np.ascontiguousarray(sq[:, j, k]) for k in range(3)] for j in range(3)]
    out = np.empty((len(sq), 6))
    for c, (i, m) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        acc = np.zeros(len(sq))
        for j in range(3):
            for k in range(3):
                acc += (r[i, j] * cols[j][k]) * r[m, k]
        out[:, c] = acc
    return out


def _kernels():
    from . import _cell_kernels

    return _cell_kernels


def move_points(points, a2b):
    """(N, 3) points moved by a rigid (4, 4) ``a2b`` (NaN rows stay NaN), compiled.

    The numba twin of :func:`affordances.cloud.transform_points`, for the cell grid,
    which loads numba anyway.

    Examples
    --------
    >>> a2b = np.eye(4)
    >>> a2b[:3, 3] = [0.0, 0.0, 1.5]
    >>> move_points(np.array([[1.0, 2.0, 3.0]]), a2b).tolist()
    [[1.0, 2.0, 4.5]]
    """
    return _kernels().move_points(np.ascontiguousarray(points, dtype=np.float64),
                                  np.ascontiguousarray(a2b, dtype=np.float64))


def cell_grid(points, grid_shape, *, cell_px=8, origin=(0.0, 0.0, 0.0), jump_m=0.03,
              jump_rel=0.03, check=True):
    """Moments and plane fits of the ``cell_px``-square cells of an organised cloud.

    Parameters
    ----------
    points : (H * W, 3) float64
        Row-major pixels, NaN rows where there is no measurement, metres, any frame.
    grid_shape : (int, int)
        ``(H, W)``.
    cell_px : int
    origin : (3,) float64
        The sensor, in the frame of ``points``.
    jump_m, jump_rel : float
        See :class:`CellParams`.
    check : bool
        Validate the input (internal callers pass False).

    Returns
    -------
    CellGrid

    Examples
    --------
    >>> from affordances.cloud import Intrinsics
    >>> K = Intrinsics.kinect(64, 48)
    >>> cells = cell_grid(K.backproject(np.full((48, 64), 2.0)), (48, 64))
    >>> cells.shape, bool(np.allclose(np.abs(cells.normals[:, 2]), 1.0))
    ((6, 8), True)
    """
    if check:
        points, h, w = _check_grid(points, grid_shape)
        if int(cell_px) < 2:
            raise ParameterError(f"cell_px must be at least 2, got {cell_px}")
    else:
        h, w = grid_shape
    origin = np.asarray(origin, dtype=np.float64)
    c = int(cell_px)
    mom, edges = _kernels().cell_moments(points, h, w, c, origin, float(jump_m),
                                         float(jump_rel))
    centroids, normals, evals = _fit_many(mom, origin)
    few = mom[:, 0] < 3
    normals[few] = np.nan
    evals[few] = np.nan
    shape = (-(-h // c), -(-w // c))
    return CellGrid(shape, c, origin.copy(), mom, edges, centroids, normals, evals)


# ---------------------------------------------------------------------------
# planes


def _fit_many(mom, origin):
    """Centroids, unit normals and ascending eigenvalues of (L, >=10) moments (NaN: empty)."""
    return _kernels().fit_moments(np.ascontiguousarray(mom[:, :10], dtype=np.float64),
                                  np.asarray(origin, dtype=np.float64))


def _sum_by_label(labels, values, n_lab):
    """(n_lab, K) sums of the rows of ``values`` (M, K) per label (-1: left out)."""
    keep = labels >= 0
    lab = labels[keep]
    vals = values[keep]
    return np.stack([np.bincount(lab, weights=vals[:, k], minlength=n_lab)
                     for k in range(values.shape[1])], axis=1)


def _plane_fits(lab_mom, viewpoint, horizontal, params):
    """Centroid, normal, RMS and acceptance of each label from its pixels' moments.

    Accepted as :func:`segment_planes` accepts a plane: at least 3 points, RMS below
    ``max_rms_m`` (``max_rms_horizontal_m`` for the horizontal pass) times the squared
    mean range (at least 1), and at least ``min_area_m2`` (the area of the uniformly
    sampled rectangle with the points' spread).
    """
    centroid, normal, evals = _fit_many(lab_mom, viewpoint)
    n_pts = lab_mom[:, 0]
    mean_r = lab_mom[:, 10] / np.maximum(n_pts, 1.0)
    rms = np.sqrt(evals[:, 0])
    rms_max = np.where(horizontal, params.max_rms_horizontal_m, params.max_rms_m)
    area = 12.0 * np.sqrt(evals[:, 1] * evals[:, 2])
    with np.errstate(invalid="ignore"):
        ok = (n_pts >= 3) & (rms <= rms_max * np.maximum(1.0, mean_r ** 2)) & \
            (area >= params.min_area_m2)
    return centroid, normal, rms, ok


def _drop_small(labels, first, n_lab, min_cells):
    """Free the cells of regions ``first..n_lab-1`` with fewer than ``min_cells`` cells."""
    if n_lab <= first:
        return labels, n_lab
    size = np.bincount(labels[labels >= first] - first, minlength=n_lab - first)
    big = size >= min_cells
    new = first + np.cumsum(big) - 1
    sel = labels >= first
    out = labels.copy()
    out[sel] = np.where(big[labels[sel] - first], new[labels[sel] - first], -1)
    return out, first + int(big.sum())


def _voxel_m(range_m, params):
    """The voxel edge :func:`segment_planes` uses at each range (NaN stays NaN)."""
    with np.errstate(invalid="ignore"):
        want = np.maximum(1.0, params.voxel_per_m2 * np.square(range_m) / params.voxel_size_m)
        level = np.clip(np.round(np.log2(want)), 0, params.max_voxel_levels)
    return params.voxel_size_m * np.exp2(level)


def _window_normals(cells, usable, range_m, params, cp):
    """Per cell, the normal and RMS of the summed moments of the cells around it.

    The window grows with the range as the voxels of :func:`segment_planes` do: its
    half-width is about that of the region growing's 16-voxel neighbourhood (2.3
    voxel edges), from 1 to ``cp.window_cells`` cells. Cells with a depth edge or too
    few pixels lend nothing; cells that are not usable get an RMS of infinity.
    """
    rows, cols = cells.shape
    m = rows * cols
    moments = np.where(usable[:, None], cells.moments, 0.0).reshape(rows, cols, 10)
    with np.errstate(invalid="ignore"):
        # metric cell edge: the cells' angular pitch (from their spread, median over the
        # usable ones) times the range
        spread = np.sqrt(6.0 * (cells.evals[:, 1] + cells.evals[:, 2]))
        pitch = np.median(spread[usable] / range_m[usable]) if usable.any() else 0.0
        voxel = _voxel_m(range_m, params)
        radius = np.clip(np.ceil(2.3 * voxel / np.maximum(pitch * range_m, 1e-9) - 0.5), 1,
                         max(1, cp.window_cells))
    radius = np.where(usable, radius, 1).astype(np.int64)
    # window sums from one integral image of the moments
    integral = np.zeros((rows + 1, cols + 1, 10))
    np.cumsum(np.cumsum(moments, axis=0), axis=1, out=integral[1:, 1:])
    sel = np.flatnonzero(usable)
    r, (cr, cc) = radius[sel], np.divmod(sel, cols)
    r0, r1 = np.clip(cr - r, 0, rows), np.clip(cr + r + 1, 0, rows)
    c0, c1 = np.clip(cc - r, 0, cols), np.clip(cc + r + 1, 0, cols)
    window = integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]
    _, n_w, ev = _fit_many(window, cells.origin)
    nrm = np.full((m, 3), np.nan)
    rms = np.full(m, np.inf)
    nrm[sel] = n_w
    rms[sel] = np.sqrt(ev[:, 0])
    return nrm, rms


def _absorb_cells(labels, grid_shape, usable, centroids, moments, origin, tol, n_lab, rounds):
    """Give free usable cells next to a region to it where they lie on its plane.

    The window normals blur a surface's edge over the window's half-width, so the
    flat cells of a region stop that many cells short of its rim (a backrest would
    lose its lower and upper bands); as :func:`_planes._absorb_boundary` does for
    voxels, ``rounds`` rings of cells whose centroid lies within ``tol`` of a
    neighbouring region's plane join it. The pixels beyond are the refinement's.
    """
    if n_lab == 0:
        return labels
    rows, cols = grid_shape
    cen, nrm, _ = _fit_many(_sum_by_label(labels, moments, n_lab), origin)
    labels = labels.copy()
    cen_c = np.nan_to_num(centroids)
    for _ in range(rounds):
        pad = np.pad(labels.reshape(rows, cols), 1, constant_values=-1)
        cand = np.full(rows * cols, -1)
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                if dr or dc:
                    lab = pad[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols].ravel()
                    cand = np.where((cand < 0) & (lab >= 0), lab, cand)
        free = np.flatnonzero(usable & (labels < 0) & (cand >= 0))
        if len(free) == 0:
            break
        lab = cand[free]
        dist = np.abs(np.einsum("ij,ij->i", cen_c[free] - cen[lab], nrm[lab]))
        ok = dist < tol[free]
        if not ok.any():
            break
        labels[free[ok]] = lab[ok]
    return labels


def _merge_regions(labels, grid_shape, first, n_lab, moments, origin, tol_at, cos_max):
    """Join adjacent flat regions (labels ``first..n_lab-1``) that lie on one plane.

    Region growing against a region's own plane can stop where its first fit was a
    little off and start a second region on the same wall; two 4-adjacent regions
    join where their normals agree within ``cos_max`` and each centroid lies within
    the tolerance of the other's plane. Returns the relabelled cells.
    """
    if n_lab - first < 2:
        return labels, n_lab
    grid = labels.reshape(grid_shape)
    pairs = []
    for a, b in ((grid[:, :-1], grid[:, 1:]), (grid[:-1, :], grid[1:, :])):
        sel = (a >= first) & (b >= first) & (a != b)
        pairs.append(np.stack([np.minimum(a[sel], b[sel]), np.maximum(a[sel], b[sel])], 1))
    pairs = np.unique(np.concatenate(pairs), axis=0)
    if len(pairs) == 0:
        return labels, n_lab
    keep = labels >= 0
    cen, nrm, _ = _fit_many(_sum_by_label(labels, moments, n_lab), origin)
    a, b = pairs[:, 0], pairs[:, 1]
    cos = np.abs(np.einsum("ij,ij->i", nrm[a], nrm[b]))
    off_ab = np.abs(np.einsum("ij,ij->i", nrm[a], cen[b] - cen[a]))
    off_ba = np.abs(np.einsum("ij,ij->i", nrm[b], cen[a] - cen[b]))
    ok = (cos >= cos_max) & (off_ab < tol_at(cen[b])) & (off_ba < tol_at(cen[a]))
    parent = np.arange(n_lab)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i, j in pairs[ok][np.argsort(-cos[ok], kind="stable")]:
        ri, rj = find(i), find(j)
        if ri != rj:
            parent[max(ri, rj)] = min(ri, rj)
    roots = np.array([find(i) for i in range(n_lab)])
    _, new = np.unique(roots, return_inverse=True)
    return np.where(keep, new[np.maximum(labels, 0)], -1), int(new.max()) + 1


def segment_cells(points, grid_shape, *, params=None, cell_params=None, up=None,
                  viewpoint=(0.0, 0.0, 0.0), cells=None, timings=None):
    """Segment connected planar regions of an organised cloud over its cell grid.

    Parameters
    ----------
    points : (H * W, 3) float64
        Row-major pixels of the organised cloud, NaN rows where there is no
        measurement, metres, in any frame (``up`` and ``viewpoint`` in the same).
    grid_shape : (int, int)
        ``(H, W)``.
    params : SegmentationParams, optional
        The thresholds of :func:`segment_planes` (tolerances, angles, RMS, area).
    cell_params : CellParams, optional
    up : (3,) float64, optional
        Unit vector against gravity: up-facing cells get their own pass (padded
        seats) and horizontal normals point up.
    viewpoint : (3,) float64
        The sensor, in the frame of ``points``.
    cells : CellGrid, optional
        :func:`cell_grid` of ``points`` with ``origin=viewpoint`` and
        ``cell_params.cell_px`` (computed when not given).
    timings : dict, optional
        Filled with the seconds of ``normals`` (cell moments and fits) and
        ``segmentation`` (regions, boundary pixels, planes).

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
    >>> planes = segment_cells(pts, (240, 320), up=np.array([0, -1.0, 0]))
    >>> len(planes), (np.round(planes[0].normal, 3) + 0.0).tolist()
    (1, [0.0, -1.0, 0.0])
    """
    t0 = time.perf_counter()
    timings = {} if timings is None else timings
    params = params or SegmentationParams()
    cp = cell_params or CellParams()
    points, h, w = _check_grid(points, grid_shape)
    viewpoint = np.asarray(viewpoint, dtype=np.float64)
    kern = _kernels()
    if cells is None:
        cells = cell_grid(points, (h, w), cell_px=cp.cell_px, origin=viewpoint,
                          jump_m=cp.jump_m, jump_rel=cp.jump_rel, check=False)
    elif cells.cell_px != cp.cell_px or cells.shape != (-(-h // cp.cell_px),
                                                         -(-w // cp.cell_px)):
        raise InputError(f"the cells ({cells.shape}, {cells.cell_px} px) are not those of a "
                         f"{w}x{h} cloud with {cp.cell_px}-pixel cells")
    rows, cols = cells.shape
    m = rows * cols
    cen, nrm = cells.centroids, cells.normals
    with np.errstate(invalid="ignore"):
        rng_c = row_norms(cen - viewpoint)
        tol_c = params.tolerance_m(rng_c)
        rms_c = cells.rms_m
        usable = (cells.counts >= cp.min_fill * cp.cell_px ** 2) & (cells.edges == 0) & \
            np.isfinite(rms_c)
        reach = np.sqrt(3.0 * (cells.evals[:, 1] + cells.evals[:, 2]))
    reach = np.where(usable, reach, 0.0)
    nrm, rms_c = _window_normals(cells, usable, rng_c, params, cp)
    link = params.neighbour_radius_voxels * _voxel_m(rng_c, params)
    # next to an edge the window straddles it: there a cell's own fit says more
    with np.errstate(invalid="ignore"):
        own = usable & ~(rms_c < cp.flat_rms * tol_c) & (cells.rms_m < cp.flat_rms * tol_c)
    nrm = np.where(own[:, None], cells.normals, nrm)
    rms_c = np.where(own, cells.rms_m, rms_c)
    t1 = time.perf_counter()
    timings["normals"] = t1 - t0

    labels = np.full(m, -1, dtype=np.int64)
    n_h = 0
    if up is not None and params.horizontal_angle_deg > 0:
        up = normalize_up(up)
        with np.errstate(invalid="ignore"):
            cos_h = np.cos(np.radians(params.horizontal_angle_deg))
            facing = usable & ((np.abs(nrm @ up) >= cos_h) | (np.abs(cells.normals @ up) >= cos_h))
        n_h = kern.grow_horizontal(facing, np.nan_to_num(cen), up, tol_c, reach, link,
                                   float(params.max_slope), rows, cols, labels,
                                   cp.horizontal_reach_cells)
        labels, n_h = _drop_small(labels, 0, n_h, cp.min_cells)
    with np.errstate(invalid="ignore"):
        flat = usable & (labels < 0) & (rms_c < cp.flat_rms * tol_c)
    cos_max = float(np.cos(np.radians(params.max_angle_deg)))
    n_lab = kern.grow_flat(flat, np.nan_to_num(cen), np.nan_to_num(nrm), tol_c, reach, link,
                           cos_max,
                           rows, cols, labels, n_h, cp.flat_reach_cells)
    labels, n_lab = _drop_small(labels, n_h, n_lab, cp.min_cells)

    def tol_at(p):
        return params.tolerance_m(row_norms(p - viewpoint))

    labels, n_lab = _merge_regions(labels, (rows, cols), n_h, n_lab, cells.moments,
                                   cells.origin, tol_at, cos_max)
    labels = _absorb_cells(labels, (rows, cols), usable, cen, cells.moments, cells.origin,
                           tol_c, n_lab, max(1, cp.window_cells))
    if n_lab == 0:
        timings["segmentation"] = time.perf_counter() - t1
        return []
    reg_cen, reg_nrm, _ = _fit_many(_sum_by_label(labels, cells.moments, n_lab), cells.origin)
    reg_d = np.einsum("ij,ij->i", reg_nrm, reg_cen)
    horizontal = np.arange(n_lab) < n_h
    extra = np.where(horizontal, params.max_rms_horizontal_m, 0.0)
    # interior cells: labelled, with the same label all around
    pad = np.pad(labels.reshape(rows, cols), 1, constant_values=-2)
    interior = labels >= 0
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            if dr or dc:
                interior &= (pad[1 + dr:1 + dr + rows, 1 + dc:1 + dc + cols].ravel() == labels)
    pix_label = np.empty(h * w, dtype=np.int64)
    lab_mom = np.zeros((n_lab, 11))
    kern.refine_pixels(points, h, w, cp.cell_px, cols, labels, interior, np.nan_to_num(cen),
                       reach, reg_nrm, reg_d, extra, viewpoint, float(params.distance_m),
                       float(params.distance_per_m2), pix_label, lab_mom)
    fits = _plane_fits(lab_mom, viewpoint, horizontal, params)
    if cp.grow_px > 0:
        # pixels of regions that will not be planes are free to join the others
        drop = ~fits[-1]
        if drop.any():
            pix_label[np.isin(pix_label, np.flatnonzero(drop))] = -1
            lab_mom[drop] = 0.0
        # the planes of the refined pixels: a better fit than the cells' near the rim
        grow_n = np.where(drop[:, None], reg_nrm, np.nan_to_num(fits[1]))
        grow_d = np.where(drop, reg_d, np.einsum("ij,ij->i", grow_n, np.nan_to_num(fits[0])))
        kern.grow_pixels(points, h, w, pix_label, grow_n, grow_d, extra, viewpoint,
                         float(params.distance_m), float(params.distance_per_m2), cp.jump_m,
                         cp.jump_rel, cp.grow_px, cp.gap_px, lab_mom)
        fits = _plane_fits(lab_mom, viewpoint, horizontal, params)
    centroid, normal, rms, ok = fits
    rows_by_label, starts = kern.group_rows(pix_label, n_lab)
    if up is not None:
        dots = normal @ up
        flip = np.where(np.abs(dots) > np.cos(np.radians(45)), dots < 0,
                        np.einsum("ij,ij->i", normal, viewpoint - centroid) < 0)
    else:
        flip = np.einsum("ij,ij->i", normal, viewpoint - centroid) < 0
    normal = np.where(flip[:, None], -normal, normal)
    planes = []
    for k in np.flatnonzero(ok):
        idx = rows_by_label[starts[k]:starts[k + 1]]
        step = -(-len(idx) // cp.max_box_points)
        planes.append(Plane(idx, normal[k].copy(), float(rms[k]), centroid[k].copy(),
                            points[idx[::step]]))
    planes.sort(key=lambda q: -q.n_points)
    timings["segmentation"] = time.perf_counter() - t1
    return planes


# ---------------------------------------------------------------------------
# ground


def _weighted_median(values, weights):
    order = np.argsort(values)
    cum = np.cumsum(weights[order])
    return float(values[order][np.searchsorted(cum, cum[-1] / 2)])


def _floor_from_cells(cells, up, usable, refine_up_deg, *, band_m=0.03, bin_m=0.01,
                      min_fraction=0.01, min_points=200):
    """The floor along ``up`` from the cells: (up, height, n_pixels, levelled) or None.

    :func:`_gravity._floor_along` on cells instead of points: the lowest dense layer
    of up-facing cells (weighted by their pixels) in a height histogram, the strongest
    layer close above it, its weighted median height; then, as ``_refine_given_up``
    does with RANSAC, ``up`` is levelled to the least-squares plane of the floor cells
    where that plane is within ``refine_up_deg`` and spreads in both directions.
    """
    n_total = float(cells.counts.sum())
    with np.errstate(invalid="ignore"):
        sel = usable & (np.abs(cells.normals @ up) >= np.cos(np.radians(30.0)))
    if not sel.any():
        return None
    hgt = cells.centroids[sel] @ up
    wts = cells.counts[sel]
    lo, hi = hgt.min(), hgt.max()
    edges = np.arange(lo - 5 * bin_m, hi + 6 * bin_m, bin_m)
    counts, edges = np.histogram(hgt, bins=edges, weights=wts)
    width = int(round(band_m / bin_m))
    window = np.convolve(counts, np.ones(2 * width + 1), mode="same")
    need = max(min_points, min_fraction * n_total)
    dense = np.flatnonzero(window >= need)
    if len(dense) == 0:
        return None
    b0 = dense[0]
    b = b0 + int(np.argmax(window[b0:b0 + int(round(0.15 / bin_m)) + 1]))
    start = max(0, b - width)
    b = start + int(np.argmax(counts[start:b + width + 1]))
    centre = (edges[b] + edges[b + 1]) / 2
    near = np.abs(hgt - centre) < band_m
    if wts[near].sum() < need:
        return None
    centre = _weighted_median(hgt[near], wts[near])
    idx = np.flatnonzero(sel)
    floor = idx[np.abs(hgt - centre) < band_m]
    acc = cells.moments[floor].sum(axis=0)
    c, n, ev = (a[0] for a in _fit_many(acc[None, :], cells.origin))
    if np.sqrt(ev[2]) < 0.15:  # a floor is a surface, not a ring of stray cells
        return None
    n_floor = float(acc[0])
    if refine_up_deg <= 0:
        return up, centre, n_floor, None
    if np.dot(n, up) < 0:
        n = -n
    for _ in range(2):  # the floor cells of the levelled plane, refitted
        with np.errstate(invalid="ignore"):
            dist = np.abs(cells.centroids[idx] @ n - np.dot(n, c))
        on = idx[dist < band_m]
        if len(on) < 3:
            return up, centre, n_floor, None
        acc = cells.moments[on].sum(axis=0)
        c, n2, ev = (a[0] for a in _fit_many(acc[None, :], cells.origin))
        n = n2 if np.dot(n2, up) > 0 else -n2
    tilt = float(np.degrees(np.arccos(min(1.0, float(np.dot(n, up))))))
    if tilt > refine_up_deg or np.sqrt(ev[1]) < 0.25:
        return up, centre, n_floor, None
    return n, float(np.dot(n, c)), float(acc[0]), tilt


def estimate_ground_cells(cells, points, grid_shape, *, up=None, floor_height_m=None,
                          frame="camera", seed=0, sample_px=2, refine_up_deg=5.0,
                          max_tilt_deg=60.0, min_sensor_height_m=0.2, max_sensor_height_m=3.5):
    """:func:`estimate_ground` for an organised cloud, from its cells.

    Parameters
    ----------
    cells : CellGrid
        :func:`cell_grid` of ``points`` in the cloud's own frame (origin: the sensor).
    points : (H * W, 3) float64
        The organised cloud in its own frame, NaN rows where there is no measurement.
    grid_shape : (int, int)
    up, floor_height_m, frame, seed, refine_up_deg, max_tilt_deg, min_sensor_height_m,
    max_sensor_height_m
        As :func:`estimate_ground`.
    sample_px : int
        Pixel stride of the subsample the floor plane is refined on without ``up``, and
        that decides with ``up`` where the cells show no floor.

    Returns
    -------
    Ground

    Raises
    ------
    NoFloorError
        If no floor is found; the message says which option to pass.

    Notes
    -----
    With ``up`` given, the floor's height is the lowest dense layer of up-facing cells
    and ``up`` is levelled to their least-squares plane (instead of a histogram of
    points and RANSAC on them). Without it, each flat cell proposes the plane through
    it (:func:`estimate_ground_organized`'s one-point RANSAC over cells) and the floor
    is picked and refined as :func:`estimate_ground` does.
    """
    points, h, w = _check_grid(points, grid_shape)
    if up is None and frame == "gravity":
        up = (0.0, 0.0, 1.0)
    usable = (cells.counts >= 3) & (cells.edges == 0) & np.isfinite(cells.evals[:, 0])
    occupied = cells.counts > 0
    if not occupied.any():
        raise InputError("the organised cloud has no valid point")
    if frame == "camera":
        forward = (0.0, 0.0, 1.0)
    else:
        forward = np.median(cells.centroids[occupied], axis=0)
    if up is not None:
        up = normalize_up(up)
        if floor_height_m is not None:
            return ground_from(up, floor_height_m, forward=forward)
        found = _floor_from_cells(cells, up, usable, refine_up_deg)
        if found is None:
            # a strip of floor that fills few whole cells (a view of a shelf): the points
            # of every sample_px-th pixel decide, as estimate_ground_organized does
            # (NoFloorError where they do not show a floor either)
            sub = points.reshape(h, w, 3)[::sample_px, ::sample_px].reshape(-1, 3)
            sub = sub[finite_rows(sub)]
            scale = float(sample_px * sample_px)
            return _ground_along_up(sub, up, None, forward, refine_up_deg, seed, scale=scale,
                                    min_points=max(20, int(200 / scale)), num_iterations=100)
        up_f, height, n_floor, tilt = found
        source = "given" if tilt is None else f"given, levelled to the floor ({tilt:.1f} deg)"
        return ground_from(up_f, height, forward=forward, up_source=source,
                           floor_source="estimated", n_floor_points=int(round(n_floor)))
    with np.errstate(invalid="ignore"):
        variation = np.where(usable, cells.evals[:, 0] / cells.evals.sum(axis=1), 1.0)
    grid = GridCells(cells.shape, cells.cell_px, cells.counts, cells.centroids, cells.normals,
                     variation, usable, cells.moments, cells.origin)
    candidates = _cell_floor_candidates(grid, np.random.default_rng(seed))
    sub = points.reshape(h, w, 3)[::sample_px, ::sample_px].reshape(-1, 3)
    sub = sub[finite_rows(sub)]
    return _ground_from_candidates(candidates, sub, forward, floor_height_m, max_tilt_deg,
                                  min_sensor_height_m, max_sensor_height_m,
                                  scale=float(sample_px * sample_px))
