// The leaderboard page: reads only the JSON API under /api/v1 and renders its views by the
// URL's hash: the board (#/), a submission (#/submission/ID), one item of a team's own sft or rl
// submission (#/submission/ID/item/ITEM), a comparison (#/compare/A/B) and a model's prompt
// styles side by side (#/ablation/TEAM/MODEL). A team's token, pasted into "Your team", is kept
// in the tab's session storage only and sent to the routes of the team's own view. No build
// step, no dependencies. Text from the server goes in through textContent only, never as HTML.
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

// A comparison's p-value, or on eval (where the server publishes only the mark) which side of
// 0.05 it is on.
function pText(f) {
  if (typeof f.p_value === "number") return `p = ${f.p_value.toFixed(3)}`;
  return f.significant ? "p < 0.05" : "p ≥ 0.05";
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

// The team's token: in this tab's session storage only (gone when the tab closes), never in
// local storage, a cookie or the URL.
const TOKEN_KEY = "chronograph.token";
function teamToken() {
  try { return sessionStorage.getItem(TOKEN_KEY); } catch (_) { return null; }
}

// GET a JSON route; with `auth`, the team's token goes with it when there is one.
async function getJSON(path, auth = false) {
  const headers = { accept: "application/json" };
  const t = auth ? teamToken() : null;
  if (t) headers.authorization = `Bearer ${t}`;
  const r = await fetch(API + path, { headers });
  const body = await r.json().catch(() => null);
  if (!r.ok) {
    const message = body && body.error ? body.error.message : r.statusText;
    const e = new Error(message);
    e.status = r.status;
    throw e;
  }
  return body;
}

// A link only for http(s) URLs; anything else is shown as text.
function link(text) {
  return /^https?:\/\//i.test(text) ? el("a", { href: text, rel: "noopener noreferrer", text }) : document.createTextNode(text);
}

const state = {
  benchmark: null,
  board: null,
  sort: { key: "overall", dir: -1 },
  selected: [],
  ablations: new Set(),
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
    if (x === null && y === null) return (a.rank ?? 0) - (b.rank ?? 0);
    if (x === null) return 1;
    if (y === null) return -1;
    return dir * (x - y) || (a.rank ?? 0) - (b.rank ?? 0);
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
  const style = r.model && r.model.prompt_style;
  cell.append(el("br"), el("span", { class: "team", text: style ? `${r.team} · ${style}` : r.team }));
  if (!r.baseline && state.ablations.has(`${r.team}\u0000${name}`)) {
    cell.append(" ", el("a", { class: "ablation-link", href: `#/ablation/${encodeURIComponent(r.team)}/${encodeURIComponent(name)}`,
      text: "by prompt style", "aria-label": `${name}: its submissions side by side by prompt style` }));
  }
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
  for (const [id, name] of [["f-style", "prompt_style"], ["f-frames", "frames_protocol"], ["f-effort", "reasoning_effort"]]) {
    const v = document.getElementById(id).value;
    if (v) p.set(name, v);
  }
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
  // Models with two or more public rows of different prompt styles get an ablation link.
  const styles = new Map();
  for (const r of models) {
    const k = `${r.team}\u0000${r.model && r.model.name}`;
    if (!styles.has(k)) styles.set(k, new Set());
    styles.get(k).add((r.model && r.model.prompt_style) || "");
  }
  state.ablations = new Set([...styles].filter(([, v]) => v.size > 1).map(([k]) => k));
  // The run-condition filters offer every value seen on this benchmark's boards.
  for (const [id, field] of [["f-style", "prompt_style"], ["f-frames", "frames_protocol"], ["f-effort", "reasoning_effort"]]) {
    const select = document.getElementById(id);
    const have = new Set([...select.options].map((o) => o.value));
    for (const r of models) {
      const v = r.model && r.model[field];
      if (v && !have.has(v)) { select.append(el("option", { value: v, text: v })); have.add(v); }
    }
  }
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

// The eval split's challenge phase (docs/server.md § Phases): which part of the split the
// board's figures are over and until when, and after a reveal, the final ranking over the
// private part. A standing benchmark (no phases) shows nothing here.
function dateText(t) {
  const d = new Date(t);
  return Number.isNaN(d.getTime()) ? t : d.toISOString().slice(0, 16).replace("T", " ") + " UTC";
}

function phaseWords(p) {
  const window = p.closes_at ? `${dateText(p.opens_at)} to ${dateText(p.closes_at)}` : `from ${dateText(p.opens_at)}, never closes`;
  const share = Math.round(p.private_fraction * 100);
  const parts = [`Phase “${p.name}” (${p.state}, ${window}).`];
  if (p.state === "open" && p.part === "public") {
    parts.push(`Every eval figure on this board is over the public part of the split: ${100 - share}% of each Table 1 cell. The private part (${share}%) is scored when the phase closes, over each team's selected final submissions (up to ${p.finals}).`);
    if (!p.board_shown) parts.push("While it runs the board lists the baselines only; each team sees its own figures under “Your team”.");
    if (p.ladder_step) parts.push(`Scores are released by the Ladder: only when a team beats its best by more than ${p.ladder_step} points, rounded to that step.`);
  } else if (p.state === "open") {
    parts.push("Every eval figure is over the whole split.");
  } else if (p.state === "upcoming") {
    parts.push("It takes eval submissions from its opening.");
  } else if (p.revealed) {
    parts.push(`It has closed and its private part (${share}% of each cell) is revealed: the final ranking below is over the private part; the board above is over every eval item.`);
  } else {
    parts.push("It has closed.");
  }
  return parts.join(" ");
}

async function loadPhase(split) {
  const section = document.getElementById("phase");
  const wrap = document.getElementById("final-wrap");
  section.hidden = true;
  wrap.hidden = true;
  if (split !== "eval") return;
  let phases;
  try {
    phases = (await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/phases`)).phases || [];
  } catch (_) {
    return;
  }
  // The phase that is running; else the last one that has closed; else the next to open.
  const phase = phases.find((p) => p.state === "open")
    || [...phases].reverse().find((p) => p.state === "closed")
    || phases.find((p) => p.state === "upcoming");
  if (!phase) return;
  document.getElementById("phase-title").textContent = `Challenge phase: ${phase.name}`;
  document.getElementById("phase-text").textContent = phaseWords(phase);
  section.hidden = false;
  if (!phase.revealed) return;
  let ranking;
  try {
    ranking = await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/phases/${encodeURIComponent(phase.name)}/final`);
  } catch (_) {
    return;
  }
  const rows = ranking.rows.map((r) => el("tr", { "data-submission": r.submission },
    el("td", { class: "num", text: r.rank ? String(r.rank) : "†" }),
    el("td", { class: "model" }, el("a", { href: `#/submission/${encodeURIComponent(r.submission)}`, text: (r.model && r.model.name) || r.submission }),
      el("br"), el("span", { class: "team", text: r.team })),
    ...["understanding", "history", "static", "overall"].map((k) => el("td", { class: "num", "data-key": k, text: fmt(figure(r.row, k)) })),
    el("td", { text: r.baseline ? "baseline" : r.selected ? "selected" : "by default" })));
  document.getElementById("final-rows").replaceChildren(...rows);
  document.getElementById("final-caption").textContent =
    `Final ranking of phase ${phase.name}: each team's best final submission over the private part (${ranking.items.length} eval items)`;
  wrap.hidden = false;
}

async function loadBoard() {
  if (!state.benchmark) return;
  status("Loading…");
  const split = document.getElementById("f-split").value;
  try {
    state.board = await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/leaderboard?${boardQuery()}`);
    renderBoard();
  } catch (e) {
    state.board = null;
    status(`The leaderboard could not be loaded: ${e.message}`);
  }
  await loadPhase(split);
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
  document.getElementById("submission-items").hidden = true;
  let view;
  try {
    try {
      view = await getJSON(`/submissions/${encodeURIComponent(id)}`, true);
    } catch (e) {
      // A token the server no longer knows must not hide a public submission.
      if (e.status !== 401 || !teamToken()) throw e;
      view = await getJSON(`/submissions/${encodeURIComponent(id)}`);
    }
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
    ["Prompt style", model.prompt_style], ["Prompt version", model.prompt_version],
    ["Frames", model.frames_protocol], ["Reasoning effort", model.reasoning_effort],
    ["Base model", model.base_model], ["Paper", model.paper_url], ["Code", model.code_url], ["Notes", model.notes],
    ["Metrics", view.metrics], ["Metric fingerprint", view.fingerprint],
  ];
  for (const [k, v] of facts) {
    if (v === undefined || v === null || v === "") continue;
    const dd = ["URL", "Paper", "Code"].includes(k) ? el("dd", {}, link(String(v))) : el("dd", { text: String(v) });
    meta.append(el("dt", { text: k }), dd);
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
  document.getElementById("submission-graph-note").hidden = !(view.split === "eval" && !view.baseline);
  const tbody = document.querySelector("#submission-counts tbody");
  for (const [cell, c] of Object.entries(view.row.counts || {})) {
    tbody.append(el("tr", {}, el("th", { scope: "row", text: LABELS[cell] || cell }),
      el("td", { class: "num", text: String(c.items) }), el("td", { class: "num", text: String(c.missing) }),
      el("td", { class: "num", text: String(c.unparsed) })));
  }
  if (Array.isArray(view.items)) showItems(view);
}

// The per-item table of a team's own sft or rl submission: sortable by any score, filtered by
// cell, by what was read, and by component (items where it applies).
const ITEM_COLUMNS = ["answer", "reward", "format", "graph", "node_f1", "edge_f1", "node_state", "state_count", "transitions", "actions", "center", "motion", "evidence"];
const itemState = { view: null, sort: { key: "answer", dir: 1 } };

function itemValue(r, key) {
  if (["answer", "reward", "format", "graph"].includes(key)) return typeof r[key] === "number" ? r[key] : null;
  const c = r.components || {};
  return typeof c[key] === "number" ? c[key] : null;
}

function showItems(view) {
  itemState.view = view;
  const section = document.getElementById("submission-items");
  section.hidden = false;
  const cell = document.getElementById("i-cell");
  const keys = [...new Set(view.items.map((r) => `${r.setting}.${r.category}`))].sort();
  cell.replaceChildren(el("option", { value: "", text: "all" }), ...keys.map((k) => el("option", { value: k, text: LABELS[k] || k })));
  renderItems();
}

function renderItems() {
  const view = itemState.view;
  if (!view) return;
  const cell = document.getElementById("i-cell").value;
  const read = document.getElementById("i-read").value;
  const component = document.getElementById("i-component").value;
  let rows = view.items.filter((r) => (!cell || `${r.setting}.${r.category}` === cell)
    && (read === "" || (read === "unparsed" && !r.parsed && !r.missing) || (read === "missing" && r.missing) || (read === "wrong" && r.parsed && r.answer < 1))
    && (!component || itemValue(r, component) !== null));
  const { key, dir } = itemState.sort;
  rows = rows.sort((a, b) => {
    const x = itemValue(a, key);
    const y = itemValue(b, key);
    if (x === null && y === null) return 0;
    if (x === null) return 1;
    if (y === null) return -1;
    return dir * (x - y) || (a.item < b.item ? -1 : 1);
  });
  const shown = component ? ["answer", "reward", component] : ["answer", "reward", "format", "graph"];
  const thead = document.querySelector("#items thead");
  const head = el("tr", {}, el("th", { scope: "col", text: "Item" }), el("th", { scope: "col", text: "Cell" }),
    el("th", { scope: "col", text: "Template" }), el("th", { scope: "col", text: "Read" }), el("th", { scope: "col", text: "Reference" }));
  for (const k of shown) {
    const b = el("button", { type: "button", class: "sort", text: k.replace("_", " "), "aria-label": `Sort items by ${k}` });
    b.addEventListener("click", () => {
      itemState.sort = itemState.sort.key === k ? { key: k, dir: -itemState.sort.dir } : { key: k, dir: 1 };
      renderItems();
    });
    head.append(el("th", { scope: "col", "aria-sort": key === k ? (dir < 0 ? "descending" : "ascending") : "none" }, b));
  }
  head.append(el("th", { scope: "col", text: "Why not read" }));
  thead.replaceChildren(head);
  const limit = 500;
  const tbody = document.querySelector("#items tbody");
  tbody.replaceChildren(...rows.slice(0, limit).map((r) => {
    const tr = el("tr", { "data-item": r.item });
    tr.append(el("td", {}, el("a", { href: `#/submission/${encodeURIComponent(view.id)}/item/${encodeURIComponent(r.item)}`, text: r.item })));
    tr.append(el("td", { text: LABELS[`${r.setting}.${r.category}`] || `${r.setting}.${r.category}` }));
    tr.append(el("td", { text: r.template }));
    tr.append(el("td", { text: answerText(r.extracted) }));
    tr.append(el("td", { text: answerText(r.reference_answer) }));
    for (const k of shown) tr.append(el("td", { class: "num", text: score3(itemValue(r, k)) }));
    tr.append(el("td", { class: "reason", text: r.reason || "" }));
    return tr;
  }));
  document.getElementById("items-caption").textContent =
    `${rows.length} of ${view.items.length} items${rows.length > limit ? `, the first ${limit} shown` : ""}; sorted by ${key} ${dir < 0 ? "descending" : "ascending"}`;
}

