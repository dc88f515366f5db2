// The REST API client, and the one place that knows its request and response shapes
// (app/schemas.py, app/api/*.py, the run events of app/runs/). Every call resolves with the
// documented JSON or throws an ApiError in words; panels never guess at a field.

export class ApiError extends Error {
  /**
   * @param {string} message what went wrong, for a person
   * @param {number} status HTTP status (0: no answer)
   * @param {{path: string[], msg: string}[]} fields FastAPI validation errors, body-relative
   */
  constructor(message, status = 0, fields = []) {
    super(message);
    this.status = status;
    this.fields = fields;
  }
}

function describeLoc(loc) {
  return loc.filter((p) => p !== "body" && p !== "query" && p !== "path").map(String);
}

async function errorFrom(response, what) {
  let body = null;
  try {
    body = await response.json();
  } catch {
    body = null;
  }
  // Every error body is {"detail": ...}: a list of {loc, msg, type} for a 422 (app/errors.py).
  const detail = body && body.detail !== undefined ? body.detail : null;
  if (Array.isArray(detail)) {
    const fields = detail.map((d) => ({ path: describeLoc(d.loc), msg: d.msg }));
    const lines = fields.map((f) => (f.path.length ? `${f.path.join(".")}: ${f.msg}` : f.msg));
    return new ApiError(`${what} was refused (${response.status}): ${lines.join("; ")}`, response.status, fields);
  }
  if (typeof detail === "string") {
    return new ApiError(`${what} failed (${response.status}): ${detail}`, response.status);
  }
  const text = response.statusText || "no explanation from the server";
  return new ApiError(`${what} failed (${response.status} ${text}).`, response.status);
}

const TOKEN_KEY = "ur5studio.apiToken";

/** The API token of this tab (set when the server asked for one), or null. */
export function apiToken() {
  try {
    return sessionStorage.getItem(TOKEN_KEY);
  } catch {
    return null;
  }
}

function rememberToken(token) {
  try {
    if (token) sessionStorage.setItem(TOKEN_KEY, token);
    else sessionStorage.removeItem(TOKEN_KEY);
  } catch {
    /* storage disabled: the token lasts for this request only */
  }
}

function askForToken(status) {
  const why =
    status === 403
      ? "The API token was not accepted. Enter the server's API token (UR5_API_TOKEN):"
      : "This server protects creating and deleting runs with an API token (UR5_API_TOKEN). Enter it:";
  const token = window.prompt(why, "");
  return token && token.trim() ? token.trim() : null;
}

/**
 * The token for a page that cannot answer a 401 itself (the embedded 3D scene): the tab's,
 * else asked for now and kept for the tab. Null if the user gives none.
 */
export function tokenForScene() {
  const token = apiToken() || askForToken(401);
  rememberToken(token);
  return token;
}

