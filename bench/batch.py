"""A run of many captures (`hpe track A B … -o DIR`): throughput, start-up, peak memory.

    python bench/batch.py [--captures 6] [--frames 30] [--short 12] [--keep DIR]

On synthetic captures (`hpe synth --script gestures --no-wall`, made once in a temporary
folder, or in DIR with --keep) it prints:

- throughput: frames/s over the whole run (wall clock, start-up included) of `--jobs 1` and
  `--jobs 2` on the same captures, and the speed-up (target ≥ 1.8× on 2 free cores);
- start-up: the wall time per capture of many 3-frame captures with `--jobs 2` (the workers
  import once) beside the time of one such capture alone (a fresh `hpe` process);
- memory: the peak RSS of `hpe track` on a short capture and on one ten times longer (target
  ≤ 1.2×: the pose writer buffers a chunk of frames and flushes).

Each run is a fresh `python -m hpe_cli` process, timed from outside.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_RSS = (
    "import resource, subprocess, sys; subprocess.run(sys.argv[1:], check=False, "
    "stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL); "
    "print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)"
)


def hpe(*args: str) -> list[str]:
    return [sys.executable, "-m", "hpe_cli", *args]


def synth(out: Path, frames: int, seed: int) -> Path:
    """A synthetic capture (hpe synth --script gestures --count N --no-wall), made once."""
    if not out.exists():
        from hpe_cli.commands.synth import write_synthetic

        write_synthetic(out, script="gestures", max_frames=frames, seed=seed, wall=False)
    return out


def timed_run(inputs: list[Path], out: Path, *opts: str) -> tuple[float, dict]:
    """(wall seconds, run.json) of `hpe track INPUTS -o OUT OPTS`."""
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.monotonic()
    r = subprocess.run(
        hpe("track", *map(str, inputs), "-o", str(out), "-q", *opts),
        capture_output=True,
        text=True,
    )
    dt = time.monotonic() - t0
    if r.returncode != 0:
        sys.exit(f"hpe track failed ({r.returncode}):\n{r.stderr}")
    doc = json.loads((out / "run.json").read_text()) if out.is_dir() else {}
    return dt, doc


def one_capture_s(cap: Path, out: Path) -> float:
    out.unlink(missing_ok=True)
    t0 = time.monotonic()
    subprocess.run(hpe("track", str(cap), "-o", str(out), "-q", "--force"), check=True)
    return time.monotonic() - t0


def peak_rss_mb(cap: Path, out: Path) -> float:
    """Peak RSS (MB) of `hpe track CAP -o OUT` (one input: the work is in that process)."""
    out.unlink(missing_ok=True)
    cmd = [sys.executable, "-c", _RSS, *hpe("track", str(cap), "-o", str(out), "-q", "--force")]
    r = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return int(r.stdout.split()[-1]) / 1024.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--captures", type=int, default=6, help="captures of the throughput runs")
    ap.add_argument("--frames", type=int, default=30, help="frames of each of them")
    ap.add_argument("--short", type=int, default=12, help="3-frame captures of the start-up")
    ap.add_argument("--memory-frames", type=int, default=20, help="the short capture's frames")
    ap.add_argument("--keep", type=Path, default=None, help="make and keep the data here")
    a = ap.parse_args()
    root = a.keep or Path(tempfile.mkdtemp(prefix="hpe-bench-batch-"))
    root.mkdir(parents=True, exist_ok=True)
    print(f"data: {root}  cores: {len(os.sched_getaffinity(0))}", flush=True)
    caps = [synth(root / f"cap{k}", a.frames, k) for k in range(a.captures)]
    shorts = [synth(root / f"short{k:02d}", 3, 100 + k) for k in range(a.short)]
    mem_short = synth(root / "mem-short", a.memory_frames, 200)
    mem_long = synth(root / "mem-long", a.memory_frames * 10, 200)

    print("\nthroughput (frames/s over the whole run, wall clock):")
    fps = {}
    for jobs in (1, 2):
        dt, doc = timed_run(caps, root / f"out-j{jobs}", "--jobs", str(jobs))
        fps[jobs] = doc["frames"] / dt
        print(f"  --jobs {jobs}: {doc['frames']} frames of {len(caps)} captures in {dt:6.1f} s "
              f"= {fps[jobs]:5.2f} frames/s")  # fmt: skip
    print(f"  speed-up --jobs 2 / --jobs 1: {fps[2] / fps[1]:.2f}x (target >= 1.8x)")

    print("\nstart-up (captures of 3 frames):")
    alone = one_capture_s(shorts[0], root / "alone.h5")
    dt, _ = timed_run(shorts, root / "out-short", "--jobs", "2")
    print(f"  one capture alone (a fresh hpe): {alone:5.2f} s")
    per = dt / len(shorts)
    print(f"  {len(shorts)} captures, --jobs 2: {dt:5.1f} s = {per:5.2f} s per capture")

    print("\npeak memory of hpe track (RSS):")
    m_short = peak_rss_mb(mem_short, root / "mem-short.h5")
    m_long = peak_rss_mb(mem_long, root / "mem-long.h5")
    print(f"  {a.memory_frames:4d} frames: {m_short:7.1f} MB")
    print(f"  {a.memory_frames * 10:4d} frames: {m_long:7.1f} MB")
    print(f"  ratio: {m_long / m_short:.2f}x (target <= 1.2x)")
    if a.keep is None:
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
