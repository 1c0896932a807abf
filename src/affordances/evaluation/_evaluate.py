"""``evaluate``: detectors over a labelled dataset, scored per view and per object.

Which frames count (FORMAT.md):

* the main scores (``view_level``, ``object_level``, ``pr_curve``) are over the frames
  that are neither ``ambiguous`` nor seat-hidden;
* frames with ``seat_visible: false`` or ``seat_in_depth: false`` (their labelled seats'
  tops are out of view, or have no depth) are scored apart, under ``seat_hidden``: a
  single view cannot be expected to find those seats;
* ``ambiguous`` frames are reported (listed, and in ``per_frame``) but not scored;
  objects marked ``ambiguous`` are neither hits nor misses (see
  :func:`~affordances.evaluation.match_objects`).

A frame that failed is scored as predicting nothing in whichever group it belongs to.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

from .. import io
from ..errors import InputError
from ._metrics import AFFORDANCES, MIN_OBJECT_POINTS, ObjectCounts, count_views, pr_curve
from ._run import PARAM_METHODS, Run, run_frames

__all__ = ["Evaluation", "evaluate", "score_view_level", "score_object_level", "runs_for"]

GROUPS = ("scored", "seat_hidden", "ambiguous")


def score_view_level(outcomes, run_index=0):
    """``{affordance: ViewCounts}`` of one run over frame outcomes."""
    return {a: count_views([o.labels[a] for o in outcomes],
                           [bool(o.predicted[run_index][a]) for o in outcomes])
            for a in AFFORDANCES}


def score_object_level(outcomes, run_index=0):
    """``{affordance: ObjectCounts}`` of one run, or None when no frame has objects."""
    scored = [o for o in outcomes if o.objects is not None]
    if not scored:
        return None
    out = {a: ObjectCounts() for a in AFFORDANCES}
    for o in scored:
        for a in AFFORDANCES:
            out[a] = out[a] + o.objects[run_index][a]
    return out


def _scores_dict(counts):
    return None if counts is None else {a: c.to_dict() for a, c in counts.items()}


@dataclass(frozen=True, eq=False)
class Evaluation:
    """The outcome of :func:`evaluate`: frame outcomes and their scores per run.

    ``default`` is the index of the run whose scores are the top level of
    :meth:`to_dict` (the default detector where it ran, else the first run).
    """

    dataset: str
    runs: tuple
    outcomes: tuple
    agent: str = ""
    ignore_up: bool = False
    seconds: float = 0.0
    resumed: int = 0
    segmentation: str = "auto"

    @property
    def default(self):
        from ..detect import DEFAULT_METHOD

        return next((i for i, r in enumerate(self.runs) if r.method == DEFAULT_METHOD), 0)

    @property
    def failed(self):
        """``[(id, error)]`` of the frames that could not be evaluated."""
        return [(o.id, o.error) for o in self.outcomes if o.failed]

    def group(self, name="scored"):
        """The outcomes of one group: ``scored``, ``seat_hidden`` or ``ambiguous``."""
        if name not in GROUPS:
            raise InputError(f"unknown frame group {name!r}; choose one of {', '.join(GROUPS)}")
        return [o for o in self.outcomes if o.group == name]

    def view_level(self, run_index=0, group="scored"):
        return score_view_level(self.group(group), run_index)

    def object_level(self, run_index=0, group="scored"):
        return score_object_level(self.group(group), run_index)

    def pr_curve(self, run_index=0):
        """``{affordance: points}`` over the detection score (see :func:`pr_curve`)."""
        frames = self.group("scored")
        return {a: pr_curve([o.labels[a] for o in frames],
                            [o.scores[run_index][a] if o.scores else None for o in frames])
                for a in AFFORDANCES}

    def unlabelled(self):
        frames = self.group("scored")
        return {a: sum(1 for o in frames if o.labels[a] is None) for a in AFFORDANCES}

    def _block(self, i):
        run = self.runs[i]
        hidden = self.group("seat_hidden")
        return {
            "method": run.method,
            "params": run.params.paper_dict() if run.params is not None else None,
            "view_level": _scores_dict(self.view_level(i)),
            "object_level": _scores_dict(self.object_level(i)),
            "pr_curve": self.pr_curve(i),
            "seat_hidden": {"frames": len(hidden),
                            "view_level": _scores_dict(score_view_level(hidden, i)),
                            "object_level": _scores_dict(score_object_level(hidden, i))},
            "per_frame": [{"id": o.id, "labels": dict(o.labels),
                           "predicted": dict(o.predicted[i]),
                           "scores": dict(o.scores[i]) if o.scores else None,
                           "failed": o.failed, "group": o.group} for o in self.outcomes],
        }

    def to_dict(self):
        """The JSON document of ``affordances evaluate --json``.

        The top level holds the default run's block (``view_level``, ``object_level``,
        ``pr_curve``, ``per_frame``, ``seat_hidden``); ``methods`` holds every run's
        block by method name.
        """
        d = self.default
        first = self.runs[d]
        n = len(self.outcomes)
        ambiguous = self.group("ambiguous")
        doc = {
            "dataset": self.dataset,
            "frames": n,
            "scored_frames": len(self.group("scored")),
            "failed": [{"id": i, "error": e} for i, e in self.failed],
            **self._block(d),
            "options": {"paper_strict": (not first.params.multi_seat)
                        if first.params is not None else None,
                        "agent": self.agent if first.method in PARAM_METHODS else None,
                        "ignore_up": self.ignore_up, "segmentation": self.segmentation},
            "ambiguous": {"frames": len(ambiguous), "ids": [o.id for o in ambiguous]},
            "unlabelled": self.unlabelled(),
            "object_errors": [{"id": o.id, "error": o.error} for o in self.outcomes
                              if o.stage == "objects"],
            "methods": {r.method: self._block(i) for i, r in enumerate(self.runs)},
            "seconds": {"total": round(self.seconds, 3),
                        "per_frame": round(self.seconds / n, 3) if n else None},
        }
        return doc

    def write(self, out_dir, *, figures=True):
        """Write ``evaluation.json`` and ``pr_curve.png`` into ``out_dir`` (at once).

        Returns
        -------
        list of Path
        """
        out = Path(os.fspath(out_dir))
        names = ["evaluation.json"]
        with io.output_dir(out) as tmp:
            io.write_json(tmp / "evaluation.json", self.to_dict())
            if figures:
                from ._plots import plot_pr_curves

                plot_pr_curves({r.method: self.pr_curve(i) for i, r in enumerate(self.runs)},
                               tmp / "pr_curve.png", title=self.dataset)
                names.append("pr_curve.png")
        return [out / n for n in names]


def runs_for(method, params):
    """One :class:`Run` per method of ``method`` (a name, a comma list, ``both``, ``all``)."""
    from ..detect import resolve_methods
    from ..models import AffordanceParams

    params = params or AffordanceParams()
    return tuple(Run(m, params if m in PARAM_METHODS else None)
                 for m in resolve_methods(method))


def _open(dataset):
    return dataset if isinstance(dataset, io.Dataset) else io.open_dataset(dataset)


def evaluate(dataset, params=None, *, method="planes", agent=None, ignore_up=False, limit=None,
             ids=None, jobs=1, scheduler=None, seed=0, units="m", progress=None, out=None,
             resume=False, segmentation="auto"):
    """Detect in every frame of a dataset and score per view and per object.

    Parameters
    ----------
    dataset : Dataset, str or path
        A folder in the ``affordance-dataset/1`` layout, or an opened one.
    params : AffordanceParams, optional
        For the parametrised detectors (default: the paper's best set).
    method : str
        A detector (``planes``, ``fit``, ``rules``), a comma list, ``both``
        (``planes,rules``) or ``all``; ``paper`` is ``planes``.
    agent : str, path or Body, optional
    ignore_up, limit, ids, jobs, scheduler, seed, units, progress
        See :func:`run_frames`.
    out : str or path, optional
        Keep every frame's outcome under ``out/frames`` as it completes (see
        :class:`FrameCache`); nothing else is written here (:meth:`Evaluation.write`).
    resume : bool
        With ``out``: reuse the outcomes an interrupted run with the same options kept.
    segmentation : str
        The plane segmentation (:data:`affordances.detect.SEGMENTATION_METHODS`), e.g.
        ``cells`` to score the cell grid against the default.

    Returns
    -------
    Evaluation
    """
    from ..detect import resolve_body
    from ._resume import open_cache

    ds = _open(dataset)
    runs = runs_for(method, params)
    body = resolve_body(agent)
    cache = open_cache(out, ds, runs, body, ignore_up=ignore_up, seed=seed, units=units,
                       resume=resume, min_object_points=MIN_OBJECT_POINTS,
                       segmentation=segmentation)
    t0 = time.perf_counter()
    outcomes = tuple(run_frames(ds, runs, agent=body, ignore_up=ignore_up, limit=limit,
                                ids=ids, jobs=jobs, scheduler=scheduler, seed=seed, units=units,
                                progress=progress, cache=cache, segmentation=segmentation))
    return Evaluation(ds.name, runs, outcomes, body.name, ignore_up, time.perf_counter() - t0,
                      cache.resumed if cache is not None else 0, segmentation)
