// @brief The control page: log in, pick a study, shape the rendering (preset, transfer function,
// window, mode, iso value, labels, clip planes), move / rotate / scale the volume, and watch the
// central viewer's image and the display outputs. Admins also ingest (folder or PACS), verify
// and delete datasets and drain or remove render nodes. No build step, no external code.
import { api, ApiError, onLoggedOut, previewImage, setCsrf } from './api.js';
import { CLIP_AXES, VIEWS, clipHalfRange, clipPlaneJson, defaultPose, modelMatrix, moveByDrag,
         poseFromMatrix, rotateByDrag } from './pose.js';
import { TfEditor, clamp, hexOf, percentileRange, rescaler, rgbOfHex } from './tf-editor.js';

const $ = (id) => document.getElementById(id);
const el = (tag, props = {}, ...children) => {
  const e = Object.assign(document.createElement(tag), props);
  e.append(...children);
  return e;
};

const SEND_EVERY_MS = 100;     // at most one scene POST per 100 ms while dragging
const PREVIEW_EVERY_MS = 125;  // 8 Hz check of the outputs' epochs
const STRIP_EVERY_MS = 1000;   // display-output thumbnails
const MAX_CLIP_PLANES = 3;
const WINDOW_MODES = new Set(['mip', 'xray']);

const state = {
  me: null,
  datasets: [],
  presets: [],
  dataset: '',
  info: null,
  hist: null,
  preset: '',
  points: [],           // the transfer function being edited
  mode: 'dvr',
  window: { center: 40, width: 400 },
  iso: { value: 300, color: [0.9, 0.85, 0.78] },
  labels: [],           // [{id, name, rgba, visible}]
  clips: [],            // [{axis, position, flip}]
  foreignClips: null,   // clip planes of a scene another page sent, kept until edited
  pose: defaultPose(),
  epoch: null,          // the newest epoch the page has heard of
  sceneEpoch: null,     // the newest epoch whose scene the controls show (sent or adopted)
  gesture: () => false, // a drag or pinch in progress
};

// ---------------------------------------------------------------------------------------------
// Errors: one line, visible until dismissed or replaced.

function showError(e) {
  const msg = e instanceof Error ? e.message : String(e);
  $('error').textContent = msg;
  $('error').hidden = false;
}
function clearError() {
  $('error').hidden = true;
  $('error').textContent = '';
}
/// Runs an async action from a control; its error goes to #error. fn starts synchronously, so
/// that its ev.preventDefault() still counts.
const guarded = (fn) => (...args) => {
  try {
    return Promise.resolve(fn(...args)).catch(showError);
  } catch (e) {
    showError(e);
    return Promise.resolve();
  }
};

// ---------------------------------------------------------------------------------------------
// Scene: built from the controls, sent coalesced.

function buildScene() {
  const scene = { mode: state.mode };
  // Inline points win over the preset (SCENE.md); the name says what they started from.
  const preset = presetByName(state.preset) ? { preset: state.preset } : {};
  scene.transfer_function = state.points.length >= 1
    ? { ...preset, points: state.points.map((p) => ({ value: p.value, rgba: p.rgba.map((c) => +c.toFixed(4)) })) }
    : { preset: state.preset || 'ct-soft-tissue' };
  scene.model = { matrix: modelMatrix(state.pose, state.info && state.info.center) };
  if (WINDOW_MODES.has(state.mode)) scene.window = { ...state.window };
  if (state.mode === 'iso') scene.iso = { value: state.iso.value, color: state.iso.color.slice() };
  if (state.mode === 'labels' && state.labels.length)
    scene.labels = state.labels.map((l) => ({ id: l.id, rgba: l.rgba.slice(), visible: l.visible }));
  const clips = state.foreignClips || state.clips.map((c) => clipPlaneJson(c, state.pose));
  if (clips.length) scene.clip_planes = clips;
  return scene;
}

const sender = { dirty: false, inFlight: false, timer: null, last: 0 };

function sceneChanged() {
  sender.dirty = true;
  pump();
}

function pump() {
  if (!state.dataset || sender.inFlight || sender.timer || !sender.dirty) return;
  const wait = sender.last + SEND_EVERY_MS - performance.now();
  if (wait > 0) {
    sender.timer = setTimeout(() => { sender.timer = null; pump(); }, wait);
    return;
  }
  sender.dirty = false;
  sender.inFlight = true;
  sender.last = performance.now();
  api('POST', '/api/scene', { dataset: state.dataset, scene: buildScene() })
    .then(({ epoch }) => {
      setEpoch(epoch);
      if (typeof epoch === 'number' && !(state.sceneEpoch >= epoch)) state.sceneEpoch = epoch;
    })
    .catch(showError)
    .finally(() => { sender.inFlight = false; pump(); });
}

function setEpoch(epoch) {
  if (typeof epoch !== 'number') return;
  if (state.epoch === null || epoch > state.epoch) state.epoch = epoch;
  $('epoch').textContent = String(state.epoch);
  showPreviewEpoch();
}

