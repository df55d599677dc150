"""The control basis: Φ1 (contact) and Φ2 (posture), their bindings, objectives and steps.

Resources (shared convention with the spec layer): legs ``"0" "1" "2" "3"``, body
translation ``"x" "y"`` and body rotation ``"phi"``. A binding's outputs are ``("i",)`` for
a leg, ``("x", "y")`` for the body translation, ``("phi",)`` for the body rotation.

Controller coordinates. All steps and gradients live in one 11-vector::

    u = (b_x, b_y, φ, f0_x, f0_y, f1_x, f1_y, f2_x, f2_y, f3_x, f3_y)

(body position, body yaw, planar foot positions, world frame). A body rotation by δφ
turns the body about the vertical axis through the centre of mass, feet fixed.

Objectives (see docs/sim.md for the derivations):

* Φ1 on stance S (n = |S| feet): ``J1 = ½ |c − g_S|²``, c the COM ground projection,
  g_S = (1/n) Σ_{i∈S} f_i the centroid of S's feet.
* Φ2 on legs L: ``J2 = Σ_{l∈L} ½ (q_l − q*)ᵀ W (q_l − q*)``, q_l the joint angles of leg l
  with its foot on the ground where it is (a lifted foot is projected down), q* the neutral
  posture.

Each controller descends its objective along a Gauss–Newton direction restricted to its
output coordinates; a subordinate's step is projected into the nullspace of the dominant's
gradient (restricted to the coordinates that can currently move).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from sim.geometry import convex_hull, hull_margin, stability_margin
from sim.kinematics import Reference
from sim.robot import N_LEGS, RobotParams, leg_ik_gradient
from supervisor.ir import Action, Binding

CONTACT = "contact"
POSTURE = "posture"
#: posture with a loose goal: a predicate-only controller (no action of its own) whose
#: convergence says that a foot stands within reach of its posture goal
REACH = "reach"
#: contact at a fixed point: a predicate-only controller (no action of its own) whose
#: convergence says that a body shift onto its stance would not move the body, at the
#: shift's goal or at a foot's reach limit (evaluated by running the shift on the model)
LIMIT = "limit"
SYMBOL: dict[str, str] = {CONTACT: "Φ1", POSTURE: "Φ2"}
ASCII_SYMBOL: dict[str, str] = {"Φ1": "phi1", "Φ2": "phi2"}
LEGS: tuple[str, ...] = ("0", "1", "2", "3")
BODY_XY: tuple[str, str] = ("x", "y")
BODY_PHI: tuple[str] = ("phi",)

#: The paper's stances in predicate order p1..p5.
STANCES: tuple[tuple[int, ...], ...] = ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2), (0, 1, 2, 3))
N_COORDS = 3 + 2 * N_LEGS
XY_IDX: tuple[int, int] = (0, 1)
PHI_IDX = 2


def leg_idx(leg: int) -> tuple[int, int]:
    """Coordinate indices of a foot's planar position."""
    return (3 + 2 * leg, 4 + 2 * leg)


#: ``leg_idx`` of every leg, for the control loop
LEG_IDX: tuple[tuple[int, int], ...] = tuple(leg_idx(leg) for leg in range(4))


# ---- bindings ------------------------------------------------------------------------
@dataclass(frozen=True)
class Output:
    """What a controller moves: a leg (``leg`` set), the body translation or the body yaw."""

    kind: str  # "leg" | "xy" | "phi"
    leg: int = -1

    @classmethod
    def parse(cls, outputs: Sequence[str]) -> Output:
        outs = tuple(outputs)
        if outs == BODY_XY:
            return cls("xy")
        if outs == BODY_PHI:
            return cls("phi")
        if len(outs) == 1 and outs[0] in LEGS:
            return cls("leg", int(outs[0]))
        raise ValueError(
            f"unsupported output resources {outs!r}: expected one leg ('0'..'3'), "
            "('x', 'y') or ('phi',)"
        )

    @property
    def coords(self) -> tuple[int, ...]:
        if self.kind == "xy":
            return XY_IDX
        if self.kind == "phi":
            return (PHI_IDX,)
        return leg_idx(self.leg)

    @property
    def resources(self) -> tuple[str, ...]:
        if self.kind == "xy":
            return BODY_XY
        if self.kind == "phi":
            return BODY_PHI
        return (str(self.leg),)

    @property
    def label(self) -> str:
        return {"xy": "xy", "phi": "φ"}.get(self.kind, str(self.leg))

    @property
    def ascii_label(self) -> str:
        return {"xy": "xy", "phi": "phi"}.get(self.kind, str(self.leg))


