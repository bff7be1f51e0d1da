"""The rectangle metric, the dataset readers and the real-data evaluation (service.datasets / service.evaluate)."""

from __future__ import annotations

import collections
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from fuzzygrasp.service.planner.types import GraspRectangle
from fuzzygrasp.service.tools import evaluate as ev
from fuzzygrasp.service.tools.datasets import (
    DatasetError,
    angle_diff_deg,
    load_cornell,
    load_jacquard,
    range_to_z,
    read_cornell_rects,
    read_jacquard_grasps,
    rect_correct,
    rect_from_corners,
    rect_iou,
    split_halves,
    split_key,
)

DATA = Path(__file__).resolve().parents[3].parent / "shared" / "data"


def corners(cx, cy, w, h, ang_deg):
    return GraspRectangle((cx, cy), math.radians(ang_deg), w, h).corners_px()


# --- the metric --------------------------------------------------------------------------------------


def test_identical_is_correct():
    r = corners(100, 100, 40, 20, 10)
    ok, iou, da = rect_correct(r, [r])
    assert ok and iou == pytest.approx(1.0, abs=1e-6) and da == pytest.approx(0.0, abs=1e-9)


def test_angle_30_or_more_is_wrong():
    g = corners(100, 100, 40, 20, 0)
    assert not rect_correct(corners(100, 100, 40, 20, 31), [g])[0]
    assert not rect_correct(corners(100, 100, 40, 20, 30), [g])[0]  # "less than 30"
    assert rect_correct(corners(100, 100, 40, 20, 29), [g])[0]


def test_angle_wraparound():
    assert angle_diff_deg(179, 1) == pytest.approx(2)
    assert angle_diff_deg(-89, 89) == pytest.approx(2)
    assert angle_diff_deg(0, 90) == pytest.approx(90)
    g = corners(100, 100, 40, 20, 179)
    assert rect_correct(corners(100, 100, 40, 20, 1), [g])[0]


def test_corner_order_reversed_is_same_angle():
    g = corners(100, 100, 40, 20, 20)
    rev = g[[2, 3, 0, 1]]  # p0->p1 reversed: the same opening line, 180 deg off
    assert rect_correct(rev, [g])[0]


def test_disjoint_is_wrong():
    g = corners(100, 100, 40, 20, 0)
    ok, iou, _ = rect_correct(corners(300, 100, 40, 20, 0), [g])
    assert not ok and iou == 0.0


def test_iou_known_overlaps():
    a = corners(0, 0, 20, 10, 0)
    assert rect_iou(a, corners(10, 0, 20, 10, 0)) == pytest.approx(1 / 3, abs=1e-4)  # half overlap: 100 / 300
    assert rect_iou(a, corners(0, 0, 10, 10, 0)) == pytest.approx(0.5, abs=1e-4)  # contained: 100 / 200
    sq = corners(0, 0, 10, 10, 0)
    # a square and itself turned 45 deg: intersection is a regular octagon of side 10(sqrt2-1) -> 2(1+sqrt2)s^2
    s = 10 * (math.sqrt(2) - 1)
    inter = 2 * (1 + math.sqrt(2)) * s * s
    assert rect_iou(sq, corners(0, 0, 10, 10, 45)) == pytest.approx(inter / (200 - inter), abs=1e-4)
    # winding order does not matter
    assert rect_iou(a[::-1], corners(10, 0, 20, 10, 0)) == pytest.approx(1 / 3, abs=1e-4)


def test_iou_threshold_and_any_gt():
    g1 = corners(0, 0, 20, 10, 0)
    g2 = corners(200, 200, 20, 10, 0)
    p = corners(12, 0, 20, 10, 0)  # overlap 8/20 -> IoU = 80 / 320 = 0.25, not > 0.25
    assert rect_iou(p, g1) == pytest.approx(0.25, abs=1e-4)
    assert not rect_correct(p, [g1, g2])[0]
    p2 = corners(11, 0, 20, 10, 0)  # IoU 90 / 310 > 0.25
    assert rect_correct(p2, [g2, g1])[0]
    assert not rect_correct(p2, [])[0]


