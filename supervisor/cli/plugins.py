"""Subcommands from other packages, through the ``deds.commands`` entry-point group.

A distribution declares ``NAME = "module:function"`` in the group, and the function adds
subcommand NAME to the ``deds`` subparsers (the robot's commands: :mod:`sim.cli`). They are
loaded when first needed, to run one or to list every command in ``deds --help``, so that
``deds --version`` and the built-in commands neither import importlib.metadata (which scans
the installed distributions) nor the plugins' modules.

The group's entry points are cached in ``$DEDS_CACHE_DIR`` (default
``$XDG_CACHE_HOME/deds``, else ``~/.cache/deds``), one file per interpreter, keyed on the
distributions each ``sys.path`` entry holds (their ``*.dist-info`` / ``*.egg-info`` names
and modification times): installing, upgrading or removing a distribution changes them,
so the next lookup scans again, and other files in a path directory do not matter.
``DEDS_CACHE_DIR=""`` turns the cache off. Scanning 140 distributions costs some 25 ms, a
visible part of ``deds --help``'s start-up.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import re
import sys
import zlib
from collections.abc import Callable, Iterator, Mapping
from typing import Any

EXIT_BAD = 2
#: the entry-point group through which other packages add subcommands (the robot's: sim.cli)
COMMAND_GROUP = "deds.commands"


class _CommandMap(dict[str, argparse.ArgumentParser]):
    """The subcommands' parsers by name, built when first looked up.

    ``pending`` holds the declared commands whose parsers are not built yet (a name is in
    the map all the same); looking one up builds it. Looking up a name that is neither
    there nor pending first calls ``on_miss`` (once): the plugin commands are added only
    when one may be asked for."""

    def __init__(self) -> None:
        super().__init__()
        self.on_miss: Callable[[], None] | None = None
        self.pending: dict[str, Callable[[], None]] = {}
        self.order: dict[str, None] = {}  # every name, declared or added, in that order
        self.adding = False

    def load(self) -> None:
        on_miss, self.on_miss = self.on_miss, None
        if on_miss is not None:
            on_miss()

    def __contains__(self, name: object) -> bool:
        if super().__contains__(name) or name in self.pending:
            return True
        if not self.adding:
            self.load()
        return super().__contains__(name)

    def __setitem__(self, name: str, parser: argparse.ArgumentParser) -> None:
        self.order.setdefault(name)
        super().__setitem__(name, parser)

    def __iter__(self) -> Iterator[str]:
        return iter(list(self.order))

    def __missing__(self, name: str) -> argparse.ArgumentParser:
        build = self.pending.get(name)
        if build is not None:
            build()
            if not super().__contains__(name):
                raise AssertionError(f"building the command {name!r} did not add it")
            return super().__getitem__(name)
        self.load()
        if not super().__contains__(name):
            raise KeyError(name)
        return super().__getitem__(name)


class Commands(argparse._SubParsersAction):  # type: ignore[type-arg]
    """The subparsers action of ``deds``.

    Commands are *declared* with their line for ``--help`` (:meth:`declare`) and their
    parsers built only when the command runs or shows its own help, so start-up builds one
    parser, not thirty. It adds the plugin commands (:func:`add_plugin_commands`) the
    first time a command it does not have is asked for, or when ``--help`` lists them all."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.choices = self._name_parser_map = self._commands = _CommandMap()

    def declare(self, helps: Mapping[str, str], build: Callable[[Any], None]) -> None:
        """List the commands ``helps`` names (with their help lines) now; ``build(self)``
        adds their parsers (through :meth:`add_parser`) when one of them is looked up."""
        for name, text in helps.items():
            self._choices_actions.append(self._ChoicesPseudoAction(name, (), text))
            self._commands.pending[name] = lambda: build(self)
            self._commands.order.setdefault(name)

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser:
        if self._commands.pending.pop(name, None) is not None:
            listed = next(a.help for a in self._choices_actions if a.metavar == name)
            given = kwargs.pop("help", listed)  # declare() has listed it
            if given != listed:
                raise AssertionError(f"command {name!r} declared with help {listed!r} "
                                     f"but built with {given!r}")
        self._commands.adding = True  # argparse's duplicate check must not load plugins
        try:
            parser: argparse.ArgumentParser = super().add_parser(name, **kwargs)
        finally:
            self._commands.adding = False
        return parser

    def add_plugins_on_demand(self) -> None:
        """Called once the built-in commands are in (a name they do not have is a plugin's)."""
        self._commands.on_miss = lambda: add_plugin_commands(self)

    def _get_subactions(self) -> list[argparse.Action]:  # the list of commands in --help
        self._commands.load()
        return super()._get_subactions()


