// twinguard dashboard: the live run, parameter sliders, sweeps and run folders (docs/dashboard.md).
// Plain JavaScript, no libraries: the page is served by the binary and works without a network.
'use strict';

const $ = (id) => document.getElementById(id);
// What the page measured, read by the browser test (tests/app/dashboard_browser_test.py).
window.tgStats = { framesShown: 0, firstFrameAt: 0, lastFrameAt: 0, lastLatencyMs: null, latencies: [], events: 0 };

function api(method, path, body) {
  const opts = { method: method, headers: {} };
  if (body !== undefined) { opts.body = JSON.stringify(body); opts.headers['Content-Type'] = 'application/json'; }
  return fetch(path, opts).then((r) => r.json().then((j) => {
    if (!r.ok) throw new Error(j.error || ('HTTP ' + r.status));
    return j;
  }));
}
function fmt(v, digits) {
  if (v === null || v === undefined) return '-';
  if (typeof v === 'number') return Number.isInteger(v) ? String(v) : v.toPrecision(digits || 4);
  return String(v);
}
function escapeHtml(s) {
  return String(s).replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' }[c]));
}

// ---- tabs
document.querySelectorAll('.tab').forEach((b) => b.addEventListener('click', () => showTab(b.dataset.tab)));
function showTab(name) {
  document.querySelectorAll('.tab').forEach((b) => b.classList.toggle('active', b.dataset.tab === name));
  document.querySelectorAll('.page').forEach((p) => p.classList.toggle('active', p.id === name));
  if (name === 'runs') loadRuns();
}

// ---- the live run
const series = { episode: -1, names: [], t: [], v: [] };  // the current episode's samples
let lastSample = 0, lastStatus = null, params = [];
const WINDOW_S = 20;  // seconds of simulated time on the plots

function addSamples(s) {
  if (!s || !s.rows) return;
  for (const row of s.rows) {
    const [id, episode, t] = row;
    if (episode !== series.episode) { series.episode = episode; series.t = []; series.v = []; series.names = s.names.slice(); }
    series.t.push(t);
    series.v.push(row.slice(3));
    lastSample = Math.max(lastSample, id);
  }
  if (s.names && s.episode === series.episode) series.names = s.names.slice();
  // Keep a bounded history: the plots show the last WINDOW_S seconds.
  while (series.t.length > 0 && series.t[series.t.length - 1] - series.t[0] > 3 * WINDOW_S) { series.t.shift(); series.v.shift(); }
}

