// UR5 Studio dashboard: catalog and launch, live run view, history and overlay, kinematics, scene.
import { api, ApiError } from "./api.js";
import { el, fmtNum, makeField, plainSchema, readFields } from "./forms.js";
import {
  PLOTS, PLOT_CONFIG, RUN_COLORS, extensionFor, layoutFor, overlayLayout, overlaySeries, tracesFor,
} from "./plots.js";

const $ = (sel) => document.querySelector(sel);
const FAMILIES = [
  { id: "regulation", title: "Regulation", section: "4.1" },
  { id: "tracking", title: "Trajectory tracking", section: "4.2" },
  { id: "cartesian", title: "Cartesian control", section: "4.3" },
];
const LIVE = new Set(["queued", "running"]);
const shortId = (id) => String(id).slice(0, 8);
const DASHBOARD_OUTPUT_RATE = 100; // [Hz] output grid of runs launched here
const NARROW = () => window.matchMedia("(max-width: 760px)").matches;

const state = {
  openapi: null,
  controllers: [],
  scenarios: [],
  controller: null,
  paramFields: [],
  simFields: [],
  plantFields: [],
  run: null, // {id, info, data, source, kind, duration}
  runsOffset: 0,
  runsLimit: 15,
  runsTotal: null,
  selected: new Map(), // id -> label, for the overlay
  dataCache: new Map(),
  scene: null,
  lastFk: null,
};

// ---------------------------------------------------------------- notices

function notify(message, kind = "error", title) {
  const box = el("div", { class: `notice ${kind}` });
  box.append(el("strong", { text: title || (kind === "error" ? "Something went wrong" : "Note") }));
  box.append(el("div", { text: message }));
  const close = el("button", { class: "close", type: "button", "aria-label": "Dismiss", text: "×" });
  close.addEventListener("click", () => box.remove());
  box.append(close);
  $("#notices").append(box);
  if (kind !== "error") setTimeout(() => box.remove(), 6000);
  while ($("#notices").children.length > 4) $("#notices").firstChild.remove();
}

function reportError(err, what) {
  const msg = err instanceof ApiError ? err.message : `${what || "The dashboard"}: ${err.message || err}`;
  notify(msg, "error");
}

// ---------------------------------------------------------------- tabs

const TAB_IDS = ["control", "runs", "kinematics", "scene"];

function showView(name, { focus = false, push = true } = {}) {
  if (!TAB_IDS.includes(name)) name = "control";
  for (const id of TAB_IDS) {
    const tab = $(`#tab-${id}`);
    const on = id === name;
    tab.setAttribute("aria-selected", String(on));
    tab.tabIndex = on ? 0 : -1;
    $(`#view-${id}`).hidden = !on;
  }
  if (focus) $(`#tab-${name}`).focus();
  if (push && location.hash !== `#${name}`) history.replaceState(null, "", `#${name}`);
  if (name === "runs") loadRuns();
  if (name === "scene") ensureScene();
  if (name === "control" && state.run) redrawLivePlot();
  if (name === "runs" && !$("#overlay-plot").hidden) window.Plotly?.Plots.resize($("#overlay-plot"));
}

function initTabs() {
  for (const id of TAB_IDS) {
    const tab = $(`#tab-${id}`);
    tab.addEventListener("click", () => showView(id));
    tab.addEventListener("keydown", (ev) => {
      const i = TAB_IDS.indexOf(id);
      if (ev.key === "ArrowRight") showView(TAB_IDS[(i + 1) % TAB_IDS.length], { focus: true });
      else if (ev.key === "ArrowLeft") showView(TAB_IDS[(i + TAB_IDS.length - 1) % TAB_IDS.length], { focus: true });
      else return;
      ev.preventDefault();
    });
  }
}

// ---------------------------------------------------------------- server status

async function checkHealth() {
  const box = $("#server-status");
  try {
    const h = await api.get("/api/health", "Checking the server");
    box.className = "server-status ok";
    box.querySelector(".label").textContent = `API online${h && h.version ? ` · v${h.version}` : ""}`;
  } catch (err) {
    box.className = "server-status bad";
    box.querySelector(".label").textContent = "API unreachable";
    notify(err.message, "error", "The API does not answer");
  }
}

// ---------------------------------------------------------------- OpenAPI (request schemas)

function resolveRef(schema) {
  return plainSchema(schema, state.openapi?.components ? { $defs: state.openapi.components.schemas } : null);
}

function runRequestSchema() {
  const post = state.openapi?.paths?.["/api/runs"]?.post;
  const s = post?.requestBody?.content?.["application/json"]?.schema;
  if (!s) return null;
  let r = resolveRef(s);
  if (Array.isArray(r.anyOf) || Array.isArray(r.oneOf)) {
    // A union of {scenario} and {controller, ...}: take the member with `controller`.
    const members = (r.anyOf || r.oneOf).map(resolveRef);
    r = members.find((m) => m.properties && m.properties.controller) || members[0];
  }
  return r && r.properties ? r : null;
}

function hasPath(path, method) {
  return Boolean(state.openapi?.paths?.[path]?.[method]);
}

// ---------------------------------------------------------------- math

function renderLaw(node, latex) {
  node.classList.remove("raw");
  node.textContent = "";
  if (!latex) {
    node.textContent = "—";
    return;
  }
  const mj = window.MathJax;
  if (mj && typeof mj.tex2svgPromise === "function") {
    // MathJax 3 does not break lines: one line per clause (the laws separate them by \quad).
    const parts = latex.split(/,?\s*\\quad\s*/).filter((x) => x.trim());
    Promise.all(parts.map((part) => mj.tex2svgPromise(part, { display: true })))
      .then((svgs) => {
        node.textContent = "";
        for (const svg of svgs) node.append(el("div", { class: "law-line" }, svg));
        node.setAttribute("data-rendered", "mathjax");
      })
      .catch(() => showRawLaw(node, latex));
  } else if (mj && mj.startup && mj.startup.promise) {
    mj.startup.promise.then(() => renderLaw(node, latex)).catch(() => showRawLaw(node, latex));
    showRawLaw(node, latex);
  } else {
    showRawLaw(node, latex);
  }
}

function showRawLaw(node, latex) {
  node.classList.add("raw");
  node.textContent = latex;
  node.setAttribute("data-rendered", "raw");
}

// ---------------------------------------------------------------- catalog

function familyOf(c) {
  const f = (c.family || "").toLowerCase();
  if (FAMILIES.some((x) => x.id === f)) return f;
  const sec = String(c.section || "");
  if (sec.startsWith("4.1")) return "regulation";
  if (sec.startsWith("4.2")) return "tracking";
  return "cartesian";
}

function sectionKey(sec) {
  return String(sec || "").split(".").map((x) => x.padStart(3, "0")).join(".");
}

function renderCatalog() {
  const root = $("#catalog");
  root.textContent = "";
  for (const fam of FAMILIES) {
    const items = state.controllers.filter((c) => familyOf(c) === fam.id)
      .sort((a, b) => sectionKey(a.section).localeCompare(sectionKey(b.section)));
    if (!items.length) continue;
    const group = el("div", { class: "catalog-group", role: "group", "aria-label": fam.title });
    group.append(el("h3", {}, el("span", { class: "sec", text: fam.section }), fam.title));
    for (const c of items) {
      const b = el("button", {
        type: "button", class: "catalog-item", "data-controller": c.id, "aria-pressed": "false",
      }, el("span", { class: "sec", text: c.section || "" }), el("span", { text: c.title || c.id }));
      b.addEventListener("click", () => selectController(c.id, { focusForm: true }));
      group.append(b);
    }
    root.append(group);
  }
  if (!state.controllers.length) root.append(el("p", { class: "muted", text: "The API lists no controllers." }));
}

