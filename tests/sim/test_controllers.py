"""Control basis: naming conventions, the default catalogue, descent and nullspace properties."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.activation import run_activation
from sim.backend import KinematicBackend
from sim.control_params import ControlParams, MotionOptions
from sim.controllers import (
    CONTACT,
    N_COORDS,
    PHI_IDX,
    POSTURE,
    SHIFT_DEPTH,
    SHIFT_FROM,
    Controller,
    Goals,
    Output,
    controllers_of,
    direction,
    nullspace_project,
    objective,
    shift_target,
)
from sim.kinematics import Reference
from sim.motion import apply_step
from sim.robot import RobotParams
from sim.spec import catalogue, quadruped_spec
from supervisor.ir import Action, Binding, Spec

P = RobotParams()
CP = ControlParams()
PAPER = [
    Controller(CONTACT, (0, 1, 2), Output("leg", 0)),
    Controller(POSTURE, (0, 1, 2, 3), Output("phi")),
]


def composite_name(ctrls: list[Controller] | tuple[Controller, ...], ascii: bool = False) -> str:
    """docs/control-basis.md's naming rule, written out here: ``sub ◁ dom``, dominant last."""
    names = [c.ascii_name if ascii else c.name for c in reversed(ctrls)]
    return ("<" if ascii else " ◁ ").join(names)


def test_names_follow_the_convention() -> None:
    assert composite_name(PAPER) == "Φ2[φ|0123] ◁ Φ1[0|012]"
    assert composite_name(PAPER, ascii=True) == "phi2[phi|0123]<phi1[0|012]"
    assert Controller(CONTACT, (1, 2, 3), Output("xy")).name == "Φ1[xy|123]"


def test_the_specs_names_are_the_controllers_names() -> None:
    """specs/quadruped.toml names every action; the controllers its bindings decode to
    carry the same names (so the one spec and the robot's controllers agree)."""
    for a in catalogue().actions:
        ctrls = controllers_of(a)
        assert a.name == composite_name(ctrls)
        assert a.alias == composite_name(ctrls, ascii=True)


def test_the_catalogue_of_the_quadruped_spec() -> None:
    # by the composition rule (docs/quadruped.md): 30 primitives (5 stances x (own legs +
    # xy) = 21 contact, 4 x (leg, φ) + 1 = 9 posture), composites Φ1 ◁ Φ2 and Φ2 ◁ Φ1 with
    # disjoint outputs: 21 x 9 pairs less the 16 that share a leg output, both ways round
    acts = catalogue().actions
    assert len(acts) == 30 + 2 * (21 * 9 - 16)
    assert len(catalogue(composites=False).actions) == 30
    spec = catalogue()
    assert isinstance(spec, Spec) and spec.n == 10 and spec.domain == () == spec.safety
    a = acts[spec.action_index("Φ2[φ|0123] ◁ Φ1[0|012]")]
    assert a.alias == "phi2[phi|0123]<phi1[0|012]"
    assert a.bindings == (
        Binding("contact", "Φ1", ("0", "1", "2"), ("0",)),
        Binding("posture", "Φ2", ("0", "1", "2", "3"), ("phi",)),
    )
    xy = acts[spec.action_index("phi1[xy|123]")]
    assert xy.bindings[0].outputs == ("x", "y")
    for act in acts:
        ctrls = controllers_of(act)
        outs = [set(c.output.coords) for c in ctrls]
        assert len(ctrls) <= 2 and (len(outs) == 1 or not outs[0] & outs[1])
    # every action of the spec runs one of the catalogue's compositions
    assert {b.bindings for b in quadruped_spec().actions} == {b.bindings for b in acts}
    preds = quadruped_spec().predicates
    assert [p.name for p in preds] == [f"p{i}" for i in range(1, 11)]
    assert preds[0].inputs == ("1", "2", "3") and preds[0].controller == "contact"
    assert preds[9].inputs == ("0", "1", "2", "3") and preds[9].controller == "posture"


def test_bad_bindings_are_rejected() -> None:
    with pytest.raises(ValueError):
        Controller.from_binding(Binding("contact", "Φ2", ("0", "1", "2"), ("0",)))
    with pytest.raises(ValueError):
        Controller.from_binding(Binding("contact", "Φ1", ("0", "1"), ("0",)))
    with pytest.raises(ValueError):
        Controller.from_binding(Binding("posture", "Φ2", ("0",), ("z",)))
    with pytest.raises(ValueError):
        controllers_of(Action("plain"))


