"""The body fit on rendered furniture: seats and backrests decided by the posed body.

Each scene is one virtual Kinect view (noise included) of procedural furniture, so free
and unknown space come from real sensor rays, as on a depth camera.
"""

import numpy as np
import pytest

from affordances.agent import load_body
from affordances.detect import (
    WITH_BACKREST,
    WITHOUT_BACKREST,
    build_environment,
    detect_fit_in_environment,
    detect_in_environment,
)
from affordances.models import (
    ROW_FREE,
    ROW_SUPPORTED,
    ROW_UNKNOWN,
    AffordanceParams,
    FitParams,
    pose_template,
    seat_candidates,
)
from affordances.models._fit import (
    _fill_gaps,
    _held,
    _masked_quantiles,
    _placements,
    _row_width,
    _RowMemo,
)
from affordances.models._support import SeatCandidate
from affordances.synth import CATALOG, Wall

from .. import scenes

BODY = load_body("adult-50")
PARAMS = AffordanceParams()


def _fit(placed, eye, target=(0.0, 0.0, 0.4), walls=(), seed=0):
    cloud, up, cam2world = scenes.rendered(placed, eye, target, walls=walls, seed=seed)
    env = build_environment(cloud, up=up)
    return env, detect_fit_in_environment(env, PARAMS, BODY), cam2world


def _world(cam2world, p_cloud):
    return cam2world[:3, :3] @ p_cloud + cam2world[:3, 3]


def _near(det, cam2world, xy, tol=0.35):
    seat = _world(cam2world, det.seat.center)
    return np.hypot(seat[0] - xy[0], seat[1] - xy[1]) < tol


def test_pose_template_puts_the_seat_at_popliteal_height_and_the_back_on_the_buttocks():
    t = pose_template(BODY, 90, 90, 0)
    d = BODY.dimensions
    assert t.seat_height_m == pytest.approx(d.popliteal_height_m, abs=0.01)
    assert t.sites["back_lower"][0] == pytest.approx(t.sites["buttock_rear"][0], abs=1e-6)
    leaning = pose_template(BODY, 90, 90, 0, 20.0)
    # reclining turns the back about the hips: the shoulder blades move back, the seat stays
    assert leaning.sites["back_upper"][0] < t.sites["back_upper"][0] - 0.1
    assert leaning.seat_z_m == t.seat_z_m
    caps = {c.name: c for c in t.capsules}
    trunk = caps["trunk_l"]
    assert trunk.start[0] - trunk.radius_m == pytest.approx(t.sites["buttock_rear"][0], abs=1e-6)


def test_a_back_held_on_one_edge_only_is_not_held_and_slat_gaps_are_filled():
    contact = np.zeros((4, 5), dtype=bool)
    contact[0, 2] = True              # the middle
    contact[1, [0, 4]] = True         # both sides
    contact[2, 0] = True              # one edge only: a surface at an angle
    assert _held(contact).tolist() == [True, True, False, False]
    rows = np.array([ROW_SUPPORTED, ROW_FREE, ROW_SUPPORTED, ROW_FREE, ROW_FREE, ROW_UNKNOWN,
                     ROW_SUPPORTED])
    filled = _fill_gaps(rows, gap_m=0.12, length_m=0.6)  # rows 0.1 m apart
    assert filled.tolist() == [ROW_SUPPORTED] * 3 + [ROW_FREE, ROW_FREE, ROW_UNKNOWN,
                                                     ROW_SUPPORTED]


def test_masked_quantiles_are_numpys_quantiles_of_each_subset_to_the_bit():
    # the placements along a facing come from these: they must not move
    rng = np.random.default_rng(3)
    for trial in range(300):
        n = int(rng.integers(1, 300))
        values = rng.normal(size=n) if trial % 2 else np.round(rng.normal(size=n), 1)
        masks = rng.random((int(rng.integers(1, 6)), n)) < rng.random()
        hi, lo = _masked_quantiles(values, masks, (0.98, 0.02))
        for i, m in enumerate(masks):
            if not m.any():
                assert np.isnan(hi[i]) and np.isnan(lo[i])
                continue
            assert (hi[i], lo[i]) == tuple(np.quantile(values[m], [0.98, 0.02]))