const COLORS = ['#1565c0', '#c62828', '#2e7d32', '#ef6c00', '#6a1b9a', '#00838f', '#5d4037', '#ad1457'];
function plot(canvasId, title, pick, unit) {
  const c = $(canvasId), g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  const cols = [];
  series.names.forEach((n, k) => { if (pick(n)) cols.push(k); });
  g.fillStyle = '#333'; g.font = '11px sans-serif'; g.fillText(title, 6, 12);
  if (series.t.length < 2 || cols.length === 0) { g.fillStyle = '#999'; g.fillText('no data', 6, 40); return; }
  const t1 = series.t[series.t.length - 1], t0 = Math.max(series.t[0], t1 - WINDOW_S);
  let lo = Infinity, hi = -Infinity;
  for (let i = 0; i < series.t.length; i++) {
    if (series.t[i] < t0) continue;
    for (const k of cols) { const v = series.v[i][k]; if (v !== null && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); } }
  }
  if (!isFinite(lo)) { g.fillStyle = '#999'; g.fillText('no values in this window (nothing in range)', 6, 40); return; }
  if (lo > 0 && lo < 0.3 * hi) lo = 0;
  if (hi - lo < 1e-9) { hi += 0.5; lo -= 0.5; }
  const L = 48, R = c.width - 8, T = 30, B = c.height - 16;
  const X = (t) => L + (R - L) * (t - t0) / Math.max(t1 - t0, 1e-9), Y = (v) => B - (B - T) * (v - lo) / (hi - lo);
  g.strokeStyle = '#ccc'; g.beginPath(); g.moveTo(L, T); g.lineTo(L, B); g.lineTo(R, B); g.stroke();
  g.fillStyle = '#555'; g.fillText(fmt(hi, 3) + unit, 2, T + 8); g.fillText(fmt(lo, 3) + unit, 2, B);
  g.fillText(fmt(t0, 3) + ' s', L, c.height - 3); g.fillText(fmt(t1, 3) + ' s', R - 40, c.height - 3);
  cols.forEach((k, j) => {
    g.strokeStyle = COLORS[j % COLORS.length]; g.beginPath();
    let pen = false;
    for (let i = 0; i < series.t.length; i++) {
      if (series.t[i] < t0) continue;
      const v = series.v[i][k];
      if (v === null || !isFinite(v)) { pen = false; continue; }
      if (pen) g.lineTo(X(series.t[i]), Y(v)); else { g.moveTo(X(series.t[i]), Y(v)); pen = true; }
    }
    g.stroke();
    g.fillStyle = COLORS[j % COLORS.length];
    g.fillText(series.names[k], L + 160 * j, 25);
  });
}
function drawPlots() {
  plot('plot-distance', 'distance (m): true (simulated people, known obstacles) and seen by the controller',
       (n) => n === 'true_distance_m' || n === 'controller_distance_m', ' m');
  plot('plot-weight', 'avoidance weights', (n) => n.startsWith('weight_'), '');
  plot('plot-error', 'tracking errors (m)', (n) => n.startsWith('error_'), ' m');
}

let frameSeq = 0, frameLoading = false, cameraLoading = false;
$('view').addEventListener('load', () => {
  frameLoading = false;
  const now = performance.now();
  if (!tgStats.firstFrameAt) tgStats.firstFrameAt = now;
  tgStats.lastFrameAt = now;
  tgStats.framesShown++;
});
$('view').addEventListener('error', () => { frameLoading = false; });
$('camera').addEventListener('load', () => { cameraLoading = false; });
$('camera').addEventListener('error', () => { cameraLoading = false; });

let pendingChange = null;  // {values, at}: a slider change waiting to show as applied
function showStatus(st) {
  lastStatus = st;
  $('scene').textContent = st.scene;
  const lines = [
    `state ${st.state}   episode ${st.episode}   t ${fmt(st.t, 4)} / ${fmt(st.duration, 3)} s   speed asked ${st.speed === 0 ? 'max' : st.speed + ' x'}` +
      `   reached ${fmt(st.achieved_speed, 3)} x   cell images ${fmt(st.view_fps, 3)} /s (drawing ${fmt(st.frame_ms, 3)} ms)`,
    `renderer: ${st.render}   cameras: ${st.cameras}` + (st.error ? `   error: ${st.error}` : ''),
  ];
  $('status').textContent = lines.join('\n');
  $('status').classList.toggle('error', st.state === 'failed');
  $('pause').textContent = st.paused ? 'Resume' : 'Pause';
  $('loop').checked = st.loop;
  if (st.frame_seq !== frameSeq && !frameLoading) {
    frameSeq = st.frame_seq; frameLoading = true;
    $('view').src = '/api/frame.png?n=' + frameSeq;
  }
  const ci = $('camera-index');
  if (ci.options.length !== st.cameras) {
    ci.innerHTML = '';
    for (let k = 0; k < st.cameras; k++) ci.add(new Option('camera ' + k, String(k)));
  }
  $('camera-box').style.display = st.cameras > 0 ? '' : 'none';
  if ($('camera-on').checked && st.cameras > 0 && !cameraLoading && st.camera_seq !== undefined) {
    cameraLoading = true;
    $('camera').style.display = 'block';
    $('camera').src = '/api/camera.png?camera=' + (ci.value || 0) + '&n=' + Date.now();
  }
  const ch = st.last_change;
  if (ch && ch.names) {
    let text = `last change: ${ch.names.join(', ')} -> ${ch.applied}`;
    if (ch.pending) text += ' (on its way)';
    else if (ch.latency_ms !== undefined) text += ` (reached the controller ${fmt(ch.latency_ms, 3)} ms after the server had it` +
      (ch.at_t !== undefined ? `, at t = ${fmt(ch.at_t, 4)} s` : '') + ')';
    if (ch.note) text += ' - ' + ch.note;
    $('change').textContent = text;
    if (pendingChange && !ch.pending && sameValues(ch.values, pendingChange.values)) {
      const ms = performance.now() - pendingChange.at;
      tgStats.lastLatencyMs = ms; tgStats.latencies.push(ms);
      $('change').textContent += `; seen by this page ${fmt(ms, 3)} ms after the slider moved`;
      pendingChange = null;
    }
  }
  if (st.last_result) {
    const r = st.last_result;
    let text = `episode ${r.episode}: f = ${fmt(r.f)}` + (r.failure ? `  failed: ${r.failure}` : '');
    for (const [k, v] of Object.entries(r.values || {})) if (k !== 'f') text += `   ${k} ${fmt(v)}`;
    for (const [g, items] of Object.entries(r.groups || {}))
      text += '\n' + g + ': ' + Object.entries(items).map(([k, v]) => `${k} ${fmt(v)}`).join('   ');
    $('result').textContent = text;
  }
}
function sameValues(a, b) {
  if (!a || !b) return false;
  return Object.keys(b).every((k) => a[k] === b[k]);
}

