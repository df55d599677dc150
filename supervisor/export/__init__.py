"""Exports of a compiled supervisor for people: the self-contained HTML explorer."""
