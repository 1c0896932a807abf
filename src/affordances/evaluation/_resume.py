"""Per-frame results on disk, so an interrupted ``evaluate`` or ``sweep`` resumes.

Under an output folder, ``frames/run.json`` names the run (dataset, detectors and their
parameters, body, options, package version) and ``frames/<frame>.json`` holds one
frame's :class:`~affordances.evaluation.FrameOutcome`, written atomically as soon as the
frame completes. Resuming reads them back instead of recomputing; a frame whose entry
in ``dataset.json`` changed since, or which failed because its worker died, is computed
again. Outcomes read back equal the computed ones (JSON keeps floats exactly), so a
resumed run gives the same result as an uninterrupted one, timings apart.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from pathlib import Path

from .. import __version__, io
from ..errors import InputError
from ._run import FrameOutcome

__all__ = ["FrameCache", "run_fingerprint", "open_cache"]

FOLDER = "frames"
_SAFE = re.compile(r"[^A-Za-z0-9._-]")


def run_fingerprint(dataset, runs, body, *, ignore_up, seed, units, min_object_points,
                    segmentation="auto"):
    """What makes one frame's outcome: everything but the frame selection and timings."""
    return {"package": __version__, "dataset": dataset.name,
            "root": str(Path(os.fspath(dataset.root)).resolve()),
            "runs": [r.to_dict() for r in runs], "agent": body.name,
            "body": hashlib.sha256(repr(body).encode()).hexdigest()[:16],
            "ignore_up": bool(ignore_up), "seed": int(seed), "units": units,
            "min_object_points": int(min_object_points), "segmentation": segmentation}


def _entries(dataset):
    """``{frame id: its raw dataset.json entry}``."""
    frames = dataset.raw.get("frames", []) if isinstance(dataset.raw, dict) else []
    return {f.get("id"): f for f in frames if isinstance(f, dict)}


def _digest(entry):
    text = json.dumps(entry, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _file_name(frame_id):
    safe = _SAFE.sub("_", frame_id)
    if safe != frame_id or safe.startswith("."):
        safe = f"{safe}-{hashlib.sha256(frame_id.encode()).hexdigest()[:8]}"
    return f"{safe}.json"


class FrameCache:
    """Per-frame outcomes under ``out_dir/frames``.

    Parameters
    ----------
    out_dir : str or path
        The command's output folder.
    dataset : Dataset
    fingerprint : dict
        From :func:`run_fingerprint`.
    resume : bool
        Read the outcomes kept by an earlier run with the same fingerprint. Without it,
        outcomes kept there are removed and the run starts afresh.

    Raises
    ------
    InputError
        ``resume`` where the folder holds the results of another run.
    """

    def __init__(self, out_dir, dataset, fingerprint, *, resume):
        self.folder = Path(os.fspath(out_dir)) / FOLDER
        self._entries = _entries(dataset)
        self.fingerprint = json.loads(json.dumps(fingerprint))
        self.resumed = 0
        index = self.folder / "run.json"
        if resume and index.is_file():
            try:
                kept = json.loads(index.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError):
                kept = None
            if kept != self.fingerprint:
                diff = self._difference(kept)
                raise InputError(f"{self.folder.parent} holds results of another run ({diff}); "
                                 "resume with the same options, or give a new --out")
        else:
            if self.folder.is_dir():
                for p in self.folder.glob("*.json"):
                    p.unlink()
            self.folder.mkdir(parents=True, exist_ok=True)
            io.write_json(index, self.fingerprint)
        self.resume = resume

    def _difference(self, kept):
        if not isinstance(kept, dict):
            return "its frames/run.json is unreadable"
        keys = [k for k in self.fingerprint if kept.get(k) != self.fingerprint[k]]
        return "different " + ", ".join(keys) if keys else "different run"

    def get(self, spec):
        """The kept outcome of a frame, or None where there is none to reuse."""
        if not self.resume:
            return None
        path = self.folder / _file_name(spec.id)
        try:
            d = json.loads(path.read_text(encoding="utf-8"))
            if d.get("spec") != _digest(self._entries.get(spec.id)):
                return None
            out = FrameOutcome.from_dict(d["outcome"])
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError,
                ValueError):
            return None
        if out.id != spec.id or out.stage == "worker":
            return None
        self.resumed += 1
        return out

    def put(self, outcome):
        io.write_json(self.folder / _file_name(outcome.id),
                      {"spec": _digest(self._entries.get(outcome.id)),
                       "outcome": outcome.to_dict()})


def open_cache(out_dir, dataset, runs, body, *, ignore_up, seed, units, resume,
               min_object_points, segmentation="auto"):
    """The FrameCache of a run under ``out_dir``, or None without one (``resume`` needs it)."""
    if out_dir is None:
        if resume:
            raise InputError("resume needs the output folder of the interrupted run (--out DIR)")
        return None
    fingerprint = run_fingerprint(dataset, runs, body, ignore_up=ignore_up, seed=seed,
                                  units=units, min_object_points=min_object_points,
                                  segmentation=segmentation)
    return FrameCache(out_dir, dataset, fingerprint, resume=resume)
