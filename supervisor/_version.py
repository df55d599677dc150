"""The version of deds-supervisor: the one place it is written (pyproject.toml reads it)."""

__version__ = "0.2.0"
