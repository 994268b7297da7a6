// @brief Latency from a control change in the page to the first preview frame that shows it
// (issue 5): the browser tests' stack (lightbox-server, two lightbox-nodes, loopback TLS) and
// Debian's Chromium; N changes alternating a preset switch and a small rotation drag.
//
// Usage: node tests/bench/web/latency_bench.mjs [--n 30] [--dataset ct|phantom] [--out DIR] [--name STEM]
//   (LIGHTBOX_BIN_DIR: the executables, default build/bin; --out default docs/benchmarks/web)
// For each change: t0 = the page's own timestamp of the input event (a capture listener), then
//   preview_ms: the #preview <img> load that follows the first /api/preview/viewer.jpg answer
//               whose X-Lightbox-Epoch is >= the epoch the page's POST /api/scene got back;
//   dvi_ms:     GET /api/outputs shows dvi-0-0 at that epoch (polled every 20 ms: the complete
//               light-field DVI frame, all 16 projector images from both nodes, composed);
//   post_ms:    the POST /api/scene answer (the scene accepted and numbered).
// Writes STEM.csv, STEM.json (+ STEM.png through plot_latency.py) into --out; STEM is latency
// for the CT, latency-phantom for the phantom.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import { fetchPreview, launchBrowser, login, newContext, trackScenePosts } from '../../browser/lib/page.mjs';
import { sleep, waitFor } from '../../browser/lib/processes.mjs';
import { Stack, binDir, sourceDir } from '../../browser/lib/stack.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const opt = (name, def) => {
  const i = args.indexOf(`--${name}`);
  return i >= 0 && i + 1 < args.length ? args[i + 1] : def;
};
const N = Number(opt('n', 30));
const datasetKind = opt('dataset', 'ct');
const outDir = path.resolve(opt('out', path.join(sourceDir, 'docs/benchmarks/web')));
const stem = opt('name', datasetKind === 'ct' ? 'latency' : `latency-${datasetKind}`);
const TIMEOUT = 120000;

function percentile(values, p) {
  const s = values.slice().sort((a, b) => a - b);
  if (!s.length) return NaN;
  const k = (s.length - 1) * p;
  const lo = Math.floor(k), hi = Math.ceil(k);
  return s[lo] + (s[hi] - s[lo]) * (k - lo);
}
const round1 = (x) => Math.round(x * 10) / 10;
const summary = (v) => ({ p50: round1(percentile(v, 0.5)), p95: round1(percentile(v, 0.95)),
                          min: round1(Math.min(...v)), max: round1(Math.max(...v)), n: v.length });

