"""The sub-commands."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

from ..errors import InputError
from ._bag import add_bag_options, bag_inputs, check_no_bag_options
from ._errors import CliError, report_failed

__all__ = ["add_detect", "add_demo"]

DEFAULT_OUT = "affordances-out"


def _floats(text, n, what):
    parts = [p for p in text.replace(" ", "").split(",") if p]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise CliError(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(values) != n:
        raise CliError(f"{what} must be {n} comma-separated numbers, got {text!r}")
    return values


def add_model_options(p):
    """Options of the affordance models and the agent, shared by detect/evaluate/sweep."""
    g = p.add_argument_group("affordance models (the paper's parameters)")
    g.add_argument("--alpha", type=float, default=30.0, metavar="DEG",
                   help="hip joint range around the sitting pose (default 30)")
    g.add_argument("--beta", type=float, default=30.0, metavar="DEG",
                   help="knee joint range around the sitting pose (default 30)")
    g.add_argument("--gamma", type=float, default=35.0, metavar="DEG",
                   help="how far the agent may recline against a backrest (default 35)")
    g.add_argument("--d-min", type=float, default=0.5, metavar="F",
                   help="smallest plane size, as a fraction of the body's (default 0.5)")
    g.add_argument("--d-max", type=float, default=1.4, metavar="F",
                   help="largest plane size, as a fraction of the body's (default 1.4)")
    g.add_argument("--paper-strict", action="store_true",
                   help="the paper's size rule exactly: a seat wider than D_max body widths "
                        "(a bench, a sofa) is rejected instead of read as a row of seats")
    g.add_argument("--agent", default=None, metavar="NAME|FILE",
                   help="body model: a preset (adult-50, female-5, male-95, ...) or a "
                        ".toml/.json body file (default adult-50)")


def add_input_options(p):
    g = p.add_argument_group("input")
    g.add_argument("--up", default=None, metavar="X,Y,Z",
                   help="up (against gravity) in the cloud's frame; estimated if not given")
    g.add_argument("--floor-height", type=float, default=None, metavar="H",
                   help="the floor's offset along up, in the cloud's frame (metres)")
    g.add_argument("--units", default="m", choices=("m", "cm", "mm"),
                   help="units of the input coordinates (default m)")
    g.add_argument("--intrinsics", default=None, metavar="FX,FY,CX,CY",
                   help="pinhole intrinsics of a depth image input")
    g.add_argument("--depth-scale", type=float, default=None, metavar="S",
                   help="depth units per metre of a depth image (1000 for mm, 5000 for TUM)")
    g.add_argument("--color", default=None, metavar="PNG", help="colour image of a depth input")
    g.add_argument("--frame", default=None, metavar="ID",
                   help="with a dataset folder: only this frame")
    g.add_argument("--seed", type=int, default=0, help="seed of the random steps (default 0)")


def params_from_args(args):
    from ..models import AffordanceParams

    return AffordanceParams(alpha_deg=args.alpha, beta_deg=args.beta, gamma_deg=args.gamma,
                            d_min=args.d_min, d_max=args.d_max,
                            multi_seat=not args.paper_strict)


def add_detect(sub):
    from ..detect import DEFAULT_METHOD

    p = sub.add_parser("detect", help="detect sitting affordances in a cloud, depth image or "
                                      "dataset",
                       description="Detect where the agent can sit, with or without backrest. "
                                   "INPUT is a cloud (.pcd, .ply, .npy), a 16-bit depth PNG "
                                   "(with --intrinsics and --depth-scale) or a dataset folder. "
                                   "A dataset goes on past a frame that fails: exit status 3 "
                                   "when some frames failed (listed on stderr, in --json as "
                                   "lines with an error, and in DIR/failed.json), 2 for bad "
                                   "input (nothing done).")
    p.add_argument("input", metavar="INPUT")
    p.add_argument("--out", default=None, metavar="DIR",
                   help=f"output folder (default ./{DEFAULT_OUT}, or none with --json); a "
                        "dataset gets one sub-folder per frame")
    p.add_argument("--json", action="store_true",
                   help="print the detections as JSON (one object per line for a dataset)")
    p.add_argument("--extend-to-floor", action="store_true",
                   help="in segmented.ply, add the points under each seat down to the floor")
    p.add_argument("--method", default=None, metavar="NAME",
                   help="the detector: planes (Algorithm 1 over segmented planes; 'paper' is "
                        "another name), fit (the body fitted into the scan) or rules (the "
                        f"HoloToolkit sittable rules); default {DEFAULT_METHOD}")
    p.add_argument("--quiet", action="store_true",
                   help="no progress bar on stderr (a dataset input)")
    p.add_argument("--rerun", default=None, metavar="FILE.rrd",
                   help="also write a rerun recording (pip install 'affordances[rerun]'); "
                        "open it with: rerun FILE.rrd")
    add_model_options(p)
    add_input_options(p)
    add_bag_options(p)
    p.set_defaults(func=run_detect)


def _dataset_specs(args, path):
    from .. import io

    if not (path / "dataset.json").is_file():
        raise InputError(f"{path} is a folder without dataset.json; give a cloud file, a "
                         "depth image or a dataset folder")
    ds = io.open_dataset(path)
    specs = ds.frames
    if args.frame is not None:
        specs = [s for s in specs if s.id == args.frame]
        if not specs:
            ids = ", ".join(s.id for s in ds.frames[:10])
            raise InputError(f"no frame {args.frame!r} in {path} (frames: {ids}"
                             f"{', ...' if len(ds.frames) > 10 else ''})")
    return ds, specs


def _load_single(args, path, up):
    """(name, cloud, up, floor_height) of a single cloud or depth image input."""
    from .. import io

    if args.frame is not None:
        raise CliError("--frame goes with a dataset folder input")
    if path.suffix.lower() == ".png":
        if args.intrinsics is None or args.depth_scale is None:
            raise CliError("a depth image needs --intrinsics FX,FY,CX,CY and --depth-scale S")
        from ..cloud import Intrinsics

        width, height = io.read_image_size(path)
        fx, fy, cx, cy = _floats(args.intrinsics, 4, "--intrinsics")
        k = Intrinsics(width, height, fx, fy, cx, cy)
        cloud = io.read_depth(path, k, args.depth_scale, color=args.color, units=None)
        return (path.name, cloud, up, args.floor_height)
    if args.intrinsics or args.depth_scale or args.color:
        raise CliError("--intrinsics, --depth-scale and --color go with a depth image input")
    cloud = io.read_cloud(path, units=args.units, check=False)
    io.check_units(cloud, what=str(path))
    return (path.name, cloud, up, args.floor_height)


def describe(result):
    """One line per detection, for people."""
    if not result.detections:
        return ["  nothing to sit on"]
    lines = []
    for det in result.detections:
        s = det.seat
        text = (f"  {det.affordance.replace('_', ' ')}: seat {s.height_m:.2f} m high, "
                f"{s.width_m:.2f} x {s.depth_m:.2f} m")
        if s.places > 1:
            text += f" ({s.places} places)"
        if det.backrest is not None:
            b = det.backrest
            text += (f"; backrest {b.height_m:.2f} x {b.width_m:.2f} m, reclined "
                     f"{b.recline_deg:.0f} deg")
        lines.append(text)
    return lines


def _detect_one(args, name, cloud, up, floor, detect_fn, params, body, target, recording):
    """Detect in one cloud, write its outputs (atomically), return (result, doc)."""
    from ..detect import build_environment
    from ..outputs import write_outputs

    env = build_environment(cloud, up=up, floor_height=floor, seed=args.seed)
    result = detect_fn(env, params, body, input_name=name)
    if recording is not None:
        recording.log_detection(env, result, body, name=name)
    doc = None
    if target is not None:
        doc = write_outputs(target, env, result, body, extend_to_floor_=args.extend_to_floor,
                            title=name)
    return result, doc


def _print_result(args, name, result, doc, target, compact):
    from ..outputs import detections_document

    if args.json:
        doc = doc or detections_document(result)
        print(json.dumps(doc, separators=(",", ":") if compact else (", ", ": ")), flush=True)
    else:
        print(f"{name}: {len(result.detections)} place(s) to sit")
        for line in describe(result):
            print(line)
        if target is not None:
            print(f"  wrote {target}/detections.json, segmented.ply, detections.png")


def run_detect(args):
    from .. import io
    from ..detect import DEFAULT_METHOD, detector, resolve_body

    params = params_from_args(args)
    body = resolve_body(args.agent)
    detect_fn = detector(args.method or DEFAULT_METHOD)
    path = Path(args.input)
    up = _floats(args.up, 3, "--up") if args.up else None
    out_root = Path(args.out) if args.out else (None if args.json else Path(DEFAULT_OUT))
    with contextlib.ExitStack() as stack:
        recording = None
        if args.rerun is not None:
            from ..outputs import RerunRecording

            recording = stack.enter_context(RerunRecording(args.rerun))
        run = (args, out_root, detect_fn, params, body, recording)
        if io.is_bag(path):
            if args.frame or args.intrinsics or args.depth_scale or args.color:
                raise CliError("--frame, --intrinsics, --depth-scale and --color do not go "
                               "with a ROS bag (its CameraInfo gives the intrinsics)")
            frames = ((name, lambda c=cloud, u=up_, f=floor: (c, u, f))
                      for name, cloud, up_, floor in bag_inputs(args, up))
            return _detect_batch(run, frames, None, args.input)
        check_no_bag_options(args)
        if not path.is_dir():
            name, cloud, up_, floor = _load_single(args, path, up)
            result, doc = _detect_one(args, name, cloud, up_, floor, detect_fn, params, body,
                                      out_root, recording)
            _print_result(args, name, result, doc, out_root, compact=False)
            return 0
        ds, specs = _dataset_specs(args, path)

        def loader(spec):
            def load():
                frame = io.load_frame(ds, spec, units=args.units)
                return frame.cloud, up if up is not None else frame.up, args.floor_height
            return load

        return _detect_batch(run, ((s.id, loader(s)) for s in specs), len(specs), ds.name)


def _detect_batch(run, frames, total, name):
    """Every frame of a dataset or a bag; a frame that fails is listed and the others go
    on. ``frames`` yields ``(id, load)`` with ``load() -> (cloud, up, floor_height)``."""
    from .. import io
    from ..errors import AffordancesError
    from ._progress import progress_bar

    args, out_root, detect_fn, params, body, recording = run
    failed, n = [], 0
    with progress_bar(total, "frames", quiet=args.quiet or total == 0) as bar:
        for fid, load in frames:
            n += 1
            target = out_root / fid if out_root is not None else None
            try:
                cloud, up, floor = load()
                result, doc = _detect_one(args, fid, cloud, up, floor, detect_fn, params,
                                          body, target, recording)
            except AffordancesError as exc:
                reason = " ".join(f"{type(exc).__name__}: {exc}".split())
                failed.append((fid, reason))
                with bar.paused():
                    if args.json:
                        print(json.dumps({"input": fid, "failed": True, "error": reason},
                                         separators=(",", ":")), flush=True)
                    else:
                        print(f"{fid}: failed: {reason}", flush=True)
            else:
                with bar.paused():
                    _print_result(args, fid, result, doc, target, compact=True)
            bar(n, total, fid)
    if out_root is not None:
        io.write_json(out_root / "failed.json",
                      {"dataset": name, "frames": n,
                       "failed": [{"id": i, "error": e} for i, e in failed]})
    return report_failed(failed, n)


def add_demo(sub):
    p = sub.add_parser("demo", help="run on a small scene the package builds itself",
                       description="Build a chair, a stool and a table on a floor, look at them "
                                   "with a virtual depth camera, and detect.")
    p.add_argument("--out", default="demo-output", metavar="DIR",
                   help="output folder (default ./demo-output)")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=run_demo)


def demo_cloud(seed=0):
    """The demo scene as an organised cloud, and one line per object that is in it."""
    import numpy as np

    from ..cloud import PointCloud
    from ..synth import KinectNoise, demo_scene, render_view

    rng = np.random.default_rng(seed)
    scene, cam2world, intrinsics = demo_scene(rng)
    view = render_view(scene, cam2world, intrinsics, rng, noise=KinectNoise())
    cloud = PointCloud(intrinsics.backproject(view.depth_m),
                       colors=view.color.reshape(-1, 3) / 255.0, frame="camera",
                       grid_shape=view.depth_m.shape, intrinsics=intrinsics)
    truth = [f"{p.obj.cls} ({p.obj.why})" for p in scene.objects]
    return cloud, truth


def run_demo(args):
    from ..detect import build_environment, detect_in_environment, resolve_body
    from ..models import AffordanceParams
    from ..outputs import write_outputs

    cloud, truth = demo_cloud(seed=args.seed)
    body = resolve_body(None)
    env = build_environment(cloud, seed=args.seed)
    result = detect_in_environment(env, AffordanceParams(), body, input_name="demo scene")
    write_outputs(args.out, env, result, body, title="demo scene")
    print("demo scene, seen by a virtual Kinect (noise included):")
    for line in truth:
        print(f"  {line}")
    print(f"found {len(result.detections)} place(s) to sit:")
    for line in describe(result):
        print(line)
    print(f"wrote {args.out}/detections.json, segmented.ply, detections.png")
    return 0


