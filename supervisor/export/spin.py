"""Running SPIN on an exported model and reading its report and error trail.

Separate from :mod:`supervisor.export.promela` (which only makes text): this module runs
the external programs ``spin`` and a C compiler, the commands docs/model-checking.md
gives, and maps what SPIN prints back to states and actions of the spec.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from supervisor.errors import DedsError
from supervisor.export.promela import PromelaModel

#: default search depth bound (``pan -m``): the quadruped's search reaches about 10⁵
DEPTH = 2_000_000


class SpinError(DedsError, RuntimeError):
    """SPIN or the C compiler is missing, failed, or did not finish the search."""


def spin_missing() -> str | None:
    """Why SPIN cannot run here (a message naming what to install), or None."""
    if shutil.which("spin") is None:
        return "the SPIN model checker is not installed (apt-get install spin)"
    if _cc() is None:
        return "no C compiler (cc or gcc) to build SPIN's verifier (apt-get install gcc)"
    return None


def _cc() -> str | None:
    return shutil.which("cc") or shutil.which("gcc")


@dataclass(frozen=True)
class SpinReport:
    """What ``pan`` printed: the numbers of its statistics block and the errors found."""

    output: str
    errors: int
    state_vector_bytes: int
    depth_reached: int
    states_stored: int
    states_matched: int
    transitions: int
    elapsed_seconds: float
    assertion_violated: str | None  # the failed assertion's text
    invalid_end_state: bool
    acceptance_cycle: bool
    complete: bool  # False when the depth bound cut the search (``-m`` too small)
    trail: Path | None

    @property
    def ok(self) -> bool:
        return self.errors == 0 and self.complete


def _number(pattern: str, text: str, cast: type[int] | type[float] = int) -> int | float:
    m = re.search(pattern, text)
    if m is None:
        raise SpinError(f"cannot read SPIN's output (no match for {pattern!r}):\n{text}")
    return cast(m.group(1).replace(",", ""))


def parse_pan_output(text: str, trail: Path | None = None) -> SpinReport:
    """The :class:`SpinReport` of ``pan``'s standard output."""
    assertion = re.search(r"assertion violated (.*?) \(at depth", text)
    return SpinReport(
        output=text,
        errors=int(_number(r"errors: (\d+)", text)),
        state_vector_bytes=int(_number(r"State-vector (\d+) byte", text)),
        depth_reached=int(_number(r"depth reached (\d+)", text)),
        states_stored=int(float(_number(r"([\d.e+]+) states, stored", text, float))),
        states_matched=int(float(_number(r"([\d.e+]+) states, matched", text, float))),
        transitions=int(float(_number(r"([\d.e+]+) transitions", text, float))),
        elapsed_seconds=float(_number(r"elapsed time ([\d.e+]+) seconds", text, float)),
        assertion_violated=assertion.group(1) if assertion else None,
        invalid_end_state=re.search(r"invalid end state \(at depth", text) is not None,
        acceptance_cycle=re.search(r"acceptance cycle \(at depth", text) is not None,
        complete="max search depth too small" not in text,
        trail=trail if trail is not None and trail.exists() else None,
    )


def _run(cmd: list[str], cwd: Path, timeout: float) -> str:
    try:
        proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                              check=False)
    except subprocess.TimeoutExpired:
        raise SpinError(f"{' '.join(cmd)} did not finish within {timeout:.0f} s") from None
    except OSError as exc:
        raise SpinError(f"cannot run {cmd[0]}: {exc.strerror}") from None
    if proc.returncode != 0:
        raise SpinError(f"{' '.join(cmd)} failed (exit {proc.returncode}):\n"
                        f"{proc.stdout[-2000:]}{proc.stderr[-2000:]}")
    return proc.stdout


def run_spin(model: PromelaModel, workdir: str | os.PathLike[str], *,
             depth: int = DEPTH, timeout: float = 600.0) -> SpinReport:
    """Write ``model.pml`` into ``workdir``, then ``spin -a``, compile ``pan``, run it.

    The commands are those of docs/model-checking.md: ``spin -a model.pml``,
    ``cc -o pan pan.c``, ``./pan -m DEPTH -n`` (``-a`` too when the model has an LTL
    claim, to find acceptance cycles).
    """
    missing = spin_missing()
    if missing:
        raise SpinError(missing)
    cc = _cc()
    work = Path(workdir)
    pml = work / "model.pml"
    pml.write_text(model.text, encoding="utf-8")
    trail = work / "model.pml.trail"
    trail.unlink(missing_ok=True)
    _run(["spin", "-a", "model.pml"], work, timeout)
    _run([str(cc), "-o", "pan", "pan.c"], work, timeout)
    cmd = ["./pan", f"-m{depth}", "-n"] + (["-a"] if model.ltl is not None else [])
    # pan exits 0 whether or not it finds errors; the report says which
    return parse_pan_output(_run(cmd, work, timeout), trail)


