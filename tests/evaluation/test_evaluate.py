"""evaluate: per-frame outcomes, failures, JSON and the command line, on a tiny dataset."""

import json

import pytest

import affordances.detect
from affordances.cli import main
from affordances.errors import InputError
from affordances.evaluation import Run, evaluate, run_frames
from affordances.io import open_dataset
from affordances.models import AffordanceParams

WITH, WITHOUT = "sitting_with_backrest", "sitting_without_backrest"


def _no_nan(text):
    def bad(name):
        raise AssertionError(f"{name} in JSON")
    return json.loads(text, parse_constant=bad)


@pytest.fixture(scope="module")
def both(tiny_dataset):
    return evaluate(tiny_dataset, method="both")


def test_rules_counts_on_the_tiny_dataset(both):
    # the rule baseline (deterministic, this module's): chair, stool found, table not;
    # the broken frame is a positive scored as predicting nothing
    assert [r.method for r in both.runs] == ["planes", "rules"]
    v = both.view_level(1)
    assert (v[WITHOUT].tp, v[WITHOUT].tn, v[WITHOUT].fp, v[WITHOUT].fn) == (2, 1, 0, 1)
    assert (v[WITH].tp, v[WITH].tn, v[WITH].fp, v[WITH].fn) == (1, 3, 0, 0)
    o = both.object_level(1)
    assert (o[WITHOUT].tp, o[WITHOUT].fp, o[WITHOUT].fn) == (2, 0, 0)
    assert (o[WITH].tp, o[WITH].fp, o[WITH].fn) == (1, 0, 0)


def test_counts_are_consistent_for_every_run(both):
    for i in range(len(both.runs)):
        for aff, c in both.view_level(i).items():
            positives = sum(1 for o in both.outcomes if o.labels[aff] is True)
            negatives = sum(1 for o in both.outcomes if o.labels[aff] is False)
            assert c.tp + c.fn == positives and c.tn + c.fp == negatives


def test_a_broken_frame_is_reported_and_scored_as_nothing(both):
    assert [i for i, _ in both.failed] == ["broken"]
    err = dict(both.failed)["broken"]
    assert err.startswith("DatasetError: frame 'broken': its cloud file") and "\n" not in err
    broken = next(o for o in both.outcomes if o.id == "broken")
    assert broken.predicted == ({WITHOUT: False, WITH: False},) * 2
    assert broken.objects is None  # no cloud: left out of the object level
    assert broken.stage == "load"


def test_json_document(both):
    doc = _no_nan(json.dumps(both.to_dict(), allow_nan=False))
    assert doc["dataset"] == "tiny-analytic" and doc["frames"] == 4
    assert doc["method"] == "planes" and doc["methods"]["rules"]["method"] == "rules"
    assert doc["methods"]["planes"]["view_level"] == doc["view_level"]
    assert doc["methods"]["rules"]["params"] is None
    assert doc["params"] == {"alpha": 30.0, "beta": 30.0, "gamma": 35.0, "d_min": 0.5,
                             "d_max": 1.4}
    assert set(doc["view_level"][WITH]) == {"tp", "tn", "fp", "fn", "precision", "recall",
                                            "f_measure", "accuracy"}
    assert [f["id"] for f in doc["per_frame"]] == ["chair", "stool", "table", "broken"]
    assert doc["per_frame"][1]["labels"] == {WITHOUT: True, WITH: False}
    assert doc["failed"][0]["id"] == "broken"
    assert [f["failed"] for f in doc["per_frame"]] == [False, False, False, True]
    assert set(doc["per_frame"][0]) >= {"id", "labels", "predicted", "failed"}