def _start_poses() -> list[Reference]:
    """Stable, non-trivial stances: body shifted/turned relative to perturbed feet."""
    rng = np.random.default_rng(7)
    out = []
    for _ in range(4):
        ref = Reference.neutral(P)
        for leg in range(4):
            ref.feet[leg][0] += float(rng.uniform(-0.02, 0.02))
            ref.feet[leg][1] += float(rng.uniform(-0.02, 0.02))
        ref.x, ref.y = (float(v) for v in rng.uniform(-0.03, 0.03, 2))
        ref.phi = float(rng.uniform(-0.15, 0.15))
        ref.invalidate()
        out.append(ref)
    return out


PRIMITIVES = [controllers_of(a)[0] for a in catalogue(composites=False).actions]


@pytest.mark.parametrize("ctrl", PRIMITIVES, ids=lambda c: c.ascii_name)
def test_each_controller_decreases_its_objective(ctrl: Controller) -> None:
    for ref in _start_poses():
        if ctrl.output.kind == "leg":  # first make it safe to lift that leg (COM over the others)
            others = tuple(i for i in range(4) if i != ctrl.output.leg)
            run_activation(
                KinematicBackend(ref), [Controller(CONTACT, others, Output("xy"))], ref, CP
            )
        j0 = objective(ref, ctrl)
        backend = KinematicBackend(ref)
        res = run_activation(backend, [ctrl], ref, CP)
        assert not res.timed_out
        j1 = objective(ref, ctrl)
        assert j1 <= j0 + 1e-6, (ctrl.name, j0, j1)
        if res.at_limit:
            continue
        if ctrl.output.kind == "phi":  # one DOF: converges to the minimum over φ, not to 0
            assert abs(direction(ref, ctrl).step[2]) < 2 * CP.tol_phi
        elif j0 > 1e-3:
            assert j1 < 0.5 * j0


@pytest.mark.parametrize(
    "ctrl",
    [
        Controller(CONTACT, (1, 2, 3), Output("xy")),
        Controller(POSTURE, (0, 1, 2, 3), Output("phi")),
    ],
    ids=lambda c: c.ascii_name,
)
def test_body_controllers_descend_monotonically(ctrl: Controller) -> None:
    ref = _start_poses()[1]
    values: list[float] = []

    def tick(_m: object) -> bool:
        values.append(objective(ref, ctrl))
        return False

    run_activation(KinematicBackend(ref), [ctrl], ref, CP, tick)
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(values))


def test_projection_is_orthogonal_to_the_gradient() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        g, s = rng.normal(size=N_COORDS), rng.normal(size=N_COORDS)
        mov = (rng.uniform(size=N_COORDS) > 0.3).astype(float)
        ps = nullspace_project(s, g, mov)
        assert abs(float(ps @ (g * mov))) < 1e-10
        assert np.all(ps[mov == 0] == 0)


COMPOSITES = [
    (
        Controller(CONTACT, (1, 2, 3), Output("xy")),
        Controller(POSTURE, (0, 1, 2, 3), Output("phi")),
    ),
    (
        Controller(POSTURE, (0, 1, 2, 3), Output("phi")),
        Controller(CONTACT, (1, 2, 3), Output("xy")),
    ),
    (Controller(CONTACT, (0, 1, 2, 3), Output("xy")), Controller(POSTURE, (2,), Output("leg", 2))),
    (Controller(POSTURE, (1,), Output("phi")), Controller(CONTACT, (0, 1, 2, 3), Output("leg", 1))),
    (
        Controller(CONTACT, (0, 1, 2), Output("leg", 0)),
        Controller(POSTURE, (0, 1, 2, 3), Output("phi")),
    ),
]


