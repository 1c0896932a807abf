"""Gravity and the floor: the ``world`` frame the detector works in.

Where the input gives ``up`` (a dataset key, ``--up``, or a cloud in the ``gravity``
frame) it is used as is and only the floor height is found, from the lowest dense
layer of points along ``up``. Otherwise ``up`` is estimated: RANSAC planes of a coarse
copy of the cloud are candidates, and the floor is the *lowest* large plane whose
normal lies within ``max_tilt_deg`` of the camera's image-up (-y in the optical
frame) with the sensor above it. A floor that cannot be found is an error that says
so; it is never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._array import row_norms
from ..errors import InputError, NoFloorError
from ._planes import voxel_downsample

__all__ = ["Ground", "estimate_ground", "ground_from", "normalize_up", "IMAGE_UP_CAM",
           "ransac_plane"]

IMAGE_UP_CAM = np.array([0.0, -1.0, 0.0])
"""The camera's image-up direction in the optical frame (y points down)."""


@dataclass(frozen=True)
class Ground:
    """Gravity and floor of one cloud.

    Attributes
    ----------
    up : (3,) float64
        Unit vector against gravity, in the cloud's frame.
    floor_height_m : float
        The floor's offset along ``up``: floor points satisfy ``up . p = floor_height_m``.
    cloud2world : (4, 4) float64
        Maps the cloud's frame to ``world`` (z up, floor at z = 0, origin below the sensor).
    up_source, floor_source : str
        ``"given"`` or ``"estimated"``.
    n_floor_points : int
        Points within the floor band (0 where the floor height was given).
    """

    up: np.ndarray
    floor_height_m: float
    cloud2world: np.ndarray
    up_source: str
    floor_source: str
    n_floor_points: int = 0

    @property
    def world2cloud(self):
        r, t = self.cloud2world[:3, :3], self.cloud2world[:3, 3]
        out = np.eye(4)
        out[:3, :3] = r.T
        out[:3, 3] = -r.T @ t
        return out

    @property
    def sensor_height_m(self):
        """Height of the cloud's origin (the sensor, for a scan) above the floor."""
        return float(self.cloud2world[2, 3])


def normalize_up(up):
    """Return ``up`` as a unit (3,) float64 vector, or raise :class:`InputError`."""
    v = np.asarray(up, dtype=np.float64).reshape(-1)
    if v.shape != (3,) or not np.isfinite(v).all():
        raise InputError(f"up must be 3 finite numbers, got {up!r}")
    n = np.linalg.norm(v)
    if n < 1e-9:
        raise InputError("up must not be the zero vector")
    return v / n


def ground_from(up, floor_height_m, *, forward=(0.0, 0.0, 1.0), up_source="given",
                floor_source="given", n_floor_points=0):
    """Build a :class:`Ground` from ``up`` and the floor offset.

    The world x axis is ``forward`` (the camera's optical axis by default) projected
    onto the floor, so a top view of the world shows the scene as the camera faced it.

    Examples
    --------
    >>> g = ground_from([0, -1, 0], -1.2)
    >>> np.round(g.cloud2world[:3, :3] @ [0, 0, 2.0] + g.cloud2world[:3, 3], 6).tolist()
    [2.0, 0.0, 1.2]
    """
    z = normalize_up(up)
    f = np.asarray(forward, dtype=np.float64)
    x = f - np.dot(f, z) * z
    if np.linalg.norm(x) < 1e-6:
        x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    r = np.stack([x, y, z])
    c2w = np.eye(4)
    c2w[:3, :3] = r
    c2w[2, 3] = -float(floor_height_m)
    return Ground(z, float(floor_height_m), c2w, up_source, floor_source, int(n_floor_points))


def _floor_along(points, up, band_m=0.03, bin_m=0.01, min_fraction=0.01, min_points=200):
    """Lowest dense layer of points along ``up``: (height, n_points) or None."""
    h = points @ up
    lo, hi = np.percentile(h, [0.1, 99.9])  # one partition for both
    edges = np.arange(lo - 5 * bin_m, hi + 6 * bin_m, bin_m)
    counts, edges = np.histogram(h, bins=edges)
    width = int(round(band_m / bin_m))
    window = np.convolve(counts, np.ones(2 * width + 1, dtype=np.int64), mode="same")
    need = max(min_points, min_fraction * len(h))
    dense = np.flatnonzero(window >= need)
    if len(dense) == 0:
        return None
    # the floor is the strongest layer close above the lowest dense one: a floor seen
    # by a real sensor is often split into thin layers by depth bias and quantisation
    b0 = dense[0]
    reach = int(round(0.15 / bin_m))
    b = b0 + int(np.argmax(window[b0:b0 + reach + 1]))
    # the window's maximum may sit at the edge of a plateau: go to the raw peak in it
    start = max(0, b - width)
    b = start + int(np.argmax(counts[start:b + width + 1]))
    centre = (edges[b] + edges[b + 1]) / 2
    near = np.abs(h - centre) < band_m
    sel = h[near]
    if len(sel) < need:
        return None
    centre = float(np.median(sel))
    near = np.abs(h - centre) < band_m
    # a floor is a surface, not a ring of stray points: require horizontal spread
    sel = np.compress(near, points, axis=0)
    spread = sel - sel.mean(axis=0)
    spread -= np.outer(spread @ up, up)
    if np.sqrt(np.linalg.eigvalsh(spread.T @ spread / len(spread))[-1]) < 0.15:
        return None
    return centre, int(near.sum())


