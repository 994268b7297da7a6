// @brief The transfer-function editor: control points (value, opacity, colour) over the
// dataset's histogram on a <canvas>. Values are real units (HU for CT); the opacity axis is
// square-root scaled because useful DVR opacities are small (0.01-0.1 per voxel step).
// The point functions are pure (node's test runner checks them); TfEditor does the drawing.

const PICK_PX = 16;  // finger-sized hit radius

export function clamp(x, lo, hi) {
  return Math.min(hi, Math.max(lo, x));
}

/// Points as SCENE.md wants them: sorted by value (stable), rgba in [0, 1].
export function normalizePoints(points) {
  return points
    .map((p, i) => ({ value: Number(p.value), rgba: p.rgba.map((c) => clamp(Number(c), 0, 1)), i }))
    .sort((a, b) => a.value - b.value || a.i - b.i)
    .map(({ value, rgba }) => ({ value, rgba }));
}

/// The piecewise-linear RGBA at `value` (constant beyond the ends).
export function interpolate(points, value) {
  if (!points.length) return [0, 0, 0, 0];
  if (value <= points[0].value) return points[0].rgba.slice();
  for (let i = 1; i < points.length; i++) {
    const a = points[i - 1], b = points[i];
    if (value <= b.value) {
      const f = b.value > a.value ? (value - a.value) / (b.value - a.value) : 1;
      return a.rgba.map((c, k) => c + f * (b.rgba[k] - c));
    }
  }
  return points[points.length - 1].rgba.slice();
}

/// A new point at (value, opacity) with the colour the curve has there; returns its index.
export function insertPoint(points, value, opacity) {
  const rgba = interpolate(points, value);
  rgba[3] = clamp(opacity, 0, 1);
  let i = 0;
  while (i < points.length && points[i].value <= value) i++;
  points.splice(i, 0, { value, rgba });
  return i;
}

/// Moves point i, keeping values non-decreasing (it stops at its neighbours).
export function movePoint(points, i, value, opacity) {
  const lo = i > 0 ? points[i - 1].value : -Infinity;
  const hi = i < points.length - 1 ? points[i + 1].value : Infinity;
  points[i].value = clamp(value, lo, hi);
  points[i].rgba[3] = clamp(opacity, 0, 1);
}

/// Removes point i unless only two are left (a transfer function needs a ramp).
export function removePoint(points, i) {
  if (points.length <= 2 || i < 0 || i >= points.length) return false;
  points.splice(i, 1);
  return true;
}

/// The values below which `lo` and `hi` of the histogram's counts lie (fractions in [0, 1]),
/// interpolated inside a bin; null without counts.
export function percentileRange(hist, lo = 0.005, hi = 0.995) {
  const bins = (hist && hist.bins) || [];
  const total = bins.reduce((a, c) => a + Math.max(0, Number(c) || 0), 0);
  if (!(total > 0) || !(hist.max > hist.min)) return null;
  const width = (hist.max - hist.min) / bins.length;
  const at = (f) => {
    const target = f * total;
    let sum = 0;
    for (let i = 0; i < bins.length; i++) {
      const c = Math.max(0, Number(bins[i]) || 0);
      if (sum + c >= target && c > 0) return hist.min + (i + (target - sum) / c) * width;
      sum += c;
    }
    return hist.max;
  };
  return [at(lo), at(hi)];
}

/// Maps values linearly from [from0, from1] to [to0, to1] (an MR preset's 0-1000 scale onto a
/// series' own intensities); widths scale by the same factor.
export function rescaler([from0, from1], [to0, to1]) {
  const k = (to1 - to0) / (from1 - from0);
  return { value: (v) => to0 + (v - from0) * k, width: (w) => w * k };
}

export function hexOf(rgba) {
  return '#' + rgba.slice(0, 3).map((c) => Math.round(clamp(c, 0, 1) * 255).toString(16).padStart(2, '0')).join('');
}

export function rgbOfHex(hex) {
  const m = /^#?([0-9a-f]{2})([0-9a-f]{2})([0-9a-f]{2})$/i.exec(hex);
  if (!m) return null;
  return [1, 2, 3].map((k) => parseInt(m[k], 16) / 255);
}

