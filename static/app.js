// The leaderboard page: reads only the public JSON API under /api/v1 and renders three views
// by the URL's hash: the board (#/), a submission (#/submission/ID) and a comparison
// (#/compare/A/B). No build step, no dependencies. Text from the server goes in through
// textContent only, never as HTML.
"use strict";

const API = "/api/v1";
const CATEGORIES = ["action", "affordance", "spatial", "state_change"];
const SHORT = { action: "Action", affordance: "Affordance", spatial: "Spatial", state_change: "State chg" };
const LABELS = {
  "understanding.action": "Action Recognition",
  "understanding.affordance": "Affordance Recognition",
  "understanding.spatial": "Spatial Reasoning",
  "understanding.state_change": "State Change Recognition",
  "history.action": "Action Prediction (history)",
  "history.affordance": "Affordance Prediction (history)",
  "history.spatial": "Spatial Prediction (history)",
  "history.state_change": "State Change Prediction (history)",
  "static.action": "Action Prediction (static)",
  "static.affordance": "Affordance Prediction (static)",
  "static.spatial": "Spatial Prediction (static)",
  "static.state_change": "State Change Prediction (static)",
  "static.grounding": "2D/3D Grounding",
  understanding: "Understanding average",
  history: "History-conditioned planning average",
  static: "Static-conditioned planning average",
  overall: "Overall",
};
const GRAPH = ["format", "graph", "node_f1", "edge_f1", "node_state", "state_count", "transitions", "actions", "center", "motion", "evidence"];
const FIGURES = ["overall", "understanding", "history", "static",
  ...CATEGORIES.map((c) => "understanding." + c), ...CATEGORIES.map((c) => "history." + c),
  ...CATEGORIES.map((c) => "static." + c), "static.grounding"];

// The value of a figure key in a row: a cell, a track average or overall.
function figure(row, key) {
  if (key === "overall") return row.overall ?? null;
  if (key in (row.tracks || {})) return row.tracks[key];
  if (key.startsWith("graph.")) {
    const g = row.graph || {};
    const v = g[key.slice(6)];
    return typeof v === "number" ? v : null;
  }
  const v = (row.cells || {})[key];
  return typeof v === "number" ? v : null;
}

// One decimal, half away from zero (metrics.md §6).
function fmt(x) {
  if (x === null || x === undefined || Number.isNaN(x)) return "–";
  const r = Math.sign(x) * Math.round(Math.abs(x) * 10 + 1e-9) / 10;
  return r.toFixed(1);
}

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === null || v === undefined || v === false) continue;
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    // Styles through the CSSOM: the Content-Security-Policy (style-src 'self') refuses a
    // `style` attribute, which left every bar blank.
    else if (k === "style") Object.assign(e.style, v);
    else e.setAttribute(k, v === true ? "" : v);
  }
  for (const c of children) e.append(c);
  return e;
}

async function getJSON(path) {
  const r = await fetch(API + path, { headers: { accept: "application/json" } });
  const body = await r.json().catch(() => null);
  if (!r.ok) {
    const message = body && body.error ? body.error.message : r.statusText;
    throw new Error(message);
  }
  return body;
}

const state = {
  benchmark: null,
  board: null,
  sort: { key: "overall", dir: -1 },
  selected: [],
};

function status(text) {
  document.getElementById("status").textContent = text;
}

// The board's columns, in the paper's Table 1 order.
function columns(withGraph) {
  const cols = [];
  for (const c of CATEGORIES) cols.push({ key: "understanding." + c, group: "understanding", label: SHORT[c] });
  cols.push({ key: "understanding", group: "understanding", label: "Avg" });
  for (const c of CATEGORIES) {
    cols.push({ key: "history." + c, group: "planning", label: SHORT[c], pair: "h" });
    cols.push({ key: "static." + c, group: "planning", label: SHORT[c], pair: "s" });
  }
  cols.push({ key: "static.grounding", group: "planning", label: "2D/3D Gnd" });
  cols.push({ key: "history", group: "planning", label: "Avg", pair: "h" });
  cols.push({ key: "static", group: "planning", label: "Avg", pair: "s" });
  cols.push({ key: "overall", group: "overall", label: "Overall" });
  if (withGraph) {
    for (const g of GRAPH) cols.push({ key: "graph." + g, group: "graph", label: g.replace("_", " ") });
  }
  return cols;
}

