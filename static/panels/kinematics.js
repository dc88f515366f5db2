// Forward kinematics (angles in deg or rad), the eight IK branches of a pose, and the
// singularity report of the forward-kinematics configuration.
import { fk, ik, singularity } from "../api.js";
import { $, el, showFailure } from "../dom.js";
import { collisionState, fmtNum, ikFamilies } from "../format.js";
import { environmentBody, environmentText, onEnvironmentChange } from "./environment.js";
import { makeField, readFields } from "../forms.js";
import { STALE, newestOnly } from "../newest.js";
import { notify, reportError } from "../notices.js";

const DEG = Math.PI / 180;
const FK_DEFAULT_RAD = [0.3, -1.2, 1.4, -0.5, 1.1, 0.2];

let fkFields = [];
let posFields = [];
let quatFields = [];
let lastFk = null; // the FK answer with its q [rad]
let lastIk = null;
// Two IK requests can be in flight (a second solve, an environment edit, before the first is
// answered): the older answer may arrive last, and must not replace the newer one.
const solveNewest = newestOnly(ik);

const unit = () => ($("#unit-rad").checked ? "rad" : "deg");
const toRad = (v) => (unit() === "deg" ? v * DEG : v);
const fromRad = (v) => (unit() === "deg" ? v / DEG : v);
const angleText = (v) => (unit() === "deg" ? (v / DEG).toFixed(1) : v.toFixed(3)); // the header has the unit

function angleSchema() {
  return unit() === "deg"
    ? { type: "number", minimum: -360, maximum: 360, description: "[deg]" }
    : { type: "number", minimum: -2 * Math.PI, maximum: 2 * Math.PI, description: "[rad]" };
}

function buildFields() {
  const root = $("#fk-joints");
  root.textContent = "";
  fkFields = FK_DEFAULT_RAD.map((v, j) => {
    const f = makeField(`q${j + 1}`, { ...angleSchema(), default: Number(fromRad(v).toFixed(4)) }, null, { label: `q${j + 1}` });
    root.append(f.node);
    return f;
  });
  const pos = $("#ik-pos");
  posFields = ["x", "y", "z"].map((a, i) => {
    const f = makeField(`p_${a}`, { type: "number", minimum: -10, maximum: 10, description: "[m]", default: [0.3, 0.2, 0.4][i] }, null, { label: `position ${a}` });
    pos.append(f.node);
    return f;
  });
  pos.append(el("div"));
  const quat = $("#ik-quat");
  quatFields = ["w", "x", "y", "z"].map((a, i) => {
    const f = makeField(`quat_${a}`, { type: "number", minimum: -1, maximum: 1, default: [0, 1, 0, 0][i] }, null, { label: `quaternion ${a}` });
    quat.append(f.node);
    return f;
  });
}

/** The angle fields keep their values, converted, when the unit changes. */
function changeUnit(radio) {
  const prev = radio.value === "deg" ? "rad" : "deg";
  const values = fkFields.map((f) => Number(f.inputs[0].value));
  const sch = angleSchema();
  for (const [j, f] of fkFields.entries()) {
    Object.assign(f.schema, sch);
    const v = values[j];
    if (Number.isFinite(v)) f.set(Number((prev === "deg" ? v * DEG : v / DEG).toFixed(prev === "deg" ? 6 : 4)));
    const hint = f.node.querySelector(".hint");
    if (hint) hint.textContent = `range ${fmtNum(sch.minimum)} … ${fmtNum(sch.maximum)}`;
    f.node.querySelector(".unit").textContent = `[${unit()}]`;
  }
  if (lastIk) renderIk(lastIk);
}

function checked(box, fields) {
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
  const r = checked($("#fk-summary"), fkFields);
  if (!r.ok) return;
  const q = fkFields.map((f) => toRad(r.values[f.name]));
  const out = $("#fk-result");
  let res;
  try {
    res = await fk(q);
  } catch (err) {
    showFailure(out, err.message);
    reportError(err);
    return;
  }
  lastFk = { ...res, q };
  out.textContent = "";
  out.append(
    el("dl", { class: "kv" },
      el("dt", { text: "position [m]" }), el("dd", { "data-fk": "position", text: res.position.map((v) => v.toFixed(5)).join(", ") }),
      el("dt", { text: "quaternion (w, x, y, z)" }), el("dd", { "data-fk": "quaternion", text: res.quaternion_wxyz.map((v) => v.toFixed(5)).join(", ") })),
    el("div", { class: "small muted", style: "margin-top:8px", text: "T_base_flange" }),
    el("div", { class: "table-wrap" }, matrixTable(res.T)),
  );
  singularityReport(q);
}

function useFkPose() {
  if (!lastFk) {
    notify("Compute a pose first.", "info", "No pose yet");
    return;
  }
  lastFk.position.forEach((v, i) => posFields[i].set(Number(v.toFixed(6))));
  lastFk.quaternion_wxyz.forEach((v, i) => quatFields[i].set(Number(v.toFixed(6))));
  posFields[0].focus();
}