// Server-Sent Events; polling when the server has no stream to spare (503) or the stream drops.
let polling = false;
function startStream() {
  const es = new EventSource('/api/stream?since=' + lastSample);
  es.addEventListener('update', (e) => {
    const d = JSON.parse(e.data);
    tgStats.events++;
    addSamples(d.samples);
    showStatus(d.status);
    drawPlots();
  });
  es.onerror = () => { es.close(); if (!polling) { polling = true; poll(); } };
}
function poll() {
  Promise.all([api('GET', '/api/status'), api('GET', '/api/series?since=' + lastSample)])
    .then(([st, s]) => { addSamples(s); showStatus(st); drawPlots(); })
    .catch(() => {})
    .finally(() => setTimeout(() => { if (document.hidden) { poll(); return; } polling = false; startStream(); }, 2000));
}

function control(action, extra) {
  return api('POST', '/api/control', Object.assign({ action: action }, extra || {})).then(showStatus).catch((e) => alert(e.message));
}
$('pause').addEventListener('click', () => control(lastStatus && lastStatus.paused ? 'resume' : 'pause'));
$('step').addEventListener('click', () => control('step', { seconds: 0.1 }));
$('reset').addEventListener('click', () => control('reset'));
$('speed').addEventListener('change', () => control('speed', { speed: Number($('speed').value) }));
$('loop').addEventListener('change', () => control('loop', { on: $('loop').checked }));
$('camera-on').addEventListener('change', () => { if (!$('camera-on').checked) $('camera').style.display = 'none'; });

