"""Exports of compiled supervisors to external model checkers (Promela for SPIN)."""