function renderPresets() {
  const root = $("#presets");
  root.textContent = "";
  const list = [...state.scenarios].sort((a, b) => sectionKey(a.section || a.id).localeCompare(sectionKey(b.section || b.id)));
  for (const s of list) {
    const title = s.title || s.controller || s.id;
    const sec = s.section || s.id;
    const run = el("button", {
      type: "button", class: "preset-run", "data-scenario": s.id,
      title: s.report_says ? `The report: “${s.report_says}”` : undefined,
      "aria-label": `Run experiment ${sec}: ${title}`,
    },
    el("span", { class: "p-play", "aria-hidden": "true", text: "▶" }),
    el("span", { class: "p-main" },
      el("span", { class: "p-title", text: title }),
      el("span", { class: "p-sec", text: `§ ${sec}${s.duration ? ` · ${fmtNum(s.duration)} s` : ""}` })));
    run.addEventListener("click", () => launch({ scenario: s.id, output_rate: DASHBOARD_OUTPUT_RATE }, `${sec} ${title}`));
    const load = el("button", {
      type: "button", class: "btn small ghost", "aria-label": `Load experiment ${sec} into the form`, text: "Edit",
    });
    load.addEventListener("click", () => loadScenario(s));
    root.append(el("div", { class: "preset" }, run, load));
  }
  if (!list.length) root.append(el("p", { class: "muted", text: "The API lists no experiments." }));
}

function loadScenario(s) {
  const c = state.controllers.find((x) => x.id === s.controller);
  if (!c) {
    notify(`Experiment ${s.id} uses controller "${s.controller}", which the API does not list.`);
    return;
  }
  selectController(c.id, { focusForm: true });
  for (const f of state.paramFields) if (s.params && f.name in s.params) f.set(s.params[f.name]);
  for (const f of state.simFields) if (f.name in s && s[f.name] !== null && s[f.name] !== undefined) f.set(s[f.name]);
  notify(`Experiment ${s.section || s.id} loaded into the form: adjust and launch.`, "info", "Loaded");
}

function defaultSimSchema() {
  return {
    duration: { type: "number", default: 10, minimum: 0.1, maximum: 60, description: "Simulated time [s]" },
    output_rate: { type: "number", default: 200, minimum: 1, maximum: 2000, description: "Output samples per second [Hz]" },
  };
}

function defaultPlantSchema() {
  const group = {
    type: "object",
    properties: {
      payload: {
        type: "object",
        properties: {
          mass: { type: "number", default: 0, minimum: 0, maximum: 20, description: "Payload at the flange [kg]" },
          com: { type: "array", items: { type: "number", minimum: -1, maximum: 1 }, minItems: 3, maxItems: 3, default: [0, 0, 0], description: "Payload centre of mass in the flange frame [m]" },
        },
      },
      scale: {
        type: "object",
        properties: {
          mass: { type: "number", default: 1, minimum: 0.1, maximum: 10, description: "Factor on every link mass" },
          com: { type: "number", default: 1, minimum: 0.1, maximum: 10, description: "Factor on every centre of mass" },
          inertia: { type: "number", default: 1, minimum: 0.1, maximum: 10, description: "Factor on every inertia" },
        },
      },
    },
  };
  return { plant: group, model: group };
}

function flattenObject(prefix, schema, out) {
  const s = resolveRef(schema);
  if (s.type === "object" || s.properties) {
    for (const [k, v] of Object.entries(s.properties || {})) flattenObject(prefix ? `${prefix}.${k}` : k, v, out);
  } else {
    out.push([prefix, s]);
  }
}

const GROUP_LABELS = { plant: "Plant", model: "Controller model" };

const LEAF_LABELS = {
  "payload.mass": "Payload mass",
  "payload.com": "Payload centre of mass",
  "scale.mass": "Mass factor",
  "scale.com": "COM factor",
  "scale.inertia": "Inertia factor",
};

function prettyPath(path) {
  const parts = path.split(".");
  const leaf = LEAF_LABELS[parts.slice(1).join(".")];
  if (leaf) return `${GROUP_LABELS[parts[0]] || parts[0]}: ${leaf}`;
  const group = GROUP_LABELS[parts[0]] || parts[0];
  const rest = parts.slice(1).join(" ").replace(/_/g, " ");
  return `${group}: ${rest}`;
}

function buildSimAndPlant() {
  const rr = runRequestSchema();
  const props = rr ? rr.properties : { ...defaultSimSchema(), ...defaultPlantSchema() };
  const sim = $("#sim-fields");
  sim.textContent = "";
  state.simFields = [];
  const simNames = ["duration", "output_rate", ...["control_rate", "torque_limits"].filter((n) => props[n])];
  const simLabels = { duration: "Duration", output_rate: "Output rate", control_rate: "Control rate", torque_limits: "Saturate torques at the joint limits" };
  for (const name of simNames) {
    const s = { ...resolveRef(props[name] || defaultSimSchema()[name]) };
    const opts = { label: simLabels[name] };
    if (name === "control_rate") {
      opts.placeholder = "continuous";
      const f = makeField(name, s, null, opts);
      state.simFields.push(f);
      sim.append(f.node);
      continue;
    }
    if (name === "torque_limits") {
      s.default = Boolean(s.default);
      const f = makeField(name, s, null, { ...opts, wide: true });
      state.simFields.push(f);
      sim.append(f.node);
      continue;
    }
    if (s.default === undefined || s.default === null) {
      // The server picks the default (the controller's own duration, its output rate).
      const c = state.controller;
      const sc = state.scenarios.find((x) => x.controller === c?.id);
      const d = name === "duration"
        ? (c?.default_duration ?? c?.duration ?? sc?.duration)
        : (c?.default_output_rate ?? c?.output_rate ?? sc?.output_rate);
      if (name === "output_rate") {
        // 100 samples per second draw smoothly; the simulation itself is error-controlled.
        s.default = DASHBOARD_OUTPUT_RATE;
      } else {
        s.default = null;
        s.nullable = true;
        opts.placeholder = typeof d === "number" ? `default ${fmtNum(d)}` : "server default";
      }
    }
    if (!s.description) s.description = defaultSimSchema()[name].description;
    const f = makeField(name, s, null, opts);
    state.simFields.push(f);
    sim.append(f.node);
  }
  const plant = $("#plant-fields");
  plant.textContent = "";
  state.plantFields = [];
  for (const group of ["plant", "model"]) {
    if (!props[group]) continue;
    const leaves = [];
    flattenObject(group, props[group], leaves);
    if (!leaves.length) continue;
    plant.append(el("div", { class: "field wide" }, el("div", { class: "label", text: GROUP_LABELS[group] })));
    for (const [path, s0] of leaves) {
      const s = { ...s0 };
      if (s.default === undefined || s.default === null) {
        // Nominal plant: no payload, unscaled parameters.
        s.default = /payload\.com$/.test(path) ? [0, 0, 0] : /payload\.mass$/.test(path) ? 0 : /scale\./.test(path) ? 1 : s.default;
      }
      const f = makeField(path, s, null, { label: prettyPath(path).split(": ")[1] });
      f.group = group;
      state.plantFields.push(f);
      plant.append(f.node);
    }
  }
}

function selectController(id, { focusForm = false } = {}) {
  const c = state.controllers.find((x) => x.id === id);
  if (!c) return;
  state.controller = c;
  for (const b of document.querySelectorAll(".catalog-item")) {
    b.setAttribute("aria-pressed", String(b.dataset.controller === id));
  }
  $("#ctrl-empty").hidden = true;
  $("#run-form").hidden = false;
  $("#ctrl-section").textContent = c.section ? `§ ${c.section}` : "";
  $("#ctrl-title").textContent = c.title || c.id;
  $("#ctrl-id").textContent = c.id;
  $("#ctrl-desc").textContent = c.description || "";
  renderLaw($("#ctrl-law"), c.law);
  const schema = [c.schema, c.params_schema, c.params].find((x) => x && !Array.isArray(x) && x.properties) || {};
  const root = $("#param-fields");
  root.textContent = "";
  state.paramFields = [];
  for (const [name, s] of Object.entries(schema.properties || {})) {
    const f = makeField(name, s, schema);
    state.paramFields.push(f);
    root.append(f.node);
  }
  if (!state.paramFields.length) root.append(el("p", { class: "muted small", text: "This controller has no parameters." }));
  buildSimAndPlant();
  $("#form-summary").hidden = true;
  if (focusForm) (state.paramFields[0] || state.simFields[0])?.focus();
}

// ---------------------------------------------------------------- launch

function buildGroups(fields) {
  const out = {};
  const changed = {};
  for (const f of fields) {
    const r = f.read();
    const parts = f.name.split(".");
    let node = out;
    for (const p of parts.slice(0, -1)) node = node[p] ??= {};
    node[parts.at(-1)] = r.value;
    const def = f.schema.default;
    if (JSON.stringify(def) !== JSON.stringify(r.value)) changed[parts[0]] = true;
  }
  return { out, changed };
}

