"""Held frames that no detection starts are started by fitting the model to the depth."""

import dataclasses

import numpy as np
import pytest

from hpe_cli.capture import open_capture
from hpe_cli.commands.synth import GROUND_TRUTH
from hpe_cli.io.pose_sequence import read_pose_sequence
from hpe_cli.model.backward_tracking import BackwardFill
from hpe_cli.model.calibration import average_profile
from hpe_cli.model.hand_model import TIP_JOINTS
from hpe_cli.model.model_tracker import ModelTracker
from hpe_cli.model.params import ModelParams
from hpe_cli.pipeline.frame_pipeline import FramePipeline
from hpe_cli.pipeline.params import Params
from tests.synth_captures import random_hand

PALM = [0, *(TIP_JOINTS[1:] - 3)]  # the wrist and the MCPs of index … little
# no detection can start the model: it needs more fingers than a hand has
NO_DETECTION = ModelParams(min_fingers_for_detection=6)
P = ModelParams()
# the pipeline's largest inscribed circle as the palm's, even on a forearm as wide as a fist
# (preprocess._palm_peak off), as where the circle beyond the wrist is not found
LARGEST = dataclasses.replace(Params(), palm_peak_ratio=1.01)


def _track(
    root, script: str, seed: int, renderer: str, params: ModelParams, pipe: Params | None = None
):
    cap_dir = root / f"{script}-{renderer}-{seed}"
    if not cap_dir.exists():  # rendered once per module
        random_hand(cap_dir, script, seed, "right", 0.6, renderer)
    gt = read_pose_sequence(cap_dir / GROUND_TRUTH)
    with open_capture(cap_dir) as cap:
        pipeline = FramePipeline(cap.camera, pipe or Params(), "right")
        frames = [(pipeline.process_frame(fr), fr.timestamp_s) for fr in cap]
        profile = average_profile([], "right", params, camera=cap.camera)
        fill = BackwardFill(ModelTracker(profile, params, cap.camera), params.max_backward_frames)
        out = [tf for res, t in frames for tf in fill.push(res, t)] + fill.flush()
    return gt, frames, out


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return tmp_path_factory.mktemp("fit-start")


@pytest.mark.parametrize(
    ("script", "seed", "renderer"),
    [("fist-only", 4501, "capsules"), ("point-only", 4502, "mesh")],
)
def test_a_hand_no_detection_starts_gets_joints_on_every_frame_near_the_truth(
    root, script, seed, renderer
):
    gt, frames, out = _track(root, script, seed, renderer, NO_DETECTION)
    assert [tf.t_s for tf in out] == [t for _, t in frames]
    seen = [i for i, (res, _) in enumerate(frames) if res.pre is not None]
    assert len(seen) >= 0.9 * len(frames)
    posed = [i for i in seen if np.isfinite(out[i].model.joints).all()]
    assert len(posed) >= 0.9 * len(seen)
    started = [i for i in posed if not out[i].backward]
    assert started and out[started[0]].model.status == "reinitialised"
    assert "fitting the depth" in out[started[0]].model.note
    err = np.array([np.linalg.norm(out[i].model.joints - gt.joints[i], axis=-1) for i in posed])
    # the palm is placed: wrist and knuckles near the truth, not a pose anywhere on the blob
    assert err[:, PALM].mean() * 1000 < 25.0, err[:, PALM].mean(axis=0) * 1000


@pytest.mark.parametrize(
    ("script", "seed", "renderer", "curled"),
    [("fist-only", 4501, "capsules", [1, 2, 3, 4]), ("point-only", 4502, "mesh", [2, 3, 4])],
)
def test_the_frame_a_fit_starts_on_has_its_hidden_fingers_curled_as_the_fit_found_them(
    root, script, seed, renderer, curled
):
    """The start frame's fingers that no path measures take the curl that fits the depth at
    once, and so do the frames tracked backward from it: they have no previous frame to move
    from by `hidden_gain`. Before (2026-12-24) they moved half way from a flat hand, and the
    start frame's curled fingertips were 52 and 68 mm off on average (9 and 17 mm now)."""
    gt, _, out = _track(root, script, seed, renderer, NO_DETECTION)
    start = next(i for i, tf in enumerate(out) if tf.model.rotation is not None and not tf.backward)
    tips = TIP_JOINTS[curled]
    for i in (start, start - 1):
        err = np.linalg.norm(out[i].model.joints[tips] - gt.joints[i][tips], axis=-1) * 1000
        assert err.mean() < 25.0, (i, err)


