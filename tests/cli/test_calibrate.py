"""`hpe calibrate` end to end: the hand told by its thumb, a valid profile, the frames it picks,
errors."""

import json

import numpy as np
import pytest

from hpe_cli.model.params import ModelParams
from hpe_cli.model.profile import load_profile
from tests.pose_files import _truth


@pytest.mark.parametrize("hand", ["right", "left"])
def test_calibrate_tells_the_hand_by_its_thumb(open_hands, tmp_path, hand, run_hpe):
    """Without --hand, the thumb's side decides (the palm toward the camera, as calibration
    asks); the profile is of that hand and says so."""
    out = tmp_path / "p.json"
    r = run_hpe("calibrate", str(open_hands[hand]), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert f"no --hand: a {hand} hand" in r.stderr
    assert load_profile(out).hand == hand


def test_hpe_calibrate_writes_a_valid_profile(open_hands, tmp_path, run_hpe):
    out = tmp_path / "ann.json"
    r = run_hpe("calibrate", str(open_hands["right"]), "-o", str(out), "--name", "ann", "--scores")
    assert r.returncode == 0, r.stderr
    assert "calibrated on frames" in r.stderr and "finger lengths (mm)" in r.stderr
    prof = load_profile(out)
    truth, _ = _truth(open_hands["right"])
    assert prof.name == "ann" and prof.hand == "right"
    assert prof.source["frames"] == json.loads(r.stdout)["frames_used"]
    assert 1 <= len(prof.source["frames"]) <= ModelParams().max_calibration_frames
    # the target: every finger length within 5 mm
    assert np.abs(prof.shape.finger_lengths - truth.shape.finger_lengths).max() < 0.005
    # fingertip radii measured across the silhouette (the sensor's ragged edges lose a little)
    assert np.abs(prof.shape.radii[:, 2] - truth.shape.radii[:, 2]).max() < 0.0015
    # one chosen frame; an out-of-range frame; no overwrite without --force
    pick = prof.source["frames"][-1]
    r = run_hpe(
        "calibrate", str(open_hands["right"]), "-o", str(out), "--frame", str(pick), "--force"
    )
    assert r.returncode == 0 and load_profile(out).source["frames"] == [pick]
    r = run_hpe("calibrate", str(open_hands["right"]), "-o", str(out), "--frame", "99", "--force")
    assert r.returncode == 2 and "outside" in r.stderr
    r = run_hpe("calibrate", str(open_hands["right"]), "-o", str(out))
    assert r.returncode == 2 and "exists already" in r.stderr


def _calibrated_on(run_hpe, tmp_path, script: str, seed: int):
    """`hpe synth` of a pose script (TOML text), then `hpe calibrate --scores` on it: the
    capture and the frames the profile used."""
    path = tmp_path / "script.toml"
    path.write_text(script)
    cap = tmp_path / "c"
    r = run_hpe("synth", "-o", str(cap), "--script", str(path), "--seed", str(seed), "-q")
    assert r.returncode == 0, r.stderr
    r = run_hpe("calibrate", str(cap), "-o", str(tmp_path / "p.json"), "--scores")
    assert r.returncode == 0, r.stderr
    return cap, json.loads(r.stdout)["frames_used"]


def test_calibration_picks_open_frames_and_explains_when_none_qualifies(tmp_path, run_hpe):
    cap, used = _calibrated_on(
        run_hpe,
        tmp_path,
        'fps = 10\n[[key]]\nt = 0.0\npose = "fist"\n[[key]]\nt = 0.6\npose = "fist"\n'
        '[[key]]\nt = 1.0\npose = "open"\n[[key]]\nt = 1.4\npose = "open"\n',
        63,
    )
    assert used and min(used) >= 9  # only frames of the open hand
    # a fist only: no frame qualifies, and the message says what to do
    r = run_hpe("calibrate", str(cap), "-o", str(tmp_path / "q.json"), "--frame", "2")
    assert r.returncode == 2 and "stretched" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "q.json").exists()


_BENT_30 = ", ".join(
    f"{f}_{j} = {a}"
    for f in ("index", "middle", "ring", "little")
    for j, a in (("mcp_flex", 10), ("pip_flex", 14), ("dip_flex", 9))
)


def test_calibration_prefers_stretched_fingers_to_slightly_bent_ones(tmp_path, run_hpe):
    """Fingers bent by about 33° in all (10° + 14° + 9°) are still separated and hardly
    shorter from MCP to tip, but they are not stretched: the frames used are the open ones."""
    keys = [("0.0", ""), ("0.6", ""), ("1.2", _BENT_30), ("2.4", _BENT_30)]
    script = "fps = 10\n" + "".join(
        f'[[key]]\nt = {t}\npose = "open"\n' + (f"angles = {{ {a} }}\n" if a else "")
        for t, a in keys
    )
    _, used = _calibrated_on(run_hpe, tmp_path, script, 71)
    assert used and max(used) < 12  # none from the bent hand (t ≥ 1.2 s)


def test_count_parameters_must_be_at_least_one(open_hands, tmp_path, run_hpe):
    params = tmp_path / "p.json"
    params.write_text('{"model": {"max_calibration_frames": 0}}')
    r = run_hpe(
        "calibrate",
        str(open_hands["right"]),
        "-o",
        str(tmp_path / "p.json5"),
        "--params",
        str(params),
    )
    assert r.returncode == 2 and "must be within 1–10000" in r.stderr
    assert "Traceback" not in r.stderr
