// @brief The page's pose maths (server/web/page/pose.js) against anatomy: each standard view
// puts the patient's directions where a radiologist expects them, drags turn the way the finger
// goes, model.matrix is row-major LPS mm -> world mm about the volume centre, and clip planes
// keep exactly the patient-side half they promise (checked by mapping patient points).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { VIEWS, clipPlaneJson, defaultPose, modelMatrix, moveByDrag, poseFromMatrix,
         rotateByDrag } from '../../../../server/web/page/pose.js';

const center = [12, -30, 140];  // LPS mm, not the origin: the centre must matter

// Row-major 4x4 times a point.
function apply(m, p) {
  return [0, 1, 2].map((i) => m[4 * i] * p[0] + m[4 * i + 1] * p[1] + m[4 * i + 2] * p[2] + m[4 * i + 3]);
}
const near = (a, b, eps = 1e-9) => a.every((x, i) => Math.abs(x - b[i]) <= eps);
function assertNear(a, b, eps = 1e-9) {
  assert.ok(near(a, b, eps), `${JSON.stringify(a)} != ${JSON.stringify(b)}`);
}
// Where 10 mm in a patient direction (LPS) goes in world, for a pose.
function worldOf(pose, dir) {
  const m = modelMatrix(pose, center);
  const o = apply(m, center);
  const p = apply(m, center.map((c, i) => c + 10 * dir[i]));
  return p.map((x, i) => (x - o[i]) / 10);
}
const LEFT = [1, 0, 0], RIGHT = [-1, 0, 0], POSTERIOR = [0, 1, 0], ANTERIOR = [0, -1, 0];
const HEAD = [0, 0, 1];
const SCREEN_RIGHT = [1, 0, 0], SCREEN_UP = [0, 1, 0], TOWARDS_VIEWER = [0, 0, 1];
const viewPose = (name) => ({ ...defaultPose(), rotation: VIEWS[name] });

test('the volume centre sits at the translation, the last row is 0 0 0 1', () => {
  const pose = { ...defaultPose(), translation: [5, -7, 9], scale: 2 };
  const m = modelMatrix(pose, center);
  assert.equal(m.length, 16);
  assert.deepEqual(m.slice(12), [0, 0, 0, 1]);
  assertNear(apply(m, center), [5, -7, 9]);
});

test('AP: facing the patient, head up, patient left on the viewer right', () => {
  const p = viewPose('ap');
  assertNear(worldOf(p, ANTERIOR), TOWARDS_VIEWER);
  assertNear(worldOf(p, HEAD), SCREEN_UP);
  assertNear(worldOf(p, LEFT), SCREEN_RIGHT);
});

test('lateral: from the patient right, anterior on the viewer right', () => {
  const p = viewPose('lateral');
  assertNear(worldOf(p, RIGHT), TOWARDS_VIEWER);
  assertNear(worldOf(p, HEAD), SCREEN_UP);
  assertNear(worldOf(p, ANTERIOR), SCREEN_RIGHT);
});

test('sagittal: from the patient left, anterior on the viewer left', () => {
  const p = viewPose('sagittal');
  assertNear(worldOf(p, LEFT), TOWARDS_VIEWER);
  assertNear(worldOf(p, HEAD), SCREEN_UP);
  assertNear(worldOf(p, POSTERIOR), SCREEN_RIGHT);
});

test('axial: from the feet, anterior up, patient left on the viewer right', () => {
  const p = viewPose('axial');
  assertNear(worldOf(p, HEAD), [0, 0, -1]);
  assertNear(worldOf(p, ANTERIOR), SCREEN_UP);
  assertNear(worldOf(p, LEFT), SCREEN_RIGHT);
});

test('LPO: the left-posterior side faces away, head up, 45 degrees from AP', () => {
  const p = viewPose('lpo');
  const s = Math.SQRT1_2;
  assertNear(worldOf(p, [s, s, 0]), [0, 0, -1]);
  assertNear(worldOf(p, HEAD), SCREEN_UP);
  const ap = worldOf(viewPose('ap'), ANTERIOR), lpo = worldOf(p, ANTERIOR);
  assert.ok(Math.abs(ap[0] * lpo[0] + ap[1] * lpo[1] + ap[2] * lpo[2] - s) < 1e-9);
});

test('every view is a proper rotation (no mirror image)', () => {
  for (const [name, r] of Object.entries(VIEWS)) {
    const det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    assert.ok(Math.abs(det - 1) < 1e-12, name);
  }
});

