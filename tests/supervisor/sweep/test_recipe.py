"""Recipe files: what they accept, and errors that name the file, line and key."""

from __future__ import annotations

from pathlib import Path

import pytest

from supervisor.errors import RecipeError
from supervisor.sweep.recipe import load_recipe, parse_recipe
from tests.paths import ROOT

GOOD = """\
description = "d"
[learn]
task = "walk"
method = "q"
weight = ["walk_rotation=60", "walk_forward=90"]
hold-yaw = true
no_lift_guard = false
q0 = 8
[seeds]
run = [3, 1, 2]
tuning = [1]
[evaluation]
every = 500
steps = 50
[criterion]
progress_at_least = 0.005
"""


def test_argv_is_the_learn_command_line() -> None:
    r = parse_recipe(GOOD, "x/good.toml")
    assert r.name == "good"
    assert r.argv(7) == ["learn", "--task", "walk", "--method", "q",
                         "--weight", "walk_rotation=60", "--weight", "walk_forward=90",
                         "--hold-yaw", "--q0", "8", "--seed", "7", "--eval-every", "500",
                         "--eval-steps", "50"]
    assert r.held_out_seeds == (3, 2)
    assert r.criterion.error_below == "random"


def test_seed_range() -> None:
    r = parse_recipe(GOOD.replace("run = [3, 1, 2]", "run = {first = 4, count = 3}")
                     .replace("tuning = [1]", "tuning = [5]"))
    assert r.seeds == (4, 5, 6)
    assert r.held_out_seeds == (4, 6)


@pytest.mark.parametrize(("change", "line", "words"), [
    (("q0 = 8", "q0 = 8\nseed = 3"), 9, "the sweep sets it"),
    (("tuning = [1]", "tuning = [9]"), 11, "not in seeds.run"),
    (("every = 500", "evry = 500"), 13, "did you mean 'every'"),
    (("progress_at_least = 0.005", "progress_at_least = \"x\""), 16, "must be a number"),
    (("run = [3, 1, 2]", "run = [3, 3]"), 10, "twice"),
    (("steps = 50", "steps = 0"), 14, ">= 1"),
    (("[criterion]", "[criterion]\nerror_below = \"rand\""), 16, "'random'"),
])
def test_errors_name_the_line(change: tuple[str, str], line: int, words: str) -> None:
    text = GOOD.replace(*change)
    assert text != GOOD
    with pytest.raises(RecipeError) as e:
        parse_recipe(text, "r.toml")
    msg = str(e.value)
    assert msg.startswith(f"r.toml:{line}:"), msg
    assert words in msg


def test_bad_toml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(RecipeError, match=r"r.toml:2:\d+: not valid TOML"):
        parse_recipe("[learn]\ntask = \n", "r.toml")
    with pytest.raises(RecipeError, match="recipe file not found"):
        load_recipe(tmp_path / "nope.toml")
    with pytest.raises(RecipeError, match=r"no \[criterion\] table"):
        parse_recipe("[learn]\n[seeds]\nrun = [0]\n", "r.toml")


@pytest.mark.parametrize("path", sorted((ROOT / "specs" / "recipes").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_shipped_recipes_load(path: Path) -> None:
    r = load_recipe(path)
    assert r.held_out_seeds, "every shipped recipe reports held-out seeds"
    assert r.task in ("turn", "walk")
