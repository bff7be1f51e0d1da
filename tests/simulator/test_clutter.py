"""Clutter removal: scene invariants on real MuJoCo scenes, and short rounds against a real service."""

import json

import mujoco
import numpy as np
import pytest

from fuzzygrasp.simulator.clutter import (
    PACKED_PENETRATION_M,
    ClutterConfig,
    ClutterError,
    ClutterScene,
    RoundRecord,
    StepRecord,
    choose_objects,
    summarize,
)
from fuzzygrasp.simulator.objects import discover
from fuzzygrasp.simulator.world import TABLE_EXTENT, TABLE_TOP_Z

pytestmark = pytest.mark.slow

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def builtin():
    return discover("builtin")


@pytest.fixture(scope="module")
def packed(builtin):
    s = ClutterScene(choose_objects(builtin, 5, np.random.default_rng([0, 0, 2])), "packed")
    yield s
    s.close()


@pytest.fixture(scope="module")
def pile(builtin):
    s = ClutterScene(choose_objects(builtin, 5, np.random.default_rng([1, 0, 2])), "pile")
    yield s
    s.close()


def _object_contacts(scene: ClutterScene) -> list[tuple[str, str, float]]:
    m, d = scene.world.model, scene.world.data
    ids = {m.body(b).id: b for b in scene.active}
    out = []
    for i in range(d.ncon):
        c = d.contact[i]
        b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
        if b1 in ids and b2 in ids and b1 != b2:
            out.append((ids[b1], ids[b2], float(c.dist)))
    return out


def _tilt_deg(scene: ClutterScene, body: str) -> float:
    R = scene.world.data.xmat[scene.world.model.body(body).id].reshape(3, 3)
    return float(np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))


def _assert_on_table_at_rest(scene: ClutterScene) -> None:
    d = scene.world.data
    x0, x1, y0, y1 = TABLE_EXTENT
    for b in scene.active:
        p = d.xpos[scene.world.model.body(b).id]
        assert x0 <= p[0] <= x1 and y0 <= p[1] <= y1, (b, p)
        assert TABLE_TOP_Z - 0.005 < p[2] < TABLE_TOP_Z + 0.3, (b, p)
        v = scene.world.model.jnt_dofadr[scene.world.model.body(b).jntadr[0]]
        assert float(np.linalg.norm(d.qvel[v : v + 3])) < 0.1, (b, d.qvel[v : v + 6])  # settled (a mouse may rock)


@pytest.mark.parametrize("seed", SEEDS)
def test_packed_scene_places_upright_objects_without_overlap(packed, seed):
    m, d = packed.world.model, packed.world.data
    placed = packed.generate(np.random.default_rng([seed, 0, 0]))
    assert placed >= 3, "the packed region holds at least three of the built-in objects"
    assert placed == len(packed.active)
    _assert_on_table_at_rest(packed)
    for a, b, dist in _object_contacts(packed):
        assert dist > -2 * PACKED_PENETRATION_M, f"{a} and {b} overlap by {-dist * 1000:.1f} mm"
    assert all(_tilt_deg(packed, b) < 25.0 for b in packed.active), [_tilt_deg(packed, b) for b in packed.active]
    for b in set(packed.bodies) - packed.active:  # left out: parked below the floor, colliding with nothing
        assert d.xpos[m.body(b).id][2] < -2.0


@pytest.mark.parametrize("seed", SEEDS)
def test_pile_scene_leaves_the_objects_on_the_table_and_the_box_gone(pile, seed):
    placed = pile.generate(np.random.default_rng([seed, 0, 0]))
    assert placed >= 3
    _assert_on_table_at_rest(pile)
    d = pile.world.data
    assert d.mocap_pos[0][2] < -10.0, "the box is taken away before the round starts"
    m, box = pile.world.model, pile.world.model.body("pile_box").id
    touching = [c for c in d.contact[: d.ncon] if box in (m.geom_bodyid[c.geom1], m.geom_bodyid[c.geom2])]
    assert not touching, "nothing rests on a wall any more"


def test_a_parked_object_stays_parked_and_collides_with_nothing(packed):
    packed.generate(np.random.default_rng([0, 0, 0]))
    body = sorted(packed.active)[0]
    packed.park(body)
    bid = packed.world.model.body(body).id
    z0 = float(packed.world.data.xpos[bid][2])
    packed.arm.wait(0.5)
    assert body not in packed.active
    assert abs(float(packed.world.data.xpos[bid][2]) - z0) < 1e-6
    geoms = np.flatnonzero(packed.world.model.geom_bodyid == bid)
    assert not packed.world.model.geom_contype[geoms].any() and not packed.world.model.geom_conaffinity[geoms].any()


