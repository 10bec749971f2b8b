// The rcnav web page: pick an environment or an experiment preset, submit it as a job, watch its
// progress and plot the result with plotly.js (the environment's walls and objects, real and
// predicted / generated trajectories, the result's curves, the metrics table).
/* global Plotly */

const $ = (id) => document.getElementById(id);
const state = { environments: {}, poll: null };

function token() { return $('token').value.trim(); }

async function api(path, options = {}) {
  const headers = { ...(options.headers || {}) };
  if (token()) headers.Authorization = `Bearer ${token()}`;
  if (options.body) headers['Content-Type'] = 'application/json';
  const res = await fetch(path, { ...options, headers });
  const text = await res.text();
  let body = null;
  try { body = text ? JSON.parse(text) : null; } catch { body = { raw: text }; }
  if (!res.ok) {
    const e = body && body.error ? body.error : { code: String(res.status), message: text, field: '' };
    const err = new Error(`${res.status} ${e.code}: ${e.field ? e.field + ': ' : ''}${e.message}`);
    err.status = res.status;
    throw err;
  }
  return body;
}

function option(select, value, label) {
  const o = document.createElement('option');
  o.value = value;
  o.textContent = label;
  select.appendChild(o);
}

async function loadLists() {
  try {
    const envs = await api('/v1/environments');
    $('env-select').innerHTML = '';
    for (const e of envs.items) option($('env-select'), e.name, `${e.name} — ${e.description || e.protocol || ''}`);
    const exps = await api('/v1/experiments');
    $('exp-select').innerHTML = '';
    for (const e of exps.items) option($('exp-select'), e.name, `${e.name} (${e.kind}, ${e.runs} runs)`);
    $('experiment-submit').disabled = exps.items.length === 0;
    if (exps.items.length === 0) option($('exp-select'), '', '(no presets)');
    await loadHistory();
  } catch (err) {
    showError(err);
  }
}

async function environment(name) {
  if (!name) return null;
  if (!state.environments[name]) {
    try { state.environments[name] = await api(`/v1/environments/${encodeURIComponent(name)}`); } catch { return null; }
  }
  return state.environments[name];
}

function showError(err) {
  $('error').hidden = false;
  $('error').textContent = String(err.message || err);
}

function setStatus(job) {
  $('job-id').textContent = job.id;
  const p = job.progress || {};
  $('status').dataset.state = job.state;
  $('status').textContent = `${job.kind}: ${job.state}${p.stage ? ' — ' + p.stage : ''}`;
  $('progress').value = job.state === 'succeeded' ? 1 : (p.fraction || 0);
  if (job.error) showError({ message: `${job.error.code}: ${job.error.field ? job.error.field + ': ' : ''}${job.error.message}` });
}

async function submit(body) {
  $('error').hidden = true;
  clearPlots();
  try {
    const job = await api('/v1/jobs', { method: 'POST', body: JSON.stringify(body) });
    setStatus(job);
    watch(job.id);
  } catch (err) {
    showError(err);
  }
}

function watch(id) {
  if (state.poll) clearTimeout(state.poll);
  const tick = async () => {
    try {
      const job = await api(`/v1/jobs/${id}`);
      setStatus(job);
      if (job.state === 'queued' || job.state === 'running') {
        state.poll = setTimeout(tick, 300);
        return;
      }
      await loadHistory();
      if (job.state === 'succeeded') await render(await api(`/v1/jobs/${id}/result`), job);
    } catch (err) {
      showError(err);
    }
  };
  tick();
}

async function loadHistory() {
  const list = await api('/v1/jobs?limit=15');
  const tbody = $('jobs').querySelector('tbody');
  tbody.innerHTML = '';
  for (const j of list.items) {
    const tr = document.createElement('tr');
    for (const v of [j.id, j.kind, j.state, new Date(j.timings.created_at * 1000).toLocaleString()]) {
      const td = document.createElement('td');
      td.textContent = v;
      tr.appendChild(td);
    }
    tr.addEventListener('click', () => { $('error').hidden = true; clearPlots(); setStatus(j); watch(j.id); });
    tbody.appendChild(tr);
  }
}

