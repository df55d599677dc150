"""pytest plugin: ``-p tests.mutation.plugin`` with ``DEDS_MUTANT=NAME`` runs the tests
against that mutant (applied before the test modules are imported)."""

from __future__ import annotations

import os

import pytest


def pytest_configure(config: pytest.Config) -> None:
    name = os.environ.get("DEDS_MUTANT")
    if not name:
        return
    from hypothesis import HealthCheck, Phase, settings

    from tests.mutation.mutants import apply

    apply(name)
    # the ci profile without shrinking: a mutant only has to be caught, not minimised
    settings.register_profile(
        "mutation", max_examples=60, derandomize=True, deadline=None, database=None,
        phases=[Phase.explicit, Phase.generate], suppress_health_check=list(HealthCheck))
    settings.load_profile("mutation")
