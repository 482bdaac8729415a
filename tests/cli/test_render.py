"""`hpe render`: frames of a synthetic capture with its ground truth drawn on top."""

import json

import cv2
import h5py
import numpy as np
import pytest

from hpe_cli.core.camera import KINECT_V1
from hpe_cli.io.pose_sequence import PoseWriter
from hpe_cli.overlay.draw import FINGER_COLORS, HEADER_PX
from tests.capture_files import temporaries


@pytest.fixture(scope="module")
def cap(tmp_path_factory, run_hpe):
    out = tmp_path_factory.mktemp("render") / "cap"
    r = run_hpe("synth", "-o", str(out), "--count", "3", "--seed", "2", "--no-wall", "-q")
    assert r.returncode == 0, r.stderr
    return out


def tip_pixel(tip, scale):
    u, v = KINECT_V1.project(np.asarray(tip, np.float64))
    return (u + 0.5) * scale - 0.5, (v + 0.5) * scale - 0.5 + round(HEADER_PX * scale)


def has_colour_near(img, x, y, color, radius=3, tol=40):
    x, y = int(round(x)), int(round(y))
    patch = img[y - radius : y + radius + 1, x - radius : x + radius + 1].astype(int)
    return bool((np.abs(patch - np.array(color)).max(axis=-1) <= tol).any())


@pytest.mark.parametrize("scale", [1.0, 2.0])
def test_render_ground_truth_to_pngs(tmp_path, cap, scale, run_hpe):
    out = tmp_path / "frames"
    r = run_hpe(
        "render",
        str(cap / "ground_truth.h5"),
        str(cap),
        "-o",
        str(out),
        "--scale",
        str(scale),
        "-q",
    )
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == [
        ".hpe-output.json", "000000.png", "000001.png", "000002.png"
    ]  # fmt: skip
    files = sorted(p.name for p in out.glob("*.png"))
    assert not temporaries(tmp_path)
    assert json.loads((out / ".hpe-output.json").read_text())["complete"] is True
    with h5py.File(cap / "ground_truth.h5") as f:
        tips = f["fingertips"][:]
    for i, name in enumerate(files):
        img = cv2.imread(str(out / name))
        assert img.shape == (round(480 * scale) + round(HEADER_PX * scale), round(640 * scale), 3)
        for k in range(5):
            x, y = tip_pixel(tips[i, k], scale)
            assert has_colour_near(img, x, y, FINGER_COLORS[k]), (i, k)


def test_render_mp4_frames_and_refuses_overwrite(tmp_path, cap, run_hpe):
    out = tmp_path / "clip.mp4"
    r = run_hpe("render", str(cap / "ground_truth.h5"), str(cap), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    v = cv2.VideoCapture(str(out))
    n = 0
    while True:
        ok, img = v.read()
        if not ok:
            break
        assert img.shape == (480 + HEADER_PX, 640, 3)
        n += 1
    v.release()
    assert n == 3
    r = run_hpe("render", str(cap / "ground_truth.h5"), str(cap), "-o", str(out))
    assert r.returncode == 2 and "exists already" in r.stderr and str(out) in r.stderr
    r = run_hpe(
        "render",
        str(cap / "ground_truth.h5"),
        str(cap),
        "-o",
        str(out),
        "--force",
        "-q",
        "--frames",
        "1:",
    )
    assert r.returncode == 0, r.stderr


def test_render_estimate_with_all_overlays(tmp_path, cap, run_hpe):
    """An estimate with palm radius, paths, candidates (NaN-padded) and missing frames."""
    with h5py.File(cap / "ground_truth.h5") as f:
        joints, tips, pc = f["joints"][:], f["fingertips"][:], f["palm_center"][:]
    series = {
        "frame_status": ((), "u1", 1),
        "joints": ((21, 3), "f4", np.nan),
        "fingertips": ((5, 3), "f4", np.nan),
        "palm_center": ((3,), "f4", np.nan),
        "palm_radius": ((), "f4", np.nan),
        "carpus": ((3,), "f4", np.nan),
        "candidates": ((8, 3), "f4", np.nan),
    }
    est = tmp_path / "est.h5"
    offsets = np.zeros((3, 5, 2), np.int64)
    points = []
    with PoseWriter(est, series, attrs={"kind": "estimate"}) as w:
        for i in range(3):
            cand = np.full((8, 3), np.nan, np.float32)
            cand[:5] = tips[i] + np.float32(0.004)
            t = tips[i].copy()
            t[3] = np.nan
            rec = {"frame_status": 0, "fingertips": t, "palm_center": pc[i], "palm_radius": 0.04}
            rec.update(carpus=joints[i, 0], candidates=cand)
            if i != 1:
                rec["joints"] = joints[i]
            w.append(rec)
            for k in range(5):
                seg = np.linspace(pc[i], tips[i, k], 6).astype(np.float32)
                offsets[i, k] = (sum(len(p) for p in points), 0 if k == 3 else len(seg))
                points.append(seg)
    with h5py.File(est, "a") as f:
        f["paths/points"] = np.concatenate(points)
        f["paths/offsets"] = offsets
    out = tmp_path / "est"
    r = run_hpe(
        "render", str(est), str(cap), "-o", str(out), "--scale", "1.5", "--frames", "1:3", "-q"
    )
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.glob("*.png")) == ["000001.png", "000002.png"]


def test_render_errors(tmp_path, cap, run_hpe):
    with h5py.File(cap / "ground_truth.h5") as f:
        tips = f["fingertips"][:2]
    short = tmp_path / "short.h5"
    with PoseWriter(short, {"fingertips": ((5, 3), "f4", np.nan)}) as w:
        for t in tips:
            w.append({"fingertips": t})
    out = tmp_path / "o"
    r = run_hpe("render", str(short), str(cap), "-o", str(out))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and str(short) in r.stderr
    assert not out.exists()
    r = run_hpe("render", str(tmp_path / "none.h5"), str(cap), "-o", str(out))
    assert r.returncode == 2 and "none.h5" in r.stderr and "Traceback" not in r.stderr
    r = run_hpe("render", str(cap / "ground_truth.h5"), str(cap), "-o", str(out), "--frames", "x")
    assert r.returncode == 2 and "--frames" in r.stderr
