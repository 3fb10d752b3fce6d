// drillsim's console: the scenario form, the live run's stream, the charts (canvas, own
// code: min/max decimation per pixel column), the sliders that steer the run.
'use strict';

const token = new URLSearchParams(location.search).get('token');
const $ = (id) => document.getElementById(id);

function url(path) {
  return token ? path + (path.includes('?') ? '&' : '?') + 'token=' + encodeURIComponent(token) : path;
}

async function api(path, body) {
  const init = body === undefined ? {} : {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
  };
  const r = await fetch(url(path), init);
  const data = await r.json().catch(() => ({ error: 'HTTP ' + r.status }));
  if (!r.ok) { const e = new Error(data.error || 'HTTP ' + r.status); e.data = data; throw e; }
  return data;
}

// ---- units of the scenario's fields, from their names' endings (longest first)
const UNITS = [
  ['_n_m_s_rad', 'N·m·s/rad'], ['_n_m_rad', 'N·m/rad'], ['_n_m_s', 'N·m·s'], ['_n_s_m', 'N·s/m'],
  ['_kg_m2', 'kg·m²'], ['_kg_m3', 'kg/m³'], ['_m3_s', 'm³/s'], ['_m_s2', 'm/s²'], ['_rad_s', 'rad/s'],
  ['_n_m_a', 'N·m/A'], ['_n_m', 'N·m'], ['_m_s', 'm/s'], ['_m_h', 'm/h'], ['_pa_s', 'Pa·s'], ['_pa', 'Pa'],
  ['_ohm', 'Ω'], ['_hz', 'Hz'], ['_kg', 'kg'], ['_deg', '°'], ['_n', 'N'], ['_m', 'm'], ['_s', 's'],
  ['_a', 'A'], ['_v', 'V'], ['_h', 'H'],
];
function unitOf(name) {
  for (const [end, unit] of UNITS) if (name.endsWith(end)) return unit;
  return '';
}

// ---- the scenario: its text, the form's changes (as --set), validation by the server
const setup = { text: '', builtin: 'fig10', sets: new Map(), scenario: null, rules: {}, lastField: null };

async function loadBuiltins() {
  const names = await api('/api/scenarios');
  const sel = $('builtin');
  for (const n of names) sel.add(new Option(n, n, n === 'fig10', n === 'fig10'));
  sel.onchange = () => { setup.builtin = sel.value; setup.text = ''; setup.sets.clear(); validate(); };
  $('upload').onchange = async (ev) => {
    const f = ev.target.files[0];
    if (!f) return;
    setup.text = await f.text(); setup.builtin = null; setup.sets.clear(); validate();
  };
  const drives = await api('/api/drives');
  for (const k of drives.kinds) $('drive-kind').add(new Option(k, k));
  await validate();
}

// "a = 1, b = 2" as {a: 1, b: 2}: a drive's gains as the scenario names them.
function gains(text) {
  const out = {};
  for (const part of text.split(',').map((p) => p.trim()).filter(Boolean)) {
    const [k, v] = part.split('=').map((x) => x.trim());
    out[k] = v !== undefined && v !== '' && !isNaN(+v) ? +v : v;
  }
  return out;
}

function scenarioBody() {
  const b = setup.builtin ? { builtin: setup.builtin } : { text: setup.text };
  b.sets = [...setup.sets].map(([k, v]) => k + '=' + v);
  return b;
}

async function validate() {
  const err = $('scenario-error');
  document.querySelectorAll('.field.bad').forEach((f) => { f.classList.remove('bad'); f.querySelector('.msg')?.remove(); });
  try {
    const r = await api('/api/scenario', scenarioBody());
    err.hidden = true;
    setup.scenario = r.scenario;
    setup.rules = r.rules || {};
    $('description').textContent = r.scenario.description;
    buildForm(r.scenario);
    drawSchematic(r.scenario);
    setSliders(r.scenario.operation.rotary_speed_rad_s, r.scenario.operation.wob_n);
    return true;
  } catch (e) {
    const field = setup.lastField && document.querySelector(`.field[data-path="${CSS.escape(setup.lastField)}"]`);
    if (field && e.message.includes(setup.lastField)) {
      field.classList.add('bad');
      const m = document.createElement('div'); m.className = 'msg'; m.textContent = e.message; field.append(m);
    } else {
      err.hidden = false;
      err.textContent = e.message + (e.data && e.data.line ? `  (line ${e.data.line})` : '');
    }
    return false;
  }
}

function buildForm(s) {
  const form = $('form');
  const open = new Set([...form.querySelectorAll('details[open]')].map((d) => d.dataset.path));
  form.textContent = '';
  for (const [key, value] of Object.entries(s)) {
    if (key === 'name' || key === 'description') continue;
    const d = document.createElement('details');
    d.dataset.path = key;
    d.open = open.has(key) || key === 'operation';
    const sum = document.createElement('summary'); sum.textContent = key; d.append(sum);
    addFields(d, key, value);
    form.append(d);
  }
}

