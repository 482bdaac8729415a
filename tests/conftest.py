"""Fixtures shared by the whole suite: the `hpe` command in a subprocess and the shared paths."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from tests.pose_files import CASES, FPS, FRAMES, TIPS

_REPO = Path(__file__).resolve().parents[1]


def _run_hpe(*args: str) -> subprocess.CompletedProcess:
    """Run the `hpe` command in a subprocess; returns the CompletedProcess (text)."""
    return subprocess.run([sys.executable, "-m", "hpe_cli", *args], capture_output=True, text=True)


@pytest.fixture(scope="session")
def run_hpe():
    """The function that runs `python -m hpe_cli ARGS…` and returns its CompletedProcess."""
    return _run_hpe


@pytest.fixture(scope="session")
def repo() -> Path:
    """The checkout's root folder."""
    return _REPO


@pytest.fixture(scope="session")
def shared(repo) -> Path:
    """The shared data: CI and developers have shared/ beside the checkout (../shared);
    HPE_SHARED overrides it."""
    return Path(os.environ.get("HPE_SHARED", repo.parent / "shared"))


def _sr305(shared: Path, name: str) -> Path:
    path = shared / "data" / "sr305-hands" / name
    if not path.is_dir():
        pytest.skip("shared SR305 data not present")
    return path


@pytest.fixture(scope="session")
def sr305_open(shared) -> Path:
    """The SR305 capture of open palms (8 frames); the test is skipped without it."""
    return _sr305(shared, "20210326-230536")


@pytest.fixture(scope="session")
def sr305_bent(shared) -> Path:
    """The SR305 capture of bent fingers; the test is skipped without it."""
    return _sr305(shared, "20210326-231615")


# ---- synthetic data shared by tests in several folders (made once, read only) ---------------


@pytest.fixture(scope="session")
def truth(tmp_path_factory):
    """A 5-frame synthetic capture; returns (path of ground_truth.h5, its arrays).
    (evaluation/test_metrics.py, cli/test_evaluate.py)"""
    from hpe_cli.commands.synth import GROUND_TRUTH, write_synthetic

    out = tmp_path_factory.mktemp("synth") / "cap"
    write_synthetic(out, script="open-close", seed=5, max_frames=5, wall=False)
    path = out / GROUND_TRUTH
    with h5py.File(path) as f:
        arrays = {k: f[k][:] for k in ("joints", "fingertips", "visible", "frame_status")}
    assert arrays["visible"][:, TIPS].sum() >= 10  # enough visible tips for the checks
    return path, arrays


@pytest.fixture(scope="session")
def truths(tmp_path_factory) -> dict[tuple[str, str], Path]:
    """Ground truths written by `hpe synth` (in-process): two scripts, both hands.
    (export/, cli/test_export.py, commands/test_export.py)"""
    from hpe_cli.commands.synth import GROUND_TRUTH, write_synthetic

    root = tmp_path_factory.mktemp("gt")
    out = {}
    for script, hand in CASES:
        cap = root / f"{script}-{hand}"
        write_synthetic(cap, script=script, hand=hand, fps=FPS, max_frames=FRAMES, wall=False)
        out[(script, hand)] = cap / GROUND_TRUTH
    return out


@pytest.fixture
def gt(truths, tmp_path) -> Path:
    """A private copy of the right-hand ground truth, free to edit."""
    p = tmp_path / "gt.h5"
    shutil.copy(truths[CASES[0]], p)
    return p


@pytest.fixture(scope="session")
def open_hands(tmp_path_factory, run_hpe):
    """Two calibration captures: a right hand at 0.6 m, a small left hand at 0.75 m.
    (model/test_calibration.py, cli/test_calibrate.py, cli/test_track.py)"""
    out = {}
    for name, args in {
        "right": ["--seed", "61", "--distance", "0.6", "--hand", "right"],
        "left": ["--seed", "62", "--distance", "0.75", "--hand", "left", "--hand-scale", "0.9"],
    }.items():
        d = tmp_path_factory.mktemp("cal") / name
        r = run_hpe("synth", "-o", str(d), "--script", "calibration", "--count", "10", "-q", *args)
        assert r.returncode == 0, r.stderr
        out[name] = d
    return out