def test_the_back_option_is_the_first_best_of_all_placements_and_reclines():
    from affordances.models import FitParams
    from affordances.models._fit import _back_option, _squareness

    fit = FitParams()
    reclines = np.arange(0.0, 30.1, 5.0)
    rng = np.random.default_rng(4)
    for _trial in range(40):
        found = []
        for _ in range(int(rng.integers(1, 12))):
            gaps = rng.uniform(0.0, 0.06, (len(reclines), 10, 5)).astype(np.float32)
            found.append({"free": rng.random(len(reclines)) < 0.6, "gaps": gaps,
                          "contacts": gaps <= 0.03, "score": float(rng.integers(0, 3)),
                          "recline_index": 0})
        # the rule written out: nearly the most rows held, then squarest, least reclined,
        # most rows, best score, first found
        options = []
        for e in found:
            for k in np.flatnonzero(e["free"]):
                held = _held(e["contacts"][k])
                if reclines[k] > fit.upright_deg and not held[5:].any():
                    continue
                if held.any():
                    sq = float(_squareness(e["contacts"][k][None], e["gaps"][k][None],
                                           held[None])[0])
                    options.append((int(held.sum()), sq, -reclines[k], e["score"], e, k))
        e, k = _back_option(found, reclines, fit)
        if not options:
            assert e is found[0] and k == 0
            continue
        most = max(o[0] for o in options)
        *_, e_ref, k_ref = max((o for o in options if o[0] >= most - 2),
                               key=lambda o: (o[1], o[2], o[0], o[3]))
        assert e is e_ref and k == k_ref


def test_seat_candidates_join_cushions_at_one_height_and_keep_a_table_apart():
    rng = np.random.default_rng(0)
    from affordances.geometry import make_plane

    pts = np.concatenate([scenes.noisy_rect(rng, (0, 0.6), (0, 0.5), 0.42, 3000),
                          scenes.noisy_rect(rng, (0.62, 1.2), (0, 0.5), 0.44, 3000),
                          scenes.noisy_rect(rng, (2.0, 2.6), (0, 0.5), 0.43, 3000),
                          scenes.noisy_rect(rng, (0, 1.0), (1.5, 2.3), 0.75, 3000)])
    planes = [make_plane(pts[i * 3000:(i + 1) * 3000], np.arange(i * 3000, (i + 1) * 3000))
              for i in range(4)]
    cands = seat_candidates(planes, pts, (0.2, 0.6))
    assert [c.plane_ids for c in cands] == [(0, 1), (2,)]
    assert cands[0].height_m == pytest.approx(0.43, abs=0.015)


def test_low_back_chair_holds_the_back_where_the_plane_rule_sees_no_backrest():
    rng = np.random.default_rng(4)
    chair = CATALOG["low_back_chair"](rng, backrest_height_m=0.28, seat_height_m=0.46)
    wall = Wall((-2.0, -3.0), (-2.0, 3.0), 2.5)  # far behind: the sensor sees past the back
    env, res, c2w = _fit([(chair, (0.0, 0.0, 0.0))], eye=(2.0, 0.3, 1.3), walls=(wall,))
    assert res.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: True}
    (det,) = res.detections
    assert det.seat.height_m == pytest.approx(0.46, abs=0.03)
    # the paper's rule wants a backrest 0.29 m tall (D_min x back height): not this one
    planes = detect_in_environment(env, PARAMS, BODY)
    assert not planes.affordances[WITH_BACKREST]
    # the backrest holds the lumbar part of the back; above it the sensor sees through
    ev = det.evidence
    assert ev["back_support"] >= PARAMS.d_min and "free" in ev["back_rows"]
    assert ev["back_rows"][0] == "supported"
    # the agent faces away from the backrest (the chair's front is +x) with feet on the floor
    facing = c2w[:3, :3] @ det.agent_pose.facing
    assert facing[0] > 0.9
    heel = _world(c2w, det.agent_pose.joints["heel_l"])
    assert heel[2] == pytest.approx(0.0, abs=0.03)
    assert 0.0 <= det.score <= 1.0 and det.volumes


def test_slatted_backrest_is_a_backrest():
    rng = np.random.default_rng(5)
    chair = CATALOG["kitchen_chair"](rng)  # three horizontal slats with gaps between
    _, res, _ = _fit([(chair, (0.0, 0.0, 0.0))], eye=(2.2, -0.6, 1.3))
    assert res.affordances[WITH_BACKREST]
    assert res.detections[0].backrest.support >= PARAMS.d_min


