"""Running a sweep: every (recipe, seed) as a ``deds learn`` run, on a local process pool or
on Ray.

Layout of a sweep directory ``OUT``::

    OUT/RECIPE/recipe.toml      the recipe's text, as it was when the sweep started
    OUT/RECIPE/seed-S/          the run of seed S: what ``deds learn --out`` writes
    OUT/RECIPE/seed-S/job.json  the sweep's record of it: every attempt's exit, wall time

A run is one ``python -m supervisor <recipe.argv(S)> --out OUT/RECIPE/seed-S`` process,
the same code path and files as a user's ``deds learn``. A complete run (``summary.json``)
is skipped, a started one is resumed (``--resume``, which replays its log and continues
from its checkpoint), so the same command after a crash or a ``kill -9`` finishes the
sweep with the runs an uninterrupted sweep would have made. A run whose process dies (a
signal, an unexpected exit) is retried once; a run that fails twice is reported, never
dropped. Each run process dies with the worker that started it (``PR_SET_PDEATHSIG``),
and holds a lock on its directory, so two sweeps never write one run.
"""

from __future__ import annotations

import contextlib
import ctypes
import fcntl
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from supervisor.errors import SweepError, require
from supervisor.fileio import atomic_write_text
from supervisor.sweep.recipe import Recipe

BACKENDS = ("process", "ray")
RECIPE_COPY = "recipe.toml"
JOB_FILE = "job.json"
#: exit codes not worth a second attempt: success and bad input (the same input fails again)
_FINAL = (0, 2)
_PR_SET_PDEATHSIG = 1


@dataclass(frozen=True)
class Job:
    """One run of a sweep: a recipe's command line for one seed, and its directory."""

    recipe: str
    seed: int
    argv: tuple[str, ...]
    run_dir: str

    @property
    def key(self) -> str:
        return f"{self.recipe}/seed-{self.seed}"


@dataclass(frozen=True)
class Attempt:
    """How one process of a run ended."""

    returncode: int
    wall_seconds: float
    resumed: bool
    stderr_tail: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"returncode": self.returncode, "wall_seconds": round(self.wall_seconds, 2),
                "resumed": self.resumed, "stderr_tail": self.stderr_tail}

    @property
    def crashed(self) -> bool:
        return self.returncode not in _FINAL


@dataclass
class SweepResult:
    """What a sweep did: per run, its attempts (empty for a run found complete)."""

    attempts: dict[str, list[Attempt]] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)

    @property
    def failed(self) -> list[str]:
        return [k for k, a in self.attempts.items() if a and a[-1].returncode != 0]


def run_state(run_dir: str | os.PathLike[str]) -> str:
    """``"complete"`` (a summary), ``"started"`` (a config) or ``"new"``."""
    d = Path(run_dir)
    if (d / "summary.json").is_file():
        return "complete"
    if (d / "config.json").is_file():
        return "started"
    return "new"


def jobs_of(recipes: Sequence[Recipe], out: str | os.PathLike[str]) -> list[Job]:
    """The sweep's runs in order (recipe by recipe, seed by seed); writes each recipe's
    copy, or refuses a directory that holds a sweep of another version of the recipe."""
    root = Path(out)
    jobs: list[Job] = []
    names = [r.name for r in recipes]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise SweepError(f"two recipes are named {dup[0]!r} (a recipe's name is its file's "
                         "stem): their runs would share a directory")
    for r in recipes:
        d = root / r.name
        copy = d / RECIPE_COPY
        if copy.is_file():
            if copy.read_text(encoding="utf-8") != r.source:
                raise SweepError(f"{d} holds a sweep of a different {r.name} recipe "
                                 f"({copy} differs): give another --out, or remove {d}")
        else:
            d.mkdir(parents=True, exist_ok=True)
            atomic_write_text(copy, r.source)
        for s in r.seeds:
            run_dir = d / f"seed-{s}"
            jobs.append(Job(r.name, s, (*r.argv(s), "--out", str(run_dir), "--no-progress"),
                            str(run_dir)))
    return jobs


def _die_with_parent() -> None:  # pragma: no cover - runs in the child before exec
    if sys.platform.startswith("linux"):
        with contextlib.suppress(OSError, AttributeError):
            libc = ctypes.CDLL("libc.so.6", use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)