@dataclass(frozen=True)
class Goals:
    """Where two of the basis's controllers converge (None: the paper's objectives).

    ``stride`` = (front, rear), m: a single leg's posture controller ``Φ2[l|l]`` places its
    foot at the leg's neutral place moved forward by that much in the body frame (legs 0
    and 1 are the front legs), and its predicate means the foot stands there (within
    ``Thresholds.stride_tol``); ``Φ2[φ|l]`` turns the body towards the same goal.
    ``shift_margin``, m: a body shift onto a three-leg stance ``Φ1[xy|S]`` converges with
    the COM inside S by this margin, instead of at S's centroid. Where, ``shift_from`` says:
    ``"body"``, the first such point on the body's way to S's centroid (so it depends on
    where the body starts); ``"stance"``, the first such point on the segment from the
    centre of all four feet to S's centroid (:func:`shift_target`: the feet alone fix it).
    Together they make a crawl a policy of the predicate state alone (docs/results.md, "A
    crawl of the predicate state", "Shifts to a point the feet fix").

    ``follow`` = L, m (instead of ``stride``): a single leg's posture controller places its
    foot relative to the foot before it in the crawl's order 3, 0, 2, 1 (:data:`FOLLOWS`),
    at the offset the two have in the neutral stance (body frame), leg 3 L further forward.
    Its goal is then fixed by another foot, not by the body, so a body shift leaves it
    where it is, and its predicate says that the two feet stand at that offset. The four
    offsets add up to L forward, so at most three hold at a time; from the neutral stance,
    where all but leg 3's hold, every placement that moves a foot makes its own offset and
    breaks its follower's, and the feet stay in one of four stances, each foot of the crawl
    L ahead of the neutral one in turn (docs/results.md, "Footholds that follow").
    """

    stride: tuple[float, float] | None = None
    shift_margin: float | None = None
    shift_from: str = "body"
    follow: float | None = None

    def __post_init__(self) -> None:
        if self.stride is not None:
            if len(self.stride) != 2 or not all(
                    isinstance(d, (int, float)) and 0.0 <= d <= 0.12 for d in self.stride):
                raise ValueError(
                    f"stride must be two forward offsets (front, rear) in [0, 0.12] m, "
                    f"not {self.stride!r}")
            object.__setattr__(self, "stride", (float(self.stride[0]), float(self.stride[1])))
        if self.follow is not None:
            if (isinstance(self.follow, bool) or not isinstance(self.follow, (int, float))
                    or not 0.0 < self.follow <= 0.12):
                raise ValueError(f"follow must be a stride per crawl cycle in (0, 0.12] m, "
                                 f"not {self.follow!r}")
            if self.stride is not None:
                raise ValueError("follow and stride are two kinds of foothold: give one "
                                 f"(stride {self.stride!r}, follow {self.follow!r})")
            object.__setattr__(self, "follow", float(self.follow))
        if self.shift_margin is not None and not 0.0 < self.shift_margin <= 0.06:
            raise ValueError(
                f"shift_margin must be in (0, 0.06] m, not {self.shift_margin!r}")
        if self.shift_from not in SHIFT_FROM:
            raise ValueError(f"shift_from must be one of {', '.join(map(repr, SHIFT_FROM))}, "
                             f"not {self.shift_from!r}")
        if self.shift_from != "body" and self.shift_margin is None:
            raise ValueError(f"shift_from {self.shift_from!r} needs a shift_margin (without "
                             "one a shift goes to the triangle's centroid, which the feet "
                             "fix already)")

    def stride_of(self, leg: int) -> float | None:
        """Leg ``leg``'s forward offset, or None without strides."""
        if self.stride is None:
            return None
        return self.stride[0] if leg in FRONT_LEGS else self.stride[1]

    def follow_of(self, leg: int, params: RobotParams | None = None) -> Follow | None:
        """Leg ``leg``'s foothold relative to the foot it follows, or None without
        ``follow``."""
        if self.follow is None:
            return None
        p = params or RobotParams()
        lead = FOLLOWS[leg]
        nx, ny, _ = p.neutral_foot_body(leg)
        lx, ly, _ = p.neutral_foot_body(lead)
        return Follow(lead, nx - lx + (self.follow if leg == FOLLOWS_LAST else 0.0), ny - ly)


