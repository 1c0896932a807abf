"""Geometry: gravity and floor, plane segmentation, PCA boxes."""

from ._normals import covariance_normals, knn_normals, orient_normals
from ._pca import PcaBox, pca_box
from ._planes import Plane, SegmentationParams, make_plane, segment_planes, voxel_downsample

__all__ = [
    "PcaBox", "pca_box",
    "Plane", "SegmentationParams", "make_plane", "segment_planes", "voxel_downsample",
    "covariance_normals", "knn_normals", "orient_normals",
]

from ._gravity import IMAGE_UP_CAM, Ground, estimate_ground, ground_from, normalize_up, ransac_plane

__all__ += ["Ground", "estimate_ground", "ground_from", "normalize_up", "IMAGE_UP_CAM",
            "ransac_plane"]

from ._organized import (  # noqa: E402 (after _gravity, which it builds on)
    GridCells,
    GridParams,
    estimate_ground_organized,
    grid_normals,
    segment_organized,
)
from ._ransac import RansacParams, connected_pieces, segment_ransac  # noqa: E402

__all__ += ["GridParams", "GridCells", "grid_normals", "segment_organized",
            "estimate_ground_organized", "RansacParams", "segment_ransac", "connected_pieces"]

from ._merge import MergeParams, merge_planes  # noqa: E402

__all__ += ["MergeParams", "merge_planes"]

from ._distance import DistanceField, distance_field  # noqa: E402
from ._index import PointIndex  # noqa: E402
from ._space import (  # noqa: E402
    FREE,
    OCCUPIED,
    UNKNOWN,
    DepthSpace,
    OccupancySpace,
    Space,
    TransformedSpace,
    depth_space,
    space_from_cloud,
    surface_margin_m,
    virtual_depth_space,
)

__all__ += ["DistanceField", "distance_field", "PointIndex", "FREE", "OCCUPIED", "UNKNOWN", "Space",
            "DepthSpace", "OccupancySpace", "TransformedSpace", "depth_space",
            "virtual_depth_space", "space_from_cloud", "surface_margin_m"]


from ._cells import (  # noqa: E402
    CellGrid,
    CellParams,
    cell_grid,
    estimate_ground_cells,
    move_points,
    segment_cells,
)

__all__ += ["CellParams", "CellGrid", "cell_grid", "segment_cells", "estimate_ground_cells",
            "move_points"]
