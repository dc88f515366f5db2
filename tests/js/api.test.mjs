// The API client against a stub fetch and a stub EventSource that answer as app/errors.py,
// app/api/runs.py and app/runs/ document it.
import assert from "node:assert/strict";
import { beforeEach, test } from "node:test";

import * as api from "../../static/api.js";

let calls = [];
let answers = [];

function answer(status, body) {
  answers.push(() => new Response(body === undefined ? null : typeof body === "string" ? body : JSON.stringify(body), {
    status, headers: { "Content-Type": "application/json" },
  }));
}

beforeEach(() => {
  calls = [];
  answers = [];
  globalThis.fetch = async (url, init) => {
    calls.push({ url, ...init });
    return answers.shift()();
  };
  const stored = new Map();
  globalThis.sessionStorage = {
    getItem: (k) => (stored.has(k) ? stored.get(k) : null),
    setItem: (k, v) => stored.set(k, v),
    removeItem: (k) => stored.delete(k),
  };
  globalThis.window = { prompt: () => null };
});

test("a 422 names its fields, body-relative, in the message and in err.fields", async () => {
  answer(422, { detail: [
    { loc: ["body", "duration"], msg: "at most 60 s", type: "value_error" },
    { loc: ["body", "params", "kp"], msg: "Input should be greater than or equal to 0", type: "greater_than_equal" },
  ] });
  const err = await api.createRun({ controller: "pd", duration: 1e5 }).catch((e) => e);
  assert.ok(err instanceof api.ApiError);
  assert.equal(err.status, 422);
  assert.deepEqual(err.fields.map((f) => f.path), [["duration"], ["params", "kp"]]);
  assert.match(err.message, /^Launching the run was refused \(422\): duration: at most 60 s; params\.kp: /);
  assert.equal(calls[0].method, "POST");
  assert.deepEqual(JSON.parse(calls[0].body), { controller: "pd", duration: 1e5 });
});