// ---- plots --------------------------------------------------------------------------------------

function clearPlots() {
  Plotly.purge($('map-plot'));
  $('map-plot').dataset.traces = '0';
  $('plots').innerHTML = '';
  $('metrics').querySelector('tbody').innerHTML = '';
}

const isNumArray = (v) => Array.isArray(v) && v.length > 0 && v.every((x) => typeof x === 'number' || x === null);
const isXY = (v) => v && typeof v === 'object' && isNumArray(v.x) && isNumArray(v.y);

function hsl(hue, light = 45) { return `hsl(${hue}, 70%, ${light}%)`; }

// walls as one trace (segments separated by nulls), objects as shapes
function environmentTraces(env) {
  const x = [], y = [];
  for (const w of env.walls) { x.push(w.x0, w.x1, null); y.push(w.y0, w.y1, null); }
  const traces = [{ x, y, mode: 'lines', name: 'walls', line: { color: '#444', width: 2 }, hoverinfo: 'skip' }];
  const shapes = env.objects.map((o) => (o.shape === 'circle'
    ? { type: 'circle', x0: o.cx - o.r, x1: o.cx + o.r, y0: o.cy - o.r, y1: o.cy + o.r, line: { color: hsl(o.hue) }, fillcolor: hsl(o.hue, 75), opacity: 0.7 }
    : { type: 'rect', x0: o.x0, x1: o.x1, y0: o.y0, y1: o.y1, line: { color: hsl(o.hue) }, fillcolor: hsl(o.hue, 75), opacity: 0.7 }));
  if (env.locations.length) {
    traces.push({ x: env.locations.map((l) => l.x), y: env.locations.map((l) => l.y), text: env.locations.map((l) => String(l.id)),
      mode: 'markers+text', textposition: 'top center', name: 'locations', marker: { size: 5, color: '#888' } });
  }
  return { traces, shapes };
}

function plot(div, traces, layout) {
  Plotly.newPlot(div, traces, { margin: { l: 50, r: 20, t: 40, b: 40 }, legend: { orientation: 'h' }, ...layout },
    { responsive: true, displaylogo: false });
  div.dataset.traces = String(traces.length);
}

function newPlotDiv(name) {
  const div = document.createElement('div');
  div.className = 'plot';
  div.dataset.name = name;
  $('plots').appendChild(div);
  return div;
}

// every {x, y} pair in an arrays value, with a label
function xySeries(value, label) {
  if (isXY(value)) return [{ label, x: value.x, y: value.y }];
  if (Array.isArray(value)) return value.flatMap((v, i) => xySeries(v, v && (v.label || v.name) ? String(v.label || v.name) : `${label} ${i}`));
  if (value && typeof value === 'object') return Object.entries(value).flatMap(([k, v]) => xySeries(v, k));
  return [];
}

