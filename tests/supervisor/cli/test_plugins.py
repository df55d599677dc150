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
