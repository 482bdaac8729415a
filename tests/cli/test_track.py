"""`hpe track` end to end: the pose file layout, hand positions, errors; the model on synthetic and
real captures, profiles and the hand told without one."""

import json

import h5py
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hpe_cli.core.camera import KINECT_V1
from hpe_cli.model.alignment import CASES
from hpe_cli.model.hand_model import ANGLE_LIMITS, PARENTS, forward_kinematics
from hpe_cli.model.profile import profile_from_json


@pytest.fixture(scope="module")
def capture(tmp_path_factory, run_hpe):
    out = tmp_path_factory.mktemp("c") / "cap"
    r = run_hpe(
        "synth", "-o", str(out), "--script", "calibration", "--count", "6", "--seed", "31", "-q"
    )
    assert r.returncode == 0, r.stderr
    return out


def test_track_writes_the_pose_sequence(capture, tmp_path, run_hpe):
    out = tmp_path / "poses.h5"
    r = run_hpe("track", str(capture), "-o", str(out), "--no-model")
    assert r.returncode == 0, r.stderr
    assert "6 frames, 6 with a hand" in r.stderr
    with h5py.File(out) as f, h5py.File(capture / "ground_truth.h5") as gt:
        assert f.attrs["format"] == "hpe-pose-sequence" and f.attrs["kind"] == "estimate"
        assert json.loads(f.attrs["params"])["knn"] == 8
        assert json.loads(f.attrs["camera"])["fx"] == KINECT_V1.fx
        assert f["fingertips"].shape == (6, 5, 3) and f["joints"].shape == (6, 21, 3)
        assert (f["frame_status"][:] == 0).all()
        np.testing.assert_allclose(f["timestamps"][:], gt["timestamps"][:])
        err = np.linalg.norm(f["palm_center"][:] - gt["palm_center"][:], axis=1)
        assert err.max() < 0.015
        tips = np.linalg.norm(f["fingertips"][:] - gt["fingertips"][:], axis=2)
        assert np.nanmean(tips) < 0.012
        np.testing.assert_allclose(f["joints"][:, 0], f["carpus"][:])
        # ragged geodesic paths: each found finger has a path that ends near its tip
        off = f["paths/offsets"][:]
        pts = f["paths/points"][:]
        for t in range(6):
            for k in range(5):
                start, n = off[t, k]
                assert (n > 0) == np.isfinite(f["fingertips"][t, k, 0])
                if n:
                    assert np.linalg.norm(pts[start] - f["fingertips"][t, k]) < 0.02
    # evaluate reads it against the ground truth
    r = run_hpe("evaluate", str(out), str(capture / "ground_truth.h5"), "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)


def test_track_with_hand_positions(capture, tmp_path, run_hpe):
    with h5py.File(capture / "ground_truth.h5") as gt:
        uv = KINECT_V1.project(gt["palm_center"][:])
    csv = tmp_path / "hands.csv"
    rows = [f"{i},{u:.1f},{v:.1f}" for i, (u, v) in enumerate(uv) if i != 2]
    csv.write_text("frame,u,v\n" + "\n".join(rows) + "\n")
    out = tmp_path / "p.h5"
    r = run_hpe("track", str(capture), "-o", str(out), "--hand-positions", str(csv), "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        st = f["frame_status"][:]
        assert st[2] == 1  # no position → no hand
        # the model starts from the frame's own detection and starts again after the gap
        assert st[0] == 3 and st[3] == 3 and (st[[1, 4, 5]] == 0).all()


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--params", "{d}/p.json"], "unknown parameter 'bogus'"),
        (["--params", "{d}/m.toml"], "model parameter 'smoothing' must be true or false"),
        (["--hand-positions", "{d}/h.csv"], "frame,u,v"),
    ],
)
def test_track_errors(capture, tmp_path, args, needle, run_hpe):
    (tmp_path / "p.json").write_text('{"bogus": 1}')
    (tmp_path / "m.toml").write_text("knn = 8\n[model]\nsmoothing = 1\n")
    (tmp_path / "h.csv").write_text("a,b\n1,2\n")
    args = [a.format(d=tmp_path) for a in args]
    r = run_hpe("track", str(capture), "-o", str(tmp_path / "o.h5"), *args)
    assert r.returncode == 2 and needle in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "o.h5").exists()


