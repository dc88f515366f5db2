// The identification result as tables (shared by the simulated experiment of
// panels/identification.js and the recordings of panels/idnimport.js): a summary, then the
// estimates with σ, σ %, the true values (simulations only) and the error in σ.
import { JobCancelledError } from "../api.js";
import { el, showFailure } from "../dom.js";
import { fmtNum } from "../format.js";

export const sci = (x) => (x === null || x === undefined ? "—" : Number(x).toExponential(3));

/** The summary rows; the design's rows only when the result has a design (simulations). */
export function summary(r) {
  const ratio = r.validation_ratio_to_floor;
  const rows = [];
  if (r.condition !== null && r.condition !== undefined) {
    rows.push(["Condition number (optimized design)", fmtNum(r.condition)],
      ["Condition number (random designs, median)", `${fmtNum(r.condition_random)} (${r.improvement.toFixed(1)}× worse)`]);
  }
  rows.push(
    ["Identified from", r.source],
    ["Samples identified on", String(r.n_samples)],
    ["Condition number of the data", fmtNum(r.data_condition)],
    ["Identified M(q) positive definite on the data", r.positive_definite ? "yes" : "no"],
    ["Residual noise per joint [N·m]", r.sigma.map(sci).join(", ")],
    ["Validation RMS / noise floor (second trajectory)", ratio ? ratio.map((x) => x.toFixed(3)).join(", ") : "—"],
  );
  return el("table", { class: "data", "data-role": "idn-summary" },
    el("tbody", {}, ...rows.map(([k, v]) => el("tr", {}, el("th", { text: k }), el("td", { text: v })))));
}

/** The estimates' table (its id: `id`). */
export function table(r, id) {
  const head = el("tr", {}, ...["parameter", "identified", "σ", "σ [%]", "true", "error / σ"].map((h) => el("th", { text: h })));
  const body = r.parameters.map((p) => el("tr", { "data-name": p.name },
    el("td", { class: "mono small", text: p.name }),
    el("td", { text: sci(p.value) }),
    el("td", { text: sci(p.std) }),
    el("td", { text: p.rel_std === null ? "—" : p.rel_std.toFixed(2) }),
    el("td", { text: sci(p.true) }),
    el("td", { text: p.std > 0 && p.error !== null ? (p.error / p.std).toFixed(2) : "—" })));
  return el("div", { class: "table-wrap" }, el("table", { class: "data", id }, el("thead", {}, head), el("tbody", {}, ...body)));
}

/** Run `work()` for a form: its submit button disabled meanwhile, `out.dataset.state` busy →
 * done, cancelled (a cancelled job), or failed with the error's message shown in `out`. */
export async function whileBusy(form, out, work) {
  const button = form.querySelector("button[type=submit]");
  button.disabled = true;
  out.dataset.state = "busy";
  try {
    await work();
    out.dataset.state = "done";
  } catch (err) {
    if (err instanceof JobCancelledError) {
      out.replaceChildren(el("p", { class: "muted", text: err.message }));
      out.dataset.state = "cancelled";
    } else {
      showFailure(out, err.message);
      out.dataset.state = "failed";
    }
  } finally {
    button.disabled = false;
  }
}