// Says whether the image is behind the scene (the cluster is still rendering the change).
function showPreviewEpoch() {
  const shown = preview.shown;
  if (shown === null || shown === undefined) { $('preview-epoch').textContent = ''; return; }
  $('preview-epoch').textContent = state.epoch !== null && shown < state.epoch
    ? '(rendering; the image shows epoch ' + shown + ')' : '(image up to date)';
}

// ---------------------------------------------------------------------------------------------
// Login and the catalog.

async function enter(me) {
  state.me = me;
  setCsrf(me.csrf);
  clearError();
  $('who').textContent = me.name + ' (' + (me.role === 'admin' ? 'administrator' : 'viewer') + ')';
  $('login').hidden = true;
  $('app').hidden = false;
  $('logout').hidden = false;
  $('admin-section').hidden = me.role !== 'admin';
  const [{ datasets }, { presets }, current] = await Promise.all([
    api('GET', '/api/datasets'), api('GET', '/api/presets'),
    api('GET', '/api/scene').catch(() => null)]);
  state.presets = presets || [];
  $('preset-select').replaceChildren(...state.presets.map((p) => new Option(presetLabel(p), p.name)));
  showDatasets(datasets);
  if (current && typeof current.epoch === 'number') {
    setEpoch(current.epoch);
    state.sceneEpoch = current.epoch;
  }
  if (current && current.dataset && state.datasets.some((d) => d.id === current.dataset)) {
    await openDataset(current.dataset, current.scene);
  } else if (state.datasets.length === 1) {
    await openDataset(state.datasets[0].id);
  }
  if (me.role === 'admin') await refreshAdmin();
}

function presetLabel(p) {
  return p.name.replace(/^ct-/, 'CT ').replace(/^cta-/, 'CTA ').replace(/^mr$/, 'MR').replace(/-/g, ' ');
}

function showLogin() {
  state.me = null;
  setCsrf('');
  $('login').hidden = false;
  $('app').hidden = true;
  $('logout').hidden = true;
  $('admin-section').hidden = true;
  $('who').textContent = '';
}

function showDatasets(datasets) {
  state.datasets = datasets || [];
  const list = $('dataset-list');
  list.replaceChildren(...state.datasets.map((d) => {
    const b = el('button', { type: 'button', className: 'dataset' },
      el('strong', { textContent: d.description || d.id }),
      el('span', { textContent: [d.modality, d.dims && d.dims.join(' x '), d.status === 'error' ? 'damaged' : '']
        .filter(Boolean).join(' | ') }));
    b.dataset.id = d.id;
    b.setAttribute('aria-pressed', String(d.id === state.dataset));
    b.disabled = d.status === 'error';
    b.addEventListener('click', guarded(() => openDataset(d.id)));
    return b;
  }));
  if (!state.datasets.length) list.append(el('p', { textContent: 'No datasets yet.' }));
}

/// Opens a dataset: its info and histogram, then either the scene another page left
/// (`scene`) or the defaults for its modality; sends the scene unless it came from the server.
async function openDataset(id, scene) {
  const [info, hist] = await Promise.all([
    api('GET', '/api/datasets/' + encodeURIComponent(id)),
    api('GET', '/api/datasets/' + encodeURIComponent(id) + '/histogram').catch(() => null)]);
  state.dataset = id;
  state.info = info;
  state.hist = hist;
  for (const b of $('dataset-list').querySelectorAll('button.dataset'))
    b.setAttribute('aria-pressed', String(b.dataset.id === id));
  showInfo(info);
  tf.setHistogram(hist || (info.value_range ? { min: info.value_range[0], max: info.value_range[1], bins: [] } : null));
  setRanges(info, hist);
  state.labels = (info.labels || []).map((l) => ({
    id: l.value, name: l.name || ('label ' + l.value), rgba: [...rgb01(l.color), 1], visible: true }));
  $('mode-select').querySelector('option[value=labels]').hidden = !info.has_labels;
  $('mode-select').querySelector('option[value=labels]').disabled = !info.has_labels;
  $('window-panel').querySelector('.presets').hidden = (info.modality || '').toUpperCase() !== 'CT';
  state.clips = [];
  state.foreignClips = null;
  if (scene && typeof scene === 'object') {
    adoptScene(scene);
  } else {
    state.pose = defaultPose();
    state.mode = 'dvr';
    const modality = (info.modality || '').toUpperCase();
    const preferred = modality === 'MR' ? 'mr' : 'ct-soft-tissue';
    const p = state.presets.find((x) => x.name === preferred) ||
              state.presets.find((x) => (x.modality || '').toUpperCase() === modality) || state.presets[0];
    applyPreset(p ? p.name : '');
  }
  if (state.mode === 'labels' && !info.has_labels) state.mode = 'dvr';
  showControls();
  if (!scene) sceneChanged();
}