def add_plugin_commands(sub: Any) -> None:
    """Subcommands other packages register in the ``deds.commands`` entry-point group
    (``NAME = "module:function"``, the function adds subcommand NAME). A command whose
    module fails to import stays listed and reports the error when run."""
    for name, value in sorted(_entry_points(COMMAND_GROUP), key=lambda e: e[0]):
        try:
            add = _load_entry_point(value)
        except Exception as exc:  # a broken plugin must not take the other commands down
            _add_broken(sub, name, value, exc)
            continue
        add(sub)


def _entry_points(group: str) -> list[tuple[str, str]]:
    """``(name, value)`` of the installed entry points in ``group``, from the cache when the
    distributions on ``sys.path`` are those it was written for."""
    key = _environment_key()
    path = _cache_file()
    if path is not None:
        try:
            with open(path, encoding="utf-8") as fh:
                cached = json.load(fh)
            if cached.get("key") == key and group in cached.get("groups", {}):
                return [(str(n), str(v)) for n, v in cached["groups"][group]]
        except (OSError, ValueError, TypeError, AttributeError):
            pass  # absent, unreadable or from another version: scan
    found = scan_entry_points(group)
    if path is not None:
        _write_cache(path, {"key": key, "groups": {group: found}})
    return found


def scan_entry_points(group: str) -> list[tuple[str, str]]:
    """``(name, value)`` of ``group``'s entry points, read through importlib.metadata."""
    from importlib.metadata import entry_points

    return [(ep.name, ep.value) for ep in entry_points(group=group)]


def _environment_key() -> list[object]:
    """What the installed distributions depend on: the interpreter, and for each
    ``sys.path`` entry the distributions in it (the ``*.dist-info`` and ``*.egg-info``
    entries importlib.metadata reads, each with its modification time), or the entry's own
    time where it is not a directory (a zip file), or ``None`` where it does not exist."""
    key: list[object] = [sys.executable, sys.version]
    for entry in sys.path:
        key.append([entry, _distributions_in(entry or ".")])
    return key


def _distributions_in(entry: str) -> object:
    try:
        with os.scandir(entry) as found:
            return sorted([e.name, e.stat().st_mtime_ns] for e in found
                          if e.name.endswith((".dist-info", ".egg-info")))
    except NotADirectoryError:  # a zip file: its own time
        pass
    except OSError:
        return None
    try:
        return os.stat(entry).st_mtime_ns
    except OSError:
        return None


def _cache_file() -> str | None:
    root = os.environ.get("DEDS_CACHE_DIR")
    if root is None:
        xdg = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        root = os.path.join(xdg, "deds")
    if not root:
        return None
    tag = zlib.crc32(sys.executable.encode("utf-8", "surrogateescape"))
    return os.path.join(root, f"entry-points-{tag:08x}.json")


def _write_cache(path: str, data: dict[str, object]) -> None:
    """Write the cache atomically; a cache that cannot be written is simply not kept."""
    from supervisor.errors import OutputError
    from supervisor.fileio import atomic_write_text

    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        atomic_write_text(path, json.dumps(data))
    except (OSError, OutputError):
        pass


_ENTRY_POINT = re.compile(r"^\s*(?P<module>[\w.]+)\s*(:\s*(?P<attr>[\w.]+)\s*)?(\[.*\])?\s*$")


def _load_entry_point(value: str) -> Any:
    """The object an entry point's ``module:attr [extras]`` names (what
    ``importlib.metadata.EntryPoint.load`` does, without importing importlib.metadata)."""
    match = _ENTRY_POINT.match(value)
    if match is None:
        raise ValueError(f"malformed entry point {value!r}: expected 'module:attr'")
    obj: Any = importlib.import_module(match["module"])
    for part in match["attr"].split(".") if match["attr"] else ():
        obj = getattr(obj, part)
    return obj


def _add_broken(sub: Any, name: str, target: str, exc: BaseException) -> None:
    why = f"{type(exc).__name__}: {exc}"
    p = sub.add_parser(name, help=f"(unavailable: {target} failed to import)")
    p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

    def broken(args: argparse.Namespace) -> int:
        sys.stderr.write(f"deds: error: the command {name!r} could not be loaded from "
                         f"{target}: {why}\n")
        return EXIT_BAD

    p.set_defaults(func=broken)