def test_rect_from_corners_roundtrip():
    r = GraspRectangle((50.0, 60.0), math.radians(-35), 30.0, 12.0)
    back = rect_from_corners(r.corners_px())
    assert back.center_px == pytest.approx(r.center_px)
    assert back.width_px == pytest.approx(30.0) and back.height_px == pytest.approx(12.0)
    assert angle_diff_deg(math.degrees(back.angle_rad), -35) < 1e-6


# --- readers on tiny files made here -------------------------------------------------------------------


def _write_cornell(tmp: Path, n="0007"):
    h, w = 48, 64
    rgb = np.full((h, w, 3), 230, np.uint8)
    rgb[20:30, 25:40] = (0, 0, 200)  # BGR red on disk
    cv2.imwrite(str(tmp / f"pcd{n}r.png"), rgb)
    fx = 50.0
    u, v = np.meshgrid(np.arange(w) - 32.0, np.arange(h) - 24.0)
    z = np.full((h, w), 1.0, np.float32)
    rng_m = (z * np.sqrt(1 + (u / fx) ** 2 + (v / fx) ** 2)).astype(np.float32)
    cv2.imwrite(str(tmp / f"pcd{n}d.tiff"), rng_m)
    (tmp / f"pcd{n}cpos.txt").write_text(
        "10 10\n30 10\n30 20\n10 20\n"  # a good rectangle
        "NaN NaN\n5 5\n6 6\n7 7\n"  # one with NaN: skipped
        "40 30\n50 30\n50 40\n40 40\n"
    )
    return fx


def test_cornell_reader(tmp_path):
    fx = _write_cornell(tmp_path)
    s = load_cornell(tmp_path / "pcd0007r.png", fx=fx, cx=32.0, cy=24.0)
    assert s.name == "pcd0007"
    assert s.frame.rgb.shape == (48, 64, 3) and tuple(s.frame.rgb[25, 30]) == (200, 0, 0)  # RGB order
    np.testing.assert_allclose(s.frame.depth_m, 1.0, atol=1e-5)  # range converted to z
    assert len(s.gt_corners) == 2
    np.testing.assert_allclose(s.gt_corners[0], [[10, 10], [30, 10], [30, 20], [10, 20]])
    assert s.intrinsics.fx == fx and s.intrinsics.width == 64


def test_cornell_reader_errors(tmp_path):
    _write_cornell(tmp_path)
    (tmp_path / "pcd0007cpos.txt").write_text("1 2\n3 4\n5 6\n")
    with pytest.raises(DatasetError, match="multiple of 4"):
        read_cornell_rects(tmp_path / "pcd0007cpos.txt")
    (tmp_path / "pcd0007cpos.txt").write_text("1 2 3\n")
    with pytest.raises(DatasetError, match="expected"):
        read_cornell_rects(tmp_path / "pcd0007cpos.txt")
    (tmp_path / "pcd0007d.tiff").unlink()
    with pytest.raises(DatasetError, match="depth"):
        load_cornell(tmp_path / "pcd0007r.png")
    with pytest.raises(DatasetError):
        load_cornell(tmp_path / "notcornell.png")


def test_range_to_z_centre_and_corner():
    r = np.full((5, 5), 2.0, np.float32)
    z = range_to_z(r, 2.0, 2.0, 2.0, 2.0)
    assert z[2, 2] == pytest.approx(2.0)
    assert z[0, 0] == pytest.approx(2.0 / math.sqrt(1 + 1 + 1))