/// A scene from GET /api/scene: the controls take its values (nothing is sent).
function adoptScene(scene) {
  state.mode = scene.mode || 'dvr';
  const tfj = scene.transfer_function || {};
  state.preset = tfj.preset || '';
  if (Array.isArray(tfj.points) && tfj.points.length) {
    tf.setPoints(tfj.points);
    state.points = tf.points;
  } else {
    applyPreset(state.preset || 'ct-soft-tissue');
  }
  if (scene.window) state.window = { center: scene.window.center, width: scene.window.width };
  if (scene.iso) {
    if (typeof scene.iso.value === 'number') state.iso.value = scene.iso.value;
    if (Array.isArray(scene.iso.color)) state.iso.color = scene.iso.color.slice(0, 3);
  }
  for (const l of scene.labels || []) {
    const mine = state.labels.find((x) => x.id === l.id);
    if (mine) { if (l.rgba) mine.rgba = l.rgba.slice(); mine.visible = l.visible !== false; }
  }
  const pose = scene.model && poseFromMatrix(scene.model.matrix, state.info.center);
  state.pose = pose || defaultPose();
  state.clips = [];
  state.foreignClips = Array.isArray(scene.clip_planes) && scene.clip_planes.length ? scene.clip_planes : null;
}

function rgb01(c) {
  if (!Array.isArray(c) || c.length < 3) return [1, 1, 1];
  const big = c.some((x) => x > 1);  // 0-255 tables
  return c.slice(0, 3).map((x) => clamp(big ? x / 255 : x, 0, 1));
}

function showInfo(info) {
  const rows = [];
  const p = info.patient || {};
  const add = (k, v) => { if (v !== undefined && v !== null && v !== '') rows.push([k, v]); };
  // DICOM dates (YYYYMMDD) and person names (FAMILY^GIVEN) in a readable form.
  const date = (d) => (/^\d{8}$/.test(d || '') ? `${d.slice(0, 4)}-${d.slice(4, 6)}-${d.slice(6)}` : d);
  const name = (n) => (typeof n === 'string' ? n.split('^').filter(Boolean).join(', ') : n);
  add('Patient', name(p.name));
  add('Patient id', p.id);
  add('Born', date(p.birth_date));
  add('Sex', p.sex);
  add('Study date', date(p.study_date));
  add('Study', p.study_description);
  add('Accession', p.accession);
  add('Series', p.series_description || info.description);
  add('Modality', info.modality);
  if (info.dims) add('Voxels', info.dims.join(' x '));
  if (info.extent_mm) add('Size (mm)', info.extent_mm.map((x) => Math.round(x)).join(' x '));
  $('dataset-info').replaceChildren(...rows.flatMap(([k, v]) =>
    [el('dt', { textContent: k }), el('dd', { textContent: String(v) })]));
}

function setRanges(info, hist) {
  const vr = info.value_range || (hist ? [hist.min, hist.max] : [-1024, 3071]);
  const [lo, hi] = [Math.floor(vr[0]), Math.ceil(vr[1])];
  for (const id of ['window-level', 'iso-value']) { $(id).min = lo; $(id).max = hi; }
  $('window-width').min = 1;
  $('window-width').max = Math.max(2, hi - lo);
}

// ---------------------------------------------------------------------------------------------
// Presets, transfer function, window, iso, labels.

function presetByName(name) {
  return state.presets.find((p) => p.name === name);
}

/// A preset's transfer function (and its window and mode, where it has them) replace the
/// edited ones. Presets are the files of config/presets (points at the top level) or carry
/// a SCENE.md "transfer_function" object: both are read.
function applyPreset(name) {
  state.preset = name;
  const p = presetByName(name) || {};
  let points = (p.transfer_function && p.transfer_function.points) || p.points || [];
  let window = p.window && typeof p.window.center === 'number' && p.window.width > 0 ? { ...p.window } : null;
  // MR intensities have no unit: the MR preset's 0-1000 scale goes onto this series' 0.5 to
  // 99.5 percentiles (its description asks for that), its window with it.
  const range = state.info && (p.modality || '').toUpperCase() === 'MR' &&
                (state.info.modality || '').toUpperCase() === 'MR' && percentileRange(state.hist);
  if (range && points.length >= 2 && range[1] > range[0]) {
    const r = rescaler([points[0].value, points[points.length - 1].value], range);
    points = points.map((x) => ({ value: r.value(x.value), rgba: x.rgba }));
    if (window) window = { center: r.value(window.center), width: r.width(window.width) };
  }
  tf.setPoints(points);
  state.points = tf.points;
  if (window) state.window = { center: window.center, width: window.width };
  if (p.mode) state.mode = p.mode;
}

function showControls() {
  const select = $('preset-select');
  let custom = select.querySelector('option[value=""]');
  if (!presetByName(state.preset)) {
    if (!custom) select.prepend(custom = new Option('Custom', ''));
    select.value = '';
  } else {
    if (custom) custom.remove();
    select.value = state.preset;
  }
  $('mode-select').value = state.mode;
  $('tf-panel').hidden = state.mode !== 'dvr';
  $('window-panel').hidden = !WINDOW_MODES.has(state.mode);
  $('iso-panel').hidden = state.mode !== 'iso';
  $('labels-panel').hidden = state.mode !== 'labels';
  setPair('window-width', state.window.width);
  setPair('window-level', state.window.center);
  setPair('iso-value', state.iso.value);
  $('iso-color').value = hexOf(state.iso.color);
  $('scale').value = String(state.pose.scale);
  $('scale-value').textContent = state.pose.scale.toFixed(2) + 'x';
  showLabels();
  showClips();
  tf.draw();
}