async function render(result, job) {
  const arrays = result.arrays || {};
  // the map: environment + trajectories
  let env = null;
  if (result.environment && typeof result.environment === 'object') env = result.environment;
  else if (typeof result.environment === 'string') env = await environment(result.environment);
  else if (result.config && typeof result.config.environment === 'string') env = await environment(result.config.environment);
  const mapTraces = [];
  let shapes = [];
  if (env) {
    const e = environmentTraces(env);
    mapTraces.push(...e.traces);
    shapes = e.shapes;
  }
  const used = new Set();
  if (arrays.trajectories) {
    for (const s of xySeries(arrays.trajectories, 'robot')) mapTraces.push({ x: s.x, y: s.y, mode: 'lines', name: `real path (${s.label})`, line: { width: 1.5 } });
    used.add('trajectories');
  }
  if (arrays.path) {
    for (const [k, v] of Object.entries(arrays.path)) {
      if (isXY(v)) mapTraces.push({ x: v.x, y: v.y, mode: 'lines', name: `${k} path`, line: { width: k === 'real' ? 2 : 1.5, dash: k === 'real' ? 'solid' : 'dot' } });
    }
    used.add('path');
  }
  // experiment arrays of points inside the environment (tracks, paths, maps) go on the map too
  const inside = (s) => {
    if (!env) return /track|traj|path|map|location/i.test(s.label);
    const b = env.bounds, mx = 0.1 * (b.x_max - b.x_min), my = 0.1 * (b.y_max - b.y_min);
    const ok = (a, lo, hi) => a.every((v) => v === null || (v >= lo && v <= hi));
    return ok(s.x, b.x_min - mx, b.x_max + mx) && ok(s.y, b.y_min - my, b.y_max + my);
  };
  for (const [k, v] of Object.entries(arrays)) {
    if (used.has(k)) continue;
    const series = xySeries(v, k);
    // maps (point clouds, generated ones may stray outside) always; other x-y data when it lies inside
    if (!series.length || !(/map|location/i.test(k) || series.every(inside))) continue;
    for (const s of series) {
      const points = /map|location/i.test(k);
      mapTraces.push({ x: s.x, y: s.y, mode: points ? 'markers' : 'lines', marker: { size: 3 }, opacity: points ? 0.6 : 1,
        name: s.label === k ? k : `${k}: ${s.label}` });
    }
    used.add(k);
  }
  if (mapTraces.length) {
    plot($('map-plot'), mapTraces, { title: { text: env ? `environment ${env.name}` : 'map' }, shapes,
      height: 640,
      xaxis: { title: { text: 'x (d.u.)' }, constrain: 'domain' }, yaxis: { title: { text: 'y (d.u.)' }, scaleanchor: 'x', scaleratio: 1, constrain: 'domain' } });
  }
  // everything else: curves ({x, y}) and time series (named numeric arrays)
  for (const [k, v] of Object.entries(arrays)) {
    if (used.has(k)) continue;
    let traces = xySeries(v, k).map((s) => ({ x: s.x, y: s.y, mode: 'lines+markers', name: s.label, marker: { size: 4 } }));
    if (!traces.length && v && typeof v === 'object' && !Array.isArray(v)) {
      traces = Object.entries(v).filter(([, a]) => isNumArray(a)).map(([name, a]) => ({ y: a, mode: 'lines', name }));
    }
    if (!traces.length && isNumArray(v)) traces = [{ y: v, mode: 'lines', name: k }];
    if (!traces.length) continue;
    plot(newPlotDiv(k), traces, { title: { text: k }, xaxis: { title: { text: 'step' } } });
  }
  renderMetrics(job.metrics || result.metrics || {});
}

function renderMetrics(metrics) {
  const tbody = $('metrics').querySelector('tbody');
  tbody.innerHTML = '';
  const fmt = (v) => (typeof v === 'number' ? (Number.isInteger(v) ? String(v) : v.toPrecision(4)) : JSON.stringify(v));
  const walk = (obj, prefix) => {
    for (const [k, v] of Object.entries(obj)) {
      const name = prefix ? `${prefix}.${k}` : k;
      let text = null;
      if (v && typeof v === 'object' && !Array.isArray(v) && typeof v.mean === 'number') {
        text = `${fmt(v.mean)} ± ${fmt(v.std || 0)} (n=${v.n})`;
      } else if (v && typeof v === 'object' && !Array.isArray(v)) {
        walk(v, name);
        continue;
      } else {
        text = fmt(v);
      }
      const tr = document.createElement('tr');
      tr.innerHTML = '<td></td><td></td>';
      tr.children[0].textContent = name;
      tr.children[1].textContent = text;
      tbody.appendChild(tr);
    }
  };
  walk(metrics, '');
}

// ---- forms --------------------------------------------------------------------------------------

$('simulate-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  submit({ kind: 'simulate', environment: $('env-select').value, steps: Number($('sim-steps').value),
    seed: Number($('sim-seed').value), robots: Number($('sim-robots').value) });
});

$('experiment-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  const body = { kind: 'experiment', preset: $('exp-select').value };
  if ($('exp-runs').value) body.runs = Number($('exp-runs').value);
  submit(body);
});

$('token').value = localStorage.getItem('rcnav-token') || '';
$('token').addEventListener('change', () => { localStorage.setItem('rcnav-token', token()); loadLists(); });

loadLists();
