"""Experiments behind docs/results.md: scripts over the public API, not part of the toolkit."""