function addFields(parent, path, value) {
  if (Array.isArray(value)) {
    if (value.length && typeof value[0] === 'object') value.forEach((v, i) => addFields(parent, `${path}[${i}]`, v));
    else parent.append(fieldRow(path, JSON.stringify(value), true));
  } else if (value && typeof value === 'object') {
    for (const [k, v] of Object.entries(value)) addFields(parent, `${path}.${k}`, v);
  } else {
    parent.append(fieldRow(path, value, false));
  }
}

function fieldRow(path, value, readOnly) {
  const row = document.createElement('div');
  row.className = 'field'; row.dataset.path = path;
  const name = path.split('.').slice(1).join('.') || path;
  const label = document.createElement('span'); label.textContent = name; label.title = path;
  let input;
  if (typeof value === 'boolean') {
    input = document.createElement('select');
    input.add(new Option('true', 'true', value, value)); input.add(new Option('false', 'false', !value, !value));
  } else {
    input = document.createElement('input');
    input.value = value === null ? '' : value;
    input.readOnly = readOnly;
  }
  input.name = path;
  input.onchange = () => {
    const v = typeof value === 'string' && !readOnly ? JSON.stringify(input.value) : input.value;
    setup.sets.set(path, v); setup.lastField = path; validate();
  };
  const unit = document.createElement('span'); unit.className = 'unit'; unit.textContent = unitOf(path);
  // The allowed range the server's validation checks, as the CLI's message would state it.
  const rule = (setup.rules || {})[path];
  if (rule) { unit.textContent += ` ${rule}`; input.title = `allowed: ${rule}`; }
  row.append(label, input, unit);
  return row;
}

// The string in the hole, to scale in depth: kelly, pipe, collars, bit.
function drawSchematic(s) {
  const c = $('schematic'), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const depth = s.string.depth_m, top = 14, h = c.height - 30, x = 60;
  const y = (md) => top + h * md / depth;
  g.fillStyle = '#c9b58f'; g.fillRect(x - 22, top, 44, h + 6);
  g.fillStyle = '#8a6d3b'; g.fillRect(x - 22, top + h, 44, 6);
  const collar = s.string.collar ? s.string.collar.length_m : 0;
  const parts = [['kelly', 0, s.string.kelly ? s.string.kelly.length_m : 0, 10, '#444'],
    ['drill pipe', 0, depth - collar, 6, '#1f6feb'], ['collars', depth - collar, depth, 12, '#c62828']];
  g.font = '11px sans-serif';
  for (const [name, a, b, w, col] of parts) {
    if (b <= a) continue;
    g.fillStyle = col; g.fillRect(x - w / 2, y(a), w, Math.max(2, y(b) - y(a)));
    g.fillText(`${name} ${(b - a).toFixed(0)} m`, x + 30, (y(a) + y(b)) / 2 + 4);
  }
  g.fillStyle = '#000'; g.beginPath(); g.moveTo(x - 8, y(depth)); g.lineTo(x + 8, y(depth)); g.lineTo(x, y(depth) + 7); g.fill();
  g.fillText(`bit at ${depth} m`, x + 30, y(depth) + 14);
  if (s.well && s.well.survey && s.well.survey.length) g.fillText('(well path: survey, not to scale)', 8, c.height - 3);
}

// ---- the data: columns as growing typed arrays, with the min and max of every block of
// BLOCK rows, so that a pixel column over many rows reads their blocks, not the rows.
const BLOCK = 256;
class Series {
  constructor(columns) {
    this.names = columns; this.n = 0; this.cap = 4096;
    this.cols = columns.map(() => new Float64Array(this.cap));
    this.bmin = columns.map(() => new Float64Array(this.cap / BLOCK));
    this.bmax = columns.map(() => new Float64Array(this.cap / BLOCK));
  }
  col(name) { const i = this.names.indexOf(name); return i < 0 ? null : this.cols[i]; }
  block(name) { const i = this.names.indexOf(name); return [this.bmin[i], this.bmax[i]]; }
  push(rows) {
    const grow = (a, size) => { const d = new Float64Array(size); d.set(a); return d; };
    while (this.n + rows.length > this.cap) {
      this.cap *= 2;
      this.cols = this.cols.map((c) => grow(c, this.cap));
      this.bmin = this.bmin.map((c) => grow(c, this.cap / BLOCK));
      this.bmax = this.bmax.map((c) => grow(c, this.cap / BLOCK));
    }
    for (const r of rows) {
      const b = Math.floor(this.n / BLOCK), first = this.n % BLOCK === 0;
      for (let j = 0; j < r.length; j++) {
        // A missing value (null in JSON: an estimate not yet made) is NaN, left out of the
        // block's minimum and maximum.
        const v = r[j] === null ? NaN : r[j];
        this.cols[j][this.n] = v;
        const lo = this.bmin[j][b], hi = this.bmax[j][b];
        if (first || isNaN(lo) || v < lo) this.bmin[j][b] = v;
        if (first || isNaN(hi) || v > hi) this.bmax[j][b] = v;
      }
      this.n++;
    }
  }
  // First index with time >= t.
  index(t) {
    const time = this.cols[0]; let lo = 0, hi = this.n;
    while (lo < hi) { const m = (lo + hi) >> 1; if (time[m] < t) lo = m + 1; else hi = m; }
    return lo;
  }
}