function score3(x) {
  return x === null || x === undefined ? "–" : x.toFixed(3);
}

function answerText(v) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "string") return v;
  if (Array.isArray(v)) return `(${v.map((x) => (typeof x === "number" ? +x.toFixed(3) : x)).join(", ")})`;
  const box = v.box2d || v.box3d;
  if (box) return `${v.box2d ? "2D" : "3D"} box ${answerText(box.min)}–${answerText(box.max)}`;
  return JSON.stringify(v);
}

// SVG elements, styled by class (the CSP allows no style attributes; classes are in style.css).
const SVG = "http://www.w3.org/2000/svg";
function svg(tag, attrs = {}, text = null) {
  const e = document.createElementNS(SVG, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== null && v !== undefined) e.setAttribute(k, String(v));
  if (text !== null) e.textContent = text;
  return e;
}

// One item of a team's own sft or rl submission: the question, the frames with the target and
// the predicted point, both answers, the component scores, and the predicted ChronoGraph drawn
// against the reference.
async function showItem(id, itemId) {
  const root = document.getElementById("item-body");
  root.replaceChildren();
  const title = document.getElementById("item-title");
  title.textContent = `Item ${itemId}`;
  document.getElementById("item-back").href = `#/submission/${encodeURIComponent(id)}`;
  if (!teamToken()) {
    root.append(el("p", { text: "The item view is your team's own: paste your token under “Your team” on the leaderboard first." }));
    return;
  }
  let view, item, prompt;
  try {
    view = await getJSON(`/submissions/${encodeURIComponent(id)}/items/${encodeURIComponent(itemId)}`, true);
    const q = `version=${encodeURIComponent(view.version)}`;
    const base = `/benchmarks/${encodeURIComponent(view.benchmark)}/items/${encodeURIComponent(itemId)}`;
    [item, prompt] = await Promise.all([getJSON(`${base}?${q}`), getJSON(`${base}/prompt?${q}`)]);
  } catch (e) {
    root.append(el("p", { text: `The item could not be loaded: ${e.message}` }));
    return;
  }
  const r = view.record;
  title.textContent = `Item ${itemId} · ${LABELS[`${r.setting}.${r.category}`] || r.category}`;
  const facts = el("dl", { class: "meta" });
  for (const [k, v] of [["Template", r.template], ["Domain", r.domain], ["Horizon", r.horizon], ["Split", item.split]]) {
    facts.append(el("dt", { text: k }), el("dd", { text: String(v) }));
  }
  root.append(facts, el("h3", { text: "Question" }), el("p", { class: "question", text: item.question }));
  if (Array.isArray(item.choices)) {
    const list = el("ol", { class: "choices", type: "A" });
    item.choices.forEach((c, i) => {
      const letter = "ABCD"[i];
      const marks = [letter === r.reference_answer ? "reference" : null, letter === r.extracted ? "predicted" : null].filter(Boolean);
      list.append(el("li", { class: marks.join(" "), "data-letter": letter },
        c, marks.length ? el("span", { class: "mark", text: ` (${marks.join(", ")})` }) : ""));
    });
    root.append(list);
  }
  root.append(frames(prompt, item, r));
  const answers = el("dl", { class: "meta" });
  answers.append(el("dt", { text: "Predicted answer" }), el("dd", { text: answerText(r.extracted) }),
    el("dt", { text: "Reference answer" }), el("dd", { text: answerText(r.reference_answer) }));
  if (r.reason) answers.append(el("dt", { text: "Why not read" }), el("dd", { text: r.reason }));
  root.append(el("h3", { text: "Answers" }), answers);
  const scores = el("div", { class: "bars", id: "item-scores" });
  for (const k of ["answer", "reward", "format", "graph"]) {
    if (typeof r[k] === "number") scores.append(...bar(k, r[k] * 100, null));
  }
  for (const [k, v] of Object.entries(r.components || {})) {
    if (typeof v === "number") scores.append(...bar(k, v * 100, null));
  }
  root.append(el("h3", { text: "Scores (×100)" }), scores);
  const reference = item.reference && item.reference.trace;
  root.append(el("h3", { text: "ChronoGraph: predicted against reference" }));
  if (!reference) {
    root.append(el("p", { text: "This item has no reference trace." }));
  } else if (!view.trace) {
    root.append(el("p", { text: "The prediction has no graph trace the score could read (no <graph> block, or its JSON has no states)." }));
    root.append(traceDrawing(reference, null));
  } else {
    root.append(traceDrawing(reference, view.trace), centresDrawing(reference, view.trace));
  }
  if (view.prediction) {
    const raw = view.prediction.output !== undefined ? view.prediction.output : JSON.stringify(view.prediction, null, 2);
    root.append(el("h3", { text: "The prediction as submitted" }), el("pre", { class: "raw", text: raw }));
  }
}

