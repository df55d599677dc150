"""``deds sweep`` and ``deds sweep-report`` as a user drives them, in subprocesses: the
process pool and Ray give the same runs as single ``deds learn`` runs, a ``kill -9`` of the
sweep loses nothing, a killed run is retried once, bad recipes exit 2 naming the line."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from supervisor.sweep.report import TIMING_FIELDS
from tests.paths import ROOT

TINY = """\
description = "tiny kinematic turning runs"
[learn]
task = "turn"
method = "dyna"
env = "{env}"
steps = {steps}
explore-until = {explore}
checkpoint-every = 50
{extra}
[seeds]
run = [0, 1, 2, 3]
tuning = [0, 1]
[evaluation]
every = 50
steps = 10
[criterion]
progress_at_least = 0.02
"""


def deds(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "supervisor", *args], capture_output=True,
                          text=True, cwd=ROOT, check=False, timeout=timeout)


def _recipe(tmp: Path, name: str = "tiny", env: str = "kinematic", steps: int = 200,
            explore: int = 150, extra: str = "") -> Path:
    p = tmp / f"{name}.toml"
    p.write_text(TINY.format(env=env, steps=steps, explore=explore, extra=extra))
    return p


def _files(run: Path) -> dict[str, bytes]:
    return {f: (run / f).read_bytes() for f in ("log.jsonl", "evals.jsonl", "config.json")}


def _report(out: Path) -> list[dict[str, object]]:
    res = deds("sweep-report", str(out), "--no-plot", "--json")
    assert res.returncode == 0, res.stderr
    reports: list[dict[str, object]] = json.loads(res.stdout)
    for r in reports:
        for k in TIMING_FIELDS:
            r.pop(k)
    return reports


@pytest.fixture(scope="module")
def pool_sweep(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("pool")
    res = deds("sweep", str(_recipe(tmp)), "--out", str(tmp / "out"), "--jobs", "2")
    assert res.returncode == 0, res.stderr
    assert "4 runs, 0 already complete, 4 run now, 0 failed" in res.stdout
    return tmp / "out"


def test_a_sweep_run_is_the_deds_learn_run(pool_sweep: Path, tmp_path: Path) -> None:
    """Seed 2 of the sweep against the same ``deds learn`` command typed by hand."""
    single = tmp_path / "single"
    res = deds("learn", "--task", "turn", "--method", "dyna", "--env", "kinematic", "--steps",
               "200", "--explore-until", "150", "--checkpoint-every", "50", "--seed", "2",
               "--eval-every", "50", "--eval-steps", "10", "--out", str(single),
               "--no-progress")
    assert res.returncode == 0, res.stderr
    assert _files(single) == _files(pool_sweep / "tiny" / "seed-2")


def test_a_second_sweep_skips_complete_runs(pool_sweep: Path) -> None:
    recipe = pool_sweep / "tiny" / "recipe.toml"
    before = {p: p.stat().st_mtime_ns for p in pool_sweep.rglob("log.jsonl")}
    res = deds("sweep", str(recipe), "--out", str(pool_sweep))
    assert res.returncode == 0, res.stderr
    assert "4 already complete, 0 run now" in res.stdout
    assert before == {p: p.stat().st_mtime_ns for p in pool_sweep.rglob("log.jsonl")}


def test_report_counts_what_the_evaluations_say(pool_sweep: Path, tmp_path: Path) -> None:
    """The report's successes against the criterion applied by hand to evals.jsonl."""
    res = deds("sweep-report", str(pool_sweep), "--json-dir", str(tmp_path / "j"),
               "--plot-dir", str(tmp_path / "p"))
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("| recipe |")
    rep = json.loads((tmp_path / "j" / "tiny.json").read_text())
    assert (tmp_path / "p" / "tiny.png").read_bytes()[:4] == b"\x89PNG"
    expected = []
    for seed in range(4):
        rows = [json.loads(x) for x in
                (pool_sweep / "tiny" / f"seed-{seed}" / "evals.jsonl").read_text().splitlines()]
        base = next(r for r in rows if r["policy"] == "random")
        ok = [r["progress"] >= 0.02 and r["error"] < base["error"] and not r["falls"]
              for r in rows if r["policy"] == "greedy"]
        if ok and ok[-1]:
            expected.append(seed)
    assert rep["successes"] == expected
    assert rep["held_out_seeds"] == [2, 3] and rep["tuning_seeds"] == [0, 1]
    assert rep["held_out"]["successes"] == [s for s in expected if s >= 2]
    for key in ("recipe", "task", "seeds", "held_out_seeds", "successes", "learning_speed",
                "falls", "unpredicted"):
        assert key in rep
    assert set(rep["learning_speed"]) == {str(s) for s in expected}
    # the time at least one run ran: no less than the longest run (stamped to the second),
    # no more than the runs' sum
    walls = rep["wall_seconds"].values()
    assert max(walls) - 1 <= rep["elapsed_seconds"] <= rep["wall_seconds_total"] + 1