# -- trails ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class TrailStep:
    """One action of a counterexample: taken at ``state`` (a valuation of the spec)."""

    state: int
    action: int


@dataclass(frozen=True)
class Trail:
    """A SPIN counterexample mapped back to the spec.

    ``steps`` are the actions the run took from its initial state, the last one
    included; ``state`` is the valuation where it ends (an outcome of the last step, or
    the state it started from when the error came before any outcome) and ``action`` the
    action still running (None between actions, as at a deadlock); ``transient`` the
    unsafe transient, when that is the error; ``check`` the comment of the failed
    assertion in the model, or ``"deadlock"``.
    """

    initial: int
    steps: tuple[TrailStep, ...]
    state: int
    action: int | None
    transient: int | None
    check: str
    line: int | None

    def text(self, model: PromelaModel) -> str:
        spec = model.spec
        fmt = spec.format_state
        lines = [f"SPIN counterexample ({self.check}):", f"  start {fmt(self.initial)}"]
        for st in self.steps:
            lines.append(f"  at {fmt(st.state)}: {spec.actions[st.action].name}")
        lines.append(f"  ends at {fmt(self.state)}"
                     + ("" if self.action is None else
                        f" while {spec.actions[self.action].name} runs"))
        if self.transient is not None:
            lines.append(f"  transient {fmt(self.transient)}")
        return "\n".join(lines)


_STEP = re.compile(r"^\s*\d+:\s+proc\s+\d+ \(.*?\) \S+?:(\d+) \(state \d+\)\s+\[(.*)\]\s*$")
_VALUE = re.compile(r"^\s+(\w+) = (-?\d+)\s*$")
_ERROR = re.compile(r"^spin: \S+?:(\d+), Error: (.*)$")


def read_trail(workdir: str | os.PathLike[str], model: PromelaModel,
               timeout: float = 600.0) -> Trail:
    """Replay ``model.pml.trail`` with ``spin -t -p -g`` and map it to the spec."""
    work = Path(workdir)
    if not (work / "model.pml.trail").exists():
        raise SpinError(f"no trail in {work}: SPIN found no error")
    out = _run(["spin", "-t", "-p", "-g", "model.pml"], work, timeout)
    return parse_trail(out, model)


def parse_trail(text: str, model: PromelaModel) -> Trail:
    """The :class:`Trail` of ``spin -t -p -g`` output on a model from :func:`promela_model`."""
    values: dict[str, int] = {"cur": -1, "act": -1, "unsafe": -1}
    initial: int | None = None
    steps: list[TrailStep] = []
    line: int | None = None
    error = ""
    for raw in text.splitlines():
        m = _VALUE.match(raw)
        if m:
            values[m.group(1)] = int(m.group(2))
            continue
        m = _ERROR.match(raw)
        if m:
            line, error = int(m.group(1)), m.group(2)
            continue
        m = _STEP.match(raw)
        if m:
            stmt = m.group(2).strip()
            if initial is None and values["cur"] >= 0:
                initial = values["cur"]
            a = re.fullmatch(r"act = (\d+)", stmt)
            if a:
                if initial is None:
                    initial = values["cur"]
                steps.append(TrailStep(values["cur"], int(a.group(1))))
    if initial is None:
        raise SpinError("the trail never reaches an initial state")
    action = values["act"] if values["act"] >= 0 else None
    if "assertion violated" in error and line is not None:
        source = model.text.splitlines()[line - 1]
        c = re.search(r"/\*\s*(.*?)\s*\*/", source)
        check = c.group(1) if c else source.strip()
    elif "assertion violated" in error:
        check = "assertion"
    else:
        check = "deadlock"
    transient = values["unsafe"] if values["unsafe"] >= 0 else None
    return Trail(initial, tuple(steps), values["cur"], action, transient, check, line)
