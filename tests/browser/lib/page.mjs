// @brief Browser-side helpers: Debian's Chromium through playwright-core, log in through the
// form, decode preview JPEGs in the page and compare them pixel by pixel.
let chromium;
try {
  ({ chromium } = await import('playwright-core'));
} catch (e) {
  throw new Error(`playwright-core is not installed (${e.code || e.message}): run deploy/install-deps.sh ` +
                  '(it runs npm ci --prefix tests/browser)');
}

export const chromiumPath = process.env.LIGHTBOX_CHROMIUM || '/usr/bin/chromium';

export async function launchBrowser() {
  return chromium.launch({
    executablePath: chromiumPath,
    // Root in a container: no user namespaces for the sandbox. No GPU here either.
    args: ['--no-sandbox', '--disable-gpu', '--disable-dev-shm-usage'],
  });
}

/// A fresh context (own cookies). HTTPS errors are ignored because the dev CA is not in
/// Chromium's store; the harness has checked the server's chain against that CA itself.
export async function newContext(browser, baseURL) {
  return browser.newContext({ baseURL, ignoreHTTPSErrors: true, viewport: { width: 1280, height: 900 } });
}

export async function login(page, name, password) {
  await page.goto('/');
  await page.fill('#login-name', name);
  await page.fill('#login-password', password);
  await page.click('#login-submit');
}

/// The page's CSRF token, as the page itself gets it (GET /api/me with its cookie).
export async function csrfOf(page) {
  const r = await page.request.get('/api/me');
  if (r.status() !== 200) throw new Error(`GET /api/me: HTTP ${r.status()}`);
  return (await r.json()).csrf;
}

/// GET /api/preview/<output>.jpg with the page's cookie: {status, epoch, bytes}.
export async function fetchPreview(page, output = 'viewer') {
  const r = await page.request.get(`/api/preview/${output}.jpg`);
  const epoch = Number(r.headers()['x-lightbox-epoch']);
  return { status: r.status(), epoch, bytes: r.status() === 200 ? await r.body() : Buffer.alloc(0) };
}

/// Decodes JPEG bytes in the page (the browser's decoder): {width, height, grey: number[]}.
export async function decodeJpeg(page, bytes) {
  return page.evaluate(async (b64) => {
    const bin = atob(b64);
    const u8 = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; i++) u8[i] = bin.charCodeAt(i);
    const bmp = await createImageBitmap(new Blob([u8], { type: 'image/jpeg' }));
    const c = new OffscreenCanvas(bmp.width, bmp.height);
    const g = c.getContext('2d');
    g.drawImage(bmp, 0, 0);
    const d = g.getImageData(0, 0, bmp.width, bmp.height).data;
    const grey = new Array(bmp.width * bmp.height);
    for (let i = 0; i < grey.length; i++) grey[i] = Math.round((d[4 * i] + d[4 * i + 1] + d[4 * i + 2]) / 3);
    return { width: bmp.width, height: bmp.height, grey };
  }, Buffer.from(bytes).toString('base64'));
}

/// What the #preview <img> shows now, read back through a canvas (same origin, so allowed).
export async function previewShown(page, selector = '#preview') {
  return page.evaluate((sel) => {
    const img = document.querySelector(sel);
    if (!img || !img.complete || !img.naturalWidth) return null;
    const c = document.createElement('canvas');
    c.width = img.naturalWidth;
    c.height = img.naturalHeight;
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, c.width, c.height).data;
    const grey = new Array(c.width * c.height);
    for (let i = 0; i < grey.length; i++) grey[i] = Math.round((d[4 * i] + d[4 * i + 1] + d[4 * i + 2]) / 3);
    return { width: c.width, height: c.height, grey, src: img.currentSrc || img.src };
  }, selector);
}

/// Share of pixels whose grey levels differ by more than `levels` (JPEG noise stays below).
export function changedFraction(a, b, levels = 24) {
  if (!a || !b || a.width !== b.width || a.height !== b.height) return 1;
  let n = 0;
  for (let i = 0; i < a.grey.length; i++) if (Math.abs(a.grey[i] - b.grey[i]) > levels) n++;
  return n / a.grey.length;
}

/// Standard deviation of the grey levels: a blank or flat image is near 0.
export function greyStdDev(img) {
  const n = img.grey.length;
  let s = 0, s2 = 0;
  for (const v of img.grey) { s += v; s2 += v * v; }
  const m = s / n;
  return Math.sqrt(Math.max(0, s2 / n - m * m));
}

/// The number in #epoch (NaN while it is not a number).
export async function shownEpoch(page) {
  const t = (await page.textContent('#epoch')) || '';
  const m = t.match(/\d+/);
  return m ? Number(m[0]) : NaN;
}

/// Records the epoch of every POST /api/scene answer the page gets. `settled(from)` waits for a
/// first answer after index `from`, then until the page has posted nothing for quietMs (a drag
/// is sent as several coalesced POSTs), and returns the newest epoch: what the page submitted.
export function trackScenePosts(page) {
  const posts = [];
  page.on('response', async (r) => {
    if (r.request().method() !== 'POST' || new URL(r.url()).pathname !== '/api/scene') return;
    const entry = { t: Date.now(), status: r.status(), epoch: NaN };
    posts.push(entry);
    try { entry.epoch = (await r.json()).epoch; } catch { /* no JSON body */ }
  });
  return {
    posts,
    get count() { return posts.length; },
    async settled(from, { timeoutMs = 15000, quietMs = 400 } = {}) {
      const deadline = Date.now() + timeoutMs;
      while (posts.length <= from) {
        if (Date.now() > deadline) throw new Error(`no POST /api/scene within ${timeoutMs} ms`);
        await new Promise((r) => setTimeout(r, 10));
      }
      for (let n = -1; n !== posts.length;) {
        n = posts.length;
        await new Promise((r) => setTimeout(r, quietMs));
      }
      const mine = posts.slice(from);
      const bad = mine.find((p) => p.status !== 200 || !Number.isInteger(p.epoch));
      if (bad) throw new Error(`POST /api/scene answered HTTP ${bad.status}`);
      return Math.max(...mine.map((p) => p.epoch));
    },
  };
}