function collectForm() {
  const all = [...state.paramFields, ...state.simFields, ...state.plantFields];
  const r = readFields(all);
  if (!r.ok) {
    const bad = all.filter((f) => f.node.querySelector('[aria-invalid="true"]'));
    const names = bad.map((f) => (f.group ? prettyPath(f.name) : f.node.querySelector("label, .label")?.firstChild?.textContent || f.name));
    const box = $("#form-summary");
    box.hidden = false;
    box.textContent = `Not launched: fix ${bad.length === 1 ? "this field" : `these ${bad.length} fields`} first — ${names.join(", ")}.`;
    if (bad.some((f) => f.group)) $("#plant-details").open = true;
    r.firstBad.focus();
    return null;
  }
  $("#form-summary").hidden = true;
  const params = {};
  for (const f of state.paramFields) params[f.name] = r.values[f.name];
  const body = { controller: state.controller.id, params };
  for (const f of state.simFields) {
    const v = r.values[f.name];
    if (v !== undefined && !(f.schema.type === "boolean" && v === false)) body[f.name] = v;
  }
  const { out, changed } = buildGroups(state.plantFields);
  for (const g of Object.keys(out)) if (changed[g]) body[g] = out[g];
  return body;
}

function showServerFieldErrors(err) {
  if (!(err instanceof ApiError) || !err.fields.length) return false;
  let shown = false;
  const all = [...state.paramFields, ...state.simFields, ...state.plantFields];
  for (const fe of err.fields) {
    const path = fe.path.filter((p) => !/^\d+$/.test(p));
    const key = path[0] === "params" ? path.slice(1).join(".") : path.join(".");
    const f = all.find((x) => x.name === key) || all.find((x) => key.startsWith(`${x.name}.`) || x.name === path.at(-1));
    if (f) {
      f.showError(fe.msg);
      shown = true;
    }
  }
  return shown;
}

async function launch(body, label) {
  const btn = $("#launch");
  btn.disabled = true;
  try {
    const res = await api.post("/api/runs", body, "Launching the run");
    const id = res.id ?? res.run_id;
    if (id === undefined) throw new ApiError("Launching the run: the server answered without a run id.");
    showView("control");
    await openRun(id, { label });
  } catch (err) {
    if (showServerFieldErrors(err)) {
      const box = $("#form-summary");
      box.hidden = false;
      box.textContent = `The server refused the run: ${err.fields.map((f) => `${f.path.join(".")}: ${f.msg}`).join("; ")}`;
    }
    reportError(err, "Launching the run");
  } finally {
    btn.disabled = false;
  }
}

// ---------------------------------------------------------------- the run view

function closeStream() {
  if (state.run && state.run.source) {
    state.run.source.close();
    state.run.source = null;
  }
}

function controllerTitle(id) {
  const c = state.controllers.find((x) => x.id === id);
  return c ? `${c.section ? `${c.section} ` : ""}${c.title || c.id}` : id || "run";
}

function runConfig(info) {
  return { ...(info?.request || {}), ...(info?.config || {}) };
}

function runController(info) {
  const cfg = runConfig(info);
  return info?.controller || cfg.controller || null;
}

function runDuration(info) {
  const cfg = runConfig(info);
  return Number(cfg.duration ?? info?.duration) || null;
}

function setStatus(status) {
  const chip = $("#live-status");
  chip.className = `chip ${status || ""}`;
  chip.textContent = status || "—";
  const bar = $("#progress");
  bar.classList.toggle("done", status === "completed");
  bar.classList.toggle("failed", ["diverged", "error", "failed", "cancelled", "interrupted"].includes(status));
  $("#live-cancel").hidden = !LIVE.has(status);
  if (state.run) state.run.status = status;
}

function setProgress(p) {
  const pct = Math.max(0, Math.min(100, Number(p) * 100));
  if (!Number.isFinite(pct)) return;
  $("#progress-fill").style.width = `${pct}%`;
  $("#progress").setAttribute("aria-valuenow", pct.toFixed(1));
  $("#progress-text").textContent = `${Math.floor(pct)} %`;
}

function emptyData() {
  return { t: [], q: [], dq: [], tau: [], qd: [], dqd: [], e: [], p: [], p_d: [] };
}

function plotKinds(run) {
  const c = state.controllers.find((x) => x.id === run.controller);
  const cart = (c && familyOf(c) === "cartesian") || (run.data.p && run.data.p.length && run.data.p_d && run.data.p_d.length);
  // A Cartesian run has no joint set-point, hence no joint errors (its e is all null): no
  // empty "Errors" panel then; its error is on the "Task space" tab.
  const jointErrors = !cart || (run.data.e || []).some((row) => row && row.some(Number.isFinite));
  const kinds = jointErrors ? ["joints", "errors", "torques"] : ["joints", "torques"];
  if (cart) kinds.push("task");
  return kinds;
}

function renderPlotTabs() {
  const run = state.run;
  const root = $("#plot-tabs");
  const kinds = plotKinds(run);
  if (!kinds.includes(run.kind)) run.kind = kinds[0];
  root.textContent = "";
  for (const k of kinds) {
    const b = el("button", {
      type: "button", role: "tab", "aria-selected": String(k === run.kind), "data-plot": k,
      tabindex: k === run.kind ? "0" : "-1", text: PLOTS[k].label,
    });
    b.addEventListener("click", () => {
      run.kind = k;
      renderPlotTabs();
      redrawLivePlot();
    });
    b.addEventListener("keydown", (ev) => {
      const i = kinds.indexOf(k);
      const next = ev.key === "ArrowRight" ? kinds[(i + 1) % kinds.length] : ev.key === "ArrowLeft" ? kinds[(i + kinds.length - 1) % kinds.length] : null;
      if (!next) return;
      ev.preventDefault();
      run.kind = next;
      renderPlotTabs();
      redrawLivePlot();
      root.querySelector(`[data-plot="${next}"]`).focus();
    });
    root.append(b);
  }
}

function updatePointCount() {
  const n = state.run ? state.run.data.t.length : 0;
  const node = $("#live-plot");
  node.dataset.points = String(n);
  const t = n ? state.run.data.t[n - 1] : 0;
  $("#plot-points").textContent = n ? `${n} samples · t = ${fmtNum(t)} s` : "Waiting for the first samples…";
}

function redrawLivePlot() {
  const run = state.run;
  if (!run || !window.Plotly || $("#view-control").hidden) return;
  const div = $("#live-plot");
  const height = run.kind === "joints" ? (NARROW() ? 900 : 560) : (run.kind === "task" ? 520 : 400);
  div.style.height = `${height}px`;
  window.Plotly.react(div, tracesFor(run.kind, run.data), layoutFor(run.kind, NARROW(), run.duration, height, run.id), PLOT_CONFIG);
  run.drawn = run.data.t.length;
  run.drawnKind = run.kind;
  updatePointCount();
}

function appendSamples(start, arrays) {
  const run = state.run;
  const d = run.data;
  const n = (arrays.t || []).length;
  if (!n) return;
  let from = 0;
  if (start !== undefined && start !== null) {
    if (start > d.t.length) {
      run.gap = true; // missed samples: the stored data is fetched at the end
      return;
    }
    from = d.t.length - start; // overlap with what we have
  }
  if (from >= n) return;
  for (const [k, v] of Object.entries(arrays)) {
    if (!Array.isArray(v)) continue;
    if (!d[k]) d[k] = [];
    for (let i = from; i < v.length; i++) d[k].push(v[i]);
  }
  if (!$("#plot-tabs").querySelector(`[data-plot="${plotKinds(run).at(-1)}"]`)) renderPlotTabs();
  if (run.duration && d.t.length) setProgress(Math.max(run.progress || 0, d.t.at(-1) / run.duration));
  scheduleDraw(run);
}

// Samples arrive faster than a browser redraws six subplots: draw at most ~6 times a second.
function scheduleDraw(run) {
  if (run.drawTimer) return;
  run.drawTimer = setTimeout(() => {
    run.drawTimer = null;
    flushDraw(run);
  }, 160);
}

function flushDraw(run) {
  if (state.run !== run || !window.Plotly || $("#view-control").hidden) return;
  const div = $("#live-plot");
  const d = run.data;
  if (!div.data || run.drawnKind !== run.kind || run.drawn > d.t.length) {
    redrawLivePlot();
    return;
  }
  if (run.drawn === d.t.length) return;
  const chunk = {};
  for (const [k, v] of Object.entries(d)) if (Array.isArray(v)) chunk[k] = v.slice(run.drawn);
  const ext = extensionFor(run.kind, chunk);
  window.Plotly.extendTraces(div, { x: ext.x, y: ext.y }, ext.indices);
  run.drawn = d.t.length;
  updatePointCount();
}