// A chart's shading: where column `col` is high (> 0.5) or zero or less, per pixel column.
const STUCK = { col: 'stuck', on: 'high', color: 'rgba(214,39,40,.13)' };
const OFF_BOTTOM = { col: 'wob_n', on: 'zero', color: 'rgba(148,103,189,.2)' };

const PANELS = [
  { title: 'speed (rad/s)', shade: [STUCK], series: [
    ['table_speed_rad_s', 'table', '#1f6feb'], ['bit_speed_rad_s', 'bit', '#c62828'],
    ['rotary_speed_set_rad_s', 'set point', '#888'], ['bit_speed_est_rad_s', 'bit est.', '#2e7d32'],
    ['bit_speed_lagged_rad_s', 'bit at lag', '#f9a825']] },
  { title: 'surface torque (kN·m)', scale: 1e-3, series: [['surface_torque_n_m', 'surface torque', '#6a1b9a']] },
  { title: 'WOB (kN) / TOB (kN·m)', shade: [OFF_BOTTOM], scale: 1e-3, series: [
    ['wob_n', 'WOB', '#00838f'], ['tob_n_m', 'TOB', '#ef6c00'], ['wob_est_n', 'WOB est.', '#2e7d32'],
    ['tob_est_n_m', 'TOB est.', '#9e9d24']] },
  { title: 'hook load (kN)', scale: 1e-3, series: [['hook_load_n', 'hook load', '#37474f']] },
];