// ---- parameters
function setParams(values) {
  pendingChange = { values: values, at: performance.now() };
  return api('POST', '/api/params', values).then((r) => {
    $('change').textContent = `${r.names.join(', ')}: ${r.applied} (${r.what})`;
    return r;
  }).catch((e) => { pendingChange = null; $('change').textContent = e.message; loadParams(); });
}
function loadParams() {
  return api('GET', '/api/params').then((ps) => { params = ps; renderParams(); fillSweepForm(); });
}
function renderParams() {
  const box = $('params');
  box.innerHTML = '';
  for (const p of params) {
    const row = document.createElement('div');
    row.className = 'param';
    row.title = p.doc || '';
    const name = document.createElement('span');
    name.className = 'name'; name.textContent = p.name;
    const value = document.createElement('span');
    value.className = 'value'; value.textContent = fmt(p.value);
    const badge = document.createElement('span');
    badge.className = 'badge ' + p.applies; badge.textContent = p.applies;
    let input;
    const numeric = (p.type === 'number' || p.type === 'integer') && p.min !== undefined && p.max !== undefined;
    if (numeric) {
      input = document.createElement('input');
      input.type = 'range'; input.min = p.min; input.max = p.max;
      input.step = p.type === 'integer' ? 1 : (p.max - p.min) / 1000;
      input.value = p.value;
      const current = () => (p.type === 'integer' ? Math.round(Number(input.value)) : Number(input.value));
      let lastSent = 0, timer = null;
      input.addEventListener('input', () => {
        value.textContent = fmt(Number(input.value));
        // A live parameter follows the slider while it moves (ten changes a second at most);
        // the others change once, when it is let go.
        if (p.applies !== 'live') return;
        clearTimeout(timer);
        const wait = 100 - (performance.now() - lastSent);
        timer = setTimeout(() => { lastSent = performance.now(); setParams({ [p.name]: current() }); }, Math.max(0, wait));
      });
      input.addEventListener('change', () => {
        clearTimeout(timer);
        const v = current();
        setParams({ [p.name]: v }).then(() => { p.value = v; });
      });
    } else if (p.type === 'boolean') {
      input = document.createElement('input');
      input.type = 'checkbox'; input.checked = p.value;
      input.addEventListener('change', () => setParams({ [p.name]: input.checked }));
    } else if (p.choices) {
      input = document.createElement('select');
      for (const c of p.choices) input.add(new Option(c, c, false, c === p.value));
      input.addEventListener('change', () => setParams({ [p.name]: input.value }));
    } else {
      input = document.createElement('span');
      input.className = 'muted';
      input.textContent = p.type === 'string' ? '(command line only)' : '(no bounds: command line only)';
    }
    input.id = 'param-' + p.name;
    row.append(name, input, value, badge);
    box.append(row);
  }
}

// ---- sweeps
function fillSweepForm() {
  const tunable = params.filter((p) => p.tune);
  for (const k of [0, 1]) {
    const sel = $('sw-name-' + k);
    const keep = sel.value;
    sel.innerHTML = k === 1 ? '<option value="">(one parameter)</option>' : '';
    for (const p of tunable) sel.add(new Option(p.name, p.name));
    if (keep) sel.value = keep;
    else if (k === 0 && tunable.length) sel.value = tunable[0].name;
    fillRange(k);
  }
}
function fillRange(k) {
  const p = params.find((x) => x.name === $('sw-name-' + k).value);
  if (!p) return;
  $('sw-lo-' + k).value = p.min; $('sw-hi-' + k).value = p.max;
}
[0, 1].forEach((k) => $('sw-name-' + k).addEventListener('change', () => fillRange(k)));
$('sweep-form').addEventListener('submit', (e) => {
  e.preventDefault();
  const dims = [];
  for (const k of [0, 1]) {
    const name = $('sw-name-' + k).value;
    if (!name) continue;
    dims.push({ name: name, lo: Number($('sw-lo-' + k).value), hi: Number($('sw-hi-' + k).value), n: Number($('sw-n-' + k).value),
                log: $('sw-log-' + k).checked });
  }
  api('POST', '/api/sweep', { params: dims, threads: Number($('sw-threads').value) })
    .then((r) => { $('sweep-status').textContent = `started ${r.name}: ${r.points} points on ${r.threads} threads`; sweepPoll(); })
    .catch((err) => { $('sweep-status').textContent = err.message; });
});
$('sweep-stop').addEventListener('click', () => api('POST', '/api/sweep/stop').then((r) => { $('sweep-status').textContent = r.note; })
  .catch((err) => { $('sweep-status').textContent = err.message; }));