function sortButton(col, text) {
  const b = el("button", { type: "button", class: "sort", text, "aria-label": `Sort by ${LABELS[col.key] || col.key}` });
  b.addEventListener("click", () => {
    if (state.sort.key === col.key) state.sort.dir = -state.sort.dir;
    else state.sort = { key: col.key, dir: -1 };
    renderBoard();
  });
  return b;
}

function sortable(th, col) {
  th.dataset.key = col.key;
  th.setAttribute("aria-sort", state.sort.key === col.key ? (state.sort.dir < 0 ? "descending" : "ascending") : "none");
  return th;
}

function renderHead(cols) {
  const thead = document.querySelector("#board thead");
  thead.replaceChildren();
  const graph = cols.some((c) => c.group === "graph");
  const r1 = el("tr");
  r1.append(el("th", { scope: "col", rowspan: 3, class: "model", text: "Model" }));
  r1.append(el("th", { scope: "colgroup", colspan: 5, class: "group", text: "Understanding" }));
  r1.append(el("th", { scope: "colgroup", colspan: 11, class: "group", text: "Planning (history / static)" }));
  const overall = cols.find((c) => c.key === "overall");
  r1.append(sortable(el("th", { scope: "col", rowspan: 3, class: "group" }, sortButton(overall, "Overall")), overall));
  if (graph) r1.append(el("th", { scope: "colgroup", colspan: GRAPH.length, class: "group", text: "Graph trace quality" }));
  const r2 = el("tr");
  const r3 = el("tr");
  for (const col of cols) {
    if (col.group === "understanding") {
      const th = el("th", { scope: "col", rowspan: 2, class: col.key === "understanding.action" ? "group" : null }, sortButton(col, col.label));
      r2.append(sortable(th, col));
    } else if (col.group === "planning") {
      if (col.pair === "h") {
        r2.append(el("th", { scope: "colgroup", colspan: 2, class: col.key === "history.action" ? "group" : null, text: col.label }));
      }
      if (col.pair) {
        const th = el("th", { scope: "col" }, sortButton(col, col.pair === "h" ? "H" : "S"));
        th.querySelector("button").setAttribute("aria-label", `Sort by ${LABELS[col.key]}`);
        r3.append(sortable(th, col));
      } else {
        r2.append(sortable(el("th", { scope: "col", rowspan: 2 }, sortButton(col, col.label)), col));
      }
    } else if (col.group === "graph") {
      const th = el("th", { scope: "col", rowspan: 2, class: col.key === "graph.format" ? "group" : null }, sortButton(col, col.label));
      r2.append(sortable(th, col));
    }
  }
  thead.append(r1, r2, r3);
}

// Ranks 1–3 of each column among the submitted models (baselines are not ranked).
function podium(rows, cols) {
  const marks = new Map();
  for (const col of cols) {
    const values = [...new Set(rows.map((r) => figure(r.row, col.key)).filter((v) => v !== null).map(fmt))]
      .map(Number).sort((a, b) => b - a);
    marks.set(col.key, values.slice(0, 3));
  }
  return marks;
}

const PLACE = ["best", "second", "third"];

