"""Evaluation as in the paper's section 4: per-view (and per-object) scores, sweeps.

:func:`evaluate` runs the detector (``paper``), the HoloToolkit rule baseline (``rules``)
or both over a dataset in the ``affordance-dataset/1`` layout; :func:`sweep` runs a grid
of parameter sets (:func:`resolve_grid`: the paper's two rounds or a grid file),
segmenting each frame once. Scores and their conventions are in :mod:`._metrics`.
"""

from ._grids import (
                     GRID_NAMES,
                     ROUND1_ANGLES_DEG,
                     ROUND1_SIZE_RANGES,
                     ROUND2_BASE,
                     ParamSet,
                     grid_from_data,
                     load_grid,
                     paper_grid,
                     paper_round1,
                     paper_round2,
                     resolve_grid,
)
from ._metrics import (
                     AFFORDANCES,
                     MAJORITY,
                     MIN_OBJECT_POINTS,
                     WITH_BACKREST,
                     WITHOUT_BACKREST,
                     ObjectCounts,
                     ViewCounts,
                     compare_detections,
                     count_views,
                     match_objects,
                     offered,
                     view_label,
)
from ._run import (
                     METHODS,
                     Evaluation,
                     FrameOutcome,
                     ProgressLine,
                     Run,
                     evaluate,
                     paper_runs,
                     process_frame,
                     run_frames,
                     score_object_level,
                     score_view_level,
)
from ._sweep import CSV_COLUMNS, SetScores, SweepResult, best_sets, sweep

__all__ = [
    "AFFORDANCES", "WITHOUT_BACKREST", "WITH_BACKREST", "MIN_OBJECT_POINTS", "MAJORITY",
    "ViewCounts", "ObjectCounts", "view_label", "offered", "count_views", "match_objects",
    "compare_detections",
    "METHODS", "Run", "FrameOutcome", "Evaluation", "ProgressLine", "evaluate", "run_frames",
    "process_frame", "paper_runs", "score_view_level", "score_object_level",
    "GRID_NAMES", "ParamSet", "ROUND1_ANGLES_DEG", "ROUND1_SIZE_RANGES", "ROUND2_BASE",
    "paper_round1", "paper_round2", "paper_grid", "load_grid", "grid_from_data",
    "resolve_grid",
    "SetScores", "SweepResult", "sweep", "best_sets", "CSV_COLUMNS",
]
