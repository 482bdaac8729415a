"""Fuzz every reader and the per-frame pipeline for a time budget (tests/test_fuzz.py runs the
same attacks briefly in the tests).

    python bench/fuzz.py [SECONDS]   (default 300)
    FUZZ_SKIP=hdf5:mutated python bench/fuzz.py 600   (without an attack)

Each round runs every target of tests/fuzz_targets.py on random bytes, on mutated valid files
and the pipeline on random depth images, with hypothesis (a fresh random seed per round),
until the budget is spent; prints the inputs tried per target and in all, and the first
falsifying example if one is found (then exits 1); an input that a reader is stuck on for
HANG_S is saved as bench/fuzz-hang-NAME (then exits 2).
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hypothesis import HealthCheck, given, seed, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from tests.fuzz_targets import (  # noqa: E402
    TARGETS,
    attack_file,
    depth_images,
    mutate,
    mutations,
    run_pipeline,
    valid_file,
)

PER_ROUND = 50


def _attacks(kind: str, folder: Path, rounds: int, opts, tried: Counter):
    """The two attacks on the reader of `kind`, as hypothesis tests of this round's seed."""

    @seed(rounds)
    @opts
    @given(data=st.binary(max_size=4096))
    def random_bytes(data):
        tried[f"{kind} random"] += 1
        attack_file(kind, folder, data)

    @seed(rounds)
    @opts
    @given(edits=mutations)
    def mutated(edits):
        tried[f"{kind} mutated"] += 1
        attack_file(kind, folder, mutate(valid_file(kind, folder).read_bytes(), edits))

    return random_bytes, mutated


# attacks left out, as KIND:random_bytes or KIND:mutated (comma-separated in FUZZ_SKIP): the
# HDF5 library itself loops on some damaged attributes (hdf5:mutated finds one in minutes)
SKIP = set(filter(None, os.environ.get("FUZZ_SKIP", "").split(",")))
HANG_S = 30.0  # an input read for longer than this is reported as a hang


def _supervise(budget: float) -> int:
    """Run the fuzzing in a child process and watch it: a reader stuck in C (the HDF5
    library on some damaged files holds the interpreter) stops the child's own clock too.
    When no input has been written for HANG_S, the child is killed and the input it was
    reading is saved as bench/fuzz-hang-NAME; exit 2."""
    import shutil
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        child = subprocess.Popen([sys.executable, __file__, str(budget), "--child", tmp])
        while child.poll() is None:
            time.sleep(1.0)
            cases = list((folder / "case").glob("*"))
            if not cases:
                continue
            last = max(cases, key=lambda p: p.stat().st_mtime)
            if time.time() - last.stat().st_mtime > HANG_S:
                child.kill()
                child.wait()
                where = Path(__file__).parent / f"fuzz-hang-{last.name}"
                shutil.copy(last, where)
                print(f"HANG: a reader was stuck for {HANG_S:.0f} s on {where} (saved)")
                return 2
        return child.returncode


def main() -> int:
    budget = float(sys.argv[1]) if len(sys.argv) > 1 else 300.0
    if "--child" not in sys.argv:
        return _supervise(budget)
    tried: Counter = Counter()
    from hpe_cli.core.camera import KINECT_V1
    from hpe_cli.pipeline.frame_pipeline import FramePipeline
    from hpe_cli.pipeline.params import Params

    pipe = FramePipeline(KINECT_V1, Params(), "right")
    opts = settings(
        max_examples=PER_ROUND,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
    )
    end = time.monotonic() + budget
    rounds = 0
    folder = Path(sys.argv[sys.argv.index("--child") + 1])
    while time.monotonic() < end:
        rounds += 1
        for kind in sorted(TARGETS):
            for test in _attacks(kind, folder, rounds, opts, tried):
                if f"{kind}:{test.__name__}" in SKIP:
                    continue
                t0 = time.monotonic()
                try:
                    test()
                except Exception as e:  # a falsifying example: hypothesis printed it
                    print(f"FOUND in {kind}: {type(e).__name__}: {e}", file=sys.stderr)
                    return 1
                if os.environ.get("FUZZ_VERBOSE"):
                    print(f"{kind} {test.__name__} {time.monotonic() - t0:.1f} s", flush=True)

        @seed(rounds)
        @opts
        @given(depth=depth_images())
        def pipeline(depth):
            tried["pipeline depth images"] += 1
            run_pipeline(pipe, depth)

        try:
            pipeline()
        except Exception as e:
            print(f"FOUND in the pipeline: {type(e).__name__}: {e}", file=sys.stderr)
            return 1
    for name, n in sorted(tried.items()):
        print(f"{name:32s} {n:8d}")
    print(f"{sum(tried.values())} inputs tried in {rounds} rounds, {budget:.0f} s, nothing found")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sys.exit(main())