// The frames (or the image) the item shows, with the grounding target and the predicted point.
function frames(prompt, item, r) {
  const wrap = el("div", { class: "frames", id: "item-frames" });
  const media = (prompt.media || []).filter((m) => m.url);
  const grounding = item.target && item.target.box2d ? item.target.box2d : null;
  media.forEach((m, i) => {
    const fig = el("figure", { class: "frame" });
    const img = el("img", { src: m.url, alt: `${m.kind || "frame"} ${i + 1} of item ${item.id}`, loading: "lazy" });
    fig.append(img);
    const last = i === media.length - 1;
    if (grounding && last) {
      const over = svg("svg", { class: "overlay", viewBox: "0 0 1 1", preserveAspectRatio: "none", role: "img",
        "aria-label": "Grounding target (box) and predicted point" });
      const [x0, y0] = grounding.min;
      const [x1, y1] = grounding.max;
      over.append(svg("rect", { class: "target", x: x0, y: y0, width: x1 - x0, height: y1 - y0 }));
      const p = point(r.extracted);
      if (p) over.append(svg("circle", { class: "predicted-point", cx: p[0], cy: p[1], r: 0.015 }));
      fig.append(over);
    }
    fig.append(el("figcaption", { text: m.kind === "image" || media.length === 1 ? "image" : `frame ${i + 1}` }));
    wrap.append(fig);
  });
  return wrap;
}

