"""No fault loses or corrupts a result or an input (issue 13): real `hpe` processes, real
signals, real file systems (a small tmpfs, a read-only one), and what is on disk read back.

Every expected error is checked to be exit 2 and one line on stderr without a traceback; every
input is checksummed before and after; every output is read back (h5py, the tool's readers).
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from hpe_cli.io.pose_sequence import SERIES, read_pose_sequence

REPO = Path(__file__).resolve().parents[2]
GESTURES = REPO / "samples" / "gestures"
CALIBRATION = REPO / "samples" / "calibration"
ENV = {**os.environ, "PYTHONPATH": str(REPO)}
STOP_S = 4.0  # a signalled run ends within this (the grace is 0.8 s; a loaded machine is slow)


# ---- running hpe ---------------------------------------------------------------------------


def hpe(*args, timeout: float = 120) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "hpe_cli", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=ENV)


def start_hpe(*args) -> subprocess.Popen:
    """`hpe ARGS` running in its own session (a signal to it reaches it alone)."""
    cmd = [sys.executable, "-m", "hpe_cli", *map(str, args)]
    return subprocess.Popen(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        start_new_session=True,
    )


def wait_for(pred, timeout: float = 60, what: str = "", p: subprocess.Popen | None = None):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = pred()
        if v:
            return v
        if p is not None and p.poll() is not None:
            pytest.fail(f"hpe ended (exit {p.returncode}) before {what}: {p.stderr.read()}")
        time.sleep(0.05)
    pytest.fail(f"timed out waiting for {what}")


def stop(p: subprocess.Popen, signum: int) -> tuple[int, str, float]:
    """Send `signum` to the run; (exit code, stderr, seconds it took to end)."""
    t0 = time.monotonic()
    os.killpg(p.pid, signum)
    try:
        _, err = p.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.communicate()
        pytest.fail(f"hpe did not end within 30 s of {signal.Signals(signum).name}")
    return p.returncode, err, time.monotonic() - t0


def error_line(r, *needles: str) -> str:
    """An error as the rule wants it: exit 2, one line `hpe: error: …` naming `needles`."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("hpe: error: "), r.stderr
    assert "Traceback" not in r.stderr
    for n in needles:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


def no_traceback(err: str) -> None:
    assert "Traceback" not in err and "Segmentation" not in err, err


# ---- what is on disk -----------------------------------------------------------------------


def checksums(*paths: Path) -> dict[str, str]:
    """sha256 of every file under `paths` (files or folders), by path."""
    out = {}
    for root in paths:
        files = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file())
        for f in files:
            out[str(f)] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


def leftovers(folder: Path) -> list[str]:
    """Temporaries, locks and moved-aside folders the tool left in `folder`."""
    return sorted(
        p.name
        for p in folder.iterdir()
        if ".partial" in p.name or p.name.endswith((".lock", ".old"))
    )


def partials(out: Path) -> list[str]:
    return glob.glob(str(out.with_name(f".{out.name}.*.partial")))


def flushed_frames(out: Path) -> int:
    """Frames a running writer has flushed to `out`'s temporary (0 while none is readable).

    Read without HDF5's file lock, which the writer holds; a read that catches the file
    between flushes fails and counts as none yet."""
    for name in partials(out):
        try:
            with h5py.File(name, "r", locking=False) as f:
                return int(f["timestamps"].shape[0])
        except (OSError, KeyError, RuntimeError):
            pass
    return 0


def pose_file(path: Path) -> dict:
    """The root attributes and per-frame dataset lengths of a pose file (h5py)."""
    with h5py.File(path, "r") as f:
        attrs = {k: f.attrs[k] for k in ("complete", "frames") if k in f.attrs}
        lengths = {n: f[n].shape[0] for n in SERIES if n in f}
    return {**attrs, "lengths": lengths}


def assert_incomplete_pose_file(path: Path) -> int:
    """A valid pose file marked incomplete whose `frames` is every dataset's length."""
    info = pose_file(path)
    assert not bool(info["complete"]), info
    n = int(info["frames"])
    assert n > 0 and set(info["lengths"].values()) == {n}, info
    seq = read_pose_sequence(path)  # the tool's own reader takes it
    assert len(seq) == n
    return n