def test_jacquard_reader(tmp_path):
    h = w = 32
    base = tmp_path / "sc" / "3_abc"
    base.parent.mkdir()
    cv2.imwrite(f"{base}_RGB.png", np.full((h, w, 3), 128, np.uint8))
    z = np.full((h, w), 1.5, np.float32)
    cv2.imwrite(f"{base}_perfect_depth.tiff", z)
    zs = z.copy()
    zs[0, :4] = -1
    cv2.imwrite(f"{base}_stereo_depth.tiff", zs)
    m = np.zeros((h, w), np.uint8)
    m[10:20, 10:20] = 255
    cv2.imwrite(f"{base}_mask.png", m)
    Path(f"{base}_grasps.txt").write_text("16;16;90;10;4\n16;16;0;10;4\n\n")
    s = load_jacquard(Path(f"{base}_RGB.png"), depth="stereo", focal_px=100.0, with_mask=True)
    assert s.name == "3_abc" and np.isnan(s.frame.depth_m[0, 0]) and s.frame.depth_m[5, 5] == pytest.approx(1.5)
    assert s.true_mask.dtype == bool and s.true_mask.sum() == 100
    g = s.gt_corners[0]  # theta = 90: the opening runs along v (image rows), either sense
    assert np.allclose(np.abs(g[1] - g[0]), [0, 10], atol=1e-9) and np.allclose(np.abs(g[2] - g[1]), [4, 0], atol=1e-9)
    assert np.allclose(g.mean(axis=0), [16, 16])
    assert np.allclose(s.gt_corners[1][1] - s.gt_corners[1][0], [10, 0])
    assert s.intrinsics.fx == 100.0 and s.intrinsics.cx == pytest.approx(15.5)
    Path(f"{base}_grasps.txt").write_text("1;2;3\n")
    with pytest.raises(DatasetError, match="x;y;theta;w;h"):
        read_jacquard_grasps(Path(f"{base}_grasps.txt"))
    with pytest.raises(DatasetError):
        load_jacquard(Path(f"{base}_RGB.png"), depth="noisy")


def test_cli_on_tiny_cornell(tmp_path, capsys):
    """The whole CLI on a made-up Cornell folder: a box on a board, one frame."""
    h, w, fx = 120, 160, 150.0
    cx, cy = 80.0, 60.0
    rgb = np.full((h, w, 3), 235, np.uint8)
    z = np.full((h, w), 0.8, np.float32)
    rgb[50:70, 60:100] = (30, 30, 30)
    z[50:70, 60:100] = 0.76
    u, v = np.meshgrid(np.arange(w) - cx, np.arange(h) - cy)
    cv2.imwrite(str(tmp_path / "pcd0001r.png"), rgb)
    cv2.imwrite(str(tmp_path / "pcd0001d.tiff"), (z * np.sqrt(1 + (u / fx) ** 2 + (v / fx) ** 2)).astype(np.float32))
    # ground truth: across the box's 20 px short side at its centre (opening along v)
    (tmp_path / "pcd0001cpos.txt").write_text("80 48\n80 72\n70 72\n70 48\n")
    out = tmp_path / "r.json"
    rc = ev.main(
        [
            "cornell",
            str(tmp_path),
            "--json",
            str(out),
            "--fx",
            str(fx),
            "--cx",
            str(cx),
            "--cy",
            str(cy),
            "--overlays",
            str(tmp_path / "ov"),
        ]
    )
    assert rc == 0
    rep = json.loads(out.read_text())
    assert rep["dataset"] == "cornell" and rep["n"] == 1 and len(rep["per_frame"]) == 1
    assert rep["accuracy"] == rep["correct"] / rep["n"]
    assert rep["per_frame"][0]["n_objects"] == 1
    assert rep["correct"] == 1  # a plain box: the top grasp closes across its short side
    assert (tmp_path / "ov" / "pcd0001.png").exists()
    assert "image-wise accuracy" in capsys.readouterr().out
    assert rep["finger_depth_m"] == ev.DEFAULT_FINGER_DEPTH_M["cornell"] == 0.04
    assert rep["per_frame"][0]["rect"]["height_px"] >= 0.04 * fx / 0.8 - 1e-6  # plates 4 cm long at the box's depth