function normalizeData(raw) {
  const d = emptyData();
  if (!raw) return d;
  const src = raw.arrays || raw.data || raw;
  for (const [k, v] of Object.entries(src)) if (Array.isArray(v)) d[k] = v;
  return d;
}

async function fetchData(id) {
  if (state.dataCache.has(id)) return state.dataCache.get(id);
  const raw = await api.get(`/api/runs/${id}/data`, `Loading the data of run ${id}`);
  const d = normalizeData(raw);
  state.dataCache.set(id, d);
  return d;
}

async function openRun(id, { label } = {}) {
  closeStream();
  $("#live-empty").hidden = true;
  $("#live-body").hidden = false;
  $("#metrics").textContent = "";
  setProgress(0);
  state.run = { id, info: null, data: emptyData(), kind: state.run?.kind || "joints", progress: 0, drawn: 0 };
  const run = state.run;
  $("#live-id").textContent = `#${shortId(id)}`;
  $("#live-id").title = String(id);
  $("#live-body").dataset.run = String(id);
  $("#live-body").dataset.state = "loading";
  // One column (narrow screens): the run panel is below the catalog and the form; bring it
  // into view, or a launch or an "Open" from the history would seem to do nothing.
  if (NARROW() && !$("#view-control").hidden) $(".panel.live").scrollIntoView({ block: "start" });
  $("#live-reason").textContent = "";
  $("#live-name").textContent = label || "";
  setStatus("queued");
  for (const [sel, ext] of [["#live-csv", "data.csv"], ["#live-json", "data"]]) {
    const a = $(sel);
    a.href = `/api/runs/${id}/${ext}`;
    a.setAttribute("download", `ur5-run-${id}.${ext === "data" ? "json" : "csv"}`);
    a.hidden = true;
  }
  $("#live-play").hidden = true; // until the run has data to replay
  let info;
  try {
    info = await api.get(`/api/runs/${id}`, `Loading run ${id}`);
  } catch (err) {
    reportError(err);
    setStatus("error");
    return;
  }
  if (state.run !== run) return;
  run.info = info;
  run.controller = runController(info);
  run.duration = runDuration(info);
  $("#live-name").textContent = label || controllerTitle(run.controller);
  setStatus(info.status);
  renderPlotTabs();
  redrawLivePlot();
  if (LIVE.has(info.status)) {
    setProgress(info.progress ?? 0);
    $("#live-body").dataset.state = "live";
    stream(run);
  } else {
    await finishRun(run, info);
  }
}

/**
 * The stored run after its stream ended. The store may lag the stream by a moment, so
 * ask again while it still says queued/running; fall back on the stream's last word.
 */
async function settledInfo(run, last) {
  const fallback = { ...run.info, ...last, status: last.status || "completed" };
  for (let i = 0; i < 40; i++) {
    let info;
    try {
      info = await api.get(`/api/runs/${run.id}`, `Loading run ${run.id}`);
    } catch (err) {
      reportError(err);
      return fallback;
    }
    if (!LIVE.has(info.status)) return info;
    await new Promise((r) => setTimeout(r, 250));
    if (state.run !== run) return fallback;
  }
  return fallback;
}

function parseEvent(ev) {
  try {
    return JSON.parse(ev.data);
  } catch {
    return null;
  }
}

function stream(run) {
  const src = new EventSource(`/api/runs/${run.id}/events`);
  run.source = src;
  src.addEventListener("progress", (ev) => {
    const m = parseEvent(ev);
    if (!m || state.run !== run) return;
    if (m.status) setStatus(m.status);
    else if (run.status === "queued") setStatus("running");
    const p = m.progress ?? m.fraction ?? (m.t !== undefined && run.duration ? m.t / run.duration : null);
    if (p !== null && p !== undefined) {
      run.progress = Math.max(run.progress || 0, Number(p));
      setProgress(run.progress);
    }
  });
  src.addEventListener("samples", (ev) => {
    const m = parseEvent(ev);
    if (!m || state.run !== run) return;
    if (run.status === "queued") setStatus("running");
    appendSamples(m.start_index ?? m.start, m.arrays || m.samples || m);
  });
  src.addEventListener("done", async (ev) => {
    const m = parseEvent(ev) || {};
    src.close();
    run.source = null;
    if (state.run !== run) return;
    await finishRun(run, await settledInfo(run, m));
  });
  src.addEventListener("error", async (ev) => {
    if (state.run !== run) return;
    const m = ev.data ? parseEvent(ev) : null;
    if (ev.data !== undefined) {
      // A named `error` event from the server: the run failed.
      src.close();
      run.source = null;
      const msg = (m && (m.message || m.detail || m.error)) || ev.data;
      notify(`Run ${run.id}: ${msg}`, "error", "The run failed");
      await finishRun(run, await settledInfo(run, { status: "failed", ...(m || {}) }));
      return;
    }
    if (src.readyState === EventSource.CLOSED) {
      run.source = null;
      notify(`The live stream of run ${run.id} was lost; showing what the server has stored.`, "error", "Stream interrupted");
      try {
        await finishRun(run, await api.get(`/api/runs/${run.id}`, `Loading run ${run.id}`));
      } catch (err) {
        reportError(err);
      }
    }
  });
}

async function finishRun(run, info) {
  run.info = info;
  setStatus(info.status);
  if (info.status === "completed") setProgress(1);
  else if (info.progress !== undefined && info.progress !== null) setProgress(info.progress);
  const hasData = !LIVE.has(info.status);
  $("#live-play").hidden = !(hasData && hasPath("/api/scene/playback", "post") && state.scene?.enabled);
  $("#live-csv").hidden = !hasData;
  $("#live-json").hidden = !hasData;
  if (hasData) {
    try {
      state.dataCache.delete(run.id);
      const d = await fetchData(run.id);
      if (state.run !== run) return;
      run.data = d;
      renderPlotTabs();
      redrawLivePlot();
    } catch (err) {
      reportError(err);
    }
  }
  renderMetrics($("#metrics"), info);
  if (state.run === run) $("#live-body").dataset.state = hasData ? "final" : "live";
  $("#live-reason").textContent = info.reason ? `— ${info.reason}` : "";
  if (["diverged", "interrupted", "cancelled", "failed"].includes(info.status)) {
    const why = info.reason || info.error || info.message || "";
    notify(`Run ${run.id} ended ${info.status}${why ? `: ${why}` : "."}`, "error", `Run ${info.status}`);
  }
}

// ---------------------------------------------------------------- metrics

const METRIC_LABELS = {
  final_error: ["Final error", "rad"],
  steady_state_error: ["Steady-state error", "rad"],
  settling_time: ["Settling time (2 %)", "s"],
  overshoot: ["Overshoot", "%"],
  rms_error: ["RMS error", "rad"],
  rms: ["RMS error", "rad"],
  peak_torque: ["Peak torque", "N·m"],
  rms_torque: ["RMS torque", "N·m"],
  effort: ["Effort", "N²·m²·s"],
  max_final_error: ["Largest final error", "rad"],
  relative_rms_error: ["Relative RMS error", ""],
  final_task_error: ["Final task-space error", "m"],
  task_final_error: ["Final task-space error", "m"],
  task_rms_error: ["Task-space RMS error", "m"],
  task_settling_time: ["Task-space settling time", "s"],
  saturated: ["Torque beyond the limits", ""],
};
const METRIC_ORDER = Object.keys(METRIC_LABELS);

function metricLabel(k) {
  const known = METRIC_LABELS[k];
  if (known) return known;
  const unit = /_s$|time/.test(k) ? "s" : /torque|tau/.test(k) ? "N·m" : "";
  return [k.replace(/_/g, " ").replace(/^./, (c) => c.toUpperCase()), unit];
}

function fmtMetric(v, digits) {
  if (v === null || v === undefined) return "—";
  if (typeof v === "number" && digits && Number.isFinite(v) && v !== 0) {
    // Four significant digits keep the six joint columns readable; the title has them all.
    const a = Math.abs(v);
    return a >= 1e5 || a < 1e-3 ? v.toExponential(digits - 1).replace(/\.?0+e/, "e") : String(Number(v.toPrecision(digits)));
  }
  if (typeof v === "number") return Number.isFinite(v) ? fmtNum(v) : "not reached";
  if (typeof v === "boolean") return v ? "yes" : "no";
  return String(v);
}

