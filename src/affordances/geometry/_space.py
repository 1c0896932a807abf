"""Observed space: which places the sensor saw empty, which it saw occupied, which it never saw.

A depth sensor measures more than surfaces: along every pixel's ray the space between
the sensor and the return is empty. The body fit needs all three states: a body may not
stand in *occupied* space, the sensor's *free* space tells a hole in a seat from a seat
part hidden behind a backrest, and *unknown* space (behind surfaces, outside the image,
where no depth came back) is allowed but counted.

The space is *projective*: a query point is projected into the depth image and compared
with the depth measured there. This needs no voxel grid and no ray casting, costs a few
array lookups per query, and is exact to the image's resolution (Open3D's
``RaycastingScene`` would answer the same question for a mesh, which a single depth image
does not give without meshing it first; a voxel grid of the whole view would cost
memory and time for space the fit never asks about). Spaces are built

* from a depth image or an organised cloud in the camera frame (:func:`depth_space`);
* from an unorganised cloud seen from one viewpoint (its origin): the points are splatted
  into a virtual depth image at their own angular density (:func:`virtual_depth_space`),
  after a check that they do form one view (few points hide behind others);
* otherwise occupied where the points are, free elsewhere within their bounds (a fused or
  scanned cloud samples every surface it saw), from the points themselves
  (:class:`OccupancySpace`).

Any object with a ``classify(points)`` method that returns these states can stand in
(a fused map gives its TSDF's observed space this way): see :class:`Space`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .._array import column_bounds, finite_rows, row_norms
from ..cloud import Intrinsics, transform_points
from ..errors import InputError

__all__ = ["UNKNOWN", "FREE", "OCCUPIED", "Space", "DepthSpace", "OccupancySpace",
           "TransformedSpace", "depth_space", "virtual_depth_space", "space_from_cloud",
           "surface_margin_m"]

UNKNOWN = np.uint8(0)
"""Never observed: behind a surface, outside the image, or no depth returned."""
FREE = np.uint8(1)
"""Observed empty: a sensor ray passed through it before it hit a surface."""
OCCUPIED = np.uint8(2)
"""Observed surface (within the sensor's noise of a measured point)."""


class Space(Protocol):
    """What the fit asks of observed space."""

    def classify(self, points: np.ndarray) -> np.ndarray:
        """(N,) uint8 states (``UNKNOWN``, ``FREE``, ``OCCUPIED``) of (N, 3) points."""


def surface_margin_m(range_m, base_m=0.02, per_m2=0.0035):
    """How far from a measured depth a point still counts as on the surface.

    Kinect-type depth noise grows with the square of the range (about 1.4 mm at 1 m,
    2.3 cm at 4 m, one sigma, plus disparity quantisation); the margin is about three
    sigmas, and at least ``base_m`` (half the spacing of the body's samples).
    """
    return base_m + per_m2 * np.square(range_m)


@dataclass(frozen=True, eq=False)
class DepthSpace:
    """The space seen by one pinhole depth camera.

    Attributes
    ----------
    depth_m : (H, W) float64
        Depth along the optical axis (camera z), metres; NaN where nothing came back.
    intrinsics : Intrinsics
    cam2frame : (4, 4) float64
        Maps the camera's optical frame into the frame that queries are given in.
    window_px : int
        Half-width of the pixel window searched for a surface near a query (1: 3 x 3),
        so that a query next to a depth edge or on a thin part still finds its surface.
    """

    depth_m: np.ndarray
    intrinsics: Intrinsics
    cam2frame: np.ndarray
    window_px: int = 1

    def __post_init__(self):
        depth = np.asarray(self.depth_m, dtype=np.float64)
        k = self.intrinsics
        if depth.shape != (k.height, k.width):
            raise InputError(f"depth image is {depth.shape[1]}x{depth.shape[0]} but the "
                             f"intrinsics say {k.width}x{k.height}")
        w = int(self.window_px)
        padded = np.full((depth.shape[0] + 2 * w, depth.shape[1] + 2 * w), np.nan)
        padded[w:w + depth.shape[0], w:w + depth.shape[1]] = np.where(depth > 0, depth, np.nan)
        padded.setflags(write=False)
        object.__setattr__(self, "_padded", padded)
        T = np.asarray(self.cam2frame, dtype=np.float64)
        object.__setattr__(self, "_frame2cam", np.linalg.inv(T))

    def classify(self, points):
        """States of query points (frame of ``cam2frame``'s output).

        Parameters
        ----------
        points : (N, 3) float64

        Returns
        -------
        (N,) uint8
        """
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        f2c = self._frame2cam
        pc = transform_points(p, f2c)
        z = pc[:, 2]
        k = self.intrinsics
        out = np.zeros(len(p), dtype=np.uint8)
        front = z > 0.05
        if not front.any():
            return out
        idx = np.flatnonzero(front)
        zf = z[idx]
        u = np.rint(k.fx * pc[idx, 0] / zf + k.cx).astype(np.int64)
        v = np.rint(k.fy * pc[idx, 1] / zf + k.cy).astype(np.int64)
        inside = (u >= 0) & (u < k.width) & (v >= 0) & (v < k.height)
        idx, zf, u, v = idx[inside], zf[inside], u[inside], v[inside]
        w = int(self.window_px)
        D = self._padded
        margin = surface_margin_m(zf)
        occupied = np.zeros(len(idx), dtype=bool)
        # flat offsets into the padded image: one 1-D take per window pixel
        cols_d = D.shape[1]
        base = (v + w) * cols_d + (u + w)
        flat = D.ravel()
        with np.errstate(invalid="ignore"):
            for dv in range(-w, w + 1):
                for du in range(-w, w + 1):
                    d = flat.take(base + (dv * cols_d + du))
                    occupied |= np.abs(d - zf) <= margin
            centre = flat.take(base)
            free = ~occupied & (centre > zf + margin)
        out[idx[occupied]] = OCCUPIED
        out[idx[free]] = FREE
        return out


@dataclass(frozen=True, eq=False)
class OccupancySpace:
    """Occupied where the points are; elsewhere unknown, or free inside their bounds.

    Without a viewpoint there are no rays, so no free space is observed. For a cloud that
    samples every surface of a scene (a fused map's points, a scanned room's mesh), space
    away from every point within the scan's bounds is empty to the best of knowledge:
    ``free_inside=True`` says so (the default of :func:`space_from_cloud`), and only what
    lies outside the points' bounding box is unknown.

    Attributes
    ----------
    points : (N, 3) float64
        Finite points, the frame queries are given in.
    voxel_m : float
        A query is occupied when a point lies in its voxel or a face-adjacent one.
    free_inside : bool
    """

    points: np.ndarray
    voxel_m: float = 0.04
    free_inside: bool = False

    def __post_init__(self):
        p = np.asarray(self.points, dtype=np.float64)
        p = p[finite_rows(p)]
        keys = np.unique(_voxel_keys(p, self.voxel_m))
        object.__setattr__(self, "_keys", keys)
        lo, hi = column_bounds(p) if len(p) else (np.zeros(3), np.zeros(3))
        object.__setattr__(self, "_bounds", (lo, hi))

    def classify(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        out = np.zeros(len(p), dtype=np.uint8)
        if not len(self._keys):
            return out
        if self.free_inside:
            lo, hi = self._bounds
            out[np.all((p >= lo) & (p <= hi), axis=1)] = FREE
        cell = np.floor(p / self.voxel_m).astype(np.int64)
        hit = np.zeros(len(p), dtype=bool)
        for off in ((0, 0, 0), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1),
                    (0, 0, -1)):
            k = _pack(cell + np.asarray(off))
            pos = np.clip(np.searchsorted(self._keys, k), 0, len(self._keys) - 1)
            hit |= self._keys[pos] == k
        out[hit] = OCCUPIED
        return out


@dataclass(frozen=True, eq=False)
class TransformedSpace:
    """A space queried in another frame: ``query2space`` maps queries into its frame."""

    space: object
    query2space: np.ndarray

    def classify(self, points):
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        return self.space.classify(transform_points(p, self.query2space))


def _pack(cell):
    # 21 bits per axis: +-1M voxels, tens of kilometres at 2 cm
    c = cell + (1 << 20)
    return (c[:, 0] << 42) | (c[:, 1] << 21) | c[:, 2]


def _voxel_keys(points, voxel_m):
    return _pack(np.floor(points / voxel_m).astype(np.int64))


def depth_space(cloud):
    """The projective space of an organised cloud in the camera frame.

    The intrinsics are the cloud's own; an organised cloud without them (an organised
    PCD) has them fitted to its pixel grid (``u = fx x / z + cx`` per column, the same
    for rows), which is exact for a pinhole sensor.

    Parameters
    ----------
    cloud : PointCloud
        Organised, ``frame == "camera"``.

    Returns
    -------
    DepthSpace or None
        None where the grid is not a pinhole image (the fit of the intrinsics leaves
        more than half a pixel of error).
    """
    if not cloud.is_organized or cloud.frame != "camera":
        raise InputError("depth_space needs an organised cloud in the camera frame")
    h, w = cloud.grid_shape
    pts = cloud.points
    z = pts[:, 2].reshape(h, w)
    k = cloud.intrinsics or _fit_intrinsics(pts, h, w)
    if k is None:
        return None
    return DepthSpace(np.where(np.isfinite(z) & (z > 0), z, np.nan), k, np.eye(4))


def _fit_intrinsics(points_cam, h, w, max_error_px=0.5):
    valid = np.flatnonzero(finite_rows(points_cam) & (points_cam[:, 2] > 0))
    if len(valid) < 100:
        return None
    step = max(1, len(valid) // 20000)
    rows = valid[::step]
    p = points_cam[rows]
    u, v = (rows % w).astype(np.float64), (rows // w).astype(np.float64)
    out = []
    for coord, pix in ((p[:, 0] / p[:, 2], u), (p[:, 1] / p[:, 2], v)):
        A = np.stack([coord, np.ones_like(coord)], axis=1)
        sol, *_ = np.linalg.lstsq(A, pix, rcond=None)
        if not sol[0] > 0 or np.max(np.abs(A @ sol - pix)) > max_error_px:
            return None
        out.append(sol)
    (fx, cx), (fy, cy) = out
    return Intrinsics(w, h, float(fx), float(fy), float(cx), float(cy))


def virtual_depth_space(points, *, max_hidden=0.1, max_half_angle_deg=70.0):
    """The space of an unorganised single-view cloud, seen from its origin.

    The points are splatted, nearest first, into a virtual pinhole image looking along
    their mean direction, with about one point per pixel (their own angular density).
    A cloud that is not one view (a fused map, a merged scan) shows itself by points
    hiding behind other points of the same pixel; then there is no such space.

    Parameters
    ----------
    points : (N, 3) float64
        Finite points; the sensor is assumed at the origin of their frame.
    max_hidden : float
        Largest fraction of points that may lie behind a nearer surface in their pixel.
    max_half_angle_deg : float
        Points farther than this from the view direction cannot be one pinhole view.

    Returns
    -------
    DepthSpace or None
    """
    p = np.asarray(points, dtype=np.float64)
    r = row_norms(p)
    keep = r > 0.1
    p, r = p[keep], r[keep]
    if len(p) < 1000:
        return None
    forward = np.mean(p / r[:, None], axis=0)
    if np.linalg.norm(forward) < 1e-6:
        return None
    forward /= np.linalg.norm(forward)
    helper = np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    x_axis = np.cross(helper, forward)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(forward, x_axis)
    R = np.stack([x_axis, y_axis, forward])  # frame -> virtual camera
    pc = p @ R.T
    if np.min(pc[:, 2] / r) < np.cos(np.radians(max_half_angle_deg)):
        return None
    a, b = pc[:, 0] / pc[:, 2], pc[:, 1] / pc[:, 2]
    a0, a1 = np.quantile(a, [0.0, 1.0])
    b0, b1 = np.quantile(b, [0.0, 1.0])
    # about one point per pixel of the area the points cover
    cover = _covered_area(a, b, a0, a1, b0, b1)
    pix = np.sqrt(cover / len(p)) * 1.15
    fx = 1.0 / pix
    width, height = int(np.ceil((a1 - a0) * fx)) + 3, int(np.ceil((b1 - b0) * fx)) + 3
    if width * height > 16_000_000:
        return None
    cx, cy = -a0 * fx + 1.0, -b0 * fx + 1.0
    u = np.rint(a * fx + cx).astype(np.int64)
    v = np.rint(b * fx + cy).astype(np.int64)
    flat = v * width + u
    z = pc[:, 2]
    order = np.lexsort((z, flat))  # per pixel, nearest first
    first = np.r_[True, flat[order][1:] != flat[order][:-1]]
    depth = np.full(width * height, np.inf)
    depth[flat[order[first]]] = z[order[first]]
    hidden = z > depth[flat] + surface_margin_m(z)
    if hidden.mean() > max_hidden:
        return None
    depth = np.where(np.isfinite(depth), depth, np.nan).reshape(height, width)
    k = Intrinsics(width, height, fx, fx, cx, cy)
    cam2frame = np.eye(4)
    cam2frame[:3, :3] = R.T
    return DepthSpace(depth, k, cam2frame)


def _covered_area(a, b, a0, a1, b0, b1, n=64):
    """Area (in normalised image units) of the cells of an n x n grid that hold points."""
    da, db = max(a1 - a0, 1e-9) / n, max(b1 - b0, 1e-9) / n
    ia = np.clip(((a - a0) / da).astype(np.int64), 0, n - 1)
    ib = np.clip(((b - b0) / db).astype(np.int64), 0, n - 1)
    return len(np.unique(ia * n + ib)) * da * db


def space_from_cloud(cloud):
    """The best space a single cloud gives, in the cloud's own frame.

    Organised clouds in the camera frame give their depth image's space; an unorganised
    cloud (or one in another frame) gives a virtual depth image from its origin where its
    points form one view from there; otherwise occupied near the points, free elsewhere
    inside their bounds (see :class:`OccupancySpace`).

    Parameters
    ----------
    cloud : PointCloud

    Returns
    -------
    space : DepthSpace or OccupancySpace
    kind : str
        ``"depth"``, ``"virtual-depth"`` or ``"occupancy"``.
    """
    if cloud.is_organized and cloud.frame == "camera":
        space = depth_space(cloud)
        if space is not None:
            return space, "depth"
    pts = cloud.valid_points
    space = virtual_depth_space(pts)
    if space is not None:
        return space, "virtual-depth"
    return OccupancySpace(pts, free_inside=True), "occupancy"
