// @brief The control page: log in, pick a study and preset, rotate by dragging, watch the
// preview; admins ingest folders, verify or delete datasets and drain or remove nodes.
'use strict';

const state = { csrf: '', role: '', dataset: '', info: null, yaw: 0, pitch: 0,
                pending: false, again: false };
const $ = (id) => document.getElementById(id);

async function api(method, path, body) {
  const opts = { method, headers: {}, credentials: 'same-origin' };
  if (method !== 'GET') opts.headers['X-CSRF-Token'] = state.csrf;
  if (body !== undefined) {
    opts.headers['Content-Type'] = 'application/json';
    opts.body = JSON.stringify(body);
  }
  const res = await fetch(path, opts);
  const data = await res.json().catch(() => ({}));
  if (res.status === 401 && path !== '/api/login') showLogin();
  if (!res.ok) throw new Error(data.error || ('HTTP ' + res.status));
  return data;
}

function showLogin() {
  $('login').hidden = false;
  $('app').hidden = true;
  $('logout').hidden = true;
  $('who').textContent = '';
}

async function enter(me) {
  state.csrf = me.csrf;
  state.role = me.role;
  $('who').textContent = me.name + ' (' + me.role + ')';
  $('login').hidden = true;
  $('app').hidden = false;
  $('logout').hidden = false;
  $('admin').hidden = me.role !== 'admin';
  await loadCatalog();
  if (me.role === 'admin') await loadAdmin();
}

async function loadCatalog() {
  const [{ datasets }, { presets }] = await Promise.all([api('GET', '/api/datasets'),
                                                         api('GET', '/api/presets')]);
  fillSelect($('dataset'), datasets.map((d) => d.id), state.dataset);
  fillSelect($('preset'), presets.map((p) => p.name), $('preset').value || 'ct-soft-tissue');
  if (datasets.length) await pickDataset($('dataset').value);
}

function fillSelect(select, values, keep) {
  select.replaceChildren(...values.map((v) => new Option(v, v)));
  if (values.includes(keep)) select.value = keep;
}

async function pickDataset(id) {
  state.dataset = id;
  state.info = await api('GET', '/api/datasets/' + encodeURIComponent(id));
  const dl = $('dataset-info');
  dl.replaceChildren();
  const patient = state.info.patient || {};
  for (const [k, v] of Object.entries(patient)) {
    dl.append(Object.assign(document.createElement('dt'), { textContent: k }),
              Object.assign(document.createElement('dd'), { textContent: String(v) }));
  }
  state.yaw = 0;
  state.pitch = 0;
  submitScene();
}

// Row-major 4x4: rotate about the volume centre (datasetInfo "center", LPS mm) placed at the
// world origin; yaw about world y, pitch about world x.
function modelMatrix() {
  const c = (state.info && state.info.center) || [0, 0, 0];
  const cy = Math.cos(state.yaw), sy = Math.sin(state.yaw);
  const cp = Math.cos(state.pitch), sp = Math.sin(state.pitch);
  const r = [[cy, sy * sp, sy * cp], [0, cp, -sp], [-sy, cy * sp, cy * cp]];
  const m = [];
  for (let i = 0; i < 3; i++) {
    const t = -(r[i][0] * c[0] + r[i][1] * c[1] + r[i][2] * c[2]);
    m.push(r[i][0], r[i][1], r[i][2], t);
  }
  return m.concat([0, 0, 0, 1]);
}

// One submission in flight at a time; changes made meanwhile are merged into the next.
async function submitScene() {
  if (!state.dataset) return;
  if (state.pending) { state.again = true; return; }
  state.pending = true;
  const scene = { mode: $('mode').value, transfer_function: { preset: $('preset').value },
                  model: { matrix: modelMatrix() } };
  try {
    const { epoch } = await api('POST', '/api/scene', { dataset: state.dataset, scene });
    $('epoch').textContent = epoch;
    $('status').textContent = '';
  } catch (e) {
    $('status').textContent = e.message;
  }
  state.pending = false;
  if (state.again) { state.again = false; submitScene(); }
}

const views = { ap: [0, 0], lateral: [Math.PI / 2, 0], axial: [0, Math.PI / 2],
                lpo: [-Math.PI / 4, 0], reset: [0, 0] };

function refreshPreview() {
  if ($('app').hidden) return;
  const img = new Image();
  img.onload = () => { $('preview').src = img.src; };
  img.src = '/api/preview/viewer.jpg?t=' + Date.now();
}

