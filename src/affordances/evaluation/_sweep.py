"""Parameter sweeps: every set of a grid on every frame, each frame segmented once.

Per frame, the environment is built once and each set's
:func:`~affordances.detect.detect_in_environment` runs on it; only the counts are kept
(added into per-set totals as the frames go), so memory is O(sets), not O(frames), and a
59-set sweep costs one segmentation per frame plus 59 cheap model checks.

The rules baseline has no parameters: in a sweep it is a single extra row (``method``
``rules``), the reference line in the figures and the summary.

Outputs (:meth:`SweepResult.write`): ``sweep.csv`` (one row per set), ``sweep.json``
(the same numbers, plus best sets and timings), ``summary.md`` (a table like the paper's
Table 3 per group, with the parameters of the best sets like Table 4) and, per group,
``rates_<group>.png`` (like Fig. 4) and ``prf_<group>.png`` (like Figs. 5 and 6).
"""

from __future__ import annotations

import csv
import io as _io
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

from .. import io
from ..errors import InputError
from ._metrics import (
    AFFORDANCES,
    MIN_OBJECT_POINTS,
    WITH_BACKREST,
    WITHOUT_BACKREST,
    ObjectCounts,
    ViewCounts,
)
from ._run import PARAM_METHODS, Run, run_frames

__all__ = ["SetScores", "SweepResult", "sweep", "best_sets", "mean_f", "short_list",
           "CSV_COLUMNS"]

_SHORT = {WITHOUT_BACKREST: "without", WITH_BACKREST: "with"}
_VIEW_KEYS = ("tp", "tn", "fp", "fn", "precision", "recall", "f_measure", "accuracy")
_OBJ_KEYS = ("tp", "fp", "fn", "precision", "recall", "f_measure")
CSV_COLUMNS = (["method", "set", "label", "group", "alpha", "beta", "gamma", "d_min", "d_max"]
               + [f"{a}_{k}" for a in AFFORDANCES for k in _VIEW_KEYS]
               + [f"{a}_object_{k}" for a in AFFORDANCES for k in _OBJ_KEYS])


@dataclass(eq=False)
class SetScores:
    """Running totals of one run (a parameter set, or the rules) over the frames."""

    run: Run
    view: dict = field(default_factory=lambda: {a: ViewCounts() for a in AFFORDANCES})
    objects: dict = field(default_factory=lambda: {a: ObjectCounts() for a in AFFORDANCES})
    n_object_frames: int = 0

    def add(self, outcome, i):
        """Add one frame's outcome of run ``i`` (only frames of the main scores count)."""
        if outcome.group != "scored":
            return
        for a in AFFORDANCES:
            t, p = outcome.labels[a], bool(outcome.predicted[i][a])
            if t is None:
                continue
            self.view[a] = self.view[a] + ViewCounts(int(t and p), int(not t and not p),
                                                     int(p and not t), int(t and not p))
        if outcome.objects is not None:
            self.n_object_frames += 1
            for a in AFFORDANCES:
                self.objects[a] = self.objects[a] + outcome.objects[i][a]

    @property
    def object_level(self):
        return self.objects if self.n_object_frames else None

    def f_measure(self, affordance):
        return self.view[affordance].f_measure

    def to_dict(self):
        r = self.run
        return {
            "method": r.method,
            "set": r.number if r.method in PARAM_METHODS else None,
            "label": r.label,
            "group": r.group,
            "params": r.params.paper_dict() if r.params is not None else None,
            "view_level": {a: c.to_dict() for a, c in self.view.items()},
            "object_level": (None if self.object_level is None
                             else {a: c.to_dict() for a, c in self.objects.items()}),
        }

    def csv_row(self):
        r = self.run
        row = {"method": r.method, "set": r.number if r.method in PARAM_METHODS else "",
               "label": r.label, "group": r.group}
        values = r.params.paper_dict() if r.params is not None else {}
        for k in ("alpha", "beta", "gamma", "d_min", "d_max"):
            row[k] = values.get(k, "")
        for a in AFFORDANCES:
            d = self.view[a].to_dict()
            for k in _VIEW_KEYS:
                row[f"{a}_{k}"] = d[k]
            o = self.objects[a].to_dict() if self.object_level is not None else {}
            for k in _OBJ_KEYS:
                row[f"{a}_object_{k}"] = o.get(k)
        return {k: _csv_value(v) for k, v in row.items()}


def _csv_value(v):
    if v is None:
        return ""
    if isinstance(v, float):
        return format(v, ".6g")
    return v


def _key(value):
    return -1.0 if value is None else round(value, 9)


def mean_f(row):
    """Mean F-measure of the two affordances, over those defined (None if neither is)."""
    values = [v for v in (row.f_measure(WITHOUT_BACKREST), row.f_measure(WITH_BACKREST))
              if v is not None]
    return sum(values) / len(values) if values else None


