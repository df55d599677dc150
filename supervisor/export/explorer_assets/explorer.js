// deds explorer: plain JS + SVG, no library. The data is the "deds-explorer" document
// (docs/explorer.md) embedded by `deds explore`, or a compiled supervisor file
// ("deds-supervisor", docs/json-schema.md) opened with the file chooser.
"use strict";
(function () {
  const SVGNS = "http://www.w3.org/2000/svg";
  const $ = (id) => document.getElementById(id);
  const CODES_TEXT = {
    pre: "precondition false", transient: "unsafe transient", no_outcome: "no outcome",
    leaves: "can leave the safe set", allowed: "allowed",
  };
  const DEFAULT_LIMITS = { draw: 400, edges: 1500, explain: 1000000, project: 64 };

  let M = null; // the normalised model
  const ui = {
    project: [], colour: null, filter: {}, selected: null, action: null,
    ctl: null, cycle: null, policy: true, view: null, zoom: null,
  };

  // -- helpers ------------------------------------------------------------------------------
  function h(tag, attrs, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (v === null || v === undefined || v === false) continue;
      if (k === "class") e.className = v;
      else if (k === "text") e.textContent = v;
      else if (k.startsWith("on")) e.addEventListener(k.slice(2), v);
      else e.setAttribute(k, v === true ? "" : String(v));
    }
    for (const c of kids) if (c !== null && c !== undefined) {
      e.append(typeof c === "string" ? document.createTextNode(c) : c);
    }
    return e;
  }
  function s(tag, attrs) {
    const e = document.createElementNS(SVGNS, tag);
    for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, String(v));
    return e;
  }
  // Python's repr() of a str, as explain.py prints constraint labels
  function pyRepr(x) {
    if (x === null || x === undefined) return "None";
    const q = x.includes("'") && !x.includes('"') ? '"' : "'";
    let out = "";
    for (const ch of x) {
      const c = ch.codePointAt(0);
      if (ch === "\\") out += "\\\\";
      else if (ch === q) out += "\\" + q;
      else if (ch === "\n") out += "\\n";
      else if (ch === "\r") out += "\\r";
      else if (ch === "\t") out += "\\t";
      else if (c < 32 || c === 127) out += "\\x" + c.toString(16).padStart(2, "0");
      else out += ch;
    }
    return q + out + q;
  }
  function bits(mask) { // indices of the set bits (predicate order)
    const out = [];
    for (let i = 0; i < M.n; i++) if (Math.floor(mask / 2 ** i) % 2 === 1) out.push(i);
    return out;
  }
  function has(state, i) { return Math.floor(state / 2 ** i) % 2 === 1; }
  function andMask(state, idx) { // state restricted to the predicates idx
    let q = 0;
    for (const i of idx) if (has(state, i)) q += 2 ** i;
    return q;
  }
  function fmt(state) { return "{" + bits(state).map((i) => M.preds[i]).join(", ") + "}"; }
  function fmtOn(state, idx) {
    return "{" + idx.filter((i) => has(state, i)).map((i) => M.preds[i]).join(", ") + "}";
  }
  function kindText(kind) {
    return kind === "deadlock" ? "no allowed action was left there"
      : "no marked state stayed reachable from it";
  }
  function actionName(a) { return M.actions[a].name; }
  function statelink(state, text) {
    return h("span", { class: "statelink", "data-state": state, text: text || fmt(state),
      onclick: () => select(state) });
  }

  // -- the model ----------------------------------------------------------------------------
  function normalise(doc) {
    let sup, ex = null;
    if (doc && doc.format === "deds-explorer") { ex = doc; sup = doc.supervisor; }
    else if (doc && doc.format === "deds-supervisor") sup = doc;
    else {
      throw new Error("not a deds-supervisor or deds-explorer document (its \"format\" is "
        + JSON.stringify(doc && doc.format) + ")");
    }
    if (sup.version !== 1) throw new Error("unsupported version " + sup.version);
    const ir = sup.ir;
    const m = {
      doc: sup, ir, name: ir.name, preds: sup.predicates, n: sup.predicates.length,
      pdoc: ir.predicates.map((p) => p.doc || ""), actions: ir.actions,
      states: sup.states.map((x) => x.state), initial: new Set(),
      allowed: sup.states.map((x) => x.allowed.map((a) => a.index)),
      removed: sup.removed || [], unrealizable: (ex && ex.unrealizable) || sup.unrealizable || [],
      ctl: (ex && ex.ctl) || [], run: (ex && ex.run) || null,
      limits: Object.assign({}, DEFAULT_LIMITS, (ex && ex.limits) || {}),
      reasons: ex && ex.explained ? ex.reasons : null, explained: !!(ex && ex.explained),
      source: (ex && ex.source) || "", notes: [],
    };
    sup.states.forEach((x) => { if (x.initial) m.initial.add(x.state); });
    m.index = new Map(m.states.map((st, i) => [st, i]));
    m.removedOf = new Map(m.removed.map((r) => [r.state, r]));
    if (ex) {
      m.sets = ex.successor_sets;
      m.succIndex = ex.successor_index;
    } else {
      const keyed = new Map();
      m.sets = [];
      m.succIndex = [];
      let missing = false;
      sup.states.forEach((x) => {
        m.succIndex.push(x.allowed.map((a) => {
          if (!a.successors) { missing = true; return -1; }
          const k = a.successors.join(",");
          if (!keyed.has(k)) { keyed.set(k, m.sets.length); m.sets.push(a.successors); }
          return keyed.get(k);
        }));
      });
      if (missing) {
        m.sets = null;
        m.notes.push("This file lists no successor sets: outcomes and edges are not shown "
          + "(write it with deds compile --successors, or build the page with deds explore).");
      }
      m.notes.push("Explanations of removed actions are not in a supervisor file; "
        + "build the page with deds explore to include them.");
    }
    if (ex && !ex.explained) {
      m.notes.push("Explanations were left out: more than " + m.limits.explain.toLocaleString()
        + " (state, action) pairs; use deds explain --state ... for them.");
    }
    // the union of the outcomes of every allowed action at each state (closed-loop successors)
    m.union = new Array(m.states.length);
    m.nEdges = 0;
    if (m.sets) {
      for (let i = 0; i < m.states.length; i++) {
        const seen = new Set();
        for (const k of new Set(m.succIndex[i])) for (const t of m.sets[k]) seen.add(t);
        m.union[i] = Array.from(seen).sort((a, b) => a - b);
        m.nEdges += seen.size;
      }
    }
    m.model = new Map();
    if (m.run) for (const [st, a, n, outs] of m.run.model) m.model.set(st + ":" + a, [n, outs]);
    m.greedy = new Map();
    if (m.run) {
      for (const [st, a] of m.run.greedy) {
        if (!m.greedy.has(st)) m.greedy.set(st, new Set());
        m.greedy.get(st).add(a);
      }
    }
    // colour keys: the predicates of each controller (the first: the stance), then each predicate
    m.colourKeys = [];
    const byCtl = new Map();
    ir.predicates.forEach((p, i) => {
      if (p.controller) {
        if (!byCtl.has(p.controller)) byCtl.set(p.controller, []);
        byCtl.get(p.controller).push(i);
      }
    });
    let first = true;
    for (const [c, idx] of byCtl) {
      const names = idx.map((i) => m.preds[i]).join(", ");
      m.colourKeys.push({ id: "c:" + c, label: (first ? "stance: " : "") + c + " (" + names + ")",
        idx });
      first = false;
    }
    m.preds.forEach((p, i) => m.colourKeys.push({ id: "p:" + p, label: p, idx: [i] }));
    m.colourKeys.push({ id: "none", label: "nothing", idx: [] });
    return m;
  }

  function succOf(i, j) { // outcomes of the j-th allowed action of state index i
    if (!M.sets) return null;
    const k = M.succIndex[i][j];
    return k < 0 ? null : M.sets[k];
  }

  // -- reasons (the sentences of supervisor/explain.py) ---------------------------------------
  function reasonList(state) {
    const r = M.reasons && M.reasons[String(state)];
    if (!r) return null;
    const out = [];
    const label = (k) => (k >= 0 ? M.ir.safety[k].name : null);
    for (const a of r.pre) {
      out.push({ a, code: "pre", text: actionName(a) + ": its precondition "
        + M.actions[a].pre + " is false at " + fmt(state) });
    }
    for (const [a, w, k] of r.transient) {
      out.push({ a, code: "transient", witness: w, text: actionName(a)
        + ": while it runs the system can pass through " + fmt(w)
        + ", which violates safety " + pyRepr(label(k)) });
    }
    for (const a of r.no_outcome) {
      out.push({ a, code: "no_outcome", text: actionName(a)
        + ": no valuation allowed by the domain satisfies its effect " + M.actions[a].effect
        + " within its frame at " + fmt(state) });
    }
    for (const [a, w, k, rank] of r.leaves) {
      let text = actionName(a) + ": it can end in " + fmt(w) + ", which ";
      if (rank === 0) text += "violates safety " + pyRepr(label(k));
      else {
        const rem = M.removedOf.get(w);
        text += "was removed in fixpoint round " + rank + " (" + kindText(rem && rem.kind) + ")";
      }
      out.push({ a, code: "leaves", witness: w, text });
    }
    r.allowed.forEach((a, j) => {
      let outs = r.allowed_outcomes ? r.allowed_outcomes[j] : null;
      if (!outs && M.index.has(state)) {
        const i = M.index.get(state);
        outs = succOf(i, M.allowed[i].indexOf(a));
      }
      out.push({ a, code: "allowed", text: actionName(a) + ": allowed; possible outcomes "
        + (outs ? outs.map(fmt).join(", ") : "(not in this file)") });
    });
    out.sort((x, y) => x.a - y.a);
    return out;
  }

  function statusText(state) {
    const label = fmt(state);
    const rem = M.removedOf.get(state);
    const un = M.unrealizable.find((u) => u.state === state);
    if (un && un.status === "impossible") {
      return label + " never occurs: it violates the domain constraint(s) "
        + un.violated.map(pyRepr).join(", ");
    }
    if (un && un.status === "unsafe") {
      return label + " is unsafe: it violates " + un.violated.map(pyRepr).join(", ");
    }
    if (rem) {
      return label + " is legal but was removed in fixpoint round " + rem.rank + ": "
        + kindText(rem.kind) + ".";
    }
    if (M.index.has(state)) {
      const i = M.index.get(state);
      return label + " is supervised; allowed: " + M.allowed[i].map(actionName).join(", ");
    }
    return label + " is not a state of this supervisor (impossible, unsafe or unreachable): "
      + "deds explain TARGET --state \"" + bits(state).map((i) => M.preds[i]).join(" ")
      + "\" says which";
  }

  // -- the view: full or projected ------------------------------------------------------------
  function buildView() {
    const proj = ui.project;
    const full = proj.length === 0;
    const nodes = new Map(); // key -> {key, members: [state], initial}
    M.states.forEach((st) => {
      const key = full ? st : andMask(st, proj);
      if (!nodes.has(key)) nodes.set(key, { key, members: [], initial: false });
      const nd = nodes.get(key);
      nd.members.push(st);
      if (M.initial.has(st)) nd.initial = true;
    });
    const keyOf = (st) => (full ? st : andMask(st, proj));
    let edges = null;
    let nEdges = M.nEdges;
    if (!full && M.sets) {
      const set = new Set();
      M.states.forEach((st, i) => {
        const a = keyOf(st);
        for (const t of M.union[i]) set.add(a + ">" + keyOf(t));
      });
      nEdges = set.size;
      if (nEdges <= M.limits.edges) edges = Array.from(set, (x) => x.split(">").map(Number));
    } else if (full && M.sets && nEdges <= M.limits.edges) {
      edges = [];
      M.states.forEach((st, i) => { for (const t of M.union[i]) edges.push([st, t]); });
    }
    return { full, proj, nodes, keyOf, edges, nEdges };
  }

  function colourKey() { return M.colourKeys.find((k) => k.id === ui.colour) || M.colourKeys[0]; }

  function groupsOf(view) {
    const ck = colourKey();
    const groups = new Map();
    for (const nd of view.nodes.values()) {
      const g = andMask(nd.members[0], ck.idx);
      if (!groups.has(g)) groups.set(g, []);
      groups.get(g).push(nd);
    }
    const keys = Array.from(groups.keys()).sort((a, b) => a - b);
    const colour = new Map();
    keys.forEach((g, i) => {
      const hue = (i * 137.508 + 200) % 360;
      colour.set(g, keys.length === 1 ? "#8fb3e8" : `hsl(${hue.toFixed(1)}, 62%, 58%)`);
    });
    return { ck, groups, keys, colour };
  }

  function layout(view, g) {
    const cell = view.full ? 24 : 70;
    const pos = new Map();
    const total = view.nodes.size;
    const maxW = Math.max(700, Math.sqrt(total) * cell * 2.2);
    let x = 0, y = 0, rowH = 0;
    const labels = [];
    for (const gk of g.keys) {
      const nds = g.groups.get(gk).sort((a, b) => a.key - b.key);
      const cols = Math.max(1, Math.ceil(Math.sqrt(nds.length * 1.6)));
      const rows = Math.ceil(nds.length / cols);
      const w = cols * cell + cell * 0.8, hgt = rows * cell + 18;
      if (x > 0 && x + w > maxW) { x = 0; y += rowH + 10; rowH = 0; }
      // a projected node already says its valuation: label only groups of several nodes
      const named = g.ck.idx.length && (view.full || nds.length > 1);
      labels.push({ x, y: y + 11, text: named ? fmtOn(gk, g.ck.idx) : "" });
      nds.forEach((nd, k) => {
        pos.set(nd.key, [x + cell / 2 + (k % cols) * cell, y + 18 + cell / 2
          + Math.floor(k / cols) * cell]);
      });
      x += w;
      rowH = Math.max(rowH, hgt);
    }
    return { pos, labels, width: maxW, height: y + rowH };
  }

  function matches(state) {
    for (const [i, v] of Object.entries(ui.filter)) {
      if (v === "" || v === undefined) continue;
      if (has(state, Number(i)) !== (v === "1")) return false;
    }
    return true;
  }

  // -- drawing --------------------------------------------------------------------------------
  let geo = null;
  function draw() {
    const svg = $("graph");
    svg.replaceChildren();
    const view = buildView();
    ui.view = view;
    const g = groupsOf(view);
    geo = layout(view, g);
    geo.view = view;
    const defs = s("defs");
    for (const [id, col] of [["arr", "#7d8799"], ["arr-act", "#118a3c"], ["arr-pol", "#2a3fd1"],
      ["arr-cyc", "#e07b00"], ["arr-ctl", "#c81e1e"]]) {
      const mk = s("marker", { id, viewBox: "0 0 10 10", refX: 10, refY: 5, markerWidth: 6,
        markerHeight: 6, orient: "auto-start-reverse" });
      mk.append(s("path", { d: "M0,0 L10,5 L0,10 z", fill: col }));
      defs.append(mk);
    }
    svg.append(defs);
    const root = s("g", { id: "viewport" });
    svg.append(root);
    for (const lb of geo.labels) {
      const t = s("text", { x: lb.x, y: lb.y, class: "group-label" });
      t.textContent = lb.text;
      root.append(t);
    }
    const edgeLayer = s("g", { id: "edges" });
    const hlLayer = s("g", { id: "highlights" });
    const nodeLayer = s("g", { id: "nodes" });
    const topLayer = s("g", { id: "top" }); // halo and step numbers, above the nodes
    root.append(edgeLayer, hlLayer, nodeLayer, topLayer);
    if (view.edges) {
      for (const [a, b] of view.edges) edgeLayer.append(edgePath(a, b, "edge", null));
    }
    let shown = 0;
    const r = view.full ? 7 : 11;
    for (const nd of view.nodes.values()) {
      const [x, y] = geo.pos.get(nd.key);
      const ok = nd.members.some(matches);
      if (ok) shown += nd.members.filter(matches).length;
      const cls = ["node", nd.initial ? "initial" : "", ok ? "" : "dim"].join(" ").trim();
      const attrs = { class: cls, transform: `translate(${x},${y})`, "data-key": nd.key };
      if (view.full) { attrs.id = "n-" + nd.key; attrs["data-state"] = nd.key; }
      else { attrs.id = "q-" + nd.key; attrs["data-members"] = nd.members.length; }
      const gEl = s("g", attrs);
      const gk = andMask(nd.members[0], g.ck.idx);
      gEl.append(s("circle", { class: "dot", r, fill: g.colour.get(gk) }));
      if (nd.initial) gEl.append(s("circle", { class: "ring", r: r + 3 }));
      const title = s("title");
      title.textContent = view.full ? fmt(nd.key) + (nd.initial ? " (initial)" : "")
        : fmtOn(nd.key, view.proj) + ": " + nd.members.length + " states";
      gEl.append(title);
      if (!view.full) {
        const t = s("text", { y: r + 10, "text-anchor": "middle" });
        t.textContent = fmtOn(nd.key, view.proj) + " ×" + nd.members.length;
        gEl.append(t);
      }
      gEl.addEventListener("click", (ev) => {
        ev.stopPropagation();
        if (view.full) select(nd.key); else selectClass(nd.key);
      });
      nodeLayer.append(gEl);
    }
    $("filter-count").textContent = Object.values(ui.filter).some((v) => v)
      ? shown + " of " + M.states.length + " states match the filter" : "";
    drawLegend(g);
    notices(view);
    if (!ui.zoom) fit();
    applyZoom();
    highlight();
  }

  function edgePath(a, b, cls, marker) {
    const pa = geo.pos.get(a), pb = geo.pos.get(b);
    if (!pa || !pb) return s("g");
    const attrs = { class: cls };
    if (marker) attrs["marker-end"] = `url(#${marker})`;
    if (a === b) {
      const [x, y] = pa;
      attrs.d = `M${x - 4},${y - 6} C${x - 16},${y - 26} ${x + 16},${y - 26} ${x + 4},${y - 6}`;
      return s("path", attrs);
    }
    const dx = pb[0] - pa[0], dy = pb[1] - pa[1], len = Math.hypot(dx, dy) || 1;
    const rr = geo.view.full ? 8 : 12;
    const x1 = pa[0] + dx / len * rr, y1 = pa[1] + dy / len * rr;
    const x2 = pb[0] - dx / len * rr, y2 = pb[1] - dy / len * rr;
    const bend = 0.12; // a slight curve, so a→b and b→a do not overlap
    const cx = (x1 + x2) / 2 - dy * bend, cy = (y1 + y2) / 2 + dx * bend;
    attrs.d = `M${x1.toFixed(1)},${y1.toFixed(1)} Q${cx.toFixed(1)},${cy.toFixed(1)} `
      + `${x2.toFixed(1)},${y2.toFixed(1)}`;
    return s("path", attrs);
  }

  function drawLegend(g) {
    const box = $("legend");
    box.replaceChildren();
    if (!g.ck.idx.length) return;
    for (const gk of g.keys) {
      box.append(h("div", {}, h("span", { class: "swatch", style: "background:"
        + g.colour.get(gk) }), fmtOn(gk, g.ck.idx) + " — " + g.groups.get(gk).reduce(
        (n, nd) => n + nd.members.length, 0) + " states"));
    }
  }

  function notices(view) {
    const box = $("notice");
    box.replaceChildren();
    const add = (t) => box.append(h("p", { text: t }));
    if (M.autoProjected && !view.full) {
      add(M.states.length.toLocaleString() + " states are more than the page draws one by one ("
        + M.limits.draw + "): it shows the projection on " + view.proj.map((i) => M.preds[i])
        .join(", ") + " (each node merges the states that agree on them). Untick every "
        + "predicate to draw all states; click a node to list its states.");
    }
    if (view.full && M.states.length > M.limits.draw) {
      add("Every one of the " + M.states.length.toLocaleString() + " states is drawn (more than "
        + M.limits.draw + "): the page may be slow; tick predicates to draw a projection.");
    }
    if (!view.edges && M.sets) {
      add("The " + (view.full ? "closed loop" : "projection") + " has "
        + view.nEdges.toLocaleString() + " edges, more than " + M.limits.edges.toLocaleString()
        + " drawn at once: only the selected state's outcomes and the highlighted paths "
        + "are drawn.");
    }
    for (const t of M.notes) add(t);
  }

  // -- zoom and pan ---------------------------------------------------------------------------
  function fit() {
    const pad = 30;
    ui.zoom = { x: -pad, y: -pad, w: geo.width + 2 * pad, h: geo.height + 2 * pad };
  }
  function applyZoom() {
    const z = ui.zoom;
    $("graph").setAttribute("viewBox", `${z.x} ${z.y} ${z.w} ${z.h}`);
  }
  function setupZoom() {
    const svg = $("graph");
    svg.addEventListener("wheel", (ev) => {
      ev.preventDefault();
      const rect = svg.getBoundingClientRect();
      const z = ui.zoom;
      const scale = Math.max(z.w / rect.width, z.h / rect.height);
      const cx = z.x + (ev.clientX - rect.left) * scale, cy = z.y + (ev.clientY - rect.top) * scale;
      const f = ev.deltaY > 0 ? 1.15 : 1 / 1.15;
      ui.zoom = { x: cx - (cx - z.x) * f, y: cy - (cy - z.y) * f, w: z.w * f, h: z.h * f };
      applyZoom();
    }, { passive: false });
    let drag = null;
    svg.addEventListener("mousedown", (ev) => {
      drag = { x: ev.clientX, y: ev.clientY, z: Object.assign({}, ui.zoom), moved: false };
    });
    window.addEventListener("mousemove", (ev) => {
      if (!drag) return;
      const rect = svg.getBoundingClientRect();
      const scale = Math.max(drag.z.w / rect.width, drag.z.h / rect.height);
      const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) { drag.moved = true; svg.classList.add("panning"); }
      ui.zoom = Object.assign({}, drag.z, { x: drag.z.x - dx * scale, y: drag.z.y - dy * scale });
      applyZoom();
    });
    window.addEventListener("mouseup", () => { drag = null; svg.classList.remove("panning"); });
  }

  // -- highlights -----------------------------------------------------------------------------
  function highlight() {
    const layer = $("highlights");
    const top = $("top");
    if (!layer) return;
    layer.replaceChildren();
    top.replaceChildren();
    const view = ui.view;
    const key = view.keyOf;
    document.querySelectorAll(".node.selected, .node.sat, .node.unsat, .node.onpath, "
      + ".node.oncycle").forEach((e) => e.classList.remove("selected", "sat", "unsat", "onpath",
      "oncycle"));
    const nodeEl = (st) => document.getElementById((view.full ? "n-" : "q-") + key(st));
    if (ui.selected !== null && M.index.has(ui.selected)) {
      const i = M.index.get(ui.selected);
      const e = nodeEl(ui.selected);
      if (e) e.classList.add("selected");
      const p = geo.pos.get(key(ui.selected));
      if (p) top.append(s("circle", { class: "halo", cx: p[0], cy: p[1], r: view.full ? 12 : 17 }));
      if (!view.edges && M.sets && ui.action === null) {
        const seen = new Set();
        for (const t of M.union[i]) {
          const k = key(t);
          if (!seen.has(k)) { seen.add(k); layer.append(edgePath(key(ui.selected), k, "edge out")); }
        }
      }
      if (ui.action !== null) {
        const outs = succOf(i, M.allowed[i].indexOf(ui.action)) || [];
        const seen = new Set();
        for (const t of outs) {
          const k = key(t);
          if (!seen.has(k)) {
            seen.add(k);
            layer.append(edgePath(key(ui.selected), k, "edge act", "arr-act"));
          }
        }
      }
    }
    if (M.run && ui.policy) {
      const seen = new Set();
      for (const e of M.run.policy_edges) {
        if (e.dst < 0 || !M.index.has(e.src) || !M.index.has(e.dst)) continue;
        const k = key(e.src) + ">" + key(e.dst);
        if (seen.has(k)) continue;
        seen.add(k);
        layer.append(edgePath(key(e.src), key(e.dst), "edge policy", "arr-pol"));
      }
    }
    if (ui.cycle !== null && M.run) {
      const c = M.run.cycles[ui.cycle];
      c.states.forEach((st, j) => {
        const nx = c.states[(j + 1) % c.states.length];
        layer.append(edgePath(key(st), key(nx), "edge cycle", "arr-cyc"));
        const e = nodeEl(st);
        if (e) e.classList.add("oncycle");
      });
    }
    if (ui.ctl !== null) {
      const r = M.ctl[ui.ctl];
      const sat = new Set(r.satisfying);
      for (const st of M.states) {
        const e = nodeEl(st);
        if (e && sat.has(st)) e.classList.add("sat");
      }
      if (view.full) {
        for (const st of M.states) if (!sat.has(st)) nodeEl(st).classList.add("unsat");
      }
      r.path.forEach(([st], j) => {
        const e = nodeEl(st);
        if (e) e.classList.add("onpath");
        if (j + 1 < r.path.length) {
          layer.append(edgePath(key(st), key(r.path[j + 1][0]), "edge ctl", "arr-ctl"));
        }
        const p = geo.pos.get(key(st));
        if (p) {
          const t = s("text", { x: p[0] + 9, y: p[1] - 8, class: "steplabel" });
          t.textContent = String(j);
          top.append(t);
        }
      });
      if (r.loop_start !== null && r.loop_start !== undefined && r.path.length) {
        const last = r.path[r.path.length - 1][0];
        const back = r.path[r.loop_start][0];
        if (last !== back) layer.append(edgePath(key(last), key(back), "edge ctl", "arr-ctl"));
      }
    }
  }

  // -- the state panel ------------------------------------------------------------------------
  function select(state) {
    ui.selected = state;
    ui.action = null;
    if (ui.view && !ui.view.full && M.index.has(state)) {
      // keep the projection; the class node is marked and the panel shows the state
    }
    renderPanel();
    highlight();
  }

  function selectClass(key) {
    ui.selected = null;
    ui.action = null;
    const nd = ui.view.nodes.get(key);
    const panel = $("panel");
    panel.replaceChildren(
      h("h2", { class: "state", text: fmtOn(key, ui.view.proj) }),
      h("p", { text: nd.members.length + " supervised state(s) agree on "
        + ui.view.proj.map((i) => M.preds[i]).join(", ") + " here; click one:" }),
      h("ul", { id: "members" }, ...nd.members.map((st) => h("li", {}, statelink(st)))));
    panel.dataset.kind = "class";
    highlight();
  }

  function valuationTable(state) {
    const rows = M.preds.map((p, i) => h("tr", { class: has(state, i) ? "t" : "f" },
      h("td", { class: "mono", text: p }), h("td", { class: "v", text: has(state, i) ? "✓" : "·" }),
      h("td", { class: "doc", text: M.pdoc[i] })));
    return h("table", { class: "val", id: "valuation" }, h("tbody", {}, ...rows));
  }

  function renderPanel() {
    const panel = $("panel");
    const state = ui.selected;
    panel.replaceChildren();
    panel.dataset.kind = "state";
    panel.dataset.state = String(state);
    const supervised = M.index.has(state);
    const rem = M.removedOf.get(state);
    let status = supervised ? "supervised" : rem ? "removed in round " + rem.rank + " ("
      + rem.kind + ")" : "not supervised";
    if (M.initial.has(state)) status += ", initial";
    panel.append(h("h2", { class: "state", id: "state-label", text: fmt(state) }),
      h("div", { class: "small", id: "state-status", text: status + " · state " + state }));
    if (!supervised) panel.append(h("p", { id: "status-text", text: statusText(state) }));
    panel.append(h("h3", { text: "predicates" }), valuationTable(state));
    const reasons = reasonList(state);
    if (supervised) {
      const i = M.index.get(state);
      const greedy = M.greedy.get(state) || new Set();
      if (M.run) {
        panel.append(h("p", { id: "greedy", text: greedy.size
          ? "greedy action of the run: " + Array.from(greedy).map(actionName).join(", ")
          : "the run's greedy policy has no action here" }));
      }
      panel.append(h("h3", { text: "allowed actions (" + M.allowed[i].length + ")" }));
      const ul = h("ul", { id: "allowed" });
      M.allowed[i].forEach((a, j) => {
        const li = h("li", { class: "action" + (greedy.has(a) ? " greedy" : ""),
          "data-action": actionName(a), "data-index": a });
        const outs = succOf(i, j);
        const name = h("span", { class: "name mono", text: actionName(a),
          title: M.actions[a].doc || "" });
        li.append(name, h("span", { class: "small", text: outs ? "  → " + outs.length
          + " outcome" + (outs.length === 1 ? "" : "s") : "" }));
        name.addEventListener("click", () => toggleAction(li, a, i, j));
        ul.append(li);
      });
      panel.append(ul);
    }
    const removedH = h("h3", { text: "removed actions" });
    panel.append(removedH);
    if (!reasons) {
      panel.append(h("p", { class: "small", text: "no explanations in this page" }));
      return;
    }
    const notAllowed = reasons.filter((r) => !(supervised && r.code === "allowed"));
    removedH.textContent = supervised ? "removed actions (" + notAllowed.length + ")"
      : "every action";
    const counts = {};
    for (const r of notAllowed) counts[r.code] = (counts[r.code] || 0) + 1;
    panel.append(h("div", { class: "small", id: "reason-counts", text: Object.entries(counts)
      .map(([c, n]) => CODES_TEXT[c] + ": " + n).join(" · ") }));
    const selEl = h("select", { id: "removed-select" }, h("option", { value: "",
      text: "pick an action to see why…" }));
    for (const code of ["pre", "transient", "no_outcome", "leaves", "allowed"]) {
      const rs = notAllowed.filter((r) => r.code === code);
      if (!rs.length) continue;
      const og = h("optgroup", { label: CODES_TEXT[code] });
      for (const r of rs) og.append(h("option", { value: r.a, text: actionName(r.a) }));
      selEl.append(og);
    }
    const reasonBox = h("div", { id: "reason" });
    selEl.addEventListener("change", () => {
      const r = notAllowed.find((x) => String(x.a) === selEl.value);
      reasonBox.replaceChildren();
      if (!r) return;
      reasonBox.dataset.code = r.code;
      reasonBox.dataset.action = actionName(r.a);
      reasonBox.append(h("span", { class: "text", text: r.text }));
      if (r.witness !== undefined) {
        reasonBox.append(h("div", { class: "small" }, "witness: ", statelink(r.witness)));
      }
    });
    panel.append(selEl, reasonBox);
    const det = h("details", { id: "removed-all" }, h("summary", { text: "all of them, with "
      + "their reasons" }));
    det.addEventListener("toggle", () => {
      if (det.open && det.children.length === 1) {
        det.append(h("ul", { class: "reasons" }, ...notAllowed.map((r) => h("li", {
          "data-action": actionName(r.a), "data-code": r.code, text: r.text }))));
      }
    });
    panel.append(det);
  }

  function toggleAction(li, a, i, j) {
    const open = li.classList.contains("active");
    document.querySelectorAll("#allowed li.active").forEach((e) => {
      e.classList.remove("active");
      const o = e.querySelector(".outcomes");
      if (o) o.remove();
    });
    if (open) { ui.action = null; highlight(); return; }
    li.classList.add("active");
    ui.action = a;
    const outs = succOf(i, j);
    const state = M.states[i];
    const est = M.model.get(state + ":" + a);
    const ul = h("ul", { class: "outcomes" });
    if (est) {
      ul.append(h("li", { class: "small", text: "observed " + est[0] + "×:" }));
    }
    const prob = new Map(est ? est[1].map(([t, c]) => [t, c / est[0]]) : []);
    for (const t of outs || []) {
      const p = prob.has(t) ? "  p̂=" + prob.get(t).toFixed(2) : "";
      ul.append(h("li", { "data-state": t }, statelink(t), h("span", { class: "small", text: p })));
    }
    const predicted = new Set(outs || []);
    for (const [t] of prob) {
      if (!predicted.has(t)) {
        ul.append(h("li", { class: "unpredicted", text: (t < 0 ? "FALL" : fmt(t))
          + "  p̂=" + prob.get(t).toFixed(2) + " (outside S(s, a))" }));
      }
    }
    if (!outs) ul.append(h("li", { class: "small", text: "outcomes not in this file" }));
    li.append(ul);
    highlight();
  }

  // -- side boxes -----------------------------------------------------------------------------
  function renderControls() {
    const proj = $("project");
    proj.replaceChildren();
    M.preds.forEach((p, i) => {
      const cb = h("input", { type: "checkbox", "data-pred": p, checked: ui.project.includes(i) });
      cb.addEventListener("change", () => {
        ui.project = M.preds.map((_, k) => k).filter((k) =>
          proj.querySelector(`input[data-pred="${CSS.escape(M.preds[k])}"]`).checked);
        ui.zoom = null;
        draw();
      });
      proj.append(h("label", { title: M.pdoc[i] }, cb, p));
    });
    const cs = $("colour-by");
    cs.replaceChildren(...M.colourKeys.map((k) => h("option", { value: k.id, text: k.label,
      selected: k.id === ui.colour })));
    cs.onchange = () => { ui.colour = cs.value; ui.zoom = null; draw(); };
    const fl = $("filter");
    fl.replaceChildren();
    M.preds.forEach((p, i) => {
      const se = h("select", { "data-pred": p, title: M.pdoc[i] },
        h("option", { value: "", text: "–" }), h("option", { value: "1", text: "1" }),
        h("option", { value: "0", text: "0" }));
      se.addEventListener("change", () => { ui.filter[i] = se.value; draw(); });
      fl.append(h("label", {}, p + " ", se));
    });
    $("fit").onclick = () => { fit(); applyZoom(); };
    $("clear").onclick = () => {
      ui.ctl = null; ui.cycle = null; ui.action = null;
      document.querySelectorAll(".ctl-result.active, .cycle.active")
        .forEach((e) => e.classList.remove("active"));
      $("ctl-path").replaceChildren();
      highlight();
    };
  }

  function renderCtl() {
    const ul = $("ctl");
    ul.replaceChildren();
    $("ctl-path").replaceChildren();
    if (!M.ctl.length) {
      ul.append(h("li", { class: "small", text: "no formulas (deds explore ... --ctl \"EF p4\")" }));
      return;
    }
    M.ctl.forEach((r, k) => {
      const li = h("li", { class: "ctl-result", "data-formula": r.formula, "data-holds": r.holds },
        h("code", { text: r.formula }), h("span", { class: "badge " + (r.holds ? "holds" : "fails"),
          text: r.holds ? "holds" : "fails" }),
        h("div", { class: "small", text: r.satisfying.length + " of " + M.states.length
          + " states satisfy it" + (r.path.length ? "; " + r.path_kind + " of "
          + r.path.length + " states" : "") }));
      li.addEventListener("click", () => showCtl(k, li));
      ul.append(li);
    });
  }

  function showCtl(k, li) {
    document.querySelectorAll(".ctl-result.active").forEach((e) => e.classList.remove("active"));
    const box = $("ctl-path");
    box.replaceChildren();
    if (ui.ctl === k) { ui.ctl = null; highlight(); return; }
    ui.ctl = k;
    li.classList.add("active");
    const r = M.ctl[k];
    if (r.path.length) {
      const ol = h("ol", { id: "ctl-steps", start: 0 });
      r.path.forEach(([st, act], j) => {
        const item = h("li", { "data-state": st }, statelink(st));
        if (j === r.loop_start) item.append(h("span", { class: "small", text: "  ↺ loop starts here" }));
        if (act) item.append(h("div", { class: "small mono", text: "--" + act + "-->" }));
        ol.append(item);
      });
      box.append(h("div", { class: "small", text: r.path_kind + ":" }), ol);
    } else {
      box.append(h("div", { class: "small", text: "no path for this formula (paths come with a "
        + "true EX/EF/EG/E[U] or a false AX/AF/AG/A[U]); the states that do not satisfy it are dimmed." }));
    }
    highlight();
  }

  function renderRun() {
    const box = $("run-box");
    const r = M.run;
    box.hidden = !r;
    if (!r) return;
    $("run-info").replaceChildren(h("div", { class: "small", text: r.path + ": task " + r.task
      + ", method " + r.method + ", seed " + r.seed + ", " + r.steps + " activations (exploration"
      + " off at " + r.explore_until + "), env " + r.env + (r.supervised ? "" : ", unsupervised")
      + (r.memory !== "none" ? ", memory " + r.memory : "") + (r.feature !== "none"
      ? ", feature " + r.feature : "") }), h("div", { class: "small", text: "controller from "
      + r.start_label + ": " + r.controller_states + " states, " + r.policy_edges.length
      + " edges (outcomes with p ≥ " + r.min_prob + ")" }));
    const cb = $("show-policy");
    cb.checked = ui.policy;
    cb.onchange = () => { ui.policy = cb.checked; highlight(); };
    const ul = $("cycles");
    ul.replaceChildren();
    if (!r.cycles.length) ul.append(h("li", { class: "small", text: "no cycle" }));
    r.cycles.forEach((c, k) => {
      const li = h("li", { class: "cycle", "data-name": c.name },
        h("b", { text: c.name }), " len " + c.states.length + ", p=" + c.probability.toFixed(3),
        h("div", { class: "small mono", text: c.text }));
      li.addEventListener("click", () => {
        document.querySelectorAll(".cycle.active").forEach((e) => e.classList.remove("active"));
        ui.cycle = ui.cycle === k ? null : k;
        if (ui.cycle !== null) li.classList.add("active");
        highlight();
      });
      ul.append(li);
    });
    const cbox = $("curve-box");
    cbox.replaceChildren(h("h3", { text: "learning curve" }));
    if (r.curve) cbox.append(h("div", { class: "curve" }, h("img", { id: "curve", src: r.curve,
      alt: "learning curve of the run (deds plot)" })));
    else cbox.append(h("div", { class: "small", text: r.curve_note }));
  }

  function renderRemoved() {
    const ul = $("removed-states");
    ul.replaceChildren();
    const unreal = new Map(M.unrealizable.map((u) => [u.state, u]));
    const all = M.removed.map((r) => ({ state: r.state, text: "round " + r.rank + ", " + r.kind
      + (unreal.has(r.state) ? "; initial: unrealizable" : "") }))
      .concat(M.unrealizable.filter((u) => !M.removedOf.has(u.state)).map((u) => ({
        state: u.state, text: "initial, unrealizable (" + (u.status || "outside the safe set")
          + ")" })));
    if (!all.length) {
      ul.append(h("li", { class: "small", text: "none: every legal state is in the safe set" }));
      return;
    }
    for (const r of all.slice(0, 2000)) {
      ul.append(h("li", { "data-state": r.state, onclick: () => select(r.state) },
        h("span", { class: "mono", text: fmt(r.state) }), h("div", { class: "small", text: r.text })));
    }
    if (all.length > 2000) ul.append(h("li", { class: "small", text: "… " + (all.length - 2000)
      + " more" }));
  }

  function defaultProjection() {
    if (M.states.length <= M.limits.draw) return [];
    const count = (idx) => new Set(M.states.map((st) => andMask(st, idx))).size;
    const first = M.colourKeys.find((k) => k.id.startsWith("c:"));
    if (first && count(first.idx) <= M.limits.project) return first.idx.slice();
    const idx = [];
    for (let i = 0; i < M.n; i++) {
      if (count(idx.concat([i])) > M.limits.project) break;
      idx.push(i);
    }
    return idx.length ? idx : [0];
  }

  function start(doc) {
    M = normalise(doc);
    ui.project = defaultProjection();
    M.autoProjected = ui.project.length > 0;
    ui.colour = M.colourKeys[0].id;
    ui.filter = {}; ui.selected = null; ui.action = null; ui.ctl = null; ui.cycle = null;
    ui.zoom = null;
    $("title").textContent = M.name + " — deds explorer";
    document.title = M.name + " — deds explorer";
    const sm = M.doc.summary || {};
    $("summary").textContent = [M.states.length + " states", (sm.allowed_pairs !== undefined
      ? sm.allowed_pairs : M.allowed.reduce((n, a) => n + a.length, 0)) + " allowed pairs",
      M.actions.length + " actions", M.n + " predicates", M.removed.length + " removed",
      M.source ? "from " + M.source : ""].filter(Boolean).join(" · ");
    $("panel").replaceChildren(h("p", { class: "hint", text: "Click a state to see its "
      + "predicates, allowed actions, their outcomes and why every other action is removed." }));
    renderControls();
    renderCtl();
    renderRun();
    renderRemoved();
    draw();
    document.body.dataset.ready = "1";
  }

  function main() {
    setupZoom();
    $("file-input").addEventListener("change", (ev) => {
      const f = ev.target.files[0];
      if (!f) return;
      f.text().then((text) => start(JSON.parse(text))).catch((err) => {
        $("notice").replaceChildren(h("p", { text: f.name + ": " + err.message }));
      });
    });
    try {
      start(JSON.parse($("deds-data").textContent));
    } catch (err) {
      $("notice").replaceChildren(h("p", { text: "cannot show the embedded data: " + err.message }));
      throw err;
    }
    // for scripts and benchmarks: the same actions as the controls
    window.dedsExplorer = {
      select, model: () => M, ui,
      project(names) {
        ui.project = names.map((n) => M.preds.indexOf(n)).filter((i) => i >= 0);
        M.preds.forEach((p, i) => {
          const cb = document.querySelector(`#project input[data-pred="${CSS.escape(p)}"]`);
          if (cb) cb.checked = ui.project.includes(i);
        });
        ui.zoom = null;
        draw();
      },
      readyMs: performance.now(),
    };
  }
  main();
})();