@dataclass(frozen=True)
class Follow:
    """A foothold fixed by another foot: ``(dx, dy)`` (m, body frame) from foot ``lead``."""

    lead: int
    dx: float
    dy: float


#: where a shift's goal is taken (:class:`Goals`)
SHIFT_FROM: tuple[str, ...] = ("body", "stance")
#: m a ``shift_from="stance"`` goal lies deeper than its margin: the body converges within
#: the control's body tolerance (2 mm) of it, and the contact predicate becomes true only
#: at the margin plus the frame drift (1 mm)
SHIFT_DEPTH = 0.004
#: the paper's objectives
PAPER_GOALS = Goals()
#: legs 0 and 1 point forward (+x in the body frame)
FRONT_LEGS: tuple[int, ...] = (0, 1)
#: with ``Goals.follow``, the foot each leg is placed from: the crawl's order 3, 0, 2, 1
#: (rear left, front left, rear right, front right), each leg after the one before it
FOLLOWS: dict[int, int] = {0: 3, 2: 0, 1: 2, 3: 1}
#: the leg whose foothold carries the stride: the first the neutral stance lets move
FOLLOWS_LAST = 3


@dataclass(frozen=True)
class Controller:
    """A bound controller: ``controller`` ∈ {contact, posture} on input legs, one output.

    ``stride`` or ``follow`` (a single leg's posture controller) and ``shift_margin`` (a
    body shift onto three legs) are set from :class:`Goals` by :func:`controllers_of`;
    ``exact``: the tick at which it converges takes its whole remaining step, so it ends
    on its goal, not within its tolerance short of it by an amount that depends on where
    it started (with ``Goals.follow``, whose goals the feet fix); ``stride_hold``: a
    turn towards a stride goal does nothing while the foot is this close to it (the
    predicate's hold threshold: a converged controller stays converged)."""

    controller: str
    legs: tuple[int, ...]
    output: Output
    stride: float | None = None
    shift_margin: float | None = None
    stride_hold: float = 0.0
    shift_from: str = "body"
    follow: Follow | None = None
    exact: bool = False

    @classmethod
    def from_binding(cls, b: Binding) -> Controller:
        if b.controller not in SYMBOL:
            raise ValueError(
                f"unknown controller {b.controller!r} (expected 'contact' or 'posture')"
            )
        if b.symbol != SYMBOL[b.controller]:
            raise ValueError(
                f"controller {b.controller!r} must have symbol {SYMBOL[b.controller]!r}"
            )
        legs = _parse_legs(b.inputs)
        if b.controller == CONTACT and len(legs) < 3:
            raise ValueError(f"a contact stance needs 3 or 4 legs, got {b.inputs!r}")
        return cls(b.controller, legs, Output.parse(b.outputs))

    def binding(self) -> Binding:
        return Binding(
            self.controller,
            SYMBOL[self.controller],
            tuple(str(i) for i in self.legs),
            self.output.resources,
        )

    @property
    def symbol(self) -> str:
        return SYMBOL[self.controller]

    @property
    def name(self) -> str:
        return f"{self.symbol}[{self.output.label}|{''.join(map(str, self.legs))}]"

    @property
    def ascii_name(self) -> str:
        return (
            f"{ASCII_SYMBOL[self.symbol]}[{self.output.ascii_label}|{''.join(map(str, self.legs))}]"
        )


def _parse_legs(inputs: Iterable[str]) -> tuple[int, ...]:
    legs: list[int] = []
    for r in inputs:
        if r not in LEGS:
            raise ValueError(f"input resource {r!r} is not a leg ('0'..'3')")
        legs.append(int(r))
    if len(set(legs)) != len(legs) or not legs:
        raise ValueError(f"input legs {tuple(inputs)!r} must be distinct and non-empty")
    return tuple(sorted(legs))


