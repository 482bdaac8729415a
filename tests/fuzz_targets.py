"""What the fuzz tests attack (tests/test_fuzz.py runs each a few dozen times, bench/fuzz.py for
a time budget): every reader on random bytes and on mutated valid files, and the per-frame
pipeline on random depth images. Each target asserts the documented outcome: a reader returns
what it reads or raises HpeError (one line naming the file); the pipeline returns a FrameResult
whose status is one of the pose sequence's."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
from hypothesis import strategies as st

from hpe_cli.core.errors import HpeError

REPO = Path(__file__).resolve().parents[1]
SAMPLE = REPO / "samples" / "gestures"


def _expect_one_line(e: HpeError, path: Path) -> None:
    msg = str(e)
    assert "\n" not in msg and path.name in msg, msg


def read_depth_frame(path: Path) -> None:
    from hpe_cli.capture.folder import read_depth_file

    try:
        d = read_depth_file(path, 0.001)
    except HpeError as e:
        _expect_one_line(e, path)
        return
    assert d.dtype == np.float32 and d.ndim == 2
    assert np.isfinite(d).all() and (d >= 0).all()


def _reader(module: str, name: str) -> Callable[[Path], None]:
    """A target that reads a file with `module.name` (imported when it runs): it reads, or
    raises HpeError naming the file in one line."""

    def read(path: Path) -> None:
        import importlib

        load = getattr(importlib.import_module(module), name)
        try:
            load(path)
        except HpeError as e:
            _expect_one_line(e, path)

    return read


read_camera = _reader("hpe_cli.core.camera", "load_camera")
read_profile = _reader("hpe_cli.model.profile", "load_profile")
read_params = _reader("hpe_cli.io.params_file", "load_all_params")
read_hand_positions = _reader("hpe_cli.io.hand_positions", "load_hand_positions")


def read_timestamps(path: Path) -> None:
    from hpe_cli.capture.folder import read_timestamps as read

    files = [path.parent / f"{i:06d}.png" for i in range(4)]
    try:
        t = read(path, files)
    except HpeError as e:
        _expect_one_line(e, path)
        return
    assert len(t) == 4 and np.isfinite(t).all() and (np.diff(t) > 0).all()


def read_index(path: Path) -> None:
    from hpe_cli.capture.fakenect import parse_index

    try:
        entries = parse_index(path)
    except HpeError as e:
        _expect_one_line(e, path)
        return
    times = [t for _, t, _ in entries]
    assert entries and all(np.isfinite(times)) and times == sorted(times)


def read_pgm(path: Path) -> None:
    from hpe_cli.capture.fakenect import read_raw_pgm

    try:
        raw = read_raw_pgm(path)
    except HpeError as e:
        _expect_one_line(e, path)
        return
    assert raw.shape == (480, 640)


def read_hdf5(path: Path) -> None:
    """An .h5 file: as a capture (info's reader) and as a pose sequence (export's)."""
    from hpe_cli.capture import open_capture
    from hpe_cli.io.pose_sequence import read_pose_sequence

    try:
        with open_capture(path, fmt="hdf5") as cap:
            for fr in cap:
                assert fr.depth_m.ndim == 2
    except HpeError as e:
        _expect_one_line(e, path)
    try:
        read_pose_sequence(path)
    except HpeError as e:
        _expect_one_line(e, path)


def _valid_pose_file(path: Path) -> None:
    from tests.pose_files import write_estimate

    rng = np.random.default_rng(0)
    write_estimate(path, rng.normal(size=(3, 21, 3)), rng.normal(size=(3, 5, 3)))


def _valid_profile(path: Path) -> None:
    from hpe_cli.model.hand_model import HandShape
    from hpe_cli.model.profile import Profile

    path.write_text(json.dumps(Profile(HandShape.default(), name="x").to_dict()))


def _valid_index(path: Path) -> None:
    path.write_text("".join(f"d-{1.0 + i / 30:.6f}-{i}.pgm\n" for i in range(3)))


def _valid_pgm(path: Path) -> None:
    path.write_bytes(b"P5 640 480 65535\n" + np.full((480, 640), 800, ">u2").tobytes())


PARAMS = '{"knn": 6, "model": {"smoothing": false}}'
read_hands = read_hand_positions

# (file name, valid file maker (None: copy SAMPLE/name), target)
TARGETS: dict[str, tuple[str, Callable[[Path], None] | None, Callable[[Path], None]]] = {
    "png": ("000000.png", None, read_depth_frame),
    "tiff": ("000000.tif", None, read_depth_frame),
    "exr": ("000000.exr", None, read_depth_frame),
    "npy": ("000000.npy", None, read_depth_frame),
    "camera": ("camera.json", None, read_camera),
    "timestamps": ("timestamps.csv", None, read_timestamps),
    "index": ("INDEX.txt", _valid_index, read_index),
    "pgm": ("d-1.0-0.pgm", _valid_pgm, read_pgm),
    "profile": ("profile.json", _valid_profile, read_profile),
    "params": (
        "params.json",
        lambda p: p.write_text('{"knn": 6, "model": {"smoothing": false}}'),
        read_params,
    ),
    "hand_positions": (
        "hands.csv",
        lambda p: p.write_text("frame,u,v\n0,320,240\n"),
        read_hand_positions,
    ),
    "hdf5": ("poses.h5", _valid_pose_file, read_hdf5),
}


def valid_file(kind: str, folder: Path) -> Path:
    """A valid file of `kind` in `folder` (made once)."""
    import cv2

    name, make, _ = TARGETS[kind]
    path = folder / name
    if path.exists():
        return path
    if make is not None:
        make(path)
    elif kind == "png" or kind in ("camera", "timestamps"):
        shutil.copy(SAMPLE / name, path)
    else:
        depth = cv2.imread(str(SAMPLE / "000000.png"), cv2.IMREAD_UNCHANGED)
        if kind == "tiff":
            cv2.imwrite(str(path), depth)
        elif kind == "npy":
            np.save(path, depth)
        else:
            import OpenEXR

            z = (depth.astype(np.float32) / 1000.0).astype(np.float32)
            with OpenEXR.File({"type": OpenEXR.scanlineimage}, {"Z": z}) as f:
                f.write(str(path))
    return path


mutations = st.lists(
    st.tuples(
        st.sampled_from(["flip", "cut", "insert", "zero"]),
        st.floats(0, 1),
        st.binary(min_size=1, max_size=8),
    ),
    min_size=1,
    max_size=4,
)


def mutate(data: bytes, edits) -> bytes:
    """`data` changed by `edits` (kind, where as a fraction of the length, bytes)."""
    b = bytearray(data)
    for kind, where, chunk in edits:
        i = min(int(where * len(b)), max(len(b) - 1, 0))
        if kind == "flip" and b:
            b[i] ^= chunk[0] or 0xFF
        elif kind == "cut":
            del b[i:]
        elif kind == "insert":
            b[i:i] = chunk
        elif kind == "zero" and b:
            b[i : i + len(chunk) * 64] = bytes(len(b[i : i + len(chunk) * 64]))
    return bytes(b)


def attack_file(kind: str, folder: Path, data: bytes) -> None:
    """Write `data` as a file of `kind` in `folder` and read it with its reader."""
    name, _, target = TARGETS[kind]
    path = folder / "case" / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(data)
    target(path)


@st.composite
def depth_images(draw) -> np.ndarray:
    """Depth images (480, 640) float32 m: all zeros, all at the maximum, NaN and inf patches,
    noise, and blobs (ellipses) at random depths."""
    kind = draw(st.sampled_from(["zeros", "max", "noise", "blobs", "nan"]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    if kind == "zeros":
        return np.zeros((480, 640), np.float32)
    if kind == "max":
        return np.full((480, 640), draw(st.sampled_from([8.0, 65.535, 1e30])), np.float32)
    if kind == "noise":
        d = rng.uniform(0.0, draw(st.floats(0.3, 10.0)), (480, 640)).astype(np.float32)
        d[rng.random((480, 640)) < draw(st.floats(0, 1))] = 0
        return d
    import cv2

    d = np.zeros((480, 640), np.float32)
    if kind == "nan":
        d[:] = rng.uniform(0.4, 2.0)
    for _ in range(draw(st.integers(1, 6))):
        centre = (int(rng.integers(0, 640)), int(rng.integers(0, 480)))
        axes = (int(rng.integers(1, 200)), int(rng.integers(1, 200)))
        cv2.ellipse(
            d, centre, axes, float(rng.uniform(0, 180)), 0, 360, float(rng.uniform(0.3, 3.0)), -1
        )
    if kind == "nan":
        d[rng.random((480, 640)) < 0.3] = np.nan
        d[rng.random((480, 640)) < 0.01] = np.inf
    return d


def run_pipeline(pipe, depth: np.ndarray) -> None:
    from hpe_cli.io.pose_sequence import FRAME_STATUS

    res = pipe.process(depth)
    assert res.status in FRAME_STATUS
    if res.found:
        tips = res.fingertips[np.isfinite(res.fingertips[:, 0])]
        assert np.isfinite(tips).all()
