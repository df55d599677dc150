"""Shared test configuration: hypothesis profiles and markers.

Profiles: ``dev`` (fast, the default locally), ``ci`` (derandomized, fixed example count;
selected automatically when CI is set), ``deep`` (long; run explicitly with
``--hypothesis-profile=deep``).
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile

import pytest
from hypothesis import HealthCheck, settings

# commands run by the tests keep their entry-point cache out of the user's ~/.cache
if "DEDS_CACHE_DIR" not in os.environ:
    _cache = tempfile.mkdtemp(prefix="deds-test-cache-")
    os.environ["DEDS_CACHE_DIR"] = _cache
    atexit.register(shutil.rmtree, _cache, ignore_errors=True)

settings.register_profile("dev", max_examples=40, deadline=None)
settings.register_profile(
    "ci", max_examples=60, derandomize=True, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "deep", max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


requires_dot = pytest.mark.skipif(
    shutil.which("dot") is None,
    reason="Graphviz 'dot' binary not installed (apt-get install graphviz)",
)


def assert_python_ok(code: str) -> None:
    """Run ``code`` in a fresh interpreter at the repository root; it must exit 0."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                         check=False)
    assert out.returncode == 0, out.stderr