@contextlib.contextmanager
def _locked(run_dir: Path) -> Iterator[None]:
    run_dir.parent.mkdir(parents=True, exist_ok=True)
    lock = run_dir.parent / f".{run_dir.name}.lock"
    with lock.open("w") as fh:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SweepError(f"{run_dir} is being run by another sweep (locked: "
                             f"{lock})") from None
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def execute(job: Job, python: str = sys.executable) -> Attempt:
    """Run (or resume) one run to the end in a child process; returns how it ended.

    This is what a worker does, in a pool thread or a Ray task."""
    d = Path(job.run_dir)
    with _locked(d):
        state = run_state(d)
        argv = list(job.argv)
        if state == "started":  # --resume takes only --out and --no-progress: the rest is
            # the run's config.json
            argv = [job.argv[0], "--out", job.run_dir, "--no-progress", "--resume"]
        _record_start(job)
        t0 = time.perf_counter()
        proc = subprocess.run([python, "-m", "supervisor", *argv], stdin=subprocess.DEVNULL,
                              stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                              preexec_fn=_die_with_parent, check=False)
        wall = time.perf_counter() - t0
    lines = [ln for ln in proc.stderr.strip().splitlines()
             if not ln.startswith("pybullet build time")]  # PyBullet's banner
    tail = "\n".join(lines[-6:])
    return Attempt(proc.returncode, wall, state == "started", tail)


def _job_doc(job: Job) -> dict[str, Any]:
    path = Path(job.run_dir) / JOB_FILE
    if path.is_file():
        doc: dict[str, Any] = json.loads(path.read_text())
        return doc
    return {"recipe": job.recipe, "seed": job.seed, "attempts": []}


def _write_job_doc(job: Job, doc: dict[str, Any]) -> None:
    path = Path(job.run_dir) / JOB_FILE
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps(doc, indent=2) + "\n")


def _record_start(job: Job) -> None:
    """The worker notes an attempt's start, so one whose worker died stays on record."""
    import socket

    doc = _job_doc(job)
    doc["attempts"].append({"started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                            "host": socket.gethostname(), "worker_pid": os.getpid(),
                            "returncode": None})
    _write_job_doc(job, doc)


def record(job: Job, attempt: Attempt) -> int:
    """Record how an attempt ended in the run's ``job.json`` (written atomically); returns
    how many earlier attempts never ended and were not reported yet (their worker died and
    Ray ran the task again, or the sweep itself was killed)."""
    doc = _job_doc(job)
    attempts = doc["attempts"]
    open_ = [i for i, a in enumerate(attempts) if a.get("returncode") is None]
    if open_:
        attempts[open_[-1]].update(attempt.to_dict())
    else:
        attempts.append(attempt.to_dict())
    lost = [i for i in open_[:-1] if not attempts[i].get("reported")]
    for i in lost:
        attempts[i]["reported"] = True
    _write_job_doc(job, doc)
    return len(lost)


def steps_done(run_dir: str | os.PathLike[str]) -> tuple[int, int | None]:
    """(activations logged, the run's total or None before it started)."""
    d = Path(run_dir)
    total: int | None = None
    cfg = d / "config.json"
    if cfg.is_file():
        with contextlib.suppress(ValueError, OSError):
            total = int(json.loads(cfg.read_text())["steps"])
    log = d / "log.jsonl"
    done = 0
    if log.is_file():
        with log.open("rb") as fh:
            done = sum(chunk.count(b"\n") for chunk in iter(lambda: fh.read(1 << 20), b""))
    return done, total


Progress = Callable[[list[Job], dict[str, str]], None]


class _Backend(Protocol):
    """Submits :func:`execute` for a job; ``poll`` returns the jobs finished meanwhile."""

    def submit(self, job: Job) -> None: ...

    def poll(self, timeout: float) -> list[tuple[Job, Attempt]]: ...

    def close(self) -> None: ...


class _Pool:
    def __init__(self, jobs: int) -> None:
        self.ex = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="deds-sweep")
        self.pending: dict[Future[Attempt], Job] = {}

    def submit(self, job: Job) -> None:
        self.pending[self.ex.submit(execute, job)] = job

    def poll(self, timeout: float) -> list[tuple[Job, Attempt]]:
        if not self.pending:
            return []
        done, _ = wait(list(self.pending), timeout=timeout, return_when=FIRST_COMPLETED)
        out = []
        for f in done:
            job = self.pending.pop(f)
            exc = f.exception()
            if isinstance(exc, SweepError):
                raise exc
            out.append((job, f.result() if exc is None
                        else Attempt(-1, 0.0, False, f"{type(exc).__name__}: {exc}")))
        return out

    def close(self) -> None:
        self.ex.shutdown(wait=True, cancel_futures=True)