def test_cli_gripper_options_reach_the_report(tmp_path):
    _write_cornell(tmp_path)
    out = tmp_path / "r.json"
    assert (
        ev.main(
            [
                "cornell",
                str(tmp_path),
                "--json",
                str(out),
                "--fx",
                "50",
                "--cx",
                "32",
                "--cy",
                "24",
                "--finger-depth",
                "0.07",
                "--plate-length",
                "0.03",
            ]
        )
        == 0
    )
    rep = json.loads(out.read_text())
    assert rep["finger_depth_m"] == 0.07 and rep["plate_length_m"] == 0.03
    assert ev.DEFAULT_FINGER_DEPTH_M["jacquard"] == pytest.approx(0.04 * 0.27 / 0.085, abs=1e-3)
    assert rep["clearance_m"] == 0.0


def test_cli_rejects_a_bad_gripper(tmp_path, capsys):
    _write_cornell(tmp_path)
    rc = ev.main(["cornell", str(tmp_path), "--json", str(tmp_path / "r.json"), "--clearance", "-0.01"])
    assert rc == 2 and "gripper.clearance_m" in capsys.readouterr().err


def test_cli_rejects_true_mask_on_cornell(tmp_path):
    _write_cornell(tmp_path)
    assert ev.main(["cornell", str(tmp_path), "--json", str(tmp_path / "x.json"), "--diagnostic-true-mask"]) == 2


# --- the tuning / held-out split and the seeds -------------------------------------------------------------


def test_split_halves_are_a_deterministic_balanced_partition():
    names = [f"pcd{n:04d}" for n in range(100, 150)]
    h = split_halves("cornell", names)
    assert set(h) == set(names) and set(h.values()) == {"A", "B"}
    assert sum(v == "A" for v in h.values()) == 25
    assert split_halves("cornell", list(reversed(names))) == h  # the order of the frames does not matter
    odd = split_halves("cornell", names[:7])
    assert sum(v == "A" for v in odd.values()) == 4


def test_jacquard_halves_hold_each_object_whole():
    objs = ["1a9f", "1d78", "2206", "244c", "2f48"]
    names = [f"{i}_{o}" for o in objs for i in range(4 + len(o) % 2)]
    h = split_halves("jacquard", names)
    for o in objs:
        assert len({h[n] for n in names if n.endswith("_" + o)}) == 1  # an object is never in both halves
    assert sorted(collections.Counter(h[f"0_{o}"] for o in objs).values()) == [2, 3]
    assert split_key("jacquard", "3_2206") == "2206" and split_key("cornell", "pcd0101") == "pcd0101"
    with pytest.raises(DatasetError):
        split_key("jacquard", "noobject")
    with pytest.raises(DatasetError):
        split_key("graspnet", "x")


def _grasp(width_px, width_m):
    from fuzzygrasp.service.planner import Candidate, Grasp

    r = GraspRectangle((50.0, 60.0), 0.3, width_px, 20.0)
    c = Candidate(r, 0.9, 1, 0, 1, width_m)
    return Grasp((0.0, 0.0, 0.8), (0.0, 0.0, 0.0, 1.0), min(width_m, 0.085), 0.9, 1, True, c)


def test_the_scored_rectangle_opens_no_wider_than_the_gripper():
    g = ev.GripperSpec(max_opening_m=0.085)
    narrow = _grasp(40.0, 0.06)
    assert ev.grasp_rectangle(narrow, g) is narrow.candidate.rect
    wide = ev.grasp_rectangle(_grasp(80.0, 0.12), g)
    assert wide.width_px == pytest.approx(80.0 * 0.085 / 0.12)
    assert wide.center_px == (50.0, 60.0) and wide.angle_rad == pytest.approx(0.3) and wide.height_px == 20.0


