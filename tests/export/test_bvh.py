"""BVH export: read back by bvhio and by our reader, it reproduces /joints; resampling, held frames,
HumanIK names."""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np
import pytest

from hpe_cli.commands.export import UNIT_SCALE, export, load_poses
from hpe_cli.model.hand_model import JOINT_NAMES, PARENTS, TIP_JOINTS
from tests.bvh_reader import read_bvh
from tests.capture_files import temporaries
from tests.pose_files import CASES, FPS, FRAMES, joints_of, max_error_mm, to_camera

pytestmark = pytest.mark.filterwarnings("ignore::PendingDeprecationWarning")  # bvhio's glm


def bvhio_positions(path: Path) -> np.ndarray:
    """World positions (F, 21, 3) of the 16 joints and 5 End Sites, as bvhio computes them."""
    import bvhio
    import glm

    root = bvhio.readAsHierarchy(str(path))
    raw = bvhio.readAsBvh(str(path))
    layout = [j for j, _, _ in root.layout()]
    plain = [j for j, _, _ in raw.Root.layout()]
    root.loadRestPose()
    rest = [glm.quat(j.RotationWorld) for j in layout]
    out = np.zeros((raw.FrameCount, 21, 3))
    for f in range(raw.FrameCount):
        root.loadPose(f)
        k = 0
        for j, b, r in zip(layout, plain, rest, strict=True):
            out[f, k] = list(j.PositionWorld)
            k += 1
            if not b.Children:  # the End Site, in the joint's bvhio (bone-aligned) space
                out[f, k] = list(j.PositionWorld + j.RotationWorld * (glm.inverse(r) * b.EndSite))
                k += 1
    return out


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_bvh_forward_kinematics_reproduces_joints(truths, tmp_path, case):
    gt = truths[case]
    joints = joints_of(gt)
    with h5py.File(gt) as f:
        t = f["timestamps"][:]
        bone_lengths = f["bone_lengths"][:].astype(np.float64)
    for up in ("y", "z"):
        for units in ("mm", "cm", "m"):
            out = tmp_path / f"{up}-{units}.bvh"
            res = export(gt, out, units=units, up=up)
            assert res.frames == FRAMES and not res.resampled and not res.held
            assert not temporaries(tmp_path)
            b = read_bvh(out)
            # 16 joints + 5 End Sites: the 21-joint layout, in its order
            assert len(b.names) == 21 and b.end_site.sum() == 5
            assert np.flatnonzero(b.end_site).tolist() == TIP_JOINTS.tolist()
            assert [b.names[j] for j in range(21) if not b.end_site[j]] == [
                n for j, n in enumerate(JOINT_NAMES) if j not in TIP_JOINTS
            ]
            assert b.parents.tolist() == PARENTS.tolist()
            assert len(b.channels[0]) == 6 and all(len(c) == 3 for c in b.channels[1:] if c)
            assert b.frames == FRAMES
            assert b.frame_time == pytest.approx(np.median(np.diff(t)), rel=1e-6)
            # OFFSETs: the calibrated bones, in the unit asked for
            lengths = np.linalg.norm(b.offsets[1:], axis=1) / UNIT_SCALE[units]
            np.testing.assert_allclose(lengths, bone_lengths[1:], atol=2e-6)
            ours = max_error_mm(to_camera(b.positions(), up, units), joints)
            theirs = max_error_mm(to_camera(bvhio_positions(out), up, units), joints)
            assert len(ours) == FRAMES  # the hand is in view in every frame
            assert ours.max() < 1.0, (up, units, ours.max())
            assert theirs.max() < 1.0, (up, units, theirs.max())
    # --up y/z: the world's up axis is the camera's −y
    b = read_bvh(tmp_path / "z-m.bvh")
    assert b.motion[0, 2] == pytest.approx(-joints[0, 0, 1], abs=1e-5)


def test_bvh_irregular_timestamps_are_resampled(gt, tmp_path):
    joints = joints_of(gt)
    dt = 1.0 / FPS
    t = np.arange(FRAMES) * dt
    t[1::2] += 0.3 * dt  # odd frames late: steps 1.3 dt, 0.7 dt, …
    with h5py.File(gt, "r+") as f:
        f["timestamps"][:] = t
    res = export(gt, tmp_path / "a.bvh")  # default rate: the median step
    b = read_bvh(tmp_path / "a.bvh")
    assert res.resampled and b.frame_time == pytest.approx(np.median(np.diff(t)), rel=1e-6)
    assert b.frames == int(np.floor(t[-1] / b.frame_time + 1e-6)) + 1
    res = export(gt, tmp_path / "b.bvh", fps=FPS, units="m")
    b = read_bvh(tmp_path / "b.bvh")
    assert res.resampled and b.frame_time == pytest.approx(dt, rel=1e-6)
    assert b.frames == int(np.floor(t[-1] / dt + 1e-6)) + 1
    p = to_camera(b.positions(), "y", "m")
    # even grid times are input frames: exact
    assert max_error_mm(p[::2], joints[: b.frames : 2]).max() < 1.0
    # every grid time: the model's pose interpolated there (angles and wrist lerped,
    # hand rotation slerped), which is what slerping each joint's rotation gives
    from scipy.spatial.transform import Rotation, Slerp

    from hpe_cli.model.hand_model import forward_kinematics

    d = load_poses(gt, model=True)
    g = np.arange(b.frames) * dt
    angles = np.stack([np.interp(g, t, a) for a in d.angles.T], axis=1)
    rot = Slerp(t, Rotation.from_quat(d.rotation[:, [1, 2, 3, 0]]))(g).as_matrix()
    pos = np.stack([np.interp(g, t, x) for x in d.position.T], axis=1)
    fk, _ = forward_kinematics(d.profile.shape, angles, rot, pos)
    assert max_error_mm(p, fk).max() < 1.0
    # regular timestamps with --out-fps at their own rate: the frames themselves
    with h5py.File(gt, "r+") as f:
        f["timestamps"][:] = np.arange(FRAMES) * dt
    export(gt, tmp_path / "c.bvh", fps=FPS, units="mm")
    b = read_bvh(tmp_path / "c.bvh")
    assert b.frames == FRAMES
    assert max_error_mm(to_camera(b.positions(), "y", "mm"), joints).max() < 1.0


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_bvh_humanik_names(truths, tmp_path, case):
    out = tmp_path / "hik.bvh"
    export(truths[case], out, names="humanik")
    b = read_bvh(out)
    side = "Right" if case[1] == "right" else "Left"
    joints = [n for n, e in zip(b.names, b.end_site, strict=True) if not e]
    want = [f"{side}Hand"]
    for finger in ("Thumb", "Index", "Middle", "Ring", "Pinky"):
        want += [f"{side}Hand{finger}{k}" for k in (1, 2, 3)]
    assert joints == want
    text = out.read_text()
    assert f"ROOT {side}Hand\n" in text and text.count("End Site") == 5
