"""The deds command line: outputs, exit codes, and no partial files on bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from supervisor.cli import main
from tests.conftest import assert_python_ok, requires_dot
from tests.paths import SPECS

SPEC = str(SPECS / "quadruped_small.toml")


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_check_and_compile_summary(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "check", SPEC)
    assert code == 0 and "OK" in out
    code, out, _ = run(capsys, "compile", SPEC, "--json")
    data = json.loads(out)
    assert code == 0 and data["predicates"] == 10 and data["realizable"] is True


def test_compile_writes_json_then_verify_and_ctl(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    out_file = tmp_path / "q.json"
    code, out, _ = run(capsys, "compile", SPEC, "-o", str(out_file))
    assert code == 0 and out_file.exists() and "supervisor states" in out
    code, out, _ = run(capsys, "verify", str(out_file))
    assert code == 0 and "OK" in out
    code, out, _ = run(capsys, "ctl", str(out_file), "AG (p1 | p2 | p3 | p4 | p5)", "EF p4")
    assert code == 0 and "witness" in out
    code, out, _ = run(capsys, "ctl", str(out_file), "AF p4")
    assert code == 1 and "counterexample" in out


def test_explain(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "explain", SPEC, "--state", "p2 p5 p6 p7 p8 p9 p10",
                       "--action", "step0")
    assert code == 0 and "violates safety" in out
    code, out, _ = run(capsys, "explain", SPEC, "--state", "p2 p5", "--json")
    assert code == 0 and json.loads(out)["status"] == "unreachable"


@pytest.mark.parametrize("argv", [
    ("compile", "missing.toml"),
    ("explain", SPEC, "--state", "p11"),
    ("explain", SPEC, "--state", "p1", "--action", "stepp0"),
    ("ctl", SPEC, "AG (p1 |"),
    ("dot", SPEC, "--max-states", "5"),
    ("dot", SPEC),  # 249 states and thousands of edges: over the edge limit
    ("dot", SPEC, "--project", "p1,p22"),
])
def test_bad_input_exits_2_without_traceback(capsys: pytest.CaptureFixture[str],
                                             argv: tuple[str, ...]) -> None:
    code, _, err = run(capsys, *argv)
    assert code == 2
    assert err.startswith("deds: error:") and "Traceback" not in err


def test_did_you_mean_for_actions(capsys: pytest.CaptureFixture[str]) -> None:
    _, _, err = run(capsys, "explain", SPEC, "--state", "p1", "--action", "stepp0")
    assert "did you mean 'step0'" in err


def test_bad_spec_leaves_no_partial_output(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(SPEC).read_text().replace('effect = "p10 & p5"', 'effect = "p10 &"'))
    out_file = tmp_path / "out.json"
    code, _, err = run(capsys, "compile", str(bad), "-o", str(out_file))
    assert code == 2 and not out_file.exists()
    assert f"{bad}:" in err and "^" in err
    assert list(tmp_path.iterdir()) == [bad]


def test_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, "compile", SPEC, "-o", str(tmp_path / "no" / "dir" / "x.json"))
    assert code == 2 and "does not exist" in err


def test_unrealizable_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "u.toml"
    spec.write_text('safety = ["~bad"]\ninitial = "~bad"\n[predicates]\nbad = "bad"\n'
                    '[[actions]]\nname = "oops"\nduring = "~bad"\neffect = "bad"\n')
    code, _, err = run(capsys, "compile", str(spec))
    assert code == 1 and "unrealizable" in err


def test_module_entry_point_runs() -> None:
    proc = subprocess.run([sys.executable, "-m", "supervisor", "check", SPEC],
                          capture_output=True, text=True, check=False)
    assert proc.returncode == 0 and "OK" in proc.stdout


@requires_dot
def test_dot_render_svg(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sup.svg"
    code, _, _ = run(capsys, "dot", SPEC, "--project", "p1,p2,p3,p4,p5", "--render", "svg",
                     "-o", str(out))
    assert code == 0 and "<svg" in out.read_text() and "31 states" in out.read_text()


def test_outputs_get_ordinary_permissions(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    import os
    import stat

    out = tmp_path / "q.json"
    assert run(capsys, "compile", SPEC, "-o", str(out))[0] == 0
    current = os.umask(0)
    os.umask(current)
    assert stat.S_IMODE(out.stat().st_mode) == 0o666 & ~current


def test_the_program_runs_its_command_with_the_imports_frozen_and_the_collector_on() -> None:
    """``deds`` as a program imports the command's modules with the collector off, freezes
    them and turns the collector back on before the command runs."""
    code = ("import gc, sys\nimport supervisor.cli as cli\nseen = {}\n"
            "def spy(args):\n"
            "    seen.update(on=gc.isenabled(), frozen=gc.get_freeze_count(),\n"
            "                sympy='sympy' in sys.modules)\n"
            "    return 0\n"
            "cli.cmd_check = spy\n"
            "sys.argv = ['deds', 'check', 'specs/quadruped_small.toml']\n"
            "assert cli.entry() == 0\n"
            "assert seen['on'] and seen['sympy'] and seen['frozen'] > 10_000, seen\n"
            "class Cycle:\n    pass\n"
            "c = Cycle(); c.me = c; del c\n"
            "assert gc.collect() > 0  # the command's own garbage is still collected\n")
    assert_python_ok(code)


def test_main_called_in_process_leaves_the_collector_alone(
        capsys: pytest.CaptureFixture[str]) -> None:
    import gc

    frozen = gc.get_freeze_count()
    assert run(capsys, "check", SPEC)[0] == 0
    assert run(capsys, "check", "--no-such-flag")[0] == 2
    assert gc.isenabled() and gc.get_freeze_count() == frozen


@pytest.mark.parametrize("argv", [["check", SPEC], ["compile", SPEC], ["verify", SPEC],
                                  ["explain", SPEC, "--state", "{}"],
                                  ["ctl", SPEC, "EF p1"], ["dot", SPEC]])
def test_every_preloaded_module_exists(argv: list[str]) -> None:
    """A misspelt ``preload`` would only slow the start-up silently (a missing module is
    skipped, for the extras): each one must import."""
    import importlib

    from supervisor.cli import build_parser

    preload = build_parser().parse_args(argv).preload
    assert preload and all(importlib.import_module(m) for m in preload)


def test_stage_progress_draws_a_line_per_stage_only_when_enabled() -> None:
    import io

    from supervisor.cli.progress import StageProgress

    out = io.StringIO()
    p = StageProgress(True, out, use_tqdm=False, delay=0.0)
    for k in range(4):
        p("domain", k, 3)
    p("reachable states", 1, 0)
    p.close()
    assert out.getvalue() == "deds: domain (3)\ndeds: reachable states\n"
    quiet = io.StringIO()
    q = StageProgress(False, quiet, use_tqdm=False, delay=0.0)
    q("domain", 1, 3)
    late = io.StringIO()
    r = StageProgress(True, late, use_tqdm=False, delay=3600.0)  # nothing is slow enough
    r("domain", 1, 3)
    assert quiet.getvalue() == late.getvalue() == ""


def test_a_symbolic_compile_into_a_pipe_prints_no_progress() -> None:
    pytest.importorskip("dd")
    out = subprocess.run([sys.executable, "-m", "supervisor", "compile",
                          str(SPECS / "radial" / "radial5.toml"), "--engine", "symbolic"],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 0 and out.stderr == "", out.stderr