// The predicted point in [0, 1]² from the numbers read (a point, or a box's centre); the
// submission's coordinates are assumed norm01 here, as the default.
function point(nums) {
  if (!Array.isArray(nums)) return null;
  if (nums.length === 4) return [(nums[0] + nums[2]) / 2, (nums[1] + nums[3]) / 2];
  if (nums.length >= 2 && nums[0] <= 1.5 && nums[1] <= 1.5) return [nums[0], nums[1]];
  return null;
}

// The states over time: the reference's in the top row, the predicted state aligned with each
// below it (an unaligned predicted state after them); nodes marked matched or unmatched as the
// graph score matched them, edges listed under the nodes, actions between the states.
function traceDrawing(reference, matching) {
  const states = reference.states || [];
  const predicted = matching ? matching.predicted.states || [] : [];
  const alignment = matching ? matching.alignment || [] : [];
  const used = new Set(alignment.filter(Boolean).map((a) => a.predicted));
  const extra = predicted.map((_, i) => i).filter((i) => !used.has(i));
  const columns = states.length + extra.length;
  const lines = (st) => (st ? st.nodes.length + (st.edges || []).length : 0);
  const rowLines = Math.max(1, ...states.map(lines), ...predicted.map(lines));
  const W = 330, GAP = 44, LINE = 16, H = 34 + rowLines * LINE;
  const drawing = svg("svg", { class: "trace", id: "trace-drawing", role: "img", width: columns * (W + GAP) + 90, height: 2 * H + 70,
    "aria-label": `The reference trace (${states.length} states) and the predicted one (${predicted.length} states)` });
  drawing.append(svg("text", { class: "row-label", x: 4, y: 28 }, "reference"), svg("text", { class: "row-label", x: 4, y: H + 68 }, "predicted"));
  const box = (st, x, y, kind, matchedNodes, aligned) => {
    const g = svg("g", { class: `state ${kind}${aligned === false ? " unaligned" : ""}` });
    g.append(svg("rect", { class: "state-box", x, y, width: W, height: H, rx: 6 }));
    g.append(svg("text", { class: "state-title", x: x + 8, y: y + 16 }, `${kind === "ref" ? "G" : "Ĝ"}${st.index}: ${st.description}`.slice(0, 48)));
    let ly = y + 34;
    st.nodes.forEach((n, k) => {
      const matched = matchedNodes.has(k);
      g.append(svg("circle", { class: `node ${matched ? "matched" : "unmatched"}`, cx: x + 12, cy: ly - 4, r: 5, "data-node": n.name }));
      const c = n.center ? ` @(${n.center.map((v) => +v.toFixed(2)).join(", ")})` : "";
      g.append(svg("text", { class: "node-label", x: x + 22, y: ly }, `${n.name}: ${n.state}${c}`.slice(0, 52)));
      ly += LINE;
    });
    for (const e of st.edges || []) {
      g.append(svg("text", { class: "edge-label", x: x + 12, y: ly }, `${e.source} —${e.relation}→ ${e.target}`.slice(0, 52)));
      ly += LINE;
    }
    return g;
  };
  const x = (j) => 80 + j * (W + GAP);
  states.forEach((st, j) => {
    const a = alignment[j];
    const refMatched = new Set(a ? a.nodes.map((p) => p[1]) : []);
    drawing.append(box(st, x(j), 10, "ref", refMatched, matching ? Boolean(a) : null));
    if (a && predicted[a.predicted]) {
      const predMatched = new Set(a.nodes.map((p) => p[0]));
      drawing.append(box(predicted[a.predicted], x(j), H + 50, "pred", predMatched, true));
      drawing.append(svg("line", { class: "align", x1: x(j) + W / 2, y1: 10 + H, x2: x(j) + W / 2, y2: H + 50 }));
    }
  });
  extra.forEach((i, k) => drawing.append(box(predicted[i], x(states.length + k), H + 50, "pred", new Set(), false)));
  const arrows = (actions, y, kind) => {
    (actions || []).forEach((a, k) => {
      if (k >= columns - 1) return;
      const x1 = x(k) + W, x2 = x(k + 1);
      drawing.append(svg("line", { class: `action ${kind}`, x1, y1: y, x2: x2 - 4, y2: y }));
      drawing.append(svg("text", { class: "action-label", x: x1 + 2, y: y - 4 }, `${a.verb}`.slice(0, 8)));
    });
  };
  arrows(reference.actions, 10 + H / 2, "ref");
  if (matching) arrows(matching.predicted.actions, H + 50 + H / 2, "pred");
  const wrap = el("div", { class: "scroll trace-wrap", tabindex: "0", role: "region", "aria-label": "The trace drawing, scrolls sideways" });
  wrap.append(drawing);
  const legend = el("p", { class: "legend" });
  legend.append(el("span", { class: "key matched", text: "●" }), " matched node  ", el("span", { class: "key unmatched", text: "●" }),
    " unmatched node; each predicted state is drawn under the reference state it was aligned with; arrows are actions.");
  return el("div", {}, wrap, legend);
}