function setPair(id, v) {
  $(id).value = String(Math.round(v));
  $(id + '-num').value = String(Math.round(v));
}

const tf = new TfEditor($('tf-canvas'), {
  onChange: (points) => { state.points = points; sceneChanged(); },
  onSelect: (i) => {
    const p = tf.points[i];
    $('tf-point').hidden = !p;
    if (!p) return;
    $('tf-value').value = String(Math.round(p.value * 10) / 10);
    $('tf-opacity').value = String(Math.round(p.rgba[3] * 1000) / 1000);
    $('tf-color').value = hexOf(p.rgba);
  },
});

function setWindow(width, center) {
  state.window = { width: Math.max(1, width), center };
  setPair('window-width', state.window.width);
  setPair('window-level', state.window.center);
  sceneChanged();
}

function showLabels() {
  $('label-table').tBodies[0].replaceChildren(...state.labels.map((l) => {
    const show = el('input', { type: 'checkbox', checked: l.visible });
    show.setAttribute('aria-label', 'show ' + l.name);
    show.addEventListener('change', () => { l.visible = show.checked; sceneChanged(); });
    const colour = el('input', { type: 'color', value: hexOf(l.rgba) });
    colour.setAttribute('aria-label', 'colour of ' + l.name);
    colour.addEventListener('input', () => { l.rgba = [...rgbOfHex(colour.value), l.rgba[3]]; sceneChanged(); });
    const opacity = el('input', { type: 'range', min: '0', max: '1', step: '0.05', value: String(l.rgba[3]) });
    opacity.setAttribute('aria-label', 'opacity of ' + l.name);
    opacity.addEventListener('input', () => { l.rgba = [...l.rgba.slice(0, 3), Number(opacity.value)]; sceneChanged(); });
    const tr = el('tr', {}, el('td', {}, show), el('td', { textContent: l.name }), el('td', {}, colour),
                  el('td', {}, opacity));
    tr.dataset.label = String(l.id);
    return tr;
  }));
}

// ---------------------------------------------------------------------------------------------
// Clip planes.

function showClips() {
  const list = $('clip-list');
  list.replaceChildren();
  if (state.foreignClips) {
    const clear = el('button', { type: 'button', textContent: 'Remove them' });
    clear.addEventListener('click', () => { state.foreignClips = null; showClips(); sceneChanged(); });
    list.append(el('p', { className: 'hint',
      textContent: state.foreignClips.length + ' clip plane(s) set on another screen. ' }, clear));
  }
  state.clips.forEach((c, i) => {
    const half = clipHalfRange(c.axis, state.info && state.info.extent_mm);
    const axis = el('select', {}, ...Object.entries(CLIP_AXES).map(([k, a]) => new Option(a.label, k)));
    axis.value = c.axis;
    const pos = el('input', { type: 'range', min: String(-Math.ceil(half)), max: String(Math.ceil(half)),
                              step: '1', value: String(c.position) });
    pos.setAttribute('aria-label', 'clip plane ' + (i + 1) + ' position');
    const mm = el('output', { textContent: Math.round(c.position) + ' mm' });
    const keeps = () => 'Keeps the ' + (c.flip ? CLIP_AXES[c.axis].minus : CLIP_AXES[c.axis].plus);
    const flip = el('button', { type: 'button', textContent: keeps(), className: 'flip' });
    const remove = el('button', { type: 'button', textContent: 'Remove' });
    axis.addEventListener('change', () => { c.axis = axis.value; c.position = 0; showClips(); sceneChanged(); });
    pos.addEventListener('input', () => { c.position = Number(pos.value); mm.textContent = pos.value + ' mm'; sceneChanged(); });
    flip.addEventListener('click', () => { c.flip = !c.flip; flip.textContent = keeps(); sceneChanged(); });
    remove.addEventListener('click', () => { state.clips.splice(i, 1); showClips(); sceneChanged(); });
    const row = el('div', { className: 'clip' }, el('label', {}, 'Plane ' + (i + 1) + ' ', axis),
                   el('label', {}, 'Position ', pos, mm), flip, remove);
    row.dataset.index = String(i);
    list.append(row);
  });
  $('clip-add').disabled = state.clips.length >= MAX_CLIP_PLANES;
}

// ---------------------------------------------------------------------------------------------
// Pose: views, drag, wheel, pinch, scale slider.

function setView(name) {
  if (name === 'reset') state.pose = defaultPose();
  else state.pose = { ...state.pose, rotation: VIEWS[name].map((r) => r.slice()) };
  showControls();
  sceneChanged();
}

