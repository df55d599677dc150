"""Atomic output: write to a temporary file beside the target, then rename over it."""

from __future__ import annotations

import os
from pathlib import Path

from supervisor.errors import OutputError


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one."""
    import tempfile

    target = Path(path)
    parent = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise OutputError(f"output path is a directory: {target}")
    if not parent.is_dir():
        raise OutputError(f"cannot write {target}: directory {parent} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give what open() would
        os.replace(tmp, target)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise OutputError(f"cannot write {target}: {exc.strerror}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return target


def _umask() -> int:
    current = os.umask(0)
    os.umask(current)
    return current


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def refuse_overwriting_inputs(output: str | os.PathLike[str] | None,
                              *inputs: str | os.PathLike[str] | None, flag: str = "-o") -> None:
    """Raise :class:`OutputError` (exit 2) when ``output`` is one of ``inputs`` (also through
    a link): no command replaces what it reads."""
    if output is None:
        return
    out = Path(output)
    for src in inputs:
        if src is None:
            continue
        p = Path(src)
        try:
            same = out.exists() and p.exists() and out.samefile(p)
        except OSError:
            same = False
        if same or out.resolve() == p.resolve():
            raise OutputError(f"{flag} {output}: refusing to overwrite the input file {src}")
