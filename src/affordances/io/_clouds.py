"""Reading point clouds: one registry of readers, unit conversion and the units check.

Every reader takes an existing file and returns ``(points, colors, grid_shape)`` in the
file's own unit: points (N, 3) float64 with NaN rows as stored, colors (N, 3) float32 in
[0, 1] or None, grid_shape ``(H, W)`` or None. :func:`read_cloud` then converts the unit,
turns missing pixels into NaN rows (organised) or drops them (unorganised), and checks.
"""

from __future__ import annotations

import numpy as np

from .._array import finite_rows
from ..cloud import PointCloud
from ..errors import EmptyCloudError, FileFormatError, ParameterError, UnitsError
from ._files import existing_file, load_npy, o3d_read_point_cloud
from ._mesh import is_mesh_file, read_mesh, sample_mesh
from ._pcd import read_pcd
from ._ply import read_ply

__all__ = ["MAX_COORDINATE_M", "UNIT_SCALES", "check_extent", "check_units", "read_cloud",
           "guess_units", "unit_scale", "finish_points"]

#: Metres per unit of each supported length unit.
UNIT_SCALES = {"m": 1.0, "cm": 0.01, "mm": 0.001}

#: Largest coordinate magnitude accepted, metres (10,000 km: geo-referenced clouds fit;
#: beyond it a value is corrupt, and squares of it would overflow downstream).
MAX_COORDINATE_M = 1e7

# Median distance (file units) of the points from their median above which a cloud is
# taken to be in centimetres / millimetres: a room in metres spans less than 30.
_CM_ABOVE = 50.0
_MM_ABOVE = 500.0

def unit_scale(units):
    """Metres per unit for ``units`` ("m", "cm" or "mm")."""
    try:
        return UNIT_SCALES[units]
    except (KeyError, TypeError):
        raise ParameterError(f"units must be one of {', '.join(UNIT_SCALES)}, got {units!r}") \
            from None


def _read_text(fmt):
    def read(path):
        if path.stat().st_size == 0:
            raise EmptyCloudError(f"{path} is empty: it holds 0 points")
        points, colors = o3d_read_point_cloud(path, fmt)
        if len(points) == 0:
            raise FileFormatError(f"{path} could not be read as a .{fmt} point list "
                                  "(lines of x y z numbers)")
        return points, colors, None
    return read


def _read_npy(path):
    arr = load_npy(path)
    expected = "(N, 3) or (N, 6) (xyz + rgb), or (H, W, 3) or (H, W, 6) for an organised cloud"
    if arr.dtype.kind not in "fiu" or arr.dtype.names is not None:
        raise FileFormatError(f"{path} holds {getattr(arr, 'dtype', type(arr))} data; expected "
                              f"a real-valued array of shape {expected}")
    if arr.ndim not in (2, 3) or arr.shape[-1] not in (3, 6) or 0 in arr.shape[:-1]:
        if arr.ndim == 2 and arr.shape[0] == 0 and arr.shape[1] in (3, 6):
            raise EmptyCloudError(f"{path} is a valid .npy cloud but holds 0 points")
        raise FileFormatError(f"{path} holds an array of shape {arr.shape}; expected {expected}")
    grid = arr.shape[:2] if arr.ndim == 3 else None
    flat = arr.reshape(-1, arr.shape[-1]).astype(np.float64)
    points = flat[:, :3]
    colors = None
    if flat.shape[1] == 6:
        rgb = flat[:, 3:]
        have = finite_rows(points) & finite_rows(rgb)
        rgb = np.where(have[:, None], rgb, 0.0)
        top = rgb.max() if rgb.size else 0.0
        if rgb.min() < 0 or top > 255:
            raise FileFormatError(f"{path} has colours outside 0..255 (range {rgb.min():g} to "
                                  f"{top:g}); columns 3-5 must be rgb in 0..1 or 0..255")
        # Colours in 0..255 unless every value is within 0..1.
        colors = (rgb / 255.0 if top > 1.0 else rgb).astype(np.float32)
    return points, colors, grid


#: The reader of each extension (lower case).
READERS = {".pcd": read_pcd, ".ply": read_ply, ".npy": _read_npy,
           ".xyz": _read_text("xyz"), ".pts": _read_text("pts"), ".obj": None}
# .obj (and a .ply with faces) is a mesh: read_cloud samples its surface (see _mesh).


def check_extent(points_m, what):
    """Raise FileFormatError where a finite coordinate exceeds :data:`MAX_COORDINATE_M`."""
    with np.errstate(invalid="ignore"):
        top = np.nanmax(np.abs(points_m), initial=0.0) if np.size(points_m) else 0.0
    if np.isfinite(top) and top > MAX_COORDINATE_M:
        raise FileFormatError(f"{what} has coordinates up to {top:.3g} m; points of a scan lie "
                              f"within {MAX_COORDINATE_M:g} m of its origin (corrupt data, or a "
                              "wrong unit)")


def finish_points(points_m, colors, grid_shape):
    """Normalise missing measurements: NaN rows (organised) or dropped rows (unorganised).

    In an organised cloud non-finite rows and (0, 0, 0) rows (what some drivers write for
    "no measurement") become NaN rows; an unorganised cloud keeps only finite rows.
    """
    finite = finite_rows(points_m)
    if grid_shape is not None:
        missing = ~finite | (points_m == 0).all(axis=1)
        points_m = np.where(missing[:, None], np.nan, points_m)
        if colors is not None:
            colors = np.where(missing[:, None], 0.0, colors).astype(np.float32)
        return points_m, colors
    if not finite.all():
        points_m = points_m[finite]
        colors = colors[finite] if colors is not None else None
    return points_m, colors


