"""A real Kinect v1 recording (../shared/data/kinect1-desk, libfreenect's fakenect-record): read
directly and through libfreenect's own fakenect into `hpe record`, tracked without a crash, and
only what the depth shows is reported."""

import h5py
import numpy as np
import pytest

from tests.cli.test_record import needs_fakenect, run_fakenect


@pytest.fixture
def desk(shared):
    path = shared / "data" / "kinect1-desk"
    if not (path / "INDEX.txt").is_file():
        pytest.skip(f"{path}: the real Kinect v1 recording is not there")
    return path


def _check_track(out):
    with h5py.File(out) as f:
        status = f["frame_status"][:]
        tips = f["fingertips"][:]
        joints = f["joints"][:]
    assert len(status) == 40 and set(np.unique(status)) <= {0, 1, 3, 5}
    n_tips = np.isfinite(tips[..., 0]).sum(axis=1)
    assert (n_tips <= 5).all()
    # resting, curled hands among bodies and a desk: never a full open hand of five tips
    assert np.mean(n_tips == 5) < 0.1
    # where the model reports a hand, all 21 joints are there; elsewhere none
    has = np.isfinite(joints).all(axis=(1, 2))
    assert np.array_equal(has, np.isin(status, [0, 3, 5]))


def test_the_real_recording_is_read_and_tracked(desk, tmp_path, run_hpe):
    r = run_hpe("info", str(desk), "--json")
    assert r.returncode == 0 and '"source": "fakenect"' in r.stdout and '"frames": 40' in r.stdout
    out = tmp_path / "desk.h5"
    r = run_hpe("track", str(desk), "-o", str(out))
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    _check_track(out)
    # the nearest hand-sized blob (0.52 m, bottom left) is an arm or a lap: no fingers that fit
    # a hand, and a curled model fitted to its depth leaves a fifth of its points off it
    with h5py.File(out) as f:
        assert not np.isfinite(f["joints"][:]).any()


@needs_fakenect
def test_the_real_recording_through_libfreenect_into_record_and_track(desk, tmp_path, run_hpe):
    rec = tmp_path / "rec"
    r = run_fakenect(desk, "record", "-o", str(rec), "--count", "40", "-q")
    assert r.returncode == 0, r.stderr
    r = run_hpe("info", str(rec), "--json")
    assert r.returncode == 0 and '"frames": ' in r.stdout
    out = tmp_path / "rec.h5"
    r = run_hpe("track", str(rec), "-o", str(out), "--no-model", "-q")
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert 30 <= len(f["frame_status"]) <= 40  # fakenect may stop before the last frame
