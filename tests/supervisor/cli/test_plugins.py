"""Commands from other packages (the ``deds.commands`` entry-point group): loaded, listed, and
a broken one reported instead of silently lost. Each case runs ``deds`` in a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.paths import ROOT

HIDE = '''
import importlib.abc, sys
class Hide(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {hidden!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None
sys.meta_path.insert(0, Hide())
from supervisor.cli import main
sys.exit(main(sys.argv[1:]))
'''


def _deds(*args: str, hidden: tuple[str, ...] = (), path: Path | None = None
          ) -> subprocess.CompletedProcess[str]:
    code = HIDE.format(hidden=set(hidden))
    env = None
    if path is not None:
        import os

        env = {**os.environ, "PYTHONPATH": f"{path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          cwd=ROOT, env=env, check=False)


def test_the_robot_commands_come_from_entry_points() -> None:
    out = _deds("--help")
    assert out.returncode == 0
    for cmd in ("learn", "plot", "gait", "replay", "audit", "learn-speed"):
        assert cmd in out.stdout


def test_learn_without_the_sim_extra_says_which_extra_in_one_line(tmp_path: Path) -> None:
    out = _deds("learn", "--task", "turn", "--steps", "10", "--out", str(tmp_path / "r"),
                hidden=("pybullet", "gymnasium", "matplotlib", "tqdm", "PIL"))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert "pip install 'deds-supervisor[sim]'" in lines[0] and "pybullet" in lines[0]
    assert not (tmp_path / "r").exists()


def test_the_core_commands_work_without_the_sim_extra() -> None:
    out = _deds("check", str(ROOT / "specs" / "quadruped_small.toml"),
                hidden=("pybullet", "gymnasium", "matplotlib", "tqdm", "PIL"))
    assert out.returncode == 0 and "OK" in out.stdout


def test_a_command_whose_module_fails_to_import_is_listed_and_reports_why(tmp_path: Path) -> None:
    dist = tmp_path / "broken_plugin-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text("[deds.commands]\nfly = no_such_module:add_fly\n")
    helped = _deds("--help", path=tmp_path)
    assert helped.returncode == 0 and "fly" in helped.stdout and "unavailable" in helped.stdout
    out = _deds("fly", path=tmp_path)
    assert out.returncode == 2
    assert "no_such_module" in out.stderr and "could not be loaded" in out.stderr
    # the other commands are still there
    assert _deds("check", str(ROOT / "specs" / "quadruped_small.toml"),
                 path=tmp_path).returncode == 0


def test_version_and_builtin_commands_load_no_plugins() -> None:
    # the entry points are read (importlib.metadata) and the plugins imported only when a
    # plugin command runs or --help lists every command
    code = ("import sys\nfrom supervisor.cli import main\n"
            "for argv in (['--version'], ['check', sys.argv[1]]):\n"
            "    try:\n        main(argv)\n    except SystemExit:\n        pass\n"
            "print(sorted(m for m in sys.modules if m == 'importlib.metadata' or m == 'sim'"
            " or m.startswith('sim.')))")
    out = subprocess.run([sys.executable, "-c", code, str(ROOT / "specs" / "quadruped_small.toml")],
                         capture_output=True, text=True, cwd=ROOT, check=False)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().splitlines()[-1] == "[]"


# -- the entry-point cache ---------------------------------------------------------------------
_LOOKUP = ("import json, sys\nfrom supervisor.cli.plugins import COMMAND_GROUP, _entry_points\n"
           "found = _entry_points(COMMAND_GROUP)\n"
           "print(json.dumps([sorted(map(list, found)), 'importlib.metadata' in sys.modules]))")
_SCAN = ("import json\nfrom importlib.metadata import entry_points\n"
         "found = entry_points(group='deds.commands')\n"
         "print(json.dumps(sorted([e.name, e.value] for e in found)))")


def _python(code: str, cache: Path | str, path: Path | None = None
            ) -> subprocess.CompletedProcess[str]:
    import os

    env = {**os.environ, "DEDS_CACHE_DIR": str(cache)}
    if path is not None:
        env["PYTHONPATH"] = f"{path}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT, env=env, check=True)


def _lookup(cache: Path | str, path: Path | None = None) -> tuple[list[list[str]], bool]:
    import json

    found, scanned = json.loads(_python(_LOOKUP, cache, path).stdout)
    return found, scanned


def _plugin(root: Path, name: str, command: str) -> None:
    dist = root / f"{name}-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(f"[deds.commands]\n{command} = {name}:add\n")


def test_cached_entry_points_are_what_importlib_metadata_finds(tmp_path: Path) -> None:
    import json

    cache, site = tmp_path / "cache", tmp_path / "site"
    site.mkdir()
    oracle = json.loads(_python(_SCAN, "", site).stdout)
    first, scanned_first = _lookup(cache, site)
    again, scanned_again = _lookup(cache, site)
    assert first == again == oracle
    assert scanned_first and not scanned_again  # the second lookup read the cache
    assert len(list(cache.iterdir())) == 1


def test_installing_a_distribution_invalidates_the_cache(tmp_path: Path) -> None:
    import json

    cache, site = tmp_path / "cache", tmp_path / "site"
    site.mkdir()
    before, _ = _lookup(cache, site)
    assert "fly" not in {n for n, _ in before}
    _plugin(site, "fly_plugin", "fly")  # a new *.dist-info changes the directory's time
    after, scanned = _lookup(cache, site)
    assert scanned and after == json.loads(_python(_SCAN, "", site).stdout)
    assert ["fly", "fly_plugin:add"] in after
    import shutil

    shutil.rmtree(site / "fly_plugin-1.0.dist-info")  # and removing it does too
    assert _lookup(cache, site)[0] == before


def test_other_files_in_a_path_directory_keep_the_cache(tmp_path: Path) -> None:
    cache, site = tmp_path / "cache", tmp_path / "site"
    site.mkdir()
    _plugin(site, "fly_plugin", "fly")
    first, _ = _lookup(cache, site)
    (site / "out.json").write_text("{}")  # e.g. a command's output in the working directory
    (site / "notes").mkdir()
    again, scanned = _lookup(cache, site)
    assert again == first and not scanned


def test_a_corrupt_or_unwritable_cache_is_ignored(tmp_path: Path) -> None:
    cache = tmp_path / "cache"
    good, _ = _lookup("")
    _lookup(cache)
    for f in cache.iterdir():
        f.write_text("{not json")
    assert _lookup(cache) == (good, True)
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert _lookup(blocker / "sub") == (good, True)  # cannot be created: no cache, same answer
    assert _lookup("") == (good, True)  # DEDS_CACHE_DIR="" turns it off


def test_entry_point_values_load_like_importlib_metadata() -> None:
    from importlib.metadata import EntryPoint

    from supervisor.cli.plugins import _load_entry_point

    for value in ("sim.cli:add_learn", "os.path:join", "os:path.join", "json",
                  "sim.cli : add_plot [sim]"):
        assert _load_entry_point(value) is EntryPoint(name="", value=value, group="g").load()


# -- commands declared first, their parsers built on demand -------------------------------------
def _commands(parser: object) -> object:
    import argparse

    from supervisor.cli.plugins import Commands

    actions = [a for a in parser._actions if isinstance(a, Commands)]  # type: ignore[attr-defined]
    assert len(actions) == 1 and isinstance(actions[0], argparse.Action)
    return actions[0]


def test_help_builds_no_command_parser_and_lists_what_the_built_ones_say() -> None:
    from supervisor.cli import build_parser

    lazy = build_parser()
    listing = lazy.format_help()
    commands = _commands(lazy)._commands  # type: ignore[attr-defined]
    declared = list(commands.pending)
    assert len(declared) >= 13 and "compile" in declared
    assert not any(dict.__contains__(commands, n) for n in declared)  # nothing built yet
    eager = build_parser()
    built = _commands(eager)._commands  # type: ignore[attr-defined]
    for name in list(built.pending):
        assert built[name].prog == f"deds {name}"  # builds it
    assert not built.pending
    # building checks each module's help against the declared line (an AssertionError
    # otherwise) and adds no second line: the listing is the same
    assert eager.format_help() == listing
    for name in declared:
        assert name in listing


def test_a_declared_command_builds_only_its_own_module() -> None:
    from supervisor.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["check", "x.toml"])
    assert args.spec == "x.toml"
    commands = _commands(parser)._commands  # type: ignore[attr-defined]
    assert dict.__contains__(commands, "check") and dict.__contains__(commands, "compile")
    assert not dict.__contains__(commands, "sweep") and "sweep" in commands.pending
    assert commands.on_miss is not None  # the plugins were not looked up either


def test_an_unknown_command_lists_every_command_in_order() -> None:
    out = _deds("nosuch")
    assert out.returncode == 2
    listed = out.stderr.split("choose from ", 1)[1]
    names = [n.strip(" '()\n") for n in listed.split(",")]
    for name in ("check", "compile", "sweep-report", "markov-test", "learn", "audit"):
        assert name in names
    assert names.index("check") < names.index("compile") < names.index("learn")
