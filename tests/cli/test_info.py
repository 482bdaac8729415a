"""`hpe info` end to end, in a subprocess: output, exit codes, one-line errors naming the file."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

CAM = {"fx": 50.0, "fy": 50.0, "cx": 31.5, "cy": 23.5, "width": 64, "height": 48}


def hpe(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hpe_cli", *args], capture_output=True, text=True, timeout=120
    )


def assert_one_line_error(p: subprocess.CompletedProcess, name: str) -> None:
    assert p.returncode == 2, p.stderr
    assert "Traceback" not in p.stderr
    errors = [ln for ln in p.stderr.splitlines() if ln.startswith("hpe: error:")]
    assert len(errors) == 1 and name in errors[0], p.stderr


def folder(tmp_path: Path, n: int = 3, cam: dict | None = CAM) -> Path:
    d = tmp_path / "cap"
    d.mkdir()
    for k in range(n):
        img = np.full((48, 64), 1000 + 100 * k, np.uint16)
        img[0, 0] = 0
        cv2.imwrite(str(d / f"{k}.png"), img)
    if cam is not None:
        (d / "camera.json").write_text(json.dumps(cam))
    return d


def test_info_sr305_json(sr305_open):
    p = hpe("info", "--json", str(sr305_open))
    assert p.returncode == 0, p.stderr
    s = json.loads(p.stdout)
    assert s["source"] == "folder" and s["frames"] == 8
    assert (s["width"], s["height"]) == (640, 480)
    assert s["fx"] == pytest.approx(476.007) and s["fy"] == pytest.approx(476.007)
    assert s["cx"] == pytest.approx(313.683) and s["cy"] == pytest.approx(242.755)
    assert s["depth_unit_m"] == 0.000125 and s["missing_frames"] == 0
    assert 0.2 < s["depth_min_m"] < 0.6 < 0.8 < s["depth_max_m"] < 2.5
    assert s["fps"] == pytest.approx(30) and s["camera_source"].endswith("camera.json")
    for key in ("path", "duration_s"):
        assert key in s


def test_info_sr305_text(sr305_open):
    p = hpe("info", str(sr305_open))
    assert p.returncode == 0, p.stderr
    for word in ("folder", "8", "640×480", "476.007", "0.125 mm", "depth range"):
        assert word in p.stdout


def test_info_default_camera_notice_and_quiet(tmp_path):
    d = folder(tmp_path, cam=None)
    # 64×48 frames with the 640×480 default camera: the size check names the file
    p = hpe("info", str(d))
    assert "no camera.json in" in p.stderr and "Kinect v1 default" in p.stderr
    assert_one_line_error(p, "0.png")
    p = hpe("info", "--quiet", str(d))
    assert "no camera.json" not in p.stderr


def test_info_values_and_timestamps(tmp_path):
    d = folder(tmp_path)
    (d / "timestamps.csv").write_text("frame,seconds\n0,0\n1,0.1\n2,0.2\n")
    s = json.loads(hpe("info", "--json", str(d)).stdout)
    assert s["frames"] == 3 and s["fps"] == pytest.approx(10)
    assert s["depth_min_m"] == pytest.approx(1.0) and s["depth_max_m"] == pytest.approx(1.2)
    assert s["duration_s"] == pytest.approx(0.3)
    s = json.loads(hpe("info", "--json", "--fps", "5", str(tmp_path / "cap")).stdout)
    assert s["fps"] == pytest.approx(10)  # timestamps.csv wins over --fps
    (d / "timestamps.csv").unlink()
    s = json.loads(hpe("info", "--json", "--fps", "5", str(d)).stdout)
    assert s["fps"] == pytest.approx(5)


def test_info_truncated_png_warning_or_strict_error(tmp_path):
    d = folder(tmp_path)
    data = (d / "1.png").read_bytes()
    (d / "1.png").write_bytes(data[: len(data) // 2])
    p = hpe("info", "--json", str(d))
    assert p.returncode == 0 and "Traceback" not in p.stderr
    warn = [ln for ln in p.stderr.splitlines() if "warning" in ln]
    assert len(warn) == 1 and "1.png" in warn[0]
    assert json.loads(p.stdout)["missing_frames"] == 1
    assert_one_line_error(hpe("info", "--strict", str(d)), "1.png")


def test_info_fakenect_and_hdf5(tmp_path):
    from hpe_cli.capture import KINECT_V1
    from hpe_cli.capture.fakenect import FakenectWriter
    from hpe_cli.capture.hdf5 import Hdf5CaptureWriter

    raw = np.full((480, 640), 600, np.uint16)
    raw[:10] = 2047
    with FakenectWriter(tmp_path / "rec") as w:
        for k in range(4):
            w.write_raw(raw, k / 30)
    p = hpe("info", "--json", str(tmp_path / "rec"))
    s = json.loads(p.stdout)
    z600 = 1 / (-0.0030711016 * 600 + 3.3309495161)
    assert s["source"] == "fakenect" and s["frames"] == 4 and s["fx"] == pytest.approx(575.8157)
    assert s["depth_min_m"] == pytest.approx(z600, rel=1e-6) == s["depth_max_m"]
    assert s["fps"] == pytest.approx(30, rel=1e-3)
    assert "Kinect v1 default" in p.stderr
    with Hdf5CaptureWriter(tmp_path / "c.h5", KINECT_V1, fps=15) as w:
        w.write(np.full((480, 640), 0.8, np.float32))
    s = json.loads(hpe("info", "--json", str(tmp_path / "c.h5")).stdout)
    assert s["source"] == "hdf5" and s["frames"] == 1 and s["fps"] == 15
    assert s["depth_min_m"] == pytest.approx(0.8)


@pytest.mark.parametrize(
    "case",
    ["missing", "empty", "no_images", "bad_json", "missing_key", "size", "index", "not_capture"],
)
def test_info_bad_input(tmp_path, case):
    if case == "missing":
        path, name = tmp_path / "nope", "nope"
    elif case == "empty":
        path, name = tmp_path / "empty", "empty"
        path.mkdir()
    elif case == "no_images":
        path, name = tmp_path / "docs", "docs"
        path.mkdir()
        (path / "README.txt").write_text("x")
    elif case == "bad_json":
        path, name = folder(tmp_path), "camera.json"
        (path / "camera.json").write_text("{fx: 1,")
    elif case == "missing_key":
        path, name = folder(tmp_path), "camera.json"
        (path / "camera.json").write_text(json.dumps({k: v for k, v in CAM.items() if k != "cy"}))
    elif case == "size":
        path, name = folder(tmp_path, cam={**CAM, "width": 640}), "0.png"
    elif case == "index":
        path, name = tmp_path / "rec", "INDEX.txt"
        path.mkdir()
        (path / "INDEX.txt").write_text("r-1.0-1.ppm\n")
    else:
        path, name = tmp_path / "x.txt", "x.txt"
        path.write_text("x")
    assert_one_line_error(hpe("info", str(path)), name)


def test_info_bad_camera_option(tmp_path):
    d = folder(tmp_path)
    assert_one_line_error(hpe("info", "--camera", str(tmp_path / "none.json"), str(d)), "none.json")


def test_info_imports_no_heavy_modules(tmp_path):
    d = folder(tmp_path)
    code = (
        "import sys; from hpe_cli.cli.main import cli\n"
        "for args in (['info', '--help'], ['info', '--json', sys.argv[1]]):\n"
        "    try:\n        cli(args)\n    except SystemExit:\n        pass\n"
        "    print('HEAVY:' + ','.join(m for m in ('open3d', 'scipy') if m in sys.modules))"
    )
    p = subprocess.run([sys.executable, "-c", code, str(d)], capture_output=True, text=True)
    heavy = [ln for ln in p.stdout.splitlines() if ln.startswith("HEAVY:")]
    assert heavy == ["HEAVY:", "HEAVY:"], p.stdout + p.stderr


def test_info_describes_a_pose_file_by_what_it_holds(tmp_path):
    from tests.pose_files import write_estimate

    joints = np.full((6, 21, 3), np.nan)
    joints[:4] = 0.5  # four frames with the model's 21 joints
    tips = np.full((6, 5, 3), np.nan)
    tips[:4, :3] = 0.5  # three fingertips in each of them
    status = np.array([0, 0, 3, 5, 1, 1], np.uint8)  # ok, ok, reinitialised, held, no hand ×2
    path = write_estimate(tmp_path / "poses.h5", joints, tips, status)
    p = hpe("info", str(path), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["kind"] == "pose sequence" and d["frames"] == 6
    assert d["statuses"] == {"ok": 2, "reinitialised": 1, "held": 1, "no_hand": 2}
    assert d["frames_with_21_joints"] == 4 and d["fingertips_per_frame"] == 2.0
    text = hpe("info", str(path))
    assert text.returncode == 0 and "held 1" in text.stdout and "no_hand 2" in text.stdout


def test_info_describes_a_calibration_profile(tmp_path):
    from hpe_cli.model.hand_model import HandShape
    from hpe_cli.model.profile import Profile, write_profile

    shape = HandShape.default(scale=1.1)
    write_profile(tmp_path / "me.json", Profile(shape, name="me"))
    p = hpe("info", str(tmp_path / "me.json"), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["kind"] == "calibration profile" and d["name"] == "me" and d["hand"] == "right"
    lengths = np.array(list(d["finger_lengths_mm"].values()))
    assert np.allclose(lengths, shape.finger_lengths * 1000, atol=0.06)


def test_info_on_a_broken_profile_names_it(tmp_path):
    (tmp_path / "bad.json").write_text('{"hand": "right"}')
    assert_one_line_error(hpe("info", str(tmp_path / "bad.json")), "bad.json")
