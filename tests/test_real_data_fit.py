"""The body fit (the default detector) on the real frames of ``shared/data/real`` and the
real dining-room sequence (skipped where absent).

What it adds over the plane method (``test_real_data.py``): slatted and padded backrests,
the bed-end bench beside a mattress, the office chair seen from behind its seat.
"""

import numpy as np
import pytest

from affordances import io
from affordances.detect import (
    WITH_BACKREST,
    WITHOUT_BACKREST,
    detect_fit_in_environment,
)

from .real_frames import detected


@pytest.fixture(scope="module")
def sequences_data(real_data):
    path = real_data.parent / "sequences"
    if not (path / "slambook_dining").is_dir():
        pytest.skip("shared/data/sequences is absent")
    return path


def _run(root, dataset, frame_id):
    return detected(root, dataset, frame_id, detect_fit_in_environment)


def _hits(frame, result, min_share=0.5):
    """Per detection, the annotated objects holding at least half the seat's points under
    the fitted body."""
    masks = {o.name: io.object_point_mask(frame, o) for o in frame.objects}
    return [{name for name, m in masks.items() if m[d.seat.rows].mean() >= min_share}
            for d in result.detections]


def _near(box, point, margin_m):
    local = (np.asarray(point, dtype=np.float64) - box.center) @ box.rotation
    return bool(np.all(np.abs(local) <= box.size / 2.0 + margin_m))


def test_tum_office_chairs_with_backrest_at_office_chair_height(real_data):
    _, _, result = _run(real_data, "tum_office", "tum_office_0")
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: True}
    assert all(0.40 <= d.seat.height_m <= 0.60 for d in result.detections)
    # both office chairs; the yellow one's low backrest (0.23 m) holds the lumbar rows
    chairs = [d for d in result.detections if d.affordance == WITH_BACKREST]
    assert len(chairs) == 2
    for chair in chairs:
        assert chair.backrest.support >= 0.5 and chair.backrest.plane_id is None
        assert 0.0 < chair.score <= 1.0


def test_nyu_dining_chairs_with_backrest_nothing_on_the_table(real_data):
    frame, _, result = _run(real_data, "nyu_dining", "nyu_1407")
    hits = _hits(frame, result)
    with_back = [h for d, h in zip(result.detections, hits, strict=True)
                 if d.affordance == WITH_BACKREST]
    assert with_back and all("chairs_all" in h for h in with_back)
    assert not any("table_1" in h for h in hits)


def test_sunrgbd_000004_bench_at_the_bed_end_without_backrest(real_data):
    # the mattress rises behind the bench: the back would lean on a bed's side, whose
    # top goes on behind it (the plane method misses the bench: test_real_data.py)
    frame, _, result = _run(real_data, "sunrgbd_mmdet3d", "sunrgbd_000004")
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: False}
    boxes = {o.name: o.box for o in frame.objects}
    assert result.detections
    for det in result.detections:
        # on the bench (its top merges with the bed rail behind it: within 0.15 m of the
        # annotated box), not on the bed
        assert _near(boxes["ottoman_1"], det.seat.center, 0.15)
        assert not _near(boxes["bed_1"], det.seat.center, 0.0)
    reasons = " ".join(r for d in result.detections for r in d.evidence["back_reasons"])
    assert "the side of a bed" in reasons


@pytest.mark.parametrize("frame_id", ["sunrgbd_000002", "sunrgbd_000003", "sunrgbd_000004"])
def test_sunrgbd_no_seat_on_a_bed_night_stand_or_dresser(real_data, frame_id):
    frame, _, result = _run(real_data, "sunrgbd_mmdet3d", frame_id)
    negatives = {o.name for o in frame.objects if not o.affordances}
    assert any(n.startswith("bed") for n in negatives)
    for det, hit in zip(result.detections, _hits(frame, result), strict=True):
        assert not (hit & negatives), (det.seat.to_dict(), hit)


@pytest.mark.xfail(strict=True, reason="label disagreement: the bench's back would rest on the "
                   "bed's footboard, a panel rising 0.36 m above the bench with a thin top; "
                   "the label says without backrest (see README)")
def test_sunrgbd_000001_bench_without_backrest(real_data):
    _, _, result = _run(real_data, "sunrgbd_mmdet3d", "sunrgbd_000001")
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: False}


@pytest.mark.parametrize("frame_id", ["uw_scene_10", "uw_scene_12"])
def test_uw_armchairs_and_sofa_with_backrest(real_data, frame_id):
    _, _, result = _run(real_data, "uw_scenes", frame_id)
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: True}


def test_uw_scene_without_seats_gives_nothing(real_data):
    _, _, result = _run(real_data, "uw_scenes", "uw_scene_13")
    assert result.detections == ()


def test_pcl_office1_chair_from_behind_with_backrest(real_data):
    _, _, result = _run(real_data, "pcl_office", "office1")
    assert result.affordances[WITH_BACKREST]


@pytest.mark.parametrize("frame_id", ["slambook_1", "slambook_5"])
def test_slatted_dining_chairs_with_backrest(sequences_data, frame_id):
    _, _, result = _run(sequences_data, "slambook_dining", frame_id)
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: True}
    backs = [d.backrest for d in result.detections if d.backrest is not None]
    assert all(-5.0 <= b.recline_deg <= 35.0 for b in backs)
