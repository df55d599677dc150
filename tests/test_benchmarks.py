"""The benchmarks run: a benchmark whose code rots prints error rows instead of numbers."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from supervisor import load_spec
from supervisor.logic.valuations import Valuations
from tests.paths import ROOT

#: the stride goals of the walking basis (`--stride 0.02,0.04`), which the committed crawls
#: of specs/quadruped_crawl.toml were learned with
STRIDE = (0.02, 0.04)


def test_engine_comparison_runs_on_a_small_spec() -> None:
    res = subprocess.run([sys.executable, "-m", "benchmarks.bench_symbolic", "--only",
                          "specs/quadruped_small.toml", "--repeats", "1"], capture_output=True,
                         text=True, cwd=ROOT, check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    rows = [ln for ln in res.stdout.splitlines() if ln.startswith("| quadruped_small")]
    assert len(rows) == 2 and all("Error" not in r for r in rows), res.stdout


def test_domain_benchmark_counts_what_brute_force_counts(tmp_path: Path) -> None:
    """Both orders' BDDs of radial5's domain have as many models as the valuations that
    numpy evaluation of the constraints accepts (all 2**17 of them)."""
    spec = load_spec(ROOT / "specs" / "radial" / "radial5.toml")
    vals = Valuations(spec.predicate_names)
    expected = int(np.logical_and.reduce([vals(c.expr) for c in spec.domain]).sum())
    out = tmp_path / "rows.json"
    res = subprocess.run([sys.executable, "-m", "benchmarks.bench_domain", "--legs", "5",
                          "--json", str(out)], capture_output=True, text=True, cwd=ROOT,
                         check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    rows = json.loads(out.read_text())
    assert [r["order"] for r in rows] == ["derived", "dynamic reordering"]
    assert all(r["valuations"] == expected and r["nodes"] > 0 for r in rows), rows


def test_the_committed_walking_policy_of_the_predicate_state_walks() -> None:
    """docs/results/walk-predicate-policy.json (DEDS state -> action, from a learned gait)
    moves the ideal robot forward by the walking criterion's 5 mm per activation or more,
    straight; uniform allowed actions (the same executor with an empty policy) do not."""
    from benchmarks.experiments.walk_trials import execute_policy

    policy = json.loads((ROOT / "docs/results/walk-predicate-policy.json").read_text())
    spec = str(ROOT / "specs/quadruped.toml")
    walk = execute_policy(policy, spec, backend="kinematic", steps=300)
    assert walk.falls == 0
    assert walk.forward >= 0.005 and walk.rotation < 0.001
    assert walk.fallbacks < walk.activations // 4  # it is the policy that walks
    rand = execute_policy({}, spec, backend="kinematic", steps=300)
    assert rand.fallbacks == rand.activations and abs(rand.forward) < 0.002


def test_the_committed_crawl_policy_walks_with_its_controller_goals() -> None:
    """docs/results/crawl-predicate-policy.json (seven DEDS states, no memory) walks the
    ideal robot by the walking criterion, straight and almost without uniform fallbacks,
    under the goals it was written for (--stride 0.04,0.08 --shift-margin 0.02); under the
    paper's goals the same policy does not."""
    from benchmarks.experiments.walk_trials import execute_policy

    policy = json.loads((ROOT / "docs/results/crawl-predicate-policy.json").read_text())
    spec = str(ROOT / "specs/quadruped.toml")
    walk = execute_policy(policy, spec, backend="kinematic", steps=300, stride=(0.04, 0.08),
                          shift_margin=0.02)
    assert walk.falls == 0 and walk.forward >= 0.005 and walk.rotation < 0.001
    assert walk.fallbacks <= 2
    paper = execute_policy(policy, spec, backend="kinematic", steps=300)
    assert paper.forward < 0.002


