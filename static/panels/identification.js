// The Identification view: an identification job (POST /api/identification/jobs: excitation
// design, simulated experiment, estimates with their standard deviations, validation) with
// its progress, then the tables (panels/idnresult.js) and the torque-prediction plot
// (panels/idnplot.js); the import form is panels/idnimport.js.
import { cancelIdentificationJob, runIdentificationJob } from "../api.js";
import { $, el, isNarrow } from "../dom.js";
import { showView } from "../tabs.js";
import { useModel } from "./form.js";
import { initIdentificationImport } from "./idnimport.js";
import { summary, table, whileBusy } from "./idnresult.js";
import { torquePlot } from "./idnplot.js";

/** The request of the form: a payload on the plant, noise on or off, the design's effort. */
function requestOf(form) {
  const raw = form.querySelector("#idn-payload").value.trim();
  const mass = Number(raw);
  const body = {
    excitation: { max_iterations: Number(form.querySelector("#idn-iterations").value) },
    method: form.querySelector("#idn-method").value,
  };
  // Empty or 0: the bare arm. Anything else is sent as typed, so that a negative or
  // non-numeric mass is the server's 422 naming plant.payload.mass, not the bare arm.
  if (raw !== "" && mass !== 0) body.plant = { payload: { mass: Number.isFinite(mass) ? mass : raw } };
  if (!form.querySelector("#idn-noise").checked) body.measurement = null;
  return body;
}

const STAGES = { queued: "Waiting for a free worker", starting: "Starting", design: "Designing the excitation",
  experiment: "Simulating the experiment", identify: "Identifying", validate: "Validating on a second trajectory", done: "Done",
  cancelled: "Cancelled" };

/** A progress bar and its stage, updated by the job's polls, and a Cancel button for the job
 * (enabled once the job exists; a running job stops at its next progress step). */
function progressNode() {
  const bar = el("progress", { id: "idn-progress", max: "1", value: "0" });
  const label = el("span", { class: "muted small", id: "idn-stage", text: STAGES.queued });
  const cancel = el("button", { type: "button", class: "btn", id: "idn-cancel", text: "Cancel", disabled: "" });
  const note = el("span", { class: "small bad", id: "idn-cancel-note", role: "alert" });
  const node = el("div", { class: "idn-progress" }, bar, label, cancel, note);
  let url = null;
  let cancelling = false;
  cancel.addEventListener("click", async () => {
    cancel.disabled = cancelling = true;
    label.textContent = "Cancelling…";
    note.textContent = "";
    try {
      await cancelIdentificationJob(url);
    } catch (err) {
      // 409: it finished meanwhile, and the next poll says how. Otherwise (no answer, the
      // token refused) the job goes on: say why and let the user try again.
      if (err.status !== 409) {
        cancelling = cancel.disabled = false;
        note.textContent = err.message;
      }
    }
  });
  const update = (fraction, stage, job) => {
    bar.value = fraction;
    bar.dataset.stage = stage;
    if (!cancelling) label.textContent = `${STAGES[stage] ?? stage}… ${Math.round(100 * fraction)} %`;
    if (url === null && job) {
      url = job.urls.self;
      cancel.disabled = false;
    }
  };
  return { node, update };
}

/** "Use this model": the consistent standard-parameter set as the Control form's model. */
function useButton(r, request) {
  const mass = request.plant?.payload?.mass;
  const label = `${mass ? `${mass} kg payload experiment` : "nominal arm experiment"}, ${r.method.toUpperCase()}`;
  const button = el("button", { type: "button", class: "btn", id: "idn-use", text: "Use this model" });
  button.addEventListener("click", () => {
    useModel(r.model, label);
    showView("control");
  });
  return el("div", { class: "actions" }, button,
    el("span", { class: "muted small", text: " as the controller model of the runs launched from the Control tab (a physically consistent fit to the estimates)." }));
}

export function initIdentification() {
  const form = $("#idn-form");
  const out = $("#idn-result");
  form.addEventListener("submit", async (ev) => {
    ev.preventDefault();
    const progress = progressNode();
    out.textContent = "";
    out.append(progress.node);
    await whileBusy(form, out, async () => {
      const r = await runIdentificationJob(requestOf(form), progress.update);
      out.textContent = "";
      const plot = torquePlot(r, isNarrow());
      out.append(summary(r), useButton(r, requestOf(form)), ...(plot ? [plot.node] : []), table(r, "idn-table"));
      if (plot) plot.draw();
    });
  });
  initIdentificationImport();
}
