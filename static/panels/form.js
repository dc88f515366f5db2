// The launch form: the chosen controller's law and parameters (from its JSON schema), the
// simulation and plant fields (from the run request's schema), checked before anything is
// sent; the server's refusals land next to the same fields.
import { ApiError, createRun } from "../api.js";
import { $, el } from "../dom.js";
import { reachWarning } from "../format.js";
import { makeField, nestDotted, plainSchema, readFields, schemaLeaves } from "../forms.js";
import { renderLaw } from "../law.js";
import { reportError } from "../notices.js";
import { controllerTitle, store } from "../state.js";
import { environmentBody, isDefaultEnvironment } from "./environment.js";

/** [Hz] output grid of runs launched here: 100 samples per second draw smoothly (the
 * simulation itself is error-controlled). */
export const DASHBOARD_OUTPUT_RATE = 100;

const SIM_FIELDS = {
  duration: "Duration",
  q0: "Initial configuration q₀",
  output_rate: "Output rate",
  control_rate: "Control rate",
  torque_limits: "Saturate torques at the joint limits",
};
const GROUP_LABELS = { plant: "Plant", model: "Controller model" };
const LEAF_LABELS = {
  "payload.mass": "Payload mass",
  "payload.com": "Payload centre of mass",
  "scale.mass": "Mass factor",
  "scale.com": "COM factor",
  "scale.inertia": "Inertia factor",
};

/** The controller model set by "Use this model" (Identification): {links, label} or null. */
let identifiedModel = null;

/** The note above the plant fields naming the model the form holds, with a way back. */
function renderModelSource() {
  let note = $("#model-source");
  if (!note) {
    note = el("div", { id: "model-source", class: "callout small" });
    $("#plant-details").before(note);
  }
  note.textContent = "";
  note.hidden = !identifiedModel;
  note.dataset.model = identifiedModel ? "identified" : "nominal";
  if (!identifiedModel) return;
  const clear = el("button", { type: "button", class: "btn small", id: "model-clear", text: "Use the nominal model" });
  clear.addEventListener("click", () => useModel(null));
  note.append(el("span", { text: `Controller model: identified (${identifiedModel.label}); the controller model fields below apply on top of it. ` }), clear);
}

/** Make `links` (a run request's model.links) the controller model of the runs launched
 * here, or go back to the nominal model with null. */
export function useModel(links, label = "") {
  identifiedModel = links ? { links, label } : null;
  if ($("#plant-details")) renderModelSource();
}

function withModel(body) {
  if (identifiedModel) body.model = { ...(body.model || {}), links: identifiedModel.links };
  return body;
}

let paramFields = [];
let simFields = [];
let plantFields = [];
const allFields = () => [...paramFields, ...simFields, ...plantFields];

/** "Plant: Payload mass" for a plant/model field's dotted name. */
function prettyPath(path) {
  const [group, ...rest] = path.split(".");
  const leaf = LEAF_LABELS[rest.join(".")] || rest.join(" ").replace(/_/g, " ");
  return `${GROUP_LABELS[group] || group}: ${leaf}`;
}

function buildParams(c, values) {
  const root = $("#param-fields");
  root.textContent = "";
  paramFields = Object.entries(c.schema.properties).map(([name, s]) => makeField(name, s, c.schema));
  for (const f of paramFields) {
    if (values && f.name in values) f.set(values[f.name]);
    root.append(f.node);
  }
  if (!paramFields.length) root.append(el("p", { class: "muted small", text: "This controller has no parameters." }));
}

function simField(name, schema, root, scenario) {
  const s = { ...plainSchema(schema, root) };
  const opts = { label: SIM_FIELDS[name] };
  if (name === "control_rate") {
    opts.placeholder = "continuous";
  } else if (name === "torque_limits") {
    s.default = Boolean(s.default);
    opts.wide = true;
  } else if (name === "output_rate") {
    s.default = DASHBOARD_OUTPUT_RATE;
  } else if (name === "duration") {
    // The value that will run: the experiment's, or the server's default (its API
    // description states it); emptied, the server's default applies.
    s.default = scenario?.duration ?? serverDefault(s);
    s.nullable = true;
    opts.placeholder = "server default";
  } else if (name === "q0") {
    opts.placeholder = "default";
    opts.optional = true;
    if (scenario?.q0) s.default = scenario.q0;
  }
  return makeField(name, s, null, opts);
}