function renderMetrics(root, info) {
  root.textContent = "";
  const m = info?.metrics;
  if (m && typeof m === "object" && Object.keys(m).length) {
    root.append(el("h3", { text: "Metrics" }));
    const keys = Object.keys(m).filter((k) => m[k] !== null && m[k] !== undefined).sort((a, b) => {
      const ia = METRIC_ORDER.indexOf(a);
      const ib = METRIC_ORDER.indexOf(b);
      return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib);
    });
    const vecKeys = keys.filter((k) => Array.isArray(m[k]) && m[k].length === 6);
    const scalarKeys = keys.filter((k) => !Array.isArray(m[k]) && m[k] !== null && typeof m[k] !== "object");
    const otherKeys = keys.filter((k) => !vecKeys.includes(k) && !scalarKeys.includes(k));
    if (vecKeys.length) {
      const head = el("tr", {}, el("th", { scope: "col", text: "Per joint" }),
        ...[1, 2, 3, 4, 5, 6].map((j) => el("th", { scope: "col", class: "num", text: `J${j}` })));
      const body = el("tbody");
      for (const k of vecKeys) {
        const [label, unit] = metricLabel(k);
        body.append(el("tr", { "data-metric": k },
          el("th", { scope: "row", text: `${label}${unit ? ` [${unit}]` : ""}` }),
          ...m[k].map((v) => el("td", { class: "num", title: typeof v === "number" ? String(v) : "", text: v === null && /settling/.test(k) ? "not settled" : fmtMetric(v, 4) }))));
      }
      root.append(el("div", { class: "table-wrap" }, el("table", { class: "data metrics-table" }, el("thead", {}, head), body)));
    }
    if (scalarKeys.length || otherKeys.length) {
      const dl = el("dl", { class: "kv" });
      for (const k of scalarKeys) {
        const [label, unit] = metricLabel(k);
        dl.append(el("dt", { text: `${label}${unit ? ` [${unit}]` : ""}` }), el("dd", { "data-metric": k, text: fmtMetric(m[k]) }));
      }
      for (const k of otherKeys) {
        const [label] = metricLabel(k);
        dl.append(el("dt", { text: label }), el("dd", { "data-metric": k, text: Array.isArray(m[k]) ? m[k].map(fmtMetric).join(", ") : JSON.stringify(m[k]) }));
      }
      root.append(dl);
    }
  } else if (!LIVE.has(info?.status)) {
    root.append(el("p", { class: "muted small", text: "The server reported no metrics for this run." }));
  }
  renderRunInfo(root, info);
}

function flatEntries(obj, prefix = "", out = []) {
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatEntries(v, key, out);
    else out.push([key, v]);
  }
  return out;
}

const INFO_LABELS = {
  solver: "Integrator",
  steps: "Integrator steps",
  dynamics_evaluations: "Dynamics evaluations",
  jacobian_evaluations: "Jacobian evaluations",
  wall_time: "Wall time [s]",
  real_time_factor: "Faster than real time by",
  samples: "Output samples",
};

function renderIlcBound(root, b, info) {
  const kp = typeof b.kp === "number" ? b.kp : ilcKpMin(info);
  const alpha = Number(b.alpha ?? b.kp_min);
  const gamma = b.gamma;
  const ok = b.satisfied ?? (kp !== null && kp > alpha && (gamma === undefined || gamma >= (b.gamma_min ?? 2)));
  root.append(el("h3", { text: "ILC convergence condition" }));
  const dl = el("dl", { class: "kv", "data-ilc-bound": "" });
  dl.append(
    el("dt", { text: "condition" }), el("dd", { text: `λmin(Kp) > α and γ ≥ ${fmtNum(b.gamma_min ?? 2)}` }),
    el("dt", { text: "α = max ‖∂g/∂q‖ (computed)" }), el("dd", { "data-info": "alpha", text: `${fmtNum(alpha)} N·m/rad${b.samples ? ` (over ${b.samples} configurations)` : ""}` }),
    el("dt", { text: "this run" }), el("dd", { text: `Kp = ${fmtNum(kp)}, γ = ${fmtNum(gamma)}` }),
  );
  if (typeof b.contraction === "number") dl.append(el("dt", { text: "contraction factor" }), el("dd", { text: fmtNum(b.contraction) }));
  root.append(dl);
  root.append(el("div", {
    class: `callout ${ok ? "ok" : "warn"}`, "data-ilc-satisfied": String(Boolean(ok)),
    text: ok
      ? `Satisfied: Kp = ${fmtNum(kp)} exceeds the bound α ≈ ${fmtNum(alpha)} N·m/rad, so the iterations converge.`
      : `Not satisfied: convergence needs Kp > ${fmtNum(alpha)} N·m/rad and γ ≥ ${fmtNum(b.gamma_min ?? 2)}.`,
  }));
  if (b.source) root.append(el("p", { class: "muted small", text: `Source: ${b.source}.` }));
}

function renderIterations(root, events) {
  root.append(el("h3", { text: `ILC iterations (${events.length})` }));
  const head = el("tr", {}, ...["Iteration", "t [s]", "‖e‖ [rad]", "‖q̇‖ [rad/s]", "‖û‖ [N·m]"].map((h, i) => el("th", { scope: "col", class: i ? "num" : "", text: h })));
  const body = el("tbody");
  const shown = events.length <= 12 ? events : [...events.slice(0, 5), null, ...events.slice(-5)];
  for (const e of shown) {
    if (e === null) {
      body.append(el("tr", {}, el("td", { colspan: "5", class: "muted small", text: `… ${events.length - 10} more iterations …` })));
      continue;
    }
    const d = e.data || {};
    const uhat = Array.isArray(d.u_hat) ? Math.hypot(...d.u_hat) : null;
    body.append(el("tr", { "data-iteration": String(d.iteration ?? "") },
      el("td", { class: "mono", text: String(d.iteration ?? "—") }),
      el("td", { class: "num", text: fmtMetric(e.t) }),
      el("td", { class: "num", text: fmtMetric(d.error_norm) }),
      el("td", { class: "num", text: fmtMetric(d.speed_norm) }),
      el("td", { class: "num", text: fmtMetric(uhat) })));
  }
  root.append(el("div", { class: "table-wrap" }, el("table", { class: "data ilc-table" }, el("thead", {}, head), body)));
}

function renderRunInfo(root, info) {
  const extra = info?.info && typeof info.info === "object" ? { ...info.info } : null;
  const bound = extra && (extra.ilc_bound || extra.ilc);
  if (bound && typeof bound === "object") {
    delete extra.ilc_bound;
    renderIlcBound(root, bound, info);
  }
  const events = Array.isArray(info?.events) ? info.events : [];
  const iterations = events.filter((e) => e && (e.kind === "ilc_update" || e.type === "ilc_update"));
  if (iterations.length) renderIterations(root, iterations);
  const others = events.filter((e) => !iterations.includes(e));
  if (others.length) {
    root.append(el("h3", { text: `Events (${others.length})` }));
    const ul = el("ul", { class: "small mono events" });
    for (const e of others.slice(0, 50)) {
      const t = e.t !== undefined ? `t = ${fmtNum(e.t)} s · ` : "";
      const rest = typeof e === "object" ? (e.message || e.kind || e.type || JSON.stringify(e)) : String(e);
      ul.append(el("li", { text: `${t}${rest}` }));
    }
    root.append(ul);
  }
  if (extra && Object.keys(extra).length) {
    const det = el("details", { class: "solver-info" }, el("summary", { class: "small", text: "Solver details" }));
    const dl = el("dl", { class: "kv run-info" });
    for (const [k, v] of flatEntries(extra)) {
      const shown = Array.isArray(v) ? (v.length > 12 ? `${v.length} values` : v.map(fmtMetric).join(", ")) : fmtMetric(v);
      dl.append(el("dt", { text: INFO_LABELS[k] || k.replace(/_/g, " ") }), el("dd", { "data-info": k, text: k === "real_time_factor" && typeof v === "number" ? `${fmtNum(v)}×` : shown }));
    }
    det.append(dl);
    root.append(det);
  }
}

function ilcKpMin(info) {
  const p = runConfig(info).params || {};
  const kp = p.kp ?? p.Kp;
  if (typeof kp === "number") return kp;
  if (Array.isArray(kp) && kp.length) return Math.min(...kp);
  return null;
}