function setScale(s) {
  state.pose = { ...state.pose, scale: clamp(s, 0.25, 4) };
  $('scale').value = String(state.pose.scale);
  $('scale-value').textContent = state.pose.scale.toFixed(2) + 'x';
  sceneChanged();
}

// Millimetres per preview pixel for moving: the preview shows about 1.4 volume sizes.
function mmPerPx() {
  const e = (state.info && state.info.extent_mm) || [300, 300, 300];
  return 1.4 * Math.max(...e) * state.pose.scale / Math.max(100, $('preview').clientHeight);
}

function dragTool(e) {
  if (e.button === 2 || (e.buttons & 2)) return 'window';
  if (e.shiftKey) return 'move';
  return document.querySelector('input[name=tool]:checked').value;
}

function setupPreviewGestures() {
  const img = $('preview');
  const pointers = new Map();
  let drag = null;
  let pinch = null;
  state.gesture = () => pointers.size > 0 || !!tf.drag;
  img.addEventListener('contextmenu', (e) => e.preventDefault());
  img.addEventListener('pointerdown', (e) => {
    e.preventDefault();
    img.setPointerCapture(e.pointerId);
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    if (pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      pinch = { d: Math.hypot(a.x - b.x, a.y - b.y), mx: (a.x + b.x) / 2, my: (a.y + b.y) / 2, scale: state.pose.scale };
      drag = null;
    } else if (pointers.size === 1) {
      drag = { x: e.clientX, y: e.clientY, tool: dragTool(e) };
    }
  });
  img.addEventListener('pointermove', (e) => {
    if (!pointers.has(e.pointerId)) return;
    pointers.set(e.pointerId, { x: e.clientX, y: e.clientY });
    if (pinch && pointers.size === 2) {
      const [a, b] = [...pointers.values()];
      const d = Math.hypot(a.x - b.x, a.y - b.y);
      const mx = (a.x + b.x) / 2, my = (a.y + b.y) / 2;
      state.pose = moveByDrag(state.pose, mx - pinch.mx, my - pinch.my, mmPerPx());
      pinch.mx = mx;
      pinch.my = my;
      if (pinch.d > 10) setScale(pinch.scale * d / pinch.d);
      else sceneChanged();
      return;
    }
    if (!drag || !state.dataset) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.tool === 'rotate') state.pose = rotateByDrag(state.pose, dx, dy);
    else if (drag.tool === 'move') state.pose = moveByDrag(state.pose, dx, dy, mmPerPx());
    else {
      // Right to widen, down to raise the level (as on reading workstations).
      const span = Number($('window-width').max) || 4000;
      setWindow(state.window.width + dx * span / 500, state.window.center + dy * span / 1000);
      return;
    }
    sceneChanged();
  });
  const up = (e) => {
    pointers.delete(e.pointerId);
    if (pointers.size < 2) pinch = null;
    if (!pointers.size) drag = null;
  };
  img.addEventListener('pointerup', up);
  img.addEventListener('pointercancel', up);
  img.addEventListener('keydown', (e) => {
    if (!state.dataset) return;
    const step = 5 / 0.01 * Math.PI / 180;  // 5 degrees in drag pixels
    const turn = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] }[e.key];
    if (turn) {
      e.preventDefault();
      state.pose = rotateByDrag(state.pose, turn[0], turn[1]);
      sceneChanged();
    } else if (e.key === '+' || e.key === '=' || e.key === '-') {
      e.preventDefault();
      setScale(state.pose.scale * (e.key === '-' ? 1 / 1.1 : 1.1));
    }
  });
  img.addEventListener('wheel', (e) => {
    e.preventDefault();
    if (state.dataset) setScale(state.pose.scale * Math.exp(-e.deltaY * 0.0015));
  }, { passive: false });
}

// ---------------------------------------------------------------------------------------------
// Previews: the viewer's image when its epoch changed, display outputs as thumbnails.

const preview = { busy: false, shown: null, outputs: [], stripShown: new Map(), stripAt: 0, large: '' };

function visible() {
  return !document.hidden && !$('app').hidden;
}

async function previewTick() {
  if (!visible() || preview.busy) return;
  preview.busy = true;
  try {
    let viewerEpoch;
    try {
      const { outputs } = await api('GET', '/api/outputs');
      preview.outputs = outputs || [];
      const v = preview.outputs.find((o) => o.name === 'viewer');
      viewerEpoch = v ? v.epoch : undefined;
      if (v === undefined) return;
    } catch (e) {
      if (e instanceof ApiError && e.status === 401) return;
      preview.outputs = [];  // an older server: fetch the viewer image every time
    }
    await followOthers(Math.max(-1, ...preview.outputs.map((o) => (typeof o.epoch === 'number' ? o.epoch : -1))));
    if (viewerEpoch === undefined || viewerEpoch !== preview.shown) await showImage('viewer', $('preview'));
    if (performance.now() - preview.stripAt > STRIP_EVERY_MS) {
      preview.stripAt = performance.now();
      await refreshStrip();
    }
  } catch (e) {
    showError(e);
  } finally {
    preview.busy = false;
  }
}

