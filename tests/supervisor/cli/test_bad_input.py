"""Bad input to the CLI, as a new user gives it: every case in a subprocess, exit 2 (bad input)
with a message that names what is wrong, never a traceback; exit 1 only for a failed check."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from tests.conftest import assert_python_ok
from tests.paths import ROOT, SPECS

SMALL = str(SPECS / "quadruped_small.toml")


def deds(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "supervisor", *args], capture_output=True,
                          text=True, cwd=cwd, check=False)


def assert_bad_input(out: subprocess.CompletedProcess[str], *needles: str) -> None:
    assert out.returncode == 2, (out.returncode, out.stdout, out.stderr)
    assert "Traceback" not in out.stderr, out.stderr
    for n in needles:
        assert n in out.stderr, (n, out.stderr)


@pytest.fixture(scope="module")
def compiled(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sup") / "small.json"
    assert deds("compile", SMALL, "-o", str(path), "--successors").returncode == 0
    return path


@pytest.mark.parametrize("formula", [
    "(" * 150 + "p1" + ")" * 150, "AG " * 10000 + "p1", "~" * 100000 + "p1",
    "p1 -> " * 3000 + "p1", "p1 & " * 3000 + "p1"])
def test_deeply_nested_ctl_is_bad_input(compiled: Path, formula: str) -> None:
    assert_bad_input(deds("ctl", str(compiled), formula), "nested too deeply")


def _tampered(compiled: Path, tmp: Path, edit: object) -> Path:
    data = json.loads(compiled.read_text())
    edit(data)  # type: ignore[operator]
    out = tmp / "tampered.json"
    out.write_text(json.dumps(data))
    return out


@pytest.mark.parametrize(("edit", "path"), [
    (lambda d: d["states"][0].update(state=99999), "states[0].state"),
    (lambda d: d["states"][0].update(state="x"), "states[0].state"),
    (lambda d: d["states"][1].update(true=["p1"]), "states[1].true"),
    (lambda d: d["states"][0]["allowed"][0].update(successors=[1, 2, 3]),
     "states[0].allowed[0].successors"),
    (lambda d: d["states"][0]["allowed"][0].update(action="fly"), "states[0].allowed[0].action"),
    (lambda d: d["summary"].update(supervisor_states=77), "summary.supervisor_states"),
    (lambda d: d["summary"].update(allowed_pairs=999), "summary.allowed_pairs"),
    (lambda d: d.update(predicates=["q"] * len(d["predicates"])), "predicates"),
    (lambda d: d["states"].append(d["states"][0]), "listed twice"),
])
def test_an_inconsistent_supervisor_file_is_bad_input(compiled: Path, tmp_path: Path,
                                                       edit: object, path: str) -> None:
    bad = _tampered(compiled, tmp_path, edit)
    assert_bad_input(deds("verify", str(bad)), path)


def test_an_untampered_file_still_verifies(compiled: Path) -> None:
    assert deds("verify", str(compiled)).returncode == 0


def test_compile_refuses_to_overwrite_its_input(tmp_path: Path) -> None:
    spec = tmp_path / "same.toml"
    spec.write_text(Path(SMALL).read_text())
    before = spec.read_text()
    assert_bad_input(deds("compile", str(spec), "-o", str(spec)), "refusing to overwrite")
    assert spec.read_text() == before
    assert_bad_input(deds("dot", str(spec), "-o", str(spec)), "refusing to overwrite")
    assert_bad_input(deds("expand", str(SPECS / "quadruped.toml"), "-o",
                          str(SPECS / "quadruped.toml")), "refusing to overwrite")


def test_an_empty_projection_is_bad_input() -> None:
    assert_bad_input(deds("dot", SMALL, "--project", ""), "--project")
    assert_bad_input(deds("dot", SMALL, "--project", " , "), "--project")


def test_ctl_on_an_empty_supervisor_says_it_is_empty(tmp_path: Path) -> None:
    spec = tmp_path / "empty.toml"
    spec.write_text('safety = ["x"]\n[predicates]\nx = "x"\n[[actions]]\nname = "a"\n'
                    'during = "~x"\n')
    out = deds("ctl", str(spec), "EF x")
    assert out.returncode == 1 and "the supervisor is empty" in out.stderr
    assert "0 of 0" not in out.stdout


def test_version_and_help_start_without_the_expression_library() -> None:
    code = ("import sys\nfrom supervisor.cli import main\n"
            "for argv in (['--version'], ['--help']):\n"
            "    assert main(argv) == 0\n"
            "heavy = [m for m in ('sympy', 'numpy', 'networkx') if m in sys.modules]\n"
            "assert not heavy, heavy\n")
    assert_python_ok(code)


def test_check_does_not_load_numpy() -> None:
    """``deds check`` decides its questions with integer truth tables or the SAT solver and
    reads the engines' limits without importing them: numpy costs 30-70 ms of start-up."""
    code = ("import sys\nfrom supervisor.cli import main\n"
            "assert main(['check', 'specs/quadruped_small.toml'], program=True) == 0\n"
            "assert 'numpy' not in sys.modules\n")
    assert_python_ok(code)


