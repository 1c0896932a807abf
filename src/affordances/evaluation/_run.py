"""Running detector configurations over a dataset, one frame at a time.

Segmentation does not depend on the detector or its parameters, so each frame is loaded
and segmented once (:func:`~affordances.detect.build_environment`) and every
configuration (:class:`Run`: a detector of :data:`affordances.detect.METHODS` and its
parameters) is checked on that one environment. Only the per-run outcome of a frame
(which affordances it predicted, their scores, its object counts) is kept; the
environment is dropped before the next frame, so memory does not grow with the dataset.

A frame that fails to load, to segment (e.g. :class:`~affordances.errors.NoFloorError`)
or to detect is reported with its one-line error and scored as predicting nothing: a
positive view becomes a false negative, a negative one a true negative, and at object
level (where its objects can still be read) every offering object in view a false
negative. A frame that fails to load has no cloud to select objects from, so it is left
out of the object-level scores. A batch never stops at a failed frame: an unexpected
error in one frame (stage ``internal``) or a worker process that dies (stage ``worker``)
is reported the same way and the other frames go on.

Where frames run (:func:`run_frames`): in this process, in a local process pool
(``jobs``), or on a dask.distributed cluster (``scheduler``, see :mod:`._backends`); the
outcomes are the same. A :class:`~affordances.evaluation.FrameCache` keeps each frame's
outcome on disk as it completes, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from .. import io
from ..errors import AffordancesError, InputError
from ._metrics import (
    AFFORDANCES,
    MIN_OBJECT_POINTS,
    WITH_BACKREST,
    ObjectCounts,
    match_objects,
    view_label,
)

__all__ = ["Run", "FrameOutcome", "run_frames", "process_frame", "paper_runs", "param_runs",
           "PARAM_METHODS"]

PARAM_METHODS = ("planes", "fit")
"""Detectors that take :class:`~affordances.models.AffordanceParams` and a body."""

NOTHING = {a: False for a in AFFORDANCES}
NO_SCORE = {a: None for a in AFFORDANCES}


@dataclass(frozen=True)
class Run:
    """One detector configuration.

    Attributes
    ----------
    method : str
        A detector name (``planes``, ``fit``, ``rules``; ``paper`` is taken as
        ``planes``).
    params : AffordanceParams or None
        For ``planes`` and ``fit`` (None for ``rules``, which has none).
    number : int
        Set number in a sweep (1-based), 0 outside one.
    label, group : str
        E.g. ``"r1-24"`` and ``"round1"`` for the paper's grids.
    """

    method: str
    params: object = None
    number: int = 0
    label: str = ""
    group: str = ""

    def __post_init__(self):
        from ..detect import resolve_methods

        names = resolve_methods(self.method)
        if len(names) != 1:
            raise InputError(f"a run has one method, got {self.method!r}")
        object.__setattr__(self, "method", names[0])
        if self.method in PARAM_METHODS and self.params is None:
            raise InputError(f"a {self.method} run needs its AffordanceParams")
        if self.method not in PARAM_METHODS:
            object.__setattr__(self, "params", None)

    def to_dict(self):
        return {"method": self.method,
                "params": None if self.params is None else self.params.to_dict(),
                "number": self.number, "label": self.label, "group": self.group}


def param_runs(method, param_sets, *, group="", labels=None):
    """Runs of one parametrised detector for a list of AffordanceParams, numbered from 1."""
    return tuple(Run(method, p, i + 1, labels[i] if labels else str(i + 1), group)
                 for i, p in enumerate(param_sets))


def paper_runs(param_sets, *, group="", labels=None):
    """Runs of the plane method (Algorithm 1) for a list of AffordanceParams."""
    return param_runs("planes", param_sets, group=group, labels=labels)


@dataclass(frozen=True)
class FrameOutcome:
    """What one frame gave for every run.

    Attributes
    ----------
    id : str
    labels : dict
        ``{affordance: True | False | None}`` (None: not labelled).
    predicted : tuple of dict
        Per run, ``{affordance: bool}``.
    scores : tuple of dict
        Per run, ``{affordance: float | None}``: the highest score of the frame's
        detections of that affordance (every detection counts for sitting without
        backrest), None where there is none.
    objects : tuple of dict or None
        Per run, ``{affordance: ObjectCounts}``; None when the frame has no object
        annotations or they could not be evaluated.
    n_objects_in_view : int
    error : str or None
        ``"ErrorClass: message"`` on one line, where the frame failed.
    stage : str or None
        Where it failed: ``load``, ``objects``, ``segment``, ``detect``, ``internal``
        (an unexpected error) or ``worker`` (the process running it died).
    timings_s : dict
        ``load``, ``segment``, ``detect`` (all runs together) seconds.
    ambiguous : bool
        The frame is marked ``ambiguous``: reported, not scored.
    seat_hidden : bool
        The frame says ``seat_visible: false`` or ``seat_in_depth: false``: scored apart.
    """

    id: str
    labels: dict
    predicted: tuple
    scores: tuple = ()
    objects: tuple | None = None
    n_objects_in_view: int = 0
    error: str | None = None
    stage: str | None = None
    timings_s: dict = field(default_factory=dict)
    ambiguous: bool = False
    seat_hidden: bool = False

    @property
    def failed(self):
        """True where the frame could not be evaluated (objects failing alone is not)."""
        return self.error is not None and self.stage != "objects"

    @property
    def group(self):
        """``"ambiguous"``, ``"seat_hidden"`` or ``"scored"`` (the main scores)."""
        return "ambiguous" if self.ambiguous else "seat_hidden" if self.seat_hidden else "scored"

    def to_dict(self):
        """A JSON-able form that :meth:`from_dict` turns back into an equal outcome."""
        return {"id": self.id, "labels": dict(self.labels),
                "predicted": [dict(p) for p in self.predicted],
                "scores": [dict(s) for s in self.scores],
                "objects": None if self.objects is None else [
                    {a: [c.tp, c.fp, c.fn, c.duplicates, c.ambiguous] for a, c in o.items()}
                    for o in self.objects],
                "n_objects_in_view": self.n_objects_in_view, "error": self.error,
                "stage": self.stage, "timings_s": dict(self.timings_s),
                "ambiguous": self.ambiguous, "seat_hidden": self.seat_hidden}

    @classmethod
    def from_dict(cls, d):
        objects = d["objects"]
        if objects is not None:
            objects = tuple({a: ObjectCounts(*v) for a, v in o.items()} for o in objects)
        return cls(d["id"], dict(d["labels"]), tuple(dict(p) for p in d["predicted"]),
                   tuple(dict(s) for s in d["scores"]), objects, int(d["n_objects_in_view"]),
                   d["error"], d["stage"], dict(d["timings_s"]), bool(d["ambiguous"]),
                   bool(d["seat_hidden"]))


def one_line(exc):
    """``"ErrorClass: message"`` on one line."""
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _object_truth(frame, min_points):
    """(masks, affordance lists, ambiguous flags) of the frame's objects in view."""
    masks, affs, unsure = [], [], []
    for obj in frame.objects:
        mask = io.object_point_mask(frame, obj)
        if int(mask.sum()) >= min_points:
            masks.append(mask)
            affs.append(obj.affordances)
            unsure.append(bool(getattr(obj, "ambiguous", False)))
    return masks, affs, unsure