def test_track_refuses_to_overwrite(capture, tmp_path, run_hpe):
    out = tmp_path / "o.h5"
    out.write_text("keep")
    r = run_hpe("track", str(capture), "-o", str(out))
    assert r.returncode == 2 and "exists already" in r.stderr
    assert out.read_text() == "keep"


def test_track_takes_model_parameters_from_the_params_file(capture, tmp_path, run_hpe):
    params = tmp_path / "p.toml"
    params.write_text("knn = 7\n[model]\nsmoothing = false\nicp_max_rmse_m = 0.005\n")
    out = tmp_path / "o.h5"
    r = run_hpe("track", str(capture), "-o", str(out), "--params", str(params), "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert json.loads(f.attrs["params"])["knn"] == 7
        model = json.loads(f.attrs["model_params"])
        assert model["smoothing"] is False and model["icp_max_rmse_m"] == 0.005


@pytest.fixture(scope="module")
def tracked(tmp_path_factory, run_hpe):
    """A relaxing hand at 0.65 m (calibrated on itself) and a hand that leaves and returns."""
    out = {}
    for name, args in {
        "relaxed": ["--script", "relaxed", "--seed", "64", "--distance", "0.65", "--out-fps", "10"],
        "leave": ["--script", "leave-return", "--seed", "65", "--out-fps", "15"],
    }.items():
        d = tmp_path_factory.mktemp("trk") / name
        r = run_hpe("synth", "-o", str(d), "-q", *args)
        assert r.returncode == 0, r.stderr
        r = run_hpe("track", str(d), "-o", str(d) + ".h5", "-q")
        assert r.returncode == 0, r.stderr
        out[name] = d
    return out


def test_track_with_the_model_fills_a_rigid_hand_in_range(tracked):
    d = tracked["relaxed"]
    with h5py.File(str(d) + ".h5") as f, h5py.File(d / "ground_truth.h5") as gt:
        st = f["frame_status"][:]
        assert st[0] == 3 and (st <= 3).all()
        j = f["joints"][:]
        assert np.isfinite(j).all()
        bones = np.linalg.norm(j[:, 1:] - j[:, PARENTS[1:]], axis=2)
        np.testing.assert_allclose(
            bones, np.broadcast_to(f["bone_lengths"][1:], bones.shape), atol=1e-5
        )
        a = f["joint_angles"][:]
        assert (a >= ANGLE_LIMITS[:, 0] - 1e-6).all() and (a <= ANGLE_LIMITS[:, 1] + 1e-6).all()
        q = f["global_rotation"][:]
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-5)
        prof = profile_from_json(f.attrs["profile"])
        assert f.attrs["profile_source"] == "calibrated from the capture"
        # the stored pose reproduces the joints through the profile's forward kinematics
        rot = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
        fk, _ = forward_kinematics(prof.shape, a, rot, f["global_position"][:])
        np.testing.assert_allclose(fk, j, atol=1e-4)
        err = np.linalg.norm(j - gt["joints"][:], axis=2)
        assert err.mean() < 0.015  # the target for open and relaxed hands


def test_tracking_recovers_after_the_hand_returns(tracked):
    d = tracked["leave"]
    with h5py.File(str(d) + ".h5") as f, h5py.File(d / "ground_truth.h5") as gt:
        st, j = f["frame_status"][:], f["joints"][:]
        gone = gt["frame_status"][:] == 1
        assert gone.any() and (st[gone] == 1).all() and np.isnan(j[gone]).all()
        back = int(np.flatnonzero(gone)[-1]) + 1
        assert st[back] == 3  # re-initialised from the frame's own detection
        err = np.linalg.norm(j - gt["joints"][:], axis=2).mean(axis=1)
        before = err[: np.flatnonzero(gone)[0]].mean()
        assert err[back + 2 : back + 6].max() < max(1.5 * before, 0.02)


