// The metrics of the run on screen (store.runInfo): per-joint and scalar metrics, the ILC
// convergence condition and iterations, the run's other events, the solver's counts.
import { $, el } from "../dom.js";
import { fmtMetric, fmtNum, ilcVerdict, metricHeading, metricKeys, metricLabel } from "../format.js";
import { store } from "../state.js";
import { environmentDetail } from "./environment.js";

const INFO_LABELS = {
  solver: "Integrator",
  steps: "Integrator steps",
  dynamics_evaluations: "Dynamics evaluations",
  jacobian_evaluations: "Jacobian evaluations",
  wall_time: "Wall time [s]",
  real_time_factor: "Faster than real time by",
  samples: "Output samples",
};

function perJointTable(m, keys) {
  const head = el("tr", {}, el("th", { scope: "col", text: "Per joint" }),
    ...[1, 2, 3, 4, 5, 6].map((j) => el("th", { scope: "col", class: "num", text: `J${j}` })));
  const body = el("tbody");
  for (const k of keys) {
    body.append(el("tr", { "data-metric": k },
      el("th", { scope: "row", text: metricHeading(k) }),
      // Four significant digits keep the six columns readable; the title has them all.
      ...m[k].map((v) => el("td", {
        class: typeof v === "number" ? "num" : "num word", title: typeof v === "number" ? String(v) : "",
        text: v === null && /settling/.test(k) ? "not settled" : fmtMetric(v, 4),
      }))));
  }
  return el("div", { class: "table-wrap" }, el("table", { class: "data metrics-table" }, el("thead", {}, head), body));
}

function renderMetrics(root, info) {
  const m = info.metrics;
  if (!m || !Object.keys(m).length) {
    root.append(el("p", { class: "muted small", text: "The server reported no metrics for this run." }));
    return;
  }
  root.append(el("h3", { text: "Metrics" }));
  const keys = metricKeys(m);
  const vecKeys = keys.filter((k) => Array.isArray(m[k]) && m[k].length === 6);
  const scalarKeys = keys.filter((k) => !Array.isArray(m[k]) && typeof m[k] !== "object");
  const otherKeys = keys.filter((k) => !vecKeys.includes(k) && !scalarKeys.includes(k));
  if (vecKeys.length) root.append(perJointTable(m, vecKeys));
  if (!scalarKeys.length && !otherKeys.length) return;
  const dl = el("dl", { class: "kv" });
  for (const k of scalarKeys) dl.append(el("dt", { text: metricHeading(k) }), el("dd", { "data-metric": k, text: fmtMetric(m[k]) }));
  for (const k of otherKeys) {
    const text = Array.isArray(m[k]) ? m[k].map((v) => fmtMetric(v)).join(", ") : JSON.stringify(m[k]);
    dl.append(el("dt", { text: metricLabel(k)[0] }), el("dd", { "data-metric": k, text }));
  }
  root.append(dl);
}

/** ur5core's ILCBound.to_dict(kp): {alpha, kp_min, gamma, gamma_min, samples, source, kp,
 * satisfied, contraction}. */
function renderIlcBound(root, b, errors) {
  root.append(el("h3", { text: "ILC convergence condition" }));
  const dl = el("dl", { class: "kv", "data-ilc-bound": "" });
  dl.append(
    el("dt", { text: "condition" }), el("dd", { text: `λmin(Kp) > α and γ ≥ ${fmtNum(b.gamma_min)}` }),
    el("dt", { text: "α = max ‖∂g/∂q‖ (computed)" }), el("dd", { "data-info": "alpha", text: `${fmtNum(b.alpha)} N·m/rad (over ${b.samples} configurations)` }),
    el("dt", { text: "this run" }), el("dd", { text: `Kp = ${fmtNum(b.kp)}, γ = ${fmtNum(b.gamma)}` }),
    el("dt", { text: "contraction factor" }), el("dd", { text: fmtNum(b.contraction) }),
  );
  root.append(dl);
  const verdict = ilcVerdict(b, errors);
  root.append(el("div", {
    class: `callout ${verdict.kind}`, "data-ilc-satisfied": String(b.satisfied), text: verdict.text,
  }));
  root.append(el("p", { class: "muted small", text: `Source: ${b.source}.` }));
}

/** Events of kind "ilc_update": data {iteration, error, error_norm, speed_norm, u_hat}. */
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
    const d = e.data;
    body.append(el("tr", { "data-iteration": String(d.iteration) },
      el("td", { class: "mono", text: String(d.iteration) }),
      el("td", { class: "num", text: fmtMetric(e.t) }),
      el("td", { class: "num", text: fmtMetric(d.error_norm) }),
      el("td", { class: "num", text: fmtMetric(d.speed_norm) }),
      el("td", { class: "num", text: fmtMetric(Math.hypot(...d.u_hat)) })));
  }
  root.append(el("div", { class: "table-wrap" }, el("table", { class: "data ilc-table" }, el("thead", {}, head), body)));
}

function flatEntries(obj, prefix = "", out = []) {
  for (const [k, v] of Object.entries(obj)) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v)) flatEntries(v, key, out);
    else out.push([key, v]);
  }
  return out;
}

function renderSolverInfo(root, info) {
  const det = el("details", { class: "solver-info" }, el("summary", { class: "small", text: "Solver details" }));
  const dl = el("dl", { class: "kv run-info" });
  for (const [k, v] of flatEntries(info)) {
    const shown = Array.isArray(v) ? (v.length > 12 ? `${v.length} values` : v.map((x) => fmtMetric(x)).join(", ")) : fmtMetric(v);
    dl.append(el("dt", { text: INFO_LABELS[k] || k.replace(/_/g, " ") }), el("dd", { "data-info": k, text: k === "real_time_factor" && typeof v === "number" ? `${fmtNum(v)}×` : shown }));
  }
  det.append(dl);
  root.append(det);
}

function renderRunInfo(root, view) {
  const { ilc_bound: bound, ...info } = view.info || {};
  const iterations = view.events.filter((e) => e.kind === "ilc_update");
  if (bound) renderIlcBound(root, bound, iterations.map((e) => e.data.error_norm));
  if (iterations.length) renderIterations(root, iterations);
  const others = view.events.filter((e) => e.kind !== "ilc_update");
  if (others.length) {
    root.append(el("h3", { text: `Events (${others.length})` }));
    const ul = el("ul", { class: "small mono events" });
    for (const e of others.slice(0, 50)) ul.append(el("li", { text: `t = ${fmtNum(e.t)} s · ${e.kind}` }));
    root.append(ul);
  }
  if (view.config) {
    root.append(el("p", { class: "small", "data-run-environment": "", text: `Contact check against: ${environmentDetail(view.config.environment)}.` }));
  }
  if (Object.keys(info).length) renderSolverInfo(root, info);
}

export function initMetrics() {
  store.subscribe(["runInfo"], ({ runInfo }) => {
    const root = $("#metrics");
    root.textContent = "";
    if (!runInfo) return;
    // Metrics of a run that stopped early (diverged, failed, cancelled) summarise a
    // fragment and mean nothing ("effort 0"): the run panel says why instead.
    if (runInfo.status === "completed") renderMetrics(root, runInfo);
    renderRunInfo(root, runInfo);
  });
}