def frames_of(path: Path) -> dict[str, np.ndarray]:
    """Every per-frame dataset of a pose file, and each frame's geodesic path points."""
    with h5py.File(path, "r") as f:
        data = {n: f[n][:] for n in SERIES if n in f}
        pts = f["paths/points"][:] if "paths/points" in f else None
    if pts is not None:
        offs = data["paths/offsets"]
        data["paths/points"] = [
            [pts[s : s + c] for s, c in offs[i]] for i in range(len(offs))
        ]  # by frame and finger: the rows are where each run put them
    return data


def same_frames(a: dict, b: dict, n: int, where: str) -> None:
    for name in a:
        if name in ("paths/offsets", "paths/points"):
            continue
        np.testing.assert_array_equal(a[name][:n], b[name][:n], err_msg=f"{where} /{name}")
    offs_a, offs_b = a["paths/offsets"][:n, :, 1], b["paths/offsets"][:n, :, 1]
    np.testing.assert_array_equal(offs_a, offs_b, err_msg=f"{where} path lengths")
    for i in range(n):
        for pa, pb in zip(a["paths/points"][i], b["paths/points"][i], strict=True):
            np.testing.assert_array_equal(pa, pb, err_msg=f"{where} frame {i} path")


# ---- shared inputs (made once, read only) ---------------------------------------------------


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("faults")


@pytest.fixture(scope="module")
def profile(work) -> Path:
    """A profile of the synthetic hand (so runs skip the calibration pass)."""
    out = work / "profile.json"
    r = hpe("calibrate", CALIBRATION, "-o", out, "-q")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def cap(work) -> Path:
    """An 8-frame synthetic capture (a folder, with ground_truth.h5)."""
    from hpe_cli.commands.synth import write_synthetic

    out = work / "cap"
    write_synthetic(out, script="calibration", max_frames=8, seed=1, wall=False)
    return out


@pytest.fixture(scope="module")
def poses(work, cap, profile) -> Path:
    """The complete pose file of `cap`."""
    out = work / "poses.h5"
    r = hpe("track", cap, "-o", out, "--profile", profile, "-q")
    assert r.returncode == 0, r.stderr
    assert bool(pose_file(out)["complete"])
    return out


def copy_frames(src: Path, dst: Path, n: int) -> Path:
    """n frames of folder capture `src` as a capture of their own: its first n, or all of
    them over and over (a capture long enough to interrupt on a fast machine)."""
    dst.mkdir()
    files = sorted(src.glob("*.png"))
    times = [
        float(line.split(",")[1]) for line in (src / "timestamps.csv").read_text().splitlines()[1:]
    ]
    dt = float(np.median(np.diff(times)))
    rows = ["frame,seconds"]
    for i in range(n):
        name = f"{i:06d}.png"
        shutil.copy2(files[i % len(files)], dst / name)
        rows.append(f"{name},{i * dt!r}")
    shutil.copy2(src / "camera.json", dst / "camera.json")
    (dst / "timestamps.csv").write_text("\n".join(rows) + "\n")
    return dst


@pytest.fixture(scope="module")
def long_capture(tmp_path_factory) -> Path:
    """The gestures sample four times over: 204 frames, several seconds to track."""
    return copy_frames(GESTURES, tmp_path_factory.mktemp("long") / "cap", 204)


@pytest.fixture()
def tmpfs(tmp_path):
    """Mount a small tmpfs (3 MB); yields (folder, mount(opts)) and unmounts it after."""
    mounts: list[Path] = []

    def mount(name: str = "fs", size: str = "3m") -> Path:
        d = tmp_path / name
        d.mkdir()
        r = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(d)],
            capture_output=True,
            text=True,
        )
        if r.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here: {r.stderr.strip()}")
        mounts.append(d)
        return d

    yield mount
    for d in reversed(mounts):
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def fill(folder: Path, leave: int = 0) -> Path:
    """Fill the file system of `folder` up to `leave` bytes free."""
    big = folder / "big.fill"
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    with open(big, "wb") as f:
        try:
            f.write(b"\0" * max(0, free - leave))
        except OSError:
            pass
    return big