@pytest.mark.parametrize("pair", COMPOSITES, ids=lambda p: composite_name(p, ascii=True))
def test_nullspace_step_does_not_increase_the_dominant(pair: tuple[Controller, Controller]) -> None:
    dom, sub = pair
    mov = np.zeros(N_COORDS)
    for c in pair:
        mov[list(c.output.coords)] = 1.0
    for ref in _start_poses():
        gd = direction(ref, dom).gradient
        s = direction(ref, sub).step
        ps = nullspace_project(s, gd, mov)
        for eps in (1e-3, 1e-2):
            a = ref.copy()
            apply_step(a, eps * ps)
            dj = objective(a, dom) - objective(ref, dom)
            # first order zero: the change is quadratic in eps (model COM moves slightly with legs)
            assert dj <= 5.0 * eps**2 * max(1.0, float(ps @ ps)) + 1e-9
        # and the whole composite activation still makes the dominant converge
        r = ref.copy()
        j0 = objective(r, dom)
        res = run_activation(KinematicBackend(r), [dom, sub], r, CP)
        # (a subordinate moving one of the dominant's own input legs may time out: reported)
        assert not res.timed_out or sub.output.leg in dom.legs
        assert objective(r, dom) <= j0 + 1e-6


def test_unprojected_subordinate_would_disturb() -> None:
    """Sanity check of the test above: without projection the first-order change is visible."""
    dom, sub = COMPOSITES[1]
    ref = _start_poses()[0]
    gd = direction(ref, dom).gradient
    s = direction(ref, sub).step
    assert abs(float(gd @ s)) > 1e-6
    assert math.isfinite(objective(ref, dom))


def test_control_basis_does_not_load_pybullet() -> None:
    import subprocess
    import sys

    code = (
        "import sys, sim, sim.controllers, sim.predicates, sim.activation; "
        "import sim.spec; sim.spec.catalogue(); assert 'pybullet' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_body_motion_keeps_every_foot_in_its_reach_region() -> None:
    # foot 0 starts 3 cm outside its region (a measured pose). A body step towards foot 0
    # reduces its violation but drives foot 2 (diagonally opposite) out of its region: the
    # step must be scaled back so that no foot leaves its region or goes further out.
    from sim.motion import apply_body

    cp = ControlParams()
    ref = Reference.neutral(P)
    hx, hy = P.hip_position(0)
    a = P.mount_angle(0)
    r_out = cp.reach.r_max + 0.03
    ref.feet[0][0], ref.feet[0][1] = hx + r_out * math.cos(a), hy + r_out * math.sin(a)
    ref.invalidate()

    def viol(leg: int) -> float:
        fb = ref.foot_body(leg)
        return cp.reach.violation(P, leg, (fb[0], fb[1]))

    before = [viol(leg) for leg in range(4)]
    step = np.zeros(11)
    step[0], step[1] = 0.2 * math.cos(a), 0.2 * math.sin(a)  # 20 cm towards foot 0
    limited = apply_body(ref, step, cp)
    after = [viol(leg) for leg in range(4)]
    assert limited
    assert all(v <= max(b, 0.0) + 1e-9 for v, b in zip(after, before, strict=True)), after


def test_a_swing_places_its_foot_inside_the_placement_region() -> None:
    # Φ1[0|012] after a shift onto 123 wants foot 0 out beyond 0.17 m from its hip (centring
    # 012 on the COM); with placement_reach r_max 0.17 the swing stops at that edge
    from sim.kinematics import Reach

    def place(cp: ControlParams) -> float:
        ref = Reference.neutral(P)
        run_activation(KinematicBackend(ref), [Controller(CONTACT, (1, 2, 3), Output("xy"))],
                       ref, cp)
        res = run_activation(KinematicBackend(ref), [PAPER[0]], ref, cp)
        assert res.lifted == (0,) and not res.timed_out
        fb = ref.ground_foot_body(0)
        hx, hy = P.hip_position(0)
        return math.hypot(fb[0] - hx, fb[1] - hy)

    free = place(CP)
    held = place(ControlParams(options=MotionOptions(placement_reach=Reach(r_max=0.17))))
    assert free > 0.17 + 0.01  # the default region lets it go further
    assert 0.17 - 0.01 < held <= 0.17 + 1e-9


def _viable_by_grid(ref: Reference, cp: ControlParams, margin: float) -> bool:
    """Brute force: some body position on a 5 mm grid (same yaw, the COM's offset as now)
    keeps every foot in reach and puts the COM ``margin`` inside a support triangle."""
    from sim.geometry import stability_margin
    from sim.motion import foot_violations

    cx, cy = ref.com_xy()
    ox, oy = cx - ref.x, cy - ref.y
    feet = [(f[0], f[1]) for f in ref.feet]
    tris = [[feet[i] for i in t] for t in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2))]
    for i in range(-40, 41):
        for j in range(-40, 41):
            bx, by = ref.x + 0.005 * i, ref.y + 0.005 * j
            if max(foot_violations(cp.reach, P, ref.feet, bx, by, ref.phi)) > 1e-9:
                continue
            if any(stability_margin((bx + ox, by + oy), t) >= margin for t in tris):
                return True
    return False


