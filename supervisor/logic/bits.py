"""Python integers as bitsets: the elements of a set of states or actions."""

from __future__ import annotations

_BYTE_MEMBERS = tuple(tuple(i for i in range(8) if b >> i & 1) for b in range(256))


def members(bits: int) -> tuple[int, ...]:
    """The elements of a bitset, ascending."""
    out: list[int] = []
    for k, byte in enumerate(bits.to_bytes((bits.bit_length() + 7) // 8, "little")):
        if byte:
            base = k << 3
            out.extend(base + i for i in _BYTE_MEMBERS[byte])
    return tuple(out)