# ---- 1. signals -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "sig, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)]
)
def test_a_signal_keeps_the_frames_so_far_in_a_valid_incomplete_file(
    tmp_path, profile, long_capture, sig, code
):
    out = tmp_path / "out.h5"
    p = start_hpe("track", long_capture, "-o", out, "--profile", profile)
    wait_for(lambda: flushed_frames(out), what="frames in the temporary", p=p)
    assert p.poll() is None, "the run ended before the signal"
    rc, err, took = stop(p, sig)
    assert rc == code, err
    assert took < STOP_S, took
    no_traceback(err)
    assert f"interrupted ({sig.name})" in err
    n = assert_incomplete_pose_file(out)
    assert n < 204
    assert leftovers(tmp_path) == []
    r = hpe("export", out, "-o", tmp_path / "x.bvh", "-q")
    if r.returncode == 0:
        assert (tmp_path / "x.bvh").read_text().startswith("HIERARCHY")
    else:
        error_line(r, out)
        assert not (tmp_path / "x.bvh").exists()


# ---- 2. --force, interrupted ----------------------------------------------------------------


def test_an_interrupted_force_rerun_keeps_the_complete_output(
    tmp_path, poses, profile, long_capture
):
    out = tmp_path / "out.h5"
    shutil.copy2(poses, out)
    before = checksums(out)
    p = start_hpe("track", long_capture, "-o", out, "--force", "--profile", profile, "-q")
    wait_for(lambda: flushed_frames(out), what="frames in the temporary", p=p)
    rc, err, _ = stop(p, signal.SIGINT)
    assert rc == 130, err
    no_traceback(err)
    assert checksums(out) == before  # the complete old output, byte for byte
    beside = tmp_path / "out.incomplete.h5"
    assert_incomplete_pose_file(beside)
    assert sorted(x.name for x in tmp_path.iterdir()) == ["out.h5", "out.incomplete.h5"]


# ---- 3. two runs on one output --------------------------------------------------------------


def test_a_second_run_on_the_same_output_stops_at_once_naming_the_first(
    tmp_path, profile, long_capture
):
    out = tmp_path / "out.h5"
    first = start_hpe("track", long_capture, "-o", out, "--profile", profile, "-q")
    try:
        wait_for(lambda: partials(out), what="the first run's temporary", p=first)
        t0 = time.monotonic()
        # no --profile: the second would calibrate first, so it must refuse before that
        second = hpe("track", long_capture, "-o", out, "--force", "-q", timeout=60)
        took = time.monotonic() - t0
        error_line(second, out, f"pid {first.pid}")
        assert first.poll() is None, "the first run ended before the second was refused"
        _, err = first.communicate(timeout=120)
    finally:
        if first.poll() is None:
            os.killpg(first.pid, signal.SIGKILL)
    assert first.returncode == 0, err
    info = pose_file(out)
    assert bool(info["complete"]) and info["frames"] == 204
    assert set(info["lengths"].values()) == {204}
    assert leftovers(tmp_path) == []
    assert took < 8, f"the second run took {took:.1f} s to refuse"


# ---- 4. --force never replaces an input -----------------------------------------------------


def _hdf5_capture(cap: Path, path: Path) -> Path:
    from hpe_cli.capture import open_capture
    from hpe_cli.capture.hdf5 import Hdf5CaptureWriter

    with open_capture(cap) as c, Hdf5CaptureWriter(path, c.camera) as w:
        for fr in c:
            w.write(fr.depth_m)
    return path


def test_force_never_replaces_or_enters_an_input(tmp_path, cap, poses, profile):
    c = tmp_path / "cap"
    shutil.copytree(cap, c)
    rec = _hdf5_capture(cap, tmp_path / "rec.h5")
    p = tmp_path / "p.h5"
    shutil.copy2(poses, p)
    out = tmp_path / "out"
    out.mkdir()
    inner = out / "poses.h5"
    shutil.copy2(poses, inner)
    prof = tmp_path / "prof.json"
    shutil.copy2(profile, prof)
    before = checksums(tmp_path)
    for args, named in [
        (("track", c, "-o", c), c),
        (("track", rec, "-o", rec), rec),
        (("track", c, "-o", c / "poses.h5"), c / "poses.h5"),
        (("track", c, "--profile", prof, "-o", prof), prof),
        (("render", p, c, "-o", c), c),
        (("render", inner, c, "-o", out), out),
        (("evaluate", p, c / "ground_truth.h5", "--plot", c / "ground_truth.h5"), "ground_truth"),
    ]:
        t0 = time.monotonic()
        r = hpe(*args, "--force", "-q")
        error_line(r, named)
        assert "input" in r.stderr or args[0] == "evaluate", r.stderr
        assert time.monotonic() - t0 < 15  # before any work
        assert checksums(tmp_path) == before, args
    assert leftovers(tmp_path) == [] and leftovers(c) == [] and leftovers(out) == []