def test_segmentation_once_per_frame_for_any_number_of_runs(tiny_dataset, monkeypatch):
    calls = []
    real = affordances.detect.build_environment

    def counting(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(affordances.detect, "build_environment", counting)
    runs = [Run("paper", AffordanceParams(alpha_deg=a, beta_deg=a, gamma_deg=a))
            for a in (20, 30, 40)] + [Run("rules")]
    out = list(run_frames(open_dataset(tiny_dataset), runs, ids=["chair", "table"]))
    assert len(calls) == 2
    assert [len(o.predicted) for o in out] == [4, 4]


def test_limit_ids_and_bad_input(tiny_dataset):
    ev = evaluate(tiny_dataset, method="rules", limit=2)
    assert [o.id for o in ev.outcomes] == ["chair", "stool"]
    assert ev.to_dict()["params"] is None
    with pytest.raises(InputError, match="limit must be at least 1"):
        evaluate(tiny_dataset, limit=0)
    with pytest.raises(InputError, match="unknown method 'holo'"):
        evaluate(tiny_dataset, method="holo")


def test_parallel_jobs_give_the_same_outcomes(tiny_dataset, both):
    ev = evaluate(tiny_dataset, method="both", jobs=2)
    assert [o.predicted for o in ev.outcomes] == [o.predicted for o in both.outcomes]
    assert ev.failed == both.failed


def test_cli_evaluate_json(tiny_dataset, capsys):
    # the broken frame is listed: exit status 3, not 0 and not 2
    assert main(["evaluate", str(tiny_dataset), "--json", "--method", "rules", "--quiet"]) == 3
    out, err = capsys.readouterr()
    assert err.splitlines()[0] == "affordances: 1 of 4 frames failed (exit status 3):"
    assert err.splitlines()[1].startswith("  broken: DatasetError: frame 'broken'")
    doc = _no_nan(out)
    assert doc["method"] == "rules" and list(doc["methods"]) == ["rules"]
    assert doc["view_level"][WITHOUT]["fn"] == 1
    assert doc["object_level"][WITH]["tp"] == 1


def test_cli_evaluate_table_shows_both_methods(tiny_dataset, capsys):
    assert main(["evaluate", str(tiny_dataset), "--frame", "stool"]) == 0
    out, err = capsys.readouterr()
    assert err == ""  # stderr is not a terminal here: no progress bar
    lines = out.splitlines()
    assert lines[0] == "tiny-analytic: 1 frame, 0 failed"
    i = next(k for k, ln in enumerate(lines) if ln.startswith("sitting without backrest"))
    assert lines[i].split()[3] == "fit"  # the default detector, then the rules
    # rules on the stool: a tp without backrest, a tn with (precision etc. undefined: -)
    assert lines[i + 1].split() == ["rules", "1", "0", "0", "0", "1.000", "1.000", "1.000",
                                    "1.000"]
    assert lines[i + 3].split() == ["rules", "0", "1", "0", "0", "-", "-", "-", "1.000"]
    assert "object level (1 frame with objects, 1 in view" in out


@pytest.mark.parametrize("argv, message", [
    (["--up", "0,0,1"], "--up applies to a single cloud"),
    (["--limit", "0"], "--limit must be at least 1"),
    (["--jobs", "0"], "--jobs must be at least 1"),
    (["--frame", "sofa"], "has no frame 'sofa'"),
])
def test_cli_evaluate_errors(tiny_dataset, capsys, argv, message):
    assert main(["evaluate", str(tiny_dataset), *argv]) == 2
    assert message in capsys.readouterr().err


def test_cli_evaluate_needs_a_dataset_folder(tmp_path, capsys):
    cloud = tmp_path / "c.npy"
    cloud.write_bytes(b"")
    assert main(["evaluate", str(cloud)]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_a_frame_that_fails_to_segment_misses_its_objects(tiny_dataset, monkeypatch):
    from affordances.errors import NoFloorError

    def no_floor(*args, **kwargs):
        raise NoFloorError("no floor plane found;\n pass the floor height")

    monkeypatch.setattr(affordances.detect, "build_environment", no_floor)
    ev = evaluate(tiny_dataset, method="both", ids=["chair"])
    assert ev.failed == [("chair", "NoFloorError: no floor plane found; pass the floor height")]
    assert ev.outcomes[0].stage == "segment"
    for i in range(2):
        assert (ev.view_level(i)[WITH].fn, ev.view_level(i)[WITHOUT].fn) == (1, 1)
        # its objects could still be read: the chair in view is missed for both
        assert (ev.object_level(i)[WITH].fn, ev.object_level(i)[WITHOUT].fn) == (1, 1)


def test_unlabelled_views_are_not_scored(tmp_path):
    import shutil

    from affordances.io import write_dataset

    from .conftest import write_tiny

    src = write_tiny(tmp_path / "src", broken=False)
    shutil.copy(src / "stool.npy", tmp_path / "stool.npy")
    write_dataset(tmp_path, {"format": "affordance-dataset/1", "name": "unlabelled",
                             "frames": [{"id": "s", "cloud": "stool.npy", "frame": "gravity",
                                         "up": [0, 0, 1], "labels": {WITHOUT: True}}]})
    ev = evaluate(tmp_path, method="rules")
    assert ev.unlabelled() == {WITHOUT: 0, WITH: 1}
    assert ev.view_level(0)[WITH].n == 0 and ev.view_level(0)[WITHOUT].tp == 1
    assert ev.object_level(0) is None
    assert ev.to_dict()["object_level"] is None


@pytest.mark.parametrize("ignore_up, expected", [(False, [0.0, 0.0, 1.0]), (True, None)])
def test_ignore_up(tiny_dataset, monkeypatch, ignore_up, expected):
    seen = []
    real = affordances.detect.build_environment

    def spy(cloud, *, up=None, **kwargs):
        seen.append(None if up is None else [float(x) for x in up])
        return real(cloud, up=(0, 0, 1), **kwargs)

    monkeypatch.setattr(affordances.detect, "build_environment", spy)
    evaluate(tiny_dataset, method="rules", ids=["table"], ignore_up=ignore_up)
    assert seen == [expected]


def test_the_segmentation_reaches_every_frame_and_is_checked(tiny_dataset, monkeypatch):
    seen = []
    real = affordances.detect.build_environment

    def spy(cloud, **kwargs):
        seen.append(kwargs.get("method"))
        return real(cloud, **kwargs)

    monkeypatch.setattr(affordances.detect, "build_environment", spy)
    ev = evaluate(tiny_dataset, method="rules", ids=["chair", "table"],
                  segmentation="region-growing")
    assert seen == ["region-growing", "region-growing"]
    assert ev.to_dict()["options"]["segmentation"] == "region-growing"
    with pytest.raises(InputError, match="unknown segmentation 'cell'"):
        evaluate(tiny_dataset, segmentation="cell")