test('dragging right turns the front to the right, dragging down turns it down', () => {
  const front = (pose) => worldOf(pose, ANTERIOR);  // AP: the front faces the viewer
  const right = rotateByDrag(defaultPose(), 30, 0);
  assert.ok(front(right)[0] > 0.2 && Math.abs(front(right)[1]) < 1e-9);
  const down = rotateByDrag(defaultPose(), 0, 30);
  assert.ok(front(down)[1] < -0.2 && Math.abs(front(down)[0]) < 1e-9);
  // 100 sideways drags adding up to one full turn come back to the start.
  let p = defaultPose();
  for (let i = 0; i < 100; i++) p = rotateByDrag(p, 2 * Math.PI / 0.01 / 100, 0);
  assertNear(front(p), TOWARDS_VIEWER, 1e-9);
  // Many mixed drags leave a rotation (no drift into shear or scale).
  for (let i = 0; i < 2000; i++) p = rotateByDrag(p, 3 + (i % 7), -2 + (i % 5));
  const q = poseFromMatrix(modelMatrix(p, center), center);
  assert.ok(q, 'still a similarity');
  assert.ok(Math.abs(q.scale - 1) < 1e-9);
});

test('moving follows the screen: right is +x, down is -y', () => {
  const p = moveByDrag(defaultPose(), 10, 20, 0.5);
  assertNear(p.translation, [5, -10, 0]);
});

test('scale scales about the centre', () => {
  const p = { ...defaultPose(), scale: 2.5 };
  assertNear(worldOf(p, HEAD), [0, 2.5, 0]);
  assertNear(apply(modelMatrix(p, center), center), [0, 0, 0]);
});

test('poseFromMatrix inverts modelMatrix and refuses non-similarities', () => {
  let p = rotateByDrag(viewPose('lpo'), 17, -40);
  p = { ...p, scale: 1.7, translation: [3, 4, -5] };
  const q = poseFromMatrix(modelMatrix(p, center), center);
  assert.ok(Math.abs(q.scale - 1.7) < 1e-9);
  assertNear(q.translation, [3, 4, -5]);
  assertNear(modelMatrix(q, center), modelMatrix(p, center));
  assert.equal(poseFromMatrix([2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], center), null);
  assert.equal(poseFromMatrix([-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1], center), null);
  assert.equal(poseFromMatrix([1, 2, 3], center), null);
});

// Kept by a SCENE.md plane: dot(n, w) + offset >= 0 (after normalising n).
function kept(plane, w) {
  const l = Math.hypot(...plane.normal);
  return (plane.normal[0] * w[0] + plane.normal[1] * w[1] + plane.normal[2] * w[2] + plane.offset) / l >= 0;
}

test('patient-axis clip planes keep the promised side wherever the volume is', () => {
  const poses = [defaultPose(),
                 { ...rotateByDrag(viewPose('lateral'), 40, 25), scale: 0.6, translation: [30, -12, 8] },
                 { ...viewPose('axial'), scale: 3, translation: [-5, 5, 50] }];
  const axes = { x: 0, y: 1, z: 2 };
  let seed = 7;
  const rnd = () => ((seed = (seed * 16807) % 2147483647) / 2147483647) * 2 - 1;
  for (const pose of poses) {
    const m = modelMatrix(pose, center);
    for (const [axis, k] of Object.entries(axes)) {
      for (const flip of [false, true]) {
        const plane = clipPlaneJson({ axis, position: 20, flip }, pose);
        for (let i = 0; i < 50; i++) {
          const p = center.map((c) => c + 100 * rnd());
          const along = p[k] - center[k];
          if (Math.abs(along - 20) < 1e-6) continue;
          // Not flipped: the side towards L, P or S of the plane 20 mm from the centre.
          const expect = flip ? along < 20 : along > 20;
          assert.equal(kept(plane, apply(m, p)), expect, `${axis} flip=${flip} p=${p}`);
        }
      }
    }
  }
});

test('the view-facing clip plane cuts away what is nearer the viewer', () => {
  const pose = { ...rotateByDrag(defaultPose(), 50, 10), scale: 2, translation: [0, 0, 15] };
  const plane = clipPlaneJson({ axis: 'view', position: -10, flip: false }, pose);
  // The plane is at world z = 15 + 2 * (-10) = -5.
  assert.equal(kept(plane, [100, -40, -6]), true);
  assert.equal(kept(plane, [0, 0, -4]), false);
  const flipped = clipPlaneJson({ axis: 'view', position: -10, flip: true }, pose);
  assert.equal(kept(flipped, [0, 0, -6]), false);
  assert.equal(kept(flipped, [3, 3, -4]), true);
});