const loadAtStart = os.loadavg()[0];
// Which build ran: HEAD when the run starts and the executables' modification times (a build
// that is newer than the commit, or relinked during the run, shows here).
const gitAtStart = (() => {
  try {
    const g = (a) => execFileSync('git', ['-C', sourceDir, ...a], { encoding: 'utf8' }).trim();
    return g(['rev-parse', '--short', 'HEAD']) + (g(['status', '--porcelain', '--untracked-files=no']) ? '+changes' : '');
  } catch { return ''; }
})();
const binaryTimes = Object.fromEntries(['lightbox-server', 'lightbox-node', 'lightbox-ingest'].map((b) => {
  try { return [b, fs.statSync(path.join(binDir, b)).mtime.toISOString()]; } catch { return [b, null]; }
}));
const stack = new Stack();
let browser;
let sampling = false;
try {
  await stack.start({ withCt: datasetKind === 'ct', withPacs: false });
  const dataset = datasetKind === 'ct' ? stack.ctId : stack.phantomId;
  browser = await launchBrowser();
  const ctx = await newContext(browser, stack.baseUrl);
  const page = await ctx.newPage();

  // Every preview answer and scene POST, with node's wall clock (the machine clock the page's
  // performance.timeOrigin + now() also reads).
  const previews = [];
  page.on('response', (r) => {
    if (new URL(r.url()).pathname !== '/api/preview/viewer.jpg') return;
    previews.push({ t: Date.now(), epoch: Number(r.headers()['x-lightbox-epoch']), url: r.url(), status: r.status() });
  });
  const scenePosts = trackScenePosts(page);
  const posts = scenePosts.posts;

  await login(page, 'admin', stack.adminPassword);
  await page.waitForSelector(`#dataset-list [data-id="${dataset}"]`, { timeout: 30000 });
  // The page's own record of input events and preview loads, on its clock.
  await page.evaluate(() => {
    const now = () => performance.timeOrigin + performance.now();
    window.__lbBench = { inputs: [], loads: [] };
    for (const type of ['change', 'input', 'pointermove', 'pointerup']) {
      document.addEventListener(type, (e) => window.__lbBench.inputs.push({ type, t: now(), target: e.target.id || '' }), true);
    }
    document.addEventListener('load', (e) => {
      const img = e.target;
      if (img && img.id === 'preview') {
        window.__lbBench.loads.push({ t: now(), src: img.currentSrc || img.src, epoch: Number(img.dataset.epoch) });
      }
    }, true);
  });
  const from = scenePosts.count;
  await page.click(`#dataset-list [data-id="${dataset}"]`);
  const firstEpoch = await scenePosts.settled(from);
  const first = await waitFor('the first preview', async () => {
    const p = await fetchPreview(page);
    return p.status === 200 && p.epoch >= firstEpoch ? p : null;
  }, { timeoutMs: TIMEOUT, intervalMs: 100 });
  process.stderr.write(`[bench] first preview at epoch ${first.epoch}\n`);
  // Start from rest: the first scene's light-field frame done, nothing in flight on the nodes.
  await waitFor('the first light-field frame', async () => {
    const o = (await stack.admin.call('GET', '/api/outputs')).json.outputs.find((x) => x.name === 'dvi-0-0');
    return o && o.epoch >= firstEpoch;
  }, { timeoutMs: TIMEOUT, intervalMs: 100 });
  await sleep(500);

  // The DVI output's epoch, sampled every 20 ms for the whole run: the first time each is seen.
  const dviSeen = [];
  sampling = true;
  const sampler = (async () => {
    let last = -1;
    while (sampling) {
      try {
        const r = await stack.admin.call('GET', '/api/outputs');
        const o = r.status === 200 && r.json.outputs.find((x) => x.name === 'dvi-0-0');
        if (o && o.epoch !== last) { dviSeen.push({ t: Date.now(), epoch: o.epoch }); last = o.epoch; }
      } catch (e) {
        if (sampling) process.stderr.write(`[bench] GET /api/outputs: ${e.message}\n`);
      }
      await sleep(20);
    }
  })();

  const presets = await page.$$eval('#preset-select option', (os) => os.map((o) => o.value));
  const cycle = ['ct-bone', 'ct-soft-tissue'].filter((p) => presets.includes(p));
  if (cycle.length < 2) throw new Error(`#preset-select lacks ct-bone/ct-soft-tissue (${presets.join(', ')})`);
  const box = await page.locator('#preview').boundingBox();
  const rows = [];
  for (let i = 0; i < N; i++) {
    const kind = i % 2 === 0 ? 'preset' : 'rotate';
    const inputsBefore = await page.evaluate(() => window.__lbBench.inputs.length);
    const postsBefore = posts.length;
    if (kind === 'preset') {
      const current = await page.inputValue('#preset-select');
      await page.selectOption('#preset-select', current === cycle[0] ? cycle[1] : cycle[0]);
    } else {
      // A 24 px drag: a few degrees of yaw, left and right in turn so the view stays put.
      const [x, y] = [box.x + box.width / 2, box.y + box.height / 2];
      const dx = (i % 4 === 1 ? 1 : -1) * 24;
      await page.mouse.move(x, y);
      await page.mouse.down();
      await page.mouse.move(x + dx, y, { steps: 4 });
      await page.mouse.up();
    }
    const inputs = await page.evaluate((k) => window.__lbBench.inputs.slice(k), inputsBefore);
    // The change is made by the last event that moved or set the control.
    const ev = inputs.filter((e) => (kind === 'preset' ? e.type === 'change' : e.type === 'pointermove')).pop();
    if (!ev) throw new Error(`change ${i}: the page saw no ${kind === 'preset' ? 'change' : 'pointermove'} event`);
    const t0 = ev.t;
    // The page coalesces drags into a POST every ~100 ms: the change is in the last one it makes.
    const E = await scenePosts.settled(postsBefore);
    const post = posts.filter((p) => p.epoch === E).pop();
    const resp = await waitFor(`change ${i}: a preview of epoch ${E}`,
                               () => previews.find((p) => p.status === 200 && p.epoch >= E && p.t >= t0),
                               { timeoutMs: TIMEOUT, intervalMs: 5 });
    const load = await waitFor(`change ${i}: #preview loads that frame`, async () => {
      const loads = await page.evaluate(() => window.__lbBench.loads);
      // The page shows blob: URLs of fetched JPEGs and notes their epoch in data-epoch.
      return loads.find((l) => l.t >= t0 && l.epoch >= E) ||
             loads.find((l) => l.src === resp.url && l.t >= resp.t - 5);
    }, { timeoutMs: 10000, intervalMs: 5 });
    const dvi = await waitFor(`change ${i}: dvi-0-0 at epoch ${E}`,
                              () => dviSeen.find((d) => d.epoch >= E && d.t >= t0), { timeoutMs: TIMEOUT, intervalMs: 5 });
    const tDvi = dvi.t;
    rows.push({ i, kind, epoch: E, post_ms: round1(post.t - t0), preview_ms: round1(load.t - t0),
                dvi_ms: round1(tDvi - t0) });
    process.stderr.write(`[bench] ${i} ${kind} epoch ${E}: preview ${round1(load.t - t0)} ms, dvi ${round1(tDvi - t0)} ms\n`);
    await sleep(300);
  }

  sampling = false;
  await sampler;
  const outputs = (await stack.admin.call('GET', '/api/outputs')).json.outputs;
  const viewer = outputs.find((o) => o.name === 'viewer') || {};
  const nodes = (await stack.admin.call('GET', '/api/nodes')).json.nodes;
  const result = {
    what: 'control change in the page -> first preview frame showing it (issue 5)',
    date: new Date().toISOString(),
    commit: gitAtStart,
    binaries_modified: binaryTimes,
    dataset,
    display: `holovizio-16 (every 6th projector of holovizio-96, ${stack.projectors} x 320x240, one DVI output)`,
    viewer_preview: `${viewer.width}x${viewer.height}`,
    nodes: nodes.map((n) => ({ name: n.name, gpu: n.gpu, projectors: n.projectors.length, tile_ms: n.tile_ms })),
    machine: { cpus: os.cpus().length, cpu: os.cpus()[0] && os.cpus()[0].model, chromium: browser.version(),
               load_average_1min: { start: round1(loadAtStart), end: round1(os.loadavg()[0]) } },
    changes: N,
    preview_ms: summary(rows.map((r) => r.preview_ms)),
    dvi_ms: summary(rows.map((r) => r.dvi_ms)),
    post_ms: summary(rows.map((r) => r.post_ms)),
    by_kind: Object.fromEntries(['preset', 'rotate'].map((k) => {
      const rs = rows.filter((r) => r.kind === k);
      return [k, { preview_ms: summary(rs.map((r) => r.preview_ms)), dvi_ms: summary(rs.map((r) => r.dvi_ms)) }];
    })),
  };
  fs.mkdirSync(outDir, { recursive: true });
  fs.writeFileSync(path.join(outDir, `${stem}.csv`),
                   ['change,kind,epoch,post_ms,preview_ms,dvi_ms',
                    ...rows.map((r) => [r.i, r.kind, r.epoch, r.post_ms, r.preview_ms, r.dvi_ms].join(','))].join('\n') + '\n');
  fs.writeFileSync(path.join(outDir, `${stem}.json`), JSON.stringify({ ...result, rows }, null, 2) + '\n');
  try {
    execFileSync('/usr/bin/python3', [path.join(here, 'plot_latency.py'), path.join(outDir, `${stem}.json`),
                                      path.join(outDir, `${stem}.png`)], { stdio: 'inherit' });
  } catch (e) { process.stderr.write(`[bench] plot failed: ${e.message}\n`); }
  console.log(JSON.stringify({ preview_ms: result.preview_ms, dvi_ms: result.dvi_ms, post_ms: result.post_ms }, null, 2));
} catch (e) {
  process.stderr.write(`${e.stack}\n${stack.tails()}\n`);
  process.exitCode = 1;
} finally {
  sampling = false;
  if (browser) await browser.close().catch(() => {});
  await stack.stop();
}