def test_cli_split_and_seeds(tmp_path, capsys):
    for n in ("0007", "0008", "0009"):
        _write_cornell(tmp_path, n)
    halves = split_halves("cornell", ["pcd0007", "pcd0008", "pcd0009"])
    out = tmp_path / "r.json"
    args = ["cornell", str(tmp_path), "--fx", "50", "--cx", "32", "--cy", "24", "--seed", "5", "--seeds", "3"]
    assert ev.main([*args, "--json", str(out), "--split", "A"]) == 0
    rep = json.loads(out.read_text())
    names_a = sorted(n for n, v in halves.items() if v == "A")
    assert rep["split"] == "A" and rep["n"] == len(names_a) == 2
    assert rep["seeds"] == [5, 6, 7] and len(rep["accuracy_per_seed"]) == 3
    assert sorted({r["name"] for r in rep["per_frame"]}) == names_a and len(rep["per_frame"]) == 2 * 3
    assert [r["seed"] for r in rep["per_frame"][:3]] == [5, 6, 7]
    assert rep["accuracy"] == pytest.approx(sum(rep["accuracy_per_seed"]) / 3)
    assert rep["correct"] == sum(r["correct"] for r in rep["per_frame"])
    assert rep["width_rule"] == "contacts"
    assert "over 3 seeds" in capsys.readouterr().out
    assert ev.main([*args, "--json", str(out), "--split", "B", "--width-rule", "eq21"]) == 0
    rep_b = json.loads(out.read_text())
    assert [r["name"] for r in rep_b["per_frame"]] == [n for n, v in sorted(halves.items()) if v == "B"] * 3
    assert rep_b["width_rule"] == "eq21"
    assert ev.main([*args, "--json", str(out), "--seeds", "0"]) == 2


# --- the real frames -----------------------------------------------------------------------------------

needs_data = pytest.mark.skipif(
    not DATA.is_dir(), reason=f"real data folder {DATA} is absent (only on the dev machine)"
)

# Floors: a few points under the figures measured when this was written (see the report / README).
# Measured with distinct-pixel sampling and the flat-edge-patch refusal (session 3): Cornell 90 % seed 0
# (84-96 %, mean 91.0 % over seeds 0-15), Jacquard perfect 95.7 % seed 0 (78-96 %, mean 89.4 %),
# stereo 87.0 % seed 0 (83-96 %, mean 87.0 % over seeds 0-7): 23 frames of 5 objects, one frame is
# 4.3 points. The tests run seed 0; the Jacquard floor is set under the stereo figure (both share it).
CORNELL_FLOOR = 0.88
JACQUARD_FLOOR = 0.82


@pytest.mark.data
@pytest.mark.slow
@needs_data
def test_cornell_real(tmp_path):
    out = tmp_path / "c.json"
    assert ev.main(["cornell", str(DATA / "cornell"), "--json", str(out)]) == 0
    rep = json.loads(out.read_text())
    assert rep["n"] == 50
    assert rep["accuracy"] >= CORNELL_FLOOR, rep["accuracy"]


@pytest.mark.data
@pytest.mark.slow
@needs_data
@pytest.mark.parametrize("depth", ["perfect", "stereo"])
def test_jacquard_real(tmp_path, depth):
    out = tmp_path / "j.json"
    assert ev.main(["jacquard", str(DATA / "jacquard"), "--json", str(out), "--depth", depth]) == 0
    rep = json.loads(out.read_text())
    assert rep["n"] == 23
    assert rep["accuracy"] >= JACQUARD_FLOOR, rep["accuracy"]


def test_cli_empty_folder_is_a_clean_error(tmp_path, capsys):
    assert ev.main(["jacquard", str(tmp_path), "--json", str(tmp_path / "x.json")]) == 2
    assert "no *_RGB.png" in capsys.readouterr().err