// Node centres in the image plane (u, v): the reference's as rings, the matched predicted ones
// as dots joined to theirs, and each reference node's motion from state to state as a path.
function centresDrawing(reference, matching) {
  const S = 320;
  const plot = svg("svg", { class: "centres", id: "centres-drawing", width: S, height: S, viewBox: `-0.05 -0.05 1.1 1.1`, role: "img",
    "aria-label": "Node centres: reference rings, predicted dots, reference motions as paths" });
  plot.append(svg("rect", { class: "plane", x: 0, y: 0, width: 1, height: 1 }));
  const paths = new Map();
  (reference.states || []).forEach((st, j) => {
    const a = (matching.alignment || [])[j];
    const pred = a ? matching.predicted.states[a.predicted] : null;
    const pairs = new Map(a ? a.nodes.map((p) => [p[1], p[0]]) : []);
    st.nodes.forEach((n, k) => {
      if (!n.center) return;
      const [u, v] = n.center;
      if (!paths.has(n.name)) paths.set(n.name, []);
      paths.get(n.name).push([u, v]);
      plot.append(svg("circle", { class: "ref-centre", cx: u, cy: v, r: 0.018 }));
      const pk = pairs.get(k);
      const pn = pred && pk !== undefined ? pred.nodes[pk] : null;
      if (pn && pn.center) {
        plot.append(svg("line", { class: "centre-error", x1: u, y1: v, x2: pn.center[0], y2: pn.center[1] }));
        plot.append(svg("circle", { class: "pred-centre", cx: pn.center[0], cy: pn.center[1], r: 0.012 }));
      }
    });
  });
  for (const pts of paths.values()) {
    if (pts.length > 1) plot.append(svg("polyline", { class: "motion", points: pts.map((p) => p.join(",")).join(" ") }));
  }
  return el("figure", { class: "centres-figure" }, plot, el("figcaption", { text: "Centres (u, v): reference ○, predicted ●, reference motion —" }));
}