def test_model_radius_of_the_policys_own_data_is_the_policy() -> None:
    """walk_trials radius: from the crawl policy's own activations (epsilon 0) every state of
    the model has the one action the policy took there, so value iteration returns the
    policy on those states (oracle: the policy file) and its execution walks like the
    policy; from uniform data (epsilon 1) the model's optimum does not walk."""
    from benchmarks.experiments.walk_trials import model_radius

    policy = json.loads((ROOT / "docs/results/crawl-predicate-policy.json").read_text())
    own, uniform = model_radius(policy, str(ROOT / "specs/quadruped.toml"), actions="crawl",
                                epsilons=(0.0, 1.0), steps=1500, eval_steps=300,
                                stride=(0.04, 0.08), shift_margin=0.02)
    assert own.epsilon == 0.0 and own.states >= 5 and own.agree == own.states
    assert own.forward >= 0.005
    assert uniform.agree < uniform.states and uniform.forward < 0.005


def test_model_radius_rows_of_several_min_counts_are_those_of_separate_runs() -> None:
    """walk_trials radius --min-count 5,30 scores each count on the same data: oracle, one
    run per count (the data are seeded, so a separate run sees the same activations)."""
    from benchmarks.experiments.walk_trials import model_radius

    policy = json.loads((ROOT / "docs/results/stride-walk-policy.json").read_text())
    kw = {"epsilons": (0.3,), "steps": 400, "eval_steps": 60, "seed": 2,
          "stride": (0.02, 0.04), "shift_margin": 0.02, "shift_from": "stance",
          "lift_margin": 0.016}
    spec = str(ROOT / "specs/quadruped_crawl.toml")
    both = model_radius(policy, spec, min_counts=(5, 30), **kw)  # type: ignore[arg-type]
    one = [model_radius(policy, spec, min_counts=(m,), **kw)[0]  # type: ignore[arg-type]
           for m in (5, 30)]
    assert [r.min_count for r in both] == [5, 30]
    assert both == one
    for r in both:  # the trace is the executed chain: each activation starts where the last ended
        assert len(r.trace) == 60
        assert all(a[2] == b[0] for a, b in zip(r.trace, r.trace[1:], strict=False))
        assert abs(sum(f for *_, f, _ in r.trace[30:]) / 30 - r.forward) < 1e-12


def test_exploration_coverage_counts_what_the_log_holds(tmp_path: Path) -> None:
    """walk_trials coverage against a direct count of a real (short) trial's log.jsonl."""
    from benchmarks.experiments.walk_trials import exploration_coverage
    from supervisor import compile_spec

    run = tmp_path / "run"
    res = subprocess.run([sys.executable, "-m", "supervisor", "learn", "--task", "walk",
                          "--env", "kinematic", "--steps", "120", "--explore-until", "100",
                          "--out", str(run), "--no-progress"], capture_output=True, text=True,
                         cwd=ROOT, check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    rows = [json.loads(ln) for ln in (run / "log.jsonl").read_text().splitlines()][:100]
    spec = load_spec(ROOT / "specs/quadruped_follow.toml")  # the walking default's
    assert json.loads((run / "config.json").read_text())["env"]["spec"].endswith(
        "quadruped_follow.toml")
    first = rows[0]
    policy = {spec.format_state(first["s"]): spec.actions[first["a"]].name}
    c = exploration_coverage(str(run), policy)
    assert c.activations == 100
    assert c.states == len({r["s"] for r in rows})
    assert c.pairs == len({(r["s"], r["a"]) for r in rows})
    sup = compile_spec(spec)
    assert c.supervised_states == len(sup.states)
    assert c.allowed_pairs == sum(len(sup.allowed(s)) for s in sup.states)
    assert c.per_state[0][1] == sum(r["s"] == first["s"] for r in rows)
    assert c.per_state[0][2] == sum((r["s"], r["a"]) == (first["s"], first["a"]) for r in rows)
    assert (c.policy_states, c.policy_pairs, c.policy_size) == (1, 1, 1)
    with pytest.raises(ValueError, match="not in the run's action set"):
        exploration_coverage(str(run), {"{p5}": "phi9[x|0]"})


def test_beam_search_finds_what_brute_force_finds_and_its_sequence_replays() -> None:
    """walk_trials search, wide enough to keep every configuration of depth 1, against an
    exhaustive search of all two-activation sequences on the ideal robot, and its best
    sequence replayed from a reset."""
    from benchmarks.experiments.walk_trials import beam_search
    from sim import QuadrupedDedsEnv
    from sim.action_sets import action_subset
    from supervisor import compile_spec

    spec = action_subset(load_spec(ROOT / "specs/quadruped.toml"), "straight")
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec=spec, backend="kinematic", task="walk")
    env.reset(seed=0)
    start = env.save_state()
    score: dict[tuple[int, ...], float] = {}
    for a in sup.allowed(env.state):
        env.restore_state(start)
        _, _, _, _, first = env.step(int(a))
        middle = env.save_state()
        for b in sup.allowed(env.state):
            env.restore_state(middle)
            _, _, _, _, second = env.step(int(b))
            score[(int(a), int(b))] = (first["translation_body"][0]
                                       + second["translation_body"][0])
    found = beam_search(spec, 2, 1000, rotation_weight=0.0)
    assert found.forward == pytest.approx(max(score.values()), abs=1e-12)
    assert found.actions in score and score[found.actions] == pytest.approx(found.forward)
    env.reset(seed=0)  # the sequence does from a fresh reset what the search said
    moved = sum(env.step(a)[4]["translation_body"][0] for a in found.actions)
    env.close()
    assert moved == pytest.approx(found.forward, abs=1e-12)
    assert len(found.best_per_depth) == 2 and found.best_per_depth[-1] == found.forward