/// Another page (a second tablet) changed the scene: while this one is idle, its controls take
/// that scene, so that its next change does not undo the other's.
async function followOthers(seen) {
  const idle = () => !sender.dirty && !sender.inFlight && !sender.timer && !state.gesture() &&
                     performance.now() - sender.last > 1000;
  if (state.sceneEpoch === null || !(seen > state.sceneEpoch) || !idle()) return;
  const cur = await api('GET', '/api/scene');
  if (!cur || !(cur.epoch > state.sceneEpoch) || !idle()) return;
  state.sceneEpoch = cur.epoch;
  setEpoch(cur.epoch);
  if (!cur.dataset || !cur.scene || !state.datasets.some((d) => d.id === cur.dataset)) return;
  if (cur.dataset !== state.dataset) {
    await openDataset(cur.dataset, cur.scene);
  } else {
    adoptScene(cur.scene);
    showControls();
  }
}

async function showImage(output, img) {
  const r = await previewImage(output);
  if (output === 'viewer') $('preview-empty').hidden = !!r || !!img.src;
  if (!r) return null;
  const old = img.src;
  img.src = URL.createObjectURL(r.blob);
  if (old && old.startsWith('blob:')) URL.revokeObjectURL(old);
  if (output === 'viewer') {
    preview.shown = r.epoch;
    img.dataset.epoch = r.epoch === null ? '' : String(r.epoch);
    showPreviewEpoch();
    if (r.epoch !== null) setEpoch(r.epoch);
  }
  return r.epoch;
}

async function refreshStrip() {
  const outs = preview.outputs.filter((o) => o.name !== 'viewer');
  const strip = $('dvi-strip');
  const names = outs.map((o) => o.name).join(',');
  if (strip.dataset.names !== names) {
    strip.dataset.names = names;
    preview.stripShown.clear();
    strip.replaceChildren(...outs.map((o) => {
      const img = el('img', { alt: o.name, title: o.name + ' (' + o.width + ' x ' + o.height + ')' });
      const b = el('button', { type: 'button', className: 'thumb' }, img, el('span', { textContent: o.name }));
      b.dataset.output = o.name;
      b.addEventListener('click', guarded(() => openLarge(o.name)));
      return b;
    }));
    if (!outs.length) strip.append(el('p', { className: 'hint', textContent: 'No display outputs.' }));
  }
  for (const o of outs) {
    if (o.epoch !== undefined && preview.stripShown.get(o.name) === o.epoch) continue;
    const img = strip.querySelector(`button[data-output="${CSS.escape(o.name)}"] img`);
    const epoch = await showImage(o.name, img);
    if (epoch !== null) preview.stripShown.set(o.name, o.epoch);
  }
  if (preview.large) await showImage(preview.large, $('output-large-img'));
}

async function openLarge(name) {
  preview.large = name;
  $('output-large-name').textContent = name;
  $('output-large').hidden = false;
  await showImage(name, $('output-large-img'));
}

// ---------------------------------------------------------------------------------------------
// Administration.

async function refreshAdmin() {
  if (!state.me || state.me.role !== 'admin') return;
  const [{ datasets }, { nodes }] = await Promise.all([api('GET', '/api/datasets'), api('GET', '/api/nodes')]);
  $('admin-datasets').tBodies[0].replaceChildren(...datasets.map((d) => {
    const verify = button('Verify', async () => {
      const r = await api('POST', '/api/datasets/' + encodeURIComponent(d.id) + '/verify');
      status.textContent = r.ok ? 'verified' : 'FAILED: ' + (r.error || 'damaged');
    });
    const del = button('Delete', async () => {
      if (!confirm('Delete dataset ' + d.id + ' from the library? This cannot be undone.')) return;
      await api('DELETE', '/api/datasets/' + encodeURIComponent(d.id));
      if (state.dataset === d.id) state.dataset = '';
      await refreshCatalog();
    }, 'danger');
    const status = el('td', { textContent: d.status || '' });
    const tr = el('tr', {}, el('td', { textContent: d.id }), el('td', { textContent: d.modality || '' }),
                  el('td', { textContent: d.description || '' }), status, el('td', {}, verify, del));
    tr.dataset.id = d.id;
    return tr;
  }));
  showNodes(nodes);
  const { accounts } = await api('GET', '/api/accounts');
  $('account-table').tBodies[0].replaceChildren(...accounts.map((a) => {
    const remove = button('Remove', async () => {
      if (!confirm('Remove the account ' + a.name + '? Its sessions end now.')) return;
      await api('DELETE', '/api/accounts/' + encodeURIComponent(a.name));
      await refreshAdmin();
    }, 'danger');
    remove.disabled = a.name === state.me.name;  // not the account in use
    const tr = el('tr', {}, el('td', { textContent: a.name }),
                  el('td', { textContent: a.role === 'admin' ? 'administrator' : 'viewer' }), el('td', {}, remove));
    tr.dataset.name = a.name;
    return tr;
  }));
}