def test_viability_of_a_stance_against_a_grid_search() -> None:
    from sim.motion import viable

    neutral = Reference.neutral(P)
    assert viable(neutral, CP, 0.02) and _viable_by_grid(neutral, CP, 0.02)
    # the absorbing "split" of docs/results.md (walking): feet in the body frame (mm)
    square = Reference.neutral(P)
    for leg, (x, y) in enumerate([(181.5, 219.1), (188.7, -237.5), (-237.6, -213.9),
                                  (-229.6, 222.6)]):
        square.feet[leg][0], square.feet[leg][1] = x / 1000, y / 1000
    square.invalidate()
    assert not _viable_by_grid(square, CP, 0.02)
    assert not viable(square, CP, 0.02)
    rng = np.random.default_rng(3)
    for _ in range(30):  # sampled, so it may miss a spot, but what it finds is real
        ref = Reference.neutral(P)
        for leg in range(4):
            ref.feet[leg][0] += float(rng.uniform(-0.06, 0.06))
            ref.feet[leg][1] += float(rng.uniform(-0.06, 0.06))
        ref.invalidate()
        if viable(ref, CP, 0.02):
            assert _viable_by_grid(ref, CP, 0.02)


# ---- controller goals (Goals: stride footholds, shifts that stop at a margin) ---------------
STRIDE = Goals(stride=(0.04, 0.08), shift_margin=0.02)


def _foot_in_body(ref: Reference, leg: int) -> tuple[float, float]:
    """Foot ``leg`` in the body frame, the rotation written out (oracle for the controller)."""
    c, s = math.cos(ref.phi), math.sin(ref.phi)
    dx, dy = ref.feet[leg][0] - ref.x, ref.feet[leg][1] - ref.y
    return c * dx + s * dy, -s * dx + c * dy


@pytest.mark.parametrize("leg", range(4))
def test_a_stride_swing_puts_the_foot_its_stride_ahead_of_neutral(leg: int) -> None:
    """Φ2[l|l] with stride goals, after a shift onto the other three legs: the foot ends
    the front or rear offset ahead of its neutral place (body frame), the others stay."""
    others = tuple(i for i in range(4) if i != leg)
    ref = Reference.neutral(P)
    run_activation(KinematicBackend(ref), [Controller(CONTACT, others, Output("xy"))], ref, CP)
    before = [tuple(ref.feet[i][:2]) for i in others]
    (ctrl,) = controllers_of(Action(f"phi2[{leg}|{leg}]", bindings=(
        Binding(POSTURE, "Φ2", (str(leg),), (str(leg),)),)), STRIDE)
    assert ctrl.stride == (0.04 if leg in (0, 1) else 0.08)
    res = run_activation(KinematicBackend(ref), [ctrl], ref, CP)
    assert res.lifted == (leg,) and not res.timed_out
    nx, ny, _ = P.neutral_foot_body(leg)
    fx, fy = _foot_in_body(ref, leg)
    assert math.hypot(fx - nx - ctrl.stride, fy - ny) < CP.tol_foot
    assert [tuple(ref.feet[i][:2]) for i in others] == before
    # the paper's posture goal puts it back at neutral instead
    (plain,) = controllers_of(Action(f"phi2[{leg}|{leg}]", bindings=(
        Binding(POSTURE, "Φ2", (str(leg),), (str(leg),)),)))
    assert plain.stride is None


def test_a_turn_for_one_legs_stride_goal_descends_to_its_minimum() -> None:
    """Φ2[φ|l] under stride goals turns the body until foot l is nearest its foothold: the
    stride objective at the end is the minimum over a scan of turns (oracle: the objective
    evaluated on turned copies of the start pose)."""
    (ctrl,) = controllers_of(Action("phi2[phi|3]", bindings=(
        Binding(POSTURE, "Φ2", ("3",), ("phi",)),)), STRIDE)
    assert ctrl.stride == 0.08
    ref = Reference.neutral(P)
    start = ref.copy()
    run_activation(KinematicBackend(ref), [ctrl], ref, CP)
    scan = []
    for k in range(-300, 301):
        r = start.copy()
        d = np.zeros(N_COORDS)
        d[PHI_IDX] = 0.001 * k
        apply_step(r, d)
        scan.append(objective(r, ctrl))
    assert objective(ref, ctrl) <= min(scan) + 2e-5
    assert objective(ref, ctrl) < objective(start, ctrl)
    # converged (the foot within stride_hold of its foothold): the turn does not move
    (held,) = controllers_of(Action("phi2[phi|3]", bindings=(
        Binding(POSTURE, "Φ2", ("3",), ("phi",)),)), STRIDE, stride_hold=0.5)
    phi0 = start.phi
    run_activation(KinematicBackend(start), [held], start, CP)
    assert start.phi == phi0


