"""Property-based attacks (hypothesis): every reader on random bytes and on mutated valid files,
the per-frame pipeline on random depth images; only documented outcomes, never an exception.
A short run here; `python bench/fuzz.py SECONDS` runs them for a time budget."""

from __future__ import annotations

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.fuzz_targets import (
    TARGETS,
    attack_file,
    depth_images,
    mutate,
    mutations,
    run_pipeline,
    valid_file,
)

# the same examples on every run: a mutated HDF5 file can make libhdf5 (2.0.0) loop for ever
# inside its global heap reader, which no Python code can interrupt; CI must not hang on a
# draw of it. bench/fuzz.py draws new examples for as long as it is given.
FAST = settings(
    max_examples=25,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@pytest.mark.parametrize("kind", sorted(TARGETS))
@FAST
@given(data=st.binary(max_size=2048))
def test_a_reader_given_random_bytes_reads_them_or_says_what_is_wrong(kind, data, tmp_path):
    attack_file(kind, tmp_path, data)


@pytest.mark.parametrize("kind", sorted(TARGETS))
@FAST
@given(edits=mutations)
def test_a_reader_given_a_mutated_valid_file_reads_it_or_says_what_is_wrong(kind, edits, tmp_path):
    valid = valid_file(kind, tmp_path)
    attack_file(kind, tmp_path, mutate(valid.read_bytes(), edits))


@pytest.fixture(scope="module")
def pipeline():
    from hpe_cli.core.camera import KINECT_V1
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    return FramePipeline(KINECT_V1, Params(), "right")


@settings(max_examples=30, deadline=None, database=None, derandomize=True)
@given(depth=depth_images())
def test_the_pipeline_on_any_depth_image_returns_a_frame_status(depth, pipeline):
    run_pipeline(pipeline, depth)


def test_a_damaged_openexr_frame_prints_nothing_to_stdout(tmp_path, capfd):
    """OpenEXR's bindings print their decoder's complaints to fd 1, where `hpe info --json`
    writes its JSON: the reader silences them and reports the frame itself."""
    from hpe_cli.capture.folder import read_depth_file
    from hpe_cli.core.errors import HpeError

    data = valid_file("exr", tmp_path).read_bytes()
    damaged = tmp_path / "damaged.exr"
    outcomes = []
    for i in range(20):
        b = bytearray(data)
        b[len(b) // 3 + 50 * i] ^= 0xFF
        damaged.write_bytes(bytes(b))
        try:
            read_depth_file(damaged, 0.001)
            outcomes.append("read")
        except HpeError:
            outcomes.append("refused")
    assert "refused" in outcomes
    out, err = capfd.readouterr()
    assert out == "" and err == ""