// A set of charts over one time axis: its panels, its rows (and a previous set overlaid),
// its view (zoom, pan, cursor); drawn at the next frame when dirty.
class Charts {
  constructor(box, panels, overlay = () => false) {
    this.panels = panels.map((p) => ({ ...p }));
    this.overlay = overlay;
    this.view = { x0: 0, x1: 100, auto: true, cursor: null };
    this.data = null; this.previous = null; this.t0 = 0; this.t1 = 100; this.dirty = true;
    box.textContent = '';
    for (const p of this.panels) {
      const div = document.createElement('div'); div.className = 'chart';
      const c = document.createElement('canvas');
      const legend = document.createElement('div'); legend.className = 'legend';
      const tip = document.createElement('div'); tip.className = 'tip'; tip.hidden = true;
      div.append(c, legend, tip); box.append(div);
      p.canvas = c; p.legend = legend; p.tip = tip;
      this.attachZoom(c);
    }
    CHARTS.push(this);
  }
  // New rows over [t0, t1]: the old ones kept as the previous set when `keep`.
  reset(columns, t0, t1, keep) {
    if (keep && this.data && this.data.n) this.previous = this.data;
    this.data = new Series(columns);
    this.t0 = t0; this.t1 = t1 > t0 ? t1 : t0 + 1;
    Object.assign(this.view, { x0: this.t0, x1: this.t1, auto: true });
    this.dirty = true;
  }
  push(rows) { this.data.push(rows); this.dirty = true; }
  draw() { if (this.dirty) { this.dirty = false; this.panels.forEach((p) => this.drawPanel(p)); } }
  attachZoom(c) {
    let drag = null;
    const view = this.view;
    const tOf = (ev) => {
      const r = c.getBoundingClientRect();
      const f = (ev.clientX - r.left - PAD.l) / (r.width - PAD.l - PAD.r);
      return view.x0 + f * (view.x1 - view.x0);
    };
    c.addEventListener('wheel', (ev) => {
      ev.preventDefault();
      const t = tOf(ev), k = ev.deltaY > 0 ? 1.25 : 0.8;
      view.x0 = t - (t - view.x0) * k; view.x1 = t + (view.x1 - t) * k; view.auto = false; this.clampView(); this.dirty = true;
    }, { passive: false });
    c.addEventListener('mousedown', (ev) => { drag = { x: ev.clientX, x0: view.x0, x1: view.x1 }; });
    window.addEventListener('mouseup', () => { drag = null; });
    c.addEventListener('mousemove', (ev) => {
      if (drag) {
        const r = c.getBoundingClientRect();
        const dt = (ev.clientX - drag.x) / (r.width - PAD.l - PAD.r) * (drag.x1 - drag.x0);
        view.x0 = drag.x0 - dt; view.x1 = drag.x1 - dt; view.auto = false; this.clampView();
      }
      view.cursor = tOf(ev); this.dirty = true;
    });
    c.addEventListener('mouseleave', () => { view.cursor = null; this.dirty = true; });
    c.addEventListener('dblclick', () => { view.auto = true; view.x0 = this.t0; view.x1 = this.t1; this.dirty = true; });
  }
  clampView() {
    const view = this.view;
    const span = Math.min(Math.max(view.x1 - view.x0, 1e-3), this.t1 - this.t0);
    if (view.x0 < this.t0) view.x0 = this.t0;
    view.x1 = view.x0 + span;
    if (view.x1 > this.t1) { view.x1 = this.t1; view.x0 = this.t1 - span; }
  }
  drawPanel(p) {
    const { data, previous, view } = this;
    const c = p.canvas, dpr = window.devicePixelRatio || 1;
    const cw = c.clientWidth, ch = c.clientHeight;
    if (c.width !== Math.round(cw * dpr)) { c.width = Math.round(cw * dpr); c.height = Math.round(ch * dpr); }
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, cw, ch);
    const w = Math.max(10, Math.floor(cw - PAD.l - PAD.r)), h = ch - PAD.t - PAD.b;
    const { x0, x1 } = view, scale = p.scale || 1;
    const sets = [];
    let ymin = Infinity, ymax = -Infinity;
    for (const [d, ghost] of [[previous, true], [data, false]]) {
      if (!d || (ghost && !this.overlay())) continue;
      for (const [name, label, color] of p.series) {
        if (!d.col(name)) continue;
        const [lo, hi] = buckets(d, name, x0, x1, w);
        for (let i = 0; i < w; i++) if (!isNaN(lo[i])) { ymin = Math.min(ymin, lo[i] * scale); ymax = Math.max(ymax, hi[i] * scale); }
        sets.push({ lo, hi, color, label, ghost });
      }
    }
    if (!(ymin < ymax)) { ymin = (isFinite(ymin) ? ymin : 0) - 1; ymax = (isFinite(ymax) ? ymax : 0) + 1; }
    const pad = 0.05 * (ymax - ymin); ymin -= pad; ymax += pad;
    const X = (px) => PAD.l + px, Y = (v) => PAD.t + h * (1 - (v * scale - ymin) / (ymax - ymin));
    const T = (t) => PAD.l + (t - x0) / (x1 - x0) * w;
    // Shading: the bit stuck, or off bottom (WOB zero), per pixel column.
    for (const sh of (data && p.shade) || []) {
      if (!data.col(sh.col)) continue;
      const [lo, hi] = buckets(data, sh.col, x0, x1, w);
      g.fillStyle = sh.color;
      for (let i = 0; i < w; i++) {
        const on = sh.on === 'high' ? hi[i] > 0.5 : lo[i] <= 0;
        if (on) g.fillRect(X(i), PAD.t, 1, h);
      }
    }
    // Axes and ticks.
    g.strokeStyle = '#d5d9df'; g.fillStyle = '#66707c'; g.font = '10px sans-serif'; g.lineWidth = 1;
    g.strokeRect(PAD.l, PAD.t, w, h);
    for (const v of ticks(ymin, ymax, 5)) {
      const yy = PAD.t + h * (1 - (v - ymin) / (ymax - ymin));
      g.beginPath(); g.moveTo(PAD.l, yy); g.lineTo(PAD.l + w, yy); g.stroke();
      g.fillText(fmt(v), 4, yy + 3);
    }
    for (const t of ticks(x0, x1, 8)) {
      const xx = T(t);
      g.fillText(fmt(t) + ' s', xx - 8, ch - 4);
    }
    g.fillStyle = '#1d2530'; g.font = '11px sans-serif'; g.fillText(p.title, PAD.l + 4, PAD.t + 12);
    for (const s of sets) {
      g.strokeStyle = s.ghost ? 'rgba(120,120,120,.45)' : s.color; g.lineWidth = s.ghost ? 1 : 1.3;
      g.beginPath();
      let pen = false;
      for (let i = 0; i < w; i++) {
        if (isNaN(s.lo[i])) { pen = false; continue; }
        const a = Y(s.lo[i]), b = Y(s.hi[i]);
        if (!pen) { g.moveTo(X(i), a); pen = true; } else g.lineTo(X(i), a);
        if (b !== a) g.lineTo(X(i), b);
      }
      g.stroke();
    }
    p.legend.innerHTML = sets.filter((s) => !s.ghost).map((s) => `<span style="color:${s.color}">━ ${s.label}</span>`).join('')
      + (sets.some((s) => s.ghost) ? '<span style="color:#888">━ previous run</span>' : '');
    // The value under the cursor.
    if (view.cursor !== null && data && data.n) {
      const i = Math.min(data.n - 1, data.index(view.cursor));
      const t = data.cols[0][i], xx = T(t);
      g.strokeStyle = '#1d2530'; g.beginPath(); g.moveTo(xx, PAD.t); g.lineTo(xx, PAD.t + h); g.stroke();
      const lines = [`t = ${t.toFixed(2)} s`];
      for (const [name, label] of p.series) { const y = data.col(name); if (y) lines.push(`${label}: ${fmt(y[i] * scale)}`); }
      p.tip.textContent = lines.join('\n'); p.tip.hidden = false;
      p.tip.style.left = Math.min(xx + 8, cw - 150) + 'px'; p.tip.style.top = '18px';
    } else p.tip.hidden = true;
  }
}
const CHARTS = [];

const PAD = { l: 52, r: 8, t: 8, b: 18 };

