"""A run's configuration refuses what it cannot run, at construction (not mid-trial)."""

from __future__ import annotations

import pytest

from supervisor.errors import LearnConfigError
from supervisor.learning import LearnConfig


@pytest.mark.parametrize(("field", "value"), [
    ("steps", 0), ("checkpoint_every", 0), ("snapshot_every", 0), ("sweeps", 0),
    ("explore_until", -1), ("steps", 2.5)])
def test_counts_must_be_positive_whole_numbers(field: str, value: object) -> None:
    with pytest.raises(LearnConfigError, match=field):
        LearnConfig(**{field: value})  # type: ignore[arg-type]


def test_unknown_names_get_a_hint() -> None:
    with pytest.raises(LearnConfigError, match="did you mean 'dyna'"):
        LearnConfig(method="dina")  # type: ignore[arg-type]
    with pytest.raises(LearnConfigError, match="did you mean 'state'"):
        LearnConfig(memory="stat")  # type: ignore[arg-type]
    with pytest.raises(LearnConfigError, match="did you mean 'explore_until'"):
        LearnConfig.from_dict({"explore_untill": 10})


def test_a_config_reads_back_as_written() -> None:
    cfg = LearnConfig(task="walk", method="dyna", memory="action", env={"kind": "abstract"})
    assert LearnConfig.from_dict(cfg.to_dict()) == cfg
