"""docs/errors.md, row by row: each bad input or option gives its exit code and one error line
that names the file and says what the table says, with no traceback."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
SAMPLE = REPO / "samples" / "gestures"
N_FRAMES = 4


def _capture(tmp: Path, name: str = "cap") -> Path:
    """The first N_FRAMES frames of the shipped sample: PNGs, camera.json, timestamps.csv."""
    out = tmp / name
    out.mkdir()
    for i in range(N_FRAMES):
        shutil.copy(SAMPLE / f"{i:06d}.png", out)
    shutil.copy(SAMPLE / "camera.json", out)
    rows = [f"{i:06d}.png,{i / 30:.6f}" for i in range(N_FRAMES)]
    (out / "timestamps.csv").write_text("frame,seconds\n" + "\n".join(rows) + "\n")
    return out


def _times(tmp: Path, seconds: list[str]) -> tuple[list[str], str]:
    cap = _capture(tmp)
    rows = [f"{i:06d}.png,{s}" for i, s in enumerate(seconds)]
    (cap / "timestamps.csv").write_text("frame,seconds\n" + "\n".join(rows) + "\n")
    return ["info", str(cap)], "timestamps.csv"


def _camera(tmp: Path, **change) -> tuple[list[str], str]:
    cap = _capture(tmp)
    cam = json.loads((cap / "camera.json").read_text())
    (cap / "camera.json").write_text(json.dumps({**cam, **change}))
    return ["info", str(cap)], "camera.json"


def _params(tmp: Path, text: str) -> list[str]:
    (tmp / "p.json").write_text(text)
    return ["track", str(_capture(tmp)), "-o", str(tmp / "p.h5"), "--params", str(tmp / "p.json")]


def case_missing_option(tmp):
    return ["track", str(_capture(tmp))], "hpe track"


def case_unknown_option(tmp):
    return ["info", str(_capture(tmp)), "--nope"], "--nope"


def case_unknown_command(tmp):
    return ["bogus"], "bogus"


def case_no_such_input(tmp):
    return ["info", str(tmp / "nowhere")], "nowhere"


def case_timestamps_backwards(tmp):
    return _times(tmp, ["0", "0.1", "0.05", "0.2"])


def case_timestamps_repeated(tmp):
    return _times(tmp, ["0", "0.1", "0.1", "0.2"])


def case_timestamps_nan(tmp):
    return _times(tmp, ["0", "nan", "0.1", "0.2"])


def case_index_backwards(tmp):
    from hpe_cli.capture.fakenect import FakenectWriter

    out = tmp / "rec"
    with FakenectWriter(out) as w:
        for t in (0.0, 0.1, 0.2):
            w.write(np.full((480, 640), 0.8, np.float32), t)
    index = out / "INDEX.txt"
    lines = index.read_text().splitlines()
    depth = [i for i, line in enumerate(lines) if line.startswith("d-")]
    lines[depth[0]], lines[depth[1]] = lines[depth[1]], lines[depth[0]]
    index.write_text("\n".join(lines) + "\n")
    return ["info", str(out), "-q"], "INDEX.txt"


def case_camera_cx_off_image(tmp):
    return _camera(tmp, cx=1e9)


def case_camera_fx_implausible(tmp):
    return _camera(tmp, fx=1e-300)


def case_frame_twice(tmp):
    cap = _capture(tmp)
    np.save(cap / "000000.npy", np.zeros((480, 640), np.uint16))
    return ["info", str(cap)], "cap"


def case_tiff_stack(tmp):
    import cv2

    out = tmp / "tif"
    out.mkdir()
    cv2.imwritemulti(str(out / "000000.tif"), [np.full((480, 640), 800, np.uint16)] * 10)
    return ["track", str(out), "-o", str(tmp / "t.h5"), "-q"], "000000.tif"


def case_exr_without_depth(tmp):
    import OpenEXR

    out = tmp / "exr"
    out.mkdir()
    header = {"type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, {"RGB": np.zeros((480, 640, 3), np.float32)}) as f:
        f.write(str(out / "000000.exr"))
    return ["track", str(out), "-o", str(tmp / "e.h5"), "--strict", "-q"], "000000.exr"


def case_corrupt_frame_strict(tmp):
    cap = _capture(tmp)
    png = cap / "000002.png"
    png.write_bytes(png.read_bytes()[:100])
    return ["track", str(cap), "-o", str(tmp / "c.h5"), "--strict", "-q"], "000002.png"


def case_hdf5_newer_version(tmp):
    import h5py

    from hpe_cli.capture import KINECT_V1
    from hpe_cli.capture.hdf5 import Hdf5CaptureWriter

    path = tmp / "cap.h5"
    with Hdf5CaptureWriter(path, KINECT_V1) as w:
        w.write(np.full((480, 640), 0.8, np.float32), 0.0)
    with h5py.File(path, "r+") as f:
        f.attrs["format_version"] = np.int64(99)
    return ["info", str(path)], "cap.h5"


def case_params_infinite(tmp):
    return _params(tmp, '{"knn": 1e400}'), "p.json"


def case_params_nan(tmp):
    return _params(tmp, '{"min_depth_m": NaN}'), "p.json"


def case_params_out_of_range(tmp):
    return _params(tmp, '{"closing_radius_m": 1e9}'), "p.json"


def case_params_min_above_max(tmp):
    return _params(tmp, '{"min_depth_m": 2.0}'), "p.json"


def case_profile_not_a_hand(tmp):
    from hpe_cli.model.hand_model import FINGERS, HandShape
    from hpe_cli.model.profile import Profile

    d = Profile(HandShape.default(), name="tiny").to_dict()
    for f in FINGERS:
        d["phalanx_lengths_m"][f] = [1e-9, 1e-9, 1e-9]
        d["finger_lengths_m"][f] = 3e-9
    (tmp / "tiny.json").write_text(json.dumps(d))
    cap = _capture(tmp)
    return ["track", str(cap), "-o", str(tmp / "p.h5"), "--profile", str(tmp / "tiny.json")], (
        "tiny.json"
    )


def _positions(tmp: Path, rows: list[str]) -> tuple[list[str], str]:
    (tmp / "hands.csv").write_text("frame,u,v\n" + "\n".join(rows) + "\n")
    cap = _capture(tmp)
    args = ["track", str(cap), "-o", str(tmp / "p.h5"), "--no-model", "-q"]
    return [*args, "--hand-positions", str(tmp / "hands.csv")], "hands.csv"


def case_hand_positions_twice(tmp):
    return _positions(tmp, ["0,320,240", "1,320,240", "1,321,241"])


def case_hand_positions_beyond(tmp):
    return _positions(tmp, ["0,320,240", "500,320,240"])


def case_script_too_long(tmp):
    (tmp / "long.toml").write_text("duration = 1e9\n[[key]]\nt = 0\n")
    return ["synth", "-o", str(tmp / "out"), "--script", str(tmp / "long.toml"), "--count", "2"], (
        "long.toml"
    )


def case_empty_pose_file(tmp):
    from tests.pose_files import write_estimate

    path = write_estimate(tmp / "empty.h5", np.zeros((0, 21, 3)), np.zeros((0, 5, 3)))
    return ["export", str(path), "-o", str(tmp / "x.csv")], "empty.h5"


def case_fakenect_unplayable(tmp):
    """`fakenect REC hpe record …` sets FAKENECT_PATH; libfakenect itself would print its
    complaint on stdout and exit 1."""
    (tmp / "rec").mkdir()
    env = {"FAKENECT_PATH": str(tmp / "rec")}
    return ["record", "-o", str(tmp / "out"), "--count", "2"], "INDEX.txt", env


_BUG = """
import sys
import hpe_cli.cli.info as info
def bug(*args, **kwargs):
    return 1 / 0
