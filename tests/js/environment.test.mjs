// The environment's words, against the API's {floor_z, boxes} values they describe (what the
// IK callout and a stored run say was checked), and a stored run's environment read back.
import assert from "node:assert/strict";
import { test } from "node:test";

import {
  environmentBody, environmentDetail, environmentText, isDefaultEnvironment, setEnvironment,
} from "../../static/panels/environment.js";

const BOX = { name: "table", size: [0.8, 0.6, 0.05], center: [0.5, 0, 0.3] };

test("the default environment is the floor at the mounting plane", () => {
  assert.equal(isDefaultEnvironment(), true);
  assert.deepEqual(environmentBody(), { floor_z: 0, boxes: [] });
  assert.equal(environmentText(), "the floor at the base's mounting plane");
  assert.equal(environmentDetail(null), "the floor at the base's mounting plane");
});

test("words name the floor and every box", () => {
  assert.equal(environmentText({ floor_z: null, boxes: [] }), "no floor and no box");
  assert.equal(environmentText({ floor_z: 0.2, boxes: [BOX, { ...BOX, name: "wall" }] }), "the floor at z = 0.2 m and 2 boxes (table, wall)");
  assert.equal(environmentDetail({ floor_z: null, boxes: [BOX] }), "no floor; table: 0.8 × 0.6 × 0.05 m at (0.5, 0, 0.3)");
});

test("a stored run's environment is taken as it is, and given back the same", () => {
  setEnvironment({ floor_z: null, boxes: [{ ...BOX, quaternion_wxyz: [1, 0, 0, 0] }] });
  assert.deepEqual(environmentBody(), { floor_z: null, boxes: [BOX] });
  assert.equal(isDefaultEnvironment(), false);
  setEnvironment({ floor_z: 0, boxes: [] });
  assert.equal(isDefaultEnvironment(), true);
});
