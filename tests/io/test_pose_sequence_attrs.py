"""Pose sequences describe themselves: each dataset's units, meaning, codes and orders are
attributes of the dataset (formats/pose_sequence.md), read back here by h5py alone."""

import json

import h5py
import numpy as np

from hpe_cli.io.pose_sequence import ALIGNMENT_CASE, FRAME_STATUS, SERIES, PoseWriter

UNITS = {"m", "s", "rad", "px", "code", "1"}


def test_every_dataset_carries_its_unit_and_meaning(tmp_path):
    names = [n for n in SERIES if n != "paths/offsets"]
    with PoseWriter(
        tmp_path / "p.h5",
        {n: SERIES[n] for n in names},
        static={"joint_names": np.array(["wrist"] * 21)},
        ragged=("paths/points",),
    ) as w:
        w.append({"timestamps": 0.0, "frame_status": 0})
    with h5py.File(tmp_path / "p.h5") as f:
        for n in [*names, "paths/points"]:
            a = f[n].attrs
            assert a["units"] in UNITS and a["description"], n
        assert f["joints"].attrs["units"] == "m"
        assert f["joints"].attrs["coordinate_frame"].startswith("camera: x right, y down")
        assert f["timestamps"].attrs["units"] == "s"
        assert f["joint_angles"].attrs["units"] == "rad"
        assert json.loads(f["frame_status"].attrs["codes"]) == FRAME_STATUS
        assert json.loads(f["alignment_case"].attrs["codes"]) == ALIGNMENT_CASE
        assert f["global_rotation"].attrs["quaternion_order"] == "w,x,y,z"
        assert f["fingertips"].attrs["order"] == "thumb,index,middle,ring,little"
        assert f["joint_names"].attrs["description"]