function figureCell(r, col, marks, pairs) {
  const v = figure(r.row, col.key);
  const classes = ["num"];
  if (col.pair === "h") classes.push("pair-h");
  if (col.pair === "s") classes.push("pair-s");
  if (["understanding.action", "history.action", "overall", "graph.format"].includes(col.key)) classes.push("start");
  const td = el("td", { class: classes.join(" "), "data-key": col.key, tabindex: v === null ? null : "0" });
  const text = el("span", { class: "v", text: fmt(v) });
  td.append(text);
  if (v !== null && marks && !r.baseline) {
    const place = marks.get(col.key).indexOf(Number(fmt(v)));
    if (place >= 0) {
      text.classList.add("rank" + (place + 1));
      td.append(el("span", { class: "sr", text: ` (${PLACE[place]})` }));
    }
  }
  const ci = col.key.startsWith("graph.") ? null : (r.ci || {})[col.key];
  if (v !== null && ci) {
    td.append(el("span", { class: "ci", role: "tooltip", text: `95% CI ${fmt(ci[0])}–${fmt(ci[1])}` }));
  }
  void pairs;
  return td;
}

function sortRows(rows) {
  const { key, dir } = state.sort;
  return [...rows].sort((a, b) => {
    const x = figure(a.row, key);
    const y = figure(b.row, key);
    if (x === null && y === null) return a.rank - b.rank;
    if (x === null) return 1;
    if (y === null) return -1;
    return dir * (x - y) || a.rank - b.rank;
  });
}

function renderRow(r, cols, marks) {
  const tr = el("tr", { "data-submission": r.submission });
  const name = (r.model && r.model.name) || r.submission;
  const cell = el("td", { class: "model" });
  if (!r.baseline) {
    const box = el("input", { type: "checkbox", "aria-label": `Select ${name} for comparison`, value: r.submission });
    box.checked = state.selected.includes(r.submission);
    box.addEventListener("change", () => {
      state.selected = state.selected.filter((s) => s !== r.submission);
      if (box.checked) state.selected.push(r.submission);
      while (state.selected.length > 2) state.selected.shift();
      renderBoard();
    });
    cell.append(box, " ");
  }
  cell.append(el("a", { href: `#/submission/${encodeURIComponent(r.submission)}`, text: name + (r.baseline ? " †" : "") }));
  cell.append(el("br"), el("span", { class: "team", text: r.team }));
  tr.append(cell);
  for (const col of cols) tr.append(figureCell(r, col, marks));
  return tr;
}

function boardQuery(extra = {}) {
  const p = new URLSearchParams();
  p.set("split", document.getElementById("f-split").value);
  const d = document.getElementById("f-domain").value;
  const h = document.getElementById("f-horizon").value;
  if (d) p.set("domain", d);
  if (h) p.set("horizon", h);
  for (const [k, v] of Object.entries(extra)) p.set(k, v);
  return p.toString();
}

function renderBoard() {
  const board = state.board;
  if (!board) return;
  const cols = columns(document.getElementById("f-graph").checked);
  renderHead(cols);
  const models = board.rows.filter((r) => !r.baseline);
  const baselines = board.rows.filter((r) => r.baseline);
  const marks = podium(models, cols);
  document.getElementById("models").replaceChildren(...sortRows(models).map((r) => renderRow(r, cols, marks)));
  document.getElementById("baselines").replaceChildren(...sortRows(baselines).map((r) => renderRow(r, cols, null)));
  document.getElementById("board-caption").textContent =
    `${board.benchmark} ${board.version} · split ${board.split} · ${models.length} models, ${baselines.length} baselines · metric fingerprint ${board.fingerprint.slice(0, 12)}`;
  const compare = document.getElementById("compare-button");
  compare.disabled = state.selected.length !== 2;
  for (const f of ["csv", "md", "latex"]) {
    const a = document.getElementById("export-" + f);
    a.href = `${API}/benchmarks/${encodeURIComponent(board.benchmark)}/leaderboard?${boardQuery({ format: f })}`;
    a.setAttribute("download", `${board.benchmark}-${board.split}.${f === "latex" ? "tex" : f}`);
  }
  const filtered = document.getElementById("f-domain").value || document.getElementById("f-horizon").value;
  if (board.split === "eval" && filtered) {
    status("Domain and horizon breakdowns of the evaluation split show the baselines only: a team's exact figures over part of a cell would let two of its submissions single out one item's score.");
  } else {
    status(board.rows.length ? "" : "No public submissions for this split and filter yet.");
  }
}