def with_goals(c: Controller, goals: Goals, stride_hold: float = 0.0) -> Controller:
    """``c`` with the goal :class:`Goals` gives its kind of binding (unchanged for others)."""
    if c.controller == POSTURE and len(c.legs) == 1 and goals.stride is not None:
        # its predicate is the foot at its foothold
        return dataclasses.replace(c, stride=goals.stride_of(c.legs[0]), stride_hold=stride_hold)
    if c.controller == POSTURE and len(c.legs) == 1 and goals.follow is not None:
        return dataclasses.replace(c, follow=goals.follow_of(c.legs[0]), stride_hold=stride_hold,
                                   exact=True)
    if c.controller == CONTACT and len(c.legs) == 3 and c.output.kind == "xy":
        return dataclasses.replace(
            c, shift_margin=goals.shift_margin, shift_from=goals.shift_from,
            exact=goals.follow is not None and goals.shift_from == "stance")
    return c


def controllers_of(action: Action, goals: Goals = PAPER_GOALS,
                   stride_hold: float = 0.0) -> tuple[Controller, ...]:
    """The action's controllers, dominant first; raises ValueError when it has none.
    ``goals`` and ``stride_hold``: see :class:`Goals` and :class:`Controller`."""
    if not action.bindings:
        raise ValueError(f"action {action.name!r} has no controller bindings")
    ctrls = tuple(with_goals(Controller.from_binding(b), goals, stride_hold)
                  for b in action.bindings)
    seen: set[int] = set()
    for c in ctrls:
        if seen & set(c.output.coords):
            raise ValueError(f"action {action.name!r}: controllers share an output resource")
        seen |= set(c.output.coords)
    return ctrls


# ---- objectives ----------------------------------------------------------------------
POSTURE_WEIGHTS: tuple[float, float, float] = (1.0, 1.0, 1.0)


def posture_cost(params: RobotParams, q: Sequence[float]) -> float:
    """½ (q − q*)ᵀ W (q − q*) for one leg."""
    qn = params.neutral_joints()
    w = POSTURE_WEIGHTS
    if len(q) != 3:
        raise ValueError(f"a leg has 3 joints, not {len(q)}")
    # the sum written out (same terms, same order): the innermost loop of the predicates
    return 0.5 * (w[0] * (q[0] - qn[0]) ** 2 + w[1] * (q[1] - qn[1]) ** 2
                  + w[2] * (q[2] - qn[2]) ** 2)


def contact_objective_xy(
    com_xy: tuple[float, float], feet_xy: Sequence[tuple[float, float]]
) -> float:
    n = len(feet_xy)
    gx = sum(f[0] for f in feet_xy) / n
    gy = sum(f[1] for f in feet_xy) / n
    return 0.5 * ((com_xy[0] - gx) ** 2 + (com_xy[1] - gy) ** 2)


def stride_target(ref: Reference, leg: int, stride: float) -> tuple[float, float]:
    """World position of leg ``leg``'s stride foothold (its neutral place, ``stride`` m
    forward in the body frame)."""
    bx, by, _ = ref.params.neutral_foot_body(leg)
    return ref.body_to_world((bx + stride, by))


def follow_target(ref: Reference, fol: Follow) -> tuple[float, float]:
    """World position of a foothold fixed by foot ``fol.lead`` (its offset turns with the
    body)."""
    c, s = math.cos(ref.phi), math.sin(ref.phi)
    lx, ly = ref.feet[fol.lead][0], ref.feet[fol.lead][1]
    return lx + c * fol.dx - s * fol.dy, ly + s * fol.dx + c * fol.dy


def objective(ref: Reference, ctrl: Controller) -> float:
    """The controller's objective evaluated on the model (reference) configuration."""
    if ctrl.stride is not None or ctrl.follow is not None:
        tx, ty = (follow_target(ref, ctrl.follow) if ctrl.follow is not None
                  else stride_target(ref, ctrl.legs[0], ctrl.stride or 0.0))
        f = ref.feet[ctrl.legs[0]]
        return 0.5 * ((f[0] - tx) ** 2 + (f[1] - ty) ** 2)
    if ctrl.controller == CONTACT:
        return contact_objective_xy(
            ref.com_xy(), [(ref.feet[i][0], ref.feet[i][1]) for i in ctrl.legs]
        )
    return sum(posture_cost(ref.params, ref.ground_joints(leg)) for leg in ctrl.legs)


