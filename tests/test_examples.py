"""The gallery examples run and show what they say they show."""

import runpy
from pathlib import Path

import pytest

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples").glob("plot_*.py"))
EXPECTED_OUTPUT = {"plot_demo_scene": ["sitting_with_backrest seat at 0.4",
                                       "sitting_without_backrest seat at 0.4"]}


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.stem for p in EXAMPLES])
def test_example_runs(path, capsys):
    namespace = runpy.run_path(str(path), run_name="__main__")
    fig = namespace["fig"]  # every example ends with a figure
    assert fig.axes and any(ax.has_data() or ax.images for ax in fig.axes)
    out = capsys.readouterr().out
    for text in EXPECTED_OUTPUT.get(path.stem, []):
        assert text in out


def _live():
    path = Path(__file__).resolve().parents[1] / "examples" / "live.py"
    return runpy.run_path(str(path), run_name="live_example")


@pytest.fixture(scope="module")
def depth_frames(tmp_path_factory):
    """Three 16-bit millimetre PNGs of the demo scene (with sensor noise), and its up."""
    import numpy as np
    from PIL import Image

    from affordances.synth import demo_scene, render_view

    folder = tmp_path_factory.mktemp("live")
    scene, cam2world, k = demo_scene(np.random.default_rng(0))
    for i in range(3):
        view = render_view(scene, cam2world, k, np.random.default_rng(i))
        mm = np.round(view.depth_m * 1000).astype(np.uint16)
        Image.fromarray(mm).save(folder / f"{i:04d}.png")
    return folder, k, view.up_cam


def test_live_loop_detects_on_every_frame_it_takes_and_drops_the_rest(depth_frames, capsys):
    folder, k, up = depth_frames
    argv = [str(folder), "--intrinsics", f"{k.fx},{k.fy},{k.cx},{k.cy}", "--depth-scale",
            "1000", "--up", ",".join(str(v) for v in up)]
    # a sensor far faster than the detector: frames in between are dropped, not queued
    stats = _live()["main"](argv + ["--fps", "1000"])
    out = capsys.readouterr().out
    assert stats["frames"] == 3 and stats["processed"] + stats["dropped"] == 3
    assert stats["processed"] >= 1 and stats["failed"] == 0
    assert "sitting_with_backrest at 0.4" in out and "Hz achieved" in out
    # a slow sensor (frames 1.5 s apart, detection well under that even on a loaded
    # machine): every frame is taken, and the loop waits for each
    stats = _live()["main"](argv + ["--fps", "0.67", "--quiet", "--segmentation", "cells"])
    assert stats["processed"] == 3 and stats["dropped"] == 0
    assert stats["wall_s"] >= 2.9


def test_live_loop_reads_a_dataset_folder(depth_frames, capsys):
    import json

    folder, k, up = depth_frames
    frames = [{"id": p.stem, "depth": p.name, "depth_scale": 1000.0, "frame": "camera",
               "intrinsics": {"width": k.width, "height": k.height, "fx": k.fx, "fy": k.fy,
                              "cx": k.cx, "cy": k.cy}, "up": [float(v) for v in up]}
              for p in sorted(folder.glob("*.png"))[:2]]
    (folder / "dataset.json").write_text(json.dumps(
        {"format": "affordance-dataset/1", "name": "live-test", "frames": frames}))
    try:
        stats = _live()["main"]([str(folder), "--fps", "2", "--segmentation", "cells",
                                  "--method", "fit"])
    finally:
        (folder / "dataset.json").unlink()
    assert stats["processed"] == 2
    assert "sitting_with_backrest at 0.4" in capsys.readouterr().out


def test_live_loop_says_what_is_missing(tmp_path):
    with pytest.raises(SystemExit, match="no .png depth images"):
        _live()["main"]([str(tmp_path)])