async function cancelRun() {
  const run = state.run;
  if (!run) return;
  try {
    await api.del(`/api/runs/${run.id}`, `Cancelling run ${run.id}`);
    notify(`Cancelling run ${shortId(run.id)}…`, "info", "Cancel requested");
  } catch (err) {
    reportError(err);
  }
}

async function playInScene(id) {
  try {
    await api.post("/api/scene/playback", { run_id: id }, "Playing the run in the 3D scene");
    notify(`The 3D scene is playing run ${id}.`, "info", "Playback");
    showView("scene");
  } catch (err) {
    reportError(err);
  }
}

// ---------------------------------------------------------------- history

function fmtDate(v) {
  if (!v) return "—";
  const d = typeof v === "number" ? new Date(v > 1e12 ? v : v * 1000) : new Date(v);
  if (Number.isNaN(d.getTime())) return String(v);
  return d.toLocaleString(undefined, { year: "numeric", month: "short", day: "2-digit", hour: "2-digit", minute: "2-digit", second: "2-digit" });
}

function finalErrorSummary(info) {
  const m = info?.metrics;
  if (!m) return null;
  // [value, unit]: the joint-space error [rad] or, for Cartesian runs, the task-space one [m].
  if (typeof m.max_final_error === "number") return [m.max_final_error, "rad"];
  const joint = m.final_error !== null && m.final_error !== undefined;
  const v = joint ? m.final_error : m.task_final_error;
  const u = joint ? "rad" : "m";
  if (Array.isArray(v)) {
    const finite = v.filter(Number.isFinite).map(Math.abs);
    return finite.length ? [Math.max(...finite), u] : null;
  }
  return typeof v === "number" ? [v, u] : null;
}

let runsSeq = 0;

async function loadRuns() {
  const body = $("#runs-body");
  const seq = ++runsSeq;
  let res;
  try {
    res = await api.get(`/api/runs?limit=${state.runsLimit}&offset=${state.runsOffset}`, "Loading the run history");
    if (seq !== runsSeq) return; // a newer listing is on its way
  } catch (err) {
    if (seq !== runsSeq) return;
    body.textContent = "";
    body.append(el("tr", {}, el("td", { colspan: "8", class: "muted", text: err.message })));
    reportError(err);
    return;
  }
  const items = Array.isArray(res) ? res : res.items || res.runs || [];
  state.runsTotal = Array.isArray(res) ? null : res.total ?? null;
  body.textContent = "";
  if (!items.length) {
    body.append(el("tr", {}, el("td", { colspan: "8", class: "muted", text: state.runsOffset ? "No older runs." : "No runs yet: launch one from the Control view." })));
  }
  for (const r of items) body.append(runRow(r));
  const total = state.runsTotal;
  const to = state.runsOffset + items.length;
  $("#runs-page").textContent = items.length ? `${state.runsOffset + 1}–${to}${total !== null ? ` of ${total}` : ""}` : "";
  // Follow runs that are still computing (only while this view is on screen).
  clearTimeout(state.runsTimer);
  if (items.some((r) => LIVE.has(r.status))) {
    state.runsTimer = setTimeout(() => { if (!$("#view-runs").hidden) loadRuns(); }, 1500);
  }
  $("#runs-prev").disabled = state.runsOffset === 0;
  $("#runs-next").disabled = total !== null ? to >= total : items.length < state.runsLimit;
  updateOverlayButton();
}

function runRow(r) {
  const id = r.id ?? r.run_id;
  const ctrl = runController(r);
  const title = controllerTitle(ctrl);
  const scen = runConfig(r).scenario || r.scenario;
  const label = `#${shortId(id)} ${title}`;
  const tr = el("tr", { "data-run": String(id) });
  const box = el("input", { type: "checkbox", "aria-label": `Select run ${id} for the overlay` });
  box.checked = state.selected.has(id);
  box.disabled = r.status !== "completed" && r.status !== "diverged";
  tr.classList.toggle("selected", box.checked);
  box.addEventListener("change", () => {
    if (box.checked) state.selected.set(id, label);
    else state.selected.delete(id);
    tr.classList.toggle("selected", box.checked);
    updateOverlayButton();
  });
  const open = el("button", { type: "button", class: "btn small", text: "Open", "aria-label": `Open run ${id}` });
  open.addEventListener("click", () => {
    showView("control");
    if (ctrl && state.controllers.some((c) => c.id === ctrl)) {
      selectController(ctrl);
      const p = runConfig(r).params || {};
      for (const f of state.paramFields) if (f.name in p) f.set(p[f.name]);
    }
    openRun(id);
  });
  const csv = el("a", { class: "btn small", href: `/api/runs/${id}/data.csv`, download: `ur5-run-${id}.csv`, text: "CSV", "aria-label": `Download run ${id} as CSV` });
  const json = el("a", { class: "btn small", href: `/api/runs/${id}/data`, download: `ur5-run-${id}.json`, text: "JSON", "aria-label": `Download run ${id} as JSON` });
  const del = el("button", { type: "button", class: "btn small danger-ghost", text: "Delete", "aria-label": `Delete run ${id}` });
  let armed = null;
  del.addEventListener("click", async () => {
    if (!armed) {
      del.textContent = "Confirm delete";
      armed = setTimeout(() => { del.textContent = "Delete"; armed = null; }, 4000);
      return;
    }
    clearTimeout(armed);
    try {
      await api.del(`/api/runs/${id}`, `Deleting run ${id}`);
      state.selected.delete(id);
      state.dataCache.delete(id);
      notify(`Run ${id} was deleted.`, "info", "Deleted");
      loadRuns();
    } catch (err) {
      reportError(err);
    }
  });
  const finished = !LIVE.has(r.status);
  const fe = finalErrorSummary(r);
  tr.append(
    el("td", {}, box),
    el("td", { class: "mono", title: String(id), text: `#${shortId(id)}` }),
    el("td", {}, el("span", { text: title }), scen ? el("span", { class: "muted small", text: ` · experiment ${scen}` }) : null),
    el("td", {}, el("span", { class: `chip ${r.status}`, text: r.status + (LIVE.has(r.status) && r.progress !== undefined ? ` ${Math.round(100 * r.progress)} %` : "") })),
    el("td", { class: "small", text: fmtDate(r.created_at ?? r.created) }),
    el("td", { class: "num", text: runDuration(r) ? `${fmtNum(runDuration(r))} s` : "—" }),
    el("td", { class: "num", "data-final-error": fe === null ? "" : fe[1], text: fe === null ? "—" : `${fmtNum(fe[0])} ${fe[1]}` }),
    el("td", {}, el("div", { class: "row-actions" }, open, ...(finished ? [csv, json] : []), del)),
  );
  return tr;
}

function updateOverlayButton() {
  const n = state.selected.size;
  const btn = $("#overlay-btn");
  btn.disabled = n < 2;
  btn.textContent = n ? `Overlay selected (${n})` : "Overlay selected";
}

async function overlay() {
  const ids = [...state.selected.keys()];
  if (ids.length < 2) return;
  const signal = $("#overlay-signal").value;
  const joint = Number($("#overlay-joint").value);
  const traces = [];
  const rows = [];
  let unit = "";
  for (const [i, id] of ids.entries()) {
    let d;
    let info;
    try {
      [d, info] = await Promise.all([fetchData(id), api.get(`/api/runs/${id}`, `Loading run ${id}`)]);
    } catch (err) {
      reportError(err);
      continue;
    }
    const s = overlaySeries(signal, joint, d);
    unit = s.unit;
    const label = state.selected.get(id) || `#${shortId(id)}`;
    // A run without this signal (a Cartesian run has no joint set-point) says so in the
    // legend rather than listing a trace with nothing drawn.
    const name = s.y.some(Number.isFinite) ? label : `${label} (no data for this signal)`;
    traces.push({ x: s.t, y: s.y, name, mode: "lines", line: { color: RUN_COLORS[i % RUN_COLORS.length], width: 1.8 } });
    rows.push([label, info]);
  }
  if (!traces.length) return;
  $("#overlay-empty").hidden = true;
  const div = $("#overlay-plot");
  div.hidden = false;
  const height = NARROW() ? 420 : 440;
  div.style.height = `${height}px`;
  await window.Plotly.react(div, traces, overlayLayout(unit, NARROW(), height), PLOT_CONFIG);
  div.dataset.traces = String(traces.length);
  renderComparison($("#overlay-metrics"), rows);
}