def ransac_plane(points, distance_m, iterations, rng, *, max_eval=4000):
    """The plane with the most inliers among ``iterations`` random 3-point hypotheses.

    Open3D's ``segment_plane`` runs its hypotheses on several threads and is not
    repeatable for a seed (the same cloud gave three different floors in five runs),
    so the detector's own random steps use this small numpy RANSAC instead: scored
    on at most ``max_eval`` evenly spread points, then refitted by least squares to
    the inliers among all points.

    Parameters
    ----------
    points : (N, 3) float64
    distance_m : float
        Inlier distance.
    iterations : int
    rng : numpy.random.Generator

    Returns
    -------
    normal : (3,) float64
        Unit normal (sign arbitrary).
    offset : float
        ``normal . p = offset`` on the plane.
    inliers : (N,) bool

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> pts = np.r_[np.c_[rng.uniform(-1, 1, (900, 2)), np.zeros(900)],
    ...             rng.uniform(-1, 1, (300, 3))]
    >>> n, d, inl = ransac_plane(pts, 0.01, 200, np.random.default_rng(1))
    >>> round(abs(float(n[2])), 3), int(inl[:900].sum()) == 900
    (1.0, True)
    """
    n_pts = len(points)
    if n_pts < 3:
        raise InputError(f"a plane needs at least 3 points, got {n_pts}")
    step = max(1, n_pts // max_eval)
    sample = points[::step]
    tri = points[rng.integers(0, n_pts, size=(iterations, 3))]
    normals = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normals, axis=1)
    good = norm > 1e-12
    normals = normals[good] / norm[good, None]
    offsets = np.einsum("ij,ij->i", normals, tri[good, 0])
    if len(normals) == 0:
        raise InputError("the points are collinear: no plane can be fitted")
    scores = np.zeros(len(normals), dtype=np.int64)
    for start in range(0, len(normals), 256):  # bounded memory: 256 x max_eval at a time
        part = slice(start, start + 256)
        dist = np.abs(sample @ normals[part].T - offsets[part])
        scores[part] = (dist < distance_m).sum(axis=0)
    best = int(np.argmax(scores))
    n, d = normals[best], offsets[best]
    for _ in range(2):  # least-squares refit on the inliers among all points
        inliers = np.abs(points @ n - d) < distance_m
        if inliers.sum() < 3:
            break
        sel = np.compress(inliers, points, axis=0)
        c = sel.mean(axis=0)
        _, _, vt = np.linalg.svd(sel - c, full_matrices=False)
        n, d = vt[2], float(vt[2] @ c)
    inliers = np.abs(points @ n - d) < distance_m
    return n, float(d), inliers


def _ransac_candidates(points, seed, n_planes=10, voxel_m=0.05, distance_m=0.03):
    """Up to ``n_planes`` (normal, offset, n_inliers) from iterative RANSAC."""
    coarse, _ = voxel_downsample(points, voxel_m)
    rng = np.random.default_rng(int(seed))
    out = []
    remaining = coarse
    total = len(coarse)
    for _ in range(n_planes):
        if len(remaining) < max(50, 0.02 * total):
            break
        n, d, inliers = ransac_plane(remaining, distance_m, 400, rng)
        if inliers.sum() < max(30, 0.02 * total):
            break
        out.append((n, d, int(inliers.sum())))
        remaining = remaining[~inliers]
    return out, total