def test_reclined_office_chair_is_leaned_on_at_its_recline():
    rng = np.random.default_rng(3)
    chair = CATALOG["office_chair"](rng, recline_deg=15.0)
    _, res, _ = _fit([(chair, (0.0, 0.0, 0.0))], eye=(2.0, 0.8, 1.3))
    backed = [d for d in res.detections if d.affordance == WITH_BACKREST]
    assert backed
    assert 5.0 <= backed[0].backrest.recline_deg <= PARAMS.gamma_deg


def test_backrest_cut_by_the_image_border_still_holds_the_back():
    rng = np.random.default_rng(6)
    chair = CATALOG["dining_chair"](rng, seat_height_m=0.46, backrest_height_m=0.48)
    # a low camera close by, looking down: the backrest's upper part leaves the image
    _, res, c2w = _fit([(chair, (0.0, 0.0, 0.0))], eye=(1.1, 0.0, 1.0),
                       target=(0.0, 0.0, 0.1))
    assert res.affordances[WITH_BACKREST]
    det = next(d for d in res.detections if d.affordance == WITH_BACKREST)
    assert "unknown" in det.evidence["back_rows"]   # out of view, left out of the fraction
    assert det.evidence["back_observed"] < 1.0


def test_wall_behind_a_stool_is_not_a_backrest():
    rng = np.random.default_rng(7)
    stool = CATALOG["square_stool"](rng, seat_height_m=0.47)
    wall = Wall((-0.3, -2.0), (-0.3, 2.0), 2.5)      # 0.1 m behind the stool's rear edge
    _, res, _ = _fit([(stool, (0.0, 0.0, 0.0))], eye=(2.0, 0.4, 1.3), walls=(wall,))
    assert res.affordances == {WITHOUT_BACKREST: True, WITH_BACKREST: False}
    assert any("a wall, not a backrest" in r or "too wide" in r
               for r in res.detections[0].evidence["back_reasons"])


def test_sofa_behind_a_coffee_table_is_leaned_on_and_the_table_lends_it_no_backrest():
    rng = np.random.default_rng(8)
    sofa = CATALOG["sofa"](rng)
    table = CATALOG["coffee_table"](rng, top_height_m=0.42, top_width_m=1.1, top_depth_m=0.55,
                                    lower_shelf=False)
    placed = [(sofa, (0.0, 0.0, 0.0)), (table, (1.45, 0.0, 90.0))]
    env, res, c2w = _fit(placed, eye=(3.2, 0.5, 1.4))
    on_sofa = [d for d in res.detections if _near(d, c2w, (0.0, 0.0), tol=1.0)]
    assert any(d.affordance == WITH_BACKREST for d in on_sofa)
    # the bare table top is at seat height and a body fits on it: a seat to geometry (a
    # coffee table by convention, a known limit); the sofa 0.35 m behind is out of reach
    on_table = [d for d in res.detections if _near(d, c2w, (1.45, 0.0), tol=0.45)]
    assert all(d.affordance == WITHOUT_BACKREST for d in on_table)


def test_a_coffee_table_covered_with_things_is_no_seat():
    rng = np.random.default_rng(8)
    table = CATALOG["coffee_table"](rng, top_height_m=0.42, top_width_m=1.1, top_depth_m=0.55,
                                    lower_shelf=False)
    # the table's 1.1 m run along x (it is turned by 90 deg): two cartons along it
    things = [(CATALOG["moving_box"](rng, preset=None, style="carton", size_x_m=0.5,
                                     size_y_m=0.45, height_m=0.3), (x, 0.0, 0.0, 0.42))
              for x in (1.2, 1.72)]
    _, res, c2w = _fit([(table, (1.45, 0.0, 90.0))] + things, eye=(3.0, 0.6, 1.4),
                       target=(1.45, 0.0, 0.4))
    assert not [d for d in res.detections if _near(d, c2w, (1.45, 0.0), tol=0.45)]


def test_bed_gives_no_seat_and_its_edge_is_too_deep():
    rng = np.random.default_rng(9)
    bed = CATALOG["bed"](rng, mattress_top_m=0.5)  # at seat height
    _, res, _ = _fit([(bed, (0.0, 0.0, 0.0))], eye=(2.6, 1.0, 1.4))
    assert not res.affordances[WITHOUT_BACKREST]
    reasons = " ".join(" ".join(r.reasons) for r in res.reports)
    assert "too deep" in reasons or "no room for the body" in reasons