def test_a_fit_start_polished_on_the_posed_hand_lies_nearer_the_truth(root):
    """The fit start's grid scores a rigid curled hand; the placement it picks is then moved
    by a local search on the posed hand's own fit (`fit_start_polish`). Over the starts on
    the five frames `BackwardFill` tries (the last, 0.2 s apart) of a capsule fist and two
    mesh fists (average hand, random anatomies, 0.6 m), the polished starts' mean 21-joint
    error is at least 2 mm below the grid's (17.2 → 13.5 mm, 2026-12-24), and each polished
    start agrees with the depth at least as well as the grid's."""
    grid, polished = [], []
    for script, seed, renderer in [
        ("fist-only", 4501, "capsules"),
        ("fist-only", 4503, "mesh"),
        ("fist-only", 4504, "mesh"),
    ]:
        cap_dir = root / f"{script}-{renderer}-{seed}"
        if not cap_dir.exists():
            random_hand(cap_dir, script, seed, "right", 0.6, renderer)
        gt = read_pose_sequence(cap_dir / GROUND_TRUTH)
        with open_capture(cap_dir) as cap:
            pipeline = FramePipeline(cap.camera, Params(), "right")
            frames = [pipeline.process_frame(fr) for fr in cap]
            tracker = ModelTracker(
                average_profile([], "right", P, camera=cap.camera), P, cap.camera
            )
        for i in range(len(frames) - 1, len(frames) - 11, -2):
            fit = tracker._fit_frame(frames[i])
            starts = [tracker._fit_start(frames[i], fit, polish=p) for p in (False, True)]
            if starts[0] is None:
                continue
            assert starts[1] is not None and starts[1][0] <= starts[0][0] + 1e-9
            for out, (_, rot, pos) in zip((grid, polished), starts, strict=True):
                _, joints = tracker._fit_cost(frames[i], rot, pos, fit, joints=True)
                out.append(np.linalg.norm(pos + joints @ rot.T - gt.joints[i], axis=-1).mean())
    assert len(grid) >= 12
    assert np.mean(polished) * 1000 < np.mean(grid) * 1000 - 2.0, (np.mean(grid), np.mean(polished))


def test_without_the_fit_the_same_frames_get_no_joints(root):
    params = ModelParams(min_fingers_for_detection=6, fit_start=False)
    _, _, out = _track(root, "fist-only", 4501, "capsules", params)
    assert all(tf.model.rotation is None for tf in out)


def test_a_fit_that_explains_the_depth_worse_than_the_limit_starts_nothing(root):
    params = ModelParams(min_fingers_for_detection=6, fit_start_max_cost_m=0.001)
    _, _, out = _track(root, "fist-only", 4501, "capsules", params)
    assert all(tf.model.rotation is None for tf in out)


@pytest.mark.parametrize("seed", [4503, 4504])
def test_a_fist_whose_knuckles_look_like_fingers_starts_where_the_depth_fits_it(root, seed):
    """A mesh fist (random anatomy) at 0.6 m, the average hand, its palm circle the largest
    (`LARGEST`, as where the circle beyond the wrist is not found): it lies on the forearm,
    as wide as the fist, and the knuckles around it count as stretched fingers, so a
    detection starts the model with its palm on the forearm. A fit start tried beside it
    explains the depth better and places the hand: the wrist at least 10 mm nearer the
    truth and the mean 21-joint error under 0.7 of the detection's (old code: 45 and 71 mm
    wrist, 38.5 and 56.7 mm joints; with the fit 12 and 27 mm, 17.4 and 32.7 mm). With the
    average hand's palm circle toward the thumb (anatomy.PALM_CIRCLE_CENTRE_MM, 2026-12-24)
    the fit's wrist went 11.5 → 17.1 mm on 4503 (detection 31.1) and 12.7 → 10.4 on 4504
    (detection 61.6), its joints 14.0 → 19.9 and 20.9 → 19.0 mm: the fit searches no shift
    across the palm, and a fist's circle lies a few mm off the average either way. The frames
    that neither ICP nor a detection places are held, not fitted (`held_fit` off): the fit
    moves both starts' later frames toward the depth, and the start is tested here (with it,
    2026-12-25, 4503: the fit's wrist 21.5 mm, the detection's 27.4)."""
    errs = {}
    starts = {
        "fit": ModelParams(held_fit=False),
        "detection": ModelParams(fit_instead=False, held_fit=False),
    }
    for name, params in starts.items():
        gt, _, out = _track(root, "fist-only", seed, "mesh", params, LARGEST)
        joints = np.array([tf.model.joints for tf in out])
        err = np.linalg.norm(joints - gt.joints, axis=-1)
        assert np.isfinite(err).all(axis=1).mean() >= 0.9
        errs[name] = (np.nanmean(err[:, 0]) * 1000, np.nanmean(err) * 1000)
    fit, det = errs["fit"], errs["detection"]
    assert fit[0] < det[0] - 10.0, errs
    assert fit[1] < 0.7 * det[1], errs


