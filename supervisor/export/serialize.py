"""JSON forms of the IR and of compiled supervisors (schema in docs/json-schema.md).

Expressions are stored as text in the spec language and parsed back with the
spec parser, so a supervisor file can be loaded and verified without recompiling.
Output is deterministic: the same supervisor always gives the same bytes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from supervisor.automaton import Removal, Supervisor
from supervisor.errors import DedsError, ExprError, SpecError, SpecFileError, SpecSyntaxError
from supervisor.ir import Action, Binding, Constraint, Predicate, Spec
from supervisor.spec.syntax import parse_expr, to_text

IR_FORMAT = "deds-ir"
SUPERVISOR_FORMAT = "deds-supervisor"
VERSION = 1


def spec_to_dict(spec: Spec) -> dict[str, Any]:
    """The core IR as plain JSON data."""
    def cons(cs: tuple[Constraint, ...]) -> list[dict[str, str]]:
        return [{"expr": to_text(c.expr), "name": c.label, "doc": c.doc} for c in cs]

    return {
        "format": IR_FORMAT,
        "version": VERSION,
        "name": spec.name,
        "doc": spec.doc,
        "predicates": [{"name": p.name, "doc": p.doc, "controller": p.controller,
                        "inputs": list(p.inputs)} for p in spec.predicates],
        "domain": cons(spec.domain),
        "safety": cons(spec.safety),
        "initial": None if spec.initial is None else to_text(spec.initial),
        "marked": None if spec.marked is None else to_text(spec.marked),
        "actions": [{
            "name": a.name, "alias": a.alias, "doc": a.doc,
            "pre": to_text(a.pre), "during": to_text(a.during), "effect": to_text(a.effect),
            "modifies": sorted(a.modifies, key=spec.predicate_names.index),
            "bindings": [{"controller": b.controller, "symbol": b.symbol,
                          "inputs": list(b.inputs), "outputs": list(b.outputs)}
                         for b in a.bindings],
        } for a in spec.actions],
    }


def _need(data: Any, key: str, kind: type, where: str) -> Any:
    if not isinstance(data, dict) or key not in data:
        raise SpecError(f"{where}: missing key {key!r}")
    value = data[key]
    if not isinstance(value, kind):
        raise SpecError(f"{where}.{key}: expected {kind.__name__}, got {type(value).__name__}")
    return value


def spec_from_dict(data: Any, where: str = "ir") -> Spec:
    """Rebuild a Spec from :func:`spec_to_dict` output (validated like a spec file)."""
    try:
        return _spec_from_dict(data, where)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, DedsError):
            raise
        raise SpecError(f"{where}: malformed IR ({type(exc).__name__}: {exc}); it is written "
                        "by deds compile --ir (docs/json-schema.md)") from None


def _spec_from_dict(data: Any, where: str) -> Spec:
    if not isinstance(data, dict) or data.get("format") != IR_FORMAT:
        raise SpecError(f"{where}: not a {IR_FORMAT} document (missing \"format\": "
                        f"\"{IR_FORMAT}\")")
    if data.get("version") != VERSION:
        raise SpecError(f"{where}: unsupported IR version {data.get('version')!r}; "
                        f"this build reads version {VERSION}")
    preds = [Predicate(_need(p, "name", str, f"{where}.predicates[{i}]"), p.get("doc", ""),
                       p.get("controller"), tuple(p.get("inputs", ())))
             for i, p in enumerate(_need(data, "predicates", list, where))]
    names = tuple(p.name for p in preds)

    def expr(text: Any, key: str) -> Any:
        if not isinstance(text, str):
            raise SpecError(f"{key}: expected an expression string")
        try:
            return parse_expr(text, names)
        except ExprError as exc:
            raise SpecSyntaxError(f"{key}: {exc.message}") from None

    def cons(key: str) -> tuple[Constraint, ...]:
        return tuple(Constraint(expr(c.get("expr"), f"{where}.{key}[{i}]"),
                                c.get("name", c.get("expr")), c.get("doc", ""))
                     for i, c in enumerate(_need(data, key, list, where)))

    actions = []
    for i, a in enumerate(_need(data, "actions", list, where)):
        k = f"{where}.actions[{i}]"
        actions.append(Action(
            name=_need(a, "name", str, k), alias=a.get("alias"), doc=a.get("doc", ""),
            pre=expr(a.get("pre", "true"), f"{k}.pre"),
            during=expr(a.get("during", "true"), f"{k}.during"),
            effect=expr(a.get("effect", "true"), f"{k}.effect"),
            modifies=frozenset(a.get("modifies", ())),
            bindings=tuple(Binding(b["controller"], b["symbol"], tuple(b["inputs"]),
                                   tuple(b["outputs"])) for b in a.get("bindings", ()))))
    return Spec(
        name=_need(data, "name", str, where), doc=data.get("doc", ""),
        predicates=tuple(preds), actions=tuple(actions),
        domain=cons("domain"), safety=cons("safety"),
        initial=None if data.get("initial") is None else expr(data["initial"], "initial"),
        marked=None if data.get("marked") is None else expr(data["marked"], "marked"))


def supervisor_to_dict(sup: Supervisor, successors: bool = False) -> dict[str, Any]:
    """The compiled automaton with its IR, as plain JSON data.

    The successor sets S(s, a) follow from the IR (every reader recomputes them), and
    for a spec like the quadruped's they are millions of numbers, so they are written
    only with ``successors=True`` (``deds compile --successors``).
    """
    spec = sup.spec
    init = set(sup.initial)

    def entry(a: int, ts: tuple[int, ...]) -> dict[str, Any]:
        e: dict[str, Any] = {"action": spec.actions[a].name, "index": a}
        if successors:
            e["successors"] = list(ts)
        return e

    edges = (sup.edges if successors
             else tuple(tuple((a, ()) for a in sup.allowed(s)) for s in sup.states))
    return _document(sup, [{
        "state": s, "true": list(spec.true_in(s)), "initial": s in init,
        "allowed": [entry(a, ts) for a, ts in e],
    } for s, e in zip(sup.states, edges, strict=True)])


def _document(sup: Supervisor, states: Any) -> dict[str, Any]:
    spec = sup.spec
    return {
        "format": SUPERVISOR_FORMAT,
        "version": VERSION,
        "ir": spec_to_dict(spec),
        "summary": sup.summary(),
        "predicates": list(spec.predicate_names),
        "states": states,
        "removed": [{"state": r.state, "true": list(spec.true_in(r.state)), "rank": r.rank,
                     "kind": r.kind} for r in sup.removed],
        "unrealizable": [{"state": s, "true": list(spec.true_in(s))} for s in sup.unrealizable],
        "counts": {"legal": sup.legal_count, "safe": sup.safe_count},
    }


class _Lines(tuple[str, ...]):
    """A list already encoded, one JSON value per line (see :func:`supervisor_json`)."""


def supervisor_json(sup: Supervisor, successors: bool = False) -> str:
    """``dumps(supervisor_to_dict(sup, successors), compact=successors)``, faster.

    Without the successor sets, each state's line is put together from its parts (every
    action's ``{"action": …, "index": …}`` is encoded once, not once per state that allows
    it) instead of building a dictionary per state and encoding it: the quadruped's 1.7 MB
    take about a tenth of the time. The text is the same (tests compare the two).
    """
    if successors:
        return dumps(supervisor_to_dict(sup, True), compact=True)
    spec = sup.spec
    init = set(sup.initial)
    entry = [_line({"action": a.name, "index": i}) for i, a in enumerate(spec.actions)]
    lines = _Lines(
        f'{{"state": {s}, "true": {_line(list(spec.true_in(s)))}, '
        f'"initial": {"true" if s in init else "false"}, '
        f'"allowed": [{", ".join([entry[a] for a in sup.allowed(s)])}]}}'
        for s in sup.states)
    return dumps(_document(sup, lines))


def supervisor_from_dict(data: Any, where: str = "supervisor") -> Supervisor:
    """Rebuild a Supervisor from :func:`supervisor_to_dict` output, without recompiling.

    The listed successors are informative: S(s, a) is fixed by the IR and recomputed.
    """
    if not isinstance(data, dict) or data.get("format") != SUPERVISOR_FORMAT:
        raise SpecError(f"{where}: not a {SUPERVISOR_FORMAT} document")
    if data.get("version") != VERSION:
        raise SpecError(f"{where}: unsupported version {data.get('version')!r}")
    spec = spec_from_dict(data.get("ir"), f"{where}.ir")
    try:
        _check_states(data, spec, where)
        states = tuple(int(s["state"]) for s in data["states"])
        masks = []
        for s in data["states"]:
            m = 0
            for a in s["allowed"]:
                index = int(a["index"])
                if not 0 <= index < len(spec.actions):
                    raise SpecError(f"{where}: action index {index} out of range")
                m |= 1 << index
            masks.append(m)
        initial = tuple(int(s["state"]) for s in data["states"] if s["initial"])
        removed = tuple(Removal(int(r["state"]), int(r["rank"]), r["kind"])
                        for r in data["removed"])
        unreal = tuple(int(u["state"]) for u in data["unrealizable"])
        counts = data["counts"]
        sup = Supervisor(spec, states, initial, tuple(masks), removed, unreal,
                         int(counts["legal"]), int(counts["safe"]),
                         engine=str(data.get("summary", {}).get("engine", "explicit")))
        _check_consistent(data, sup, where)
        return sup
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, DedsError):
            raise
        raise SpecError(f"{where}: malformed supervisor document ({type(exc).__name__}: "
                        f"{exc})") from None


def _bad(where: str, path: str, message: str) -> SpecError:
    return SpecError(f"{where}: {path}: {message} (the file is inconsistent; was it edited?)")


def _check_states(data: dict[str, Any], spec: Spec, where: str) -> None:
    """Every listed state is a valuation of the spec's predicates, listed once, and its
    ``true`` list says what its bitmask says."""
    def bad(path: str, message: str) -> SpecError:
        return _bad(where, path, message)

    for key in ("states", "removed", "unrealizable"):
        if not isinstance(data.get(key), list):
            raise bad(key, f"expected a list, got {type(data.get(key)).__name__}")
    limit = 1 << spec.n
    for key in ("states", "removed", "unrealizable"):
        seen: set[int] = set()
        for i, entry in enumerate(data[key]):
            s = entry["state"]
            if not isinstance(s, int) or isinstance(s, bool) or not 0 <= s < limit:
                raise bad(f"{key}[{i}].state", f"{s!r} is not a state of {spec.n} predicates "
                          f"(an integer in 0..{limit - 1})")
            if s in seen:
                raise bad(f"{key}[{i}].state", f"state {s} is listed twice")
            seen.add(s)
            if "true" in entry and list(entry["true"]) != list(spec.true_in(s)):
                raise bad(f"{key}[{i}].true", f"{entry['true']!r} is not what the bitmask {s} "
                          f"says: {list(spec.true_in(s))!r}")


def _check_consistent(data: dict[str, Any], sup: Supervisor, where: str) -> None:
    """Every field that repeats what another says must agree with it (docs/json-schema.md):
    a state's ``true`` list with its bitmask, an entry's action name with its index, the
    listed successors with S(s, a), ``predicates`` and ``summary`` with the IR and the
    states. What the file claims beyond that (which states, which actions are allowed, the
    removal rounds) is what ``deds verify`` re-derives and checks."""
    spec = sup.spec

    def bad(path: str, message: str) -> SpecError:
        return _bad(where, path, message)

    if data.get("predicates", list(spec.predicate_names)) != list(spec.predicate_names):
        raise bad("predicates", f"{data.get('predicates')!r} is not the IR's "
                  f"{list(spec.predicate_names)!r}")
    if list(sup.states) != sorted(sup.states):
        raise bad("states", "the states are not sorted")
    for i, entry in enumerate(data["states"]):
        for j, a in enumerate(entry["allowed"]):
            index = int(a["index"])
            if a.get("action") != spec.actions[index].name:
                raise bad(f"states[{i}].allowed[{j}].action", f"{a.get('action')!r} is not "
                          f"action {index}, {spec.actions[index].name!r}")
            if "successors" in a:
                want = list(sup.successors(int(entry["state"]), index))
                if sorted(a["successors"]) != want:
                    raise bad(f"states[{i}].allowed[{j}].successors",
                              f"{a['successors']!r} is not S(s, a) = {want!r}")
    if "summary" in data:
        want_summary = sup.summary()
        for k, v in data["summary"].items():
            if k in want_summary and want_summary[k] != v:
                raise bad(f"summary.{k}", f"{v!r}, but the file's states and IR give "
                          f"{want_summary[k]!r}")


def dumps(data: dict[str, Any], compact: bool = False) -> str:
    """JSON text: laid out for reading, or ``compact`` (no whitespace) for bulk data.

    The readable layout indents objects by one space a level and writes every list on one
    line, or, when it holds objects or lists, one item a line: a state, an action or a
    predicate is one line to read or ``grep``. Each line is encoded by the json module's C
    encoder, several times faster than its indenting (pure-Python) one on a supervisor
    with thousands of states.
    """
    if compact:
        return json.dumps(data, ensure_ascii=False, separators=(",", ":")) + "\n"
    out: list[str] = []
    _layout(data, 0, out)
    return "".join(out) + "\n"


def _line(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False)


def _layout(value: Any, level: int, out: list[str]) -> None:
    pad = " " * (level + 1)
    if isinstance(value, _Lines):
        out.append("[" + ",".join("\n" + pad + x for x in value) + "\n" + " " * level + "]"
                   if value else "[]")
    elif isinstance(value, dict) and value:
        out.append("{")
        for i, (key, item) in enumerate(value.items()):
            name = key if isinstance(key, str) else next(iter(json.loads(_line({key: 0}))))
            out.append(("," if i else "") + "\n" + pad + _line(name) + ": ")
            _layout(item, level + 1, out)
        out.append("\n" + " " * level + "}")
    elif (isinstance(value, (list, tuple)) and value
          and any(isinstance(v, (dict, list, tuple)) for v in value)):
        out.append("[")
        out.append(",".join("\n" + pad + _line(v) for v in value))
        out.append("\n" + " " * level + "]")
    else:
        out.append(_line(value))


def load_json(path: str | os.PathLike[str]) -> Any:
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecFileError(f"file not found: {p}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecFileError(f"cannot read {p}: {exc}") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SpecSyntaxError(f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}") from None


def load_supervisor(path: str | os.PathLike[str]) -> Supervisor:
    """Load a compiled supervisor written by ``deds compile -o``."""
    return supervisor_from_dict(load_json(path), str(path))
