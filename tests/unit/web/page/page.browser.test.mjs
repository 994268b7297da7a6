// @brief The control page in Debian's Chromium (playwright-core) against a real WebServer with
// the recording backend (web_page_test_server): what the page sends (scenes built from the
// controls, coalesced drags, one POST in flight), what it fetches (the viewer image only when
// its epoch changed), and what it shows a viewer account. Rendering is tests/browser's job.
// Without Chromium or playwright-core it fails: deploy/install-deps.sh installs both, so a
// missing one is a broken installation, not a reason to pass.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const sourceDir = process.env.LIGHTBOX_SOURCE_DIR || path.resolve(here, '../../../..');
const serverBin = process.env.LIGHTBOX_PAGE_SERVER;
const chromiumPath = process.env.LIGHTBOX_CHROMIUM || '/usr/bin/chromium';
let chromium;
try {
  const require = createRequire(path.join(sourceDir, 'tests/browser/package.json'));
  ({ chromium } = require('playwright-core'));
} catch {
  console.error('playwright-core is not installed (deploy/install-deps.sh runs npm ci --prefix tests/browser)');
  process.exit(1);
}
if (!fs.existsSync(chromiumPath)) {
  console.error(`no Chromium at ${chromiumPath} (deploy/install-deps.sh installs it)`);
  process.exit(1);
}
if (!serverBin || !fs.existsSync(serverBin)) throw new Error('LIGHTBOX_PAGE_SERVER must name web_page_test_server');

const presets = Object.fromEntries(['ct-bone', 'ct-soft-tissue'].map((n) =>
  [n, JSON.parse(fs.readFileSync(path.join(sourceDir, 'config/presets', n + '.json'), 'utf8'))]));
const CENTER = [12, -30, 140];  // PageBackend's datasetInfo "center"

let dir, server, base, browser;

before(async () => {
  dir = fs.mkdtempSync(path.join(os.tmpdir(), 'lightbox-page-'));
  const ca = spawnSync('bash', [path.join(sourceDir, 'deploy/make-dev-ca.sh'), path.join(dir, 'ca')], { stdio: 'ignore' });
  assert.equal(ca.status, 0, 'make-dev-ca.sh');
  fs.mkdirSync(path.join(dir, 'data'));
  server = spawn(serverBin, [path.join(dir, 'ca'), path.join(dir, 'data')], { stdio: ['pipe', 'pipe', 'inherit'] });
  const port = await new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (d) => {
      out += d;
      const m = /port (\d+)/.exec(out);
      if (m) resolve(Number(m[1]));
    });
    server.on('exit', (code) => reject(new Error(`web_page_test_server exited ${code}`)));
  });
  base = `https://localhost:${port}`;
  browser = await chromium.launch({ executablePath: chromiumPath,
                                    args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'] });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.stdin.end();
  if (dir) fs.rmSync(dir, { recursive: true, force: true });
});

/// A logged-in page that records the scenes it POSTs and the requests it makes.
async function openPage(name, password) {
  const ctx = await browser.newContext({ baseURL: base, ignoreHTTPSErrors: true, viewport: { width: 1280, height: 900 } });
  const page = await ctx.newPage();
  const rec = { scenes: [], requests: [], errors: [], inFlight: 0, maxInFlight: 0 };
  page.on('pageerror', (e) => rec.errors.push(e.message));
  page.on('request', (r) => {
    rec.requests.push({ t: Date.now(), method: r.method(), path: new URL(r.url()).pathname });
    if (r.method() === 'POST' && r.url().endsWith('/api/scene')) {
      rec.scenes.push(JSON.parse(r.postData()));
      rec.inFlight++;
      rec.maxInFlight = Math.max(rec.maxInFlight, rec.inFlight);
    }
  });
  const done = (r) => { if (r.request().method() === 'POST' && r.url().endsWith('/api/scene')) rec.inFlight--; };
  page.on('requestfinished', (r) => done({ request: () => r, url: () => r.url() }));
  page.on('requestfailed', (r) => done({ request: () => r, url: () => r.url() }));
  await page.goto('/');
  await page.fill('#login-name', name);
  await page.fill('#login-password', password);
  await page.click('#login-submit');
  await page.waitForSelector('#dataset-list [data-id="ct1"]');
  return { ctx, page, rec, last: () => rec.scenes[rec.scenes.length - 1] };
}

