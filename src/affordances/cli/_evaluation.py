"""The ``evaluate`` and ``sweep`` commands (registered by ``_main`` via :func:`add_commands`)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ..detect import DEFAULT_METHOD, SEGMENTATION_METHODS
from ._commands import add_input_options, add_model_options, params_from_args
from ._errors import CliError, report_failed
from ._progress import progress_bar

__all__ = ["add_commands", "run_evaluate", "run_sweep", "add_batch_options"]

_METHOD_HELP = ("detectors, comma-separated: planes (Algorithm 1 over segmented planes; "
                "'paper' is another name), fit (the body fitted into the scan), rules (the "
                "HoloToolkit sittable rules on the same planes); 'both' = planes,rules, 'all' "
                f"= every one (default {DEFAULT_METHOD},rules)")
_SINGLE_INPUT = ("up", "floor_height", "intrinsics", "depth_scale", "color")
_NAMES = {"sitting_without_backrest": "sitting without backrest",
          "sitting_with_backrest": "sitting with backrest"}


def _common(p):
    p.add_argument("dataset", metavar="DATASET",
                   help="a dataset folder (dataset.json in the affordance-dataset/1 layout)")
    p.add_argument("--method", default=f"{DEFAULT_METHOD},rules", metavar="NAMES",
                   help=_METHOD_HELP)
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--ignore-up", action="store_true",
                   help="estimate up from the data even where a frame gives it")
    p.add_argument("--segmentation", default="auto", choices=SEGMENTATION_METHODS,
                   help="the plane segmentation (default auto: the organised path for "
                        "depth frames, region growing for other clouds; cells: the cell "
                        "grid)")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="only the first N frames")
    add_batch_options(p)
    p.add_argument("--match", default=None, metavar="PATTERN",
                   help="only frames whose id matches this shell pattern (e.g. '*sofa*')")
    p.add_argument("--quiet", action="store_true", help="no progress bar on stderr")
    add_model_options(p)
    add_input_options(p)
    # the single-input options are rejected with a reason (see _check_input_options);
    # keep them out of the help
    for action in p._actions:
        if action.dest in _SINGLE_INPUT:
            action.help = argparse.SUPPRESS


def add_batch_options(p):
    """Where the frames run, and resuming: --jobs, --scheduler, --resume."""
    p.add_argument("--jobs", type=int, default=1, metavar="N",
                   help="frames in N local processes (default 1)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS|local:N",
                   help="run the frames on a dask.distributed cluster: a scheduler address "
                        "(tcp://host:8786), or local:N for a local cluster of N worker "
                        "processes (needs the dask extra); replaces --jobs")
    p.add_argument("--resume", action="store_true",
                   help="reuse the per-frame results an interrupted run with the same "
                        "options kept under --out DIR (frames/), compute the rest")


_EXIT_NOTE = ("Exit status: 0 all frames ran; 3 some frames failed (listed on stderr and in "
              "the JSON; the others are scored); 2 bad input, nothing done.")


def add_commands(sub):
    p = sub.add_parser(
        "evaluate", help="score detection on a labelled dataset (per view and per object)",
        description="Detect in every frame of a dataset and report, per affordance, tp, tn, "
                    "fp, fn, precision, recall, F-measure and accuracy per view (as in the "
                    "paper), and per annotated object where frames have objects. A frame that "
                    "fails to load or segment is listed and scored as predicting nothing. "
                    "Frames marked ambiguous are listed, not scored; frames whose seats are "
                    "not in view or have no depth (seat_visible / seat_in_depth false) are "
                    "scored apart. " + _EXIT_NOTE)
    p.add_argument("--out", default=None, metavar="DIR",
                   help="write evaluation.json and pr_curve.png (precision-recall over the "
                        "detection score) here, and keep per-frame results under DIR/frames "
                        "for --resume")
    p.add_argument("--no-figures", action="store_true", help="with --out: skip the PNG")
    _common(p)
    from ._map import add_fusion_options

    p.add_argument("--fuse", action="store_true",
                   help="posed sequences: map each sequence and score each view by the map's "
                        "seats in its view, and each world-frame object (see affordances map)")
    add_fusion_options(p)
    p.set_defaults(func=run_evaluate)

    p = sub.add_parser(
        "sweep", help="run a grid of parameter sets on a dataset (the paper's two rounds)",
        description="Evaluate many parameter sets, segmenting each frame once. Writes "
                    "sweep.csv, sweep.json, summary.md (like the paper's Table 3) and figures "
                    "like Figs. 4-6 to --out. The model options give the base values of a "
                    "grid file's sets. The rules baseline has no parameters: it is one row. "
                    + _EXIT_NOTE)
    p.add_argument("--grid", required=True, metavar="NAME|FILE",
                   help="paper-round1 (Table 1, 35 sets), paper-round2 (24 sets around the "
                        "best), paper (both, 59 sets), or a .toml/.json grid file; "
                        "ignored with --method rules")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    _common(p)
    p.set_defaults(func=run_sweep)


def _check_input_options(args):
    for flag, value in (("--up", args.up), ("--floor-height", args.floor_height),
                        ("--intrinsics", args.intrinsics), ("--depth-scale", args.depth_scale),
                        ("--color", args.color)):
        if value is not None:
            raise CliError(f"{flag} applies to a single cloud or depth image; a dataset gives "
                           "each frame's up, intrinsics and scale in dataset.json (--ignore-up "
                           "estimates up instead)")
    if args.limit is not None and args.limit < 1:
        raise CliError(f"--limit must be at least 1, got {args.limit}")
    if args.jobs < 1:
        raise CliError(f"--jobs must be at least 1, got {args.jobs}")
    if args.resume and getattr(args, "out", None) is None:
        raise CliError("--resume needs --out DIR, the folder of the interrupted run")
    if args.scheduler is not None:
        from ..evaluation import parse_scheduler

        parse_scheduler(args.scheduler)


def _dataset(args):
    from .. import io

    path = Path(args.dataset)
    if not path.is_dir():
        raise CliError(f"{path} is not a folder; evaluate and sweep take a dataset folder with "
                       "dataset.json (use detect for a single cloud)")
    ds = io.open_dataset(path)
    ids = None
    if args.frame is not None:
        ds.spec(args.frame)
        ids = [args.frame]
    if getattr(args, "match", None):
        import fnmatch

        ids = [i for i in (ids or ds.ids) if fnmatch.fnmatchcase(i, args.match)]
        if not ids:
            raise CliError(f"no frame id of {path} matches {args.match!r}")
    return ds, ids


def _f(v, width=9):
    return ("-" if v is None else f"{v:.3f}").rjust(width)


def _params_line(params):
    p = params.paper_dict()
    text = (f"alpha {p['alpha']:g}, beta {p['beta']:g}, gamma {p['gamma']:g}, "
            f"D_min {p['d_min']:g}, D_max {p['d_max']:g}")
    return text + ("" if params.multi_seat else " (paper-strict)")


def _view_table(ev, group):
    lines = [f"{'affordance':<26}{'method':<8}{'tp':>5}{'tn':>5}{'fp':>5}{'fn':>5}"
             f"{'precision':>10}{'recall':>9}{'F-measure':>10}{'accuracy':>9}"]
    for aff, name in _NAMES.items():
        for i, run in enumerate(ev.runs):
            c = ev.view_level(i, group)[aff]
            lines.append(f"{name if i == 0 else '':<26}{run.method:<8}{c.tp:>5}{c.tn:>5}"
                         f"{c.fp:>5}{c.fn:>5}{_f(c.precision, 10)}{_f(c.recall)}"
                         f"{_f(c.f_measure, 10)}{_f(c.accuracy)}")
    return lines


def format_evaluation(ev):
    """The human-readable report of an Evaluation (a list of lines)."""
    n = len(ev.outcomes)
    hidden, ambiguous = ev.group("seat_hidden"), ev.group("ambiguous")
    lines = [f"{ev.dataset}: {n} frame{'s' * (n != 1)}, {len(ev.failed)} failed"
             + (f", {len(hidden)} with hidden seats (scored apart)" if hidden else "")
             + (f", {len(ambiguous)} ambiguous (not scored)" if ambiguous else "")]
    if ev.resumed:
        lines.append(f"resumed: {ev.resumed} frame(s) taken from the interrupted run")
    for run in ev.runs:
        if run.params is not None:
            lines.append(f"{run.method}: agent {ev.agent}; {_params_line(run.params)}")
        else:
            lines.append("rules: HoloToolkit sittable rules (no parameters)")
    n_scored = len(ev.group("scored"))
    lines += ["", f"view level (one sample per view, as in the paper; {n_scored} "
                  f"frame{'s' * (n_scored != 1)})"]
    lines += _view_table(ev, "scored")
    if hidden:
        lines += ["", f"view level, frames whose labelled seats are not in view or have no "
                      f"depth ({len(hidden)}; not in the scores above)"]
        lines += _view_table(ev, "seat_hidden")
    unlabelled = {a: k for a, k in ev.unlabelled().items() if k}
    if unlabelled:
        lines.append("not labelled (not scored): " + ", ".join(
            f"{k} for {_NAMES[a]}" for a, k in unlabelled.items()))
    scored = ev.group("scored")
    n_obj = sum(1 for o in scored if o.objects is not None)
    if n_obj:
        in_view = sum(o.n_objects_in_view for o in scored if o.objects is not None)
        lines += ["", f"object level ({n_obj} frame{'s' * (n_obj != 1)} with objects, "
                      f"{in_view} in view; tn is not defined per object)",
                  f"{'affordance':<26}{'method':<8}{'tp':>5}{'fp':>5}{'fn':>5}{'dup':>5}"
                  f"{'precision':>10}{'recall':>9}{'F-measure':>10}"]
        for aff, name in _NAMES.items():
            for i, run in enumerate(ev.runs):
                c = ev.object_level(i)[aff]
                lines.append(f"{name if i == 0 else '':<26}{run.method:<8}{c.tp:>5}{c.fp:>5}"
                             f"{c.fn:>5}{c.duplicates:>5}{_f(c.precision, 10)}{_f(c.recall)}"
                             f"{_f(c.f_measure, 10)}")
    if ambiguous:
        lines += ["", "ambiguous frames (not scored): " + ", ".join(o.id for o in ambiguous)]
    if ev.failed:
        lines += ["", "failed (scored as predicting nothing):"]
        lines += [f"  {i}: {e}" for i, e in ev.failed]
    obj_err = [(o.id, o.error) for o in ev.outcomes if o.stage == "objects"]
    if obj_err:
        lines += ["", "objects not evaluated:"] + [f"  {i}: {e}" for i, e in obj_err]
    lines += ["", "- : undefined (no predicted positives for precision, no positives for "
                  "recall); F = 2tp / (2tp + fp + fn)",
              f"{ev.seconds:.1f} s ({ev.seconds / n if n else 0:.2f} s per frame)"]
    return lines


def run_evaluate(args):
    from ..evaluation import evaluate

    if getattr(args, "fuse", False):
        from ._map import run_fused_evaluate

        return run_fused_evaluate(args)
    _check_input_options(args)
    params = params_from_args(args)
    ds, ids = _dataset(args)
    with progress_bar(unit="frames", quiet=args.quiet) as bar:
        ev = evaluate(ds, params, method=args.method, agent=args.agent,
                      ignore_up=args.ignore_up, limit=args.limit, ids=ids, jobs=args.jobs,
                      scheduler=args.scheduler, seed=args.seed, units=args.units, progress=bar,
                      out=args.out, resume=args.resume, segmentation=args.segmentation)
    written = ev.write(args.out, figures=not args.no_figures) if args.out else []
    if args.json:
        from ..io._write import to_jsonable

        print(json.dumps(to_jsonable(ev.to_dict()), allow_nan=False), flush=True)
    else:
        lines = format_evaluation(ev)
        if written:
            lines.append(f"wrote {', '.join(str(w) for w in written)}")
        print("\n".join(lines), flush=True)
    return report_failed(ev.failed, len(ev.outcomes))


def format_sweep(result, written):
    from ..evaluation._sweep import short_list

    lines = [f"{result.dataset}: {len(result.rows)} parameter set(s) on {result.frames} "
             f"frame(s), {len(result.failed)} failed"]
    for group, ids in result.apart.items():
        if ids:
            lines.append(f"not scored: {len(ids)} {group.replace('_', ' ')} frame(s)")
    if result.resumed:
        lines.append(f"resumed: {result.resumed} frame(s) taken from the interrupted run")
    for group, best in result.best().items():
        lines.append(f"{group}:")
        for key, name in (("without", "best w/o backrest"), ("with", "best with backrest"),
                          ("mean", "best mean")):
            b = best.get(key)
            if b:
                lines.append(f"  {name:<19} set {short_list(b['sets']):<10} F w/o "
                             f"{_f(b['f_without'], 5)}  F with {_f(b['f_with'], 5)}  mean "
                             f"{_f(b['f_mean'], 5)}")
    if result.rules is not None:
        fw = result.rules.view["sitting_without_backrest"].f_measure
        fb = result.rules.view["sitting_with_backrest"].f_measure
        lines.append(f"rules baseline: F w/o {_f(fw, 5)}  F with {_f(fb, 5)}")
    s = result.seconds
    lines.append(f"{s['total']:.1f} s: load {s['load']:.1f} s, segmentation "
                 f"{s['segment']:.1f} s, detection {s['detect']:.1f} s (all sets)")
    lines.append(f"wrote {', '.join(str(w) for w in written)}")
    return lines


def run_sweep(args):
    from ..detect import resolve_methods
    from ..evaluation import PARAM_METHODS, resolve_grid, sweep

    _check_input_options(args)
    base = params_from_args(args)
    methods = resolve_methods(args.method)
    has_params = any(m in PARAM_METHODS for m in methods)
    sets = resolve_grid(args.grid, base) if has_params else ()
    ds, ids = _dataset(args)
    with progress_bar(unit="frames", quiet=args.quiet) as bar:
        result = sweep(ds, sets, method=args.method, agent=args.agent,
                       ignore_up=args.ignore_up, limit=args.limit, ids=ids, jobs=args.jobs,
                       scheduler=args.scheduler, seed=args.seed, units=args.units,
                       progress=bar, grid_name=args.grid if has_params else "none",
                       out=args.out, resume=args.resume, segmentation=args.segmentation)
    written = result.write(args.out, figures=not args.no_figures)
    if args.json:
        from ..io._write import to_jsonable

        print(json.dumps(to_jsonable(result.to_dict()), allow_nan=False), flush=True)
    else:
        print("\n".join(format_sweep(result, written)), flush=True)
    return report_failed(result.failed, result.frames)