function levels(d) {
  const out = [];
  for (let i = 0; i < d.n; i++) {
    const u = d.n === 1 ? 0 : i / (d.n - 1);
    out.push(d.log ? d.lo * Math.pow(d.hi / d.lo, u) : d.lo + u * (d.hi - d.lo));
  }
  return out;
}
function nearestIndex(list, v) {
  let best = 0;
  list.forEach((x, i) => { if (Math.abs(x - v) < Math.abs(list[best] - v)) best = i; });
  return best;
}
function colour(f, lo, hi) {
  const u = hi > lo ? (f - lo) / (hi - lo) : 1;
  const r = Math.round(255 * (1 - u)), g = Math.round(80 + 150 * u), b = Math.round(90 + 60 * (1 - u));
  return `rgb(${r},${g},${b})`;
}
let sweepTimer = null;
function sweepPoll() {
  clearTimeout(sweepTimer);
  api('GET', '/api/sweep').then((s) => {
    drawSweep(s);
    if (s.state === 'running' || s.state === 'stopping') sweepTimer = setTimeout(sweepPoll, 500);
  }).catch((e) => { $('sweep-status').textContent = e.message; });
}
function drawSweep(s) {
  if (s.state === 'none') return;
  $('sweep-status').textContent = `${s.name}: ${s.state}, ${s.done} of ${s.points} points, ${fmt(s.wall_s, 3)} s` +
    (s.error ? '  error: ' + s.error : '') + (s.note ? '  ' + s.note : '');
  $('sweep-status').classList.toggle('error', s.state === 'failed');
  const dims = s.params;
  const fs = s.results.map((r) => r.f).filter((f) => typeof f === 'number');
  const lo = Math.min(...fs), hi = Math.max(...fs);
  const grid = $('sweep-grid');
  grid.innerHTML = '';
  if (dims.length === 2) {
    $('sweep-line').style.display = 'none';
    const a = levels(dims[0]), b = levels(dims[1]);
    grid.style.gridTemplateColumns = `70px repeat(${b.length}, 56px)`;
    const cells = {};
    for (const r of s.results) cells[nearestIndex(a, r.params[dims[0].name]) + ',' + nearestIndex(b, r.params[dims[1].name])] = r;
    const corner = document.createElement('div');
    corner.className = 'axis'; corner.textContent = `${dims[0].name} \\ ${dims[1].name}`;
    grid.append(corner);
    for (const v of b) { const h = document.createElement('div'); h.className = 'axis'; h.textContent = fmt(v, 3); grid.append(h); }
    a.forEach((va, i) => {
      const h = document.createElement('div'); h.className = 'axis'; h.textContent = fmt(va, 3); grid.append(h);
      b.forEach((vb, j) => {
        const cell = document.createElement('div');
        cell.className = 'cell';
        const r = cells[i + ',' + j];
        if (r) {
          cell.classList.add('done');
          cell.textContent = r.failure ? 'failed' : fmt(r.f, 3);
          cell.title = r.failure || `f = ${r.f}`;
          if (!r.failure) cell.style.background = colour(r.f, lo, hi);
          cell.addEventListener('click', () => loadPoint(r.params, dims));
        }
        grid.append(cell);
      });
    });
  } else {
    const a = levels(dims[0]);
    grid.style.gridTemplateColumns = `repeat(${a.length}, 56px)`;
    const byIndex = {};
    for (const r of s.results) byIndex[nearestIndex(a, r.params[dims[0].name])] = r;
    a.forEach((v, i) => {
      const cell = document.createElement('div');
      cell.className = 'cell';
      const r = byIndex[i];
      cell.textContent = fmt(v, 3);
      if (r) {
        cell.classList.add('done');
        cell.title = r.failure || `f = ${r.f}`;
        if (!r.failure) cell.style.background = colour(r.f, lo, hi);
        cell.addEventListener('click', () => loadPoint(r.params, dims));
      }
      grid.append(cell);
    });
    const c = $('sweep-line'), g = c.getContext('2d');
    c.style.display = 'block';
    g.clearRect(0, 0, c.width, c.height);
    const pts = s.results.filter((r) => typeof r.f === 'number').map((r) => [r.params[dims[0].name], r.f]).sort((p, q) => p[0] - q[0]);
    g.fillStyle = '#333'; g.font = '11px sans-serif'; g.fillText(`f against ${dims[0].name}`, 6, 12);
    if (pts.length >= 1) {
      const x0 = dims[0].lo, x1 = dims[0].hi > dims[0].lo ? dims[0].hi : dims[0].lo + 1;
      const ylo = Math.min(0, lo), yhi = Math.max(hi, ylo + 1e-6);
      const X = (x) => 40 + (c.width - 50) * (x - x0) / (x1 - x0), Y = (y) => c.height - 20 - (c.height - 40) * (y - ylo) / (yhi - ylo);
      g.strokeStyle = '#1565c0'; g.beginPath();
      pts.forEach((p, k) => { if (k) g.lineTo(X(p[0]), Y(p[1])); else g.moveTo(X(p[0]), Y(p[1])); });
      g.stroke();
      pts.forEach((p) => { g.fillStyle = '#1565c0'; g.fillRect(X(p[0]) - 2, Y(p[1]) - 2, 4, 4); });
      g.fillStyle = '#555'; g.fillText(fmt(yhi, 3), 2, 24); g.fillText(fmt(ylo, 3), 2, c.height - 20);
    }
  }
}
function loadPoint(p, dims) {
  const values = {};
  for (const d of dims) values[d.name] = p[d.name];
  // To the Live tab once the change is answered, unless the user has gone to another tab since.
  setParams(values).then(() => {
    loadParams();
    if ($('sweep').classList.contains('active')) showTab('live');
  });
}

