"""The environment E: the input cloud levelled into the world frame, and its planes."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..cloud import PointCloud, transform_points
from ..errors import InputError
from ..geometry import (
    CellParams,
    Ground,
    SegmentationParams,
    TransformedSpace,
    cell_grid,
    estimate_ground,
    estimate_ground_cells,
    estimate_ground_organized,
    merge_planes,
    move_points,
    segment_cells,
    segment_organized,
    segment_planes,
    segment_ransac,
    space_from_cloud,
)

__all__ = ["Environment", "build_environment", "SEGMENTATION_METHODS"]

SEGMENTATION_METHODS = ("auto", "region-growing", "organized", "cells", "ransac")
"""``auto``: ``organized`` for organised clouds, ``region-growing`` otherwise;
``organized``: region growing on voxels of grid-sampled pixels (:func:`segment_organized`,
with :func:`estimate_ground_organized`); ``cells``: the cell-grid segmentation
(:func:`segment_cells`, with :func:`estimate_ground_cells`), organised clouds only;
``region-growing``: :func:`segment_planes`, any cloud; ``ransac``: the Open3D baseline
(:func:`segment_ransac`), for comparison."""


@dataclass(frozen=True, eq=False)
class Environment:
    """A segmented scene, ready for the affordance checks.

    Segmentation does not depend on the affordance parameters, so one Environment
    serves any number of parameter sets (a sweep segments each frame once).

    Attributes
    ----------
    cloud : PointCloud
        The input, as given.
    ground : Ground
        Up, floor and ``cloud2world``.
    points_world : (N, 3) float64
        ``cloud.points`` in the world frame (NaN rows kept).
    planes : tuple of Plane
        In the world frame; their ``index`` are rows of ``cloud``.
    method : str
        The segmentation that produced ``planes``.
    timings_s : dict
        Seconds per stage.
    space : Space or None
        Observed space in the cloud's frame, where the caller has it (a fused map's);
        else it is derived from the cloud when first asked (:attr:`observed_space`).
    cache : dict
        What the affordance checks measured on this scene that no parameter changes
        (a plane's points, a seat's slices, a backrest's geometry, a clearance column),
        kept for the next parameter set (see :func:`detect_in_environment`).
    """

    cloud: PointCloud
    ground: Ground
    points_world: np.ndarray
    planes: tuple
    method: str
    timings_s: dict = field(default_factory=dict)
    space: object = None
    cache: dict = field(default_factory=dict, repr=False)

    @property
    def sensor_world(self):
        """(3,) the sensor (the cloud's origin) in the world frame."""
        return self.ground.cloud2world[:3, 3].copy()

    @cached_property
    def observed_space(self):
        """(space, kind): the observed space queried in the world frame, and how it was
        obtained (``given``, ``depth``, ``virtual-depth`` or ``occupancy``; see
        :func:`affordances.geometry.space_from_cloud`)."""
        if self.space is not None:
            space, kind = self.space, "given"
        else:
            t0 = time.perf_counter()
            space, kind = space_from_cloud(self.cloud)
            self.timings_s["space"] = time.perf_counter() - t0
        return TransformedSpace(space, self.ground.world2cloud), kind


def build_environment(cloud, *, up=None, floor_height=None, segmentation=None,
                      method="auto", seed=0, merge=None, space=None, cells=None):
    """Level a cloud and segment its planes.

    Parameters
    ----------
    cloud : PointCloud
    up : (3,) array_like, optional
        Up in the cloud's frame, if known.
    floor_height : float, optional
        The floor's offset along up (in the cloud's frame), if known.
    segmentation : SegmentationParams, optional
    method : {"auto", "region-growing", "organized", "ransac"}
        Plane segmentation (see ``SEGMENTATION_METHODS``); ``auto`` takes the fast
        path for organised clouds and region growing otherwise.
    seed : int
        Seed of the random steps (RANSAC of the up estimate and of ``ransac``).
    merge : MergeParams, optional
        How fragments of one surface are joined after segmentation (not for
        ``ransac``, the Open3D baseline, which is kept as Open3D gives it).
    space : Space, optional
        Observed space in the cloud's frame (free, occupied, unknown) for the body fit,
        where the caller has a better one than the cloud gives (a fused map).
    cells : CellParams, optional
        The cell grid of ``method="cells"``.

    Returns
    -------
    Environment

    Raises
    ------
    InputError
        An unknown method, or ``organized`` or ``cells`` for a cloud without a pixel grid.
    """
    if method not in SEGMENTATION_METHODS:
        raise InputError(f"unknown segmentation method {method!r}; "
                         f"choose one of {', '.join(SEGMENTATION_METHODS)}")
    if not isinstance(cloud, PointCloud):
        raise InputError(f"expected a PointCloud, got {type(cloud).__name__}")
    if method == "auto":
        method = "organized" if cloud.is_organized else "region-growing"
    if method in ("organized", "cells") and not cloud.is_organized:
        raise InputError(f"segmentation method {method!r} needs an organised cloud (a depth "
                         "image or an organised PCD); use 'region-growing' for this one")
    params = segmentation or SegmentationParams()
    timings = {}
    t0 = time.perf_counter()
    if method == "organized":
        return _build_organized(cloud, up, floor_height, params, seed, t0, merge, space)
    if method == "cells":
        return _build_cells(cloud, up, floor_height, params, seed, t0, merge, cells, space)
    cloud.require_points()
    valid_pts = cloud.valid_points
    ground = estimate_ground(valid_pts, up=up, floor_height_m=floor_height, frame=cloud.frame,
                             seed=seed)
    t1 = time.perf_counter()
    timings["ground"] = t1 - t0
    c2w = ground.cloud2world
    points_world = transform_points(cloud.points, c2w)
    valid_world = points_world[cloud.valid] if cloud.is_organized else points_world
    up_world = np.array([0.0, 0.0, 1.0])
    if method == "ransac":
        steps = {}
        planes = segment_ransac(valid_world, up=up_world, viewpoint=c2w[:3, 3],
                                index=cloud.valid_index, seed=seed, timings=steps)
        timings.update({f"segmentation_{k}": v for k, v in steps.items()})
    else:
        planes = segment_planes(valid_world, params=params, up=up_world, viewpoint=c2w[:3, 3],
                                index=cloud.valid_index)
        planes = merge_planes(planes, points_world, viewpoint=c2w[:3, 3], params=merge)
    timings["segmentation"] = time.perf_counter() - t1
    points_world.setflags(write=False)
    return Environment(cloud, ground, points_world, tuple(planes), method, timings, space)


def _build_organized(cloud, up, floor_height, params, seed, t0, merge, space):
    """The fast path: ground from the grid, points levelled, planes from the grid."""
    pts = cloud.points
    # the cloud's own validity test walks every coordinate; the grid needs only one
    if not np.isfinite(pts[:, 2]).any():
        cloud.require_points()
    ground = estimate_ground_organized(pts, cloud.grid_shape, up=up, floor_height_m=floor_height,
                                       frame=cloud.frame, seed=seed)
    t1 = time.perf_counter()
    c2w = ground.cloud2world
    points_world = transform_points(pts, c2w)
    steps = {}
    planes = segment_organized(points_world, cloud.grid_shape, params=params,
                               up=np.array([0.0, 0.0, 1.0]), viewpoint=c2w[:3, 3],
                               timings=steps)
    t2 = time.perf_counter()
    planes = merge_planes(planes, points_world, viewpoint=c2w[:3, 3], params=merge)
    steps["merge"] = time.perf_counter() - t2
    points_world.setflags(write=False)
    timings = {"ground": t1 - t0, "segmentation": time.perf_counter() - t1, **{
        f"segmentation_{k}": v for k, v in steps.items()}}
    return Environment(cloud, ground, points_world, tuple(planes), "organized", timings, space)


def _build_cells(cloud, up, floor_height, params, seed, t0, merge, cell_params, space):
    """The cell grid: cells in the cloud's frame, ground from them, planes from them."""
    cp = cell_params or CellParams()
    pts = cloud.points
    if not np.isfinite(pts[:, 2]).any():
        cloud.require_points()
    cells_cloud = cell_grid(pts, cloud.grid_shape, cell_px=cp.cell_px, jump_m=cp.jump_m,
                            jump_rel=cp.jump_rel, check=False)
    t1 = time.perf_counter()
    ground = estimate_ground_cells(cells_cloud, pts, cloud.grid_shape, up=up,
                                   floor_height_m=floor_height, frame=cloud.frame, seed=seed)
    t2 = time.perf_counter()
    c2w = ground.cloud2world
    points_world = move_points(pts, c2w)
    steps = {}
    planes = segment_cells(points_world, cloud.grid_shape, params=params, cell_params=cp,
                           up=np.array([0.0, 0.0, 1.0]), viewpoint=c2w[:3, 3],
                           cells=cells_cloud.moved(c2w), timings=steps)
    steps["normals"] += t1 - t0  # the cells' moments and fits
    t3 = time.perf_counter()
    planes = merge_planes(planes, points_world, viewpoint=c2w[:3, 3], params=merge)
    steps["merge"] = time.perf_counter() - t3
    points_world.setflags(write=False)
    timings = {"ground": t2 - t1, "segmentation": time.perf_counter() - t2 + (t1 - t0), **{
        f"segmentation_{k}": v for k, v in steps.items()}}
    return Environment(cloud, ground, points_world, tuple(planes), "cells", timings, space)