def test_no_capsule_of_a_fitted_body_lies_in_the_scene():
    rng = np.random.default_rng(10)
    chair = CATALOG["dining_chair"](rng)
    env, res, c2w = _fit([(chair, (0.0, 0.0, 0.0))], eye=(2.0, -0.5, 1.3))
    pts_world = env.points_world[env.cloud.valid_index]
    w2c = env.ground.world2cloud
    fit = FitParams()
    assert res.detections
    for det in res.detections:
        seat_h = det.seat.height_m
        for cap in det.volumes:
            if cap.group == "arm":
                continue
            t = np.linspace(0, 1, 12)[:, None]
            axis_cloud = cap.start * (1 - t) + cap.end * t
            axis = (axis_cloud - w2c[:3, 3]) @ w2c[:3, :3]  # into the world frame
            near = pts_world[np.all(np.abs(pts_world - axis.mean(axis=0)) < 0.8, axis=1)]
            if cap.group in ("buttocks", "thigh"):
                # they rest on the seat: its surface below them holds them
                near = near[near[:, 2] > seat_h + fit.seat_band_m[1] + 0.02]
                tol = fit.tol_seat_m
            else:
                tol = fit.tol_legs_m if cap.group in ("shank", "foot") else fit.tol_trunk_m
            if not len(near):
                continue
            d = np.min(np.linalg.norm(near[None] - axis[:, None], axis=2))
            assert d >= cap.radius_m - tol - 0.03, cap.name


def test_night_stand_beside_a_bed_only_faces_the_room():
    rng = np.random.default_rng(11)
    bed = CATALOG["bed"](rng, mattress_top_m=0.5)             # 2.12 m along x, 1.76 m wide
    stand = CATALOG["night_stand"](rng, top_height_m=0.5)
    wall = Wall((-1.09, -3.0), (-1.09, 3.0), 2.5)             # behind the headboard
    xy = (-1.07 + 0.25, 0.88 + 0.05 + 0.24)                   # against the wall, by the bed
    env, res, c2w = _fit([(bed, (0.0, 0.0, 0.0)), (stand, (*xy, 0.0))],
                         eye=(2.4, 2.2, 1.4), target=(-0.4, 0.8, 0.4), walls=(wall,))
    # the bed: its mattress goes on behind every place on it
    assert not [d for d in res.detections if _near(d, c2w, (0.0, 0.0), tol=0.8)]
    # the night stand is a physical seat (labelled a negative by convention, a known
    # limit), but only facing the room: the wall is behind it, the bed beside it
    on_stand = [d for d in res.detections if _near(d, c2w, xy, tol=0.3)]
    assert on_stand
    for det in on_stand:
        facing = c2w[:3, :3] @ det.agent_pose.facing
        assert facing[0] > 0.7, facing


def test_a_sweep_over_parameters_reuses_the_seats_neighbourhood_and_decides_the_same():
    # the neighbourhood (points, distance field, support maps) depends on no parameter
    # of the paper's: kept in env.cache, a second parameter set fits exactly as a fresh run
    rng = np.random.default_rng(4)
    chair = CATALOG["low_back_chair"](rng, backrest_height_m=0.28, seat_height_m=0.46)
    wall = Wall((-2.0, -3.0), (-2.0, 3.0), 2.5)
    env, first, _ = _fit([(chair, (0.0, 0.0, 0.0))], eye=(2.0, 0.3, 1.3), walls=(wall,))
    kept = [k for k in env.cache if isinstance(k, tuple) and k[0] == "fit-neighbourhood"]
    assert len(kept) >= 1 and "fit-index" in env.cache
    # and each placement's legs stage, per leg pose, over the seat's placements: the first
    # set below shares alpha and beta with the default, so it looks its placements up
    legs = [k for k in env.cache if isinstance(k, tuple) and k[0] == "fit-legs"]
    assert legs and all(env.cache[k].done.sum() > 1 for k in legs)
    assert [k for k in env.cache if isinstance(k, tuple) and k[0] == "fit-placements"]
    for other in (AffordanceParams(gamma_deg=10.0, d_min=0.6, d_max=1.2),
                  AffordanceParams(alpha_deg=20.0, beta_deg=20.0, d_max=1.2)):
        again = detect_fit_in_environment(env, other, BODY).to_dict()
        fresh_env = build_environment(env.cloud, up=env.ground.up)
        fresh = detect_fit_in_environment(fresh_env, other, BODY).to_dict()
        for d in (again, fresh):
            d.pop("timings_ms", None)
        assert again == fresh
    assert first.affordances[WITH_BACKREST]