async function until(what, fn, timeoutMs = 10000) {
  const end = Date.now() + timeoutMs;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}

// A posted scene once the page has sent nothing for 300 ms (drags are coalesced).
async function settled(rec) {
  let n = -1;
  await until('the page to stop posting', async () => {
    const same = rec.scenes.length === n && rec.inFlight === 0;
    n = rec.scenes.length;
    await new Promise((r) => setTimeout(r, 300));
    return same;
  });
  return rec.scenes[rec.scenes.length - 1];
}

const apply = (m, p) => [0, 1, 2].map((i) => m[4 * i] * p[0] + m[4 * i + 1] * p[1] + m[4 * i + 2] * p[2] + m[4 * i + 3]);
const near = (a, b, eps = 1e-6) => a.length === b.length && a.every((x, i) => Math.abs(x - b[i]) < eps);
const worldDir = (m, dir) => { const o = apply(m, CENTER); return apply(m, CENTER.map((c, i) => c + dir[i])).map((x, i) => x - o[i]); };

test('a viewer sees no administration and the page makes no admin call', async () => {
  const { ctx, page, rec } = await openPage('rad1', 'viewer password');
  try {
    await page.waitForTimeout(1500);
    assert.equal(await page.isVisible('#admin-section'), false);
    const admin = rec.requests.filter((r) => /^\/api\/(nodes|ingest|pacs|accounts)/.test(r.path));
    assert.deepEqual(admin, []);
    assert.deepEqual(rec.errors, []);
  } finally { await ctx.close(); }
});

