"""The point cloud type shared by every layer.

Frames and units (see ``docs/conventions.md``):

* ``camera``: the optical frame of a depth camera, x right, y down, z forward, metres.
* ``gravity``: z against gravity (up), metres, origin arbitrary.
* ``world``: the frame the detector works in, built from the input: z up, origin on
  the floor (floor at z = 0), metres. ``cloud2world`` maps the input frame into it.

An *organised* cloud keeps the pixel grid of the depth image it came from: it has
``H * W`` rows in row-major pixel order, and a pixel without a measurement is a row
of NaN. An unorganised cloud has only finite rows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ._array import finite_rows
from .errors import EmptyCloudError, InputError

__all__ = ["Intrinsics", "PointCloud", "check_points", "transform_points"]


def transform_points(points, a2b):
    """``points @ a2b[:3, :3].T + a2b[:3, 3]``, the same numbers, about twice as fast.

    Parameters
    ----------
    points : (N, 3) float64 ndarray
        Points in frame ``a`` (NaN rows stay NaN).
    a2b : (4, 4) float64 ndarray
        Rigid transform from frame ``a`` to frame ``b``.

    Returns
    -------
    (N, 3) float64 ndarray
        The points in frame ``b``.

    Notes
    -----
    Broadcasting a (3,) translation over (N, 3) rows runs numpy's inner loop three
    elements at a time; adding it one column at a time does not (a VGA cloud: 7 ms
    against 2 ms). :func:`affordances.geometry.move_points` is its compiled twin, for
    paths that have loaded numba already (the cell grid); this one keeps numba's
    second of import off the default path.

    Examples
    --------
    >>> a2b = np.eye(4)
    >>> a2b[:3, 3] = [0.0, 0.0, 1.5]
    >>> transform_points(np.array([[1.0, 2.0, 3.0]]), a2b).tolist()
    [[1.0, 2.0, 4.5]]
    """
    a2b = np.asarray(a2b, dtype=np.float64)
    out = np.asarray(points, dtype=np.float64) @ a2b[:3, :3].T
    for k in range(3):
        out[:, k] += a2b[k, 3]
    return out


def check_points(points, name="points", *, allow_nan=False):
    """Return ``points`` as a C-contiguous ``(N, 3)`` float64 array, or raise.

    Parameters
    ----------
    points : array_like, shape (N, 3)
        Coordinates, metres.
    name : str
        How to call the array in the error message.
    allow_nan : bool
        Whether NaN rows (missing measurements of an organised cloud) are allowed.

    Raises
    ------
    InputError
        If the shape is not ``(N, 3)`` or values are infinite (or NaN where not allowed).

    Examples
    --------
    >>> check_points([[0, 0, 1]]).shape
    (1, 3)
    """
    arr = np.ascontiguousarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise InputError(f"{name} must have shape (N, 3), got {arr.shape}")
    if arr.size:
        # reductions, not masks: a (N, 3) bool temporary of a VGA frame costs fresh pages
        if np.fmax.reduce(arr, axis=None) == np.inf or np.fmin.reduce(arr, axis=None) == -np.inf:
            raise InputError(f"{name} contains infinite values")
        if not allow_nan and np.isnan(np.maximum.reduce(arr, axis=None)):
            raise InputError(f"{name} contains NaN values")
    return arr


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics of a depth camera, in pixels.

    Pixel ``(u, v)`` (column, row; the centre of the top-left pixel is ``(0, 0)``)
    with depth ``z`` back-projects to ``x = (u - cx) z / fx``, ``y = (v - cy) z / fy``
    in the camera frame.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    def __post_init__(self):
        if self.width <= 0 or self.height <= 0:
            raise InputError("intrinsics need a positive image size, got "
                             f"{self.width}x{self.height}")
        if not (self.fx > 0 and self.fy > 0 and np.isfinite([self.fx, self.fy]).all()):
            raise InputError("intrinsics need positive focal lengths, got "
                             f"fx={self.fx}, fy={self.fy}")
        if not np.isfinite([self.cx, self.cy]).all():
            raise InputError(f"intrinsics need a finite principal point, got cx={self.cx}, "
                             f"cy={self.cy}")

    @classmethod
    def from_dict(cls, d):
        """Build from a mapping with keys width, height, fx, fy, cx, cy."""
        try:
            return cls(int(d["width"]), int(d["height"]), float(d["fx"]), float(d["fy"]),
                       float(d["cx"]), float(d["cy"]))
        except (KeyError, TypeError, ValueError, OverflowError) as exc:
            raise InputError(f"intrinsics need width, height, fx, fy, cx, cy: {exc}") from None

    def to_dict(self):
        return {"width": self.width, "height": self.height, "fx": self.fx, "fy": self.fy,
                "cx": self.cx, "cy": self.cy}

    @classmethod
    def kinect(cls, width=640, height=480):
        """Kinect v1 style VGA intrinsics (fx = fy = 525, principal point at the centre)."""
        scale = width / 640.0
        return cls(width, height, 525.0 * scale, 525.0 * scale, (width - 1) / 2.0,
                   (height - 1) / 2.0)

    def backproject(self, depth_m):
        """Back-project a depth image to an organised cloud.

        Parameters
        ----------
        depth_m : (H, W) float ndarray
            Depth along the optical axis in metres; 0 or NaN means no measurement.

        Returns
        -------
        points_cam : (H * W, 3) float64 ndarray
            Row-major pixels in the camera frame; missing pixels are NaN rows.

        Examples
        --------
        >>> K = Intrinsics(2, 1, 1.0, 1.0, 0.0, 0.0)
        >>> K.backproject(np.array([[1.0, 0.0]]))[0].tolist()
        [0.0, 0.0, 1.0]
        """
        depth = np.asarray(depth_m, dtype=np.float64)
        if depth.shape != (self.height, self.width):
            raise InputError(
                f"depth image is {depth.shape[1]}x{depth.shape[0]} but the intrinsics say "
                f"{self.width}x{self.height}")
        z = np.where(depth > 0, depth, np.nan)
        u = np.arange(self.width, dtype=np.float64)[None, :]
        v = np.arange(self.height, dtype=np.float64)[:, None]
        # written into the output: every temporary of a VGA frame costs fresh pages
        out = np.empty((self.height, self.width, 3))
        np.multiply(u - self.cx, z, out=out[..., 0])
        out[..., 0] /= self.fx
        np.multiply(v - self.cy, z, out=out[..., 1])
        out[..., 1] /= self.fy
        out[..., 2] = z
        return out.reshape(-1, 3)

    def project(self, points_cam):
        """Project camera-frame points to pixel coordinates ``(u, v)`` (float), shape (N, 2)."""
        p = np.asarray(points_cam, dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.fx * p[:, 0] / p[:, 2] + self.cx
            v = self.fy * p[:, 1] / p[:, 2] + self.cy
        return np.stack([u, v], axis=1)


@dataclass(frozen=True, eq=False)
class PointCloud:
    """A point cloud tagged with its frame.

    Parameters
    ----------
    points : (N, 3) float64 ndarray
        Coordinates in ``frame``, metres. NaN rows only in an organised cloud.
    colors : (N, 3) float32 ndarray or None
        RGB in [0, 1].
    frame : str
        ``"camera"`` (optical frame), ``"gravity"`` (z up) or a name of the user's.
    grid_shape : (int, int) or None
        ``(H, W)`` for an organised cloud, whose rows are the row-major pixels.
    intrinsics : Intrinsics or None
        The camera that produced an organised cloud, where known.
    """

    points: np.ndarray
    colors: np.ndarray | None = None
    frame: str = "camera"
    grid_shape: tuple[int, int] | None = None
    intrinsics: Intrinsics | None = field(default=None, repr=False)

    def __post_init__(self):
        pts = check_points(self.points, allow_nan=self.grid_shape is not None)
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        if self.colors is not None:
            col = np.asarray(self.colors, dtype=np.float32)
            if col.shape != pts.shape:
                raise InputError(f"colors must have shape {pts.shape}, got {col.shape}")
            col.setflags(write=False)
            object.__setattr__(self, "colors", col)
        if self.grid_shape is not None:
            h, w = (int(s) for s in self.grid_shape)
            if h * w != len(pts):
                raise InputError(f"an organised {w}x{h} cloud needs {h * w} rows, got {len(pts)}")
            object.__setattr__(self, "grid_shape", (h, w))

    def __len__(self):
        return len(self.points)

    def __repr__(self):
        grid = f", grid={self.grid_shape[1]}x{self.grid_shape[0]}" if self.grid_shape else ""
        return f"PointCloud({self.n_valid} valid of {len(self)} points, frame={self.frame!r}{grid})"

    @property
    def is_organized(self):
        return self.grid_shape is not None

    @cached_property
    def valid(self):
        """(N,) bool: rows that hold a measurement."""
        return finite_rows(self.points)

    @cached_property
    def n_valid(self):
        return int(self.valid.sum())

    @cached_property
    def valid_points(self):
        """(M, 3) float64: the finite rows only, in order."""
        return self.points[self.valid] if self.is_organized else self.points

    @cached_property
    def valid_index(self):
        """(M,) int64: the row of each valid point in ``points``."""
        return np.flatnonzero(self.valid)

    def require_points(self, what="the cloud"):
        """Raise :class:`EmptyCloudError` if there is no valid point."""
        if self.n_valid == 0:
            raise EmptyCloudError(f"{what} has no valid point (empty, or all NaN / zero depth)")
        return self

    def transformed(self, a2b, frame):
        """Return a new cloud with ``a2b`` (4, 4) applied, now in ``frame`` (grid kept)."""
        a2b = np.asarray(a2b, dtype=np.float64)
        pts = transform_points(self.points, a2b)
        return PointCloud(pts, self.colors, frame, self.grid_shape, self.intrinsics)