// ---- run folders
function loadRuns() {
  api('GET', '/api/runs').then((r) => {
    for (const id of ['run-a', 'run-b']) {
      const sel = $(id), keep = sel.value;
      sel.innerHTML = '<option value="">(none)</option>';
      for (const run of r.runs) sel.add(new Option(run.name + (run.report ? '  (report)' : ''), run.name));
      if (keep) sel.value = keep;
    }
  });
}
$('runs-refresh').addEventListener('click', loadRuns);
for (const [sel, pane] of [['run-a', 'run-pane-a'], ['run-b', 'run-pane-b']])
  $(sel).addEventListener('change', () => showRun($(sel).value, $(pane)));

function fileUrl(run, rel) { return '/api/runs/' + encodeURIComponent(run) + '/files/' + rel.split('/').map(encodeURIComponent).join('/'); }
function flatten(obj, prefix, out, depth) {
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? prefix + '.' + k : k;
    if (v !== null && typeof v === 'object' && !Array.isArray(v) && depth < 4) flatten(v, key, out, depth + 1);
    else if (typeof v === 'number' || typeof v === 'boolean' || (typeof v === 'string' && v.length < 80)) out.push([key, v]);
  }
  return out;
}
function showRun(name, pane) {
  pane.innerHTML = '';
  if (!name) return;
  api('GET', '/api/runs/' + encodeURIComponent(name)).then((r) => {
    let html = `<h3>${escapeHtml(name)}</h3>`;
    if (r.report_md) html += '<div class="report">' + markdown(r.report_md, name) + '</div>';
    // The plots the report does not show already (all of them without a report), at most 12.
    const pngs = r.files.filter((f) => f.endsWith('.png') && !(r.report_md || '').includes(f)).slice(0, 12);
    if (pngs.length) html += '<h4>plots</h4>';
    for (const f of pngs) html += `<figure><img src="${fileUrl(name, f)}" alt="${escapeHtml(f)}"><figcaption>${escapeHtml(f)}</figcaption></figure>`;
    if (r.metrics) {
      const rows = flatten(r.metrics, '', [], 0).slice(0, 300);
      html += '<h4>metrics.json</h4><table>' + rows.map(([k, v]) => `<tr><td>${escapeHtml(k)}</td><td>${escapeHtml(fmt(v))}</td></tr>`).join('') + '</table>';
    }
    html += '<h4>files</h4><ul>' + r.files.map((f) => `<li><a href="${fileUrl(name, f)}" target="_blank">${escapeHtml(f)}</a></li>`).join('') + '</ul>';
    pane.innerHTML = html;
  }).catch((e) => { pane.innerHTML = `<p class="error">${escapeHtml(e.message)}</p>`; });
}

