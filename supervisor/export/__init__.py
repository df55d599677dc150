"""Exports of a compiled supervisor: JSON, DOT and rendering, the self-contained HTML
explorer, and Promela for the SPIN model checker."""