// One model's submissions side by side by prompt style (the paper's Table 3): the board's
// public rows of one team and model name, with Δ and a paired-bootstrap p against `direct`.
async function showAblation(team, model) {
  const title = document.getElementById("ablation-title");
  const thead = document.querySelector("#ablation thead");
  const tbody = document.querySelector("#ablation tbody");
  thead.replaceChildren();
  tbody.replaceChildren();
  title.textContent = `${model} (${team}) by prompt style`;
  // The unfiltered board of the split shown: a run-condition filter would hide the other styles.
  const split = (state.board && state.board.split) || "eval";
  let board;
  try {
    board = await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/leaderboard?split=${encodeURIComponent(split)}`);
  } catch (e) {
    title.textContent = `Ablation: ${e.message}`;
    return;
  }
  const rows = board.rows.filter((r) => r.team === team && r.model && r.model.name === model);
  const order = ["direct", "think", "graph"];
  rows.sort((a, b) => {
    const ia = order.indexOf(a.model.prompt_style ?? ""), ib = order.indexOf(b.model.prompt_style ?? "");
    return (ia < 0 ? 9 : ia) - (ib < 0 ? 9 : ib) || a.rank - b.rank;
  });
  const base = rows.find((r) => r.model.prompt_style === "direct") || rows[0];
  const cols = columns(false);
  const head = el("tr", {}, el("th", { scope: "col", text: "Prompt style" }));
  for (const c of cols) head.append(el("th", { scope: "col", text: LABELS[c.key] || c.key }));
  thead.append(head);
  for (const r of rows) {
    let cmp = null;
    if (base && r !== base) {
      try {
        cmp = await getJSON(`/benchmarks/${encodeURIComponent(state.benchmark)}/compare?a=${encodeURIComponent(r.submission)}&b=${encodeURIComponent(base.submission)}`);
      } catch (_) { cmp = null; }
    }
    const tr = el("tr", { "data-submission": r.submission, "data-style": r.model.prompt_style || "" });
    tr.append(el("th", { scope: "row" }, el("a", { href: `#/submission/${encodeURIComponent(r.submission)}`, text: r.model.prompt_style || "(not recorded)" })));
    for (const c of cols) {
      const v = figure(r.row, c.key);
      const td = el("td", { class: "num", text: fmt(v) });
      const f = cmp && cmp.figures[c.key];
      if (f) {
        td.append(el("span", { class: `delta ${f.delta > 0 ? "up" : f.delta < 0 ? "down" : ""}`, text: ` ${f.delta > 0 ? "+" : ""}${fmt(f.delta)}${f.significant ? "★" : ""}` }));
        td.title = `Δ against ${base.model.prompt_style || "the first"}: ${pText(f)}`;
      }
      tr.append(td);
    }
    tbody.append(tr);
  }
  document.getElementById("ablation-note").textContent = rows.length < 2
    ? "This model has fewer than two public submissions on the board: record prompt_style on each run (model info) and make them public."
    : `Δ against ${base.model.prompt_style || "the first row"} in points; ★: p < 0.05, paired bootstrap over the same resamples.`;
}

