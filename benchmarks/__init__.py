"""Benchmarks: repeatable measurements printed as tables (never timed tests)."""