def test_a_shift_with_a_margin_goal_stops_once_the_stance_has_that_margin() -> None:
    """Φ1[xy|012] from the neutral stance: with ``shift_margin`` the COM ends just past that
    margin inside 012; with the paper's objective it goes on to 012's centroid."""
    from sim.geometry import stability_margin

    tri = (0, 1, 2)

    def shift(goals: Goals) -> tuple[float, float]:
        ref = Reference.neutral(P)
        (ctrl,) = controllers_of(Action("phi1[xy|012]", bindings=(
            Binding(CONTACT, "Φ1", ("0", "1", "2"), ("x", "y")),)), goals)
        run_activation(KinematicBackend(ref), [ctrl], ref, CP)
        com = ref.com_xy()
        cx = sum(ref.feet[i][0] for i in tri) / 3
        cy = sum(ref.feet[i][1] for i in tri) / 3
        return (stability_margin(com, [(ref.feet[i][0], ref.feet[i][1]) for i in tri]),
                math.hypot(com[0] - cx, com[1] - cy))

    margin, _ = shift(STRIDE)
    assert 0.02 <= margin < 0.02 + 0.003
    margin_paper, to_centroid = shift(Goals())
    assert margin_paper > 0.05 and to_centroid < 0.01


def test_goals_are_validated() -> None:
    for bad in ({"stride": (0.04,)}, {"stride": (-0.01, 0.04)}, {"stride": (0.04, 0.2)},
                {"shift_margin": 0.0}, {"shift_margin": 0.1},
                {"shift_margin": 0.02, "shift_from": "feet"}, {"shift_from": "stance"}):
        with pytest.raises(ValueError, match=r"stride|shift_margin|shift_from"):
            Goals(**bad)
    assert Goals(stride=(0, 0.05)).stride == (0.0, 0.05)
    assert Goals(shift_margin=0.02, shift_from="stance").shift_from == "stance"


def _triangle_margin(p: tuple[float, float], tri: list[tuple[float, float]]) -> float:
    """min over the triangle's edge lines of the signed distance (positive inside), written
    out: inside a triangle it is the distance to its boundary (oracle for the margin)."""
    (ax, ay), (bx, by), (cx, cy) = tri
    orient = 1.0 if (bx - ax) * (cy - ay) - (by - ay) * (cx - ax) > 0 else -1.0
    out = math.inf
    for (x0, y0), (x1, y1) in (((ax, ay), (bx, by)), ((bx, by), (cx, cy)), ((cx, cy), (ax, ay))):
        cross = (x1 - x0) * (p[1] - y0) - (y1 - y0) * (p[0] - x0)
        out = min(out, orient * cross / math.hypot(x1 - x0, y1 - y0))
    return out


_feet = st.tuples(*[st.tuples(st.floats(-0.06, 0.06), st.floats(-0.06, 0.06))] * 4)


@given(_feet, st.sampled_from([(0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)]),
       st.floats(0.002, 0.06))