def _scores(result):
    """``{affordance: best score or None}`` of one detection result."""
    from ..detect import detection_score

    best = dict(NO_SCORE)
    for d in result.detections:
        s = detection_score(d)
        for a in AFFORDANCES:
            if a == WITH_BACKREST and d.affordance != WITH_BACKREST:
                continue
            if best[a] is None or s > best[a]:
                best[a] = s
    return best


def _seat_rows(env, detection):
    """The cloud rows of a detection's seat: its own (the fit joins planes), else its plane's."""
    rows = getattr(detection.seat, "rows", None)
    return rows if rows is not None else env.planes[detection.seat.plane_id].index


def failed_outcome(spec, runs, error, stage):
    """The outcome of a frame that could not be run at all (nothing predicted)."""
    return FrameOutcome(spec.id, {a: view_label(spec.labels, a) for a in AFFORDANCES},
                        tuple(dict(NOTHING) for _ in runs), tuple(dict(NO_SCORE) for _ in runs),
                        None, 0, error, stage, {}, bool(getattr(spec, "ambiguous", False)),
                        bool(getattr(spec, "seat_hidden", False)))


def process_frame(dataset, spec, runs, body, *, ignore_up=False, seed=0, units="m",
                  min_object_points=MIN_OBJECT_POINTS, segmentation="auto"):
    """Load, segment and detect one frame for every run.

    Parameters
    ----------
    dataset : affordances.io.Dataset
    spec : affordances.io.FrameSpec
    runs : sequence of Run
    body : affordances.agent.Body
        Shared by all runs (the sitting kinematics are cached per body and angles).
    ignore_up : bool
        Estimate up from the data even where the frame gives it.
    seed : int
    units : {"m", "cm", "mm"}
        Unit of the frames' cloud files (see :func:`affordances.io.load_frame`).
    min_object_points : int
        Objects that select fewer valid points are not in view.
    segmentation : str
        The plane segmentation (see :func:`~affordances.detect.build_environment`).

    Returns
    -------
    FrameOutcome
        Errors of this package (bad input, no floor) are in it, never raised.
    """
    from ..detect import build_environment, detector

    flags = {"ambiguous": bool(getattr(spec, "ambiguous", False)),
             "seat_hidden": bool(getattr(spec, "seat_hidden", False))}
    labels = {a: view_label(spec.labels, a) for a in AFFORDANCES}
    nothing = tuple(dict(NOTHING) for _ in runs)
    no_scores = tuple(dict(NO_SCORE) for _ in runs)
    timings = {}
    t0 = time.perf_counter()
    try:
        frame = io.load_frame(dataset, spec, units=units)
    except AffordancesError as exc:
        return FrameOutcome(spec.id, labels, nothing, no_scores, None, 0, one_line(exc), "load",
                            {"load": time.perf_counter() - t0}, **flags)
    t1 = time.perf_counter()
    timings["load"] = t1 - t0
    masks = affs = unsure = None
    object_error = None
    if frame.objects:
        try:
            masks, affs, unsure = _object_truth(frame, min_object_points)
        except AffordancesError as exc:
            object_error = one_line(exc)

    def miss_all():
        if masks is None:
            return None
        return tuple(match_objects([], masks, affs, unsure) for _ in runs)

    def failed(exc, stage, t_start):
        timings[stage] = time.perf_counter() - t_start
        return FrameOutcome(spec.id, labels, nothing, no_scores, miss_all(),
                            len(masks) if masks else 0, one_line(exc), stage, timings, **flags)

    try:
        env = build_environment(frame.cloud, up=None if ignore_up else frame.up, seed=seed,
                                method=segmentation)
    except AffordancesError as exc:
        return failed(exc, "segment", t1)
    t2 = time.perf_counter()
    timings["segment"] = t2 - t1
    predicted, scores, objects = [], [], []
    done = {}  # identical configurations (round 2 repeats its base set) are run once
    try:
        for run in runs:
            key = (run.method, run.params)
            if key not in done:
                result = detector(run.method)(env, run.params, body, input_name=spec.id)
                hits = None
                if masks is not None:
                    dets = [(d.affordance, _seat_rows(env, d)) for d in result.detections]
                    hits = match_objects(dets, masks, affs, unsure)
                done[key] = (result.affordances, _scores(result), hits)
            aff, best, hits = done[key]
            predicted.append(dict(aff))
            scores.append(dict(best))
            if hits is not None:
                objects.append(hits)
    except AffordancesError as exc:
        return failed(exc, "detect", t2)
    timings["detect"] = time.perf_counter() - t2
    return FrameOutcome(spec.id, labels, tuple(predicted), tuple(scores),
                        tuple(objects) if masks is not None else None,
                        len(masks) if masks else 0, object_error,
                        "objects" if object_error else None, timings, **flags)


