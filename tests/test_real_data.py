"""End-to-end runs on the real frames of ``shared/data/real`` (skipped where absent).

What the issue asks and the README promises: the chairs of the TUM office and NYU
dining frames are found as sitting with backrest, the SUN RGB-D bed-end benches as
sitting without backrest, and beds, night stands and dressers give nothing.
"""

import numpy as np
import pytest

from affordances import io
from affordances.detect import (
    WITH_BACKREST,
    WITHOUT_BACKREST,
    detect_in_environment,
)

from .real_frames import detected


def _run(root, dataset, frame_id):
    return detected(root, dataset, frame_id, detect_in_environment)


def _seat_rows(env, det):
    return env.planes[det.seat.plane_id].index


def _hits(frame, env, result, min_share=0.5):
    masks = {o.name: io.object_point_mask(frame, o) for o in frame.objects}
    return [{name for name, m in masks.items() if m[_seat_rows(env, d)].mean() >= min_share}
            for d in result.detections]


def test_tum_office_chairs_afford_sitting_with_backrest(real_data):
    frame, env, result = _run(real_data, "tum_office", "tum_office_0")
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: True}
    chairs = [d for d in result.detections if d.affordance == WITH_BACKREST]
    assert chairs
    for det in result.detections:  # office chair seats are 0.40-0.60 m high
        assert 0.40 <= det.seat.height_m <= 0.60
    # the up estimated from the data agrees with the dataset's floor fit
    ref = np.asarray(frame.extra["up_floor_fit"]["up"])
    assert np.degrees(np.arccos(result.up @ ref / np.linalg.norm(ref))) < 2.0


def test_nyu_dining_chairs_afford_sitting_with_backrest(real_data):
    frame, env, result = _run(real_data, "nyu_dining", "nyu_1407")
    assert result.affordances[WITH_BACKREST]
    hits = _hits(frame, env, result)
    with_back = [h for d, h in zip(result.detections, hits, strict=True)
                 if d.affordance == WITH_BACKREST]
    assert with_back and all("chairs_all" in h for h in with_back)
    assert not any("table_1" in h for h in hits)


@pytest.mark.parametrize("frame_id", ["sunrgbd_000001", "sunrgbd_000002", "sunrgbd_000003",
                                      "sunrgbd_000004"])
def test_sunrgbd_beds_night_stands_and_dressers_give_nothing(real_data, frame_id):
    frame, env, result = _run(real_data, "sunrgbd_mmdet3d", frame_id)
    negatives = {o.name for o in frame.objects if not o.affordances}
    assert any(n.startswith("bed") for n in negatives)
    for det, hit in zip(result.detections, _hits(frame, env, result), strict=True):
        assert not (hit & negatives), (det.seat.to_dict(), hit)


def test_sunrgbd_000001_bed_end_bench_affords_sitting_without_backrest(real_data):
    frame, env, result = _run(real_data, "sunrgbd_mmdet3d", "sunrgbd_000001")
    assert result.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: False}
    on_bench = [d for d, h in zip(result.detections, _hits(frame, env, result), strict=True)
                if "ottoman_1" in h]
    assert on_bench and all(d.affordance == WITHOUT_BACKREST for d in on_bench)
    assert all(0.50 <= d.seat.height_m <= 0.65 for d in on_bench)


@pytest.mark.xfail(strict=True, reason="known miss: the bench top merges with the coplanar bed "
                   "rail it touches into a 0.73 m deep plane, deeper than D_max x thigh length "
                   "(0.69 m); see README, 'What does not work yet'")
def test_sunrgbd_000004_bed_end_bench_affords_sitting_without_backrest(real_data):
    frame, env, result = _run(real_data, "sunrgbd_mmdet3d", "sunrgbd_000004")
    hits = _hits(frame, env, result)
    assert any("ottoman_1" in h for h in hits)


@pytest.mark.xfail(strict=True, reason="known miss: office1's swivel chair is seen from behind, "
                   "its seat all but hidden by the backrest; the detector sits on two storage "
                   "boxes on the right instead (see README)")
def test_pcl_office1_chair_affords_sitting_with_backrest(real_data):
    frame, env, result = _run(real_data, "pcl_office", "office1")
    assert result.affordances[WITH_BACKREST]