@pytest.mark.parametrize("kind", ["packed", "pile"])
def test_scenes_are_reproducible_from_the_seed(builtin, kind):
    chosen = choose_objects(builtin, 4, np.random.default_rng([5, 3, 2]))
    assert [o.name for o in chosen] == [o.name for o in choose_objects(builtin, 4, np.random.default_rng([5, 3, 2]))]
    poses = []
    for _ in range(2):
        s = ClutterScene(chosen, kind)
        try:
            s.generate(np.random.default_rng([5, 3, 0]))
            poses.append(s.poses())
        finally:
            s.close()
    assert poses[0] == poses[1]
    assert len(poses[0]) >= 2


def test_choose_objects_draws_distinct_objects_when_the_set_is_large_enough(builtin):
    names = [o.name for o in choose_objects(builtin, 5, np.random.default_rng(0))]
    assert len(set(names)) == 5
    assert len(choose_objects(builtin[:2], 5, np.random.default_rng(0))) == 5  # with replacement


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"scene": "heap"}, "scene"),
        ({"per_round": 0}, "per_round"),
        ({"rounds": 0}, "rounds"),
        ({"planner": "nope"}, "planner"),
        ({"calib_t_m": -1.0}, "calib_error"),
        ({"hold_s": -1.0}, "hold_s"),
    ],
)
def test_bad_settings_name_their_field(kwargs, field):
    with pytest.raises(ClutterError) as e:
        ClutterConfig(**kwargs)
    assert e.value.field == field and field in str(e.value)


def test_summary_counts_attempts_and_excludes_the_ending_no_grasp():
    cfg = ClutterConfig(scene="pile", per_round=3, rounds=2)
    r0 = RoundRecord(0, ("a", "b", "c"), 3)
    r0.steps = [
        StepRecord(0, 0, ("a", "b", "c"), success=True, removed="a", plan_ms=10.0, target="a"),
        StepRecord(0, 1, ("b", "c"), reason="slip", plan_ms=20.0, target="b"),
        StepRecord(0, 2, ("b", "c"), reason="no_grasp", plan_ms=30.0),
    ]
    r0.end = "no_grasp"
    r1 = RoundRecord(1, ("d", "e"), 2, ("f",), out_of_reach=["f"])
    r1.steps = [StepRecord(1, 0, ("d", "e"), reason="ik", target="d"), StepRecord(1, 1, ("d", "e"), reason="ik")]
    r1.end = "failures"
    s = summarize([r0, r1], cfg, {"objects": "x"})
    assert (s["attempts"], s["successes"], s["placed"], s["cleared"]) == (4, 1, 5, 1)
    assert s["gsr"] == 0.25 and s["dr"] == 0.2
    assert s["failures"] == {"ik": 2, "slip": 1}
    assert s["round_ends"] == {"failures": 1, "no_grasp": 1}
    assert s["plan_ms_p50"] == 20.0
    assert s["config"]["planner"] == "fuzzy" and s["round_log"][1]["left_out"] == ["f"]
    # per object: attempts by the object the grasp was on; what each round left, by how it ended
    assert s["attempts_by_object"] == {"a": {"success": 1}, "b": {"slip": 1}, "d": {"ik": 1}, "unknown": {"ik": 1}}
    assert s["left_on_table"] == {"failures": {"d": 1, "e": 1}, "no_grasp": {"b": 1, "c": 1}}
    assert s["out_of_reach"] == 1 and s["round_log"][1]["out_of_reach"] == ["f"]


def test_objects_beyond_the_arms_reach_are_told_apart(packed):
    from fuzzygrasp.simulator.objects import place_object

    packed.generate(np.random.default_rng([0, 0, 0]))
    assert all(packed.in_reach(b) for b in packed.active), "packed objects stand in the placement region"
    m, d = packed.world.model, packed.world.data
    far, near = sorted(packed.active)[:2]
    place_object(m, d, far, 0.97, 0.2, 0.0, TABLE_TOP_Z)  # on the table, beyond the arm's reach
    packed.arm.wait(0.2)
    assert packed.on_table(far) and not packed.in_reach(far) and packed.in_reach(near)
    place_object(m, d, far, 0.68, 0.2, 0.0, TABLE_TOP_Z)  # moved back: checked again
    packed.arm.wait(0.2)
    assert packed.in_reach(far)


# --------------------------------------------------------------------------- against the real service
@pytest.fixture(scope="module")
def service():
    from fuzzygrasp.client.testing import ServiceProcess, ServiceStartError, service_available

    if not service_available():  # pragma: no cover - only while the service package is missing
        pytest.skip("the service extra is not installed")
    try:
        svc = ServiceProcess(workers=1).start(timeout=90)
    except ServiceStartError as exc:
        pytest.fail(f"the service did not start: {exc}")
    yield svc
    assert svc.stop() == 0


def _run(tmp_path, *extra):
    from fuzzygrasp.simulator.__main__ import main

    out, rep = tmp_path / "out.json", tmp_path / "report"
    argv = ["clutter", "--objects", "builtin", "--per-round", "3", "--rounds", "1", "--seed", "4"]
    argv += ["--json", str(out), "--report", str(rep), "--quiet", *extra]
    assert main(argv) == 0
    return json.loads(out.read_text()), rep


