// The run history (paged, newest first; open, download, delete) and the overlay of several
// runs on the same axes with their metrics side by side.
import { deleteRun, getRun, listRuns, runController, runData, runDuration, runFiles } from "../api.js";
import { $, el, isNarrow } from "../dom.js";
import { finalErrorSummary, fmtDate, fmtMetric, fmtNum, metricHeading, shortId } from "../format.js";
import { notify, reportError } from "../notices.js";
import { PLOT_CONFIG, RUN_COLORS, overlayLayout, overlaySeries } from "../plots.js";
import { controllerTitle, store } from "../state.js";
import { setEnvironment } from "./environment.js";

const LIVE = new Set(["queued", "running"]);
const PAGE = 15;
const FOLLOW_PERIOD = 1500; // [ms] the listing refreshes while a run in it computes
const COMPARED = ["final_error", "settling_time", "overshoot", "rms_error", "peak_torque", "task_final_error", "task_rms_error"];

let offset = 0;
let listing = 0; // sequence number of the latest listing asked for
let followTimer = null;
const selected = new Map(); // run id -> label, for the overlay

function updateOverlayButton() {
  const n = selected.size;
  const btn = $("#overlay-btn");
  btn.disabled = n < 2;
  btn.textContent = n ? `Overlay selected (${n})` : "Overlay selected";
}

function openRun(r) {
  const id = r.id;
  const ctrl = runController(r);
  // The form shows the run's controller with the run's parameters, and its environment.
  if (store.state.controllers.some((c) => c.id === ctrl)) store.set({ draft: { controller: ctrl, params: r.config.params } });
  if (r.config?.environment) setEnvironment(r.config.environment);
  store.set({ view: "control", shown: { id } });
}

function deleteButton(id) {
  const del = el("button", { type: "button", class: "btn small danger-ghost", text: "Delete", "aria-label": `Delete run ${id}` });
  let armed = null; // a first click arms it for 4 s; the second deletes
  del.addEventListener("click", async () => {
    if (!armed) {
      del.textContent = "Confirm delete";
      armed = setTimeout(() => { del.textContent = "Delete"; armed = null; }, 4000);
      return;
    }
    clearTimeout(armed);
    try {
      await deleteRun(id);
      selected.delete(id);
      notify(`Run ${id} was deleted.`, "info", "Deleted");
      loadRuns();
    } catch (err) {
      reportError(err);
    }
  });
  return del;
}

function runRow(r) {
  const id = r.id;
  const title = controllerTitle(store.state.controllers, runController(r));
  const scenario = r.request.scenario;
  const label = `#${shortId(id)} ${title}`;
  const tr = el("tr", { "data-run": String(id) });
  const box = el("input", { type: "checkbox", "aria-label": `Select run ${id} for the overlay` });
  box.checked = selected.has(id);
  box.disabled = r.status !== "completed" && r.status !== "diverged";
  tr.classList.toggle("selected", box.checked);
  box.addEventListener("change", () => {
    if (box.checked) selected.set(id, label);
    else selected.delete(id);
    tr.classList.toggle("selected", box.checked);
    updateOverlayButton();
  });
  const open = el("button", { type: "button", class: "btn small", text: "Open", "aria-label": `Open run ${id}` });
  open.addEventListener("click", () => openRun(r));
  const files = runFiles(id);
  const csv = el("a", { class: "btn small", href: files.csv, download: `ur5-run-${id}.csv`, text: "CSV", "aria-label": `Download run ${id} as CSV` });
  const json = el("a", { class: "btn small", href: files.json, download: `ur5-run-${id}.json`, text: "JSON", "aria-label": `Download run ${id} as JSON` });
  const live = LIVE.has(r.status);
  const fe = finalErrorSummary(r.metrics);
  const duration = runDuration(r);
  tr.append(
    el("td", {}, box),
    el("td", { class: "mono", title: String(id), text: `#${shortId(id)}` }),
    el("td", {}, el("span", { text: title }), scenario ? el("span", { class: "muted small", text: ` · experiment ${scenario}` }) : null),
    el("td", {}, el("span", { class: `chip ${r.status}`, text: r.status + (live ? ` ${Math.round(100 * r.progress)} %` : "") })),
    el("td", { class: "small", text: fmtDate(r.created_at) }),
    el("td", { class: "num", text: duration ? `${fmtNum(duration)} s` : "—" }),
    el("td", { class: "num", "data-final-error": fe === null ? "" : fe[1], text: fe === null ? "—" : `${fmtNum(fe[0])} ${fe[1]}` }),
    el("td", {}, el("div", { class: "row-actions" }, open, ...(live ? [] : [csv, json]), deleteButton(id))),
  );
  return tr;
}