def test_memoryless_beam_search_keeps_one_action_per_state() -> None:
    """walk_trials search --memoryless against an exhaustive search of the three-activation
    sequences that a policy of the DEDS state can produce (a state met twice gets the same
    action), and its longer best sequence replayed: every state it visits repeats the
    policy's action for it."""
    from benchmarks.experiments.walk_trials import beam_search
    from sim import QuadrupedDedsEnv
    from sim.action_sets import action_subset
    from supervisor import compile_spec

    spec = action_subset(load_spec(ROOT / "specs/quadruped.toml"), "straight")
    sup = compile_spec(spec)
    env = QuadrupedDedsEnv(spec=spec, backend="kinematic", task="walk")
    env.reset(seed=0)
    score: dict[tuple[int, ...], float] = {}
    excluded = 0

    def extend(seq: tuple[int, ...], states: tuple[int, ...], fwd: float) -> None:
        nonlocal excluded
        if len(seq) == 3:
            score[seq] = fwd
            return
        saved = env.save_state()
        for a in sup.allowed(states[-1]):
            earlier = [seq[k] for k, s in enumerate(states[:-1]) if s == states[-1]]
            if earlier and earlier[0] != a:
                excluded += 1  # no policy of the state does this
                continue
            env.restore_state(saved)
            info = env.step(int(a))[4]
            extend((*seq, int(a)), (*states, env.state), fwd + info["translation_body"][0])

    extend((), (env.state,), 0.0)
    assert excluded > 0  # the constraint binds on these sequences
    found = beam_search(spec, 3, 1000, rotation_weight=0.0, memoryless=True)
    assert found.forward == pytest.approx(max(score.values()), abs=1e-12)
    assert score[found.actions] == pytest.approx(found.forward, abs=1e-12)

    longer = beam_search(spec, 8, 20, memoryless=True)
    env.reset(seed=0)
    taken: dict[int, int] = {}
    for a in longer.actions:
        assert taken.setdefault(env.state, a) == a
        env.step(a)
    env.close()
    assert tuple(taken.items()) == longer.policy