class _Ray:
    def __init__(self, address: str | None, jobs: int | None) -> None:
        ray: Any = require("ray", "ray")
        self.ray = ray
        if not ray.is_initialized():
            kw: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                  "configure_logging": False}
            if address:
                kw["address"] = address
            elif jobs:
                kw["num_cpus"] = jobs
            if address and address != "auto":
                _reachable(address)
            try:
                ray.init(**kw)
            except (ConnectionError, RuntimeError, ValueError) as exc:
                where = f"the Ray cluster at {address!r}" if address else "a local Ray instance"
                raise SweepError(f"cannot start or join {where}: {exc} (start one with "
                                 "'ray start --head', or leave out --address for a local "
                                 "instance)") from None
        # a worker process that dies is retried by Ray once; a run that fails is ours
        self.remote = ray.remote(num_cpus=1, max_retries=1)(execute)
        self.pending: dict[Any, Job] = {}

    def submit(self, job: Job) -> None:
        self.pending[self.remote.remote(job)] = job

    def poll(self, timeout: float) -> list[tuple[Job, Attempt]]:
        if not self.pending:
            return []
        done, _ = self.ray.wait(list(self.pending), num_returns=1, timeout=timeout)
        out = []
        for ref in done:
            job = self.pending.pop(ref)
            try:
                out.append((job, self.ray.get(ref)))
            except self.ray.exceptions.RayError as exc:
                cause = getattr(exc, "cause", None)
                if isinstance(cause, SweepError):
                    raise cause from None
                out.append((job, Attempt(-1, 0.0, False,
                                         f"{type(exc).__name__}: {str(exc)[-400:]}")))
        return out

    def close(self) -> None:
        self.ray.shutdown()


def _reachable(address: str, timeout: float = 5.0) -> None:
    """Refuse a cluster address nothing listens on (Ray would retry for minutes)."""
    import socket

    host, _, port = address.removeprefix("ray://").rpartition(":")
    try:
        with socket.create_connection((host or "127.0.0.1", int(port)), timeout=timeout):
            pass
    except ValueError:
        raise SweepError(f"--address {address!r}: expected auto or HOST:PORT") from None
    except OSError as exc:
        raise SweepError(f"--address {address!r}: nothing answers there ({exc.strerror or exc}); "
                         "start the cluster with 'ray start --head' and give the address it "
                         "prints, or --address auto on its head node") from None


def run_sweep(jobs: Sequence[Job], *, backend: str = "process", n_jobs: int | None = None,
              address: str | None = None, progress: Progress | None = None,
              notify: Callable[[str], None] | None = None) -> SweepResult:
    """Run every job not complete yet; a crashed attempt is retried once."""
    if backend not in BACKENDS:
        raise SweepError(f"unknown backend {backend!r}; the backends are {', '.join(BACKENDS)}")
    result = SweepResult()
    todo = []
    for job in jobs:
        if run_state(job.run_dir) == "complete":
            result.skipped.append(job.key)
        else:
            todo.append(job)
    status = {j.key: ("complete" if j.key in result.skipped else "queued") for j in jobs}
    if not todo:
        return result
    n = n_jobs or os.cpu_count() or 1
    be: _Backend = _Pool(n) if backend == "process" else _Ray(address, n_jobs)
    try:
        for job in todo:
            result.attempts[job.key] = []
            status[job.key] = "running"
            be.submit(job)
        while True:
            finished = be.poll(1.0)
            for job, att in finished:
                lost = record(job, att)
                if lost and notify is not None:
                    notify(f"{job.key}: {lost} earlier attempt(s) never ended (the worker or "
                           "the sweep was killed); the run went on from its checkpoint "
                           "(job.json)")
                tries = result.attempts[job.key]
                tries.append(att)
                if att.crashed and len(tries) == 1:
                    if notify is not None:
                        why = att.stderr_tail.splitlines()[-1] if att.stderr_tail else "no message"
                        notify(f"{job.key}: the run's process ended with {att.returncode} "
                               f"({why}); retrying it once")
                    be.submit(job)
                    continue
                status[job.key] = "complete" if att.returncode == 0 else "failed"
            if progress is not None:
                progress(list(jobs), status)
            if all(v in ("complete", "failed") for v in status.values()):
                break
    finally:
        be.close()
    return result