@dataclass(frozen=True)
class Direction:
    """A controller's gradient over all coordinates and its Gauss–Newton step on its outputs."""

    gradient: np.ndarray
    step: np.ndarray  # zero outside the controller's output coordinates


def _rot(phi: float) -> tuple[float, float, float, float]:
    c, s = math.cos(phi), math.sin(phi)
    return c, s, -s, c  # row-major 2x2 [[c, -s], [s, c]]


def contact_direction(ref: Reference, ctrl: Controller) -> Direction:
    """∇J1 under the rigid-COM model (COM moves with the body, not with single feet) and the
    Gauss–Newton step: xy → g − c, leg i → n (c − g), φ → 0 (rotation is about the COM)."""
    cx, cy = ref.com_xy()
    n = len(ctrl.legs)
    gx = sum(ref.feet[i][0] for i in ctrl.legs) / n
    gy = sum(ref.feet[i][1] for i in ctrl.legs) / n
    ex, ey = cx - gx, cy - gy
    g = np.zeros(N_COORDS)
    g[0], g[1] = ex, ey
    for i in ctrl.legs:
        a, b = LEG_IDX[i]
        g[a], g[b] = -ex / n, -ey / n
    step = np.zeros(N_COORDS)
    out = ctrl.output
    if out.kind == "xy":
        step[0], step[1] = -ex, -ey
    elif out.kind == "leg" and out.leg in ctrl.legs:
        a, b = LEG_IDX[out.leg]
        step[a], step[b] = n * ex, n * ey
    return Direction(g, step)


def posture_direction(ref: Reference, ctrl: Controller) -> Direction:
    """∇J2 through the leg Jacobians (feet at their ground projections) and the
    Gauss–Newton step on the output: leg l → planar foot step, φ → scalar step, xy → 2-step."""
    p = ref.params
    qn = p.neutral_joints()
    w = POSTURE_WEIGHTS
    c, s = math.cos(ref.phi), math.sin(ref.phi)
    px, py = ref.com_xy()
    g = np.zeros(N_COORDS)
    out = ctrl.output
    phi_num = phi_den = 0.0
    hxx = hxy = hyy = bx_acc = by_acc = 0.0
    step = np.zeros(N_COORDS)
    for leg in ctrl.legs:
        q = ref.ground_joints(leg)
        e = (q[0] - qn[0], q[1] - qn[1], q[2] - qn[2])
        a = leg_ik_gradient(p, leg, q)  # rows: dq_k / d(foot_body_x, foot_body_y)
        # dJ/d(foot_body_xy) = Aᵀ W e
        bbx = w[0] * a[0][0] * e[0] + w[1] * a[1][0] * e[1] + w[2] * a[2][0] * e[2]
        bby = w[0] * a[0][1] * e[0] + w[1] * a[1][1] * e[1] + w[2] * a[2][1] * e[2]
        gwx, gwy = c * bbx - s * bby, s * bbx + c * bby  # to the world frame
        ia, ib = LEG_IDX[leg]
        g[ia] += gwx
        g[ib] += gwy
        g[0] -= gwx
        g[1] -= gwy
        # rotation about the COM by δ: d(foot_body)/dδ = -R(-φ) Ez (f - pivot)
        vx, vy = ref.feet[leg][0] - px, ref.feet[leg][1] - py
        ex_, ey_ = -vy, vx
        dpx, dpy = -(c * ex_ + s * ey_), -(-s * ex_ + c * ey_)
        g[PHI_IDX] += bbx * dpx + bby * dpy
        if out.kind == "phi":
            ap0 = a[0][0] * dpx + a[0][1] * dpy
            ap1 = a[1][0] * dpx + a[1][1] * dpy
            ap2 = a[2][0] * dpx + a[2][1] * dpy
            phi_num += w[0] * ap0 * e[0] + w[1] * ap1 * e[1] + w[2] * ap2 * e[2]
            phi_den += w[0] * ap0 * ap0 + w[1] * ap1 * ap1 + w[2] * ap2 * ap2
        elif out.kind == "xy":
            # d(foot_body)/d(body_xy) = -R(-φ): columns (-c, s), (-s, -c)
            bm = [(-(a[k][0] * c + a[k][1] * -s), -(a[k][0] * s + a[k][1] * c)) for k in range(3)]
            hxx += sum(w[k] * bm[k][0] * bm[k][0] for k in range(3))
            hxy += sum(w[k] * bm[k][0] * bm[k][1] for k in range(3))
            hyy += sum(w[k] * bm[k][1] * bm[k][1] for k in range(3))
            bx_acc += sum(w[k] * bm[k][0] * e[k] for k in range(3))
            by_acc += sum(w[k] * bm[k][1] * e[k] for k in range(3))
        elif out.kind == "leg" and out.leg == leg:
            h11 = sum(w[k] * a[k][0] * a[k][0] for k in range(3))
            h12 = sum(w[k] * a[k][0] * a[k][1] for k in range(3))
            h22 = sum(w[k] * a[k][1] * a[k][1] for k in range(3))
            det = h11 * h22 - h12 * h12
            if det > 1e-18:
                dbx = -(h22 * bbx - h12 * bby) / det
                dby = -(-h12 * bbx + h11 * bby) / det
                step[ia], step[ib] = c * dbx - s * dby, s * dbx + c * dby
    if out.kind == "phi" and phi_den > 1e-12:
        step[PHI_IDX] = -phi_num / phi_den
    elif out.kind == "xy":
        det = hxx * hyy - hxy * hxy
        if det > 1e-18:
            step[0] = -(hyy * bx_acc - hxy * by_acc) / det
            step[1] = -(-hxy * bx_acc + hxx * by_acc) / det
    return Direction(g, step)