def best_sets(rows):
    """Table 3 for some sets: the best for each affordance and for their mean F-measure.

    Parameters
    ----------
    rows : sequence of SetScores
        Paper runs of one group.

    Returns
    -------
    dict
        ``{"without" | "with" | "mean": {"sets": [labels], "numbers", "f_without",
        "f_with", "f_mean", "params"}}``. Ties list every set that reaches the best value
        (in set order; the values and params are the first's). The mean is over the
        F-measures that are defined (an affordance with no positive view and no
        prediction has none). Where no set has a defined score, ``sets`` is empty.
    """
    out = {}
    for name, score in (("without", lambda r: r.f_measure(WITHOUT_BACKREST)),
                        ("with", lambda r: r.f_measure(WITH_BACKREST)),
                        ("mean", mean_f)):
        if not rows:
            continue
        top = max(_key(score(r)) for r in rows)
        winners = [r for r in rows if _key(score(r)) == top] if top >= 0 else []
        first = winners[0] if winners else None
        out[name] = {"sets": [r.run.label for r in winners],
                     "numbers": [r.run.number for r in winners],
                     "f_without": first.f_measure(WITHOUT_BACKREST) if first else None,
                     "f_with": first.f_measure(WITH_BACKREST) if first else None,
                     "f_mean": mean_f(first) if first else None,
                     "params": first.run.params.paper_dict() if first else None}
    return out


def short_list(labels, n=6):
    """``"a, b, c"``, or the first ``n`` and how many more."""
    if not labels:
        return "none (undefined)"
    if len(labels) <= n:
        return ", ".join(labels)
    return f"{', '.join(labels[:n])} and {len(labels) - n} more"


@dataclass(eq=False)
class SweepResult:
    """Per-set totals of a sweep, its failures and timings."""

    dataset: str
    grid: str
    rows: list
    rules: SetScores | None
    frames: int
    failed: list
    seconds: dict
    methods: tuple = ()
    apart: dict = field(default_factory=dict)
    resumed: int = 0

    @property
    def groups(self):
        seen = []
        for r in self.rows:
            if r.run.group not in seen:
                seen.append(r.run.group)
        return seen

    def group_rows(self, group):
        return [r for r in self.rows if r.run.group == group]

    def best(self):
        return {g: best_sets(self.group_rows(g)) for g in self.groups}

    def to_dict(self):
        return {
            "dataset": self.dataset,
            "grid": self.grid,
            "frames": self.frames,
            "failed": [{"id": i, "error": e} for i, e in self.failed],
            "method": ",".join(self.methods),
            "not_scored": {k: list(v) for k, v in self.apart.items()},
            "sets": [r.to_dict() for r in self.rows],
            "rules": self.rules.to_dict() if self.rules is not None else None,
            "best": self.best(),
            "seconds": {k: round(v, 3) for k, v in self.seconds.items()},
        }

    def csv_text(self):
        buf = _io.StringIO()
        w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in self.rows + ([self.rules] if self.rules is not None else []):
            w.writerow(r.csv_row())
        return buf.getvalue()

    def summary_markdown(self):
        """``summary.md``: Table 3 (and 4) per group, plus the rules baseline."""
        lines = [f"# Sweep on {self.dataset}", "",
                 f"Grid `{self.grid}`, {len(self.rows)} parameter sets, {self.frames} frames "
                 f"({len(self.failed)} failed, scored as predicting nothing; "
                 f"{len(self.apart.get('seat_hidden', ()))} with hidden seats and "
                 f"{len(self.apart.get('ambiguous', ()))} ambiguous, not scored).", ""]
        for group, best in self.best().items():
            lines += [f"## Best sets: {group}", "",
                      "| | param. set | sit. w/o backr. | sit. with backr. | mean |",
                      "|---|---|---|---|---|"]
            for key, name in (("without", "best w/o backr."), ("with", "best with backr."),
                              ("mean", "best mean")):
                b = best.get(key)
                if b is None:
                    continue
                lines.append(f"| {name} | {short_list(b['sets'], 10)} | {_fmt(b['f_without'])} | "
                             f"{_fmt(b['f_with'])} | {_fmt(b['f_mean'])} |")
            lines += ["", "Parameters of the best mean set (first if tied):", "",
                      "| alpha | beta | gamma | D_min | D_max |", "|---|---|---|---|---|"]
            p = best["mean"]["params"] if "mean" in best else None
            if not p:
                lines.append("| - | - | - | - | - |")
            if p:
                lines.append(f"| {p['alpha']:g} | {p['beta']:g} | {p['gamma']:g} | "
                             f"{p['d_min']:g} | {p['d_max']:g} |")
            lines.append("")
        if self.rules is not None:
            fw = self.rules.f_measure(WITHOUT_BACKREST)
            fb = self.rules.f_measure(WITH_BACKREST)
            mean = mean_f(self.rules)
            lines += ["## Rule baseline (HoloToolkit sittable rules, no parameters)", "",
                      "| | sit. w/o backr. | sit. with backr. | mean |", "|---|---|---|---|",
                      f"| rules | {_fmt(fw)} | {_fmt(fb)} | {_fmt(mean)} |", ""]
        lines += ["F-measure per view; `-` is undefined (no positive view and nothing "
                  "predicted); the mean is over the defined F-measures; tied sets are all "
                  "listed (sweep.json has every one).", ""]
        if self.failed:
            lines += ["## Failed frames", ""] + [f"- `{i}`: {e}" for i, e in self.failed] + [""]
        return "\n".join(lines)

    def write(self, out_dir, *, figures=True):
        """Write ``sweep.csv``, ``sweep.json``, ``summary.md`` and the figures.

        All files appear at once (:func:`affordances.io.output_dir`); files of other
        names already in ``out_dir`` are kept.

        Returns
        -------
        list of Path
            The files written, in ``out_dir``.
        """
        out = Path(os.fspath(out_dir))
        names = []
        with io.output_dir(out) as tmp:
            (tmp / "sweep.csv").write_text(self.csv_text(), encoding="utf-8")
            io.write_json(tmp / "sweep.json", self.to_dict())
            (tmp / "summary.md").write_text(self.summary_markdown(), encoding="utf-8")
            names += ["sweep.csv", "sweep.json", "summary.md"]
            if figures and self.rows:
                from ._plots import plot_prf, plot_rates

                for g in self.groups:
                    rows = self.group_rows(g)
                    plot_rates(rows, tmp / f"rates_{g}.png", title=g)
                    plot_prf(rows, tmp / f"prf_{g}.png", title=g, baseline=self.rules)
                    names += [f"rates_{g}.png", f"prf_{g}.png"]
        return [out / n for n in names]


