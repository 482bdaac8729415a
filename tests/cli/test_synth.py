"""`hpe synth` end to end: the capture reads back and matches its ground truth."""

import json

import h5py
import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.capture.kinect import raw_to_m


@pytest.mark.parametrize("fmt", ["folder", "fakenect"])
def test_synth_writes_a_capture_that_reads_back(tmp_path, fmt, run_hpe):
    out = tmp_path / "cap"
    r = run_hpe(
        "synth",
        "-o",
        str(out),
        "--script",
        "open-close",
        "--count",
        "4",
        "--to",
        fmt,
        "--seed",
        "4",
        "--hand",
        "left",
        "--hand-scale",
        "0.9",
        "--distance",
        "0.7",
    )
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    cap = open_capture(out)
    assert cap.kind == fmt and len(cap) == 4
    with h5py.File(out / "ground_truth.h5") as gt:
        assert gt.attrs["format"] == "hpe-pose-sequence"
        assert gt.attrs["hand"] == "left"
        assert gt["joints"].shape == (4, 21, 3) and gt["visible"].shape == (4, 21)
        assert list(gt["joint_names"].asstr()[:2]) == ["wrist", "thumb_cmc"]
        np.testing.assert_allclose(gt["timestamps"][:], [0, 1 / 30, 2 / 30, 3 / 30], atol=1e-6)
        pc = gt["palm_center"][0]
        assert pc[2] == pytest.approx(0.7, abs=0.01)
        # the left hand's thumb is on the image's left when the palm faces the camera
        assert gt["joints"][0, 4, 0] < gt["joints"][0, 20, 0]
    frames = list(cap)
    for fr in frames:
        d = fr.depth_m
        assert d.dtype == np.float32 and d.shape == (480, 640)
        valid = d[d > 0]
        assert 0.4 < valid.min() and valid.max() < 4.0
    if fmt == "folder":
        # millimetre PNGs: every value is a raw-quantised depth rounded to the millimetre
        assert np.allclose(frames[0].depth_m * 1000, np.rint(frames[0].depth_m * 1000), atol=1e-3)
    else:
        levels = raw_to_m(np.arange(2048))
        assert np.isin(frames[0].depth_m, levels).all()


def test_synth_is_reproducible_and_refuses_to_overwrite(tmp_path, run_hpe):
    a, b = tmp_path / "a", tmp_path / "b"
    for out in (a, b):
        assert run_hpe("synth", "-o", str(out), "--count", "2", "--seed", "9", "-q").returncode == 0
    fa = [f.depth_m for f in open_capture(a)]
    fb = [f.depth_m for f in open_capture(b)]
    np.testing.assert_array_equal(fa, fb)
    r = run_hpe("synth", "-o", str(a), "--count", "1")
    assert r.returncode == 2 and "exists already" in r.stderr and str(a) in r.stderr
    assert run_hpe("synth", "-o", str(a), "--count", "1", "--force", "-q").returncode == 0


def test_synth_bad_script_is_one_line_error(tmp_path, run_hpe):
    bad = tmp_path / "bad.toml"
    bad.write_text('[[key]]\nt = 0\npose = "wave"\n')
    r = run_hpe("synth", "-o", str(tmp_path / "o"), "--script", str(bad))
    assert r.returncode == 2
    assert r.stderr.strip().count("\n") == 0 and str(bad) in r.stderr and "wave" in r.stderr
    assert not (tmp_path / "o").exists()


def test_list_scripts(run_hpe):
    r = run_hpe("synth", "--list-scripts")
    assert r.returncode == 0
    assert {"calibration", "gestures", "open-close"} <= set(r.stdout.split())
    r = run_hpe("synth")
    assert r.returncode == 2 and "Missing option '-o' / '--output'" in r.stderr


def test_no_noise_capture_is_the_noisy_one_without_its_errors(tmp_path, run_hpe):
    """--no-noise drops the Kinect error model: no pixel is lost to shadow or dropout, so the
    ideal capture has more valid pixels than the noisy one of the same seed, and says so."""
    ideal, noisy = tmp_path / "ideal", tmp_path / "noisy"
    r = run_hpe("synth", "-o", str(ideal), "--count", "2", "--seed", "3", "--no-noise", "-q")
    assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
    assert run_hpe("synth", "-o", str(noisy), "--count", "2", "--seed", "3", "-q").returncode == 0
    with h5py.File(ideal / "ground_truth.h5") as gt:
        assert json.loads(gt.attrs["noise"]) == {}
    with h5py.File(noisy / "ground_truth.h5") as gt:
        assert json.loads(gt.attrs["noise"])["edge_dropout"] > 0
    for a, b in zip(open_capture(ideal), open_capture(noisy), strict=True):
        assert (a.depth_m > 0).sum() > (b.depth_m > 0).sum()