def test_a_packed_round_over_zenoh_writes_the_summary_and_the_report(service, tmp_path):
    data, rep = _run(tmp_path, "--service", service.zenoh_url, "--scene", "packed", "--planner", "fuzzy,random")
    assert set(data) == {"fuzzy", "random"}
    for s in data.values():
        assert {"scene", "rounds", "per_round", "attempts", "successes", "gsr", "placed", "cleared", "dr"} <= set(s)
        assert {"failures", "plan_ms_p50", "config"} <= set(s)
        assert s["scene"] == "packed" and s["rounds"] == 1 and s["per_round"] == 3
        assert s["successes"] + sum(s["failures"].values()) == s["attempts"]
        assert 0 < s["placed"] <= 3 and s["cleared"] <= s["placed"]
        assert s["config"]["execution"] == "service_pose" and s["config"]["background"] is True
        (rnd,) = s["round_log"]
        assert rnd["end"] in ("cleared", "no_grasp", "failures", "max_attempts")
        assert all(st["reason"] != "service_error" for st in rnd["steps"]), rnd["steps"]
    assert data["fuzzy"]["plan_ms_p50"] is not None and data["fuzzy"]["attempts"] >= 1
    fuzzy_steps = data["fuzzy"]["round_log"][0]["steps"]
    assert any("tcp_commanded_base" in st for st in fuzzy_steps)
    pictures = sorted((rep / "steps").glob("fuzzy_*.png"))
    assert len(pictures) == len(fuzzy_steps)
    assert (rep / "chart.png").stat().st_size > 1000
    html = (rep / "index.html").read_text()
    assert "VGN" in html and "steps/fuzzy_r00_s00.png" in html
    assert "| packed | fuzzy | yes | 1 |" in (rep / "report.md").read_text()


def test_a_pile_round_over_http_without_the_background_on_its_own_service(tmp_path):
    data, rep = _run(tmp_path, "--start-service", "--scene", "pile", "--transport", "http", "--no-background")
    s = data["fuzzy"]
    assert s["scene"] == "pile" and s["config"]["background"] is False and s["config"]["transport"] == "http"
    assert s["config"]["service"].startswith("http://127.0.0.1:")
    assert s["successes"] + sum(s["failures"].values()) == s["attempts"]
    steps = s["round_log"][0]["steps"]
    assert steps and all(st["reason"] != "service_error" for st in steps), steps
    assert "| pile | fuzzy | no | 1 |" in (rep / "report.md").read_text()


def test_step_picture_draws_the_executed_grasp_and_the_outcome_in_the_key(packed):
    from fuzzygrasp.simulator.clutter_report import step_picture
    from fuzzygrasp.simulator.executor import CameraGrasp
    from fuzzygrasp.simulator.trial import Candidate

    packed.generate(np.random.default_rng([0, 0, 0]))
    rgb, _ = packed.camera.render()
    g = CameraGrasp((0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 1.0), 0.03)
    chosen = Candidate(g, (320.0, 240.0), 0.3, 40.0, 20.0, 0.9, 1, "service")
    other = Candidate(g, (300.0, 260.0), -0.5, 30.0, 15.0, 0.5, 1, "service")
    rec = StepRecord(0, 0, ("x",), [other, chosen], chosen, success=True, removed="x", roi_px=packed.roi_px(), rgb=rgb)
    img = step_picture(rec)
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8
    assert img.shape[1] >= 560 and img.shape[0] > 480, "cropped to the grasps, scaled up, a key under it"
    failed = step_picture(StepRecord(0, 1, ("x",), [other, chosen], None, reason="ik", rgb=rgb))

    def count(im, bgr):
        return int(np.all(im == bgr, axis=2).sum())

    # the key shows both colours once; the executed grasp adds its opening edges (green) and plates (yellow)
    assert count(img, (0, 220, 0)) > count(failed, (0, 220, 0)) + 50, "the executed grasp's opening edges"
    assert count(img, (0, 230, 255)) > count(failed, (0, 230, 255)) + 50, "and its plates"


def test_roi_covers_every_object_on_the_table(packed):
    packed.generate(np.random.default_rng([1, 0, 0]))
    u0, v0, u1, v1 = packed.roi_px()
    assert 0 <= u0 < u1 <= 640 + 200 and 0 <= v0 < v1 <= 480 + 200
    # every object pixel (depth nearer than the empty table by > 5 mm) lies in the box
    rgb, depth = packed.camera.render()
    m, d = packed.world.model, packed.world.data
    saved = d.qpos.copy()
    for b in list(packed.active):
        packed.park(b)
    _, bg = packed.camera.render()
    d.qpos[:] = saved
    mujoco.mj_forward(m, d)
    vs, us = np.nonzero((bg - depth) > 0.005)
    assert len(us) > 100
    assert us.min() >= u0 and us.max() < u1 and vs.min() >= v0 and vs.max() < v1