def test_a_fist_whose_palm_circle_lies_on_the_fist_starts_by_a_fit_and_is_posed_nearer_the_truth(
    root,
):
    """The mesh fist 4504 with the pipeline's palm circle on the fist (`_palm_peak`): no
    knuckle lies a finger out of it, no detection starts the model, and a fit start does;
    the mean 21-joint error is at least 4 mm below that with the circle on the forearm
    (13.2 against 19.9 mm, 2026-12-25; the wrist, which a fist hides, lies farther off:
    23.5 against 12.1 mm)."""
    errs = {}
    for name, pipe in (("fist", None), ("forearm", LARGEST)):
        gt, _, out = _track(root, "fist-only", 4504, "mesh", P, pipe)
        joints = np.array([tf.model.joints for tf in out])
        err = np.linalg.norm(joints - gt.joints, axis=-1)
        assert np.isfinite(err).all(axis=1).mean() >= 0.9
        errs[name] = np.nanmean(err) * 1000
        if name == "fist":
            started = [tf.model for tf in out if tf.model.status == "reinitialised"]
            assert started and all("fitting the depth" in m.note for m in started), started
    assert errs["fist"] < errs["forearm"] - 4.0, errs


@pytest.mark.parametrize(
    ("seed", "distance_m", "hand"), [(9600, 0.5, "right"), (9603, 0.74, "left")]
)
def test_a_fit_explains_the_forearm_past_the_wrist_and_places_the_palm_on_the_hand(
    tmp_path, seed, distance_m, hand
):
    """A mesh fist (random anatomy, no calibration frame), its palm circle the largest
    (`LARGEST`: on the forearm): the hand's points run on past the wrist onto the forearm as
    far as the forearm cut leaves them. A fit that leaves them
    unexplained slides the curled model down onto the forearm, where it covers them too (the
    wrist 34–42 mm off); a fit that explains them by a forearm past the wrist (`ModelParams.
    forearm_radius_m`) places the palm on the hand: the wrist within 20 mm of the truth, and
    at least 15 mm nearer it than without the forearm (10 and 13 mm with it). The frames
    after the start step toward a better fit of the depth (`depth_refine`), which also moves
    a hand off the forearm, and so do the frames fitted instead of held (`held_fit`): both
    are off here, where the start is tested."""
    from hpe_cli.capture.open import CaptureRequest
    from hpe_cli.commands.track import run_track

    cap = tmp_path / "cap"
    random_hand(cap, "fist-only", seed, hand, distance_m, "mesh")
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints
    wrist = {}
    for radius in (ModelParams().forearm_radius_m, 0.0):
        out = tmp_path / f"forearm-{radius}.h5"
        params = ModelParams(forearm_radius_m=radius, depth_refine=False, held_fit=False)
        run_track(CaptureRequest(cap), out, LARGEST, hand=hand, quiet=True, model_params=params)
        joints = read_pose_sequence(out).joints
        assert np.isfinite(joints).all(axis=(1, 2)).mean() >= 0.9
        wrist[radius] = np.nanmean(np.linalg.norm(joints[:, 0] - gt[:, 0], axis=-1)) * 1000
    with_arm, without = wrist[ModelParams().forearm_radius_m], wrist[0.0]
    assert with_arm < 20.0 and with_arm < without - 15.0, wrist


@pytest.mark.parametrize("forearm_axis", [True, False])
def test_a_pointing_hand_whose_palm_normal_tilts_with_its_folded_fingers_is_fit_along_its_forearm(
    tmp_path, forearm_axis
):
    """A pointing hand turning into a victory sign (the first 12 frames of `no-open`, capsules,
    random anatomy 9804, left, 0.74 m, no calibration frame). Four fingertips are found (two
    of them the pointing fingers'), so the detected orientation keeps the palm normal, measured
    partly on the folded fingers, and the hand's axis squared to it comes out 42° from the
    forearm's: a turn the fit's grid does not try, and the fit does not beat the detection,
    which starts the model with the palm turned over (64 mm mean 21-joint error). A fit that
    also starts from the forearm's axis explains the depth better and replaces the detection
    (13 mm). Without that guess the start stays turned over."""
    from hpe_cli.capture.open import CaptureRequest
    from hpe_cli.commands.track import run_track

    cap = tmp_path / "cap"
    random_hand(cap, "no-open", 9804, "left", 0.74, "capsules", max_frames=12)
    gt = read_pose_sequence(cap / GROUND_TRUTH).joints
    out = tmp_path / "poses.h5"
    params = ModelParams(fit_start_forearm_axis=forearm_axis)
    run_track(CaptureRequest(cap), out, hand="left", quiet=True, model_params=params)
    joints = read_pose_sequence(out).joints
    assert np.isfinite(joints).all(axis=(1, 2)).mean() >= 0.9
    err = np.nanmean(np.linalg.norm(joints - gt, axis=-1)) * 1000
    if forearm_axis:
        assert err < 20.0, err
    else:
        assert err > 40.0, err
