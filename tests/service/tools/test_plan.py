"""grasp-plan: files in, JSON/overlay/point cloud out, clear errors (exit 2 naming the flag)."""

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from fuzzygrasp.service.planner.pose import SUPPORT_PRESS_M
from fuzzygrasp.service.tools.plan import main
from tests.service.planner._scenes import make_scene

INTR = "570,570,319.5,239.5"


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    sc = make_scene("T", center_px=(300.0, 250.0), yaw_rad=0.4, seed=11)
    cv2.imwrite(str(d / "c.png"), cv2.cvtColor(sc.frame.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(d / "d.png"), np.round(sc.frame.depth_m * 1000).astype(np.uint16))
    np.save(d / "d.npy", sc.frame.depth_m)
    cv2.imwrite(str(d / "d.tiff"), sc.frame.depth_m)
    cv2.imwrite(str(d / "b.png"), cv2.cvtColor(sc.background.rgb, cv2.COLOR_RGB2BGR))
    cv2.imwrite(str(d / "bd.png"), np.round(sc.background.depth_m * 1000).astype(np.uint16))
    cv2.imwrite(str(d / "m.png"), sc.mask.astype(np.uint8) * 255)
    cv2.imwrite(str(d / "small.png"), np.zeros((10, 10, 3), np.uint8))
    (d / "junk.png").write_bytes(b"not an image")
    return d


def _ok(files, *extra):
    out = files / "r.json"
    rc = main(
        [
            "--rgb",
            str(files / "c.png"),
            "--depth",
            str(files / "d.png"),
            "--intrinsics",
            INTR,
            "--out",
            str(out),
            *extra,
        ]
    )
    assert rc == 0
    return json.loads(out.read_text())


def test_background_run_writes_json_overlay_and_cloud(files, capsys):
    o3d = pytest.importorskip("open3d", reason="the cloud extra (Open3D) is not installed")

    res = _ok(
        files,
        "--background-rgb",
        str(files / "b.png"),
        "--background-depth",
        str(files / "bd.png"),
        "--overlay",
        str(files / "o.png"),
        "--cloud",
        str(files / "c.ply"),
    )
    assert res["viable"] and res["k_chosen"] == {"1": 1} and res["segmentation_method"] == "background"  # T's handle
    g = res["grasps"][0]
    assert g["viable"] and g["object_id"] == 1 and len(g["position_m"]) == 3 and len(g["quaternion_xyzw"]) == 4
    assert abs(np.linalg.norm(g["quaternion_xyzw"]) - 1) < 1e-9 and 0 < g["width_m"] <= 0.085
    assert g["quality"] > 0.7 and len(g["rect"]["corners_px"]) == 4
    assert {c["k"] for c in res["candidates"]} == {1}
    assert res["candidates"][0]["failures"] == []  # proper at K = 1: the handle fits between the contacts
    assert set(res["timings_ms"]) >= {"segment", "fit", "rectangles", "quality", "pose", "total"}
    assert res["em_iterations"]["1"]["1"] == 0
    img = cv2.imread(str(files / "o.png"))
    assert img.shape[2] == 3 and max(img.shape[:2]) >= 960  # the crop, scaled up, and its key
    pc = o3d.io.read_point_cloud(str(files / "c.ply"))
    assert len(pc.points) > 1000 and np.median(np.asarray(pc.points)[:, 2]) < 0.84  # the T's top, above the table
    assert "best grasp" in capsys.readouterr().out


@pytest.mark.parametrize("depth", ["d.npy", "d.tiff"])
def test_float_depth_files_are_metres(files, depth):
    out = files / "r2.json"
    assert (
        main(
            [
                "--rgb",
                str(files / "c.png"),
                "--depth",
                str(files / depth),
                "--intrinsics",
                INTR,
                "--mask",
                str(files / "m.png"),
                "--em",
                "standard",
                "--seed",
                "3",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    res = json.loads(out.read_text())
    assert res["segmentation_method"] == "mask" and res["viable"]
    # metres, not millimetres: near the T (table at 0.85 m); the tips may aim up to SUPPORT_PRESS_M into the table
    assert 0.8 < res["grasps"][0]["position_m"][2] <= 0.85 + SUPPORT_PRESS_M + 1e-6


@pytest.mark.parametrize(
    "args,flag",
    [
        (["--depth", "nope.png"], "--depth"),
        (["--rgb", "junk.png"], "--rgb"),
        (["--intrinsics", "1,2,3"], "--intrinsics"),
        (["--intrinsics", "a,b,c,d"], "--intrinsics"),
        (["--intrinsics", "0,570,319.5,239.5"], "--intrinsics"),
        (["--depth", "small.png"], "--depth"),
        (["--mask", "small.png"], "--mask"),
        (["--depth-scale", "-1"], "--depth-scale"),
        (["--background-rgb", "b.png"], "--background-rgb"),
        (["--depth", "c.txt"], "--depth"),
    ],
)
def test_bad_inputs_exit_2_naming_the_flag(files, capsys, args, flag):
    base = {"--rgb": "c.png", "--depth": "d.png", "--intrinsics": INTR}
    argv = []
    for k, v in base.items():
        if k not in args:
            argv += [k, str(files / v) if k != "--intrinsics" else v]
    it = iter(args)
    for k in it:
        v = next(it)
        argv += [k, v if k in ("--intrinsics", "--depth-scale") else str(files / v)]
    if "--depth" in args and args[args.index("--depth") + 1] == "c.txt":
        (files / "c.txt").write_text("1 2 3")
    rc = main(argv + ["--out", str(files / "bad.json")])
    assert rc == 2
    err = capsys.readouterr().err
    assert flag in err and "error" in err


def test_zero_depth_file_is_an_error(files, capsys):
    cv2.imwrite(str(files / "z.png"), np.zeros((480, 640), np.uint16))
    rc = main(
        [
            "--rgb",
            str(files / "c.png"),
            "--depth",
            str(files / "z.png"),
            "--intrinsics",
            INTR,
            "--out",
            str(files / "z.json"),
        ]
    )
    assert rc == 2 and "--depth" in capsys.readouterr().err


def test_missing_required_flag_is_usage_error():
    with pytest.raises(SystemExit) as e:
        main(["--rgb", "c.png"])
    assert e.value.code == 2


def test_empty_scene_answers_with_a_message(files):
    cv2.imwrite(str(files / "empty.png"), np.zeros((480, 640), np.uint8))
    out = files / "e.json"
    assert (
        main(
            [
                "--rgb",
                str(files / "c.png"),
                "--depth",
                str(files / "d.png"),
                "--intrinsics",
                INTR,
                "--mask",
                str(files / "empty.png"),
                "--out",
                str(out),
                "--overlay",
                str(files / "e.png"),
            ]
        )
        == 0
    )
    res = json.loads(out.read_text())
    assert res["n_objects"] == 0 and res["grasps"] == [] and res["message"]


def test_cloud_without_open3d_says_how_to_install_it(files):
    code = (
        "import sys; sys.modules['open3d'] = None\n"
        "from fuzzygrasp.service.tools.plan import main\n"
        f"sys.exit(main(['--rgb', {str(files / 'c.png')!r}, '--depth', {str(files / 'd.png')!r}, '--intrinsics', "
        f"{INTR!r}, '--background-rgb', {str(files / 'b.png')!r}, '--background-depth', {str(files / 'bd.png')!r}, "
        f"'--out', {str(files / 'r2.json')!r}, '--cloud', {str(files / 'c2.ply')!r}]))"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "pip install fuzzygrasp[cloud]" in r.stderr, r.stderr