def _refine_floor(points, normal, offset, iterations=4):
    """Least-squares floor plane near a hypothesis, trusting near points more.

    Depth noise grows with the square of the range and far floor points of a Kinect
    also carry a systematic bend, so each round fits the plane to the points inside
    a range-dependent band and keeps the nearer half of them.
    """
    n, off = np.asarray(normal, dtype=np.float64), float(offset)
    rng_m = row_norms(points)
    band = 0.05
    count = 0
    for _ in range(iterations):
        tol = band + 0.004 * rng_m**2
        near = np.abs(points @ n - off) < tol
        if near.sum() < 50:
            break
        sel, r = np.compress(near, points, axis=0), rng_m[near]
        sel = sel[r <= np.median(r)] if len(sel) > 400 else sel
        c = sel.mean(axis=0)
        _, _, vt = np.linalg.svd(sel - c, full_matrices=False)
        n = vt[2] if np.dot(vt[2], n) > 0 else -vt[2]
        off = float(np.dot(n, c))
        count = int(near.sum())
        band = max(0.02, band * 0.6)
    return n, off, count


def _pick_floor(candidates, prior, cos_max, min_h, max_h):
    """The floor among RANSAC planes: the best supported of the lowest layer.

    Far floors of a Kinect come out as several parallel RANSAC planes a few cm apart
    (depth quantisation): those form one layer, and the layer's best-supported plane
    is a better hypothesis than its lowest one.
    """
    ok = []
    for normal, offset, n_in in candidates:
        if np.dot(normal, prior) < 0:
            normal, offset = -normal, -offset
        if np.dot(normal, prior) < cos_max or not min_h <= -offset <= max_h:
            continue
        ok.append((normal, offset, n_in))
    if not ok:
        return None
    lowest = min(o[1] for o in ok)
    layer = [o for o in ok if o[1] - lowest < 0.25]
    return max(layer, key=lambda o: o[2])