def test_a_stance_shift_goal_is_the_first_point_with_the_margin_on_the_feet_segment(
        jitter: tuple[tuple[float, float], ...], legs: tuple[int, int, int], m: float) -> None:
    """shift_target against a scan of 4001 points of the segment from the four feet's centre
    to the triangle's centroid: the first point whose margin (edge lines written out) is at
    least ``m``, the centre if it already is, the centroid if none is."""
    ref = Reference.neutral(P)
    feet = [(ref.feet[i][0] + dx, ref.feet[i][1] + dy) for i, (dx, dy) in enumerate(jitter)]
    tri = [feet[i] for i in legs]
    c4 = (sum(f[0] for f in feet) / 4, sum(f[1] for f in feet) / 4)
    gs = (sum(f[0] for f in tri) / 3, sum(f[1] for f in tri) / 3)
    n = 4000
    pts = [(c4[0] + k / n * (gs[0] - c4[0]), c4[1] + k / n * (gs[1] - c4[1]))
           for k in range(n + 1)]
    first = next((p for p in pts if _triangle_margin(p, tri) >= m), gs)
    tx, ty = shift_target(feet, legs, m)
    step = math.hypot(gs[0] - c4[0], gs[1] - c4[1]) / n
    assert math.hypot(tx - first[0], ty - first[1]) <= step + 1e-9
    if _triangle_margin(gs, tri) > m:
        assert _triangle_margin((tx, ty), tri) == pytest.approx(
            max(m, _triangle_margin(c4, tri)), abs=1e-7)


def _shift_end(goals: Goals, before: Controller | None) -> tuple[Reference, tuple[float, float]]:
    """Φ1[xy|012] on the ideal robot from the neutral stance, after ``before`` (another
    shift, which moves the body and not the feet); the reference and its COM at the end."""
    ref = Reference.neutral(P)
    if before is not None:
        run_activation(KinematicBackend(ref), [before], ref, CP)
    (ctrl,) = controllers_of(Action("phi1[xy|012]", bindings=(
        Binding(CONTACT, "Φ1", ("0", "1", "2"), ("x", "y")),)), goals)
    run_activation(KinematicBackend(ref), [ctrl], ref, CP)
    return ref, ref.com_xy()


def test_a_stance_shift_ends_where_the_feet_say_wherever_the_body_starts() -> None:
    """With ``shift_from="stance"`` a shift onto 012 ends at the same COM from two starts
    (the neutral pose, and after a shift onto 013 or 123), within the body tolerance of
    shift_target of the feet and with at least the margin inside 012; from the body's
    start (``"body"``) the same shifts end apart."""
    from sim.geometry import stability_margin

    stance = Goals(shift_margin=0.02, shift_from="stance")
    body = Goals(shift_margin=0.02)
    starts = [None, Controller(CONTACT, (0, 1, 3), Output("xy")),
              Controller(CONTACT, (1, 2, 3), Output("xy"))]
    ends = []
    for before in starts:
        ref, com = _shift_end(stance, before)
        feet = [(f[0], f[1]) for f in ref.feet]
        tx, ty = shift_target(feet, (0, 1, 2), 0.02 + SHIFT_DEPTH)
        assert math.hypot(com[0] - tx, com[1] - ty) < CP.tol_body + 1e-4
        assert stability_margin(com, [feet[i] for i in (0, 1, 2)]) >= 0.02
        ends.append(com)
    assert max(math.dist(a, b) for a in ends for b in ends) < 2 * CP.tol_body
    old = [_shift_end(body, before)[1] for before in starts]
    assert max(math.dist(a, b) for a in old for b in old) > 0.01


def test_the_cli_knows_the_shift_goals() -> None:
    from sim.cli import _SHIFT_FROM

    assert _SHIFT_FROM == SHIFT_FROM


def test_stride_gradient_is_the_objectives_derivative() -> None:
    """The stride direction's gradient against central differences of its objective (the
    foothold moves with the body and turns with it about the COM)."""
    ref = _start_poses()[2]
    (ctrl,) = controllers_of(Action("phi2[2|2]", bindings=(
        Binding(POSTURE, "Φ2", ("2",), ("2",)),)), STRIDE)
    _check_gradient(ref, ctrl)


def _check_gradient(ref: Reference, ctrl: Controller) -> None:
    """``direction``'s gradient against central differences of ``objective``."""
    g = direction(ref, ctrl).gradient
    h = 1e-6
    for k in range(N_COORDS):
        d = np.zeros(N_COORDS)
        d[k] = h
        a, b = ref.copy(), ref.copy()
        apply_step(a, d)
        apply_step(b, -d)
        num = (objective(a, ctrl) - objective(b, ctrl)) / (2 * h)
        # φ: the turn is about the COM, which the legs' masses move a little as it turns
        assert g[k] == pytest.approx(num, abs=1e-6, rel=0.02 if k == PHI_IDX else 0.0), k


