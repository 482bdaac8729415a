"""CSV and JSON export of /joints: they read back as the joints, the JSON validates."""

from __future__ import annotations

import csv
import json

import h5py
import numpy as np
import pytest

from hpe_cli.commands.export import UNIT_SCALE, export
from hpe_cli.export.tabular import csv_columns
from hpe_cli.model.hand_model import JOINT_NAMES, PARENTS
from tests.pose_files import FPS, FRAMES, _lose, joints_of


@pytest.mark.parametrize("units", ["m", "mm"])
def test_csv_reads_back_as_joints(gt, tmp_path, units):
    _lose(gt, [4, 5])
    joints = joints_of(gt)
    with h5py.File(gt) as f:
        t = f["timestamps"][:]
    out = tmp_path / "j.csv"
    res = export(gt, out, units=None if units == "m" else units)
    assert res.frames == FRAMES
    with out.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    assert header == csv_columns(units) and header[3] == f"wrist_x_{units}"
    assert len(header) == 3 + 63 and len(rows) == FRAMES
    assert [r[2] for r in rows] == ["ok"] * 4 + ["no_hand"] * 2 + ["ok"] * (FRAMES - 6)
    np.testing.assert_allclose([float(r[1]) for r in rows], t, atol=1e-6)
    values = np.array([[float(c) if c else np.nan for c in r[3:]] for r in rows])
    assert np.isnan(values[4:6]).all() and np.isfinite(values[[0, 1, 2, 3, 6]]).all()
    back = values.reshape(FRAMES, 21, 3) / UNIT_SCALE[units]
    np.testing.assert_allclose(back, joints, atol=1.5e-6, equal_nan=True)


def test_json_validates_and_matches_joints(gt, tmp_path, repo):
    import jsonschema

    _lose(gt, [7])
    joints = joints_of(gt)
    out = tmp_path / "j.json"
    export(gt, out, units="cm")
    doc = json.loads(out.read_text())
    schema = json.loads((repo / "formats" / "export-json.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)
    assert doc["joint_names"] == list(JOINT_NAMES) and doc["parents"] == PARENTS.tolist()
    assert doc["units"] == "cm" and doc["hand"] == "right" and doc["fps"] == pytest.approx(FPS)
    assert doc["camera"]["fx"] > 0 and doc["frame_status_codes"]["no_hand"] == 1
    frames = doc["frames"]
    assert [f["frame"] for f in frames] == list(range(FRAMES))
    # the time is named as the CSV's column is
    assert csv_columns("cm")[1] == "time_s" and all("time_s" in f for f in frames)
    assert frames[7]["status"] == "no_hand" and frames[7]["joints"] == [None] * 21
    got = np.array([f["joints"] for i, f in enumerate(frames) if i != 7], dtype=np.float64)
    np.testing.assert_allclose(got / 100, np.delete(joints, 7, axis=0), atol=1.5e-6)
    # schema rejects a broken document
    doc["frames"][0]["joints"] = doc["frames"][0]["joints"][:20]
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)