@pytest.mark.ray
def test_ray_backend_gives_the_pool_runs(pool_sweep: Path, tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="the Ray backend needs pip install "
                                      "'deds-supervisor[ray]'")
    out = tmp_path / "ray"
    res = deds("sweep", str(pool_sweep / "tiny" / "recipe.toml"), "--out", str(out),
               "--backend", "ray", "--jobs", "2", timeout=600)
    assert res.returncode == 0, res.stderr
    for seed in range(4):
        assert _files(out / "tiny" / f"seed-{seed}") == _files(pool_sweep / "tiny" /
                                                               f"seed-{seed}")
    assert _report(out) == _report(pool_sweep)


def _pids_of(needle: str) -> list[int]:
    pids = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                cmd = (p / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if needle in cmd and "learn" in cmd:
                pids.append(int(p.name))
    return pids


def _wait(cond: object, timeout: float = 120) -> None:
    t0 = time.time()
    while not cond():  # type: ignore[operator]
        if time.time() - t0 > timeout:
            raise AssertionError("timed out")
        time.sleep(0.05)


def _lines(p: Path) -> int:
    return p.read_text().count("\n") if p.is_file() else 0


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")
def test_kill_9_of_the_sweep_then_again_equals_an_uninterrupted_sweep(tmp_path: Path) -> None:
    recipe = _recipe(tmp_path, env="abstract", steps=400, explore=300, extra="throttle = 0.004")
    ref = tmp_path / "ref"
    assert deds("sweep", str(recipe), "--out", str(ref), "--jobs", "2").returncode == 0
    out = tmp_path / "cut"
    proc = subprocess.Popen([sys.executable, "-m", "supervisor", "sweep", str(recipe), "--out",
                             str(out), "--jobs", "2", "--no-progress"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    # wait until one run is complete and another is past its first checkpoint and far
    # from its end: the first two runs go in step, so when one completes the other is
    # about to, and a kill then could land after it has completed too (nothing to resume)
    _wait(lambda: any((out / "tiny" / f"seed-{s}" / "summary.json").is_file()
                      for s in range(4))
          and any(120 < _lines(out / "tiny" / f"seed-{s}" / "log.jsonl") < 250
                  and not (out / "tiny" / f"seed-{s}" / "summary.json").is_file()
                  for s in range(4)))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    _wait(lambda: not _pids_of(str(out)), timeout=10)  # the runs died with the sweep
    again = deds("sweep", str(recipe), "--out", str(out), "--jobs", "2")
    assert again.returncode == 0, again.stderr
    assert "already complete" in again.stdout
    jobs = [out / "tiny" / f"seed-{s}" / "job.json" for s in range(4)]
    resumed = [json.loads(j.read_text()) for j in jobs if j.is_file()]
    assert any(a.get("resumed") for j in resumed for a in j["attempts"])
    for s in range(4):
        assert _files(out / "tiny" / f"seed-{s}") == _files(ref / "tiny" / f"seed-{s}")
    assert _report(out) == _report(ref)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")
def test_a_killed_run_is_retried_once_and_reported(tmp_path: Path) -> None:
    recipe = _recipe(tmp_path, env="abstract", steps=400, explore=300, extra="throttle = 0.004")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "supervisor", "sweep", str(recipe), "--out",
                             str(out), "--jobs", "2"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    victim = out / "tiny" / "seed-0"
    _wait(lambda: _lines(victim / "log.jsonl") > 60)
    for pid in _pids_of(str(victim)):
        os.kill(pid, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 0, stderr
    assert "seed-0: the run's process ended with -9" in stderr and "retrying it once" in stderr
    job = json.loads((victim / "job.json").read_text())
    assert [a["returncode"] for a in job["attempts"]] == [-9, 0]
    assert all(a["host"] and a["started"] for a in job["attempts"])
    assert job["attempts"][1]["resumed"] is True


def test_bad_recipes_exit_2_naming_the_line(tmp_path: Path) -> None:
    bad = _recipe(tmp_path, name="bad", extra="q0 = \"high\"")
    res = deds("sweep", str(bad), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert f"{bad}:9:1 [learn.q0]" in res.stderr and "'high' is not a number" in res.stderr
    unknown = _recipe(tmp_path, name="unknown", extra="actoins = \"walk\"")
    res = deds("sweep", str(unknown), "--out", str(tmp_path / "o"))
    assert res.returncode == 2 and "actoins" in res.stderr and "Traceback" not in res.stderr
    res = deds("sweep-report", str(tmp_path))
    assert res.returncode == 2 and "holds no sweep" in res.stderr


def test_a_changed_recipe_is_not_mixed_into_an_old_sweep(pool_sweep: Path,
                                                         tmp_path: Path) -> None:
    changed = tmp_path / "tiny.toml"
    changed.write_text((pool_sweep / "tiny" / "recipe.toml").read_text()
                       .replace("steps = 10", "steps = 11"))
    res = deds("sweep", str(changed), "--out", str(pool_sweep))
    assert res.returncode == 2 and "holds a sweep of a different tiny recipe" in res.stderr


@pytest.mark.ray
def test_a_ray_address_nothing_answers_at_is_refused(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="the Ray backend needs pip install "
                                      "'deds-supervisor[ray]'")
    res = deds("sweep", str(_recipe(tmp_path)), "--out", str(tmp_path / "o"), "--backend",
               "ray", "--address", "127.0.0.1:9", timeout=60)
    assert res.returncode == 2 and "nothing answers there" in res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.ray
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="uses /proc")
def test_a_killed_ray_worker_is_run_again_and_reported(tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="the Ray backend needs pip install "
                                      "'deds-supervisor[ray]'")
    recipe = _recipe(tmp_path, env="abstract", steps=400, explore=300, extra="throttle = 0.004")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "supervisor", "sweep", str(recipe), "--out",
                             str(out), "--jobs", "2", "--backend", "ray"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = out / "tiny" / "seed-0"
    _wait(lambda: _lines(victim / "log.jsonl") > 60, timeout=300)
    workers = set()
    for pid in _pids_of(str(victim)):
        stat = Path(f"/proc/{pid}/stat").read_text()
        workers.add(int(stat.rsplit(")", 1)[1].split()[1]))  # the Ray worker: its parent
    assert workers
    for w in workers:
        os.kill(w, signal.SIGKILL)
    _, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert "seed-0: 1 earlier attempt(s) never ended" in stderr
    job = json.loads((victim / "job.json").read_text())
    assert [a["returncode"] for a in job["attempts"]] == [None, 0]
    assert job["attempts"][1]["resumed"] is True
    assert (victim / "summary.json").is_file()
