"""track's calibration pass scores a frame every so often and every frame around the best of
them: the same best frames as scoring every frame, for a fraction of the frames; and every
frame when none of the sparse ones qualifies."""

from pathlib import Path

from hpe_cli.capture import open_capture
from hpe_cli.commands.calibrate import score_capture
from hpe_cli.model.params import ModelParams
from hpe_cli.pipeline.params import Params

SAMPLES = Path(__file__).resolve().parents[2] / "samples"


def _best(cals, k):
    return [c.index for c in sorted((c for c in cals if c.ok), key=lambda c: -c.score)][:k]


def test_a_strided_pass_finds_the_best_frames_of_a_full_one_in_fewer_frames():
    with open_capture(SAMPLES / "gestures") as cap:
        full = score_capture(cap, Params(), ModelParams(), "right")
        strided = score_capture(cap, Params(), ModelParams(), "right", stride=4)
    assert len(strided) < 0.6 * len(full)
    assert [c.index for c in strided] == sorted({c.index for c in strided})  # once each, in order
    assert _best(full, 1)[0] in [c.index for c in strided if c.ok]
    # the frames in between are scored by a pipeline that starts afresh there, so their
    # scores differ a little from the full pass's
    assert max(c.score for c in strided if c.ok) >= 0.95 * max(c.score for c in full if c.ok)


def test_when_no_sparse_frame_qualifies_every_frame_is_scored(tmp_path):
    """A fist held for nine frames: no frame qualifies, so a pass of stride 4 scores all nine
    (the average hand is scaled to every frame, as without a stride)."""
    from hpe_cli.commands.synth import write_synthetic

    script = tmp_path / "fist.toml"
    script.write_text('fps = 10\n[[key]]\nt = 0\npose = "fist"\n[[key]]\nt = 0.8\npose = "fist"\n')
    write_synthetic(tmp_path / "cap", script=str(script), seed=5, quiet=True)
    with open_capture(tmp_path / "cap") as cap:
        n = len(cap)
        cals = score_capture(cap, Params(), ModelParams(), "right", stride=4)
    assert n == 9
    assert not any(c.ok for c in cals)
    assert [c.index for c in cals] == list(range(n))