// "Your team": the token, the quota of each split and the team's own submissions.
async function showTeam() {
  const out = document.getElementById("team-out");
  out.replaceChildren();
  const t = teamToken();
  document.getElementById("team-forget").hidden = !t;
  if (!t) {
    out.append(el("p", { text: "Paste your team's token to see your quota and your submissions, private ones included. It stays in this tab only." }));
    return;
  }
  try {
    const [me, page] = await Promise.all([getJSON("/teams/me", true), getJSON("/submissions?team=me&limit=20", true)]);
    out.append(el("p", { id: "team-name", text: `Team ${me.team}` }));
    const quotas = el("ul", { id: "team-quotas" });
    for (const q of me.quotas) {
      quotas.append(el("li", { "data-split": q.split, text: q.left_today === null || q.left_today === undefined
        ? `${q.split}: ${q.used_today} today, ${q.used_total} in all (no limit)`
        : `${q.split}: ${q.left_today} of ${q.per_day} left today (resets ${q.resets_at}), ${q.left_total} of ${q.total} left in all` }));
    }
    out.append(quotas);
    const list = el("ul", { id: "team-submissions" });
    const add = (subs) => {
      for (const v of subs) {
        list.append(el("li", {}, el("a", { href: `#/submission/${encodeURIComponent(v.id)}`, text: (v.model && v.model.name) || v.id }),
          ` · ${v.split} · overall ${fmt(v.row.overall)} · ${v.public ? "public" : "private"} · ${v.created_at}`));
      }
    };
    add(page.submissions);
    out.append(list);
    let cursor = page.next_cursor;
    if (cursor) {
      const more = el("button", { type: "button", text: "More submissions" });
      more.addEventListener("click", async () => {
        const next = await getJSON(`/submissions?team=me&limit=20&cursor=${encodeURIComponent(cursor)}`, true);
        add(next.submissions);
        cursor = next.next_cursor;
        if (!cursor) more.remove();
      });
      out.append(more);
    }
  } catch (e) {
    if (e.status === 401) {
      // A token the server refuses is not kept.
      try { sessionStorage.removeItem(TOKEN_KEY); } catch (_) { /* nothing kept */ }
      document.getElementById("team-forget").hidden = true;
      out.append(el("p", { text: "The server does not know this token; it was not kept." }));
    } else {
      out.append(el("p", { text: `Your team could not be loaded: ${e.message}` }));
    }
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
      el("td", { class: "num", text: fmt(f.b) }), delta, el("td", { class: "num", text: pText(f).replace(/^p = /, "").replace(/^p /, "") })));
  }
}