// Min and max of column `name` in each pixel column between x0 and x1: at most 2 points a
// pixel are drawn, whatever the number of rows; a whole block within one pixel column is
// read from its summary. Missing values (NaN) are left out.
function buckets(d, name, x0, x1, w) {
  const y = d.col(name), [bmin, bmax] = d.block(name);
  const lo = new Float64Array(w).fill(NaN), hi = new Float64Array(w).fill(NaN);
  const time = d.cols[0], n = d.n;
  const i0 = Math.max(0, d.index(x0) - 1), i1 = Math.min(n, d.index(x1) + 1);
  const k = w / (x1 - x0);
  for (let i = i0; i < i1;) {
    const p = Math.floor((time[i] - x0) * k);
    let a, b, step = 1;
    if (i % BLOCK === 0 && i + BLOCK <= i1 && Math.floor((time[i + BLOCK - 1] - x0) * k) === p) {
      a = bmin[i / BLOCK]; b = bmax[i / BLOCK]; step = BLOCK;
    } else { a = b = y[i]; }
    i += step;
    if (p < 0 || p >= w || isNaN(a)) continue;
    if (!(a >= lo[p])) lo[p] = isNaN(lo[p]) ? a : Math.min(lo[p], a);
    if (!(b <= hi[p])) hi[p] = isNaN(hi[p]) ? b : Math.max(hi[p], b);
  }
  return [lo, hi];
}