async function loadRuns() {
  const body = $("#runs-body");
  const seq = ++listing;
  let page;
  try {
    page = await listRuns(PAGE, offset);
  } catch (err) {
    if (seq !== listing) return;
    body.textContent = "";
    body.append(el("tr", {}, el("td", { colspan: "8", class: "muted", text: err.message })));
    reportError(err);
    return;
  }
  if (seq !== listing) return; // a newer listing is on its way
  const { items, total } = page;
  body.textContent = "";
  if (!items.length) {
    body.append(el("tr", {}, el("td", { colspan: "8", class: "muted", text: offset ? "No older runs." : "No runs yet: launch one from the Control view." })));
  }
  for (const r of items) body.append(runRow(r));
  const to = offset + items.length;
  $("#runs-page").textContent = items.length ? `${offset + 1}–${to} of ${total}` : "";
  // Follow runs that are still computing (only while this view is on screen).
  clearTimeout(followTimer);
  if (items.some((r) => LIVE.has(r.status))) {
    followTimer = setTimeout(() => { if (store.state.view === "runs") loadRuns(); }, FOLLOW_PERIOD);
  }
  $("#runs-prev").disabled = offset === 0;
  $("#runs-next").disabled = to >= total;
  updateOverlayButton();
}

function renderComparison(root, rows) {
  root.textContent = "";
  const keys = COMPARED.filter((k) => rows.some(([, info]) => info.metrics && info.metrics[k] !== null && info.metrics[k] !== undefined));
  if (!keys.length) return;
  const summary = (v, k) => (Array.isArray(v) ? (v.every(Number.isFinite) ? fmtNum(Math.max(...v.map(Math.abs))) : (/settling/.test(k) ? "not settled" : "—")) : fmtMetric(v));
  root.append(el("h3", { text: "Comparison (largest over the joints)" }));
  const head = el("tr", {}, el("th", { scope: "col", text: "Run" }), ...keys.map((k) => el("th", { scope: "col", class: "num", text: metricHeading(k) })));
  const body = el("tbody");
  for (const [name, info] of rows) {
    body.append(el("tr", {}, el("th", { scope: "row", text: name }), ...keys.map((k) => el("td", { class: "num", text: summary((info.metrics || {})[k], k) }))));
  }
  root.append(el("div", { class: "table-wrap" }, el("table", { class: "data" }, el("thead", {}, head), body)));
}

async function overlay() {
  const ids = [...selected.keys()];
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
      [d, info] = await Promise.all([runData(id), getRun(id)]);
    } catch (err) {
      reportError(err);
      continue;
    }
    const s = overlaySeries(signal, joint, d);
    unit = s.unit;
    const label = selected.get(id);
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
  const narrow = isNarrow();
  const height = narrow ? 420 : 440;
  div.style.height = `${height}px`;
  await window.Plotly.react(div, traces, overlayLayout(unit, narrow, height), PLOT_CONFIG);
  div.dataset.traces = String(traces.length);
  renderComparison($("#overlay-metrics"), rows);
}

export function initHistory() {
  store.subscribe(["view"], ({ view }) => {
    if (view !== "runs") return;
    loadRuns();
    if (!$("#overlay-plot").hidden) window.Plotly?.Plots.resize($("#overlay-plot"));
  });
  $("#runs-refresh").addEventListener("click", loadRuns);
  $("#runs-prev").addEventListener("click", () => { offset = Math.max(0, offset - PAGE); loadRuns(); });
  $("#runs-next").addEventListener("click", () => { offset += PAGE; loadRuns(); });
  $("#overlay-btn").addEventListener("click", overlay);
  for (const sel of ["#overlay-signal", "#overlay-joint"]) {
    $(sel).addEventListener("change", () => { if (!$("#overlay-plot").hidden) overlay(); });
  }
}
