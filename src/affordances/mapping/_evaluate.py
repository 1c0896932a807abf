"""Scoring a dataset of posed sequences by their maps (``affordances evaluate --fuse``).

Each sequence is mapped (:func:`~affordances.mapping.build_map`); then

* *view level*: each frame predicts what the map's detections in its view afford, visible
  or occluded (:meth:`AffordanceMap.frame_affordances`), scored against its labels exactly as
  ``evaluate`` scores single views (same counts, same JSON keys); frames with
  ``seat_visible: false`` are also scored apart;
* *object level*: each annotated world-frame object (``sequences.<name>.objects``) against
  the map's detections: a detection is on the object whose box holds most of its seat points
  (:func:`~affordances.evaluation.match_objects`, the single-view rule with boxes for masks);
* *single view*, on the same frames, for comparison: the map's detector (``MapParams.detector``,
  the plane method or the body fit) on each frame alone
  (:func:`~affordances.evaluation.process_frame`).

A frame that could not be integrated predicts nothing (a positive view is a false negative).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from ..errors import DatasetError

__all__ = ["FusedEvaluation", "evaluate_fused"]


def _restrict(ev, keep):
    from ..evaluation import Evaluation

    return Evaluation(ev.dataset, ev.runs, tuple(o for o in ev.outcomes if o.id in keep),
                      ev.agent, ev.ignore_up, ev.seconds, ev.resumed, ev.segmentation)


@dataclass(frozen=True, eq=False)
class FusedEvaluation:
    """Fused (map) and single-view scores of one dataset.

    Attributes
    ----------
    fused : affordances.evaluation.Evaluation
        View level of the maps (one run: the map's detector, ``planes`` or ``fit``).
    single : affordances.evaluation.Evaluation or None
        The same detector on each of the same frames alone.
    object_level : dict or None
        ``{affordance: ObjectCounts}`` over the world-frame objects of every sequence.
    hidden : tuple of str
        Ids of the frames with ``seat_visible: false``.
    maps : tuple of dict
        Per sequence: name, frames, detections, ids, the timings.
    """

    fused: object
    single: object
    object_level: dict | None
    hidden: tuple
    maps: tuple
    seconds: float = 0.0

    def _subset(self, ev, keep):
        sub = _restrict(ev, set(keep))
        return {"frames": len(sub.outcomes), "view_level": {
            a: c.to_dict() for a, c in sub.view_level(0).items()}}

    def to_dict(self):
        """``evaluate --json``'s keys for the fused run, plus the fused extras."""
        doc = self.fused.to_dict()
        doc["object_level"] = None if self.object_level is None else {
            a: c.to_dict() for a, c in self.object_level.items()}
        doc["fused"] = True
        ids = [o.id for o in self.fused.outcomes]
        shown = [i for i in ids if i not in set(self.hidden)]
        doc["seat_visible_false"] = self._subset(self.fused, self.hidden)
        doc["seat_visible_true"] = self._subset(self.fused, shown)
        if self.single is not None:
            single = self.single.to_dict()
            doc["single_view"] = {
                k: single[k] for k in ("view_level", "object_level", "per_frame", "failed")}
            doc["single_view"]["seat_visible_false"] = self._subset(self.single, self.hidden)
            doc["single_view"]["seat_visible_true"] = self._subset(self.single, shown)
        doc["maps"] = list(self.maps)
        doc["seconds"]["total"] = round(self.seconds, 3)
        return doc


def _world_object_counts(amap, objects):
    """``{affordance: ObjectCounts}`` of one map against its sequence's world boxes."""
    from ..evaluation import match_objects

    dets = [d for d in amap.detections if len(d.seat_points)]
    if not dets:
        points = np.zeros((0, 3))
    else:
        points = np.vstack([d.seat_points for d in dets])
    rows, start = [], 0
    for d in dets:
        rows.append((d.affordance, np.arange(start, start + len(d.seat_points))))
        start += len(d.seat_points)
    masks = [o.box.contains(points) for o in objects]
    return match_objects(rows, masks, [o.affordances for o in objects])


def evaluate_fused(dataset, params=None, *, agent=None, fusion=None, map_params=None,
                   every=1, refine_poses=False, single_view=True, ids=None, limit=None,
                   progress=None, seed=0):
    """Map every sequence of a dataset and score the maps per view and per world object.

    Parameters
    ----------
    dataset : str or path
        A dataset folder with posed sequences (FORMAT.md, "Posed sequences").
    params : AffordanceParams, optional
    agent : str, path or Body, optional
    fusion : FusionParams, optional
    map_params : MapParams, optional
    every : int
        Map with every ``every``-th frame; every frame is scored (a frame left out is scored
        by the map's detections in its view all the same, from its pose).
    refine_poses : bool
    single_view : bool
        Also score the single-view detector on the same frames.
    ids : sequence of str, optional
        Only these frames (and the sequences they belong to).
    limit : int, optional
        Only the first ``limit`` frames of the dataset (whole sequences are mapped from the
        frames kept).
    progress : callable, optional
        ``progress(done, total, frame_id)``.
    seed : int

    Returns
    -------
    FusedEvaluation
    """
    from ..detect import resolve_body
    from ..evaluation import AFFORDANCES, Evaluation, FrameOutcome, Run, process_frame, view_label
    from ..evaluation._metrics import ObjectCounts
    from ..io import read_sequences
    from ..models import AffordanceParams
    from ._build import build_map
    from ._visibility import frame_visibility

    t0 = time.perf_counter()
    params = params or AffordanceParams()
    body = resolve_body(agent)
    seqs = read_sequences(dataset)
    if seqs[0].layout != "dataset":
        raise DatasetError(f"{dataset} is a {seqs[0].layout} sequence without labels; "
                           "evaluate --fuse needs a dataset folder with view labels")
    wanted = None if ids is None else set(ids)
    if limit is not None:
        order = [s.id for s in seqs[0].dataset.frames]
        keep = set(order[: int(limit)])
        wanted = keep if wanted is None else wanted & keep
    total = sum(len(s.frames) + len(s.skipped) for s in seqs)
    done = 0
    outcomes, singles, hidden, maps = [], [], [], []
    objects = {a: ObjectCounts() for a in AFFORDANCES}
    any_objects = False
    # the single views are scored with the detector the map uses (planes or the body fit)
    detector = (map_params.detector if map_params is not None else "paper")
    run = Run(detector, params)
    ds = seqs[0].dataset
    for seq in seqs:
        specs = [s for s in seq.frames if wanted is None or s.id in wanted]
        if not specs and not (wanted is None and seq.skipped):
            continue
        amap, error = None, None
        if specs:
            from dataclasses import replace

            try:
                amap = build_map(replace(seq, frames=tuple(specs[:: int(every)])), params=params,
                                 agent=body, fusion=fusion, map_params=map_params,
                                 refine_poses=refine_poses)
            except DatasetError as exc:
                error = " ".join(str(exc).split())
        integrated = {r.id for r in amap.records} if amap is not None else set()
        for spec in specs:
            labels = {a: view_label(spec.labels, a) for a in AFFORDANCES}
            if spec.seat_visible is False:
                hidden.append(spec.id)
            err = error
            if amap is not None and spec.id in integrated:
                states = amap.in_view(spec.id)
            elif amap is not None:
                states = _states_from_pose(amap, seq, spec, frame_visibility)
                if states is None:
                    err = next((r for i, r in amap.skipped if i == spec.id), "not integrated")
                    states = {}
            else:
                states = {}
            dets = [d for d in (amap.detections if amap is not None else ()) if d.id in states]
            predicted = {"sitting_without_backrest": bool(dets),
                         "sitting_with_backrest": any(d.affordance == "sitting_with_backrest"
                                                      for d in dets)}
            outcomes.append(FrameOutcome(
                spec.id, labels, (predicted,), objects=None, n_objects_in_view=0,
                error=None if err is None else f"MapError: {err}",
                stage=None if err is None else "load"))
            if single_view:
                # scored on the same frames as the map; the hidden-seat split is made here
                single = process_frame(ds, spec.frame_spec, (run,), body, seed=seed)
                singles.append(dataclasses.replace(single, seat_hidden=False))
            done += 1
            if progress is not None:
                progress(done, total, spec.id)
        if amap is not None:
            if seq.objects:
                any_objects = True
                counts = _world_object_counts(amap, seq.objects)
                objects = {a: objects[a] + counts[a] for a in AFFORDANCES}
            passes = [p.seconds for p in amap.passes if p.error is None]
            maps.append({
                "sequence": seq.name, "frames": len(amap.records),
                "detections": [{"id": d.id, "affordance": d.affordance,
                                "center": [round(float(x), 3) for x in d.seat_center],
                                "frames_seen": len(amap.frames_seeing(d.id))}
                               for d in amap.detections],
                "integrate_ms_median": round(float(np.median(amap.integrate_seconds)) * 1000, 1),
                "detect_ms_median": round(float(np.median(passes)) * 1000, 1) if passes else None,
                "up_source": amap.up_source,
            })
        elif error is not None:
            maps.append({"sequence": seq.name, "error": error})
    seconds = time.perf_counter() - t0
    fused = Evaluation(ds.name, (run,), tuple(outcomes), body.name, False, seconds)
    single = Evaluation(ds.name, (run,), tuple(singles), body.name, False, seconds) \
        if single_view else None
    return FusedEvaluation(fused, single, objects if any_objects else None, tuple(hidden),
                           tuple(maps), seconds)


def _states_from_pose(amap, seq, spec, frame_visibility):
    """Visibility of a frame the map did not integrate (``every`` > 1), from its own depth."""
    from ..errors import AffordancesError
    from ..io import load_posed_frame
    from ._fusion import record_frame

    try:
        frame = load_posed_frame(seq, spec)
    except AffordancesError:
        return None
    rec = record_frame(spec.id, frame.depth_m, frame.intrinsics, frame.cam2world,
                       amap.fusion.depth_stride)
    return frame_visibility(rec, amap.detections, amap.visibility_params).states
