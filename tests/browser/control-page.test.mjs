// @brief Browser tests of the control page (issue 5): Debian's Chromium, driven by playwright-core,
// against a real lightbox-server, two lightbox-nodes and a real Orthanc (lib/stack.mjs).
// The tests run in order on one stack: log in, choose the bundled CT (its preview, then its
// light-field DVI frame), switch a preset, rotate by dragging, ingest from the PACS, and a viewer
// account refused the admin actions.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, describe, it } from 'node:test';

import { request } from './lib/https.mjs';
import {
  changedFraction, csrfOf, decodeJpeg, fetchPreview, greyStdDev, launchBrowser, login, newContext,
  previewShown, shownEpoch, trackScenePosts,
} from './lib/page.mjs';
import { waitFor } from './lib/processes.mjs';
import { Stack, pacsSeriesDir } from './lib/stack.mjs';

// The render of one light-field epoch of the CT takes seconds on llvmpipe; allow for a loaded CI.
const FRAME_MS = Number(process.env.LIGHTBOX_BROWSER_FRAME_MS || 60000);

describe('control page in Chromium', { timeout: 540000 }, () => {
  let stack, browser, ctx, page, scenePosts;
  let failed = false;

  before(async () => {
    stack = new Stack();
    try {
      await stack.start();
      browser = await launchBrowser();
      ctx = await newContext(browser, stack.baseUrl);
      page = await ctx.newPage();
      scenePosts = trackScenePosts(page);
      page.on('pageerror', (e) => process.stderr.write(`[page error] ${e.message}\n`));
    } catch (e) {
      failed = true;
      throw e;
    }
  }, { timeout: 300000 });

  after(async () => {
    if (failed && stack) process.stderr.write(`${stack.tails()}\n`);
    if (browser) await browser.close().catch(() => {});
    if (stack) await stack.stop();
  });

  // Records a failure so that after() prints the processes' logs.
  const step = (name, fn, timeout = 120000) =>
    it(name, { timeout }, async () => {
      try { await fn(); } catch (e) { failed = true; throw e; }
    });

  step('an unauthenticated GET /api/datasets answers 401', async () => {
    const r = await request(`${stack.baseUrl}/api/datasets`, { ca: stack.ca });
    assert.equal(r.status, 401);
    assert.ok(r.json && typeof r.json.error === 'string', 'a JSON {"error"} body');
    // The same from a browser context without a session.
    const anon = await newContext(browser, stack.baseUrl);
    try {
      const b = await anon.request.get('/api/datasets');
      assert.equal(b.status(), 401);
    } finally { await anon.close(); }
  });

  step('a wrong password is refused; the right one logs in and lists the datasets', async () => {
    await login(page, 'admin', `${stack.adminPassword}-wrong`);
    await page.waitForSelector('#error', { state: 'visible', timeout: 10000 });
    assert.match((await page.textContent('#error')).trim(), /\S/, 'a visible error message');
    assert.equal(await page.locator('#dataset-list [data-id]').count(), 0, 'no datasets shown');
    assert.equal((await page.request.get('/api/me')).status(), 401, 'no session after a failed login');
    assert.ok(!(await ctx.cookies()).some((c) => c.name === 'lb_session'), 'no session cookie');

    await login(page, 'admin', stack.adminPassword);
    const ids = (await stack.admin.call('GET', '/api/datasets')).json.datasets.map((d) => d.id).sort();
    assert.deepEqual(ids, [stack.ctId, stack.phantomId].sort(), 'the server lists the two stores');
    await page.waitForSelector(`#dataset-list [data-id="${stack.ctId}"]`, { timeout: 15000 });
    const shown = await page.$$eval('#dataset-list [data-id]', (els) => els.map((e) => e.dataset.id).sort());
    assert.deepEqual(shown, ids);
    const me = await page.request.get('/api/me');
    assert.equal(me.status(), 200);
    assert.equal((await me.json()).role, 'admin');
    assert.ok(await page.isVisible('#admin-section'), 'an admin sees the admin section');
  });

  let ctFrame;  // {epoch, bytes, image} of the CT's newest preview
  step('choosing the bundled CT shows its preview', async () => {
    const from = scenePosts.count;
    await page.click(`#dataset-list [data-id="${stack.ctId}"]`);
    // The epoch the page's scene got: the viewer preview of that epoch is what must show.
    const epoch = await scenePosts.settled(from);
    const scene = (await stack.admin.call('GET', '/api/scene')).json;
    assert.equal(scene.dataset, stack.ctId, 'the cluster shows the CT');
    assert.ok(scene.epoch >= epoch);
    ctFrame = await waitFor(`a viewer preview of epoch >= ${epoch}`, async () => {
      const p = await fetchPreview(page);
      return p.status === 200 && p.epoch >= epoch ? p : null;
    }, { timeoutMs: FRAME_MS, intervalMs: 100 });
    ctFrame.image = await decodeJpeg(page, ctFrame.bytes);
    assert.ok(greyStdDev(ctFrame.image) > 5, 'the CT preview is not a blank image');
    // The page's own <img> shows a frame of the CT too (not an empty element).
    const shown = await waitFor('#preview to show an image', () => previewShown(page), { timeoutMs: 15000 });
    assert.equal(shown.width, ctFrame.image.width);
    await waitFor('#epoch to show the CT epoch', async () => (await shownEpoch(page)) >= epoch,
                  { timeoutMs: 10000 });
  });

  step('the composed light-field DVI frame of that scene follows, shown in the DVI strip', async () => {
    // The full light-field epoch comes after the preview epoch, on the display's one DVI output.
    const display = JSON.parse(fs.readFileSync(stack.displayFile, 'utf8'));
    const dvi = await waitFor(`dvi-0-0 of an epoch after ${ctFrame.epoch}`, async () => {
      const p = await fetchPreview(page, 'dvi-0-0');
      return p.status === 200 && p.epoch > ctFrame.epoch ? p : null;
    }, { timeoutMs: 2 * FRAME_MS, intervalMs: 250 });
    const image = await decodeJpeg(page, dvi.bytes);
    assert.deepEqual([image.width, image.height], [display.dvi.width, display.dvi.height], 'a whole DVI frame');
    assert.ok(greyStdDev(image) > 5, 'the DVI frame is not blank');
    const outputs = (await stack.admin.call('GET', '/api/outputs')).json.outputs;
    assert.deepEqual(outputs.map((o) => o.name).sort(), ['dvi-0-0', 'viewer'], 'one DVI output and the viewer');
    const thumb = await waitFor('#dvi-strip to show dvi-0-0', () => previewShown(page, '#dvi-strip [data-output="dvi-0-0"] img'),
                                { timeoutMs: 15000, intervalMs: 100 });
    assert.deepEqual([thumb.width, thumb.height], [display.dvi.width, display.dvi.height]);
  });

  /// Waits for a preview of epoch >= e and for #preview to show something other than `was`.
  async function waitForNewPreview(e, was) {
    const p = await waitFor(`a viewer preview of epoch >= ${e}`, async () => {
      const x = await fetchPreview(page);
      return x.status === 200 && x.epoch >= e ? x : null;
    }, { timeoutMs: FRAME_MS, intervalMs: 100 });
    p.image = await decodeJpeg(page, p.bytes);
    const shown = await waitFor('#preview to change', async () => {
      const s = await previewShown(page);
      return s && changedFraction(s, was) > 0.01 ? s : null;
    }, { timeoutMs: 15000, intervalMs: 100 });
    return { p, shown };
  }

  step('switching the preset changes the preview and advances the epoch', async () => {
    const before = await shownEpoch(page);
    const beforeShown = await previewShown(page);
    const current = await page.inputValue('#preset-select');
    const options = await page.$$eval('#preset-select option', (os) => os.map((o) => o.value));
    // Bone against soft tissue: most of the abdomen turns transparent.
    const next = current === 'ct-bone' ? 'ct-soft-tissue' : 'ct-bone';
    assert.ok(options.includes(next), `#preset-select offers ${next} (has ${options.join(', ')})`);
    const from = scenePosts.count;
    await page.selectOption('#preset-select', next);
    const epoch = await scenePosts.settled(from);
    assert.ok(epoch > ctFrame.epoch, `the submitted epoch ${epoch} is after ${ctFrame.epoch}`);
    await waitFor('#epoch to advance', async () => (await shownEpoch(page)) >= epoch, { timeoutMs: 10000 });
    assert.ok((await shownEpoch(page)) > before);
    // The scene on the cluster carries the new preset: by name, or as its points inline.
    const sent = (await stack.admin.call('GET', '/api/scene')).json;
    const tf = sent.scene.transfer_function;
    if (tf.preset !== undefined) {
      assert.equal(tf.preset, next);
    } else {
      const preset = (await stack.admin.call('GET', '/api/presets')).json.presets.find((x) => x.name === next);
      const want = (preset.transfer_function || preset).points;
      assert.equal(tf.points.length, want.length, `the ${next} preset's points`);
      tf.points.forEach((pt, k) => {
        assert.ok(Math.abs(pt.value - want[k].value) < 1e-6, `point ${k} value`);
        pt.rgba.forEach((c, j) => assert.ok(Math.abs(c - want[k].rgba[j]) < 1e-3, `point ${k} rgba[${j}]`));
      });
    }

    const { p, shown } = await waitForNewPreview(epoch, beforeShown);
    assert.ok(!p.bytes.equals(ctFrame.bytes), 'the JPEG bytes differ');
    assert.ok(changedFraction(p.image, ctFrame.image) > 0.02,
              `the preset changes more than 2% of the pixels (${changedFraction(p.image, ctFrame.image)})`);
    assert.ok(changedFraction(shown, beforeShown) > 0.01);
    ctFrame = p;
  });

  step('dragging on the preview rotates the volume: epoch advances, preview changes', async () => {
    const beforeEpoch = await shownEpoch(page);
    const beforeShown = await previewShown(page);
    const beforeScene = (await stack.admin.call('GET', '/api/scene')).json;
    const box = await page.locator('#preview').boundingBox();
    assert.ok(box && box.width > 50 && box.height > 50, 'the preview is a sizeable target');
    const [x, y] = [box.x + box.width / 2, box.y + box.height / 2];
    const from = scenePosts.count;
    await page.mouse.move(x, y);
    await page.mouse.down();
    await page.mouse.move(x + box.width * 0.3, y + box.height * 0.05, { steps: 12 });
    await page.mouse.up();
    const epoch = await scenePosts.settled(from);
    assert.ok(epoch > beforeScene.epoch, `the drag's epoch ${epoch} is after ${beforeScene.epoch}`);
    const scene = (await stack.admin.call('GET', '/api/scene')).json;
    await waitFor('#epoch to advance', async () => (await shownEpoch(page)) >= epoch, { timeoutMs: 10000 });
    assert.ok((await shownEpoch(page)) > beforeEpoch);
    // The model matrix is still a rotation times the page's uniform scale (orthogonal rows of
    // one length, unchanged by the drag), and a different rotation.
    const m = scene.scene.model.matrix, m0 = beforeScene.scene.model.matrix;
    const rows = (x) => [0, 1, 2].map((i) => [x[4 * i], x[4 * i + 1], x[4 * i + 2]]);
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const r = rows(m);
    const scale2 = dot(r[0], r[0]);
    assert.ok(Math.abs(scale2 - dot(rows(m0)[0], rows(m0)[0])) < 1e-6 * scale2, 'a drag keeps the scale');
    for (let i = 0; i < 3; i++) {
      for (let j = 0; j < 3; j++) {
        const d = dot(r[i], r[j]) / scale2;
        assert.ok(Math.abs(d - (i === j ? 1 : 0)) < 1e-6, `rows ${i}.${j} = ${d}: a scaled rotation`);
      }
    }
    const delta = [0, 1, 2, 4, 5, 6, 8, 9, 10].reduce((s, k) => s + Math.abs(m[k] - m0[k]), 0) / Math.sqrt(scale2);
    assert.ok(delta > 0.05, `the rotation changed (${delta})`);
    const { p } = await waitForNewPreview(epoch, beforeShown);
    assert.ok(changedFraction(p.image, ctFrame.image) > 0.02, 'the rotated CT looks different');
  });

  step('ingest from the test Orthanc through the page: the new dataset appears', async () => {
    const want = stack.pacsSeries;
    const before = new Set((await stack.admin.call('GET', '/api/datasets')).json.datasets.map((d) => d.id));
    await page.fill('#pacs-patient-id', want.patientId);
    await page.click('#pacs-query');
    await page.waitForSelector('#pacs-results button.ingest', { timeout: 30000 });
    const rows = page.locator('#pacs-results button.ingest');
    assert.equal(await rows.count(), 1, 'one series for this patient in the test PACS');
    const started = page.waitForResponse((r) => r.url().endsWith('/api/ingest/pacs') && r.request().method() === 'POST');
    await rows.first().click();
    const res = await started;
    assert.equal(res.status(), 202);
    const { job } = await res.json();
    const done = await waitFor(`ingest job ${job} to finish`, async () => {
      const j = (await stack.admin.call('GET', `/api/ingest/${job}`)).json;
      return j.done ? j : null;
    }, { timeoutMs: 90000, intervalMs: 250 });
    assert.equal(done.error, undefined, `the job failed: ${done.error}`);
    assert.ok(done.dataset && !before.has(done.dataset), 'a new dataset id');
    await page.waitForSelector(`#dataset-list [data-id="${done.dataset}"]`, { timeout: 15000 });
    const listed = (await stack.admin.call('GET', '/api/datasets')).json.datasets.find((d) => d.id === done.dataset);
    assert.ok(listed, 'GET /api/datasets lists it');
    assert.equal(listed.status, 'ok');
    assert.equal(listed.modality, 'CT');
    assert.deepEqual(listed.dims, [want.columns, want.rows, want.instances], 'the PACS series\' grid');
    // The page's progress display ends complete.
    const prog = await page.$eval('#ingest-progress', (e) => ({ tag: e.tagName, value: e.value, max: e.max, text: e.textContent }));
    if (prog.tag === 'PROGRESS') assert.equal(prog.value, prog.max, 'the progress bar is full');
    else assert.match(prog.text, /done|100|complete|ready/i);
  });

  step('a viewer account does not see the admin section and is refused admin actions', async () => {
    const adminCsrf = await csrfOf(page);
    const password = 'viewer-pw-' + Math.random().toString(36).slice(2);
    const created = await page.request.post('/api/accounts', {
      headers: { 'X-CSRF-Token': adminCsrf },
      data: { name: 'radiologist', password, role: 'viewer' },
    });
    assert.ok([200, 201].includes(created.status()), `POST /api/accounts: HTTP ${created.status()}`);
    const datasetsBefore = (await stack.admin.call('GET', '/api/datasets')).json.datasets;
    const storesBefore = fs.readdirSync(stack.dataDir).sort();

    // A folder the admin could ingest (inside --ingest-root), so only the role is refused.
    const folder = path.join(stack.incomingDir, 'series');
    fs.mkdirSync(folder, { recursive: true });
    for (const f of fs.readdirSync(pacsSeriesDir)) fs.copyFileSync(path.join(pacsSeriesDir, f), path.join(folder, f));
    const vctx = await newContext(browser, stack.baseUrl);
    try {
      const v = await vctx.newPage();
      await login(v, 'radiologist', password);
      await v.waitForSelector(`#dataset-list [data-id="${stack.ctId}"]`, { timeout: 15000 });
      assert.equal((await (await v.request.get('/api/me')).json()).role, 'viewer');
      assert.ok(!(await v.isVisible('#admin-section')), '#admin-section hidden from a viewer');
      const csrf = await csrfOf(v);
      const ingest = await v.request.post('/api/ingest/folder', {
        headers: { 'X-CSRF-Token': csrf }, data: { path: folder },
      });
      assert.equal(ingest.status(), 403, 'POST /api/ingest/folder');
      const del = await v.request.delete(`/api/datasets/${stack.phantomId}`, { headers: { 'X-CSRF-Token': csrf } });
      assert.equal(del.status(), 403, 'DELETE /api/datasets/{id}');
      const nodes = await v.request.get('/api/nodes');
      assert.equal(nodes.status(), 403, 'GET /api/nodes');
      // The viewer still reads what any user may.
      assert.equal((await v.request.get('/api/datasets')).status(), 200);
    } finally { await vctx.close(); }

    assert.deepEqual((await stack.admin.call('GET', '/api/datasets')).json.datasets, datasetsBefore,
                     'the datasets are unchanged');
    assert.deepEqual(fs.readdirSync(stack.dataDir).sort(), storesBefore, 'no store added or removed');
    // The audit log has both refusals, and no patient id or folder path (after the PACS query).
    const auditText = fs.readFileSync(path.join(stack.webDataDir, 'audit.log'), 'utf8');
    const audit = auditText.trim().split('\n').map((l) => JSON.parse(l));
    const refused = audit.filter((a) => a.user === 'radiologist' && /^refused/.test(a.result));
    assert.ok(refused.length >= 2, `audit lines refusing the viewer: ${JSON.stringify(refused)}`);
    assert.ok(!auditText.includes(stack.pacsSeries.patientId), 'no patient id in the audit log');
    assert.ok(!auditText.includes(folder), 'no folder path in the audit log');
  });
});
