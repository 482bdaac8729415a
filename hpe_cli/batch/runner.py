"""Running a run's jobs: here (one input), in local worker processes (`--jobs N`), or as tasks
on a Dask cluster (`--scheduler ADDRESS`).

Local workers are started once (spawn: a clean interpreter each), single-threaded (OpenMP,
BLAS, OpenCV, Open3D), and import the heavy libraries once, so a run of many short captures
is not slowed by start-up. A job that fails does not stop the others. SIGINT, SIGTERM and
SIGHUP stop the run: the signal goes on to the workers, each keeps its frames (marked
incomplete, core/output.py), jobs not started are left, and the run reports them
interrupted. On a Dask cluster (cluster.py) each task is made single-threaded the same way,
and a signal to this process stops the run's tasks on the workers at their next frame.
"""

from __future__ import annotations

import logging
import os
import time
from collections.abc import Callable

from hpe_cli.batch.cluster import THREAD_VARS
from hpe_cli.batch.jobs import Job
from hpe_cli.batch.tasks import JobResult, run_job
from hpe_cli.core import signals
from hpe_cli.core.errors import HpeError

log = logging.getLogger("hpe")

POLL_S = 0.2  # how often the run looks at its workers and at signals


class RunInterrupted(signals.Interrupted):
    """A run stopped by a signal, with what became of every job."""

    def __init__(self, signum: int, results: list[JobResult]) -> None:
        super().__init__(signum)
        self.results = results


def default_jobs() -> int:
    """The cores this process may use (core.cpus.usable_cores)."""
    from hpe_cli.core.cpus import usable_cores

    return usable_cores()


def _single_threaded() -> None:
    for v in THREAD_VARS:
        os.environ[v] = "1"


def _worker_init(queue, level: int, log_file: str | None) -> None:
    """A local worker's start: one thread, signals, logging, the heavy imports once."""
    _single_threaded()
    signals.install(repeat_stops_now=False)
    from hpe_cli.batch.log import setup_worker_logging
    from hpe_cli.core.progress import set_reporter

    setup_worker_logging(level, log_file)
    set_reporter(queue.put)
    import cv2
    import open3d as o3d

    import hpe_cli.commands.track  # noqa: F401

    cv2.setNumThreads(1)
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)


def _interrupted(job: Job, why: str) -> JobResult:
    return JobResult(str(job.input), str(job.output), job.name, "interrupted", why)


def run_local(
    jobs: list[Job],
    n_workers: int,
    on_frames: Callable[[int], None],
    on_done: Callable[[JobResult], None],
    log_file: str | None = None,
) -> list[JobResult]:
    """Every job in `n_workers` local processes; results in the jobs' order."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
    from concurrent.futures.process import BrokenProcessPool

    ctx = mp.get_context("spawn")
    queue = ctx.Queue()
    saved = {v: os.environ.get(v) for v in THREAD_VARS}
    _single_threaded()  # the workers inherit it before they import numpy
    results: dict[int, JobResult] = {}
    stop: int | None = None
    try:
        pool = ProcessPoolExecutor(
            n_workers, ctx, initializer=_worker_init, initargs=(queue, log.level, log_file)
        )
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old
    futures = {pool.submit(run_job, j): k for k, j in enumerate(jobs)}
    pending = set(futures)
    try:
        while pending:
            done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            _drain(queue, on_frames)
            for f in done:
                k = futures[f]
                try:
                    results[k] = f.result()
                except signals.Interrupted as e:
                    results[k] = _interrupted(jobs[k], f"{e.name}: frames so far kept")
                except BrokenProcessPool:
                    why = "interrupted" if stop is not None else "its worker process died"
                    results[k] = JobResult(
                        str(jobs[k].input),
                        str(jobs[k].output),
                        jobs[k].name,
                        "interrupted" if stop is not None else "failed",
                        why,
                    )
                on_done(results[k])
            if stop is None:
                try:
                    signals.check()
                except signals.Interrupted as e:
                    stop = e.signum
                    log.warning("%s: stopping the run (workers keep their frames so far)", e.name)
                    for f in pending:
                        f.cancel()
                    _forward(pool, stop)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        _drain(queue, on_frames)
    out = []
    for k, job in enumerate(jobs):
        out.append(results.get(k) or _interrupted(job, "not started"))
    if stop is not None:
        raise RunInterrupted(stop, out)
    return out


def _forward(pool, signum: int) -> None:
    """Send the run's stop signal on to its workers (a scheduler signals the parent only)."""
    for p in list(getattr(pool, "_processes", {}).values()):
        try:
            os.kill(p.pid, signum)
        except (ProcessLookupError, PermissionError):
            pass


def _drain(queue, on_frames: Callable[[int], None]) -> None:
    import queue as q

    n = 0
    while True:
        try:
            n += queue.get_nowait()
        except (q.Empty, OSError, ValueError, EOFError):
            break
    if n:
        on_frames(n)