/// Bar heights in [0, 1]: log(1 + count) over the largest, so that air's huge peak does not
/// flatten the tissue peaks.
export function logBins(bins) {
  const logs = (bins || []).map((c) => Math.log1p(Math.max(0, Number(c) || 0)));
  const top = Math.max(1e-9, ...logs);
  return logs.map((l) => l / top);
}

export const opacityToUnit = (a) => Math.sqrt(clamp(a, 0, 1));
export const unitToOpacity = (u) => clamp(u, 0, 1) ** 2;

export class TfEditor {
  /// canvas: the <canvas>; onChange(points) after every edit; onSelect(index or -1).
  constructor(canvas, { onChange, onSelect }) {
    this.canvas = canvas;
    this.onChange = onChange;
    this.onSelect = onSelect;
    this.points = [];
    this.range = [0, 1];
    this.bars = [];
    this.selected = -1;
    this.drag = null;
    this.lastDown = { t: 0, x: 0, y: 0 };
    canvas.addEventListener('pointerdown', (e) => this.down(e));
    canvas.addEventListener('pointermove', (e) => this.move(e));
    canvas.addEventListener('pointerup', () => { this.drag = null; });
    canvas.addEventListener('pointercancel', () => { this.drag = null; });
    canvas.addEventListener('keydown', (e) => {
      if ((e.key === 'Delete' || e.key === 'Backspace') && this.selected >= 0) {
        e.preventDefault();
        this.removeSelected();
      }
    });
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  setHistogram(hist) {
    this.bars = logBins(hist && hist.bins);
    if (hist && Number.isFinite(hist.min) && Number.isFinite(hist.max) && hist.max > hist.min)
      this.range = [hist.min, hist.max];
    this.draw();
  }

  /// Replaces the points (a preset's); does not call onChange.
  setPoints(points) {
    this.points = normalizePoints(points);
    this.select(-1);
  }

  select(i) {
    this.selected = i;
    this.onSelect(i);
    this.draw();
  }

  changed() {
    this.draw();
    this.onChange(this.points);
  }

  removeSelected() {
    if (removePoint(this.points, this.selected)) {
      this.select(Math.min(this.selected, this.points.length - 1));
      this.changed();
    }
  }

  /// Sets the selected point's value, opacity or colour from the numeric fields / colour input.
  editSelected({ value, opacity, rgb }) {
    const p = this.points[this.selected];
    if (!p) return;
    if (value !== undefined || opacity !== undefined)
      movePoint(this.points, this.selected, value ?? p.value, opacity ?? p.rgba[3]);
    if (rgb) p.rgba = [...rgb, p.rgba[3]];
    this.changed();
  }

  // The drawing area inside the canvas: room for the axis labels and the colour strip.
  box() {
    const w = this.canvas.width, h = this.canvas.height;
    return { x0: 36, x1: w - 10, y0: 10, y1: h - 34, strip: h - 26 };
  }
  // Both ends of the value axis: the histogram's, widened to the points'.
  span() {
    let [lo, hi] = this.range;
    for (const p of this.points) { lo = Math.min(lo, p.value); hi = Math.max(hi, p.value); }
    return [lo, hi > lo ? hi : lo + 1];
  }
  toXY(p) {
    const b = this.box(), [lo, hi] = this.span();
    return [b.x0 + (p.value - lo) / (hi - lo) * (b.x1 - b.x0),
            b.y1 - opacityToUnit(p.rgba[3]) * (b.y1 - b.y0)];
  }
  fromXY(x, y) {
    const b = this.box(), [lo, hi] = this.span();
    return { value: lo + clamp((x - b.x0) / (b.x1 - b.x0), 0, 1) * (hi - lo),
             opacity: unitToOpacity((b.y1 - y) / (b.y1 - b.y0)) };
  }
  // Pointer position in canvas pixels (the canvas is drawn at its CSS size times the DPR).
  local(e) {
    const r = this.canvas.getBoundingClientRect();
    return [(e.clientX - r.left) * this.canvas.width / r.width,
            (e.clientY - r.top) * this.canvas.height / r.height];
  }
  nearest(x, y) {
    const scale = this.canvas.width / Math.max(1, this.canvas.getBoundingClientRect().width);
    let best = -1, bestD = PICK_PX * scale;
    this.points.forEach((p, i) => {
      const [px, py] = this.toXY(p);
      const d = Math.hypot(px - x, py - y);
      if (d <= bestD) { best = i; bestD = d; }
    });
    return best;
  }

  down(e) {
    e.preventDefault();
    this.canvas.focus();
    const [x, y] = this.local(e);
    const hit = this.nearest(x, y);
    const now = performance.now();
    const again = now - this.lastDown.t < 400 && Math.hypot(x - this.lastDown.x, y - this.lastDown.y) < 24;
    this.lastDown = { t: now, x, y };
    if (hit >= 0) {
      this.select(hit);
      this.drag = { index: hit };
      this.canvas.setPointerCapture(e.pointerId);
    } else if (again) {  // double-click or double-tap on empty space: a new point
      const { value, opacity } = this.fromXY(x, y);
      const i = insertPoint(this.points, value, opacity);
      this.select(i);
      this.changed();
    } else {
      this.select(-1);
    }
  }

  move(e) {
    if (!this.drag) return;
    const [x, y] = this.local(e);
    const { value, opacity } = this.fromXY(x, y);
    movePoint(this.points, this.drag.index, value, opacity);
    this.onSelect(this.drag.index);
    this.changed();
  }

  draw() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = Math.round(c.clientWidth * dpr), h = Math.round(c.clientHeight * dpr);
    if (w > 0 && h > 0 && (c.width !== w || c.height !== h)) { c.width = w; c.height = h; }
    const g = c.getContext('2d');
    const b = this.box(), [lo, hi] = this.span();
    g.clearRect(0, 0, c.width, c.height);
    g.fillStyle = '#1b1b1b';
    g.fillRect(b.x0, b.y0, b.x1 - b.x0, b.y1 - b.y0);
    // Histogram (log counts) in grey, on the histogram's own value range.
    if (this.bars.length) {
      const [hl, hh] = this.range, n = this.bars.length;
      g.fillStyle = '#555';
      this.bars.forEach((v, i) => {
        const xa = b.x0 + ((hl + (hh - hl) * i / n) - lo) / (hi - lo) * (b.x1 - b.x0);
        const xb = b.x0 + ((hl + (hh - hl) * (i + 1) / n) - lo) / (hi - lo) * (b.x1 - b.x0);
        g.fillRect(xa, b.y1 - v * (b.y1 - b.y0), Math.max(1, xb - xa), v * (b.y1 - b.y0));
      });
    }
    // Opacity grid lines.
    g.font = `${11 * dpr}px system-ui, sans-serif`;
    g.fillStyle = '#999';
    g.strokeStyle = '#333';
    g.textAlign = 'right';
    for (const a of [0, 0.01, 0.05, 0.2, 0.5, 1]) {
      const y = b.y1 - opacityToUnit(a) * (b.y1 - b.y0);
      g.beginPath(); g.moveTo(b.x0, y); g.lineTo(b.x1, y); g.stroke();
      g.fillText(String(a), b.x0 - 4, y + 4);
    }
    // The colour and opacity ramp below the plot.
    for (let x = b.x0; x < b.x1; x += 2) {
      const v = lo + (x - b.x0) / (b.x1 - b.x0) * (hi - lo);
      const [r, gg, bb, a] = interpolate(this.points, v);
      g.fillStyle = `rgba(${r * 255},${gg * 255},${bb * 255},${Math.max(0.08, opacityToUnit(a))})`;
      g.fillRect(x, b.strip, 2, 10);
    }
    g.fillStyle = '#999';
    g.textAlign = 'left';
    g.fillText(String(Math.round(lo)), b.x0, c.height - 3);
    g.textAlign = 'right';
    g.fillText(String(Math.round(hi)), b.x1, c.height - 3);
    // The curve and its points, coloured by their colour.
    g.strokeStyle = '#eee';
    g.lineWidth = 2 * dpr;
    g.beginPath();
    this.points.forEach((p, i) => {
      const [x, y] = this.toXY(p);
      if (i === 0) g.moveTo(x, y); else g.lineTo(x, y);
    });
    g.stroke();
    g.lineWidth = 1;
    this.points.forEach((p, i) => {
      const [x, y] = this.toXY(p);
      g.beginPath();
      g.arc(x, y, (i === this.selected ? 9 : 7) * dpr, 0, 2 * Math.PI);
      g.fillStyle = hexOf(p.rgba);
      g.fill();
      g.lineWidth = (i === this.selected ? 3 : 1.5) * dpr;
      g.strokeStyle = i === this.selected ? '#4af' : '#fff';
      g.stroke();
    });
  }
}