def stride_direction(ref: Reference, ctrl: Controller, stride: float) -> Direction:
    """Gradient of ``½ |f_l − t_l|²`` (t_l the stride foothold, fixed in the body frame: it
    moves with the body and turns with it about the COM) and the Gauss–Newton step on the
    output: the foot onto the foothold, or the body's turn that brings the foothold
    nearest the foot."""
    leg = ctrl.legs[0]
    tx, ty = stride_target(ref, leg, stride)
    f = ref.feet[leg]
    cx, cy = ref.com_xy()
    # d(f − t)/dφ = −dt/dφ, dt/dφ = ẑ × (t − c)
    return _foothold_direction(ctrl, (f[0] - tx, f[1] - ty), (ty - cy, -(tx - cx)), XY_IDX)


def _foothold_direction(ctrl: Controller, e: tuple[float, float], j: tuple[float, float],
                        carrier: tuple[int, int]) -> Direction:
    """Gradient and Gauss–Newton step of ``½ |f_l − t_l|²`` for a foothold t_l that the
    coordinates ``carrier`` carry (the body's x, y or the lead foot's): ``e`` = f_l − t_l,
    ``j`` = d(f_l − t_l)/dφ. The step moves the foot onto the foothold, or turns the body so
    that the foothold comes nearest the foot (nothing while the foot is within
    ``stride_hold``)."""
    ex, ey = e
    jx, jy = j
    g = np.zeros(N_COORDS)
    step = np.zeros(N_COORDS)
    a, b = LEG_IDX[ctrl.legs[0]]
    g[a], g[b] = ex, ey
    g[carrier[0]], g[carrier[1]] = -ex, -ey
    g[PHI_IDX] = ex * jx + ey * jy
    if ctrl.output.kind == "leg":
        step[a], step[b] = -ex, -ey
    elif ctrl.output.kind == "phi" and math.hypot(ex, ey) > ctrl.stride_hold:
        jj = jx * jx + jy * jy
        if jj > 1e-12:
            step[PHI_IDX] = -g[PHI_IDX] / jj
    return Direction(g, step)