test('the admin page builds scenes from its controls', async () => {
  const { ctx, page, rec } = await openPage('admin', 'admin password');
  try {
    assert.equal(await page.isVisible('#admin-section'), true);
    // Opening a CT: soft-tissue preset inline, DVR, AP about the volume centre.
    await page.click('#dataset-list [data-id="ct1"]');
    let s = await settled(rec);
    assert.equal(s.dataset, 'ct1');
    assert.equal(s.scene.mode, 'dvr');
    assert.deepEqual(s.scene.transfer_function.points, presets['ct-soft-tissue'].points);
    assert.equal(s.scene.window, undefined, 'DVR sends no window');
    const m = s.scene.model.matrix;
    assert.ok(near(apply(m, CENTER), [0, 0, 0]), 'the centre at the world origin');
    assert.ok(near(worldDir(m, [0, -1, 0]), [0, 0, 1]), 'anterior towards the viewer');
    assert.ok(near(worldDir(m, [0, 0, 1]), [0, 1, 0]), 'head up');
    const labelsOffered = () => page.$eval('#mode-select option[value=labels]', (o) => !o.hidden && !o.disabled);
    assert.equal(await labelsOffered(), false, 'no labels mode for ct1');

    // The preset picker sends the preset's points.
    await page.selectOption('#preset-select', 'ct-bone');
    s = await settled(rec);
    assert.deepEqual(s.scene.transfer_function.points, presets['ct-bone'].points);

    // A double-click on the editor adds a point; values stay in order.
    const box = await page.locator('#tf-canvas').boundingBox();
    await page.mouse.dblclick(box.x + box.width * 0.55, box.y + box.height * 0.35);
    s = await settled(rec);
    const pts = s.scene.transfer_function.points;
    assert.equal(pts.length, presets['ct-bone'].points.length + 1);
    for (let i = 1; i < pts.length; i++) assert.ok(pts[i].value >= pts[i - 1].value, 'non-decreasing values');
    assert.equal(await page.isVisible('#tf-remove'), true, 'the new point is selected');
    await page.click('#tf-remove');
    s = await settled(rec);
    assert.equal(s.scene.transfer_function.points.length, presets['ct-bone'].points.length);

    // MIP with the lung window.
    await page.selectOption('#mode-select', 'mip');
    await page.click('button[data-window="1500,-600"]');
    s = await settled(rec);
    assert.equal(s.scene.mode, 'mip');
    assert.deepEqual(s.scene.window, { center: -600, width: 1500 });
    await page.fill('#window-width', '900');
    s = await settled(rec);
    assert.deepEqual(s.scene.window, { center: -600, width: 900 });
    assert.equal(await page.inputValue('#window-width-num'), '900');

    // A head-feet clip plane through the centre keeps the head; flipped, the feet.
    await page.selectOption('#mode-select', 'dvr');
    await page.click('#clip-add');
    s = await settled(rec);
    assert.equal(s.scene.clip_planes.length, 1);
    const keeps = (plane, p) => { const w = apply(s.scene.model.matrix, p); return plane.normal.reduce((a, n, i) => a + n * w[i], plane.offset) >= 0; };
    assert.equal(keeps(s.scene.clip_planes[0], [CENTER[0], CENTER[1], CENTER[2] + 10]), true);
    assert.equal(keeps(s.scene.clip_planes[0], [CENTER[0], CENTER[1], CENTER[2] - 10]), false);
    await page.click('#clip-list button.flip');
    s = await settled(rec);
    assert.equal(keeps(s.scene.clip_planes[0], [CENTER[0], CENTER[1], CENTER[2] - 10]), true);

    // LPO: the left-posterior direction points away from the viewer.
    await page.click('#view-lpo');
    s = await settled(rec);
    const d = worldDir(s.scene.model.matrix, [Math.SQRT1_2, Math.SQRT1_2, 0]);
    assert.ok(near(d, [0, 0, -1]), `LPO: ${d}`);
    await page.fill('#scale', '2');
    s = await settled(rec);
    assert.ok(near(worldDir(s.scene.model.matrix, [0, 0, 1]), [0, 2, 0]), 'scale 2, head still up');

    // The MR study has labels: the mode appears and the table lists them.
    await page.click('#dataset-list [data-id="mr2"]');
    await settled(rec);
    assert.equal(await labelsOffered(), true, 'the labels mode for mr2');
    await page.selectOption('#mode-select', 'labels');
    await page.locator('#label-table tbody tr[data-label="1"] input[type=checkbox]').uncheck();
    s = await settled(rec);
    assert.equal(s.dataset, 'mr2');
    assert.deepEqual(s.scene.labels.map((l) => [l.id, l.visible]), [[1, false], [2, true]]);
    assert.ok(near(s.scene.labels[1].rgba, [40 / 255, 200 / 255, 60 / 255, 1], 1e-3), 'colours from 0-255 tables');
    await page.fill('#label-table tbody tr[data-label="2"] input[type=range]', '0.3');
    s = await settled(rec);
    assert.ok(Math.abs(s.scene.labels[1].rgba[3] - 0.3) < 1e-9, 'label opacity');
    assert.deepEqual(rec.errors, []);
  } finally { await ctx.close(); }
});

test('a drag is sent coalesced, one request in flight, and becomes a new rotation', async () => {
  const { ctx, page, rec } = await openPage('admin', 'admin password');
  try {
    await page.click('#dataset-list [data-id="ct1"]');
    const first = await settled(rec);
    const box = await page.locator('#preview').boundingBox();
    const n0 = rec.scenes.length;
    const t0 = Date.now();
    await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
    await page.mouse.down();
    for (let i = 1; i <= 60; i++) {
      await page.mouse.move(box.x + box.width / 2 + i * 3, box.y + box.height / 2 + i);
      await page.waitForTimeout(15);
    }
    await page.mouse.up();
    const s = await settled(rec);
    const seconds = (Date.now() - t0) / 1000;
    const posts = rec.scenes.length - n0;
    assert.ok(posts >= 2, `the drag was sent (${posts} posts)`);
    assert.ok(posts <= Math.ceil(seconds * 10) + 1, `${posts} posts in ${seconds} s: at most ~10/s`);
    assert.equal(rec.maxInFlight, 1, 'never two scene POSTs at once');
    const a = s.scene.model.matrix, b = first.scene.model.matrix;
    assert.ok([0, 1, 2, 4, 5, 6, 8, 9, 10].some((k) => Math.abs(a[k] - b[k]) > 0.05), 'rotated');
    assert.ok(near(apply(a, CENTER), [0, 0, 0]), 'about the volume centre');
  } finally { await ctx.close(); }
});