function ticks(a, b, n) {
  const step0 = (b - a) / n, mag = Math.pow(10, Math.floor(Math.log10(step0)));
  const step = [1, 2, 5, 10].map((m) => m * mag).find((s) => s >= step0) || step0;
  const out = [];
  for (let v = Math.ceil(a / step) * step; v <= b; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return out;
}

function fmt(v) {
  const a = Math.abs(v);
  return a >= 1e4 || (a > 0 && a < 1e-2) ? v.toExponential(2) : +v.toPrecision(4) + '';
}

function frame() {
  CHARTS.forEach((c) => c.draw());
  requestAnimationFrame(frame);
}

// ---- a run: start, stream, steer, results
let run = null, stream = null;

async function start() {
  if (!(await validate())) return;
  const body = scenarioBody();
  body.speed = +$('speed').value;
  const pause = $('pause-at').value;
  if (pause !== '') body.pause_at_s = +pause;
  let r;
  try { r = await api('/api/runs', body); } catch (e) { $('status').textContent = 'refused: ' + e.message; return; }
  run = r;
  runCharts.reset(r.columns, 0, r.duration_s, true);
  $('alarms').textContent = ''; for (const k in counts) delete counts[k]; $('metrics').innerHTML = '<tbody><tr><td class="note">after the run</td></tr></tbody>';
  $('downloads').innerHTML = '<li class="note">after the run</li>'; $('overview').hidden = true;
  $('start').disabled = true; $('pause').disabled = false; $('cancel').disabled = false; $('drive-switch').disabled = false;
  $('pause').textContent = 'Pause';
  setSliders(setup.scenario.operation.rotary_speed_rad_s, setup.scenario.operation.wob_n);
  listen(r.id);
}

function listen(id) {
  stream = new EventSource(url(`/api/runs/${id}/stream`));
  stream.addEventListener('rows', (ev) => { runCharts.push(JSON.parse(ev.data).rows); showTime(); });
  stream.addEventListener('events', (ev) => { for (const e of JSON.parse(ev.data)) alarm(e, $('alarms'), counts); });
  stream.addEventListener('status', (ev) => {
    const m = JSON.parse(ev.data);
    run.status = m.status; showTime();
    $('pause').textContent = m.status === 'paused' ? 'Resume' : 'Pause';
    document.body.dataset.status = m.status;
  });
  stream.addEventListener('done', (ev) => { stream.close(); finished(JSON.parse(ev.data)); });
  stream.onerror = () => { if (stream.readyState !== EventSource.CLOSED) { stream.close(); $('status').textContent += ' (stream lost)'; } };
}

function showTime() {
  const d = runCharts.data, t = d && d.n ? d.cols[0][d.n - 1] : 0;
  $('status').textContent = `run ${run.id} ${run.name}: ${run.status || 'running'} · t = ${t.toFixed(2)} / ${runCharts.t1} s`;
}

const ALARMS = { 'stick': 'bit stuck', 'lift-off': 'bit off bottom', 'stick-detected': 'observer: stick-slip',
  'bounce-detected': 'observer: bit-bounce', 'stick-detected-lagged': 'observer (at lag): stick', 'bounce-detected-lagged': 'observer (at lag): bounce',
  'schedule': 'set point', 'drive': 'drive', 'stall': 'stall', 'layer': 'layer' };
const counts = {};
// One alarm into `list`, `counts` counting each kind (of that list).
function alarm(e, list, counts) {
  if (!ALARMS[e.kind]) return;
  counts[e.kind] = (counts[e.kind] || 0) + 1;
  // Frequent ones (each stick) are shown the first time and then every tenth.
  if (['stick', 'lift-off'].includes(e.kind) && counts[e.kind] % 10 !== 1) return;
  const li = document.createElement('li');
  li.textContent = `${e.t.toFixed(2)} s  ${ALARMS[e.kind]}${e.detail ? ': ' + e.detail : ''}${counts[e.kind] > 1 && ['stick', 'lift-off'].includes(e.kind) ? ` (#${counts[e.kind]})` : ''}`;
  li.dataset.kind = e.kind;
  list.prepend(li);
}

function finished(r) {
  run.status = r.status; showTime();
  document.body.dataset.status = r.status;
  $('start').disabled = false; $('pause').disabled = true; $('cancel').disabled = true; $('drive-switch').disabled = true;
  if (!r.metrics) { $('metrics').innerHTML = `<tbody><tr><td class="error">${r.status}</td></tr></tbody>`; return; }
  const m = r.metrics, yes = (b) => (b ? 'yes' : 'no');
  $('window').textContent = `(${m.window_start_s}–${m.window_end_s} s)`;
  const rows = [
    ['stick_slip', 'stick-slip', yes(m.stick_slip)], ['ssi', 'SSI', m.ssi.toFixed(3)],
    ['stuck_fraction', 'stuck fraction', m.stuck_fraction.toFixed(3)], ['bit_bounce', 'bit-bounce', yes(m.bit_bounce)],
    ['lift_offs', 'lift-offs', m.lift_offs], ['off_bottom', 'off bottom', (100 * m.off_bottom_fraction).toFixed(2) + ' %'],
    ['bit_speed', 'bit speed min / max / mean (rad/s)', `${m.bit_speed_min_rad_s.toFixed(2)} / ${m.bit_speed_max_rad_s.toFixed(2)} / ${m.bit_speed_mean_rad_s.toFixed(2)}`],
    ['rop', 'mean ROP (m/h)', m.mean_rop_m_h.toFixed(1)],
  ];
  $('metrics').innerHTML = '<tbody>' + rows.map(([k, l, v]) => `<tr><td>${l}</td><td id="m-${k}">${v}</td></tr>`).join('') + '</tbody>';
  const names = { 'timeseries.csv': 'time series (CSV)', 'summary.json': 'summary (JSON)', 'events.csv': 'events (CSV)',
    'scenario.toml': 'scenario as run (TOML, the live changes as [[schedule]])', 'overview.png': 'overview picture (PNG)',
    'overview.svg': 'overview picture (SVG)', 'record.csv': 'surface record (CSV)' };
  $('downloads').innerHTML = r.files.map((f) => `<li><a id="dl-${f.replace('.', '-')}" href="${url(`/api/runs/${r.id}/files/${f}`)}" ${f.endsWith('.png') || f.endsWith('.svg') ? 'target="_blank"' : 'download'}>${names[f] || f}</a></li>`).join('');
  $('overview').src = url(`/api/runs/${r.id}/files/overview.png`); $('overview').hidden = false;
}

function setSliders(w, wob) {
  $('rpm').value = w; $('rpm-value').textContent = `${(+w).toFixed(1)} rad/s`;
  $('wob').value = wob / 1e3; $('wob-value').textContent = `${(wob / 1e3).toFixed(0)} kN`;
}

async function steer(change) {
  if (!run || !['running', 'paused'].includes(run.status || 'running')) return;
  try {
    const r = await api(`/api/runs/${run.id}/steer`, change);
    $('steer-note').textContent = r.at_s !== null ? `applied at t = ${r.at_s} s` : '';
  } catch (e) { $('steer-note').textContent = e.message; }
}

function bind() {
  $('start').onclick = start;
  $('cancel').onclick = () => run && api(`/api/runs/${run.id}/cancel`, {});
  $('pause').onclick = () => run && steer({ paused: run.status !== 'paused' });
  $('speed').onchange = () => steer({ speed: +$('speed').value });
  $('rpm').oninput = () => { $('rpm-value').textContent = `${(+$('rpm').value).toFixed(1)} rad/s`; };
  $('wob').oninput = () => { $('wob-value').textContent = `${(+$('wob').value).toFixed(0)} kN`; };
  $('rpm').onchange = () => steer({ rotary_speed_rad_s: +$('rpm').value, ramp_s: +$('ramp').value || 0 });
  $('wob').onchange = () => steer({ wob_n: +$('wob').value * 1e3, ramp_s: +$('ramp').value || 0 });
  $('overlay').onchange = () => { runCharts.dirty = true; };
  $('drive-switch').onclick = () => steer({ drive: { kind: $('drive-kind').value, ...gains($('drive-gains').value) } });
  window.addEventListener('resize', () => { CHARTS.forEach((c) => { c.dirty = true; }); });
}

// Precomputed sweeps (the server's --sweeps folder) as their maps.
async function loadSweeps() {
  const sweeps = await api('/api/sweeps');
  if (!sweeps.length) return;
  $('sweeps').hidden = false;
  $('sweep-list').innerHTML = sweeps.map((s) => `<div class="sweep"><h3>${s.name} <span class="note">${s.cases} cases</span></h3>`
    + s.maps.map((m) => { const u = url(`/api/sweeps/${encodeURIComponent(s.name)}/${encodeURIComponent(m)}`); return `<a href="${u}" target="_blank"><img src="${u}" alt="${m}" title="${m}"></a>`; }).join('')
    + '</div>').join('');
}

// ---- a replay: the observer on a recorded log (POST /api/replays), its estimates
// charted as the rows arrive, the library's summary at the end.
const REPLAY_PANELS = [
  { title: 'speed (rad/s)', shade: [{ col: 'stuck_est', on: 'high', color: 'rgba(214,39,40,.13)' }], series: [
    ['table_speed_rad_s', 'table (recorded)', '#1f6feb'], ['bit_speed_rad_s', 'bit (recorded)', '#c62828'],
    ['bit_speed_est_rad_s', 'bit est.', '#2e7d32'], ['bit_speed_lagged_rad_s', 'bit at lag', '#f9a825']] },
  { title: 'surface torque (kN·m)', scale: 1e-3, series: [['surface_torque_n_m', 'surface torque (recorded)', '#6a1b9a']] },
  { title: 'estimated WOB (kN) / TOB (kN·m)', shade: [{ col: 'bouncing_est', on: 'high', color: 'rgba(148,103,189,.2)' }],
    scale: 1e-3, series: [['wob_est_n', 'WOB est.', '#00838f'], ['tob_est_n_m', 'TOB est.', '#ef6c00']] },
];
// The record's channels, as --map names them, with a unit hint for each field.
const CHANNELS = [['table_speed', 'TopRPM:rpm'], ['surface_torque', 'STOR:kN.m'], ['current', 'I:A'], ['voltage', 'V:V'],
  ['hook_load', 'HKLD:klbf'], ['block_speed', 'BSPD:m/h'], ['block_position', 'BPOS:m'], ['rop', 'ROP:m/h'],
  ['bit_speed', 'DHRPM:rpm'], ['time', 'TIME:s']];
const rp = { text: null, name: null, run: null, stream: null, counts: {} };

function buildReplay() {
  const box = $('replay-map');
  for (const [ch, hint] of CHANNELS) {
    const l = document.createElement('label');
    l.innerHTML = `<span>${ch}</span><input id="map-${ch}" list="replay-columns" placeholder="${hint}" size="16">`;
    box.append(l);
  }
  const sel = $('replay-scenario');
  sel.add(new Option('the scenario set up on the left', '', false, false));
  api('/api/scenarios').then((names) => {
    for (const n of names) sel.add(new Option(n, n, n === 'fig10-observer', n === 'fig10-observer'));
  });
  $('replay-file').onchange = async (ev) => {
    const f = ev.target.files[0];
    if (f) setRecord(await f.text(), f.name);
  };
  $('replay-example').onclick = exampleRecord;
  $('replay-start').onclick = startReplay;
  $('replay-cancel').onclick = () => rp.run && api(`/api/replays/${rp.run.id}/cancel`, {});
}

// A record in the page: its header's columns offered in the mapping fields.
function setRecord(text, name) {
  rp.text = text; rp.name = name;
  const lines = text.split(/\r?\n/);
  const header = lines.find((l) => l.trim() && !l.startsWith('#')) || '';
  const sep = [',', ';', '\t'].find((d) => header.includes(d)) || ',';
  const cols = header.split(sep).map((c) => c.trim().replace(/^"|"$/g, ''));
  $('replay-columns').innerHTML = cols.map((c) => `<option value="${c.replace(/"/g, '&quot;')}">`).join('');
  $('replay-record').textContent = `${name}: ${lines.filter((l) => l.trim()).length - 1} rows, ${(text.length / 1024).toFixed(0)} KiB; columns ${cols.join(', ')}`;
  $('replay-start').disabled = false;
}

// The example: a 30 s Fig. 10 run with the observer, made on the server, and its record.csv
// (the surface channels as the observer read them, and the true bit speed).
async function exampleRecord() {
  const b = $('replay-example');
  b.disabled = true; $('replay-record').textContent = 'running Fig. 10 with the observer for 30 s…';
  try {
    const r = await api('/api/runs', { builtin: 'fig10-observer', speed: 0, sets: ['simulation.duration_s=30', 'simulation.metrics_window_s=10'] });
    let v = r;
    while (['running', 'paused'].includes(v.status)) { await new Promise((ok) => setTimeout(ok, 200)); v = await api(`/api/runs/${r.id}`); }
    if (v.status !== 'done') throw new Error('the example run ' + v.status);
    const f = await fetch(url(`/api/runs/${r.id}/files/record.csv`));
    setRecord(await f.text(), 'fig10-observer-30s-record.csv');
    for (const [ch] of CHANNELS) $('map-' + ch).value = '';
    // Its own columns, its own scenario, and the metrics past the observer's start-up.
    $('replay-scenario').value = 'fig10-observer'; $('replay-window').value = '10:30';
  } catch (e) { $('replay-record').textContent = 'example: ' + e.message; } finally { b.disabled = false; }
}

async function startReplay() {
  const err = $('replay-error');
  err.hidden = true;
  const scen = $('replay-scenario').value;
  const body = scen ? { builtin: scen } : scenarioBody();
  body.record = rp.text; body.record_name = rp.name; body.speed = +$('replay-speed').value;
  body.map = CHANNELS.map(([ch]) => [ch, $('map-' + ch).value.trim()]).filter(([, v]) => v).map(([ch, v]) => `${ch}=${v}`);
  body.window = $('replay-window').value.trim() || null;
  let r;
  try { r = await api('/api/replays', body); } catch (e) {
    err.hidden = false; err.textContent = e.message; document.body.dataset.replay = 'refused'; return;
  }
  if (rp.stream) rp.stream.close();
  rp.run = r; rp.counts = {};
  replayCharts.reset(r.columns, r.start_s, r.end_s, false);
  $('replay-alarms').textContent = '';
  $('replay-summary').innerHTML = '<tbody><tr><td class="note">at the end of the record</td></tr></tbody>';
  $('replay-start').disabled = true; $('replay-cancel').disabled = false;
  document.body.dataset.replay = 'running';
  const st = rp.stream = new EventSource(url(`/api/replays/${r.id}/stream`));
  st.addEventListener('rows', (ev) => { replayCharts.push(JSON.parse(ev.data).rows); replayTime(); });
  st.addEventListener('events', (ev) => { for (const e of JSON.parse(ev.data)) alarm(e, $('replay-alarms'), rp.counts); });
  st.addEventListener('status', (ev) => { rp.run.status = JSON.parse(ev.data).status; replayTime(); });
  st.addEventListener('done', (ev) => { st.close(); replayDone(JSON.parse(ev.data)); });
  st.onerror = () => { if (st.readyState !== EventSource.CLOSED) { st.close(); $('replay-status').textContent += ' (stream lost)'; } };
}

function replayTime() {
  const r = rp.run, d = replayCharts.data, t = d && d.n ? d.cols[0][d.n - 1] : r.start_s;
  $('replay-status').textContent = `replay ${r.id} of ${r.record}: ${r.status || 'running'} · t = ${t.toFixed(2)} of ${r.start_s.toFixed(2)}–${r.end_s.toFixed(2)} s`
    + (r.stride > 1 ? ` · every ${r.stride}th update shown` : '');
}

function replayDone(r) {
  rp.run.status = r.status; replayTime();
  $('replay-start').disabled = false; $('replay-cancel').disabled = true;
  document.body.dataset.replay = r.status.startsWith('failed') ? 'failed' : r.status;
  const s = r.summary;
  if (!s) { $('replay-summary').innerHTML = `<tbody><tr><td class="error"></td></tr></tbody>`; $('replay-summary').querySelector('td').textContent = r.status; return; }
  const e = s.estimates, yes = (b) => (b ? 'yes' : 'no'), f = (v, n = 3) => (v === null || v === undefined ? '–' : (+v).toFixed(n));
  const derived = Object.entries(s.sources).filter(([, v]) => v !== 'recorded').map(([k, v]) => `${k}: ${v}`).join(', ') || 'none';
  const rows = [
    ['record', 'record', `${r.record}: ${s.samples} samples, ${f(s.start_s, 2)}–${f(s.end_s, 2)} s`],
    ['mapping', 'mapping', r.mapping], ['derived', 'derived inputs', derived],
    ['window', 'window (s)', `${f(s.window.start_s, 2)}–${f(s.window.end_s, 2)}, ${e.updates} updates at ${s.observer_rate_hz} Hz`],
    ['stick_slip', 'stick-slip (estimated)', yes(e.stick_slip)], ['ssi', 'SSI, real-time estimate', f(e.ssi)],
    ['ssi_lagged', 'SSI, lagged estimate', f(e.ssi_lagged)], ['stick_phases', 'stick phases (lagged)', e.stick_phases_lagged],
    ['stuck_fraction', 'stuck fraction (real-time)', f(e.stuck_fraction)], ['bounces', 'bounce episodes (lagged)', e.bounce_episodes_lagged],
    ['bit_speed', 'bit speed est. min / max / mean (rad/s)', `${f(e.bit_speed_min_rad_s, 2)} / ${f(e.bit_speed_max_rad_s, 2)} / ${f(e.bit_speed_mean_rad_s, 2)}`],
    ['age', 'oldest input (s)', f(e.max_input_age_s)], ['restarts', 'restarts after gaps', s.restarts],
  ];
  if (s.score) {
    const c = s.score;
    rows.push(['rms', 'against the recorded bit speed: RMS now (rad/s)', `${f(c.bit_speed_rms_rad_s)} (${f(100 * c.bit_speed_rms_over_table_speed, 1)} % of the table speed)`],
      ['rms_lagged', 'RMS at lag (rad/s)', `${f(c.bit_speed_lagged_rms_rad_s)} (${f(100 * c.bit_speed_lagged_rms_over_table_speed, 1)} %)`],
      ['stick_f1', 'stick detection F1', f(c.stick_f1)]);
  }
  const t = $('replay-summary');
  t.innerHTML = '<tbody>' + rows.map(([k, l]) => `<tr><td>${l}</td><td id="r-${k}"></td></tr>`).join('') + '</tbody>';
  for (const [k, , v] of rows) $('r-' + k).textContent = v;
}

const runCharts = new Charts($('charts'), PANELS, () => $('overlay').checked);
const replayCharts = new Charts($('replay-charts'), REPLAY_PANELS);
bind(); buildReplay(); loadBuiltins(); loadSweeps(); requestAnimationFrame(frame);