function renderComparison(root, rows) {
  root.textContent = "";
  const wanted = ["final_error", "settling_time", "overshoot", "rms_error", "peak_torque", "task_final_error", "task_rms_error"];
  const keys = wanted.filter((k) => rows.some(([, info]) => info.metrics && info.metrics[k] !== null && info.metrics[k] !== undefined));
  if (!keys.length) return;
  const summary = (v, k) => (Array.isArray(v) ? (v.every(Number.isFinite) ? fmtNum(Math.max(...v.map(Math.abs))) : (/settling/.test(k) ? "not settled" : "—")) : fmtMetric(v));
  root.append(el("h3", { text: "Comparison (largest over the joints)" }));
  const head = el("tr", {}, el("th", { scope: "col", text: "Run" }), ...keys.map((k) => {
    const [label, u] = metricLabel(k);
    return el("th", { scope: "col", class: "num", text: `${label}${u ? ` [${u}]` : ""}` });
  }));
  const body = el("tbody");
  for (const [name, info] of rows) {
    body.append(el("tr", {}, el("th", { scope: "row", text: name }), ...keys.map((k) => el("td", { class: "num", text: summary((info.metrics || {})[k], k) }))));
  }
  root.append(el("div", { class: "table-wrap" }, el("table", { class: "data" }, el("thead", {}, head), body)));
}

// ---------------------------------------------------------------- kinematics

const DEG = Math.PI / 180;
const FK_DEFAULT_RAD = [0.3, -1.2, 1.4, -0.5, 1.1, 0.2];

function unit() {
  return $("#unit-rad").checked ? "rad" : "deg";
}

function toRad(v) {
  return unit() === "deg" ? v * DEG : v;
}

function fromRad(v) {
  return unit() === "deg" ? v / DEG : v;
}

const kin = { fkFields: [], posFields: [], quatFields: [] };

function angleSchema() {
  return unit() === "deg"
    ? { type: "number", minimum: -360, maximum: 360, description: "[deg]" }
    : { type: "number", minimum: -2 * Math.PI, maximum: 2 * Math.PI, description: "[rad]" };
}

function buildKinematics() {
  const root = $("#fk-joints");
  root.textContent = "";
  kin.fkFields = FK_DEFAULT_RAD.map((v, j) => {
    const f = makeField(`q${j + 1}`, { ...angleSchema(), default: Number(fromRad(v).toFixed(4)) }, null, { label: `q${j + 1}` });
    root.append(f.node);
    return f;
  });
  const pos = $("#ik-pos");
  const quat = $("#ik-quat");
  kin.posFields = ["x", "y", "z"].map((a, i) => {
    const f = makeField(`p_${a}`, { type: "number", minimum: -10, maximum: 10, description: "[m]", default: [0.3, 0.2, 0.4][i] }, null, { label: `position ${a}` });
    pos.append(f.node);
    return f;
  });
  pos.append(el("div"));
  kin.quatFields = ["w", "x", "y", "z"].map((a, i) => {
    const f = makeField(`quat_${a}`, { type: "number", minimum: -1, maximum: 1, default: [0, 1, 0, 0][i] }, null, { label: `quaternion ${a}` });
    quat.append(f.node);
    return f;
  });
  for (const r of document.querySelectorAll('input[name="unit"]')) {
    r.addEventListener("change", () => {
      const prev = r.value === "deg" ? "rad" : "deg";
      const values = kin.fkFields.map((f) => Number(f.inputs[0].value));
      const sch = angleSchema();
      for (const [j, f] of kin.fkFields.entries()) {
        Object.assign(f.schema, sch);
        const v = values[j];
        if (Number.isFinite(v)) f.set(Number((prev === "deg" ? v * DEG : v / DEG).toFixed(prev === "deg" ? 6 : 4)));
        const hint = f.node.querySelector(".hint");
        if (hint) hint.textContent = `range ${fmtNum(sch.minimum)} … ${fmtNum(sch.maximum)}`;
        f.node.querySelector(".unit").textContent = `[${unit()}]`;
      }
      if (state.lastIk) renderIk(state.lastIk);
    });
  }
  $("#fk-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    computeFk();
  });
  $("#ik-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    solveIk();
  });
  $("#fk-to-ik").addEventListener("click", () => {
    if (!state.lastFk) {
      notify("Compute a pose first.", "info", "No pose yet");
      return;
    }
    state.lastFk.position.forEach((v, i) => kin.posFields[i].set(Number(v.toFixed(6))));
    state.lastFk.quaternion_wxyz.forEach((v, i) => kin.quatFields[i].set(Number(v.toFixed(6))));
    kin.posFields[0].focus();
  });
}

function summaryError(box, fields) {
  const r = readFields(fields);
  box.hidden = r.ok;
  if (!r.ok) {
    box.textContent = "Fix the highlighted fields first.";
    r.firstBad.focus();
  }
  return r;
}

function matrixTable(T) {
  const t = el("table", { class: "matrix", "aria-label": "Homogeneous transform T_base_flange" });
  for (const row of T) t.append(el("tr", {}, ...row.map((v) => el("td", { text: v.toFixed(5) }))));
  return t;
}

async function computeFk() {
  const r = summaryError($("#fk-summary"), kin.fkFields);
  if (!r.ok) return;
  const q = kin.fkFields.map((f) => toRad(r.values[f.name]));
  const out = $("#fk-result");
  try {
    const res = await api.post("/api/fk", { q }, "Computing the pose");
    state.lastFk = { ...res, q };
    out.textContent = "";
    const p = res.position;
    const qu = res.quaternion_wxyz;
    out.append(
      el("dl", { class: "kv" },
        el("dt", { text: "position [m]" }), el("dd", { "data-fk": "position", text: p.map((v) => v.toFixed(5)).join(", ") }),
        el("dt", { text: "quaternion (w, x, y, z)" }), el("dd", { "data-fk": "quaternion", text: qu.map((v) => v.toFixed(5)).join(", ") })),
      el("div", { class: "small muted", style: "margin-top:8px", text: "T_base_flange" }),
      matrixTable(res.T),
    );
  } catch (err) {
    out.textContent = "";
    out.append(el("div", { class: "callout bad", text: err.message }));
    reportError(err);
    return;
  }
  singularityReport(q);
}

function angleText(v) {
  return unit() === "deg" ? (v / DEG).toFixed(1) : v.toFixed(3); // the column header has the unit
}

async function solveIk() {
  const r = summaryError($("#ik-summary"), [...kin.posFields, ...kin.quatFields]);
  if (!r.ok) return;
  const position = kin.posFields.map((f) => r.values[f.name]);
  const quaternion = kin.quatFields.map((f) => r.values[f.name]);
  const nrm = Math.hypot(...quaternion);
  if (nrm < 1e-9) {
    const box = $("#ik-summary");
    box.hidden = false;
    box.textContent = "The quaternion must not be zero.";
    kin.quatFields[0].showError("The quaternion is zero.");
    kin.quatFields[0].focus();
    return;
  }
  const body = { position, quaternion_wxyz: quaternion.map((v) => v / nrm) };
  if (state.lastFk) body.q_ref = state.lastFk.q;
  const out = $("#ik-result");
  try {
    const res = await api.post("/api/ik", body, "Solving the inverse kinematics");
    state.lastIk = res;
    renderIk(res);
  } catch (err) {
    out.textContent = "";
    out.append(el("div", { class: "callout bad", text: err.message }));
    reportError(err);
  }
}