_POINT_KEYS = [("0.0", "open"), ("0.8", "open"), ("1.6", "point"), ("2.6", "point")]
_HELD = slice(16, None)  # the pointing hand


def _track_pointing(run_hpe, tmp_path, seed: int, hand: str, params: dict[str, dict]) -> dict:
    """A hand that opens and then points (index out, the other fingers folded), tracked once
    per entry of `params` (name → `--params` content); each run's output file."""
    script = tmp_path / "point.toml"
    script.write_text(
        "fps = 10\n" + "".join(f'[[key]]\nt = {t}\npose = "{p}"\n' for t, p in _POINT_KEYS)
    )
    cap = tmp_path / "c"
    r = run_hpe(
        "synth", "-o", str(cap), "--script", str(script), "--seed", str(seed), "--hand", hand, "-q"
    )
    assert r.returncode == 0, r.stderr
    out = {"capture": cap}
    for name, p in params.items():
        extra = []
        if p:
            (tmp_path / f"{name}.json").write_text(json.dumps(p))
            extra = ["--params", str(tmp_path / f"{name}.json")]
        out[name] = tmp_path / f"{name}.h5"
        r = run_hpe("track", str(cap), "-o", str(out[name]), "-q", "--hand", hand, *extra)
        assert r.returncode == 0, r.stderr
    return out


def test_fingers_folded_out_of_sight_curl_to_fit_the_depth(tmp_path, run_hpe):
    """Pointing: middle, ring and little fold into the palm and no path shows them. Curled
    until they agree with the depth where they would be, their joints come 25 % or more
    closer to the truth than when they only relax toward a rest pose."""
    runs = _track_pointing(
        run_hpe, tmp_path, 81, "right", {"fit": {}, "rest": {"model": {"hidden_fit": False}}}
    )
    err = {}
    with h5py.File(runs["capture"] / "ground_truth.h5") as gt:
        for name in ("fit", "rest"):
            with h5py.File(runs[name]) as f:
                e = np.linalg.norm(f["joints"][_HELD, 9:] - gt["joints"][_HELD, 9:], axis=2)
                err[name] = float(e.mean())
                if name == "fit":
                    hidden = f["alignment_case"][_HELD, 2:] == CASES.index("hidden")
                    assert hidden.mean() > 0.6
    assert err["fit"] < 0.75 * err["rest"], err


def test_a_pointing_index_is_told_from_the_middle_finger_by_its_root(tmp_path, run_hpe):
    """The pointing index lies within the middle finger's cone and reach too; its path runs
    past the index's root, not the middle's. With that in the assignment the folded middle
    finger is hardly ever given the index's path (it was in a third of the frames). The
    comparison is without the step toward a better fit of the depth (`depth_refine`), which
    over the frames also turns a pose whose middle finger took the index's path."""
    no_step = {"depth_refine": False}
    runs = _track_pointing(
        run_hpe,
        tmp_path,
        82,
        "left",
        {
            "default": {},
            "root": {"model": no_step},
            "cone": {"model": {"identity_root_weight": 0.0, **no_step}},
        },
    )
    with h5py.File(runs["capture"] / "ground_truth.h5") as gt:
        truth = gt["joints"][_HELD]
    measured, err = {}, {}
    for name in ("default", "root", "cone"):
        with h5py.File(runs[name]) as f:
            measured[name] = f["fingers_measured"][_HELD]
            err[name] = np.linalg.norm(f["joints"][_HELD] - truth, axis=2).mean()
    for name in ("default", "root"):
        assert measured[name][:, 1].mean() > 0.9  # the index
        assert measured[name][:, 2].mean() < 0.2  # the folded middle
    assert measured["cone"][:, 2].mean() > 0.25
    assert err["root"] < err["cone"], err