test("other errors say the status and the server's detail; a non-JSON answer is said too", async () => {
  answer(404, { detail: "no run 'x'" });
  await assert.rejects(api.getRun("x"), { message: "Loading run x failed (404): no run 'x'", status: 404 });
  answer(200, "<html>");
  await assert.rejects(api.getRun("y"), /the server's answer was not JSON/);
  globalThis.fetch = async () => {
    throw new TypeError("Failed to fetch");
  };
  await assert.rejects(api.health(), { message: "Checking the server: the server did not answer (Failed to fetch).", status: 0 });
});

test("a 401 on a change asks for the token once, retries with it and keeps it", async () => {
  const prompts = [];
  globalThis.window = { prompt: (msg) => (prompts.push(msg), " lab-token ") };
  answer(401, { detail: "an API token is required" });
  answer(202, { id: "r1", status: "queued", urls: {} });
  answer(202, { id: "r2", status: "queued", urls: {} });
  assert.equal((await api.createRun({ scenario: "4.1.2" })).id, "r1");
  assert.equal((await api.createRun({ scenario: "4.1.2" })).id, "r2");
  assert.equal(prompts.length, 1);
  assert.deepEqual(calls.map((c) => c.headers.Authorization), [undefined, "Bearer lab-token", "Bearer lab-token"]);
  assert.equal(api.apiToken(), "lab-token");
  // A GET is never guarded: its 401 is an error, not a prompt.
  answer(401, { detail: "no" });
  await assert.rejects(api.listRuns(15, 0), { status: 401 });
  assert.equal(prompts.length, 1);
  assert.equal(calls.at(-1).url, "/api/runs?limit=15&offset=0");
});

test("run data: every plotted signal present, kept until refetched or deleted", async () => {
  answer(200, { t: [0, 0.01], q: [[0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1]], tau: [[0, 0, 0, 0, 0, 0], [2, 2, 2, 2, 2, 2]], e_p: [[0, 0, 0], [0, 0, 0]] });
  const d = await api.runData("r9");
  assert.deepEqual(d.t, [0, 0.01]);
  assert.deepEqual(d.qd, []); // a signal the run does not have
  assert.deepEqual(d.e_p.length, 2); // and one the plots do not need, kept
  assert.equal(await api.runData("r9"), d);
  assert.equal(calls.length, 1);
  answer(200, { t: [0] });
  assert.deepEqual((await api.runData("r9", { fresh: true })).t, [0]);
  answer(204);
  await api.deleteRun("r9");
  answer(200, { t: [0, 1, 2] });
  assert.deepEqual((await api.runData("r9")).t, [0, 1, 2]);
  assert.deepEqual(calls.map((c) => c.method), ["GET", "GET", "DELETE", "GET"]);
});

test("a RunView's controller and duration come from its config", () => {
  const view = { request: { scenario: "4.1.2" }, config: { controller: "pd_gravity", duration: 10 } };
  assert.equal(api.runController(view), "pd_gravity");
  assert.equal(api.runDuration(view), 10);
  assert.equal(api.runController({ request: {}, config: null }), null);
  assert.deepEqual(api.runFiles("ab"), { json: "/api/runs/ab/data", csv: "/api/runs/ab/data.csv" });
});

class FakeEventSource {
  static CLOSED = 2;
  static last = null;
  constructor(url) {
    this.url = url;
    this.readyState = 1;
    this.listeners = {};
    FakeEventSource.last = this;
  }
  addEventListener(name, fn) {
    (this.listeners[name] ||= []).push(fn);
  }
  close() {
    this.readyState = FakeEventSource.CLOSED;
  }
  emit(name, data) {
    for (const fn of this.listeners[name] || []) fn(data === undefined ? {} : { data: JSON.stringify(data) });
  }
}

function follow() {
  globalThis.EventSource = FakeEventSource;
  const seen = [];
  const handlers = Object.fromEntries(["progress", "samples", "done", "failed", "lost"].map((k) => [k, (...a) => seen.push([k, ...a])]));
  api.followRun("r1", handlers);
  return { src: FakeEventSource.last, seen };
}

test("followRun hands on the run's events as the service writes them", () => {
  const { src, seen } = follow();
  assert.equal(src.url, "/api/runs/r1/events");
  src.emit("progress", { status: "running", progress: 0.25, t: 2.5 });
  src.emit("samples", { start_index: 3, n: 2, t: [0.03, 0.04], q: [[0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1]] });
  src.emit("done", { status: "completed", reason: null, metrics: { effort: 1 }, info: {} });
  assert.deepEqual(seen, [
    ["progress", { status: "running", progress: 0.25, t: 2.5 }],
    ["samples", 3, { t: [0.03, 0.04], q: [[0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1]] }],
    ["done", { status: "completed", reason: null, metrics: { effort: 1 }, info: {} }],
  ]);
  assert.equal(src.readyState, FakeEventSource.CLOSED);
});

test("followRun: the server's error event is a failure, a lost stream is said, a hiccup is not", () => {
  const a = follow();
  a.src.emit("error"); // reconnecting (the browser resumes at Last-Event-ID)
  assert.deepEqual(a.seen, []);
  a.src.emit("error", { status: "failed", reason: null, metrics: null, info: null, message: "the worker process died" });
  assert.deepEqual(a.seen, [["failed", { status: "failed", reason: null, metrics: null, info: null, error: "the worker process died" }]]);
  const b = follow();
  b.src.readyState = FakeEventSource.CLOSED;
  b.src.emit("error");
  assert.deepEqual(b.seen, [["lost"]]);
});

test("the run request's schema comes from the API description, with its $ref root", async () => {
  const schemas = { RunRequest: { type: "object", properties: { duration: {} } }, Payload: {} };
  answer(200, { openapi: "3.1.0", components: { schemas } });
  const rr = await api.runRequestSchema();
  assert.deepEqual(rr, { schema: schemas.RunRequest, root: { $defs: schemas } });
  assert.equal(calls[0].url, "/openapi.json");
});

test("the embedded scene's websocket URL carries the token (viser reads ?websocket=)", () => {
  const url = new URL(api.sceneUrlWithToken("http://127.0.0.1:8080", "a b&c", "http://127.0.0.1:8000/"));
  assert.equal(url.origin, "http://127.0.0.1:8080");
  const ws = new URL(url.searchParams.get("websocket"));
  assert.equal(ws.protocol, "ws:");
  assert.equal(ws.host, "127.0.0.1:8080");
  assert.equal(ws.searchParams.get("token"), "a b&c");
  // Behind the proxy: a path on the dashboard's origin, https -> wss.
  const proxied = new URL(api.sceneUrlWithToken("/scene/", "t", "https://ur5.example.org/"));
  const pws = new URL(proxied.searchParams.get("websocket"));
  assert.equal(pws.href, "wss://ur5.example.org/scene/?token=t");
  assert.equal(api.sceneUrlWithToken("/scene/", null), "/scene/"); // no token: unchanged
});

test("tokenForScene asks once and keeps the token for the tab", () => {
  let asked = 0;
  globalThis.window = { prompt: () => { asked += 1; return " tok "; } };
  assert.equal(api.tokenForScene(), "tok");
  assert.equal(api.tokenForScene(), "tok");
  assert.equal(asked, 1);
});

test("an identification job is polled at urls.self until done; progress reported in order", async () => {
  const self = "/api/identification/jobs/abc";
  answer(202, { id: "abc", status: "queued", progress: 0, stage: "queued", urls: { self } });
  answer(200, { id: "abc", status: "running", progress: 0.4, stage: "design", urls: { self } });
  answer(200, { id: "abc", status: "done", progress: 1, stage: "done", result: { n_samples: 7 }, urls: { self } });
  const seen = [];
  const r = await api.runIdentificationJob({ method: "ols" }, (f, s) => seen.push([f, s]), 1);
  assert.deepEqual(r, { n_samples: 7 });
  assert.deepEqual(seen, [[0, "queued"], [0.4, "design"], [1, "done"]]);
  assert.equal(calls[0].method, "POST");
  assert.ok(calls[0].url.endsWith("/api/identification/jobs"));
  assert.deepEqual(JSON.parse(calls[0].body), { method: "ols" });
  assert.ok(calls[1].url.endsWith(self) && calls[2].url.endsWith(self));
});

test("a failed identification job's 422 names its field like a refused request", async () => {
  const self = "/api/identification/jobs/x";
  answer(202, { id: "x", status: "queued", progress: 0, stage: "queued", urls: { self } });
  answer(200, { id: "x", status: "failed", progress: 0.2, stage: "failed", urls: { self },
    error: { status: 422, detail: [{ loc: ["body", "plant", "armature"], msg: "no armature", type: "value_error" }] } });
  const err = await api.runIdentificationJob({}, () => {}, 1).catch((e) => e);
  assert.ok(err instanceof api.ApiError);
  assert.equal(err.status, 422);
  assert.deepEqual(err.fields, [{ path: ["plant", "armature"], msg: "no armature" }]);
  assert.match(err.message, /plant\.armature: no armature/);
});

test("a cancelled identification job ends the poll with a JobCancelledError, not a failure", async () => {
  const self = "/api/identification/jobs/c";
  answer(202, { id: "c", status: "queued", progress: 0, stage: "queued", urls: { self } });
  answer(200, { id: "c", status: "cancelled", progress: 0.1, stage: "cancelled", urls: { self } });
  const jobs = [];
  const err = await api.runIdentificationJob({}, (f, s, job) => jobs.push(job.id), 1).catch((e) => e);
  assert.ok(err instanceof api.JobCancelledError && !(err instanceof api.ApiError));
  assert.deepEqual(jobs, ["c", "c"]); // the job handed to onProgress (the Cancel button's url)
  answer(202, { id: "c", status: "running", progress: 0.1, stage: "design", urls: { self } });
  await api.cancelIdentificationJob(self);
  assert.equal(calls.at(-1).method, "POST");
  assert.ok(calls.at(-1).url.endsWith(`${self}/cancel`));
});
