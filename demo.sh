#!/usr/bin/env bash
# One command for a newcomer: install everything, then run the main job and write out/.
set -euo pipefail
cd "$(dirname "$0")"

if ! command -v dot >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "== installing Graphviz (apt-get install graphviz)"
    apt-get update -qq && apt-get install -y -qq graphviz >/dev/null
  else
    echo "warning: Graphviz 'dot' not found; SVG rendering will be skipped" >&2
  fi
fi
echo "== installing deds-supervisor with all extras"
python -m pip install -q -e ".[dev]"

mkdir -p out
SPEC=specs/quadruped.toml
[ -f "$SPEC" ] || SPEC=specs/quadruped_small.toml
echo "== compiling $SPEC"
deds compile "$SPEC" -o out/supervisor.json
echo "== verifying independently"
deds verify out/supervisor.json
echo "== model checking"
deds ctl out/supervisor.json "AG (p1 | p2 | p3 | p4 | p5)" "EF p4" "AG EF p5"
echo "== drawing"
if command -v dot >/dev/null 2>&1; then
  deds dot out/supervisor.json --project p1,p2,p3,p4,p5 --render svg -o out/supervisor.dot
else
  deds dot out/supervisor.json --project p1,p2,p3,p4,p5 -o out/supervisor.dot
fi
if deds learn --help >/dev/null 2>&1; then
  echo "== short supervised learning run on the PyBullet quadruped (Dyna; the paper's plain Q: deds sweep specs/recipes/paper-turn.toml)"
  deds learn --task turn --steps 1500 --explore-until 1000 --method dyna --seed 2 --out out/runs/turn-demo
  deds plot out/runs/turn-demo
  if command -v dot >/dev/null 2>&1; then
    deds gait out/runs/turn-demo -o out/turn-gait.dot --render svg
  else
    deds gait out/runs/turn-demo -o out/turn-gait.dot
  fi
  echo "== the supervisor explorer (one self-contained HTML page: open it in a browser)"
  deds explore specs/quadruped.toml --run out/runs/turn-demo --ctl "EF p4" -o out/explorer.html
fi
echo "== done: see out/"
ls -1 out