async function solveIk() {
  const r = checked($("#ik-summary"), [...posFields, ...quatFields]);
  if (!r.ok) return;
  const position = posFields.map((f) => r.values[f.name]);
  const quaternion = quatFields.map((f) => r.values[f.name]);
  const nrm = Math.hypot(...quaternion);
  if (nrm < 1e-9) {
    const box = $("#ik-summary");
    box.hidden = false;
    box.textContent = "The quaternion must not be zero.";
    quatFields[0].showError("The quaternion is zero.");
    quatFields[0].focus();
    // The previous pose's solutions are not this pose's (nor those of one still in flight).
    solveNewest.cancel();
    lastIk = null;
    $("#ik-result").textContent = "";
    return;
  }
  const environment = environmentBody();
  if (!environment) {
    const box = $("#ik-summary");
    box.hidden = false;
    box.textContent = "Fix the highlighted box fields of the environment first.";
    $("#ik-env-details").open = true;
    solveNewest.cancel();
    lastIk = null; // the solutions shown were checked against another environment
    $("#ik-result").textContent = "";
    return;
  }
  const body = { position, quaternion_wxyz: quaternion.map((v) => v / nrm), collision_free: freeOnly, environment };
  if (lastFk) body.q_ref = lastFk.q;
  try {
    const answer = await solveNewest(body);
    if (answer === STALE) return; // a newer request was made since: its answer counts
    lastIk = { ...answer, environment };
    renderIk(lastIk);
  } catch (err) {
    lastIk = null;
    showFailure($("#ik-result"), err.message);
    reportError(err);
  }
}

// "Collision-free only": hide the colliding branches and take "nearest" among the free ones.
let freeOnly = false;

function collisionCell(s) {
  const state = collisionState(s);
  if (!state) return el("td", { class: "collide-none", text: "—" });
  return el("td", { class: state.colliding ? "collide-yes" : "collide-no", "data-collision": state.colliding ? "colliding" : "free" },
    el("div", { text: state.text }), el("div", { class: "small muted", text: state.pair }));
}

function ikRow(s, nearestIndex) {
  const { shoulder, wrist, elbow } = s.labels;
  const row = el("tr", { class: s.valid ? "" : "invalid", "data-branch": String(s.index) });
  row.hidden = freeOnly && s.colliding === true;
  const use = el("button", { type: "button", class: "btn small", text: "Use", "aria-label": `Load solution ${s.index} into forward kinematics` });
  use.addEventListener("click", () => {
    s.q.forEach((v, j) => fkFields[j].set(Number(fromRad(v).toFixed(unit() === "deg" ? 4 : 6))));
    computeFk();
  });
  row.append(
    el("td", { class: "mono" }, String(s.index), s.index === nearestIndex && s.valid ? el("span", { class: "nearest-tag", text: "nearest" }) : null),
    el("td", { class: "lbl", text: shoulder }), el("td", { class: "lbl", text: wrist }), el("td", { class: "lbl", text: elbow }),
    el("td", { class: s.valid ? "valid-yes" : "valid-no", text: s.valid ? "valid" : "unreachable" }),
    collisionCell(s),
    ...[0, 1, 2, 3, 4, 5].map((j) => el("td", { class: "num", text: s.valid ? angleText(s.q[j]) : "—" })),
    el("td", {}, s.valid ? use : null),
  );
  return row;
}

function renderIk(res) {
  const out = $("#ik-result");
  out.textContent = "";
  const toggle = el("input", { type: "checkbox", id: "ik-free-only" });
  toggle.checked = freeOnly;
  toggle.addEventListener("change", () => {
    freeOnly = toggle.checked;
    solveIk(); // "nearest" changes too
  });
  out.append(el("label", { class: "toggle small" }, toggle, " Collision-free only"));
  if (!res.n_valid) {
    out.append(el("div", { class: "callout bad", "data-ik": "unreachable", text: "Unreachable: none of the eight branches reaches this pose (it lies outside the workspace or beyond the joint limits)." }));
  } else {
    out.append(el("div", { class: "callout ok", "data-ik": "reachable", text: `${res.n_valid} of 8 branches reach this pose; ${res.n_free} of them free of collision (with itself${res.environment.floor_z === null && !res.environment.boxes.length ? "" : ` and ${environmentText(res.environment)}`}; convex hulls of UR's collision meshes).` }));
    const families = ikFamilies(res.solutions);
    const wrist = res.solutions.some((x) => x.valid && Math.abs(Math.sin(x.q[4])) < 1e-6);
    if (families.length < res.n_valid || wrist) {
      const same = families.filter((f) => f.length > 1).map((f) => f.join(" = ")).join(", ");
      out.append(el("div", {
        class: "callout info", "data-ik": "wrist-singular",
        text: `Wrist singularity (q5 = 0): joints 4 and 6 turn about one axis, so only q4 + q6 is fixed and q4 and q6 trade off — each solution stands for a family.${same ? ` Branches ${same} are the same solution (they differ at most by the sign of a zero), ${families.length} distinct.` : ""}`,
      }));
    }
  }
  const head = el("tr", {},
    ...["#", "Shoulder", "Wrist", "Elbow", "Valid", "Collision"].map((h) => el("th", { scope: "col", text: h })),
    ...[1, 2, 3, 4, 5, 6].map((j) => el("th", { scope: "col", class: "num", text: `q${j} ${unit() === "deg" ? "[°]" : "[rad]"}` })),
    el("th", { scope: "col", text: "" }));
  const body = el("tbody");
  for (const s of res.solutions) body.append(ikRow(s, res.nearest_index));
  out.append(el("div", { class: "table-wrap" }, el("table", { class: "data ik-table" }, el("thead", {}, head), body)));
}

