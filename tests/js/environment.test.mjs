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

test("a stored run's floor height, rotated boxes and far boxes come back as they were", () => {
  // What Environment.to_dict stores: every box with its quaternion, the floor at floor_z.
  const crate = { name: "crate", size: [0.3, 0.2, 0.4], center: [6, -0.4, 0.25], quaternion_wxyz: [0.9233805168766387, 0.3077935056255462, -0.20519567041703082, 0.10259783520851541] };
  const stored = { floor_z: -0.1, boxes: [crate, { ...BOX, quaternion_wxyz: [1, 0, 0, 0] }] };
  setEnvironment(stored);
  assert.deepEqual(environmentBody(), { floor_z: -0.1, boxes: [crate, BOX] }); // identity: the API's default
  assert.equal(isDefaultEnvironment(), false);
  assert.match(environmentDetail(environmentBody()), /^floor at z = -0\.1 m; crate: .* turned by the quaternion \(0\.923381, 0\.307794, -0\.205196, 0\.102598\); table: 0\.8 × 0\.6 × 0\.05 m at \(0\.5, 0, 0\.3\)$/);
  setEnvironment({ floor_z: 0.25, boxes: [] });
  assert.deepEqual(environmentBody(), { floor_z: 0.25, boxes: [] });
  assert.equal(isDefaultEnvironment(), false, "a raised floor is not the server's default");
  assert.equal(environmentText(), "the floor at z = 0.25 m");
  setEnvironment({ floor_z: null, boxes: [] });
  assert.deepEqual(environmentBody(), { floor_z: null, boxes: [] });
  setEnvironment({ floor_z: 0, boxes: [] });
});
