"""The exception tree of deds-supervisor.

Every error the toolkit raises on bad input derives from :class:`DedsError` and
also from the builtin that describes it best, so callers can catch either.
The CLI maps :class:`DedsError` to exit status 2 and prints ``str(error)``.
"""

from __future__ import annotations

from typing import NamedTuple


class Location(NamedTuple):  # not a dataclass: ``deds --version`` imports this module
    """Where in a source something is: file, TOML key path, 1-based line and column."""

    file: str | None = None
    key: str | None = None
    line: int | None = None
    column: int | None = None
    source_line: str | None = None

    def prefix(self) -> str:
        parts: list[str] = []
        if self.file:
            parts.append(self.file)
        if self.line is not None:
            parts.append(str(self.line))
            if self.column is not None:
                parts.append(str(self.column))
        head = ":".join(parts)
        if self.key:
            head = f"{head} [{self.key}]" if head else f"[{self.key}]"
        return head

    def caret(self) -> str:
        if self.source_line is None or self.column is None:
            return ""
        return f"\n    {self.source_line}\n    {' ' * (self.column - 1)}^"


class DedsError(Exception):
    """Root of every error raised by deds-supervisor on bad input or failed I/O."""

    def __init__(self, message: str, location: Location | None = None) -> None:
        self.message = message
        self.location = location
        super().__init__(self._render())

    def _render(self) -> str:
        if self.location is None:
            return self.message
        head = self.location.prefix()
        text = f"{head}: {self.message}" if head else self.message
        return text + self.location.caret()


class SpecSyntaxError(DedsError, ValueError):
    """Malformed TOML or a malformed boolean expression."""


class SpecError(DedsError, ValueError):
    """A well-formed spec that is invalid: unknown names, wrong types, contradictions."""


class SpecFileError(DedsError, OSError):
    """A spec or compiled file that cannot be read."""


class OutputError(DedsError, OSError):
    """An output path that cannot be written."""


class EngineLimitError(DedsError, ValueError):
    """A spec beyond what the chosen synthesis engine can handle."""


class UnknownStateError(DedsError, KeyError):
    """A state or action named by the user that does not exist in the supervisor."""

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0] if self.args else ""


class CTLSyntaxError(DedsError, ValueError):
    """A malformed CTL formula."""


class RenderError(DedsError, RuntimeError):
    """Rendering through Graphviz failed or is unavailable."""


class MissingDependencyError(DedsError, ImportError):
    """An optional dependency (an extra) is not installed."""


class ExprError(SpecSyntaxError):
    """A syntax or name error inside one expression, with the offset into its text."""

    def __init__(self, message: str, text: str, offset: int) -> None:
        self.text = text
        self.offset = offset
        super().__init__(message)


class DotSizeError(DedsError, ValueError):
    """The automaton is too large to draw readably."""


class RunError(DedsError, ValueError):
    """A run directory is missing, inconsistent or cannot be resumed."""



class LearnConfigError(DedsError, ValueError):
    """A learning run's configuration with an unknown key or a value out of range."""


class RecipeError(DedsError, ValueError):
    """A sweep recipe file with a bad key or value."""


class SweepError(DedsError, RuntimeError):
    """A sweep's runs failed, or its output directory belongs to another recipe."""


class ExplorerError(DedsError, ValueError):
    """The explorer cannot be built from this input."""


def did_you_mean(name: str, candidates: list[str] | tuple[str, ...]) -> str:
    """A ``did you mean`` hint for ``name`` among ``candidates`` (empty when none is close)."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    if not close:  # a longer or shorter spelling: "precondition" for "pre"
        close = [c for c in candidates if len(c) >= 3 and len(name) >= 3
                 and (name.startswith(c) or c.startswith(name))][:3]
    if not close:
        return ""
    return " (did you mean " + " or ".join(repr(c) for c in close) + "?)"


def require(module: str, extra: str) -> object:
    """Import an optional module or raise :class:`MissingDependencyError` with an install hint."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            f"this feature needs the optional package {module!r}; "
            f"install it with: pip install 'deds-supervisor[{extra}]'"
        ) from exc