def test_real_sr305_open_palms_with_the_model(tmp_path, run_hpe, sr305_open):
    """Another sensor, a real hand: `track` calibrates on the frames themselves, finds the
    hand and five fingertips in each of the eight open-palm frames, and the model's bones
    stay rigid."""
    out = tmp_path / "sr305.h5"
    r = run_hpe("track", str(sr305_open), "-o", str(out), "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        st = f["frame_status"][:]
        assert len(st) == 8 and (st != 1).all()
        assert (np.isfinite(f["fingertips"][:, :, 0]).sum(axis=1) == 5).all()
        j = f["joints"][:]
        assert np.isfinite(j).all()
        bones = np.linalg.norm(j[:, 1:] - j[:, PARENTS[1:]], axis=2)
        assert np.ptp(bones, axis=0).max() < 1e-5


def test_real_sr305_open_palms_from_the_average_hand_keep_the_model_on_the_seen_fingers(
    tmp_path, run_hpe, sr305_open
):
    """A real hand with no calibration (`--profile average`): the average hand hangs on the
    frame's palm circle, whose centre lies toward the thumb (anatomy.PALM_CIRCLE_CENTRE_MM),
    so the model's middle, ring and little fingertips lie within 30 mm of the fingertips
    seen in every frame; with the circle centred between the bones they lay 75-90 mm from
    them in some frames (2026-12-24). No labels: consistency, not error."""
    from hpe_cli.model.hand_model import TIP_JOINTS

    out = tmp_path / "sr305.h5"
    r = run_hpe("track", str(sr305_open), "-o", str(out), "--profile", "average", "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert "average" in f.attrs["profile_source"]
        gap = np.linalg.norm(f["joints"][:][:, TIP_JOINTS] - f["fingertips"][:], axis=2)
    seen = np.isfinite(gap)
    assert seen[:, 2:].sum() >= 20, seen.sum(axis=0)
    assert np.nanmax(gap[:, 2:]) < 0.030, np.nanmax(gap, axis=0)


def test_left_hand_tracked_with_its_own_profile_and_refused_with_the_other(
    open_hands, tmp_path, run_hpe
):
    left = open_hands["left"]
    prof = tmp_path / "left.json"
    r = run_hpe("calibrate", str(left), "-o", str(prof), "--hand", "left", "-q")
    assert r.returncode == 0, r.stderr
    out = tmp_path / "l.h5"
    r = run_hpe("track", str(left), "-o", str(out), "--profile", str(prof), "-q")  # hand from it
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f, h5py.File(left / "ground_truth.h5") as gt:
        assert f.attrs["hand"] == "left"
        err = np.linalg.norm(f["joints"][:] - gt["joints"][:], axis=2)
        assert np.nanmean(err) < 0.015
    r = run_hpe(
        "track", str(left), "-o", str(tmp_path / "x.h5"), "--profile", str(prof), "--hand", "right"
    )
    assert r.returncode == 2 and "left hand" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "x.h5").exists()


def test_track_without_a_profile_or_hand_tells_a_left_hand(open_hands, tmp_path, run_hpe):
    """Calibrating on the capture, `track` tells the hand by the thumb's side as `calibrate`
    does, so a left hand is not tracked as a right one when --hand is forgotten."""
    left = open_hands["left"]
    out = tmp_path / "l.h5"
    r = run_hpe("track", str(left), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "a left hand" in r.stderr
    with h5py.File(out) as f, h5py.File(left / "ground_truth.h5") as gt:
        assert f.attrs["hand"] == "left"
        err = np.linalg.norm(f["joints"][:] - gt["joints"][:], axis=2)
        assert np.nanmean(err) < 0.015
