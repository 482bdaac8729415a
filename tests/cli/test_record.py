"""`hpe record` end to end through libfreenect's device simulator (fakenect).

`hpe synth --format fakenect` (or FakenectWriter) makes a recording; `fakenect REC hpe record OUT`
records it as a real Kinect would be recorded; the capture must hold the recording's frames,
converted to millimetres exactly. (The stop and drop logic is tested in-process, with a
stand-in for the device, in tests/commands/test_record.py.)
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import h5py
import numpy as np
import pytest

from hpe_cli.capture import KINECT_V1, open_capture
from hpe_cli.capture.base import metres_to_units
from hpe_cli.capture.fakenect import FakenectWriter, parse_index, read_raw_pgm
from hpe_cli.capture.kinect import raw_to_m
from tests.capture_files import folder_mm, temporaries
from tests.freenect_libs import FAKENECT, FAKENECT_LIBS, REAL_LIBS

needs_fakenect = pytest.mark.skipif(
    FAKENECT is None or not FAKENECT_LIBS,
    reason="libfreenect's fakenect is not installed (apt-get install libfreenect-bin)",
)
needs_libfreenect = pytest.mark.skipif(
    not REAL_LIBS, reason="libfreenect is not installed (apt-get install libfreenect0.5)"
)


def _env(**extra: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("HPE_LIBFREENECT", "FAKENECT_PATH")}
    env.update(extra)
    return env


def run_fakenect(rec: Path, *args: str, **popen) -> subprocess.CompletedProcess:
    """`fakenect REC hpe ARGS…` (the Debian wrapper) in a subprocess."""
    cmd = [FAKENECT, str(rec), sys.executable, "-m", "hpe_cli", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=_env(), **popen)


def expected_mm(rec: Path, n: int | None = None) -> np.ndarray:
    """The recording's depth frames (T, 480, 640) as written: raw → m (raw_to_m) → mm."""
    names = [name for name, _, _ in parse_index(rec / "INDEX.txt")][:n]
    return np.stack([metres_to_units(raw_to_m(read_raw_pgm(rec / f)), 0.001) for f in names])


def read_times(csv: Path) -> list[tuple[str, float]]:
    lines = csv.read_text().splitlines()
    assert lines[0] == "frame,seconds"
    return [(a, float(b)) for a, b in (ln.split(",") for ln in lines[1:])]


