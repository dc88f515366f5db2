// Out-of-order answers: the newest request's answer is the one that counts.
import assert from "node:assert/strict";
import { test } from "node:test";

import { STALE, newestOnly } from "../../static/newest.js";

/** A request whose answer (or failure) the test releases when it wants. */
function controlled() {
  const pending = [];
  const fn = (x) => new Promise((resolve, reject) => pending.push({ x, resolve, reject }));
  return { fn, pending };
}

test("an older answer arriving after a newer one is stale", async () => {
  const { fn, pending } = controlled();
  const request = newestOnly(fn);
  const older = request("old");
  const newer = request("new");
  pending[1].resolve("answer to new");
  pending[0].resolve("answer to old");
  assert.equal(await newer, "answer to new");
  assert.equal(await older, STALE);
});

test("answers in order: each is its request's while it is the newest", async () => {
  const { fn, pending } = controlled();
  const request = newestOnly(fn);
  const first = request(1);
  pending[0].resolve("one");
  assert.equal(await first, "one");
  const second = request(2);
  pending[1].resolve("two");
  assert.equal(await second, "two");
});

test("a stale failure is dropped, the newest one is thrown", async () => {
  const { fn, pending } = controlled();
  const request = newestOnly(fn);
  const older = request("old");
  const newer = request("new");
  pending[0].reject(new Error("old failed"));
  pending[1].reject(new Error("new failed"));
  assert.equal(await older, STALE);
  await assert.rejects(newer, /new failed/);
});

test("cancel makes the calls in flight stale", async () => {
  const { fn, pending } = controlled();
  const request = newestOnly(fn);
  const inFlight = request("x");
  request.cancel();
  pending[0].resolve("late");
  assert.equal(await inFlight, STALE);
});