def test_a_parameter_set_tries_the_placements_its_d_max_allows_and_counts_the_deep_strips():
    # a 1.9 m x 0.8 m mattress: across it (0.8 m) a strip is shallow, along it deep
    rng = np.random.default_rng(0)
    xy = rng.uniform((-0.95, -0.4), (0.95, 0.4), size=(4000, 2))
    pts = np.c_[xy, np.full(len(xy), 0.45)]
    cand = SeatCandidate((0,), np.arange(len(pts)), pts, 0.45,
                         np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]))
    d = BODY.dimensions
    L_bp, hb = d.buttock_popliteal_length_m, d.hip_breadth_sitting_m
    every = _placements(cand, FitParams(), PARAMS.knee_slack_m, (), L_bp, hb)
    assert np.all(every.depth > 0.7) and every.depth.max() > 1.8
    for d_max in (1.1, 2.0, 5.0):
        p = PARAMS.replace(d_max=d_max)
        idx, too_deep = every.select(p, L_bp, hb)
        assert np.all(every.depth[idx] <= d_max * L_bp)
        assert len(idx) == int((every.depth <= d_max * L_bp).sum())
        assert too_deep == int((every.strip_depth > d_max * L_bp).sum())
    assert every.select(PARAMS.replace(d_max=1.1), L_bp, hb)[1] > 0
    assert every.select(PARAMS.replace(d_max=5.0), L_bp, hb)[1] == 0
    # one seat only (no sofa): a facing across which the seat is wider than D_max hip
    # breadths is not tried
    single = PARAMS.replace(multi_seat=False, d_max=4.0)
    idx, _ = every.select(single, L_bp, hb)
    assert len(idx) and np.all(every.width[idx] <= 4.0 * hb)
    assert len(idx) < len(every.angle)


def test_a_row_memo_computes_each_placement_once_and_gives_it_back_in_the_asked_order():
    calls = []

    def compute(rows, at):
        calls.append(at[rows].tolist())
        return at[rows] * 10, np.c_[at[rows], -at[rows]]

    memo = _RowMemo(8)
    a = np.array([5, 1, 3])
    first = memo.get(a, lambda rows: compute(rows, a))
    b = np.array([3, 0, 5, 7])
    again = memo.get(b, lambda rows: compute(rows, b))
    assert calls == [[5, 1, 3], [0, 7]]
    assert first[0].tolist() == [50, 10, 30] and again[0].tolist() == [30, 0, 50, 70]
    assert again[1].tolist() == [[3, -3], [0, 0], [5, -5], [7, -7]]
    assert memo.get(b, lambda rows: compute(rows, b))[0].tolist() == [30, 0, 50, 70]
    assert len(calls) == 2


def test_row_width_closes_and_labels_each_row_as_ndimage_does():
    from scipy import ndimage

    def reference(comp, rows, cols):
        widths = []
        for i in np.unique(rows):
            line = comp[i] | ndimage.binary_closing(comp[i], structure=np.ones(3, dtype=bool))
            lab, _ = ndimage.label(line)
            ids = {int(v) for v in lab[cols[rows == i]] if v}
            if ids:
                widths.append(max(int((lab == k).sum()) for k in ids))
        if not widths:
            jj = np.nonzero(comp)[1]
            return int(jj.max() - jj.min() + 1)
        return float(np.median(widths))

    rng = np.random.default_rng(1)
    for _ in range(500):
        h, w = rng.integers(1, 12), rng.integers(1, 15)
        comp = rng.random((h, w)) < rng.uniform(0.2, 0.9)
        if not comp.any():
            continue
        n = rng.integers(1, 20)
        rows, cols = rng.integers(0, h, n), rng.integers(0, w, n)
        got, want = _row_width(comp, rows, cols), reference(comp, rows, cols)
        assert got == want and type(got) is type(want)
    # a gap of two cells is bridged, one of three is not
    comp = np.array([[1, 0, 0, 1, 1, 0, 0, 0, 1]], dtype=bool)
    assert _row_width(comp, np.array([0]), np.array([0])) == 5.0