info.command.callback = bug
from hpe_cli.cli.main import cli
cli(prog_name="hpe")
"""


def case_internal_error(tmp):
    return ["info", str(_capture(tmp))], "ZeroDivisionError"


def _rows() -> dict[str, tuple[str, int]]:
    """docs/errors.md's table: id → (what the tool says, exit code)."""
    text = (REPO / "docs" / "errors.md").read_text(encoding="utf-8")
    table = text.split("<!-- errors table -->")[1].split("<!-- end -->")[0]
    rows = {}
    for line in table.strip().splitlines()[2:]:
        cells = [c.strip() for c in line.strip("|").split("|")]
        rows[cells[0].strip("`")] = (cells[2].strip("`"), int(cells[3]))
    return rows


ROWS = _rows()
CASES = {name[5:].replace("_", "-"): fn for name, fn in globals().items() if name[:5] == "case_"}


def test_every_row_of_the_table_has_a_case_and_every_case_a_row():
    assert sorted(ROWS) == sorted(CASES)


def _run(
    args: list[str], bug: bool = False, env: dict | None = None
) -> subprocess.CompletedProcess:
    import os

    head = [sys.executable, "-c", _BUG] if bug else [sys.executable, "-m", "hpe_cli"]
    env = {**os.environ, **(env or {})}
    return subprocess.run([*head, *args], capture_output=True, text=True, cwd=REPO, env=env)


@pytest.mark.parametrize("case", sorted(ROWS))
def test_an_error_is_one_line_that_names_the_file_and_says_what_the_table_says(case, tmp_path):
    said, code = ROWS[case]
    args, name, *env = CASES[case](tmp_path)
    r = _run(args, bug=case == "internal-error", env=env[0] if env else None)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == code, r.stderr
    assert "Traceback" not in r.stderr
    assert len(lines) == 1 and lines[0].startswith("hpe: error: "), r.stderr
    assert name in lines[0]
    # the table's text, its … standing for the case's details
    pattern = ".*".join(re.escape(part.strip()) for part in said.split("…"))
    assert re.search(pattern, lines[0]), (said, lines[0])