function renderIk(res) {
  const out = $("#ik-result");
  out.textContent = "";
  const sols = res.solutions || [];
  const valid = sols.filter((s) => s.valid);
  const nearestIdx = res.nearest_index;
  if (!valid.length) {
    out.append(el("div", { class: "callout bad", "data-ik": "unreachable", text: "Unreachable: none of the eight branches reaches this pose (it lies outside the workspace or beyond the joint limits)." }));
  } else {
    out.append(el("div", { class: "callout ok", "data-ik": "reachable", text: `${valid.length} of 8 branches reach this pose.` }));
  }
  const head = el("tr", {},
    el("th", { scope: "col", text: "#" }),
    el("th", { scope: "col", text: "Shoulder" }),
    el("th", { scope: "col", text: "Wrist" }),
    el("th", { scope: "col", text: "Elbow" }),
    el("th", { scope: "col", text: "Valid" }),
    ...[1, 2, 3, 4, 5, 6].map((j) => el("th", { scope: "col", class: "num", text: `q${j} ${unit() === "deg" ? "[°]" : "[rad]"}` })),
    el("th", { scope: "col", text: "" }));
  const body = el("tbody");
  for (const s of sols) {
    const { shoulder: sh, wrist: wr, elbow: elb } = s.labels;
    const row = el("tr", { class: s.valid ? "" : "invalid", "data-branch": String(s.index) });
    const use = el("button", { type: "button", class: "btn small", text: "Use", "aria-label": `Load solution ${s.index} into forward kinematics` });
    use.addEventListener("click", () => {
      s.q.forEach((v, j) => kin.fkFields[j].set(Number(fromRad(v).toFixed(unit() === "deg" ? 4 : 6))));
      computeFk();
    });
    row.append(
      el("td", { class: "mono" }, String(s.index), s.index === nearestIdx && s.valid ? el("span", { class: "nearest-tag", text: "nearest" }) : null),
      el("td", { class: "lbl", text: sh }), el("td", { class: "lbl", text: wr }), el("td", { class: "lbl", text: elb }),
      el("td", { class: s.valid ? "valid-yes" : "valid-no", text: s.valid ? "valid" : "unreachable" }),
      ...[0, 1, 2, 3, 4, 5].map((j) => el("td", { class: "num", text: s.valid && s.q ? angleText(s.q[j]) : "—" })),
      el("td", {}, s.valid && s.q ? use : null),
    );
    body.append(row);
  }
  out.append(el("div", { class: "table-wrap" }, el("table", { class: "data ik-table" }, el("thead", {}, head), body)));
}

async function singularityReport(q) {
  const out = $("#sing-result");
  let s;
  try {
    s = await api.post("/api/singularity", { q }, "Computing the singularity report");
  } catch (err) {
    out.textContent = "";
    out.append(el("div", { class: "callout bad", text: err.message }));
    reportError(err);
    return;
  }
  out.textContent = "";
  const nearOf = (k) => s[`near_${k}`];
  const num = (v, u) => (typeof v === "number" ? `${Number.isFinite(v) ? fmtNum(v) : "∞"}${u ? ` ${u}` : ""}` : "—");
  const factors = [
    ["shoulder", "Shoulder", "distance of the wrist centre from the shoulder-singular plane", s.shoulder, "m"],
    ["elbow", "Elbow", "distance of the elbow from the shoulder–wrist line", s.elbow, "m"],
    ["wrist", "Wrist", "angle between the joint-6 and joint-4 axes", s.wrist, "rad"],
  ];
  const body = el("tbody");
  for (const [k, name, what, v, u] of factors) {
    const near = nearOf(k);
    body.append(el("tr", { "data-factor": k, class: near ? "near" : "" },
      el("th", { scope: "row" }, el("div", { text: name }), el("div", { class: "muted small", text: what })),
      el("td", { class: "num", text: num(v, u) + (u === "rad" && typeof v === "number" ? ` (${(v / DEG).toFixed(1)}°)` : "") }),
      el("td", {}, el("span", { class: `chip ${near ? "interrupted" : "completed"}`, text: near ? "near" : "clear" }))));
  }
  out.append(el("div", { class: "table-wrap" }, el("table", { class: "data sing-table" },
    el("thead", {}, el("tr", {}, el("th", { scope: "col", text: "Factor of det J" }), el("th", { scope: "col", class: "num", text: "Value" }), el("th", { scope: "col", text: "" }))),
    body)));
  out.append(el("dl", { class: "kv", style: "margin-top:10px" },
    el("dt", { text: "det J" }), el("dd", { text: num(s.det, "m³") }),
    el("dt", { text: "manipulability √det(J Jᵀ)" }), el("dd", { text: num(s.manipulability) }),
    el("dt", { text: "condition number of J" }), el("dd", { text: num(s.condition) })));
  const nearList = factors.filter(([k]) => nearOf(k)).map(([, name]) => name.toLowerCase());
  if (s.near) {
    out.append(el("div", { class: "callout warn", "data-sing": "near", text: `Near ${/^[aeiou]/.test(nearList[0]) ? "an" : "a"} ${nearList.join(" and ")} singularity: the arm loses a direction of motion and joint velocities grow without bound along it.` }));
  } else {
    out.append(el("div", { class: "callout ok", "data-sing": "regular", text: "Regular configuration: no singularity nearby." }));
  }
}

// ---------------------------------------------------------------- scene

async function loadSceneInfo() {
  try {
    state.scene = await api.get("/api/scene", "Locating the 3D scene");
  } catch (err) {
    state.scene = { enabled: false, error: err.message };
  }
  const s = state.scene;
  const link = $("#scene-open");
  if (s.enabled) {
    s.href = s.url || `${location.protocol}//${location.hostname}:${s.port}`;
    link.href = s.href;
    link.hidden = false;
  } else {
    link.hidden = true;
  }
}

async function ensureScene() {
  if (!state.scene) await loadSceneInfo();
  const wrap = $("#scene-frame-wrap");
  if (wrap.querySelector("iframe")) return;
  const s = state.scene;
  if (!s.enabled) {
    $("#scene-empty").textContent = s.error
      ? `The 3D scene is not available: ${s.error}`
      : "The 3D scene is turned off on this server (UR5_SCENE_ENABLED=false).";
    return;
  }
  $("#scene-empty").remove();
  wrap.append(el("iframe", { src: s.href, title: "UR5 3D scene (viser)", allow: "fullscreen" }));
  $("#scene-note").textContent = hasPath("/api/scene/playback", "post") ? "Open a run and press “Play in 3D scene” to replay it here." : "";
}

// ---------------------------------------------------------------- start

async function loadCatalog() {
  try {
    const [ctrls, scen] = await Promise.all([
      api.get("/api/controllers", "Loading the controllers"),
      api.get("/api/scenarios", "Loading the experiments").catch((err) => {
        reportError(err);
        return [];
      }),
    ]);
    state.controllers = Array.isArray(ctrls) ? ctrls : ctrls.controllers || ctrls.items || [];
    state.scenarios = Array.isArray(scen) ? scen : scen.scenarios || scen.items || [];
  } catch (err) {
    $("#catalog").textContent = "";
    $("#catalog").append(el("p", { class: "callout bad", text: err.message }));
    $("#presets").textContent = "";
    reportError(err);
    return;
  }
  renderCatalog();
  renderPresets();
  if (NARROW()) $("#presets-details").open = false; // keep the form near the top on phones
  if (state.controllers.length && !state.controller) selectController(state.controllers.find((c) => familyOf(c) === "regulation")?.id || state.controllers[0].id);
}

async function main() {
  initTabs();
  buildKinematics();
  $("#run-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    if (!state.controller) return;
    const body = collectForm();
    if (body) launch(body, controllerTitle(state.controller.id));
  });
  $("#reset-defaults").addEventListener("click", () => {
    if (state.controller) selectController(state.controller.id, { focusForm: true });
  });
  $("#live-cancel").addEventListener("click", cancelRun);
  $("#live-play").addEventListener("click", () => state.run && playInScene(state.run.id));
  $("#runs-refresh").addEventListener("click", loadRuns);
  $("#runs-prev").addEventListener("click", () => { state.runsOffset = Math.max(0, state.runsOffset - state.runsLimit); loadRuns(); });
  $("#runs-next").addEventListener("click", () => { state.runsOffset += state.runsLimit; loadRuns(); });
  $("#overlay-btn").addEventListener("click", overlay);
  for (const sel of ["#overlay-signal", "#overlay-joint"]) {
    $(sel).addEventListener("change", () => { if (!$("#overlay-plot").hidden) overlay(); });
  }
  window.addEventListener("hashchange", () => showView(location.hash.slice(1), { push: false }));
  let resizeTimer = null;
  window.addEventListener("resize", () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => redrawLivePlot(), 200);
  });
  checkHealth();
  try {
    state.openapi = await api.get("/openapi.json", "Reading the API description");
  } catch {
    state.openapi = null; // forms fall back to built-in bounds; the server still validates
  }
  await Promise.all([loadCatalog(), loadSceneInfo()]);
  showView(location.hash.slice(1) || "control", { push: false });
  document.body.dataset.ready = "true";
}

window.addEventListener("DOMContentLoaded", () => {
  main().catch((err) => notify(`The dashboard could not start: ${err.message}`));
});