/** The default a run request field's description states ("...; default 10 s"), or null. */
export function serverDefault(s) {
  const m = /default (?:is )?([-+0-9.,e]+)/i.exec(s.description || "");
  const x = m ? Number(m[1].replace(/,/g, "")) : NaN;
  return Number.isFinite(x) ? x : null;
}

/** A plant/model field's value in an experiment's spec ({scaled, payload}), or undefined. */
function specValue(spec, path) {
  const [, ...rest] = path.split(".");
  let node = spec;
  for (const part of rest) node = node?.[part === "scale" ? "scaled" : part] ?? node?.[part];
  if (Array.isArray(node) && node.length === 6 && node.every((x) => x === node[0])) return node[0];
  return node;
}

function buildSimAndPlant(scenario, values) {
  const sim = $("#sim-fields");
  const plant = $("#plant-fields");
  sim.textContent = "";
  plant.textContent = "";
  simFields = [];
  plantFields = [];
  const rr = store.state.runRequest;
  if (!rr) return; // no API description: the server's defaults apply
  const props = rr.schema.properties;
  for (const name of Object.keys(SIM_FIELDS).filter((n) => props[n])) {
    const f = simField(name, props[name], rr.root, scenario);
    if (values && values[name] !== null && values[name] !== undefined) f.set(values[name]);
    simFields.push(f);
    sim.append(f.node);
  }
  for (const group of ["plant", "model"]) {
    const leaves = schemaLeaves(group, props[group], rr.root);
    plant.append(el("div", { class: "field wide" }, el("div", { class: "label", text: GROUP_LABELS[group] })));
    for (const [path, s0] of leaves) {
      const s = { ...s0 };
      // The nominal plant: no payload, unscaled parameters (the schema's required fields
      // and default factories have no default of their own).
      if (s.default === undefined) s.default = /payload\.com$/.test(path) ? [0, 0, 0] : /payload\.mass$/.test(path) ? 0 : undefined;
      const f = makeField(path, s, null, { label: prettyPath(path).split(": ")[1] });
      f.group = group;
      const v = scenario ? specValue(scenario[group], path) : undefined;
      if (v !== undefined && v !== null) f.set(v);
      // An experiment's plant/model is its own: what differs from it is sent.
      f.loaded = v ?? s.default;
      plantFields.push(f);
      plant.append(f.node);
    }
  }
}

function build({ draft, controllers }) {
  const c = controllers.find((x) => x.id === draft?.controller);
  if (!c) return;
  $("#ctrl-empty").hidden = true;
  $("#run-form").hidden = false;
  $("#ctrl-section").textContent = `§ ${c.section}`;
  $("#ctrl-title").textContent = c.title;
  $("#ctrl-id").textContent = c.id;
  $("#ctrl-desc").textContent = c.description;
  renderLaw($("#ctrl-law"), c.law);
  // An experiment's parameters over the controller's defaults: what will run.
  buildParams(c, draft.scenario ? { ...c.defaults, ...draft.scenario.params } : draft.params);
  buildSimAndPlant(draft.scenario || null, draft.sim);
  renderModelSource();
  const tag = $("#ctrl-experiment");
  const sc = draft.scenario;
  tag.hidden = !sc;
  tag.textContent = sc ? `Experiment § ${sc.section} · ${sc.title}: these are its values; change any and launch.` : "";
  if (sc?.plant && Object.keys(sc.plant).length || sc?.model && Object.keys(sc.model).length) $("#plant-details").open = true;
  updateReach();
  $("#form-summary").hidden = true;
  if (draft.focus) (paramFields[0] || simFields[0])?.focus();
}

function fieldName(f) {
  return f.group ? prettyPath(f.name) : f.node.querySelector("label, .label")?.firstChild?.textContent || f.name;
}