async function loadAdmin() {
  const { datasets } = await api('GET', '/api/datasets');
  const body = $('datasets').tBodies[0];
  body.replaceChildren(...datasets.map((d) => row([d.id, d.modality || ''], [
    ['Verify', async () => {
      const r = await api('POST', '/api/datasets/' + encodeURIComponent(d.id) + '/verify');
      $('admin-error').textContent = d.id + ': ' + (r.ok ? 'verified' : 'FAILED verification');
    }],
    ['Delete', async () => {
      if (!confirm('Delete dataset ' + d.id + '?')) return;
      await api('DELETE', '/api/datasets/' + encodeURIComponent(d.id));
      await loadCatalog();
      await loadAdmin();
    }]])));
  const { nodes } = await api('GET', '/api/nodes');
  $('nodes').tBodies[0].replaceChildren(...nodes.map((n) => {
    const { id, state: s, ...rest } = n;
    return row([id, s, JSON.stringify(rest)], [
      ['Drain', () => api('POST', '/api/nodes/' + encodeURIComponent(id) + '/drain')],
      ['Remove', () => api('DELETE', '/api/nodes/' + encodeURIComponent(id))]]);
  }));
}

function row(cells, buttons) {
  const tr = document.createElement('tr');
  for (const c of cells) tr.append(Object.assign(document.createElement('td'), { textContent: c }));
  const td = document.createElement('td');
  for (const [label, fn] of buttons) {
    const b = Object.assign(document.createElement('button'), { textContent: label });
    b.addEventListener('click', () => fn().then(loadAdmin).catch((e) => {
      $('admin-error').textContent = e.message;
    }));
    td.append(b);
  }
  tr.append(td);
  return tr;
}

async function pollIngest(job) {
  try {
    const p = await api('GET', '/api/ingest/' + encodeURIComponent(job));
    $('ingest-status').textContent = job + ': ' + (p.error ? 'failed: ' + p.error
      : p.done ? 'done' + (p.dataset ? ' (' + p.dataset + ')' : '') : JSON.stringify(p));
    if (p.done || p.error) { await loadCatalog(); await loadAdmin(); return; }
  } catch (e) {
    $('ingest-status').textContent = e.message;
    return;
  }
  setTimeout(() => pollIngest(job), 1000);
}

window.addEventListener('DOMContentLoaded', () => {
  $('login').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    try {
      const me = await api('POST', '/api/login', { name: $('login-name').value,
                                                   password: $('login-password').value });
      $('login-password').value = '';
      $('login-error').textContent = '';
      await enter(me);
    } catch (e) {
      $('login-error').textContent = e.message;
    }
  });
  $('logout').addEventListener('click', async () => {
    await api('POST', '/api/logout').catch(() => {});
    showLogin();
  });
  $('dataset').addEventListener('change', () => pickDataset($('dataset').value));
  $('preset').addEventListener('change', submitScene);
  $('mode').addEventListener('change', submitScene);
  for (const b of document.querySelectorAll('[data-view]')) {
    b.addEventListener('click', () => {
      [state.yaw, state.pitch] = views[b.dataset.view];
      submitScene();
    });
  }
  const img = $('preview');
  let drag = null;
  img.addEventListener('pointerdown', (e) => {
    drag = { x: e.clientX, y: e.clientY };
    img.setPointerCapture(e.pointerId);
  });
  img.addEventListener('pointermove', (e) => {
    if (!drag) return;
    state.yaw += (e.clientX - drag.x) * 0.01;
    state.pitch += (e.clientY - drag.y) * 0.01;
    drag = { x: e.clientX, y: e.clientY };
    submitScene();
  });
  img.addEventListener('pointerup', () => { drag = null; });
  $('ingest-folder').addEventListener('submit', async (ev) => {
    ev.preventDefault();
    try {
      const { job } = await api('POST', '/api/ingest/folder', { path: $('folder').value });
      pollIngest(job);
    } catch (e) {
      $('ingest-status').textContent = e.message;
    }
  });
  setInterval(refreshPreview, 200);
  setInterval(async () => {
    if ($('app').hidden) return;
    try { $('epoch').textContent = (await api('GET', '/api/epoch')).epoch; } catch (e) { /* */ }
  }, 2000);
  api('GET', '/api/me').then(enter).catch(showLogin);
});