def shift_target(feet: Sequence[tuple[float, float]], legs: Sequence[int],
                 margin: float) -> tuple[float, float]:
    """The COM goal of a body shift onto the triangle ``legs`` with ``Goals.shift_from =
    "stance"``: the first point of the segment from the centre of all four ``feet`` (x, y)
    to the triangle's centroid that lies ``margin`` inside the triangle (the centre itself
    if it does, the centroid if no point does). The feet alone fix it, not the body."""
    return _shift_target(tuple((float(f[0]), float(f[1])) for f in feet),
                         tuple(int(i) for i in legs), float(margin))


@functools.lru_cache(maxsize=256)
def _shift_target(feet: tuple[tuple[float, float], ...], legs: tuple[int, ...],
                  margin: float) -> tuple[float, float]:
    """:func:`shift_target`, memoised: a shift asks for it at every tick, and its feet stand
    still while it runs."""
    tri = [feet[i] for i in legs]
    hull = convex_hull(tri)
    n = len(feet)
    c4 = (sum(f[0] for f in feet) / n, sum(f[1] for f in feet) / n)
    gs = (sum(f[0] for f in tri) / len(tri), sum(f[1] for f in tri) / len(tri))
    if hull_margin(c4, hull) >= margin:
        return c4
    if hull_margin(gs, hull) <= margin:
        return gs
    # the margin is concave along the segment, so {λ: margin >= m} is an interval ending at
    # 1; bisect for its start
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if hull_margin((c4[0] + mid * (gs[0] - c4[0]), c4[1] + mid * (gs[1] - c4[1])),
                       hull) >= margin:
            hi = mid
        else:
            lo = mid
    return (c4[0] + hi * (gs[0] - c4[0]), c4[1] + hi * (gs[1] - c4[1]))


def follow_direction(ref: Reference, ctrl: Controller, fol: Follow) -> Direction:
    """Gradient of ``½ |f_l − t_l|²`` with t_l fixed by foot ``fol.lead`` (its offset turns
    with the body) and the Gauss–Newton step on the output: the foot onto the foothold, or
    the body's turn that brings the foothold nearest the foot."""
    tx, ty = follow_target(ref, fol)
    f = ref.feet[ctrl.legs[0]]
    lx, ly = ref.feet[fol.lead][0], ref.feet[fol.lead][1]
    # d(f − t)/dφ = −ẑ × (t − f_lead)
    return _foothold_direction(ctrl, (f[0] - tx, f[1] - ty), (ty - ly, -(tx - lx)),
                               LEG_IDX[fol.lead])


def direction(ref: Reference, ctrl: Controller) -> Direction:
    if ctrl.follow is not None:
        return follow_direction(ref, ctrl, ctrl.follow)
    if ctrl.stride is not None:
        return stride_direction(ref, ctrl, ctrl.stride)
    if ctrl.controller == CONTACT:
        d = contact_direction(ref, ctrl)
        if ctrl.shift_margin is not None and ctrl.shift_from == "stance":
            tx, ty = shift_target([(f[0], f[1]) for f in ref.feet], ctrl.legs,
                                  ctrl.shift_margin + SHIFT_DEPTH)
            cx, cy = ref.com_xy()
            step = np.zeros(N_COORDS)
            step[0], step[1] = tx - cx, ty - cy  # with_goals sets a margin on xy shifts only
            return Direction(d.gradient, step)
        if ctrl.shift_margin is not None and stability_margin(
                ref.com_xy(), [(ref.feet[i][0], ref.feet[i][1]) for i in ctrl.legs]
        ) >= ctrl.shift_margin:
            return Direction(d.gradient, np.zeros(N_COORDS))  # converged: stable with margin
        return d
    return posture_direction(ref, ctrl)


def nullspace_project(step: np.ndarray, gradient: np.ndarray, movable: np.ndarray) -> np.ndarray:
    """Project ``step`` onto the nullspace of ``gradient`` within the movable coordinates:
    ``(I − ĝ ĝᵀ) step`` with ĝ the normalised gradient restricted to ``movable``."""
    gm: np.ndarray = gradient * movable
    sm: np.ndarray = step * movable
    nn = float(gm @ gm)
    if nn < 1e-18:
        return sm
    out: np.ndarray = sm - gm * (float(gm @ sm) / nn)
    return out