def read_cloud(path, *, units="m", frame=None, check=True, seed=0, mesh_points=None):
    """Read a point cloud file (.pcd, .ply, .npy, .xyz, .pts) or a mesh (.obj, .ply with faces).

    Parameters
    ----------
    path : str or os.PathLike
        The file; its extension chooses the reader (see ``READERS``).
    units : {"m", "cm", "mm"}
        The unit of the file's coordinates; converted to metres here.
    frame : str or None
        The frame of the coordinates; ``"camera"`` where None.
    check : bool
        Run :func:`check_units` (raise where the result still looks like mm or cm).
    seed : int
        Seed of the surface sampling of a mesh (the same seed gives the same points).
    mesh_points : int or None
        How many points to sample from a mesh; None: 10,000 per square metre of surface
        (1,000 to 1,000,000). Ignored for point files.

    Returns
    -------
    PointCloud
        Points (N, 3) float64 in metres in ``frame``. An organised file (PCD with
        HEIGHT > 1, (H, W, 3|6) .npy) keeps its grid, missing pixels (NaN, inf or (0, 0, 0))
        being NaN rows; an unorganised one keeps only its finite rows. A mesh gives points
        drawn uniformly over its surface (with the vertex colours interpolated).

    Raises
    ------
    FileFormatError
        Missing file, directory, unknown extension, corrupt or truncated file, bad shape.
    EmptyCloudError
        The file holds no valid point (0 points, all NaN or all zero).
    UnitsError
        With ``check``: the coordinates look like millimetres or centimetres.

    Examples
    --------
    >>> import tempfile, numpy as np
    >>> path = tempfile.mkdtemp() + "/cloud.npy"
    >>> np.save(path, np.array([[1000.0, 0.0, 2000.0], [0.0, 500.0, 2500.0]]))
    >>> read_cloud(path, units="mm").points[0].tolist()
    [1.0, 0.0, 2.0]
    """
    path = existing_file(path)
    scale = unit_scale(units)
    suffix = path.suffix.lower()
    if suffix not in READERS:
        raise FileFormatError(f"{path} has an unknown extension {path.suffix!r}; supported are "
                              f"{', '.join(sorted(READERS))}")
    try:
        if is_mesh_file(path):
            vertices, triangles, vertex_colors = read_mesh(path)
            points, colors = sample_mesh(vertices, triangles, vertex_colors,
                                         n_points=mesh_points, scale_m=scale, seed=seed)
            grid = None
        else:
            points, colors, grid = READERS[suffix](path)
    except OSError as exc:
        raise FileFormatError(f"{path} could not be read ({exc.strerror or exc})") from None
    with np.errstate(over="ignore", invalid="ignore"):  # checked just below
        points, colors = finish_points(points * scale, colors, grid)
    check_extent(points, str(path))
    cloud = PointCloud(points, colors, frame or "camera", grid)
    if cloud.n_valid == 0 or (not cloud.is_organized and not np.any(cloud.points)):
        raise EmptyCloudError(f"{path} has no valid point (all NaN or all zero)")
    if check:
        check_units(cloud, units_flag='units="{units}"', what=str(path))
    return cloud


def guess_units(points):
    """Guess the unit of coordinates from their spread.

    Parameters
    ----------
    points : (N, 3) float ndarray
        Coordinates; NaN rows are ignored.

    Returns
    -------
    units : str
        ``"m"``, ``"cm"`` or ``"mm"``.
    median_range : float
        Median distance of the valid points from their median, in the points' unit.
    """
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[finite_rows(pts)]
    if len(pts) == 0:
        return "m", 0.0
    spread = float(np.median(np.linalg.norm(pts - np.median(pts, axis=0), axis=1)))
    if spread > _MM_ABOVE:
        return "mm", spread
    if spread > _CM_ABOVE:
        return "cm", spread
    return "m", spread


def check_units(cloud, *, units_flag="--units {units}", what="the cloud"):
    """Raise :class:`UnitsError` where a cloud's coordinates look like mm or cm, not metres.

    The test: the median distance of the valid points from their median is above 50
    (a room in metres spans less than 30); above 500 it says millimetres, else centimetres.

    Parameters
    ----------
    cloud : PointCloud or (N, 3) array_like
        Coordinates meant to be metres.
    units_flag : str
        What the message tells the user to pass; ``{units}`` is replaced by the guessed
        unit ("mm" or "cm"), so the CLI says ``--units mm`` and the API ``units="mm"``.
    what : str
        What to call the cloud in the message (a file name, say).

    Returns
    -------
    cloud
        Unchanged, where it looks like metres.

    Examples
    --------
    >>> import numpy as np
    >>> points_mm = np.array([[0.0, 0, 0], [3000, 0, 0], [0, 2500, 0]])
    >>> try:
    ...     check_units(points_mm)
    ... except UnitsError as exc:
    ...     print(exc)
    the cloud: coordinates look like millimetres (median range 2500.0); pass --units mm
    """
    points = cloud.points if isinstance(cloud, PointCloud) else cloud
    units, spread = guess_units(points)
    if units != "m":
        name = {"mm": "millimetres", "cm": "centimetres"}[units]
        flag = units_flag.replace("{units}", units)
        raise UnitsError(f"{what}: coordinates look like {name} (median range {spread:.1f}); "
                         f"pass {flag}")
    return cloud
