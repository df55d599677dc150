"""A sweep recipe: one learning setting, the seeds to run it with, and the criterion of
success, written down before the runs (docs/sweeps.md).

::

    description = "the paper's turning trial"
    [learn]                 # the options of `deds learn`, by long name, without --
    task = "turn"
    method = "q"
    [seeds]
    run = [0, 1, 2, 3]      # or {first = 0, count = 10}
    tuning = [0]            # the seeds the settings were chosen on; the others are held out
    [evaluation]            # scoring by execution (supervisor.learning.evaluation)
    every = 1000
    steps = 100
    [criterion]
    progress_at_least = 0.25
    error_below = "random"  # or a number

A recipe's name is its file's stem (the directory's name for a sweep's copy,
``OUT/NAME/recipe.toml``); every run of it is ``deds learn`` with these options,
``--seed S`` and ``--eval-every``/``--eval-steps`` from ``[evaluation]``.
"""

from __future__ import annotations

import os
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from supervisor.errors import Location, RecipeError, did_you_mean
from supervisor.learning.evaluation import Criterion

TOP_KEYS = ("description", "command", "learn", "seeds", "evaluation", "criterion")
SEED_KEYS = ("run", "tuning")
EVAL_KEYS = ("every", "steps")
CRITERION_KEYS = ("progress_at_least", "error_below", "no_falls")
#: ``deds learn`` options a recipe cannot set: the sweep sets them for every run
RESERVED = ("seed", "out", "resume", "no-progress", "eval-every", "eval-steps", "help")
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
Option = str | int | float | bool | list[str]


@dataclass(frozen=True)
class Recipe:
    """A parsed recipe (immutable; ``learn`` as (option, value) pairs in file order)."""

    name: str
    description: str
    command: str
    learn: tuple[tuple[str, Option], ...]
    seeds: tuple[int, ...]
    tuning_seeds: tuple[int, ...]
    eval_every: int
    eval_steps: int
    criterion: Criterion
    source: str = ""
    path: str = ""

    def __post_init__(self) -> None:
        if not _NAME.match(self.name):
            raise RecipeError(f"recipe name {self.name!r}: use letters, digits, '.', '_', '-'")
        if not self.seeds:
            raise RecipeError(f"recipe {self.name}: no seeds to run")
        if len(set(self.seeds)) != len(self.seeds):
            raise RecipeError(f"recipe {self.name}: a seed is listed twice in seeds.run")
        extra = sorted(set(self.tuning_seeds) - set(self.seeds))
        if extra:
            raise RecipeError(f"recipe {self.name}: tuning seeds {extra} are not in seeds.run")

    @property
    def held_out_seeds(self) -> tuple[int, ...]:
        return tuple(s for s in self.seeds if s not in self.tuning_seeds)

    @property
    def task(self) -> str | None:
        task = dict(self.learn).get("task")
        return task if isinstance(task, str) else None

    def argv(self, seed: int) -> list[str]:
        """The command line (after ``deds``) of the run with ``seed``, without ``--out``."""
        out = [self.command]
        for key, value in self.learn:
            flag = "--" + key
            if value is True:
                out.append(flag)
            elif value is False:
                continue
            elif isinstance(value, list):
                for v in value:
                    out += [flag, str(v)]
            else:
                out += [flag, str(value)]
        out += ["--seed", str(seed), "--eval-every", str(self.eval_every),
                "--eval-steps", str(self.eval_steps)]
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "description": self.description, "command": self.command,
                "learn": dict(self.learn), "seeds": list(self.seeds),
                "tuning_seeds": list(self.tuning_seeds),
                "evaluation": {"every": self.eval_every, "steps": self.eval_steps},
                "criterion": self.criterion.to_dict()}