def guarded_frame(dataset, spec, runs, body, **kw):
    """:func:`process_frame`, with an unexpected error turned into a failed frame.

    A bug that shows on one frame must not cost the other frames of a batch; the error
    is reported with the frame (stage ``internal``) like any other failure.
    """
    try:
        return process_frame(dataset, spec, runs, body, **kw)
    except Exception as exc:  # noqa: BLE001 -- reported per frame, the batch goes on
        return failed_outcome(spec, runs, f"internal error: {one_line(exc)}", "internal")


def _specs(dataset, limit, ids):
    specs = dataset.frames if ids is None else tuple(dataset.spec(i) for i in ids)
    if limit is not None:
        if limit < 1:
            raise InputError(f"limit must be at least 1, got {limit}")
        specs = specs[:limit]
    return specs


def run_frames(dataset, runs, *, agent=None, ignore_up=False, limit=None, ids=None, jobs=1,
               scheduler=None, seed=0, units="m", progress=None, cache=None,
               segmentation="auto"):
    """Yield one :class:`FrameOutcome` per frame, in dataset order.

    Parameters
    ----------
    dataset : affordances.io.Dataset
    runs : sequence of Run
    agent : str, path or Body, optional
        The body model of the parametrised runs (default ``adult-50``).
    ignore_up : bool
    limit : int, optional
        Only the first ``limit`` frames.
    ids : sequence of str, optional
        Only these frames.
    jobs : int
        Local worker processes; 1 runs in this process.
    scheduler : str, optional
        A dask.distributed scheduler address, or ``"local:N"`` for a LocalCluster of N
        worker processes (needs the ``dask`` extra); overrides ``jobs``.
    seed : int
    units : {"m", "cm", "mm"}
    progress : callable, optional
        Called as ``progress(done, total, frame_id)`` after each frame (in the order the
        frames complete).
    cache : FrameCache, optional
        Frames it holds are taken from it; every frame computed is put into it as soon
        as it completes.
    segmentation : str
        The plane segmentation of every frame (see
        :data:`affordances.detect.SEGMENTATION_METHODS`; ``auto`` by default).
    """
    from ..detect import SEGMENTATION_METHODS, resolve_body
    from ._backends import execute

    runs = tuple(runs)
    if not runs:
        raise InputError("nothing to run: give at least one method or parameter set")
    if segmentation not in SEGMENTATION_METHODS:
        raise InputError(f"unknown segmentation {segmentation!r}; use one of "
                         f"{', '.join(SEGMENTATION_METHODS)}")
    specs = _specs(dataset, limit, ids)
    if jobs is None or jobs < 1:
        raise InputError(f"jobs must be at least 1, got {jobs}")
    body = resolve_body(agent)
    total = len(specs)
    ready, todo = {}, []
    for spec in specs:
        kept = cache.get(spec) if cache is not None else None
        if kept is not None:
            ready[spec.id] = kept
        else:
            todo.append(spec)
    done = 0
    order = [s.id for s in specs]
    head = 0

    def flush():
        nonlocal head
        while head < total and order[head] in ready:
            yield ready.pop(order[head])
            head += 1

    for fid in list(ready):
        done += 1
        if progress is not None:
            progress(done, total, fid)
    yield from flush()
    context = {"dataset": dataset, "runs": runs, "body": body,
               "kw": {"ignore_up": ignore_up, "seed": seed, "units": units,
                      "segmentation": segmentation}}
    for out in execute(context, todo, jobs=jobs, scheduler=scheduler):
        if cache is not None:
            cache.put(out)
        ready[out.id] = out
        done += 1
        if progress is not None:
            progress(done, total, out.id)
        yield from flush()