const FACTORS = [
  ["shoulder", "Shoulder", "distance of the wrist centre from the shoulder-singular plane", "m"],
  ["elbow", "Elbow", "distance of the elbow from the shoulder–wrist line", "m"],
  ["wrist", "Wrist", "angle between the joint-6 and joint-4 axes", "rad"],
];

async function singularityReport(q) {
  const out = $("#sing-result");
  let s;
  try {
    s = await singularity(q);
  } catch (err) {
    showFailure(out, err.message);
    reportError(err);
    return;
  }
  out.textContent = "";
  // Numbers the server has none for (the condition number at a singularity) are null.
  const num = (v, u) => (typeof v === "number" ? `${Number.isFinite(v) ? fmtNum(v) : "∞"}${u ? ` ${u}` : ""}` : "—");
  const body = el("tbody");
  for (const [k, name, what, u] of FACTORS) {
    const near = s[`near_${k}`];
    const singular = s[k] === 0; // exactly: the factor vanishes, det J = 0
    body.append(el("tr", { "data-factor": k, class: near ? "near" : "" },
      el("th", { scope: "row" }, el("div", { text: name }), el("div", { class: "muted small", text: what })),
      el("td", { class: "num", text: num(s[k], u) + (u === "rad" && typeof s[k] === "number" ? ` (${(s[k] / DEG).toFixed(1)}°)` : "") }),
      el("td", {}, el("span", { class: `chip ${singular ? "diverged" : near ? "interrupted" : "completed"}`, text: singular ? "singular" : near ? "near" : "clear" }))));
  }
  out.append(el("div", { class: "table-wrap" }, el("table", { class: "data sing-table" },
    el("thead", {}, el("tr", {}, el("th", { scope: "col", text: "Factor of det J" }), el("th", { scope: "col", class: "num", text: "Value" }), el("th", { scope: "col", text: "" }))),
    body)));
  out.append(el("dl", { class: "kv", style: "margin-top:10px" },
    el("dt", { text: "det J" }), el("dd", { text: num(s.det, "m³") }),
    el("dt", { text: "manipulability √det(J Jᵀ)" }), el("dd", { text: num(s.manipulability) }),
    el("dt", { text: "condition number of J" }), el("dd", { text: num(s.condition) })));
  const nearList = FACTORS.filter(([k]) => s[`near_${k}`]).map(([, name]) => name.toLowerCase());
  if (s.det === 0) {
    out.append(el("div", { class: "callout bad", "data-sing": "singular", text: `Singular${nearList.length ? ` (${nearList.join(" and ")})` : ""}: det J = 0 exactly, so the arm has lost a direction of motion here.` }));
  } else if (s.near) {
    out.append(el("div", { class: "callout warn", "data-sing": "near", text: `Near ${/^[aeiou]/.test(nearList[0]) ? "an" : "a"} ${nearList.join(" and ")} singularity: the arm loses a direction of motion and joint velocities grow without bound along it.` }));
  } else {
    out.append(el("div", { class: "callout ok", "data-sing": "regular", text: "Regular configuration: no singularity nearby." }));
  }
}

export function initKinematics() {
  buildFields();
  for (const radio of document.querySelectorAll('input[name="unit"]')) radio.addEventListener("change", () => changeUnit(radio));
  $("#fk-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    computeFk();
  });
  $("#ik-form").addEventListener("submit", (ev) => {
    ev.preventDefault();
    solveIk();
  });
  $("#fk-to-ik").addEventListener("click", useFkPose);
  // The table shows the branches' states in the environment on screen: solved again when
  // it changes (a burst of keystrokes once).
  let pending = null;
  onEnvironmentChange(() => {
    if (!lastIk && !$("#ik-summary").textContent.includes("environment")) return;
    clearTimeout(pending);
    pending = setTimeout(solveIk, 150);
  });
}