/** The run request of the form, or null (and the fields to fix shown) when one is invalid. */
function collect() {
  const all = allFields();
  const r = readFields(all);
  const box = $("#form-summary");
  if (!r.ok) {
    const bad = all.filter((f) => f.node.querySelector('[aria-invalid="true"]'));
    box.hidden = false;
    box.textContent = `Not launched: fix ${bad.length === 1 ? "this field" : `these ${bad.length} fields`} first — ${bad.map(fieldName).join(", ")}.`;
    if (bad.some((f) => f.group)) $("#plant-details").open = true;
    r.firstBad.focus();
    return null;
  }
  const environment = environmentBody();
  if (!environment) {
    box.hidden = false;
    box.textContent = "Not launched: fix the highlighted box fields of the environment first.";
    $("#run-env-details").open = true;
    return null;
  }
  box.hidden = true;
  const params = Object.fromEntries(paramFields.map((f) => [f.name, r.values[f.name]]));
  const sc = store.state.draft.scenario;
  const body = sc ? { scenario: sc.id, params } : { controller: store.state.draft.controller, params };
  for (const f of simFields) {
    const v = r.values[f.name];
    if (v !== undefined && !(f.schema.type === "boolean" && v === false)) body[f.name] = v;
  }
  // A plant or model group is sent only when one of its values differs from the nominal.
  const groups = nestDotted(plantFields.map((f) => [f.name, r.values[f.name]]));
  for (const [g, value] of Object.entries(groups)) {
    const nominal = (f) => JSON.stringify(f.loaded ?? null) === JSON.stringify(r.values[f.name] ?? null);
    const changed = plantFields.some((f) => f.group === g && !nominal(f));
    if (changed) body[g] = value;
  }
  if (!isDefaultEnvironment()) body.environment = environment; // else the server's default: the same
  return withModel(body);
}

/**
 * What the form shows, every field as displayed (the Analysis panel analyses exactly this):
 * {controller, params, control_rate, plant?, model?}, a plant/model group whenever one of its
 * fields differs from the nominal arm (an experiment's own included); null while the form
 * holds no controller or a field is invalid.
 */
export function shownValues() {
  const { draft } = store.state;
  if (!draft || $("#run-form").hidden) return null;
  const r = readFields(allFields());
  if (!r.ok) return null;
  const out = { controller: draft.controller, params: Object.fromEntries(paramFields.map((f) => [f.name, r.values[f.name]])) };
  out.control_rate = simFields.find((f) => f.name === "control_rate") ? r.values.control_rate ?? null : null;
  const groups = nestDotted(plantFields.map((f) => [f.name, r.values[f.name]]));
  for (const [g, value] of Object.entries(groups)) {
    const blank = (v) => v === undefined || v === null || v === false; // an unset field or box
    const same = (f, v) => (blank(v) && blank(f.schema.default)) || JSON.stringify(f.schema.default) === JSON.stringify(v);
    const nominal = (f) => same(f, r.values[f.name]);
    if (plantFields.some((f) => f.group === g && !nominal(f))) out[g] = value;
  }
  return withModel(out);
}

/** Put a 422's messages next to their fields; false if none of them has a field here. */
function showServerFieldErrors(err) {
  if (!(err instanceof ApiError) || !err.fields.length) return false;
  let shown = false;
  const all = allFields();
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

/** POST the run request `body`, then show the run (named `label`) in the Control view. */
export async function launch(body, label) {
  form.lastBody = body; // what was sent (the e2e tests compare it with the run's config)
  const btn = $("#launch");
  btn.disabled = true;
  try {
    const { id } = await createRun(body);
    store.set({ view: "control", shown: { id, label } });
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

/** The Cartesian target's reach, warned about before launch (the run would end far off). */
function updateReach() {
  const box = $("#reach-warning");
  const f = paramFields.find((x) => x.name === "p_d");
  const msg = f ? reachWarning(f.inputs.map((i) => Number(i.value))) : "";
  box.hidden = !msg;
  box.textContent = msg;
}

export const form = { lastBody: null };

/** Launch what the form holds (an experiment's ▶ loads it first); false if a field is bad. */
export function submitForm() {
  const { draft, controllers } = store.state;
  if (!draft) return false;
  const body = collect();
  if (!body) return false;
  launch(body, draft.scenario ? `${draft.scenario.section} ${draft.scenario.title}` : controllerTitle(controllers, draft.controller));
  return true;
}

export function initForm() {
  $("#param-fields").addEventListener("input", updateReach);
  store.subscribe(["draft"], build);
  $("#run-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    submitForm();
  });
  $("#reset-defaults").addEventListener("click", () => {
    const { draft } = store.state;
    if (draft) store.set({ draft: { controller: draft.controller, scenario: draft.scenario, focus: true } });
  });
}
