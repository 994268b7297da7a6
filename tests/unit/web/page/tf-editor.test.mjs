// @brief The transfer-function editor's point model (server/web/page/tf-editor.js): colours
// interpolate piecewise-linearly, edits keep values non-decreasing as SCENE.md requires, the
// histogram is log-scaled, and the shipped presets load unchanged.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { hexOf, insertPoint, interpolate, logBins, movePoint, normalizePoints, opacityToUnit, percentileRange, rescaler,
         removePoint, rgbOfHex, unitToOpacity } from '../../../../server/web/page/tf-editor.js';

const here = path.dirname(fileURLToPath(import.meta.url));
const presetsDir = path.resolve(here, '../../../../config/presets');

const ramp = () => [
  { value: -100, rgba: [0, 0, 0, 0] },
  { value: 100, rgba: [1, 0.5, 0, 0.4] },
  { value: 300, rgba: [1, 1, 1, 1] },
];

test('interpolate is piecewise linear and constant beyond the ends', () => {
  const p = ramp();
  assert.deepEqual(interpolate(p, -500), [0, 0, 0, 0]);
  assert.deepEqual(interpolate(p, 0), [0.5, 0.25, 0, 0.2]);
  assert.deepEqual(interpolate(p, 200), [1, 0.75, 0.5, 0.7]);
  assert.deepEqual(interpolate(p, 1000), [1, 1, 1, 1]);
  assert.deepEqual(interpolate([], 0), [0, 0, 0, 0]);
});

test('a new point takes the curve colour there, in value order', () => {
  const p = ramp();
  const i = insertPoint(p, 0, 0.9);
  assert.equal(i, 1);
  assert.deepEqual(p.map((x) => x.value), [-100, 0, 100, 300]);
  assert.deepEqual(p[1].rgba, [0.5, 0.25, 0, 0.9]);
});

test('moving a point stops at its neighbours and clamps the opacity', () => {
  const p = ramp();
  movePoint(p, 1, 1000, 2);
  assert.equal(p[1].value, 300);
  assert.equal(p[1].rgba[3], 1);
  movePoint(p, 1, -1000, -1);
  assert.equal(p[1].value, -100);
  assert.equal(p[1].rgba[3], 0);
  movePoint(p, 0, -5000, 0.5);  // the first point may go further down
  assert.equal(p[0].value, -5000);
  for (let k = 1; k < p.length; k++) assert.ok(p[k].value >= p[k - 1].value);
});

test('two points are the least a transfer function keeps', () => {
  const p = ramp();
  assert.equal(removePoint(p, 1), true);
  assert.equal(p.length, 2);
  assert.equal(removePoint(p, 0), false);
  assert.equal(removePoint(p, 5), false);
  assert.equal(p.length, 2);
});

test('normalizePoints sorts stably, clamps colours and copies', () => {
  const src = [{ value: 5, rgba: [2, 0, 0, 1] }, { value: 1, rgba: [0, 0, 0, 0] },
               { value: 5, rgba: [0, 1, 0, 1] }];
  const p = normalizePoints(src);
  assert.deepEqual(p.map((x) => x.value), [1, 5, 5]);
  assert.deepEqual(p[1].rgba, [1, 0, 0, 1]);  // the step keeps its order
  assert.deepEqual(p[2].rgba, [0, 1, 0, 1]);
  p[0].value = 99;
  assert.equal(src[1].value, 1);
});

test('log-scaled histogram bars: the tallest is 1, empty bins are 0', () => {
  const b = logBins([0, 9, 99999, 99]);
  assert.equal(b[0], 0);
  assert.equal(b[2], 1);
  assert.ok(Math.abs(b[1] - Math.log(10) / Math.log(100000)) < 1e-12);
  assert.ok(b[3] > b[1] && b[3] < b[2]);
  assert.deepEqual(logBins([]), []);
  assert.deepEqual(logBins(undefined), []);
});

test('colours round-trip through input type=color', () => {
  assert.equal(hexOf([1, 0.5, 0, 1]), '#ff8000');
  assert.deepEqual(rgbOfHex('#ff8000').map((x) => Math.round(x * 255)), [255, 128, 0]);
  assert.equal(rgbOfHex('red'), null);
  for (const a of [0, 0.01, 0.3, 1]) assert.ok(Math.abs(unitToOpacity(opacityToUnit(a)) - a) < 1e-12);
});

test('the shipped presets load as they are', () => {
  const files = fs.readdirSync(presetsDir).filter((f) => f.endsWith('.json'));
  assert.ok(files.length >= 4);
  for (const f of files) {
    const preset = JSON.parse(fs.readFileSync(path.join(presetsDir, f), 'utf8'));
    const points = preset.points || preset.transfer_function.points;
    assert.deepEqual(normalizePoints(points), points.map(({ value, rgba }) => ({ value, rgba })), f);
  }
});

test('percentiles of a histogram interpolate inside bins', () => {
  // 100 counts evenly over [0, 100): the 10% point is at 10, the 90% point at 90.
  const even = { min: 0, max: 100, bins: new Array(10).fill(10) };
  const [a, b] = percentileRange(even, 0.1, 0.9);
  assert.ok(Math.abs(a - 10) < 1e-9 && Math.abs(b - 90) < 1e-9, `${a} ${b}`);
  // An outlier bin at the top barely moves the 99.5% point.
  const skewed = { min: 0, max: 1000, bins: [0, 500, 500, 0, 0, 0, 0, 0, 0, 1] };
  const [lo, hi] = percentileRange(skewed);
  assert.ok(lo > 100 && lo < 110, String(lo));
  assert.ok(hi > 290 && hi < 300, String(hi));
  assert.equal(percentileRange({ min: 0, max: 1, bins: [0, 0] }), null);
  assert.equal(percentileRange(null), null);
});

test('rescaler maps the preset scale onto a range, widths by the same factor', () => {
  const r = rescaler([0, 1000], [200, 2200]);
  assert.equal(r.value(0), 200);
  assert.equal(r.value(500), 1200);
  assert.equal(r.value(1000), 2200);
  assert.equal(r.width(800), 1600);
});