class KeyLocator:
    """Line and column of a key in the recipe text (tomllib gives values, not positions);
    ``-`` and ``_`` in key names are the same (``swing-speed``, ``swing_speed``)."""

    def __init__(self, text: str, file: str) -> None:
        self.lines = text.splitlines()
        self.file = file

    def __call__(self, section: str | None, key: str | None = None) -> Location:
        current: str | None = None
        path = ".".join(p for p in (section, key) if p)
        for i, raw in enumerate(self.lines, 1):
            line = raw.strip()
            m = re.match(r"^\[\s*([^\]\s]+)\s*\]", line)
            if m:
                current = m.group(1)
                if key is None and current == section:
                    return Location(self.file, path, i, raw.index("[") + 1, raw)
                continue
            if key is not None and current == section:
                km = re.match(r'^\s*"?([A-Za-z0-9_-]+)"?\s*=', raw)
                if km and km.group(1).replace("_", "-") == key.replace("_", "-"):
                    return Location(self.file, path, i, km.start(1) + 1, raw)
        return Location(self.file, path or None)


def _fail(where: KeyLocator, section: str | None, key: str | None, message: str) -> RecipeError:
    return RecipeError(message, where(section, key))


def _check_keys(where: KeyLocator, section: str | None, table: dict[str, Any],
                allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            raise _fail(where, section, k, f"unknown key {k!r}{did_you_mean(k, allowed)}; "
                        f"allowed: {', '.join(allowed)}")


def _int(where: KeyLocator, section: str, key: str, v: object, low: int) -> int:
    if not isinstance(v, int) or isinstance(v, bool) or v < low:
        raise _fail(where, section, key, f"{section}.{key} must be a whole number >= {low}, "
                    f"not {v!r}")
    return v


def _seeds(where: KeyLocator, key: str, v: object) -> tuple[int, ...]:
    if isinstance(v, dict):
        _check_keys(where, "seeds", v, ("first", "count"))
        first = _int(where, "seeds", key, v.get("first", 0), 0)
        count = _int(where, "seeds", key, v.get("count"), 1) if "count" in v else None
        if count is None:
            raise _fail(where, "seeds", key, f"seeds.{key} = {{first = N, count = M}} needs "
                        "count")
        return tuple(range(first, first + count))
    if not isinstance(v, list):
        raise _fail(where, "seeds", key, f"seeds.{key} must be an array of seeds or "
                    f"{{first = N, count = M}}, not {v!r}")
    return tuple(_int(where, "seeds", key, s, 0) for s in v)


def _learn(where: KeyLocator, table: object) -> tuple[tuple[str, Option], ...]:
    if not isinstance(table, dict):
        raise _fail(where, None, "learn", "learn must be a table of deds learn's options")
    out: list[tuple[str, Option]] = []
    for key, value in table.items():
        if key.startswith("-"):
            raise _fail(where, "learn", key, f"learn.{key}: write the option without the "
                        f"dashes ({key.lstrip('-')} = ...)")
        if key.replace("_", "-") in RESERVED:
            raise _fail(where, "learn", key, f"learn.{key}: the sweep sets it for every run "
                        "(the seeds come from [seeds], the evaluation from [evaluation])")
        option: Option
        if isinstance(value, list):
            if not all(isinstance(v, str | int | float) and not isinstance(v, bool)
                       for v in value):
                raise _fail(where, "learn", key, f"learn.{key}: an array holds the values of "
                            f"a repeatable option (strings or numbers), not {value!r}")
            option = [str(v) for v in value]
        elif isinstance(value, str | int | float | bool):
            option = value
        else:
            raise _fail(where, "learn", key, f"learn.{key}: a string, number, boolean or "
                        f"array, not {value!r}")
        out.append((key.replace("_", "-"), option))
    return tuple(out)


def parse_recipe(text: str, file: str = "<recipe>", name: str | None = None) -> Recipe:
    """A recipe from its TOML text (``name``: the file's stem unless given)."""
    where = KeyLocator(text, file)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"\(at line (\d+), column (\d+)\)", str(exc))
        loc = Location(file)
        if m:
            ln, col = int(m.group(1)), int(m.group(2))
            lines = text.splitlines()
            loc = Location(file, None, ln, col, lines[ln - 1] if 0 < ln <= len(lines) else None)
        raise RecipeError(f"not valid TOML: {str(exc).split(' (at line')[0]}", loc) from None
    _check_keys(where, None, data, TOP_KEYS)
    for sec in ("learn", "seeds", "criterion"):
        if sec not in data:
            raise RecipeError(f"the recipe has no [{sec}] table", Location(file))
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise _fail(where, None, "description", "description must be a string")
    command = data.get("command", "learn")
    if not isinstance(command, str) or not _NAME.match(command):
        raise _fail(where, None, "command", f"command must name a deds command, not {command!r}")
    seeds = data["seeds"]
    if not isinstance(seeds, dict):
        raise _fail(where, None, "seeds", "seeds must be a table (run = [...], tuning = [...])")
    _check_keys(where, "seeds", seeds, SEED_KEYS)
    if "run" not in seeds:
        raise _fail(where, "seeds", None, "[seeds] needs run = [...] (the seeds to run)")
    run = _seeds(where, "run", seeds["run"])
    tuning = _seeds(where, "tuning", seeds.get("tuning", []))
    if len(set(run)) != len(run):
        raise _fail(where, "seeds", "run", f"seeds.run lists a seed twice: {list(run)}")
    extra = sorted(set(tuning) - set(run))
    if extra:
        raise _fail(where, "seeds", "tuning", f"seeds.tuning {extra} are not in seeds.run; a "
                    "tuning seed is one of the seeds run")
    ev = data.get("evaluation", {})
    if not isinstance(ev, dict):
        raise _fail(where, None, "evaluation", "evaluation must be a table (every, steps)")
    _check_keys(where, "evaluation", ev, EVAL_KEYS)
    every = _int(where, "evaluation", "every", ev.get("every", 1000), 1)
    steps = _int(where, "evaluation", "steps", ev.get("steps", 100), 1)
    crit = data["criterion"]
    if not isinstance(crit, dict):
        raise _fail(where, None, "criterion", "criterion must be a table")
    _check_keys(where, "criterion", crit, CRITERION_KEYS)
    if "progress_at_least" not in crit:
        raise _fail(where, "criterion", None, "[criterion] needs progress_at_least = NUMBER")
    p = crit["progress_at_least"]
    if not isinstance(p, int | float) or isinstance(p, bool):
        raise _fail(where, "criterion", "progress_at_least",
                    f"criterion.progress_at_least must be a number, not {p!r}")
    eb = crit.get("error_below", "random")
    if isinstance(eb, bool) or not isinstance(eb, int | float | str):
        raise _fail(where, "criterion", "error_below",
                    f"criterion.error_below must be a number or \"random\", not {eb!r}")
    nf = crit.get("no_falls", True)
    if not isinstance(nf, bool):
        raise _fail(where, "criterion", "no_falls", f"criterion.no_falls must be true or "
                    f"false, not {nf!r}")
    try:
        criterion = Criterion(float(p), eb if isinstance(eb, str) else float(eb), nf)
    except ValueError as exc:
        raise _fail(where, "criterion", "error_below", str(exc)) from None
    stem = name if name is not None else Path(file).stem
    if not _NAME.match(stem):
        stem = "recipe"
    learn = _learn(where, data["learn"])
    try:
        return Recipe(stem, desc, command, learn, run, tuning, every, steps, criterion, text,
                      file)
    except RecipeError as exc:
        raise RecipeError(exc.message, Location(file)) from None


def load_recipe(path: str | os.PathLike[str]) -> Recipe:
    """Read and parse a recipe file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise RecipeError(f"recipe file not found: {p}") from None
    except IsADirectoryError:
        raise RecipeError(f"recipe path is a directory, not a file: {p}") from None
    except UnicodeDecodeError as exc:
        raise RecipeError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    # a sweep's copy (OUT/NAME/recipe.toml) keeps the name of the recipe it copies
    return parse_recipe(text, str(p), name=p.parent.name if p.name == "recipe.toml" else None)
