"""Argument types of the ``deds`` commands: whole numbers and numbers checked at parse time,
so a bad value is argparse's usage error (exit 2) naming the option."""

from __future__ import annotations

import argparse
import math


def positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def nonnegative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    return v


def number(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def unit(text: str) -> float:
    v = number(text)
    if not 0.0 <= v <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be in [0, 1]")
    return v


def positive(text: str) -> float:
    v = number(text)
    if v <= 0.0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


_SIZE_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def size(text: str) -> int:
    """A number of bytes: ``2G``, ``1.5G``, ``500M``, ``64K`` (powers of 1024; ``GiB``, ``GB``
    and ``g`` are read the same) or plain bytes."""
    t = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = t[-1:] if t[-1:] in _SIZE_UNITS and t[-1:] else ""
    digits = t[:-1] if unit else t
    try:
        v = float(digits)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a size: give bytes or a number with K, M, G or T "
            "(e.g. 4G, 500M)") from None
    if not math.isfinite(v) or int(v * _SIZE_UNITS[unit]) <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a size > 0 (e.g. 4G, 500M)")
    return int(v * _SIZE_UNITS[unit])