def test_policy_search_scores_what_executing_its_policy_gives_and_never_gets_worse() -> None:
    """walk_trials policy-search from the committed walking policy: its reported forward
    progress and rotation are what ``execute_policy`` (a separate executor) measures for the
    policy it returns, every accepted change raised the score, and the result scores at
    least the start."""
    from benchmarks.experiments.walk_trials import execute_policy, policy_search

    text = json.loads((ROOT / "docs/results/walk-predicate-policy.json").read_text())
    spec_path = str(ROOT / "specs/quadruped.toml")
    spec = load_spec(spec_path)
    index = {a.name: i for i, a in enumerate(spec.actions)}
    start = {spec.parse_state(k): index[v] for k, v in text.items()}
    res = policy_search(spec_path, steps=60, sweeps=1, states=1, start=start)
    assert list(res.history) == sorted(res.history) and len(set(res.history)) == len(
        res.history)
    assert res.score >= res.history[0] and res.score == res.history[-1]
    assert res.evaluations > 1
    policy = {spec.format_state(s): spec.actions[a].name for s, a in res.policy}
    run = execute_policy(policy, spec_path, backend="kinematic", steps=60, seed=0)
    assert run.forward == pytest.approx(res.forward, abs=1e-12)
    assert run.rotation == pytest.approx(res.rotation, abs=1e-12)
    assert res.score == pytest.approx(res.forward - 0.05 * res.rotation, abs=1e-12)


@pytest.mark.parametrize("reach", [None, 0.2])
def test_cycle_prints_what_running_the_gait_measures(reach: float | None) -> None:
    """walk_trials cycle (with and without --placement-reach) against run_gait called on
    the same cycle directly: one line per cycle, the same forward displacement."""
    from sim import QuadrupedDedsEnv
    from sim.control_params import ControlParams, MotionOptions
    from sim.gaits import STRAIGHT_WALK_GAIT, Gait, run_gait
    from sim.kinematics import Reach

    names = STRAIGHT_WALK_GAIT.cycle
    extra = [] if reach is None else ["--placement-reach", str(reach)]
    res = subprocess.run([sys.executable, "-m", "benchmarks.experiments.walk_trials", "cycle",
                          "--backend", "kinematic", "--cycles", "2", *extra, ",".join(names)],
                         capture_output=True, text=True, cwd=ROOT, check=False, timeout=300)
    assert res.returncode == 0, res.stderr
    lines = [ln for ln in res.stdout.splitlines() if ln.startswith("cycle ")]
    printed = [float(ln.split("forward")[1].split("mm")[0]) for ln in lines]
    control = (ControlParams() if reach is None
               else ControlParams(options=MotionOptions(placement_reach=Reach(r_max=reach))))
    env = QuadrupedDedsEnv(load_spec(ROOT / "specs/quadruped.toml"), task="walk",
                           backend="kinematic", control=control)
    try:
        rep = run_gait(Gait("cycle", prelude=(), cycle=names), 2, env=env, seed=0)
    finally:
        env.close()
    assert printed == pytest.approx([round(1000 * c.forward, 1) for c in rep.cycles], abs=0.051)
    assert len(printed) == 2 and "falls 0" in res.stdout


def test_the_committed_learned_crawl_walks_on_the_walking_basis_with_its_goals() -> None:
    """docs/results/stance-walk-policy.json (the crawl plain Q learns with the walking
    basis's stride goals and shifts from the body, ``--shift-from body``) walks the ideal robot on
    specs/quadruped_crawl.toml under those goals; under the paper's goals the same policy
    does not."""
    from benchmarks.experiments.walk_trials import execute_policy
    from sim.tasks import TASK_DEFAULTS

    policy = json.loads((ROOT / "docs/results/stance-walk-policy.json").read_text())
    spec = str(ROOT / "specs/quadruped_crawl.toml")
    d = TASK_DEFAULTS["walk"]
    walk = execute_policy(policy, spec, backend="kinematic", steps=300, stride=STRIDE,
                          shift_margin=d.shift_margin)
    assert walk.falls == 0 and walk.forward >= 0.005 and walk.rotation < 0.001
    assert walk.fallbacks <= 2
    paper = execute_policy(policy, spec, backend="kinematic", steps=300)
    assert paper.forward < 0.002