test('the viewer image is fetched only when its epoch changes; #epoch follows', async () => {
  const { ctx, page, rec } = await openPage('admin', 'admin password');
  try {
    await page.click('#dataset-list [data-id="ct1"]');
    await settled(rec);
    await until('a viewer image', () => rec.requests.some((r) => r.path === '/api/preview/viewer.jpg'));
    await page.waitForTimeout(800);
    const previews = () => rec.requests.filter((r) => r.path === '/api/preview/viewer.jpg').length;
    const polls = () => rec.requests.filter((r) => r.path === '/api/outputs').length;
    const [p0, o0] = [previews(), polls()];
    await page.waitForTimeout(1500);
    assert.ok(polls() - o0 >= 8, `outputs polled (${polls() - o0} in 1.5 s)`);
    assert.equal(previews(), p0, 'no image fetched while the epoch stands still');
    // A change (here: a view button) moves the epoch: the image is fetched again.
    const epoch = Number(await page.textContent('#epoch'));
    await page.click('#view-axial');
    await until('a new viewer image', () => previews() > p0, 3000);
    await until('#epoch to advance', async () => Number(await page.textContent('#epoch')) > epoch, 3000);
    // The image's epoch comes from X-Lightbox-Epoch.
    await until('the shown epoch', async () => Number(await page.getAttribute('#preview', 'data-epoch')) === epoch + 1, 3000);
  } finally { await ctx.close(); }
});

test('API errors show as one line in #error', async () => {
  const { ctx, page } = await openPage('admin', 'admin password');
  try {
    await page.fill('#ingest-folder-path', '../outside');
    await page.click('#ingest-folder-run');
    await page.waitForSelector('#error', { state: 'visible' });
    assert.equal((await page.textContent('#error')).trim(), "folder path must not contain '..'");
    await page.click('#error');
    assert.equal(await page.isVisible('#error'), false, 'dismissed by a click');
  } finally { await ctx.close(); }
});

test('an admin creates and removes a viewer account from the page', async () => {
  const { ctx, page } = await openPage('admin', 'admin password');
  try {
    await page.waitForSelector('#account-table tr[data-name="rad1"]');
    assert.equal(await page.isDisabled('#account-table tr[data-name="admin"] button'), true, 'not the own account');
    await page.fill('#account-name', 'rad2');
    await page.fill('#account-password', 'a long viewer password');
    await page.selectOption('#account-role', 'viewer');
    await page.click('#account-create');
    await page.waitForSelector('#account-table tr[data-name="rad2"]');
    assert.match(await page.textContent('#account-table tr[data-name="rad2"]'), /viewer/);
    // The new account logs in as a viewer.
    const v = await openPage('rad2', 'a long viewer password');
    assert.equal(await v.page.isVisible('#admin-section'), false);
    await v.ctx.close();
    page.once('dialog', (d) => d.accept());
    await page.click('#account-table tr[data-name="rad2"] button');
    await page.waitForSelector('#account-table tr[data-name="rad2"]', { state: 'detached' });
  } finally { await ctx.close(); }
});

test('a second tablet follows the first one\'s changes while it is idle', async () => {
  const a = await openPage('admin', 'admin password');
  const b = await openPage('rad1', 'viewer password');
  try {
    await a.page.click('#dataset-list [data-id="ct1"]');
    await settled(a.rec);
    await a.page.selectOption('#mode-select', 'mip');
    await a.page.click('#view-lateral');
    const sent = await settled(a.rec);
    // b sends nothing, yet shows a's mode, and its next change keeps a's pose.
    await until('b to take the MIP scene', async () => (await b.page.inputValue('#mode-select')) === 'mip', 5000);
    assert.equal(b.rec.scenes.length, 0, 'following sends nothing');
    await b.page.waitForTimeout(1200);
    await b.page.fill('#window-level', '100');
    const fromB = await settled(b.rec);
    assert.equal(fromB.dataset, 'ct1');
    assert.equal(fromB.scene.mode, 'mip');
    assert.ok(near(fromB.scene.model.matrix, sent.scene.model.matrix), 'b kept a\'s lateral view');
    assert.equal(fromB.scene.window.center, 100);
  } finally {
    await a.ctx.close();
    await b.ctx.close();
  }
});