def test_synth_force_replaces_no_folder_it_did_not_write(tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    (d / "000000.png").write_bytes(b"not a frame")
    before = checksums(d)
    r = hpe(
        "synth", "-o", d, "--script", "calibration", "--count", "2", "--no-wall", "--force", "-q"
    )
    error_line(r, d)
    assert checksums(d) == before and sorted(x.name for x in tmp_path.iterdir()) == ["mine"]


# ---- 5. evaluate --plot ---------------------------------------------------------------------


def test_evaluate_plot_refuses_an_input_a_wrong_suffix_and_an_existing_file(tmp_path, cap, poses):
    gt = cap / "ground_truth.h5"
    p = tmp_path / "p.h5"
    shutil.copy2(poses, p)
    before = checksums(p, gt)
    for extra in ((), ("--force",)):
        r = hpe("evaluate", p, gt, "--plot", p, *extra, "-q")
        error_line(r, p)
        assert checksums(p, gt) == before
    r = hpe("evaluate", p, gt, "--plot", tmp_path / "x.svg", "-q")
    error_line(r, "x.svg")
    assert not (tmp_path / "x.svg").exists()
    png = tmp_path / "x.png"
    r = hpe("evaluate", p, gt, "--plot", png, "-q")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes().startswith(b"\x89PNG")
    first = checksums(png)
    r = hpe("evaluate", p, gt, "--plot", png, "-q")
    error_line(r, png, "--force")
    assert checksums(png) == first
    r = hpe("evaluate", p, gt, "--plot", png, "--force", "-q")
    assert r.returncode == 0, r.stderr
    assert png.read_bytes().startswith(b"\x89PNG")
    assert leftovers(tmp_path) == []


# ---- 6. full disk, read-only folder, name too long ------------------------------------------


def _full_disk_fails_cleanly(r, fs: Path, final: Path, keep: dict | None = None) -> None:
    assert r.returncode != -signal.SIGSEGV, "segfault"
    line = error_line(r, final.name)
    assert "no space" in line or "quota" in line, line
    if keep is None:
        assert not final.exists(), f"{final} left under the final name"
    else:
        assert checksums(final) == keep, "the old output changed"
    assert leftovers(fs) == [], leftovers(fs)


def test_a_full_disk_fails_cleanly_for_every_writer(tmpfs, cap, poses, profile):
    fs = tmpfs()
    cases = [
        (("track", GESTURES, "--profile", profile), "out.h5", 60_000),
        (("render", poses, cap), "r.mp4", 30_000),
        (("render", poses, cap), "frames", 100_000),
        (("synth", "--script", "calibration", "--count", "8", "--seed", "1", "--no-wall"),
         "cap", 300_000),
        (("calibrate", cap), "p.json", 0),
    ]  # fmt: skip
    for args, name, leave in cases:
        final = fs / name
        big = fill(fs, leave)
        r = hpe(*args, "-o", final, "-q")
        _full_disk_fails_cleanly(r, fs, final)
        big.unlink()
        assert sorted(x.name for x in fs.iterdir()) == [], name


def test_a_full_disk_leaves_the_old_complete_output_intact(tmpfs, poses, profile):
    fs = tmpfs()
    final = fs / "out.h5"
    shutil.copy2(poses, final)
    keep = checksums(final)
    fill(fs, 60_000)
    r = hpe("track", GESTURES, "--profile", profile, "-o", final, "--force", "-q")
    _full_disk_fails_cleanly(r, fs, final, keep)
    assert bool(pose_file(final)["complete"])


def test_a_read_only_folder_is_one_line_before_any_work(tmpfs, cap, profile):
    fs = tmpfs()
    r = subprocess.run(["mount", "-o", "remount,ro", str(fs)], capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip(f"cannot remount the tmpfs read-only: {r.stderr.strip()}")
    for args in (
        ("track", cap, "--profile", profile, "-o", fs / "out.h5"),
        ("calibrate", cap, "-o", fs / "p.json"),
        ("synth", "-o", fs / "cap", "--count", "2", "--no-wall"),
    ):
        r = hpe(*args, "-q")
        line = error_line(r, fs)
        assert "read-only" in line, line
    assert list(fs.iterdir()) == []


def test_a_name_too_long_is_one_line_before_any_work(tmp_path, cap, profile):
    long = tmp_path / ("a" * 250 + ".h5")
    t0 = time.monotonic()
    r = hpe("track", GESTURES, "-o", long, "-q")  # no profile: a calibration would come first
    error_line(r, "too long")
    assert time.monotonic() - t0 < 15
    assert list(tmp_path.iterdir()) == []


# ---- 7. a failed run leaves nothing under the final name ------------------------------------


def test_a_run_that_fails_midway_leaves_nothing_so_the_rerun_needs_no_force(tmp_path, cap, profile):
    bad = tmp_path / "bad"
    shutil.copytree(cap, bad)
    frame = sorted(bad.glob("*.png"))[5]
    frame.write_bytes(frame.read_bytes()[:200])  # truncated
    out = tmp_path / "out.h5"
    r = hpe("track", bad, "--strict", "--profile", profile, "-o", out, "-q")
    error_line(r, frame.name)
    assert not out.exists() and leftovers(tmp_path) == []
    r = hpe("track", bad, "--profile", profile, "-o", out, "-q")  # no --force needed
    assert r.returncode == 0, r.stderr
    seq = read_pose_sequence(out)
    assert bool(seq.attrs["complete"]) and len(seq) == 8
    assert seq.status_name(seq.status[5]) == "missing_frame"


# ---- 8. resume ------------------------------------------------------------------------------


def test_an_interrupted_run_resumes_to_the_uninterrupted_result(tmp_path, profile):
    caps = tmp_path / "caps"
    caps.mkdir()
    a = copy_frames(GESTURES, caps / "A", 4)  # done before the cut
    b = copy_frames(GESTURES, caps / "B", 96)
    c = copy_frames(GESTURES, caps / "C", 96)
    args = ("track", a, b, c, "--profile", profile, "--jobs", "2", "-q")
    ref = tmp_path / "ref"
    r = hpe(*args, "-o", ref, timeout=300)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    p = start_hpe(*args, "-o", out)
    wait_for(lambda: (out / "A.h5").exists() and flushed_frames(out / "C.h5"), 120, "A, C", p)
    t0 = time.monotonic()
    os.kill(p.pid, signal.SIGTERM)  # the parent only: it forwards the stop to its workers
    _, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert time.monotonic() - t0 < STOP_S + 2
    no_traceback(err)
    run = json.loads((out / "run.json").read_text())
    status = {x["name"]: x["status"] for x in run["captures"]}
    assert status["A"] == "done" and "interrupted" in status.values(), status
    assert run["interrupted"] == "SIGTERM"
    assert leftovers(out) == []
    cut = {}
    for name in ("B", "C"):
        f = out / f"{name}.h5"
        if status[name] == "interrupted" and f.exists():
            cut[name] = assert_incomplete_pose_file(f)
    assert cut, f"no incomplete output to resume: {status}"
    before = {n: frames_of(out / f"{n}.h5") for n in cut}

    r = hpe(*args, "-o", out, "--resume", timeout=300)
    assert r.returncode == 0, r.stderr
    run = json.loads((out / "run.json").read_text())
    status2 = {x["name"]: x["status"] for x in run["captures"]}
    assert status2 == {"A": "skipped", "B": "done", "C": "done"} or all(
        status2[n] == ("skipped" if status[n] == "done" else "done") for n in status
    ), status2
    for name, n_frames in (("A", 4), ("B", 96), ("C", 96)):
        got, want = out / f"{name}.h5", ref / f"{name}.h5"
        info = pose_file(got)
        assert bool(info["complete"]) and set(info["lengths"].values()) == {n_frames}, info
        g, w = frames_of(got), frames_of(want)
        n = cut.get(name, n_frames)
        same_frames(g, w, n, f"{name} (frames before the cut)")
        if name in before:
            same_frames(g, before[name], n, f"{name} (kept as it was)")
    assert leftovers(out) == []