def test_the_committed_paper_walk_crawl_walks_with_shifts_from_the_stance() -> None:
    """docs/results/paper-walk-hold-policy.json (the crawl plain Q learns without the lift
    margin, seed 300 of paper-walk-hold) walks the ideal robot under the stride goals it
    learned with and the default shifts from the stance; with shifts from the body it does
    not."""
    from benchmarks.experiments.walk_trials import execute_policy
    from sim.tasks import TASK_DEFAULTS

    policy = json.loads((ROOT / "docs/results/paper-walk-hold-policy.json").read_text())
    spec = str(ROOT / "specs/quadruped_crawl.toml")
    d = TASK_DEFAULTS["walk"]
    assert d.shift_from == "stance"
    walk = execute_policy(policy, spec, backend="kinematic", steps=300, stride=STRIDE,
                          shift_margin=d.shift_margin, shift_from=d.shift_from)
    assert walk.falls == 0 and walk.forward >= 0.005 and walk.rotation < 0.001
    assert walk.fallbacks <= 2
    body = execute_policy(policy, spec, backend="kinematic", steps=300, stride=STRIDE,
                          shift_margin=d.shift_margin, shift_from="body")
    assert body.forward < 0.002


def test_the_committed_limit_crawl_walks_on_the_limit_basis() -> None:
    """docs/results/limit-policy.json (the eight-state crawl plain Q learns on
    specs/quadruped_limit.toml, ideal robot, seed 5) walks the ideal robot under the stride
    goals it learned with: its states name the limit predicates p11-p14, so it executes only
    on the limit basis."""
    from benchmarks.experiments.walk_trials import execute_policy
    from sim.tasks import TASK_DEFAULTS

    policy = json.loads((ROOT / "docs/results/limit-policy.json").read_text())
    assert any("p11" in s for s in policy) and len(policy) == 8
    d = TASK_DEFAULTS["walk"]
    walk = execute_policy(policy, str(ROOT / "specs/quadruped_limit.toml"),
                          backend="kinematic", steps=300, stride=STRIDE,
                          shift_margin=d.shift_margin, shift_from=d.shift_from,
                          lift_margin=d.lift_margin)
    assert walk.falls == 0 and walk.forward >= 0.005 and walk.rotation < 0.001
    assert walk.fallbacks <= 30  # uniform choices until the crawl's first state


def test_policy_dot_writes_the_executed_controller_as_dot_text(tmp_path: Path) -> None:
    """walk_trials policy --dot FILE.dot writes the DOT text (no rendering): the same text as
    the library's execution of the policy with the same arguments."""
    from benchmarks.experiments.walk_trials import execute_policy, main

    fsc = ROOT / "docs/results/limit-policy.json"
    spec = str(ROOT / "specs/quadruped_limit.toml")
    out = tmp_path / "crawl.dot"
    assert main(["policy", "--fsc", str(fsc), "--spec", spec, "--backend", "kinematic",
                 "--steps", "40", "--stride", "0.02,0.04", "--shift-margin", "0.02",
                 "--shift-from", "stance", "--lift-margin", "0.016", "--dot", str(out)]) == 0
    run = execute_policy(json.loads(fsc.read_text()), spec, backend="kinematic", steps=40,
                         stride=(0.02, 0.04), shift_margin=0.02, shift_from="stance",
                         lift_margin=0.016)
    assert out.read_text() == run.fsm_dot and run.fsm_dot.startswith("digraph")


