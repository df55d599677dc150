"""``deds learn`` and ``--resume`` as a user drives them, each case in a subprocess on the
abstract env (no physics): conflicting flags refused, a complete run left as it is, a run
killed before its first checkpoint announced, a run without a greedy phase warned about."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

from tests.paths import ROOT


def deds(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "supervisor", *args], capture_output=True,
                          text=True, cwd=ROOT, check=False)


def _learn(out: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return deds("learn", "--task", "turn", "--env", "abstract", "--steps", "300",
                "--explore-until", "200", "--checkpoint-every", "100", "--no-progress",
                "--out", str(out), *extra)


def _digest(run: Path) -> str:
    return hashlib.sha256(b"".join((run / f).read_bytes() for f in
                                   ("log.jsonl", "checkpoint.npz", "summary.json"))).hexdigest()


def test_resume_refuses_flags_that_contradict_the_run(tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert _learn(run).returncode == 0
    out = deds("learn", "--out", str(run), "--resume", "--seed", "5", "--method", "q")
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert "--seed" in out.stderr and "--method" in out.stderr


def test_resuming_a_complete_run_changes_nothing(tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert _learn(run).returncode == 0
    before = _digest(run)
    out = deds("learn", "--out", str(run), "--resume", "--no-progress")
    assert out.returncode == 0 and "complete: 300 of 300 activations" in out.stdout
    assert _digest(run) == before  # no re-simulation, no duplicate snapshot


def test_a_run_killed_before_its_first_checkpoint_says_it_starts_again(tmp_path: Path) -> None:
    run = tmp_path / "run"
    assert _learn(run).returncode == 0
    for f in ("checkpoint.npz", "summary.json"):
        (run / f).unlink()
    (run / "log.jsonl").write_text("")
    out = deds("learn", "--out", str(run), "--resume", "--no-progress")
    assert out.returncode == 0
    assert "no checkpoint yet" in out.stderr and "starts again from activation 0" in out.stderr


def test_a_run_that_never_stops_exploring_is_warned_about(tmp_path: Path) -> None:
    out = deds("learn", "--task", "turn", "--env", "abstract", "--steps", "50",
               "--no-progress", "--out", str(tmp_path / "run"))
    assert out.returncode == 0
    assert "no greedy phase" in out.stderr and "--explore-until 20000" in out.stderr


def test_out_naming_a_file_and_a_zero_interval_are_bad_input(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    out = _learn(f)
    assert out.returncode == 2 and "a file is there" in out.stderr
    out = _learn(tmp_path / "r", "--checkpoint-every", "0")
    assert out.returncode == 2 and "--checkpoint-every" in out.stderr
    assert "Traceback" not in out.stderr