def run_dask(
    jobs: list[Job],
    address: str,
    on_frames: Callable[[int], None],
    on_done: Callable[[JobResult], None],
) -> list[JobResult]:
    """Every job as a task on the dask.distributed cluster at `address` (cluster.run_task: one
    thread per job, failures are results); the inputs and outputs are paths its workers see
    (a shared file system), made absolute here. A signal stops the run: tasks not started are
    dropped, running ones keep their frames and report "interrupted" (within STOP_WAIT_S).
    Results in the jobs' order."""
    import queue
    import uuid

    try:
        from dask.distributed import Client
    except ImportError:
        raise HpeError(
            "--scheduler needs dask.distributed: pip install 'hpe-cli[cluster]'"
        ) from None
    from hpe_cli.batch import cluster

    try:
        client = Client(address, timeout="10s", set_as_default=False)
    except (OSError, TimeoutError) as e:
        raise HpeError(f"--scheduler {address}: cannot connect ({e})") from None
    run_id = uuid.uuid4().hex[:12]
    frames: queue.SimpleQueue = queue.SimpleQueue()
    results: dict[int, JobResult] = {}
    stop: int | None = None

    def drain() -> None:
        n = 0
        while not frames.empty():
            n += frames.get_nowait()
        if n:
            on_frames(n)

    def collect(k: int, f) -> None:
        try:
            res = f.result()
        except Exception as e:  # noqa: BLE001  (a worker lost, a task cancelled, unpicklable)
            res = JobResult("", "", jobs[k].name, "failed", f"dask: {type(e).__name__}: {e}")
        res.input, res.output = str(jobs[k].input), str(jobs[k].output)  # as the user gave them
        results[k] = res
        on_done(res)

    pending: dict = {}
    try:
        client.subscribe_topic(cluster.frames_topic(run_id), lambda ev: frames.put(int(ev[1])))
        keys = [f"hpe-{j.command}-{j.name}-{run_id}" for j in jobs]
        futures = client.map(
            cluster.run_task, [_absolute(j) for j in jobs], run_id=run_id, key=keys, pure=False
        )
        pending = dict(enumerate(futures))
        while pending:
            for k in [k for k, f in pending.items() if f.done()]:
                collect(k, pending.pop(k))
            drain()
            try:
                signals.check()
            except signals.Interrupted as e:
                stop = e.signum
                break
            if pending:
                time.sleep(POLL_S)
        if stop is not None and pending:
            log.warning(
                "%s: stopping the run (running tasks keep their frames so far)",
                signals.Interrupted(stop).name,
            )
            _stop_tasks(client, run_id, stop, pending, collect)
    finally:
        drain()
        for f in pending.values():
            f.cancel()
        try:
            client.run(cluster.forget_run, run_id, on_error="ignore")
            client.unsubscribe_topic(cluster.frames_topic(run_id))
        except Exception:  # noqa: BLE001  (the cluster is going or gone: nothing to tidy)
            pass
        client.close()
    out = [results.get(k) or _interrupted(j, "cancelled") for k, j in enumerate(jobs)]
    if stop is not None:
        raise RunInterrupted(stop, out)
    return out


STOP_WAIT_S = 20.0  # after a stop, how long the run waits for its running tasks' results


def _stop_tasks(client, run_id: str, signum: int, pending: dict, collect) -> None:
    """Ask every worker to stop the run's tasks (cluster.stop_run), then collect what they
    report until STOP_WAIT_S; a second signal stops waiting."""
    from hpe_cli.batch import cluster

    try:
        client.run(cluster.stop_run, run_id, signum, on_error="ignore")
        end = time.monotonic() + STOP_WAIT_S
        while pending and time.monotonic() < end:
            for k in [k for k, f in pending.items() if f.done()]:
                collect(k, pending.pop(k))
            time.sleep(POLL_S / 2)
    except signals.Interrupted:
        pass
    except Exception as e:  # noqa: BLE001
        log.warning("could not stop the run's tasks on the cluster: %s", e)


def _absolute(job: Job) -> Job:
    """The job with absolute paths (a Dask worker's folder is not this one's)."""
    from dataclasses import replace
    from pathlib import Path

    def ab(p):
        return None if p is None else Path(os.path.abspath(p))

    o = dict(job.options)
    if o.get("profile_path") not in (None, "average"):
        o["profile_path"] = str(ab(o["profile_path"]))
    cap = o.get("capture")
    if cap is not None and getattr(cap, "camera_path", None) is not None:
        o["capture"] = replace(cap, camera_path=ab(cap.camera_path))
    profile = job.profile if job.profile in (None, "average") else str(ab(job.profile))
    return replace(
        job,
        input=ab(job.input),
        output=ab(job.output),
        options=o,
        profile=profile,
        capture=ab(job.capture),
        ground_truth=ab(job.ground_truth),
    )


def run_here(jobs: list[Job], on_done: Callable[[JobResult], None]) -> list[JobResult]:
    """Every job in this process, one after the other (one input, or --jobs 1)."""
    out = []
    for k, job in enumerate(jobs):
        try:
            res = run_job(job)
        except signals.Interrupted as e:
            rest = [_interrupted(j, "not started") for j in jobs[k + 1 :]]
            done = [*out, _interrupted(job, f"{e.name}: frames so far kept"), *rest]
            raise RunInterrupted(e.signum, done) from None
        out.append(res)
        on_done(res)
    return out