def test_policy_of_a_run_executes_on_the_runs_spec_and_goals(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``walk_trials policy RUN`` takes the run's spec and controller goals (so a state the
    greedy phase never acted in gets a uniform choice among the run's actions)."""
    from benchmarks.experiments import walk_trials
    from supervisor.cli import main

    run = tmp_path / "run"
    assert main(["learn", "--task", "walk", "--env", "kinematic", "--steps", "30",
                 "--explore-until", "20", "--stride-tol", "0.006", "--no-progress",
                 "--out", str(run)]) == 0
    seen: dict[str, object] = {}

    def fake(policy: object, spec_path: str, **kw: object) -> object:
        seen.update(kw, spec=spec_path)
        raise ValueError("stop here")

    monkeypatch.setattr(walk_trials, "execute_policy", fake)
    with pytest.raises(SystemExit, match="stop here"):
        walk_trials.main(["policy", str(run), "--backend", "kinematic"])
    assert Path(str(seen["spec"])).name == "quadruped_follow.toml"
    assert seen["follow"] == 0.06 and seen["stride"] is None and seen["shift_margin"] == 0.02
    assert seen["shift_from"] == "stance" and seen["lift_margin"] == 0.016
    assert seen["stride_tol"] == 0.006
    seen.clear()
    with pytest.raises(SystemExit, match="stop here"):
        walk_trials.main(["policy", str(run), "--backend", "kinematic", "--spec",
                          str(ROOT / "specs/quadruped.toml"), "--stride", "0.04,0.08"])
    assert Path(str(seen["spec"])).name == "quadruped.toml" and seen["stride"] == (0.04, 0.08)
    assert seen["follow"] is None  # a given stride replaces the run's footholds


def test_feet_prints_the_replayed_feet_and_the_activations_at_a_limit(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """walk_trials feet against the run's own log and the robot stepped through it here:
    each line's feet (forward, body frame, rounded to mm) and its fraction of activations
    that stopped at a limit."""
    import math

    from benchmarks.experiments import walk_trials
    from sim.env_config import EnvConfig
    from sim.runs import load_run, make_env
    from supervisor.cli import main
    from supervisor.learning.rundir import read_config, read_log

    run = tmp_path / "run"
    assert main(["learn", "--task", "walk", "--env", "kinematic", "--steps", "30",
                 "--explore-until", "20", "--no-progress", "--out", str(run)]) == 0
    capsys.readouterr()
    assert walk_trials.main(["feet", str(run), "--every", "10"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| ") and
             ln[2].isdigit()]
    cfg = read_config(run)
    env_cfg = EnvConfig.from_dict(cfg.env)
    spec, sup = load_run(env_cfg)
    env = make_env(env_cfg, spec, sup, supervised=False)
    env.reset(seed=cfg.seed)
    expected = []
    limited = 0
    for t, row in enumerate([*read_log(run), None]):
        if t % 10 == 0:
            m = env.measurement
            c, s = math.cos(m.yaw), math.sin(m.yaw)
            xs = [round(1000 * (c * (f[0] - m.body[0]) + s * (f[1] - m.body[1])))
                  for f in m.feet]
            expected.append((t, xs, None if t == 0 else limited / 10))
            limited = 0
        if row is None:
            break
        _, _, _, _, info = env.step(int(row["a"]))
        limited += bool(info["at_limit"])
    env.close()
    assert len(lines) == len(expected) == 4
    for ln, (t, xs, frac) in zip(lines, expected, strict=True):
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert int(cells[0].replace(",", "")) == t
        assert [int(c.removesuffix(" mm")) for c in cells[2:6]] == xs
        assert cells[6] == ("–" if frac is None else f"{frac:.2f}")


def test_lift_probe_bins_placements_by_the_margin_the_swing_guard_reads() -> None:
    """``walk_trials lift`` against the swing guard's rule (sim.activation): a placement
    whose triangle is inside by less than ``support_margin`` is refused, one from it on
    reaches its foothold. The guard is moved to 12 mm to see both sides of it move."""
    from benchmarks.experiments.walk_trials import lift_probe

    spec = str(ROOT / "specs/quadruped_crawl.toml")
    for guard in (0.016, 0.012):
        r = lift_probe(spec, steps=300, seed=0, stride=(0.02, 0.04), shift_margin=0.02,
                       shift_from="stance", guard=guard)
        assert r.swings > 0 and r.falls == 0
        assert sum(x for _b, x, _y in r.placements) > 0  # some refusals to check
        for low, refused, reached in r.placements:
            if refused:
                assert low < guard, (guard, low)
            if reached:
                assert low + 0.002 > guard, (guard, low)


def test_the_radius_model_is_scored_by_the_learners_reward() -> None:
    """walk_trials radius estimates its model with deds learn --task walk's reward (the
    stance's progress, weights written out here), not the env's default (the body's): the
    model's summed reward per (state, action) against a hand loop over the same seeded
    activations."""
    import numpy as np

    from benchmarks.experiments.walk_trials import (
        perturbed_action,
        perturbed_model,
        policy_table,
        walk_reward,
    )
    from sim.env_config import EnvConfig
    from sim.runs import robot_env
    from supervisor import compile_spec, load_spec

    path = str(ROOT / "specs/quadruped_crawl.toml")
    spec = load_spec(path)
    sup = compile_spec(spec)
    table = policy_table(spec, json.loads(
        (ROOT / "docs/results/stride-walk-policy.json").read_text()), path)
    cfg = EnvConfig(kind="kinematic", spec=path, stride=(0.02, 0.04), shift_margin=0.02,
                    shift_from="stance", lift_margin=0.016)
    env = robot_env(cfg, spec, backend="kinematic", task="walk")
    try:
        model = perturbed_model(env, sup, table, 0.3, 120, 3, walk_reward())
        body = perturbed_model(env, sup, table, 0.3, 120, 3,
                               walk_reward({"walk_stance": 0.0, "walk_forward": 100.0}))
        rng = np.random.default_rng(3)
        env.reset(seed=3)
        stance: dict[tuple[int, int], float] = {}
        forward: dict[tuple[int, int], float] = {}
        for _ in range(120):
            s = env.state
            a = perturbed_action(s, sup, table, 0.3, rng)
            _, _, _, _, info = env.step(a)
            rot = abs(info["rotation"])
            stance[s, a] = stance.get((s, a), 0.0) + 100 * info["translation_stance"][0] - 2 * rot
            forward[s, a] = forward.get((s, a), 0.0) + 100 * info["translation_body"][0] - 2 * rot
    finally:
        env.close()
    for m, want in ((model, stance), (body, forward)):
        got = {(int(m.pair_s[p]), int(m.pair_a[p])): float(m.pair_r[p]) for p in range(m.n_pairs)}
        assert got.keys() == want.keys()
        assert all(abs(got[k] - want[k]) < 1e-9 for k in want)
    assert any(abs(stance[k] - forward[k]) > 0.1 for k in stance)  # the two rewards differ


FOLLOW_GOALS = {"follow": 0.06, "shift_margin": 0.02, "shift_from": "stance",
                "lift_margin": 0.016}


def test_the_committed_paper_walk_crawl_walks_with_footholds_that_follow() -> None:
    """docs/results/paper-walk-policy.json (the eight-state crawl every paper-walk seed
    learns) walks the ideal robot on specs/quadruped_follow.toml with the default goals: a
    stride (60 mm) per eight activations, no rotation, one uniform choice (the start
    stance, which the crawl never returns to)."""
    from benchmarks.experiments.walk_trials import execute_policy

    policy = json.loads((ROOT / "docs/results/paper-walk-policy.json").read_text())
    assert len(policy) == 8
    walk = execute_policy(policy, str(ROOT / "specs/quadruped_follow.toml"),
                          backend="kinematic", steps=200, **FOLLOW_GOALS)  # type: ignore[arg-type]
    assert walk.falls == 0 and walk.fallbacks == 1
    assert walk.forward == pytest.approx(0.06 / 8, abs=2e-4) and walk.rotation < 1e-6


def test_the_model_of_uniform_data_has_the_crawl_as_its_optimum_with_footholds_that_follow(
) -> None:
    """walk_trials radius on the exact abstraction: the model estimated from uniform
    allowed actions alone (epsilon 1) has an optimum that walks (>= 5 mm per activation)
    and takes the crawl's action in each of the crawl's states."""
    from benchmarks.experiments.walk_trials import model_radius

    policy = json.loads((ROOT / "docs/results/follow-policy.json").read_text())
    (row,) = model_radius(policy, str(ROOT / "specs/quadruped_follow.toml"), epsilons=(1.0,),
                          steps=1500, eval_steps=120, seed=1,
                          **FOLLOW_GOALS)  # type: ignore[arg-type]
    assert row.forward >= 0.005 and row.agree == len(policy)