async function send(method, url, body, label, token) {
  const headers = body === undefined ? {} : { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  try {
    return await fetch(url, {
      method,
      headers,
      body: body === undefined ? undefined : JSON.stringify(body),
    });
  } catch (err) {
    throw new ApiError(`${label}: the server did not answer (${err.message || "network error"}).`, 0);
  }
}

/**
 * JSON request to the API (`what`, e.g. "Solving IK", starts its error messages). When the server answers 401/403 (UR5_API_TOKEN is set), the user
 * is asked for the token once; it is kept for this tab (sessionStorage) and sent as a Bearer
 * token from then on.
 */
export async function request(method, url, body, what) {
  let token = apiToken();
  let response = await send(method, url, body, what, token);
  if ((response.status === 401 || response.status === 403) && method !== "GET") {
    const entered = askForToken(response.status);
    if (entered) {
      token = entered;
      response = await send(method, url, body, what, token);
      rememberToken(response.status === 401 || response.status === 403 ? null : token);
    }
  }
  if (!response.ok) throw await errorFrom(response, what);
  if (response.status === 204) return null;
  try {
    return await response.json();
  } catch {
    throw new ApiError(`${what}: the server's answer was not JSON.`, response.status);
  }
}


const get = (url, what) => request("GET", url, undefined, what);
const post = (url, body, what) => request("POST", url, body, what);
const del = (url, what) => request("DELETE", url, undefined, what);

// ------------------------------------------------------------------ the catalog, the service

/** {status: "ok" | "degraded", reasons, version, scene_port, store, workers} */
export const health = () => get("/api/health", "Checking the server");

/** ControllerView[] in the registry's order: {id, family, family_info: {id, title, section,
 * order}, order, section, title, law (LaTeX), params, schema (JSON schema), defaults, ...}. */
export const controllers = () => get("/api/controllers", "Loading the controllers");

/** POST /api/identification: design, experiment, estimates (value, std, true) and validation. */
export const identification = (body) => post("/api/identification", body, "Identifying");

/** POST /api/identification/jobs: the same as a background job → {id, status, progress,
 * stage, urls: {self}}; GET urls.self until status is "done" ({result}: the body of
 * POST /api/identification) or "failed" ({error: {status, detail, error_id?}}: what the
 * request would answer, e.g. 422 naming fields, 503 at shutdown, 500 with an error_id). */
export const identificationJob = (body) => post("/api/identification/jobs", body, "Queueing the identification");
export const identificationJobStatus = (url) => get(url, "Following the identification");
/** POST urls.self + "/cancel": a queued job ends now, a running one at its next progress step. */
export const cancelIdentificationJob = (url) => post(`${url}/cancel`, undefined, "Cancelling the identification");

/** Thrown by runIdentificationJob for a job that ended "cancelled" (not a failure). */
export class JobCancelledError extends Error {}

/** Queue an identification job and poll it every `every` ms, calling onProgress(fraction,
 * stage, job) on each answer; resolves with the result, throws an ApiError for a failed job (a
 * 422's fields named as for a refused request) and a JobCancelledError for a cancelled one. */
export async function runIdentificationJob(body, onProgress, every = 250) {
  let job = await identificationJob(body);
  for (;;) {
    onProgress(job.progress, job.stage, job);
    if (job.status === "done") return job.result;
    if (job.status === "cancelled") throw new JobCancelledError("The identification was cancelled.");
    if (job.status === "failed") {
      const { status, detail, error_id: errorId } = job.error;
      if (Array.isArray(detail)) {
        const fields = detail.map((d) => ({ path: describeLoc(d.loc), msg: d.msg }));
        const lines = fields.map((f) => (f.path.length ? `${f.path.join(".")}: ${f.msg}` : f.msg));
        throw new ApiError(`Identifying was refused (${status}): ${lines.join("; ")}`, status, fields);
      }
      const quote = errorId ? ` (error id ${errorId})` : "";
      throw new ApiError(`Identifying failed (${status}): ${detail}${quote}`, status);
    }
    await new Promise((resolve) => setTimeout(resolve, every));
    job = await identificationJobStatus(job.urls.self);
  }
}

/** POST /api/identification/import: {recording: {content, name, format, torque,
 * torque_constants}, validation?, processing, method} → the body of POST /api/identification
 * (no true values, no design). */
export const identificationImport = (body) => post("/api/identification/import", body, "Identifying from the file");

/** The report's experiments: {id, section, title, controller, params, duration, q0, model,
 * plant, description, report_says, notes}[] in the report's order. */
export const scenarios = () => get("/api/scenarios", "Loading the experiments");

/**
 * The JSON schema of POST /api/runs (RunRequest) from the API description, with the root
 * its `$ref`s resolve against (forms.plainSchema(schema, root)).
 * @returns {Promise<{schema: object, root: {$defs: object}}>}
 */
export async function runRequestSchema() {
  const doc = await get("/openapi.json", "Reading the API description");
  const schemas = doc.components.schemas;
  return { schema: schemas.RunRequest, root: { $defs: schemas } };
}

/** {enabled, port, url (null: this host at that port), token_required, state} */
export const sceneInfo = () => get("/api/scene", "Locating the 3D scene");

/** Where the browser opens the scene. */
export const sceneUrl = (info) => info.url || `${location.protocol}//${location.hostname}:${info.port}`;

/**
 * The scene page `href` whose websocket carries `token` (with UR5_API_TOKEN set the scene
 * refuses a websocket without it); viser's page takes its websocket URL from `?websocket=`.
 * @param {string} href the scene page (absolute, or relative to `base`)
 */
export function sceneUrlWithToken(href, token, base) {
  if (!token) return href;
  const page = new URL(href, base ?? location.href);
  page.search = "";
  const ws = new URL(page.href);
  ws.protocol = page.protocol === "https:" ? "wss:" : "ws:";
  ws.search = `?token=${encodeURIComponent(token)}`;
  page.searchParams.set("websocket", ws.href);
  return page.href;
}

/** Replay stored run `id` in the shared 3D scene. */
export const playInScene = (id) => post("/api/scene/playback", { run_id: id }, "Playing the run in the 3D scene");

// ------------------------------------------------------------------ runs

/** POST /api/runs: {scenario, ...} or {controller, params, duration, ...} → RunAccepted {id, status, urls}. */
export const createRun = (body) => post("/api/runs", body, "Launching the run");

/**
 * RunView: {id, status, progress (0..1), created_at [s], request (as sent), config
 * ({controller, params, duration, output_rate, ...}; null only before it is known), metrics,
 * info ({ilc_bound, solver counts, ...}), events ([{t, kind, data}]), reason, error, ...}.
 */
export const getRun = (id) => get(`/api/runs/${id}`, `Loading run ${id}`);

/** RunPage {items: RunView[], total, limit, offset}, newest first. */
export const listRuns = (limit, offset) => get(`/api/runs?limit=${limit}&offset=${offset}`, "Loading the run history");

/** Cancel a queued or running run (409 once it finished: it is kept). */
export const cancelRun = (id) => post(`/api/runs/${id}/cancel`, undefined, `Cancelling run ${id}`);
/** Delete a finished run (409 while it is queued or running). */
export const deleteRun = (id) => {
  for (const key of dataCache.keys()) if (key.startsWith(`${id}/`)) dataCache.delete(key);
  return del(`/api/runs/${id}`, `Deleting run ${id}`);
};

/** The id of the controller a run uses, and its simulated duration [s] (null when unknown). */
export const runController = (view) => view.config?.controller ?? null;
export const runDuration = (view) => view.config?.duration ?? null;

/** The download links of a run's data. */
export const runFiles = (id) => ({ json: `/api/runs/${id}/data`, csv: `/api/runs/${id}/data.csv` });

/** Every signal a run stores, each an array over the samples: t (N), q, dq, tau, qd, dqd,
 * e (N x 6), p, p_d (N x 3), ... The signals the plots need are [] when a run has none. */
export function emptyData() {
  return { t: [], q: [], dq: [], tau: [], qd: [], dqd: [], e: [], p: [], p_d: [] };
}

const dataCache = new Map();

/** GET /api/runs/{id}/data (kept: a finished run's data does not change; `fresh` refetches).
 * With `every` > 1, raw samples 0, every, 2 every, ... and the last (for display). */
export async function runData(id, { fresh = false, every = 1 } = {}) {
  const key = `${id}/${every}`;
  if (!fresh && dataCache.has(key)) return dataCache.get(key);
  const url = every > 1 ? `${runFiles(id).json}?every=${every}` : runFiles(id).json;
  const arrays = await get(url, `Loading the data of run ${id}`);
  const data = { ...emptyData(), ...arrays };
  dataCache.set(key, data);
  return data;
}

/** The `data` of a `samples` event, {start_index, n, t, q, ...}, as {start, arrays}. */
export function samplesOf(message) {
  const { start_index: start, n: _n, ...arrays } = message;
  return { start, arrays };
}

/**
 * Follow a run's server-sent events (GET /api/runs/{id}/events). Handlers:
 *   progress({status, progress, t})   status "queued" | "running", progress 0..1, t [s]
 *   samples(start, arrays)            arrays as runData's, from sample index `start`
 *   done({status, reason, metrics, info})
 *   failed({status, reason, metrics, info, error})   the run failed or was interrupted
 *   lost()                            the stream closed without a last word
 * The browser reconnects by itself after a hiccup (the server resumes at Last-Event-ID).
 * With `every` > 1 the samples are raw samples 0, every, 2 every, ... and `start` counts
 * those (the last raw sample comes with runData's `every`).
 * @returns {{close: () => void}}
 */
export function followRun(id, handlers, { every = 1 } = {}) {
  return follow(`/api/runs/${id}/events${every > 1 ? `?every=${every}` : ""}`, {
    progress: (m) => handlers.progress(m),
    samples: (m) => {
      const { start, arrays } = samplesOf(m);
      handlers.samples(start, arrays);
    },
    done: (m) => handlers.done(m),
    // The server's named `error` event: {status, reason, metrics, info, message}.
    failed: ({ message, ...rest }) => handlers.failed({ ...rest, error: message }),
    lost: () => handlers.lost(),
  });
}

/**
 * An EventSource on `url` whose named events go to `on[name](data)`; `done` and the server's
 * named `error` (to `failed`) end it, `lost` is called when it closes without either.
 */
function follow(url, on) {
  const source = new EventSource(url);
  for (const [name, fn] of Object.entries(on)) {
    if (name === "failed" || name === "lost") continue;
    source.addEventListener(name, (ev) => {
      if (name === "done") source.close();
      fn(JSON.parse(ev.data));
    });
  }
  source.addEventListener("error", (ev) => {
    if (ev.data !== undefined) {
      source.close();
      on.failed(JSON.parse(ev.data));
    } else if (source.readyState === EventSource.CLOSED) {
      on.lost();
    }
  });
  return { close: () => source.close() };
}

// ------------------------------------------------------------------ kinematics

/** {T (4x4), position [m], quaternion_wxyz, frames} of joint angles q [rad]. */
export const fk = (q) => post("/api/fk", { q }, "Computing the pose");

/** {solutions: eight {index, labels: {shoulder, wrist, elbow, text}, valid, q | null},
 * nearest, nearest_index, n_valid} of {position, quaternion_wxyz, q_ref?}. */
export const ik = (body) => post("/api/ik", body, "Solving the inverse kinematics");

/** {det, shoulder, elbow, wrist, manipulability, condition, near, near_shoulder,
 * near_elbow, near_wrist} of joint angles q [rad]. */
export const singularity = (q) => post("/api/singularity", { q }, "Computing the singularity report");

// ------------------------------------------------------------------ analysis

/**
 * POST /api/analysis. Body {controller, params, plant?, model?, control_rate?, search?, points?}
 * (a regulation law at its set-point). Answer AnalysisResponse: {controller, state, fd_error,
 * A, stable, poles: [{re, im, damping, wn [rad/s], joint (0-5)}] fastest first,
 * stiffness_ratio, euler_step, rk4_step ([s], null: none), sampled: null | {rate [Hz],
 * spectral_radius, stable, max_stable_kd? (null: every Kd), min_stable_armature? (null: none)},
 * bode: six {joint, omega [rad/s], magnitude_db, phase_deg, gain_margin_db, phase_margin_deg,
 * crossover, bandwidth} (null: infinite / none), ilc: null | {spectral_radius, norm, bound?,
 * alpha}}.
 */
export const analyse = (body) => post("/api/analysis", body, "Analysing the closed loop");

/** POST /api/analysis/run {run_id, t [s], control_rate?, points?}: the run's own loop at its
 * sample nearest t (frozen time), answered as analyse (t: the sample's time; no searches). */
export const analyseRun = (body) => post("/api/analysis/run", body, "Analysing the run's closed loop");

/**
 * POST /api/analysis/map. Body {base: analyse's body, grid: {"params.kp": [...], "params.kd":
 * [...]}} (the first path is x). Answer {controller, x: {path, values}, y: {path, values},
 * control_rate, max_real [iy][ix] [1/s], spectral_radius [iy][ix] | null, stable [iy][ix]}.
 */
export const analysisMap = (body) => post("/api/analysis/map", body, "Computing the stability map");

/** The analysis request of what the launch form shows ({controller, params, plant, model},
 * form.js shownValues()) sampled at `rate` [Hz] (null: continuous only). */
export function analysisRequest(shown, rate, { search = true, points = 400 } = {}) {
  const body = { controller: shown.controller, params: shown.params, points };
  if (shown.plant) body.plant = shown.plant;
  if (shown.model) body.model = shown.model;
  if (rate) {
    body.control_rate = rate;
    body.search = search;
  }
  return body;
}

// ------------------------------------------------------------------ studies

/** POST /api/studies: {base, grid | samples, metrics, success?, label?} → 202 StudyView. */
export const createStudy = (spec) => post("/api/studies", spec, "Launching the study");

/**
 * StudyView: {id, status ("queued" | "running" | "completed" | "cancelled" | "failed" |
 * "interrupted"), n, done, progress (0..1), label, spec (as parsed: base, grid | samples,
 * metrics, success), kind ("grid" | "samples"), paths (swept, in the spec's order), shape,
 * metrics, counts ({status: members}), summary ({total, finished, counts, success_rate,
 * metrics: {name: {count, min, median, max, mean, quantiles: {"0.05": x, ...}}},
 * marginals}), error, urls: {self, results, csv, events}}.
 */
export const getStudy = (id) => get(`/api/studies/${id}`, `Loading study ${id}`);

/** {items: StudyView[] (without summary), total, limit, offset}, newest first. */
export const listStudies = (limit = 20) => get(`/api/studies?limit=${limit}`, "Loading the studies");

/** The finished members in index order: [{index, values: {path: value}, status, reason,
 * success, metrics: {name: number | null}}]. */
export const studyResults = async (id) => (await get(`/api/studies/${id}/results`, `Loading the results of study ${id}`)).items;

/** {index, values, request (the body of POST /api/runs that reproduces it), result | null}. */
export const studyMember = (id, index) => get(`/api/studies/${id}/members/${index}`, `Loading member ${index} of study ${id}`);

/** {name: spec} of the studies that answer the report's questions. */
export const studyPresets = () => get("/api/studies/presets", "Loading the study presets");

/** Cancel a queued or running study (409 once finished). */
export const cancelStudy = (id) => post(`/api/studies/${id}/cancel`, undefined, `Cancelling study ${id}`);

/**
 * Follow a study's server-sent events (GET /api/studies/{id}/events). Handlers:
 *   progress({status, done, total, progress, counts})   first on connecting, then per batch
 *   result(member)                       a finished member, as one item of studyResults
 *   done({status, summary})              completed or cancelled
 *   failed({status, error})              the study failed
 *   lost()                               the stream closed without a last word
 * @returns {{close: () => void}}
 */
export function followStudy(id, handlers) {
  return follow(`/api/studies/${id}/events`, handlers);
}