def test_debug_shows_the_traceback_of_a_bug(tmp_path):
    r = _run(["--debug", "info", str(_capture(tmp_path))], bug=True)
    assert r.returncode == 1 and "Traceback" in r.stderr and "ZeroDivisionError" in r.stderr


def test_timestamps_saved_with_a_byte_order_mark_are_read(tmp_path):
    from hpe_cli.capture import open_capture

    cap = _capture(tmp_path)
    text = (cap / "timestamps.csv").read_text()
    (cap / "timestamps.csv").write_text(text, encoding="utf-8-sig")
    with open_capture(cap) as c:
        assert [round(c.timestamp(i), 6) for i in range(N_FRAMES)] == [
            round(i / 30, 6) for i in range(N_FRAMES)
        ]


def test_a_shipped_script_name_is_not_hidden_by_a_folder_of_that_name(tmp_path):
    (tmp_path / "gestures").mkdir()
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "hpe_cli",
            "synth",
            "-o",
            "out",
            "--script",
            "gestures",
            "--count",
            "2",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    assert len(list((tmp_path / "out").glob("*.png"))) == 2


def test_synth_help_describes_the_hand_it_renders():
    r = subprocess.run(
        [sys.executable, "-m", "hpe_cli", "synth", "--help"], capture_output=True, text=True
    )
    hand = r.stdout.split("--hand")[1].split("--hand-scale")[0]
    assert "render" in hand and "profile" not in hand and "thumb" not in hand


@pytest.mark.parametrize(
    "command", ["calibrate", "evaluate", "export", "info", "record", "render", "synth", "track"]
)
def test_every_commands_help_ends_with_examples_that_use_its_own_options(command):
    import importlib

    from hpe_cli.cli.main import COMMANDS

    r = subprocess.run(
        [sys.executable, "-m", "hpe_cli", command, "--help"], capture_output=True, text=True
    )
    assert r.returncode == 0
    examples = r.stdout.split("Examples:")[1].strip().splitlines()
    assert 2 <= len(examples) <= 3
    cmd = importlib.import_module(COMMANDS[command][0]).command
    names = {o for p in cmd.params for o in getattr(p, "opts", [])}
    for line in examples:
        assert f"hpe {command} " in line, line
        used = re.findall(r"(?<!\S)(--?[a-z][a-z-]*)", line.split(f"hpe {command} ")[1])
        assert set(used) <= names, (line, set(used) - names)


def test_a_hand_told_against_what_the_thumb_shows_is_warned_of(tmp_path):
    """samples/ shows a right hand, palm toward the camera: calibrating it as a left hand, and
    tracking it with that left-hand profile, each say so (the joints would be 50 mm off)."""
    calibration, gestures = REPO / "samples" / "calibration", SAMPLE
    left = tmp_path / "left.json"
    r = _run(["calibrate", str(calibration), "-o", str(left), "--hand", "left"])
    assert r.returncode == 0 and "--hand left is for a left hand" in r.stderr, r.stderr
    r = _run(["track", str(gestures), "-o", str(tmp_path / "p.h5"), "--profile", str(left), "-q"])
    assert r.returncode == 0 and "the profile is for a left hand" in r.stderr, r.stderr
    r = _run(["calibrate", str(calibration), "-o", str(tmp_path / "r.json"), "--hand", "right"])
    assert r.returncode == 0 and "warning" not in r.stderr, r.stderr


def test_the_track_summary_counts_the_frames_the_file_holds_a_hand_in(tmp_path):
    """A profile of a much smaller palm is not this hand: the model never starts and every
    frame of the file is no_hand, though the pipeline found fingertips in each; the summary
    line says what the file holds (it said "4 with a hand")."""
    import h5py

    from hpe_cli.io.pose_sequence import FRAME_STATUS
    from hpe_cli.model.hand_model import HandShape
    from hpe_cli.model.profile import Profile

    d = Profile(HandShape.default(), name="small palm").to_dict()
    d["palm"]["radius_m"] = 0.015
    (tmp_path / "small.json").write_text(json.dumps(d))
    out = tmp_path / "p.h5"
    r = _run(
        [
            "track",
            str(_capture(tmp_path)),
            "-o",
            str(out),
            "--profile",
            str(tmp_path / "small.json"),
        ]
    )
    assert r.returncode == 0, r.stderr
    with h5py.File(out) as f:
        assert (f["frame_status"][:] == FRAME_STATUS["no_hand"]).all()
    assert f"{N_FRAMES} frames, 0 with a hand" in r.stderr, r.stderr