function route() {
  const hash = location.hash.replace(/^#\/?/, "");
  // A malformed escape in the hash is shown as it is, not thrown (a blank view).
  const decode = (p) => { try { return decodeURIComponent(p); } catch (_) { return p; } };
  const parts = hash.split("/").map(decode);
  const views = { board: "board-view", submission: "submission-view", item: "item-view", compare: "compare-view", ablation: "ablation-view" };
  let which = "board";
  if (parts[0] === "submission" && parts[1]) which = parts[2] === "item" && parts[3] ? "item" : "submission";
  if (parts[0] === "compare" && parts[1] && parts[2]) which = "compare";
  if (parts[0] === "ablation" && parts[1] && parts[2]) which = "ablation";
  for (const [k, id] of Object.entries(views)) document.getElementById(id).hidden = k !== which;
  if (which === "submission") showSubmission(parts[1]);
  else if (which === "item") showItem(parts[1], parts[3]);
  else if (which === "compare") showCompare(parts[1], parts[2]);
  else if (which === "ablation") showAblation(parts[1], parts[2]);
  else { loadBoard(); showTeam(); }
}

async function start() {
  for (const id of ["f-split", "f-domain", "f-horizon"]) {
    document.getElementById(id).addEventListener("change", () => { state.selected = []; loadBoard(); });
  }
  document.getElementById("f-graph").addEventListener("change", renderBoard);
  for (const id of ["f-style", "f-frames", "f-effort"]) {
    document.getElementById(id).addEventListener("change", () => { state.selected = []; loadBoard(); });
  }
  for (const id of ["i-cell", "i-read", "i-component"]) document.getElementById(id).addEventListener("change", renderItems);
  document.getElementById("team-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    const input = document.getElementById("team-token");
    const t = input.value.trim();
    input.value = "";
    try { if (t) sessionStorage.setItem(TOKEN_KEY, t); } catch (_) { /* storage refused: nothing kept */ }
    showTeam();
  });
  document.getElementById("team-forget").addEventListener("click", () => {
    try { sessionStorage.removeItem(TOKEN_KEY); } catch (_) { /* nothing kept */ }
    showTeam();
  });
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