async function loadBoard() {
  if (!state.benchmark) return;
  status("Loading…");
  try {
    state.board = await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/leaderboard?${boardQuery()}`);
    renderBoard();
  } catch (e) {
    state.board = null;
    status(`The leaderboard could not be loaded: ${e.message}`);
  }
}

function bar(label, value, ci) {
  const wrap = el("div", { class: "bar", role: "img", "aria-label": `${label}: ${fmt(value)}${ci ? `, 95% CI ${fmt(ci[0])} to ${fmt(ci[1])}` : ""}` });
  if (value !== null) wrap.append(el("span", { class: "fill", style: { width: `${Math.max(0, Math.min(100, value))}%` } }));
  if (ci) wrap.append(el("span", { class: "whisker", style: { left: `${ci[0]}%`, width: `${Math.max(0.5, ci[1] - ci[0])}%` } }));
  return [el("span", { text: label }), wrap, el("span", { class: "value", text: ci ? `${fmt(value)} [${fmt(ci[0])}, ${fmt(ci[1])}]` : fmt(value) })];
}

async function showSubmission(id) {
  const meta = document.getElementById("submission-meta");
  meta.replaceChildren();
  document.getElementById("submission-cells").replaceChildren();
  document.getElementById("submission-graph").replaceChildren();
  document.querySelector("#submission-counts tbody").replaceChildren();
  let view;
  try {
    view = await getJSON(`/submissions/${encodeURIComponent(id)}`);
  } catch (e) {
    document.getElementById("submission-title").textContent = `Submission ${id}: ${e.message}`;
    return;
  }
  let ci = {};
  try {
    const board = await getJSON(`/benchmarks/${encodeURIComponent(view.benchmark)}/leaderboard?split=${view.split}&version=${encodeURIComponent(view.version)}`);
    const row = board.rows.find((r) => r.submission === id);
    if (row) ci = row.ci;
  } catch (_) { /* intervals are shown when the submission is on the board */ }
  const model = view.model || {};
  document.getElementById("submission-title").textContent = `${model.name || id}${view.baseline ? " (baseline)" : ""}`;
  const facts = [
    ["Team", view.team], ["Submission", view.id], ["Benchmark", `${view.benchmark} ${view.version}`],
    ["Split", view.split], ["Submitted", view.created_at], ["Coordinates", view.coord_mode],
    ["Parameters", model.params], ["Kind", model.kind], ["Description", model.description], ["URL", model.url],
    ["Metrics", view.metrics], ["Metric fingerprint", view.fingerprint],
  ];
  for (const [k, v] of facts) {
    if (v === undefined || v === null || v === "") continue;
    meta.append(el("dt", { text: k }), el("dd", { text: String(v) }));
  }
  const cells = document.getElementById("submission-cells");
  for (const key of FIGURES) {
    const v = figure(view.row, key);
    if (v === null) continue;
    cells.append(...bar(LABELS[key] || key, v, ci[key]));
  }
  const graph = document.getElementById("submission-graph");
  const g = view.row.graph || {};
  graph.append(el("span", { text: "items with a trace" }), el("span"), el("span", { class: "value", text: String(g.items ?? 0) }));
  for (const k of GRAPH) {
    if (typeof g[k] === "number") graph.append(...bar(k, g[k], null));
  }
  const tbody = document.querySelector("#submission-counts tbody");
  for (const [cell, c] of Object.entries(view.row.counts || {})) {
    tbody.append(el("tr", {}, el("th", { scope: "row", text: LABELS[cell] || cell }),
      el("td", { class: "num", text: String(c.items) }), el("td", { class: "num", text: String(c.missing) }),
      el("td", { class: "num", text: String(c.unparsed) })));
  }
}

async function showCompare(a, b) {
  const thead = document.querySelector("#compare thead");
  const tbody = document.querySelector("#compare tbody");
  thead.replaceChildren();
  tbody.replaceChildren();
  const title = document.getElementById("compare-title");
  let cmp;
  let names;
  try {
    [cmp, ...names] = await Promise.all([
      getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/compare?a=${encodeURIComponent(a)}&b=${encodeURIComponent(b)}`),
      getJSON(`/submissions/${encodeURIComponent(a)}`), getJSON(`/submissions/${encodeURIComponent(b)}`),
    ]);
  } catch (e) {
    title.textContent = `Compare: ${e.message}`;
    return;
  }
  const [na, nb] = names.map((v) => (v.model && v.model.name) || v.id);
  title.textContent = `Compare: A = ${na}, B = ${nb}`;
  thead.append(el("tr", {}, el("th", { scope: "col", text: "Figure" }), el("th", { scope: "col", text: `A: ${na}` }),
    el("th", { scope: "col", text: `B: ${nb}` }), el("th", { scope: "col", text: "Δ (A − B)" }), el("th", { scope: "col", text: "p" })));
  for (const key of FIGURES) {
    const f = cmp.figures[key];
    if (!f) continue;
    const delta = el("td", { class: `num ${f.delta > 0 ? "up" : f.delta < 0 ? "down" : ""} ${f.significant ? "sig" : ""}`, text: `${f.delta > 0 ? "+" : ""}${fmt(f.delta)}${f.significant ? " ★" : ""}` });
    if (f.significant) delta.append(el("span", { class: "sr", text: " (significant, p < 0.05)" }));
    tbody.append(el("tr", { "data-key": key, "data-significant": String(f.significant) },
      el("th", { scope: "row", text: LABELS[key] || key }), el("td", { class: "num", text: fmt(f.a) }),
      el("td", { class: "num", text: fmt(f.b) }), delta, el("td", { class: "num", text: f.p_value.toFixed(3) })));
  }
}