# ---- the shift guard: a body shift makes a stance that can carry a swing, or does not move --
GUARD = ControlParams(options=MotionOptions(shift_guard=True))
STANCE_GOAL = Goals(shift_margin=0.02, shift_from="stance")
#: the walkers' dead end of docs/results.md (feet in the body frame, mm): no triangle can be
#: made stable within the legs' reach
SPLIT = [(181.5, 219.1), (188.7, -237.5), (-237.6, -213.9), (-229.6, 222.6)]


def _stance_shift(legs: tuple[int, int, int]) -> Controller:
    (ctrl,) = controllers_of(Action(f"phi1[xy|{''.join(map(str, legs))}]", bindings=(
        Binding(CONTACT, "Φ1", tuple(map(str, legs)), ("x", "y")),)), STANCE_GOAL)
    return ctrl


def _start(jitter: list[tuple[float, float]], body: tuple[float, float]) -> Reference:
    ref = Reference.neutral(P)
    for leg, (dx, dy) in enumerate(jitter):
        ref.feet[leg][0] += dx
        ref.feet[leg][1] += dy
    ref.x += body[0]
    ref.y += body[1]
    ref.invalidate()
    return ref


@given(jitter=st.lists(st.tuples(st.floats(-0.07, 0.07), st.floats(-0.07, 0.07)),
                       min_size=4, max_size=4),
       body=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
       legs=st.sampled_from([(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]))
def test_a_guarded_shift_makes_its_stance_or_does_not_move(
        jitter: list[tuple[float, float]], body: tuple[float, float],
        legs: tuple[int, int, int]) -> None:
    """Against the unguarded shift on the ideal robot: where it ends with the COM its
    goal's margin inside its stance (edge lines written out), the guarded shift is the
    same motion; where it stops short, the guarded one does not move and reports a limit."""
    free = _start(jitter, body)
    if not free.feasible():
        return
    run_activation(KinematicBackend(free), [_stance_shift(legs)], free, CP)
    made = _triangle_margin(free.com_xy(), [(free.feet[i][0], free.feet[i][1])
                                             for i in legs]) >= 0.02 - 1e-9
    guarded = _start(jitter, body)
    pose0 = (guarded.x, guarded.y, guarded.phi)
    res = run_activation(KinematicBackend(guarded), [_stance_shift(legs)], guarded, GUARD)
    if made:
        assert (guarded.x, guarded.y, guarded.phi) == (free.x, free.y, free.phi)
    else:
        assert (guarded.x, guarded.y, guarded.phi) == pose0
        assert res.at_limit and not res.timed_out


def test_the_dead_end_refuses_a_shift_that_would_stop_short() -> None:
    """In the walkers' dead end (feet spread wide) some unguarded shift moves the body
    part of the way and stops short of its goal's margin; guarded, it does not move."""
    split = [(x / 1000, y / 1000) for x, y in SPLIT]
    neutral = Reference.neutral(P)
    jitter = [(x - neutral.feet[i][0], y - neutral.feet[i][1]) for i, (x, y) in enumerate(split)]
    stopped_short = 0
    for legs in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)):
        free, guarded = _start(jitter, (0.0, 0.0)), _start(jitter, (0.0, 0.0))
        run_activation(KinematicBackend(free), [_stance_shift(legs)], free, CP)
        run_activation(KinematicBackend(guarded), [_stance_shift(legs)], guarded, GUARD)
        moved = math.hypot(free.x, free.y) > 0.001
        short = _triangle_margin(free.com_xy(), [split[i] for i in legs]) < 0.02
        if moved and short:
            stopped_short += 1
            assert (guarded.x, guarded.y, guarded.phi) == (0.0, 0.0, 0.0)
    assert stopped_short >= 1


def test_a_guarded_shift_that_can_make_its_stance_is_the_unguarded_one() -> None:
    """From the neutral stance every triangle's goal is in reach: the guard changes nothing."""
    for legs in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)):
        poses = []
        for cp in (CP, GUARD):
            ref = Reference.neutral(P)
            run_activation(KinematicBackend(ref), [_stance_shift(legs)], ref, cp)
            poses.append((ref.x, ref.y, ref.phi))
        assert poses[0] == poses[1]
        assert math.dist(poses[0][:2], (Reference.neutral(P).x, Reference.neutral(P).y)) > 0.01


# ---- footholds that follow: a leg is placed from the foot before it in the crawl -----------
FOLLOW = Goals(follow=0.06, shift_margin=0.02, shift_from="stance")