function showNodes(nodes) {
  const mib = (b) => (typeof b === 'number' ? (b / 1048576).toFixed(0) + ' MiB' : '');
  $('node-table').tBodies[0].replaceChildren(...(nodes || []).map((n) => {
    const name = n.name || n.id;
    const drain = button('Drain', async () => {
      if (!confirm('Drain node ' + name + '? It finishes its work and takes no new tiles.')) return;
      await api('POST', '/api/nodes/' + encodeURIComponent(n.id) + '/drain');
      await refreshAdmin();
    });
    const remove = button('Remove', async () => {
      if (!confirm('Remove node ' + name + ' from the cluster now?')) return;
      await api('DELETE', '/api/nodes/' + encodeURIComponent(n.id));
      await refreshAdmin();
    }, 'danger');
    const projectors = Array.isArray(n.projectors) ? n.projectors.length + ' (' + n.projectors.join(', ') + ')' : '';
    const gpu = [n.gpu, n.hardware_gpu === false ? '(software)' : ''].filter(Boolean).join(' ');
    const tr = el('tr', {}, ...[name, n.state, projectors,
      typeof n.tile_ms === 'number' ? n.tile_ms.toFixed(1) : '', mib(n.working_set_bytes), gpu,
      typeof n.heartbeat_age_ms === 'number' ? (n.heartbeat_age_ms / 1000).toFixed(1) + ' s ago' : '',
      n.tiles ?? ''].map((t) => el('td', { textContent: String(t ?? '') })), el('td', {}, drain, remove));
    tr.dataset.id = n.id;
    return tr;
  }));
}

function button(label, fn, cls = '') {
  const b = el('button', { type: 'button', textContent: label, className: cls });
  b.addEventListener('click', guarded(async () => {
    b.disabled = true;
    try { await fn(); } finally { b.disabled = false; }
  }));
  return b;
}

async function refreshCatalog() {
  const { datasets } = await api('GET', '/api/datasets');
  showDatasets(datasets);
  await refreshAdmin();
}

/// "2024-03-01" to DICOM "20240301"; a range "from-to" when both are given.
function dicomDateRange(from, to) {
  const d = (s) => s.replace(/-/g, '');
  if (from && to) return d(from) + '-' + d(to);
  if (from) return d(from) + '-';
  if (to) return '-' + d(to);
  return '';
}

async function pacsQuery() {
  const query = {};
  const put = (k, v) => { if (v && v.trim()) query[k] = v.trim(); };
  put('patient_id', $('pacs-patient-id').value);
  put('patient_name', $('pacs-patient-name').value);
  put('study_date', dicomDateRange($('pacs-study-date').value, $('pacs-study-date-to').value));
  put('modality', $('pacs-modality').value);
  put('accession', $('pacs-accession').value);
  const body = $('pacs-results').tBodies[0];
  body.replaceChildren(el('tr', {}, el('td', { colSpan: 8, textContent: 'Searching...' })));
  let results;
  try {
    ({ results } = await api('POST', '/api/pacs/query', { query }));
  } catch (e) {
    body.replaceChildren();
    throw e;
  }
  body.replaceChildren(...results.map((r) => {
    const ingest = button('Ingest', async () => {
      const { job } = await api('POST', '/api/ingest/pacs', { study_uid: r.study_uid, series_uid: r.series_uid });
      await followJob(job, 'PACS series');
    }, 'ingest');
    const tr = el('tr', {}, ...[r.patient_name, r.patient_id, r.study_date, r.study_description,
      r.series_description, r.modality, r.instances].map((t) => el('td', { textContent: String(t ?? '') })),
      el('td', {}, ingest));
    tr.dataset.series = r.series_uid;
    return tr;
  }));
  if (!results.length) body.append(el('tr', {}, el('td', { colSpan: 8, textContent: 'Nothing found.' })));
}

/// Shows a job's progress until it ends, then refreshes the dataset lists.
async function followJob(job, what) {
  const bar = $('ingest-progress'), text = $('ingest-status');
  bar.hidden = false;
  bar.value = 0;
  bar.removeAttribute('data-done');
  text.textContent = what + ': starting';
  for (;;) {
    const p = await api('GET', '/api/ingest/' + encodeURIComponent(job));
    const g = p.progress || {};
    const fraction = typeof g.fraction === 'number' ? g.fraction
      : g.total > 0 ? g.done / g.total : null;
    if (fraction !== null) bar.value = clamp(fraction, 0, 1);
    else bar.removeAttribute('value');  // indeterminate
    if (p.error) {
      bar.value = 0;
      text.textContent = what + ': failed';
      throw new Error(p.error);
    }
    if (p.done) {
      bar.value = 1;
      bar.dataset.done = 'true';
      text.textContent = what + ': done' + (p.dataset ? ', dataset ' + p.dataset : '');
      await refreshCatalog();
      return;
    }
    text.textContent = what + ': ' + (g.stage || 'working') +
      (fraction !== null ? ' ' + Math.round(fraction * 100) + '%' : '');
    await new Promise((r) => setTimeout(r, 500));
  }
}