def one_line_error(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hpe: error: "), r.stderr
    return lines[0]


@pytest.fixture(scope="module")
def synth_rec(tmp_path_factory, run_hpe) -> Path:
    """A 5-frame libfreenect recording made by `hpe synth --format fakenect`."""
    rec = tmp_path_factory.mktemp("synth") / "rec"
    r = run_hpe("synth", "-o", str(rec), "--to", "fakenect", "--count", "5", "--no-wall", "-q")
    assert r.returncode == 0, r.stderr
    return rec


@pytest.fixture(scope="module")
def long_rec(tmp_path_factory) -> Path:
    """90 frames (3 s at 30 fps) of random raw values, some no data (2047) or beyond 10 m."""
    rec = tmp_path_factory.mktemp("long") / "rec"
    rng = np.random.default_rng(5)
    with FakenectWriter(rec, start_time=1000.0) as w:
        for i in range(90):
            raw = rng.integers(300, 1100, (480, 640)).astype(np.uint16)
            raw[rng.random((480, 640)) < 0.1] = 2047
            w.write_raw(raw, i / 30)
    return rec


@pytest.fixture(scope="module")
def rgb_rec(tmp_path_factory, synth_rec) -> tuple[Path, list[np.ndarray]]:
    """The synth recording's first 3 depth frames, each followed by a random RGB frame."""
    rec = tmp_path_factory.mktemp("rgb") / "rec"
    with FakenectWriter(rec, start_time=1000.0, with_rgb=True) as w:
        for i, (name, _, _) in enumerate(parse_index(synth_rec / "INDEX.txt")[:3]):
            w.write_raw(read_raw_pgm(synth_rec / name), i / 30)
    rng = np.random.default_rng(7)
    rgbs = []
    for name in (rec / "INDEX.txt").read_text().split():
        if name.startswith("r-"):
            rgb = rng.integers(0, 256, (480, 640, 3)).astype(np.uint8)
            (rec / name).write_bytes(b"P6 640 480 255\n" + rgb.tobytes())
            rgbs.append(rgb)
    return rec, rgbs


# ---- through fakenect ---------------------------------------------------------------------


@needs_fakenect
def test_record_folder_equals_the_recording(tmp_path, synth_rec):
    out = tmp_path / "cap"
    r = run_fakenect(synth_rec, "record", "-o", str(out), "--count", "4")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert "recorded 4 depth frames" in r.stderr and "0 dropped" in r.stderr
    assert not temporaries(tmp_path)
    assert sorted(p.name for p in out.iterdir()) == [
        ".hpe-output.json",
        *(f"{i:06d}.png" for i in range(4)),
        "camera.json",
        "timestamps.csv",
    ]
    want = expected_mm(synth_rec, 4)
    got = folder_mm(out)
    assert got.dtype == np.uint16 and got.shape == (4, 480, 640)
    np.testing.assert_array_equal(got, want)
    assert (want > 0).any() and (want == 0).any()
    # the recording and the capture read back alike through open_capture
    rec_cap, cap = open_capture(synth_rec), open_capture(out)
    assert cap.kind == "folder" and len(cap) == 4
    assert cap.camera == KINECT_V1 and cap.camera_source == str(out / "camera.json")
    for fr, rf in zip(cap, rec_cap, strict=False):
        np.testing.assert_array_equal(metres_to_units(fr.depth_m, 0.001), want[fr.index])
        np.testing.assert_allclose(fr.depth_m, rf.depth_m, atol=0.0005 + 1e-6, rtol=0)
    cam = json.loads((out / "camera.json").read_text())
    assert cam == {**KINECT_V1.to_dict(), "depth_unit_m": 0.001}
    times = read_times(out / "timestamps.csv")
    assert [n for n, _ in times] == [f"{i:06d}.png" for i in range(4)]
    t = np.array([s for _, s in times])
    assert t[0] == 0.0 and (np.diff(t) > 0).all()
    assert 0.05 < t[-1] < 1.0  # the recording spans 0.1 s; fakenect replays its pace
    np.testing.assert_allclose([cap.timestamp(i) for i in range(4)], t)


@needs_fakenect
@pytest.mark.parametrize("name, args", [("cap.h5", []), ("cap", ["--to", "hdf5"])])
def test_record_hdf5(tmp_path, synth_rec, name, args):
    out = tmp_path / name
    r = run_fakenect(synth_rec, "record", "-o", str(out), "--count", "3", "-q", *args)
    assert r.returncode == 0, r.stdout + r.stderr
    assert r.stderr == ""
    assert out.is_file() and not temporaries(tmp_path)
    with h5py.File(out) as f:
        assert f.attrs["format"] == "hpe-capture" and f.attrs["format_version"] == 1
        assert f.attrs["frames"] == 3 and f.attrs["depth_unit_m"] == 0.001
        assert json.loads(f.attrs["camera"]) == KINECT_V1.to_dict()
        assert "hpe record" in f.attrs["source"] and str(synth_rec) in f.attrs["source"]
        assert f["depth"].dtype == np.uint16 and f["depth"].shape == (3, 480, 640)
        np.testing.assert_array_equal(f["depth"][:], expected_mm(synth_rec, 3))
        t = f["timestamps"][:]
        assert t[0] == 0.0 and (np.diff(t) > 0).all()
        assert "rgb" not in f
    cap = open_capture(out, fmt="hdf5")  # without .h5, readers need --format hdf5
    assert cap.kind == "hdf5" and len(cap) == 3


@needs_fakenect
@pytest.mark.parametrize("fmt", ["folder", "hdf5"])
def test_record_rgb(tmp_path, rgb_rec, fmt):
    rec, rgbs = rgb_rec
    out = tmp_path / "cap"
    r = run_fakenect(rec, "record", "-o", str(out), "--rgb", "--count", "3", "--to", fmt)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "recorded 3 depth and 3 RGB frames" in r.stderr
    want = expected_mm(rec)
    if fmt == "folder":
        np.testing.assert_array_equal(folder_mm(out), want)
        files = sorted((out / "rgb").glob("*.png"))
        assert [f.name for f in files] == [f"{i:06d}.png" for i in range(3)]
        for f, rgb in zip(files, rgbs, strict=True):
            np.testing.assert_array_equal(cv2.imread(str(f))[..., ::-1], rgb)
        t = [s for _, s in read_times(out / "rgb" / "timestamps.csv")]
        assert len(open_capture(out)) == 3  # the rgb/ subfolder is not a depth frame
    else:
        with h5py.File(out) as f:
            np.testing.assert_array_equal(f["depth"][:], want)
            assert f["rgb"].dtype == np.uint8 and f["rgb"].attrs["channels"] == "RGB"
            np.testing.assert_array_equal(f["rgb"][:], np.stack(rgbs))
            t = list(f["rgb_timestamps"][:])
    assert len(t) == 3 and t[0] >= 0 and (np.diff(t) > 0).all()


@needs_fakenect
def test_record_stops_when_the_recording_ends(tmp_path, synth_rec):
    out = tmp_path / "cap"
    r = run_fakenect(synth_rec, "record", "-o", str(out), "--count", "50")
    assert r.returncode == 0, r.stderr
    warn = [ln for ln in r.stderr.splitlines() if ln.startswith("hpe: warning:")]
    assert len(warn) == 1 and "after 5 depth frames received of the 50" in warn[0], r.stderr
    np.testing.assert_array_equal(folder_mm(out), expected_mm(synth_rec))


@needs_fakenect
def test_record_seconds(tmp_path, long_rec):
    out = tmp_path / "cap.h5"
    r = run_fakenect(long_rec, "record", "-o", str(out), "--seconds", "0.4", "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        t = f["timestamps"][:]
        n = len(t)
        assert 6 <= n <= 14 and t[-1] < 0.4, t
        np.testing.assert_array_equal(f["depth"][:], expected_mm(long_rec, n))


@needs_fakenect
def test_ctrl_c_keeps_every_frame_received(tmp_path, long_rec):
    out = tmp_path / "cap"
    cmd = [FAKENECT, str(long_rec), sys.executable, "-m", "hpe_cli", "record", "-o", str(out)]
    p = subprocess.Popen(
        cmd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        start_new_session=True,
    )  # fmt: skip
    deadline = time.monotonic() + 20
    while not list(tmp_path.glob(".cap.*.partial/000005.png")) and time.monotonic() < deadline:
        time.sleep(0.02)
    os.killpg(p.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    _, err = p.communicate(timeout=20)
    assert p.returncode == 0, err
    assert "Traceback" not in err and "stopped by Ctrl-C" in err
    assert out.is_dir() and not temporaries(tmp_path)
    got = folder_mm(out)
    n = len(got)
    assert 6 <= n < 90
    assert len(read_times(out / "timestamps.csv")) == n
    np.testing.assert_array_equal(got, expected_mm(long_rec, n))


@needs_fakenect
def test_refuses_to_overwrite_without_force(tmp_path, synth_rec, run_hpe):
    out = tmp_path / "cap"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    line = one_line_error(run_hpe("record", "-o", str(out), "--count", "1"))
    assert str(out) in line and "exists already" in line and "--force" in line
    assert (out / "keep.txt").read_text() == "mine"
    # --force replaces only a folder that hpe wrote: not this one
    line = one_line_error(
        run_fakenect(synth_rec, "record", "-o", str(out), "--count", "1", "--force")
    )
    assert str(out) in line and "only a folder that hpe wrote" in line
    assert (out / "keep.txt").read_text() == "mine"
    (out / "keep.txt").unlink()
    out.rmdir()
    r = run_fakenect(synth_rec, "record", "-o", str(out), "--count", "1", "-q")
    assert r.returncode == 0, r.stderr
    r = run_fakenect(synth_rec, "record", "-o", str(out), "--count", "2", "--force", "-q")
    assert r.returncode == 0, r.stderr
    assert len(folder_mm(out)) == 2


@needs_fakenect
def test_library_from_env_var(tmp_path, synth_rec):
    """HPE_LIBFREENECT names the library: fakenect's, without the wrapper."""
    out = tmp_path / "cap"
    env = _env(HPE_LIBFREENECT=FAKENECT_LIBS[0], FAKENECT_PATH=str(synth_rec))
    cmd = [sys.executable, "-m", "hpe_cli", "record", "-o", str(out), "--count", "2", "-q"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 0, r.stderr
    np.testing.assert_array_equal(folder_mm(out), expected_mm(synth_rec, 2))


@needs_fakenect
def test_device_index_beyond_the_devices(tmp_path, synth_rec):
    line = one_line_error(
        run_fakenect(synth_rec, "record", "-o", str(tmp_path / "o"), "--device", "1")
    )
    assert "no Kinect number 1" in line and "--device 0" in line
    assert not (tmp_path / "o").exists() and not temporaries(tmp_path)


# ---- errors without a device ----------------------------------------------------------------


def test_missing_library_is_a_one_line_error(tmp_path):
    env = _env(HPE_LIBFREENECT=str(tmp_path / "nowhere" / "libfreenect.so.0.5"))
    cmd = [sys.executable, "-m", "hpe_cli", "record", "-o", str(tmp_path / "o"), "--count", "1"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    line = one_line_error(r)
    assert "sudo apt-get install libfreenect0.5" in line and "HPE_LIBFREENECT" in line
    assert str(tmp_path / "nowhere") in line
    assert not (tmp_path / "o").exists()


@needs_libfreenect
def test_no_device_is_a_one_line_error(tmp_path):
    """This machine has no Kinect: the real libfreenect finds none."""
    cmd = [sys.executable, "-m", "hpe_cli", "record", "-o", str(tmp_path / "o"), "--count", "1"]
    env = _env()
    env["LD_LIBRARY_PATH"] = ":".join(
        p for p in env.get("LD_LIBRARY_PATH", "").split(":") if p and "fakenect" not in p
    )
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    line = one_line_error(r)
    assert line == "hpe: error: no Kinect found (is it plugged in? `lsusb | grep 045e:02ae`)"
    assert not (tmp_path / "o").exists() and not temporaries(tmp_path)


def test_frames_and_seconds_exclude_each_other(tmp_path, run_hpe):
    r = run_hpe("record", "-o", str(tmp_path / "o"), "--count", "2", "--seconds", "1")
    assert r.returncode == 2 and "not both" in r.stderr and "Traceback" not in r.stderr