def _place(leg: int, goals: Goals) -> Controller:
    (ctrl,) = controllers_of(Action(f"phi2[{leg}|{leg}]", bindings=(
        Binding(POSTURE, "Φ2", (str(leg),), (str(leg),)),)), goals)
    return ctrl


def test_follow_gradient_is_the_objectives_derivative() -> None:
    """The follow direction's gradient against central differences of its objective (the
    foothold is fixed by the lead foot, its offset turns with the body)."""
    for ref in _start_poses():
        for leg in range(4):
            _check_gradient(ref, _place(leg, FOLLOW))


@pytest.mark.parametrize("leg", range(4))
def test_a_follow_swing_lands_exactly_at_its_offset_from_the_lead_foot(leg: int) -> None:
    """Φ2[l|l] with follow goals, after a shift onto the other three legs: the foot lands
    on its foothold - the neutral stance's offset from the foot it follows (crawl order
    3, 0, 2, 1), leg 3 the stride further forward - to the micrometre (the exact last step),
    and no other foot moves."""
    lead = {0: 3, 2: 0, 1: 2, 3: 1}[leg]
    others = tuple(i for i in range(4) if i != leg)
    ref = Reference.neutral(P)
    # the lead foot stands 30 mm ahead of its neutral place, so every foothold is a move
    ref.feet[lead][0] += 0.03
    ref.invalidate()
    shift = Controller(CONTACT, others, Output("xy"), shift_margin=0.02, shift_from="stance",
                       exact=True)
    run_activation(KinematicBackend(ref), [shift], ref, CP)
    before = [tuple(ref.feet[i][:2]) for i in others]
    ctrl = _place(leg, FOLLOW)
    assert ctrl.follow is not None and ctrl.follow.lead == lead and ctrl.exact
    res = run_activation(KinematicBackend(ref), [ctrl], ref, CP)
    assert res.lifted == (leg,) and not res.timed_out and not res.at_limit
    nx, ny, _ = P.neutral_foot_body(leg)
    lx, ly, _ = P.neutral_foot_body(lead)
    want = (ref.feet[lead][0] + nx - lx + (0.06 if leg == 3 else 0.0), ref.feet[lead][1] + ny - ly)
    assert math.hypot(ref.feet[leg][0] - want[0], ref.feet[leg][1] - want[1]) < 1e-6
    assert [tuple(ref.feet[i][:2]) for i in others] == before


@pytest.mark.parametrize("legs", [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)])
def test_an_exact_shift_ends_with_the_com_on_its_goal(legs: tuple[int, ...]) -> None:
    """A body shift onto a triangle with a goal the feet fix, exact: the COM ends on
    shift_target (the point the feet fix, found by bisection) to 1e-6 m from perturbed
    starts; without ``exact`` it stops within the body tolerance (2 mm) but not on it."""
    checked = 0
    for pose in _start_poses():
        ref0 = pose.copy()
        ref0.phi = 0.0
        ref0.invalidate()
        goal = shift_target([(f[0], f[1]) for f in ref0.feet], legs, 0.02 + SHIFT_DEPTH)
        ends = []
        for exact in (True, False):
            ref = ref0.copy()
            c = Controller(CONTACT, legs, Output("xy"), shift_margin=0.02, shift_from="stance",
                           exact=exact)
            res = run_activation(KinematicBackend(ref), [c], ref, CP)
            if res.at_limit:
                break
            cx, cy = ref.com_xy()
            ends.append(math.hypot(cx - goal[0], cy - goal[1]))
        if len(ends) == 2:
            assert ends[0] < 1e-6
            assert 1e-5 < ends[1] < CP.tol_body
            checked += 1
    assert checked >= 2


def test_follow_and_stride_are_two_kinds_of_foothold() -> None:
    with pytest.raises(ValueError, match="two kinds of foothold"):
        Goals(stride=(0.02, 0.04), follow=0.06)
    for bad in (0.0, -0.01, 0.2, True):
        with pytest.raises(ValueError, match="follow must be"):
            Goals(follow=bad)
    # the four offsets add up to one stride forward: the crawl's cycle
    total = [0.0, 0.0]
    for leg in range(4):
        f = FOLLOW.follow_of(leg, P)
        assert f is not None
        total[0] += f.dx
        total[1] += f.dy
    assert total == pytest.approx([0.06, 0.0], abs=1e-12)
    assert Goals(stride=(0.02, 0.04)).follow_of(0) is None