def test_toml_syntax_errors_have_file_line_column_and_a_caret(tmp_path: Path) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('name = "x\n[predicates]\n')
    out = deds("check", str(spec))
    assert_bad_input(out, f"{spec}:1:10: invalid TOML", 'name = "x', "^")


def test_an_unknown_key_gets_a_hint_for_a_longer_spelling(tmp_path: Path) -> None:
    spec = tmp_path / "k.toml"
    spec.write_text('[predicates]\np = "p"\n[[actions]]\nname = "a"\nprecondition = "p"\n')
    assert_bad_input(deds("check", str(spec)), "did you mean 'pre'")


def test_a_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    spec = tmp_path / "bom.toml"
    spec.write_bytes(b'\xef\xbb\xbf[predicates]\np = "p"\n[[actions]]\nname = "a"\n')
    out = deds("check", str(spec))
    assert out.returncode == 0 and "OK" in out.stdout


def test_unknown_predicates_in_flags_get_a_hint() -> None:
    assert_bad_input(deds("dot", SMALL, "--project", "p1,p22"), "did you mean")
    assert_bad_input(deds("explain", SMALL, "--state", "p1 p22"), "did you mean")


@pytest.mark.parametrize("field", ["legal", "safe"])
def test_verify_fails_on_wrong_counts(compiled: Path, tmp_path: Path, field: str) -> None:
    def edit(d: dict[str, Any]) -> None:
        d["counts"][field] += 7
        d["summary"][f"{field}_states"] += 7  # consistent with itself, wrong about the spec

    out = deds("verify", str(_tampered(compiled, tmp_path, edit)))
    assert out.returncode == 1 and "counts" in out.stdout + out.stderr, out.stdout + out.stderr


def test_check_says_which_engines_can_compile_a_spec(tmp_path: Path) -> None:
    spec = tmp_path / "wide.toml"
    spec.write_text("[predicates]\n" + "".join(f'q{i} = "q{i}"\n' for i in range(30))
                    + '[[actions]]\nname = "a"\n')
    out = deds("check", str(spec), "--json")
    assert out.returncode == 0, out.stderr
    engines = json.loads(out.stdout)["engines"]
    assert not engines["explicit"]["can_compile"]
    assert "30 predicates" in engines["explicit"]["note"]
    assert "symbolic" in engines


def test_the_symbolic_engine_past_its_memory_budget_is_a_clear_error() -> None:
    """No NULL-pointer traceback from dd, no swapping machine: exit 2 with the budget and
    the stage (CUDD only)."""
    from supervisor.engine.bdd import backend

    try:
        backend("dd.cudd")
    except Exception:
        pytest.skip("the memory budget is CUDD's (dd.cudd)")
    out = deds("compile", "specs/radial/radial6.toml", "--engine", "symbolic",
               "--max-memory", "1M")
    assert_bad_input(out, "radial6", "memory budget of 1.0 MiB", "while building the domain")
    out = deds("ctl", "specs/radial/radial6.toml", "--engine", "symbolic",
               "--max-memory", "2G", "EF p1")
    assert out.returncode == 0, out.stderr


@pytest.mark.parametrize("value", ["0", "-1G", "lots", "4X", ""])
def test_a_bad_memory_budget_is_a_usage_error(value: str) -> None:
    assert_bad_input(deds("compile", SMALL, f"--max-memory={value}"), "--max-memory",
                     "(e.g. 4G, 500M)")
