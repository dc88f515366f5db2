// The environment the arm can hit besides itself: the floor and boxes. One environment for
// the IK table's collision states and for the runs launched here (what a branch is flagged
// against is what a run is checked against), edited in either place; every editor on the
// page shows the same boxes. The floor, when on, is the plane z = floor_z of the base frame
// (0, the API's default, is the base's mounting plane). A box added here is axis-aligned; a
// stored run's box keeps its rotation (set over the API, shown read-only), so that a run
// launched again is checked against the environment it was.
import { el } from "../dom.js";
import { fmtNum } from "../format.js";
import { makeField, readFields } from "../forms.js";

const MAX_BOXES = 16; // the API's limit
const MAX_LENGTH = 100; // [m] the API's bound of a coordinate and an edge
const COORD = { type: "number", minimum: -MAX_LENGTH, maximum: MAX_LENGTH };
const EDGE = { type: "number", exclusiveMinimum: 0, maximum: MAX_LENGTH };
const IDENTITY = [1, 0, 0, 0];
const NEW_BOX = { center: [0.45, 0.1, 0.05], size: [0.3, 0.3, 0.1] };

const env = { floor: true, floorZ: 0, boxes: [], invalid: false };
let counter = 0;
const editors = new Set(); // {root, floorZ: field | null, fields: [[center, size], ...], render}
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
  return { floor_z: env.floor ? env.floorZ : null, boxes: env.boxes.map(copyBox) };
}

const rotated = (b) => Boolean(b.quaternion_wxyz) && b.quaternion_wxyz.some((v, i) => v !== IDENTITY[i]);

/** A box as the API takes it: its quaternion only when it turns the box (else the default). */
function copyBox(b) {
  const out = { name: b.name, center: [...b.center], size: [...b.size] };
  if (rotated(b)) out.quaternion_wxyz = [...b.quaternion_wxyz];
  return out;
}

/** True when the environment is the API's default (the floor at z = 0, no box). */
export function isDefaultEnvironment() {
  return env.floor && env.floorZ === 0 && !env.boxes.length && !env.invalid;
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

const fmtBox = (b) =>
  `${b.name}: ${b.size.join(" × ")} m at (${b.center.join(", ")})${rotated(b) ? `, turned by the quaternion (${b.quaternion_wxyz.map(fmtNum).join(", ")})` : ""}`;

/** A stored run's environment ({floor_z, boxes}) in words, box by box. */
export function environmentDetail(spec) {
  if (!spec) return "the floor at the base's mounting plane";
  const floor = spec.floor_z === null || spec.floor_z === undefined ? "no floor" : `floor at z = ${spec.floor_z} m`;
  return [floor, ...(spec.boxes || []).map(fmtBox)].join("; ");
}

/** Replace the whole environment (a stored run's, say) and show it everywhere. */
export function setEnvironment(spec) {
  env.floor = spec?.floor_z !== null && spec?.floor_z !== undefined;
  env.floorZ = env.floor ? spec.floor_z : 0;
  env.boxes = (spec?.boxes || []).map(copyBox);
  env.invalid = false;
  changed(null);
}

// A field shows a value to 6 digits (fmtNum): a component still showing what it was set to
// keeps its exact value, so that editing one box leaves a stored run's other values as they were.
const kept = (typed, old) => (Number(fmtNum(old)) === typed ? old : typed);

function readEditor(editor) {
  const all = [...(editor.floorZ ? [editor.floorZ] : []), ...editor.fields.flat()];
  const r = readFields(all);
  env.invalid = !r.ok;
  if (!r.ok) return;
  if (editor.floorZ) env.floorZ = kept(r.values[editor.floorZ.name], env.floorZ);
  editor.fields.forEach(([c, s], k) => {
    const b = env.boxes[k];
    b.center = r.values[c.name].map((v, i) => kept(v, b.center[i]));
    b.size = r.values[s.name].map((v, i) => kept(v, b.size[i]));
  });
}

function boxRow(editor, b, k) {
  const center = makeField(`env-${b.name}-center`, { type: "array", items: COORD, minItems: 3, maxItems: 3, description: "[m]", default: b.center }, null, { label: "centre" });
  const size = makeField(`env-${b.name}-size`, { type: "array", items: EDGE, minItems: 3, maxItems: 3, description: "[m]", default: b.size }, null, { label: "size" });
  editor.fields.push([center, size]);
  const rotation = rotated(b)
    ? el("p", { class: "small muted", "data-env": "rotation", text: `Rotation (w, x, y, z): ${b.quaternion_wxyz.map(fmtNum).join(", ")} (read-only: set over the API)` })
    : null;
  const remove = el("button", { type: "button", class: "btn small", "data-env": "remove", "aria-label": `Remove ${b.name}`, text: "Remove" });
  remove.addEventListener("click", () => {
    env.boxes.splice(k, 1);
    env.invalid = false;
    changed(null);
  });
  return el("div", { class: "env-box", "data-box": b.name },
    el("div", { class: "env-box-head" }, el("strong", { text: b.name }), remove), center.node, size.node, rotation);
}

/** Put an environment editor into `root` (the floor toggle, the boxes, "Add box"). */
export function mountEnvironmentEditor(root) {
  const editor = { root, fields: [] };
  editor.render = () => {
    root.textContent = "";
    editor.fields = [];
    editor.floorZ = null;
    const floor = el("input", { type: "checkbox", "data-env": "floor" });
    floor.checked = env.floor;
    floor.addEventListener("change", () => {
      env.floor = floor.checked;
      changed(null);
    });
    root.append(el("label", { class: "toggle small" }, floor, " Floor (z = 0 is the base's mounting plane)"));
    if (env.floor) {
      editor.floorZ = makeField("env-floor-z", { type: "number", ...COORD, description: "plane z = floor height in the base frame, solid below [m]", default: env.floorZ }, null, { label: "floor height" });
      root.append(editor.floorZ.node);
    }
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