// ---------------------------------------------------------------------------------------------
// Wiring.

function wire() {
  onLoggedOut(showLogin);
  $('error').addEventListener('click', clearError);
  $('login').addEventListener('submit', guarded(async (ev) => {
    ev.preventDefault();
    const me = await api('POST', '/api/login', { name: $('login-name').value, password: $('login-password').value });
    $('login-password').value = '';
    await enter(me);
  }));
  $('logout').addEventListener('click', guarded(async () => {
    await api('POST', '/api/logout').catch(() => {});
    showLogin();
  }));
  $('preset-select').addEventListener('change', () => {
    applyPreset($('preset-select').value);
    showControls();
    sceneChanged();
  });
  $('mode-select').addEventListener('change', () => {
    state.mode = $('mode-select').value;
    showControls();
    sceneChanged();
  });
  $('tf-reset').addEventListener('click', () => { applyPreset(state.preset); showControls(); sceneChanged(); });
  $('tf-remove').addEventListener('click', () => tf.removeSelected());
  $('tf-value').addEventListener('change', () => tf.editSelected({ value: Number($('tf-value').value) }));
  $('tf-opacity').addEventListener('change', () => tf.editSelected({ opacity: Number($('tf-opacity').value) }));
  $('tf-color').addEventListener('input', () => tf.editSelected({ rgb: rgbOfHex($('tf-color').value) }));
  // Each slider and its number field show the same value.
  for (const id of ['window-width', 'window-level', 'iso-value']) {
    for (const src of [$(id), $(id + '-num')]) {
      src.addEventListener('input', () => {
        const v = Number(src.value);
        if (!Number.isFinite(v)) return;
        (src === $(id) ? $(id + '-num') : $(id)).value = src.value;
        if (id === 'iso-value') { state.iso.value = v; sceneChanged(); }
        else if (id === 'window-width') setWindow(v, state.window.center);
        else setWindow(state.window.width, v);
      });
    }
  }
  for (const b of document.querySelectorAll('[data-window]')) {
    b.addEventListener('click', () => {
      const [w, l] = b.dataset.window.split(',').map(Number);
      setWindow(w, l);
    });
  }
  $('iso-color').addEventListener('input', () => { state.iso.color = rgbOfHex($('iso-color').value); sceneChanged(); });
  $('clip-add').addEventListener('click', () => {
    if (state.clips.length >= MAX_CLIP_PLANES) return;
    const used = new Set(state.clips.map((c) => c.axis));
    const axis = ['z', 'x', 'y', 'view'].find((a) => !used.has(a)) || 'z';
    state.clips.push({ axis, position: 0, flip: false });
    showClips();
    sceneChanged();
  });
  for (const v of ['ap', 'lateral', 'sagittal', 'axial', 'lpo', 'reset'])
    $('view-' + v).addEventListener('click', () => setView(v));
  $('scale').addEventListener('input', () => setScale(Number($('scale').value)));
  setupPreviewGestures();
  $('output-large-close').addEventListener('click', () => { preview.large = ''; $('output-large').hidden = true; });
  $('pacs-form').addEventListener('submit', guarded(async (ev) => { ev.preventDefault(); await pacsQuery(); }));
  $('account-form').addEventListener('submit', guarded(async (ev) => {
    ev.preventDefault();
    await api('POST', '/api/accounts', { name: $('account-name').value.trim(),
                                         password: $('account-password').value, role: $('account-role').value });
    $('account-name').value = '';
    $('account-password').value = '';
    await refreshAdmin();
  }));
  $('folder-form').addEventListener('submit', guarded(async (ev) => {
    ev.preventDefault();
    const { job } = await api('POST', '/api/ingest/folder', { path: $('ingest-folder-path').value });
    await followJob(job, 'Folder');
  }));
  setInterval(previewTick, PREVIEW_EVERY_MS);
  // The 3D mouse, when the server has one: whether it is plugged in, so nobody pushes a dead cap.
  setInterval(() => {
    if (!visible() || !state.me) return;
    api('GET', '/api/input').then(({ spacemouse }) => {
      const el = $('input-status');
      el.hidden = !spacemouse;
      if (!spacemouse) return;
      el.textContent = spacemouse.connected
        ? `3D mouse: ${spacemouse.device} (${spacemouse.epochs} changes)`
        : `3D mouse: not connected (${spacemouse.detail})`;
    }).catch(() => {});
  }, 2000);
  setInterval(() => {
    if (visible() && state.me && state.me.role === 'admin')
      api('GET', '/api/nodes').then(({ nodes }) => showNodes(nodes)).catch(() => {});
  }, 2000);
  document.addEventListener('visibilitychange', () => { if (visible()) previewTick(); });
  api('GET', '/api/me').then(enter).catch((e) => {
    showLogin();
    if (!(e instanceof ApiError && e.status === 401)) showError(e);
  });
}

wire();
