"""`hpe synth`: write a synthetic capture and its ground truth (a pose sequence) to disk."""

from __future__ import annotations

import time
from contextlib import ExitStack
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hpe_cli.core.camera import KINECT_V1, write_camera
from hpe_cli.core.output import check_output
from hpe_cli.io.pose_sequence import TRUTH_SERIES, PoseWriter
from hpe_cli.model.hand_model import ANGLE_NAMES, JOINT_NAMES, PARENTS, HandShape
from hpe_cli.synth import joint_radii, synthesize
from hpe_cli.synth.kinect_noise import KinectNoise
from hpe_cli.synth.script import load_script, sample_script

GROUND_TRUTH = "ground_truth.h5"


@dataclass
class SynthResult:
    """What `write_synthetic` wrote."""

    out: Path
    frames: int
    script: str
    seconds: float


def truth_writer(path: Path, shape: HandShape, attrs: dict) -> PoseWriter:
    """A PoseWriter for ground truth in the layout that `hpe track` writes."""
    static = {
        "joint_names": np.array(JOINT_NAMES),
        "joint_angle_names": np.array(ANGLE_NAMES),
        "skeleton_parents": PARENTS.astype(np.int16),
        "bone_lengths": shape.bone_lengths().astype(np.float32),
        "finger_lengths": shape.finger_lengths.astype(np.float32),
        "joint_radii": joint_radii(shape).astype(np.float32),
    }
    from hpe_cli.model.profile import Profile

    prof = Profile(shape, name="synth", source={"method": "ground truth of hpe synth"})
    attrs = {**attrs, "profile": prof.to_dict()}
    return PoseWriter(path, TRUTH_SERIES, static=static, attrs=attrs, force=True)


ANATOMY_STREAM = 0x616E6174  # the random stream of --anatomy random, apart from the frames'
RENDERERS = ("capsules", "mesh")


def _hand(anatomy: str, seed: int, scale: float, hand: str):
    """(HandShape, Anatomy or None) of --anatomy average|random|FILE."""
    from hpe_cli.model.anatomy import Anatomy, average_anatomy, random_anatomy

    if anatomy == "average":
        a = average_anatomy(scale)
    elif anatomy == "random":
        a = random_anatomy(np.random.default_rng((seed, ANATOMY_STREAM))).scaled(scale)
    else:
        from dataclasses import replace

        from hpe_cli.core.json_file import read_json
        from hpe_cli.model.profile import PROFILE_FORMAT, Profile

        doc = read_json(anatomy, "anatomy")
        if isinstance(doc, dict) and doc.get("format") == PROFILE_FORMAT:
            shape = Profile.from_dict(doc, source=str(anatomy)).shape
            return replace(shape, side=hand), None
        a = Anatomy.from_dict(doc, source=str(anatomy)).scaled(scale)
    return a.to_shape(hand), a


def write_synthetic(
    out: Path,
    script: str = "gestures",
    seed: int = 0,
    hand: str = "right",
    scale: float = 1.0,
    distance_m: float = 0.6,
    out_format: str = "folder",
    fps: float | None = None,
    max_frames: int | None = None,
    noise: bool = True,
    wall: bool = True,
    force: bool = False,
    quiet: bool = True,
    anatomy: str = "average",
    renderer: str = "capsules",
) -> SynthResult:
    """Render `script` into `out` (a depth folder or a fakenect recording) plus ground truth.

    `anatomy`: "average" (HandShape.default scaled by `scale`), "random" (an adult hand drawn
    from the population ranges with `seed`, model/anatomy.py) or the path of an anatomy JSON
    or a calibration profile; `renderer`: "capsules" or "mesh" (synth/mesh_hand.py)."""
    from hpe_cli.capture.fakenect import FakenectWriter
    from hpe_cli.capture.folder import DepthFolderWriter
    from hpe_cli.core.progress import Progress

    parsed, name = load_script(script)
    track = sample_script(parsed, fps=fps, name=name)
    n = len(track.times) if max_frames is None else min(max_frames, len(track.times))
    shape, anat = _hand(anatomy, seed, scale, hand)
    from hpe_cli.synth.mesh_hand import Flesh, random_flesh

    flesh = Flesh()
    if anatomy == "random":
        flesh = random_flesh(np.random.default_rng((seed, ANATOMY_STREAM + 1)), anat.breadth_scale)
    camera = KINECT_V1
    rate = fps or parsed["fps"]
    kn = KinectNoise() if noise else None
    attrs = {
        "kind": "ground_truth",
        "source": f"hpe synth --script {script} --seed {seed}",
        "camera": camera.to_dict(),
        "hand": hand,
        "scale": scale,
        "distance_m": distance_m,
        "seed": seed,
        "script": name,
        "noise": asdict(kn) if kn else {},  # {}: --no-noise
        "wall": wall,
        "renderer": renderer,
    }
    if anat is not None:
        attrs["anatomy"] = anat.to_dict()
    attrs["flesh"] = asdict(flesh)
    out = check_output(out, force, folder=True)
    t0 = time.monotonic()
    progress = Progress(n, quiet=quiet)
    with ExitStack() as stack:
        if out_format == "fakenect":
            cap = stack.enter_context(
                FakenectWriter(out, start_time=1000.0, fps=rate, overwrite=force, command="synth")
            )
            write_camera(cap.tmp / "camera.json", camera)
        else:
            cap = stack.enter_context(
                DepthFolderWriter(out, camera, fps=rate, overwrite=force, command="synth")
            )
        gt = stack.enter_context(truth_writer(cap.tmp / GROUND_TRUTH, shape, attrs))
        frames = synthesize(
            track, shape, distance_m, seed, camera, kn, wall=wall, renderer=renderer, flesh=flesh
        )
        for fr in frames:
            if fr.index >= n:
                break
            if out_format == "fakenect":
                cap.write_raw(fr.raw, fr.timestamp_s)
            else:
                cap.write(fr.depth_m, fr.timestamp_s)
            gt.append({"timestamps": fr.timestamp_s, **fr.truth})
            progress.update()
        progress.close()
    return SynthResult(out, n, name, time.monotonic() - t0)
