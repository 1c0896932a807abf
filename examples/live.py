"""
A live loop: detect on every frame of a depth sequence, at the sequence's frame rate
====================================================================================

Frames are replayed as a sensor would deliver them: frame ``i`` arrives ``i / fps``
seconds after the start (or at its ``timestamp`` in a dataset). The loop always takes
the newest frame that has arrived, so when detection is slower than the sensor the
frames in between are dropped, never queued; when it is faster, it waits for the next
one. At the end it prints how many frames were processed and dropped and the rate it
achieved. The first frame is detected once before the clock starts (imports, compiled
code, caches: the cold start, printed apart).

Run it on a folder of 16-bit depth PNGs (intrinsics on the command line)::

    .venv/bin/python examples/live.py frames/ --intrinsics 525,525,319.5,239.5 \\
        --depth-scale 1000 --fps 30

or on a dataset folder in the ``affordance-dataset/1`` layout (depth or organised
cloud frames; ``up`` and the intrinsics come from ``dataset.json``)::

    .venv/bin/python examples/live.py ../shared/data/sequences/slambook_dining --fps 5
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # see docs/results.md, Speed

import numpy as np  # noqa: E402

from affordances import io  # noqa: E402
from affordances.cloud import Intrinsics, PointCloud  # noqa: E402
from affordances.detect import (  # noqa: E402
    METHODS,
    SEGMENTATION_METHODS,
    build_environment,
    detector,
    resolve_body,
)
from affordances.errors import AffordancesError  # noqa: E402
from affordances.models import AffordanceParams  # noqa: E402


def _floats(text, n, what):
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != n:
        raise SystemExit(f"live.py: {what} must be {n} comma-separated numbers, got {text!r}")
    return values


class Sequence:
    """Frames of a sequence: ``len``, ``times_s`` (arrival times) and ``cloud(i)``."""

    def __init__(self, source, *, intrinsics=None, depth_scale=1000.0, fps=30.0, up=None):
        root = Path(source)
        self.up = up
        self.dataset = None
        if (root / "dataset.json").is_file():
            self.dataset = io.open_dataset(root)
            self.specs = self.dataset.frames
            stamps = [s.extra.get("timestamp") for s in self.specs]
            if all(isinstance(t, (int, float)) for t in stamps) and len(stamps) > 1:
                self.times_s = np.asarray(stamps, dtype=np.float64) - float(stamps[0])
            else:
                self.times_s = np.arange(len(self.specs)) / fps
            self.names = [s.id for s in self.specs]
        elif root.is_dir():
            self.paths = sorted(root.glob("*.png"))
            if not self.paths:
                raise SystemExit(f"live.py: no .png depth images in {root}")
            if intrinsics is None:
                raise SystemExit("live.py: a folder of PNGs needs --intrinsics fx,fy,cx,cy")
            self.intrinsics = intrinsics
            self.depth_scale = depth_scale
            self.times_s = np.arange(len(self.paths)) / fps
            self.names = [p.name for p in self.paths]
        else:
            raise SystemExit(f"live.py: {root} is neither a dataset folder nor a folder of PNGs")

    def __len__(self):
        return len(self.names)

    def cloud(self, i):
        """(PointCloud, up) of frame ``i``: the decoding a sensor driver would do."""
        if self.dataset is not None:
            spec = self.specs[i]
            if spec.kind == "depth":
                depth = io.read_depth_image(spec.path, spec.depth_scale)
                k = spec.intrinsics
                cloud = PointCloud(k.backproject(depth), None, spec.frame, depth.shape, k)
            else:
                cloud = io.load_frame(self.dataset, spec).cloud
            return cloud, (self.up if self.up is not None else spec.up)
        depth = io.read_depth_image(self.paths[i], self.depth_scale)
        fx, fy, cx, cy = self.intrinsics
        k = Intrinsics(depth.shape[1], depth.shape[0], fx, fy, cx, cy)
        return PointCloud(k.backproject(depth), None, "camera", depth.shape, k), self.up


def run(seq, *, method="planes", segmentation="auto", agent=None, params=None, quiet=False,
        out=sys.stdout):
    """Replay ``seq`` in real time, detect on the newest frame each time; return the stats."""
    body = resolve_body(agent)
    params = params or AffordanceParams()
    detect_fn = detector(method)

    def detect_frame(i):
        cloud, up = seq.cloud(i)
        env = build_environment(cloud, up=up, method=segmentation)
        return detect_fn(env, params, body)

    t = time.perf_counter()
    try:
        detect_frame(0)
        cold = time.perf_counter() - t
    except AffordancesError as exc:
        cold = time.perf_counter() - t
        print(f"warm-up frame failed: {exc}", file=out)
    print(f"cold start (first frame, not counted): {cold * 1e3:.0f} ms", file=out)
    times = seq.times_s
    n = len(seq)
    done, latencies, failed = [], [], 0
    nxt = 0
    start = time.perf_counter()
    while nxt < n:
        now = time.perf_counter() - start
        if now < times[nxt]:
            time.sleep(times[nxt] - now)
            now = times[nxt]
        # the newest frame that has arrived; the ones before it are dropped
        i = int(np.searchsorted(times, now, side="right")) - 1
        i = max(i, nxt)
        t0 = time.perf_counter()
        try:
            result = detect_frame(i)
        except AffordancesError as exc:
            failed += 1
            result = None
            if not quiet:
                print(f"frame {i} ({seq.names[i]}): {exc}", file=out)
        dt = time.perf_counter() - t0
        done.append(i)
        latencies.append(dt)
        if result is not None and not quiet:
            seats = ", ".join(f"{d.affordance} at {d.seat.height_m:.2f} m"
                              for d in result.detections) or "nothing"
            print(f"frame {i} ({seq.names[i]}): {seats} ({dt * 1e3:.0f} ms)", file=out)
        nxt = i + 1
    wall = time.perf_counter() - start
    span = float(times[-1] - times[0]) if n > 1 else 0.0
    offered = (n - 1) / span if span > 0 else float("inf")
    stats = {"frames": n, "processed": len(done), "dropped": n - len(done), "failed": failed,
             "wall_s": wall, "achieved_hz": len(done) / wall if wall > 0 else float("inf"),
             "offered_hz": offered, "median_ms": float(np.median(latencies)) * 1e3,
             "cold_start_ms": cold * 1e3}
    print(f"processed {stats['processed']} of {n} frames ({stats['dropped']} dropped, "
          f"{failed} failed) in {wall:.2f} s: {stats['achieved_hz']:.1f} Hz achieved "
          f"(sequence {offered:.1f} Hz), detect median {stats['median_ms']:.0f} ms", file=out)
    return stats


def main(argv=None, out=sys.stdout):
    ap = argparse.ArgumentParser(description=__doc__.strip().split("\n")[0])
    ap.add_argument("source", help="a dataset folder (dataset.json) or a folder of depth PNGs")
    ap.add_argument("--intrinsics", help="fx,fy,cx,cy in pixels (for a folder of PNGs)")
    ap.add_argument("--depth-scale", type=float, default=1000.0,
                    help="depth units per metre of the PNGs (default 1000: millimetres)")
    ap.add_argument("--fps", type=float, default=30.0,
                    help="frame rate of the sequence (default 30; dataset timestamps win)")
    ap.add_argument("--up", help="up x,y,z in the camera frame, if known")
    ap.add_argument("--method", default="planes", choices=METHODS,
                    help="the detector (default planes, the fast one: the body fit takes "
                         "0.2-2 s a frame, see docs/results.md)")
    ap.add_argument("--segmentation", default="auto", choices=SEGMENTATION_METHODS)
    ap.add_argument("--agent", default=None, help="body preset or file (default adult-50)")
    ap.add_argument("--quiet", action="store_true", help="only the summary line")
    args = ap.parse_args(argv)
    if not args.fps > 0:
        ap.error("--fps must be positive")
    intr = _floats(args.intrinsics, 4, "--intrinsics") if args.intrinsics else None
    up = np.asarray(_floats(args.up, 3, "--up")) if args.up else None
    seq = Sequence(args.source, intrinsics=intr, depth_scale=args.depth_scale, fps=args.fps,
                   up=up)
    return run(seq, method=args.method, segmentation=args.segmentation, agent=args.agent,
               quiet=args.quiet, out=out)


if __name__ == "__main__":
    main()
