"""21 joints without a calibration frame: the average adult hand scaled to the capture."""

import json

import h5py
import numpy as np
import pytest

POINTING = """fps = 30
[[key]]
t = 0.0
pose = "point"
[[key]]
t = 1.0
pose = "victory"
rotate = [0, 10, 5]
"""


def test_a_capture_without_a_calibration_frame_is_tracked_from_the_average_hand(tmp_path, run_hpe):
    script = tmp_path / "pointing.toml"
    script.write_text(POINTING)
    cap = tmp_path / "cap"
    r = run_hpe(
        "synth", "-o", str(cap), "--script", str(script), "--seed", "4202", "--count", "24", "-q"
    )
    assert r.returncode == 0, r.stderr
    out = tmp_path / "p.h5"
    r = run_hpe("track", str(cap), "-o", str(out), "--hand", "right")
    assert r.returncode == 0, r.stderr
    assert "no frame qualifies for calibration" in r.stderr and "average adult hand" in r.stderr
    with h5py.File(out) as f:
        assert f.attrs["profile_source"] == "average adult hand scaled to the capture"
        prof = json.loads(f.attrs["profile"])
        assert prof["source"]["method"] == "average adult hand scaled to the capture"
        status = f["frame_status"][:]
    assert (status != 4).all()  # never "fingertips only"
    r = run_hpe("evaluate", str(out), str(cap / "ground_truth.h5"), "--json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    # a fresh start needs three stretched fingers (min_fingers_for_detection): the first
    # pointing frames are filled by tracking backward from it (model/backward_tracking.py)
    with h5py.File(out) as f:
        joints = f["joints"][:]
    assert np.isfinite(joints).all(axis=(1, 2)).mean() >= 0.9
    assert rep["joints"]["mean_mm"] <= 30.0


def test_profile_average_skips_calibration(tmp_path, run_hpe, repo):
    out = tmp_path / "p.h5"
    r = run_hpe(
        "track", str(repo / "samples" / "calibration"), "-o", str(out), "--profile", "average"
    )
    assert r.returncode == 0, r.stderr
    assert "calibrated on frames" not in r.stderr
    with h5py.File(out) as f:
        assert f.attrs["profile_source"] == "average adult hand scaled to the capture"
        joints = f["joints"][:]
    assert np.isfinite(joints).all(axis=(1, 2)).mean() > 0.9


@pytest.mark.parametrize("hand", ["left", "right"])
def test_without_hand_or_calibration_frame_the_depth_tells_which_hand_it_is(
    tmp_path, run_hpe, hand
):
    # a left hand seen from its palm has the silhouette of a right hand seen from its back:
    # the curled fingers in front of the palm tell them apart (model/handedness.py)
    script = tmp_path / "pointing.toml"
    script.write_text(POINTING)
    cap = tmp_path / "cap"
    r = run_hpe(
        "synth", "-o", str(cap), "--script", str(script), "--seed", "4203", "--count", "24",
        "--hand", hand, "-q",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = tmp_path / "p.h5"
    r = run_hpe("track", str(cap), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert f"a {hand} hand by the depth" in r.stderr
    with h5py.File(out) as f:
        assert f.attrs["hand"] == hand
    # and the joints are those of that hand: the other one, forced, is mirrored and far off
    other = tmp_path / "other.h5"
    wrong = "right" if hand == "left" else "left"
    assert run_hpe("track", str(cap), "-o", str(other), "--hand", wrong).returncode == 0
    mm = {}
    for name, path in (("told", out), ("other", other)):
        r = run_hpe("evaluate", str(path), str(cap / "ground_truth.h5"), "--json")
        mm[name] = json.loads(r.stdout)["joints"]["mean_mm"]
    assert mm["told"] <= 40.0 and mm["told"] < 0.7 * mm["other"], mm


@pytest.mark.parametrize(
    ("renderer", "seed", "distance"),
    [
        ("capsules", "4731", "0.5"),
        # here the right hand's model poses no frame at all: no frame posed by both, and
        # the hand whose model posed them is the one shown
        ("mesh", "9602", "0.74"),
        # its points lie as near the right hand's model as its own (6.7 and 5.9 mm, within
        # the margin: it was taken for a right hand), but the right hand's curled fingers
        # stand where the depth shows nothing: both ways, the left hand's agrees better
        ("capsules", "7205", "0.58"),
    ],
)
def test_a_hand_that_never_shows_enough_fingers_for_a_detection_is_told_by_its_depth(
    tmp_path, run_hpe, renderer, seed, distance
):
    # a left hand that only ever points: no frame calibrates and no detection starts the
    # model, so both hands' models start by fitting the depth before their costs compare
    cap = tmp_path / "cap"
    r = run_hpe(
        "synth", "-o", str(cap), "--script", "point-only", "--seed", seed, "--anatomy",
        "random", "--hand", "left", "--distance", distance, "--out-fps", "10", "--no-wall",
        "--renderer", renderer, "-q",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    out = tmp_path / "p.h5"
    r = run_hpe("track", str(cap), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "a left hand by the depth" in r.stderr, r.stderr
    with h5py.File(out) as f:
        assert f.attrs["hand"] == "left"
    r = run_hpe("evaluate", str(out), str(cap / "ground_truth.h5"), "--json")
    assert json.loads(r.stdout)["joints"]["mean_mm"] <= 25.0


def test_a_hand_told_by_its_depth_is_scaled_and_tracked_as_if_told(tmp_path, run_hpe):
    """A left mesh hand that only points (random anatomy 7302, 0.5 m), no --hand: the frames
    were scored as a right hand's before the depth told the hand, and the pipeline names
    the fingers from the thumb's side, so the average hand was scaled by fingertips named
    for the other hand (its 21 joints 42.3 mm off against 18.6 with --hand left,
    2026-12-25). Scored again as the hand the depth tells, the profile and the joints are
    those of --hand left."""
    cap = tmp_path / "cap"
    r = run_hpe(
        "synth", "-o", str(cap), "--script", "point-only", "--seed", "7302", "--anatomy",
        "random", "--hand", "left", "--distance", "0.5", "--out-fps", "10", "--no-wall",
        "--renderer", "mesh", "-q",
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    runs = {"depth": [], "told": ["--hand", "left"]}
    shapes, mm = {}, {}
    for name, extra in runs.items():
        out = tmp_path / f"{name}.h5"
        r = run_hpe("track", str(cap), "-o", str(out), *extra)
        assert r.returncode == 0, r.stderr
        assert ("a left hand by the depth" in r.stderr) == (name == "depth"), r.stderr
        with h5py.File(out) as f:
            assert f.attrs["hand"] == "left"
            profile = json.loads(f.attrs["profile"])
        shapes[name] = [profile["finger_lengths_m"], profile["roots_m"]]
        r = run_hpe("evaluate", str(out), str(cap / "ground_truth.h5"), "--json")
        mm[name] = json.loads(r.stdout)["joints"]["mean_mm"]
    assert shapes["depth"] == shapes["told"]
    assert abs(mm["depth"] - mm["told"]) < 0.5 and mm["depth"] <= 25.0, mm