def _fmt(v):
    return "-" if v is None else f"{v:.3f}"


def sweep(dataset, sets, *, method="planes", agent=None, ignore_up=False, limit=None, ids=None,
          jobs=1, scheduler=None, seed=0, units="m", progress=None, grid_name="grid", out=None,
          resume=False, segmentation="auto"):
    """Run every parameter set (and/or the rules) on every frame, segmenting each once.

    Parameters
    ----------
    dataset : Dataset, str or path
    sets : sequence of ParamSet
        From :func:`~affordances.evaluation.resolve_grid` (ignored by ``rules``).
    method : str
        Detectors, as in :func:`~affordances.evaluation.evaluate`: each parametrised one
        (``planes``, ``fit``) runs every set; ``rules`` adds one row. With more than one
        parametrised detector, groups are named ``<method>-<group>``.
    agent, ignore_up, limit, ids, jobs, scheduler, seed, units, progress, segmentation
        See :func:`~affordances.evaluation.run_frames`.
    grid_name : str
        Recorded in the outputs.
    out : str or path, optional
        Keep every frame's outcome under ``out/frames`` (see ``FrameCache``).
    resume : bool
        With ``out``: reuse the outcomes an interrupted sweep with the same options kept.

    Returns
    -------
    SweepResult
        Frames marked ``ambiguous`` or seat-hidden are listed in ``apart`` and left out
        of the totals.
    """
    from ..detect import resolve_body, resolve_methods
    from ._resume import open_cache

    methods = resolve_methods(method)
    ds = dataset if isinstance(dataset, io.Dataset) else io.open_dataset(dataset)
    param_methods = [m for m in methods if m in PARAM_METHODS]
    runs = []
    if param_methods and not sets:
        raise InputError("the grid has no parameter sets")
    for m in param_methods:
        prefix = f"{m}-" if len(param_methods) > 1 else ""
        runs += [Run(m, s.params, s.number, s.label, prefix + s.group) for s in sets]
    if "rules" in methods:
        runs.append(Run("rules", label="rules", group="rules"))
    totals = [SetScores(r) for r in runs]
    body = resolve_body(agent)
    cache = open_cache(out, ds, runs, body, ignore_up=ignore_up, seed=seed, units=units,
                       resume=resume, min_object_points=MIN_OBJECT_POINTS,
                       segmentation=segmentation)
    failed = []
    apart = {"seat_hidden": [], "ambiguous": []}
    seconds = {"load": 0.0, "segment": 0.0, "detect": 0.0}
    n = 0
    t0 = time.perf_counter()
    for outcome in run_frames(ds, runs, agent=body, ignore_up=ignore_up, limit=limit, ids=ids,
                              jobs=jobs, scheduler=scheduler, seed=seed, units=units,
                              progress=progress, cache=cache, segmentation=segmentation):
        n += 1
        if outcome.failed:
            failed.append((outcome.id, outcome.error))
        if outcome.group in apart:
            apart[outcome.group].append(outcome.id)
        for k in seconds:
            seconds[k] += outcome.timings_s.get(k, 0.0)
        for i, t in enumerate(totals):
            t.add(outcome, i)
    seconds["total"] = time.perf_counter() - t0
    seconds["per_frame"] = seconds["total"] / n if n else 0.0
    seconds["detect_per_set_per_frame"] = seconds["detect"] / (n * len(runs)) if n else 0.0
    rules = totals[-1] if "rules" in methods else None
    rows = totals[:-1] if rules is not None else totals
    return SweepResult(ds.name, grid_name, rows, rules, n, failed, seconds, methods, apart,
                       cache.resumed if cache is not None else 0)