def _refine_given_up(points, up, height, max_deg, seed, band_m=0.15, distance_m=0.015,
                     num_iterations=1000):
    """Level a given ``up`` to the floor plane, where the floor clearly says so.

    A given gravity vector is often a little off (SUN RGB-D's levelled clouds have
    floors 2-3 deg from their z axis); over a room that is 10 cm of seat height. The
    floor is what the agent's feet stand on, so where a large, well-supported floor
    plane lies within ``max_deg`` of the given up, its normal is used instead.
    Returns (up, floor_height, n_floor_points, tilt_deg) or None.
    """
    h = points @ up - height
    band = np.compress((h > -band_m) & (h < band_m), points, axis=0)
    if len(band) < 500:
        return None
    sample = band if len(band) <= 60000 else band[:: len(band) // 60000 + 1]
    n, _, inliers = ransac_plane(sample, distance_m, num_iterations,
                                 np.random.default_rng(int(seed)))
    if np.dot(n, up) < 0:
        n = -n
    tilt = float(np.degrees(np.arccos(min(1.0, float(np.dot(n, up))))))
    sel = np.compress(inliers, sample, axis=0)
    if tilt > max_deg or len(sel) < 0.5 * len(sample):
        return None
    flat = sel - sel.mean(axis=0)
    flat -= np.outer(flat @ n, n)
    spread = np.sqrt(np.clip(np.linalg.eigvalsh(flat.T @ flat / len(flat)), 0, None))
    if spread[1] < 0.25:  # a strip of floor cannot fix a tilt about its own axis
        return None
    c = sel.mean(axis=0)
    _, _, vt = np.linalg.svd(sel - c, full_matrices=False)
    n = vt[2] if np.dot(vt[2], up) > 0 else -vt[2]
    tilt = float(np.degrees(np.arccos(min(1.0, float(np.dot(n, up))))))
    if tilt > max_deg:
        return None
    off = float(np.dot(n, c))
    count = int((np.abs(points @ n - off) < 0.03).sum())
    return n, off, count, tilt


def _ground_along_up(points, up, floor_height_m, forward, refine_up_deg, seed, *, scale=1.0,
                    min_points=200, num_iterations=1000):
    """The ground for a given ``up``: the floor's height from ``points`` (levelled to
    the floor plane within ``refine_up_deg``) unless ``floor_height_m`` is given.

    ``points`` may be a subsample in which each point stands for ``scale`` points of
    the cloud (the floor's point count is scaled back).
    """
    up = normalize_up(up)
    if floor_height_m is not None:
        return ground_from(up, floor_height_m, forward=forward)
    found = _floor_along(points, up, min_points=min_points)
    if found is None:
        raise NoFloorError(
            "no floor found below the scene along the given up vector; "
            "pass the floor height (--floor-height, in the cloud's frame along up)")
    height, n_floor = found
    source = "given"
    if refine_up_deg > 0:
        refined = _refine_given_up(points, up, height, refine_up_deg, seed,
                                   num_iterations=num_iterations)
        if refined is not None:
            up, height, n_floor, tilt = refined
            source = f"given, levelled to the floor ({tilt:.1f} deg)"
    return ground_from(up, height, forward=forward, up_source=source,
                       floor_source="estimated", n_floor_points=int(round(n_floor * scale)))


def _ground_from_candidates(candidates, points, forward, floor_height_m, max_tilt_deg,
                           min_sensor_height_m, max_sensor_height_m, *, scale=1.0):
    """The ground from floor hypotheses ``(normal, offset, n_points)``, largest first:
    the largest facing the camera's image-up with the sensor above it, refined on
    ``points`` (a subsample of ``scale`` points each, as in :func:`_ground_along_up`).
    """
    prior = IMAGE_UP_CAM
    cos_max = np.cos(np.radians(max_tilt_deg))
    # the sensor sits at the origin of a scan, so its height above a plane is -offset
    best = _pick_floor(candidates, prior, cos_max, min_sensor_height_m, max_sensor_height_m)
    if best is None:
        if floor_height_m is not None:
            # no floor in view, but the user knows its height: take up from the
            # largest plane facing image-up, or image-up itself
            facing = [c for c in candidates if abs(np.dot(c[0], prior)) >= cos_max]
            up_est = IMAGE_UP_CAM if not facing else facing[0][0] * np.sign(
                np.dot(facing[0][0], prior))
            return ground_from(up_est, floor_height_m, forward=forward, up_source="estimated")
        raise NoFloorError(
            f"no floor found: no large plane within {max_tilt_deg:.0f} deg of the camera's "
            "image-up with the sensor above it; pass --up x,y,z and --floor-height H "
            "(or up= and floor_height= in the API)")
    normal, offset, n_floor = _refine_floor(points, best[0], best[1])
    if floor_height_m is not None:
        offset = float(floor_height_m)
    else:
        lower = _floor_below(points, normal, offset, max_sensor_height_m)
        if lower is not None:
            normal, offset, n_floor = lower
    return ground_from(normal, offset, forward=forward, up_source="estimated",
                       floor_source="given" if floor_height_m is not None else "estimated",
                       n_floor_points=int(round(n_floor * scale)))


def _floor_below(points, normal, offset, max_sensor_height_m, gap_m=0.10, max_deg=10.0):
    """A floor below a plane that was taken for it: (normal, offset, n_points) or None.

    The floor is the lowest surface in view; a plane with a dense layer of points well
    below it (the furniture's fronts and legs, the floor itself, where it was too small
    a part of the view for a RANSAC plane of its own) is a furniture top. The layer is
    found along the plane's normal and levelled to the points there.
    """
    h = points @ normal - offset
    below = h < -gap_m
    if below.sum() < max(200, 0.005 * len(points)):
        return None
    found = _floor_along(np.compress(below, points, axis=0), normal, min_points=200,
                         min_fraction=0.05)
    if found is None:
        return None
    height, count = found
    if -height > max_sensor_height_m:
        return None
    refined = _refine_given_up(points, normal, height, max_deg, 0)
    if refined is not None:
        n, off, count, _ = refined
        return n, off, count
    return normal, float(height), count


def estimate_ground(points, *, up=None, floor_height_m=None, frame="camera", seed=0,
                    refine_up_deg=5.0, max_tilt_deg=60.0, min_sensor_height_m=0.2,
                    max_sensor_height_m=3.5):
    """Find ``up`` (where not given) and the floor of a cloud.

    Parameters
    ----------
    points : (N, 3) float64
        Finite points in the cloud's frame, metres.
    up : (3,) array_like, optional
        Known up vector in the cloud's frame. A ``gravity`` frame implies (0, 0, 1).
    floor_height_m : float, optional
        Known floor offset along ``up``; skips the floor search.
    frame : str
        The cloud's frame; ``camera`` gives the image-up prior for estimating ``up``.
    seed : int
        Seed of the RANSAC used to estimate ``up``.
    refine_up_deg : float
        A given ``up`` is levelled to the floor plane when the two differ by at most
        this much (0 uses the given ``up`` exactly).
    max_tilt_deg : float
        Largest angle between the floor normal and the camera's image-up.

    Returns
    -------
    Ground

    Raises
    ------
    NoFloorError
        If no floor is found; the message says which option to pass.
    """
    if up is None and frame == "gravity":
        up = (0.0, 0.0, 1.0)
    # the world x axis: the camera's optical axis, or for a levelled cloud the
    # direction from its origin (the sensor) towards the data
    forward = (0.0, 0.0, 1.0) if frame == "camera" else np.median(points, axis=0)
    if up is not None:
        return _ground_along_up(points, up, floor_height_m, forward, refine_up_deg, seed)
    candidates, _ = _ransac_candidates(points, seed)
    return _ground_from_candidates(candidates, points, forward, floor_height_m, max_tilt_deg,
                                  min_sensor_height_m, max_sensor_height_m)