// A small Markdown renderer for report.md: headings, paragraphs, lists, tables, code, emphasis,
// links and images (paths relative to the run folder).
function inline(text, run) {
  let s = escapeHtml(text);
  s = s.replace(/`([^`]+)`/g, '<code>$1</code>');
  s = s.replace(/!\[([^\]]*)\]\(([^)\s]+)\)/g, (m, alt, src) =>
    /^[A-Za-z0-9._\/-]+$/.test(src) && !src.includes('..') ? `<img alt="${alt}" src="${fileUrl(run, src.replace(/^\.\//, ''))}">` : alt);
  s = s.replace(/\[([^\]]+)\]\(([^)\s]+)\)/g, (m, label, href) =>
    /^https?:/.test(href) ? `<a href="${href}">${label}</a>` : (/^[A-Za-z0-9._\/-]+$/.test(href) && !href.includes('..') ? `<a href="${fileUrl(run, href)}">${label}</a>` : label));
  s = s.replace(/\*\*([^*]+)\*\*/g, '<strong>$1</strong>').replace(/(^|[^*])\*([^*]+)\*/g, '$1<em>$2</em>');
  return s;
}
function markdown(md, run) {
  const lines = md.split('\n');
  let html = '', i = 0;
  while (i < lines.length) {
    const line = lines[i];
    if (line.startsWith('```')) {
      const code = [];
      for (i++; i < lines.length && !lines[i].startsWith('```'); i++) code.push(lines[i]);
      i++;
      html += '<pre>' + escapeHtml(code.join('\n')) + '</pre>';
    } else if (/^#{1,6} /.test(line)) {
      const n = line.indexOf(' ');
      html += `<h${Math.min(n + 2, 6)}>${inline(line.slice(n + 1), run)}</h${Math.min(n + 2, 6)}>`;
      i++;
    } else if (/^\s*\|/.test(line)) {
      const rows = [];
      for (; i < lines.length && /^\s*\|/.test(lines[i]); i++) rows.push(lines[i]);
      html += '<table>';
      rows.forEach((r, k) => {
        if (/^\s*\|[\s:|-]+\|\s*$/.test(r)) return;
        const cells = r.trim().replace(/^\||\|$/g, '').split('|');
        html += '<tr>' + cells.map((c) => (k === 0 ? '<th>' : '<td>') + inline(c.trim(), run) + (k === 0 ? '</th>' : '</td>')).join('') + '</tr>';
      });
      html += '</table>';
    } else if (/^\s*([-*]|\d+\.) /.test(line)) {
      html += '<ul>';
      for (; i < lines.length && /^\s*([-*]|\d+\.) /.test(lines[i]); i++) html += '<li>' + inline(lines[i].replace(/^\s*([-*]|\d+\.) /, ''), run) + '</li>';
      html += '</ul>';
    } else if (line.trim() === '') {
      i++;
    } else {
      const para = [];
      for (; i < lines.length && lines[i].trim() !== '' && !/^(#{1,6} |```|\s*\||\s*([-*]|\d+\.) )/.test(lines[i]); i++) para.push(lines[i]);
      html += '<p>' + inline(para.join(' '), run) + '</p>';
    }
  }
  return html;
}

// ---- start
$('link').textContent = location.host;
loadParams();
api('GET', '/api/status').then(showStatus).catch(() => {});
api('GET', '/api/sweep').then(drawSweep).catch(() => {});
startStream();
