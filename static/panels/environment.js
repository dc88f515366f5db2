// The environment the arm can hit besides itself: the floor and boxes. One environment for
// the IK table's collision states and for the runs launched here (what a branch is flagged
// against is what a run is checked against), edited in either place; every editor on the
// page shows the same boxes. The floor, when on, is the plane z = 0 of the base frame (the
// base's mounting plane, the API's default); a box is axis-aligned in the base frame.
import { el } from "../dom.js";
import { makeField, readFields } from "../forms.js";

const MAX_BOXES = 16; // the API's limit
const COORD = { type: "number", minimum: -5, maximum: 5 };
const EDGE = { type: "number", exclusiveMinimum: 0, maximum: 5 };
const NEW_BOX = { center: [0.45, 0.1, 0.05], size: [0.3, 0.3, 0.1] };

const env = { floor: true, boxes: [], invalid: false };
let counter = 0;
const editors = new Set(); // {root, fields: [[center, size], ...], render}
const listeners = new Set();

/** Call `fn()` whenever the environment changes (a valid edit, a box added or removed). */
export function onEnvironmentChange(fn) {
  listeners.add(fn);
}

function changed(except) {
  for (const e of editors) if (e !== except) e.render();
  showSummaries();
  for (const fn of listeners) fn();
}

/** Every collapsed editor's heading says what will be checked. */
function showSummaries() {
  if (typeof document === "undefined") return; // node's unit tests
  for (const span of document.querySelectorAll(".env-summary")) {
    span.textContent = env.invalid ? "a box field is invalid" : environmentText();
    span.classList.toggle("bad", env.invalid);
  }
}

/** The environment as the API takes it ({floor_z, boxes}), or null while a box field
 * holds an invalid value (then the editors show which). */
export function environmentBody() {
  if (env.invalid) return null;
  return {
    floor_z: env.floor ? 0 : null,
    boxes: env.boxes.map((b) => ({ name: b.name, center: [...b.center], size: [...b.size] })),
  };
}

/** True when the environment is the API's default (the floor at z = 0, no box). */
export function isDefaultEnvironment() {
  return env.floor && !env.boxes.length && !env.invalid;
}

/** "the floor at the base's mounting plane and 1 box (box1)": what the check includes. */
export function environmentText(spec = environmentBody()) {
  if (!spec) return "";
  const parts = [];
  if (spec.floor_z !== null && spec.floor_z !== undefined) {
    parts.push(spec.floor_z === 0 ? "the floor at the base's mounting plane" : `the floor at z = ${spec.floor_z} m`);
  }
  const n = spec.boxes?.length || 0;
  if (n) parts.push(`${n} box${n > 1 ? "es" : ""} (${spec.boxes.map((b) => b.name).join(", ")})`);
  return parts.length ? parts.join(" and ") : "no floor and no box";
}

const fmtBox = (b) => `${b.name}: ${b.size.join(" × ")} m at (${b.center.join(", ")})`;

/** A stored run's environment ({floor_z, boxes}) in words, box by box. */
export function environmentDetail(spec) {
  if (!spec) return "the floor at the base's mounting plane";
  const floor = spec.floor_z === null || spec.floor_z === undefined ? "no floor" : `floor at z = ${spec.floor_z} m`;
  return [floor, ...(spec.boxes || []).map(fmtBox)].join("; ");
}

/** Replace the whole environment (a stored run's, say) and show it everywhere. */
export function setEnvironment(spec) {
  env.floor = spec?.floor_z !== null && spec?.floor_z !== undefined;
  env.boxes = (spec?.boxes || []).map((b) => ({ name: b.name, center: [...b.center], size: [...b.size] }));
  env.invalid = false;
  changed(null);
}

function readEditor(editor) {
  const all = editor.fields.flat();
  const r = readFields(all);
  env.invalid = !r.ok;
  if (!r.ok) return;
  editor.fields.forEach(([c, s], k) => {
    env.boxes[k].center = r.values[c.name];
    env.boxes[k].size = r.values[s.name];
  });
}

function boxRow(editor, b, k) {
  const center = makeField(`env-${b.name}-center`, { type: "array", items: COORD, minItems: 3, maxItems: 3, description: "[m]", default: b.center }, null, { label: "centre" });
  const size = makeField(`env-${b.name}-size`, { type: "array", items: EDGE, minItems: 3, maxItems: 3, description: "[m]", default: b.size }, null, { label: "size" });
  editor.fields.push([center, size]);
  const remove = el("button", { type: "button", class: "btn small", "data-env": "remove", "aria-label": `Remove ${b.name}`, text: "Remove" });
  remove.addEventListener("click", () => {
    env.boxes.splice(k, 1);
    env.invalid = false;
    changed(null);
  });
  return el("div", { class: "env-box", "data-box": b.name },
    el("div", { class: "env-box-head" }, el("strong", { text: b.name }), remove), center.node, size.node);
}

/** Put an environment editor into `root` (the floor toggle, the boxes, "Add box"). */
export function mountEnvironmentEditor(root) {
  const editor = { root, fields: [] };
  editor.render = () => {
    root.textContent = "";
    editor.fields = [];
    const floor = el("input", { type: "checkbox", "data-env": "floor" });
    floor.checked = env.floor;
    floor.addEventListener("change", () => {
      env.floor = floor.checked;
      changed(null);
    });
    root.append(el("label", { class: "toggle small" }, floor, " Floor at the base's mounting plane (z = 0)"));
    const list = el("div", { class: "env-boxes" });
    env.boxes.forEach((b, k) => list.append(boxRow(editor, b, k)));
    if (!env.boxes.length) list.append(el("p", { class: "muted small", text: "No boxes." }));
    root.append(list);
    const add = el("button", { type: "button", class: "btn small", "data-env": "add", text: "Add box" });
    add.disabled = env.boxes.length >= MAX_BOXES || env.invalid;
    add.addEventListener("click", () => {
      let name;
      do name = `box${++counter}`;
      while (env.boxes.some((b) => b.name === name));
      env.boxes.push({ name, center: [...NEW_BOX.center], size: [...NEW_BOX.size] });
      changed(null);
    });
    root.append(add);
  };
  root.addEventListener("input", (ev) => {
    if (ev.target.type === "checkbox") return;
    readEditor(editor);
    changed(editor);
  });
  editors.add(editor);
  editor.render();
}

/** The editors of the IK form and of the run form. */
export function initEnvironment() {
  for (const id of ["#ik-env", "#run-env"]) {
    const root = document.querySelector(id);
    if (root) mountEnvironmentEditor(root);
  }
  showSummaries();
}
