"""Subcommands from other packages, through the ``deds.commands`` entry-point group.

A distribution declares ``NAME = "module:function"`` in the group, and the function adds
subcommand NAME to the ``deds`` subparsers (the robot's commands: :mod:`sim.cli`). They are
loaded when first needed, to run one or to list every command in ``deds --help``, so that
``deds --version`` and the built-in commands neither import importlib.metadata (which scans
the installed distributions) nor the plugins' modules.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import Any

EXIT_BAD = 2
#: the entry-point group through which other packages add subcommands (the robot's: sim.cli)
COMMAND_GROUP = "deds.commands"


class _CommandMap(dict[str, argparse.ArgumentParser]):
    """The subcommands' parsers by name. Looking up a name that is not there first calls
    ``on_miss`` (once): the plugin commands are added only when one may be asked for."""

    def __init__(self) -> None:
        super().__init__()
        self.on_miss: Callable[[], None] | None = None

    def load(self) -> None:
        on_miss, self.on_miss = self.on_miss, None
        if on_miss is not None:
            on_miss()

    def __contains__(self, name: object) -> bool:
        if not super().__contains__(name):
            self.load()
        return super().__contains__(name)

    def __missing__(self, name: str) -> argparse.ArgumentParser:
        self.load()
        if not super().__contains__(name):
            raise KeyError(name)
        return super().__getitem__(name)


class Commands(argparse._SubParsersAction):  # type: ignore[type-arg]
    """The subparsers action of ``deds``. It adds the plugin commands
    (:func:`add_plugin_commands`) the first time a command it does not have is asked for,
    or when ``--help`` lists them all."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.choices = self._name_parser_map = self._commands = _CommandMap()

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
    """``(name, value)`` of the installed entry points in ``group``."""
    from importlib.metadata import entry_points

    return [(ep.name, ep.value) for ep in entry_points(group=group)]


def _load_entry_point(value: str) -> Any:
    """The object an entry point's ``module:attr [extras]`` names."""
    from importlib.metadata import EntryPoint

    return EntryPoint(name="", value=value, group=COMMAND_GROUP).load()


def _add_broken(sub: Any, name: str, target: str, exc: BaseException) -> None:
    why = f"{type(exc).__name__}: {exc}"
    p = sub.add_parser(name, help=f"(unavailable: {target} failed to import)")
    p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)

    def broken(args: argparse.Namespace) -> int:
        sys.stderr.write(f"deds: error: the command {name!r} could not be loaded from "
                         f"{target}: {why}\n")
        return EXIT_BAD

    p.set_defaults(func=broken)