function route() {
  const hash = location.hash.replace(/^#\/?/, "");
  const parts = hash.split("/").map(decodeURIComponent);
  const views = { board: "board-view", submission: "submission-view", compare: "compare-view" };
  let which = "board";
  if (parts[0] === "submission" && parts[1]) which = "submission";
  if (parts[0] === "compare" && parts[1] && parts[2]) which = "compare";
  for (const [k, id] of Object.entries(views)) document.getElementById(id).hidden = k !== which;
  if (which === "submission") showSubmission(parts[1]);
  else if (which === "compare") showCompare(parts[1], parts[2]);
  else loadBoard();
}

async function start() {
  for (const id of ["f-split", "f-domain", "f-horizon"]) {
    document.getElementById(id).addEventListener("change", () => { state.selected = []; loadBoard(); });
  }
  document.getElementById("f-graph").addEventListener("change", renderBoard);
  document.getElementById("compare-button").addEventListener("click", () => {
    if (state.selected.length === 2) location.hash = `#/compare/${state.selected.map(encodeURIComponent).join("/")}`;
  });
  const select = document.getElementById("f-benchmark");
  select.addEventListener("change", () => { state.benchmark = select.value; state.selected = []; loadBoard(); });
  window.addEventListener("hashchange", route);
  try {
    const list = await getJSON("/benchmarks");
    const ids = [...new Set(list.benchmarks.map((b) => b.id))];
    for (const id of ids) select.append(el("option", { value: id, text: id }));
    state.benchmark = ids[0] || null;
    // The version the board shows: the current one (an import waits for `benchmark promote`).
    const b = list.benchmarks.find((x) => x.id === state.benchmark && x.current)
      || list.benchmarks.find((x) => x.id === state.benchmark);
    if (b) {
      // The heading already says ChronoGraphBench: "ChronoGraphBench demo" is shown as "demo".
      const name = b.name.replace(/^ChronoGraphBench\b\s*/, "");
      document.getElementById("benchmark-name").textContent = `${name} ${b.version}`.trim();
      document.title = `${b.name} ${b.version} leaderboard`;
    }
    if (!state.benchmark) status("No benchmark is loaded yet.");
  } catch (e) {
    status(`The benchmarks could not be loaded: ${e.message}`);
  }
  route();
}

start();
