// The rcnav web page: pick an environment or an experiment preset, submit it as a job, watch its
// progress and plot the result with plotly.js (the environment's walls and objects, real and
// predicted / generated trajectories, the result's curves, the metrics table).
/* global Plotly */

const $ = (id) => document.getElementById(id);
const state = { environments: {}, poll: null, historyOffset: 0 };
const kHistoryPage = 50;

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
  $('error').hidden = true;  // an error from before (e.g. a 401 before the token was typed) is stale now
  try {
    const envs = await api('/v1/environments');
    $('env-select').innerHTML = '';
    for (const e of envs.items) option($('env-select'), e.name, `${e.name} — ${e.description || e.protocol || ''}`);
    const exps = await api('/v1/experiments');
    $('exp-select').innerHTML = '';
    for (const e of exps.items) option($('exp-select'), e.name, `${e.name} (${e.kind}, ${e.runs} runs)`);
    $('experiment-submit').disabled = exps.items.length === 0;
    if (exps.items.length === 0) option($('exp-select'), '', '(no presets)');
    await loadDatasets();
    await loadHistory();
  } catch (err) {
    showError(err);
  }
}

// the datasets a train job can use, newest first: uploads and tasks by name, simulations by environment
async function loadDatasets(select) {
  const list = await api('/v1/datasets?limit=100');
  $('train-dataset').innerHTML = '';
  for (const d of list.items) {
    const m = d.meta || {};
    const what = m.kind === 'table' ? `${m.name || 'table'}: ${(m.columns || []).slice(0, 6).join(', ')}` : `${m.environment} simulation`;
    option($('train-dataset'), d.id, `${d.id} (${what}, ${m.rows || m.steps} rows)`);
  }
  if (select) $('train-dataset').value = select;
  $('train-submit').disabled = list.items.length === 0;
}

// a file body: the browser sends it as it is (CSV as text/csv, .npy/.npz as octet-stream)
async function upload(path, file) {
  const headers = { 'Content-Type': /\.csv$/i.test(file.name) ? 'text/csv' : 'application/octet-stream' };
  if (token()) headers.Authorization = `Bearer ${token()}`;
  const res = await fetch(path, { method: 'POST', headers, body: file });
  const body = await res.json();
  if (!res.ok) {
    const e = body.error || {};
    throw new Error(`${res.status} ${e.code}: ${e.field ? e.field + ': ' : ''}${e.message}`);
  }
  return body;
}

async function datasetStored(d) {
  const m = d.meta;
  $('dataset-status').textContent = `${d.id}: ${m.rows} rows, columns ${m.columns.join(', ')}` +
    (d.created ? '' : ' (already stored)');
  $('dataset-status').dataset.id = d.id;
  await loadDatasets(d.id);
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

async function loadHistory(more = false) {
  state.historyOffset = more ? (state.historyOffset || 0) + kHistoryPage : 0;
  const list = await api(`/v1/jobs?limit=${kHistoryPage}&offset=${state.historyOffset}`);
  const tbody = $('jobs').querySelector('tbody');
  if (!more) tbody.innerHTML = '';
  for (const j of list.items) {
    const tr = document.createElement('tr');
    tr.dataset.id = j.id;
    for (const v of [j.id, j.kind, j.subject || '', j.state, new Date(j.timings.created_at * 1000).toLocaleString()]) {
      const td = document.createElement('td');
      td.textContent = v;
      tr.appendChild(td);
    }
    tr.addEventListener('click', () => { $('error').hidden = true; clearPlots(); setStatus(j); watch(j.id); });
    tbody.appendChild(tr);
  }
  const shown = tbody.children.length;
  $('jobs-count').textContent = `${shown} of ${list.total} jobs`;
  $('jobs-more').hidden = list.next_offset === null || list.next_offset === undefined;
}

// ---- plots --------------------------------------------------------------------------------------

function clearPlots() {
  Plotly.purge($('map-plot'));
  $('map-plot').dataset.traces = '0';
  $('map-plot').hidden = true;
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

// every {x, y} pair in an arrays value, with a label (and the pair's own axis hints: x_label,
// y_label, log_x, log_y)
function xySeries(value, label) {
  if (isXY(value)) return [{ label, x: value.x, y: value.y, hints: value }];
  if (Array.isArray(value)) return value.flatMap((v, i) => xySeries(v, v && (v.label || v.name) ? String(v.label || v.name) : `${label} ${i}`));
  if (value && typeof value === 'object') return Object.entries(value).flatMap(([k, v]) => xySeries(v, k));
  return [];
}

// a few points (targets, goals, locations) are markers: a line through them would cross the walls
const isPointSet = (label, s) => /target|goal|cross|location/i.test(label) || (s && s.x.length <= 12);

// Channel series: {role: {channel: [numbers]}} (evaluate: desired / predicted; dream: real /
// generated; localisation: true / predicted) and {role_channel: [numbers]} (the map's sensors:
// desired_8 / predicted_8) as [{role, channel, values}], so that each channel's roles share one
// plot and one y axis.
const kRoles = ['desired', 'real', 'true', 'predicted', 'generated'];
function channelSeries(key, value) {
  if (!value || typeof value !== 'object' || Array.isArray(value) || isXY(value)) return [];
  const entries = Object.entries(value).filter(([, a]) => isNumArray(a));
  if (!entries.length || entries.length !== Object.keys(value).length) return [];
  return entries.map(([k, a]) => {
    const m = /^([a-z]+)_(.+)$/.exec(k);
    if (m && kRoles.includes(m[1])) return { role: m[1], channel: `${key} ${m[2]}`, values: a };
    return { role: key.replace(/_outputs$/, ''), channel: k, values: a };
  });
}

// curves against a parameter: arrays holding a numeric `k` and series of its length (faulty
// sensors: NMSE against the number of broken sensors); name_std is the error bar of name_mean
function parameterCurves(arrays) {
  const k = arrays.k;
  if (!isNumArray(k)) return null;
  const keys = Object.keys(arrays).filter((n) => n !== 'k' && isNumArray(arrays[n]) && arrays[n].length === k.length);
  const traces = keys.filter((n) => !/_std$/.test(n)).map((n) => {
    const std = arrays[n.replace(/_mean$/, '_std')];
    const t = { x: k, y: arrays[n], mode: 'lines+markers', name: n.replace(/_mean$/, ''), marker: { size: 5 } };
    if (/one_step/.test(n)) t.line = { dash: 'dash' };
    if (/_mean$/.test(n) && isNumArray(std)) t.error_y = { type: 'data', array: std, visible: true, thickness: 1 };
    return t;
  });
  return traces.length ? { traces, keys: ['k', ...keys] } : null;
}

function axisTitle(text, log) { return { title: { text }, ...(log ? { type: 'log' } : {}) }; }

async function render(result, job) {
  const arrays = result.arrays || {};
  // the map: environment + trajectories
  let env = null;
  if (result.environment && typeof result.environment === 'object') env = result.environment;
  else if (typeof result.environment === 'string') env = await environment(result.environment);
  else if (result.config && typeof result.config.environment === 'string') env = await environment(result.config.environment);
  else if (result.model_meta && typeof result.model_meta.environment === 'string' && Object.keys(arrays).some((k) => /path|traj|map/.test(k))) {
    env = await environment(result.model_meta.environment);
  }
  const mapTraces = [];
  let shapes = [];
  if (env) {
    const e = environmentTraces(env);
    mapTraces.push(...e.traces);
    shapes = e.shapes;
  }
  const envTraces = mapTraces.length;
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
    if (!series.length || series.some((s) => s.hints.x_label) || !(/map|location/i.test(k) || series.every(inside))) continue;
    for (const s of series) {
      const cloud = /map|location/i.test(k);
      const points = !cloud && isPointSet(k, s);
      mapTraces.push({ x: s.x, y: s.y, mode: cloud || points ? 'markers' : 'lines',
        marker: points ? { size: 10, symbol: 'x' } : { size: 3 }, opacity: cloud ? 0.6 : 1,
        name: s.label === k ? k : `${k}: ${s.label}` });
    }
    used.add(k);
  }
  // the map, when something is drawn in the environment
  if (mapTraces.length > envTraces) {
    $('map-plot').hidden = false;
    plot($('map-plot'), mapTraces, { title: { text: env ? `environment ${env.name}` : 'map' }, shapes,
      height: 640,
      xaxis: { title: { text: 'x (d.u.)' }, constrain: 'domain' }, yaxis: { title: { text: 'y (d.u.)' }, scaleanchor: 'x', scaleratio: 1, constrain: 'domain' } });
  }
  // curves against a parameter (k broken sensors)
  const curves = parameterCurves(arrays);
  if (curves) {
    plot(newPlotDiv('k'), curves.traces, { title: { text: 'test NMSE against the number of broken sensors k' },
      xaxis: axisTitle('broken distance sensors k'), yaxis: axisTitle('NMSE (log)', true) });
    for (const n of curves.keys) used.add(n);
  }
  // channel series: each channel's roles (desired vs predicted, real vs generated) in one plot
  const stepAxis = isNumArray(arrays.test_step) ? arrays.test_step : null;
  const byChannel = new Map();
  for (const [k, v] of Object.entries(arrays)) {
    if (used.has(k)) continue;
    const cs = channelSeries(k, v);
    if (!cs.length) continue;
    for (const c of cs) {
      if (!byChannel.has(c.channel)) byChannel.set(c.channel, []);
      byChannel.get(c.channel).push(c);
    }
    used.add(k);
  }
  if (stepAxis && byChannel.size) used.add('test_step');
  for (const [channel, series] of byChannel) {
    const traces = series.map((c) => {
      const x = stepAxis && stepAxis.length === c.values.length ? stepAxis : c.values.map((_, i) => i);
      return { x, y: c.values, mode: 'lines', name: c.role,
        line: { width: 1.5, dash: ['predicted', 'generated'].includes(c.role) ? 'dot' : 'solid' } };
    });
    plot(newPlotDiv(channel), traces, { title: { text: channel }, xaxis: axisTitle(stepAxis ? 'test step' : 'step') });
  }
  // plain numeric series of one length share a plot (pose_error and mean_pose_error)
  const byLength = new Map();
  for (const [k, v] of Object.entries(arrays)) {
    if (used.has(k) || !isNumArray(v)) continue;
    if (!byLength.has(v.length)) byLength.set(v.length, []);
    byLength.get(v.length).push(k);
    used.add(k);
  }
  for (const names of byLength.values()) {
    plot(newPlotDiv(names.join(', ')), names.map((n) => ({ y: arrays[n], mode: 'lines', name: n })),
      { title: { text: names.join(', ') }, xaxis: axisTitle('step') });
  }
  // everything else: curves ({x, y}, with their own axis hints)
  for (const [k, v] of Object.entries(arrays)) {
    if (used.has(k)) continue;
    const series = xySeries(v, k);
    const traces = series.map((s) => ({ x: s.x, y: s.y, mode: isPointSet(s.label, null) ? 'markers' : 'lines+markers', name: s.label, marker: { size: 4 } }));
    const hints = series.length ? series[0].hints : {};
    if (!traces.length) continue;
    // a chosen point of the curve (the λ the validation picked)
    if (series.length === 1 && typeof hints.chosen === 'number') {
      const i = series[0].x.indexOf(hints.chosen);
      if (i >= 0) traces.push({ x: [hints.chosen], y: [series[0].y[i]], mode: 'markers', name: `chosen: ${fmt(hints.chosen)}`, marker: { size: 12, symbol: 'circle-open' } });
    }
    plot(newPlotDiv(k), traces, { title: { text: hints.title || k },
      xaxis: axisTitle(hints.x_label || 'step', hints.log_x), yaxis: axisTitle(hints.y_label || '', hints.log_y) });
  }
  renderMetrics(job.metrics || result.metrics || {});
}

// numbers to 4 significant digits, integers as they are, null as a dash
const fmt = (v) => {
  if (v === null || v === undefined) return '—';
  if (typeof v === 'number') return Number.isInteger(v) ? String(v) : v.toPrecision(4);
  if (typeof v === 'boolean' || typeof v === 'string') return String(v);
  if (Array.isArray(v) && v.length === 0) return 'none';
  if (Array.isArray(v) && v.every((x) => typeof x !== 'object' || x === null)) {
    const head = v.slice(0, 8).map(fmt).join(', ');
    return v.length > 8 ? `${head}, … (${v.length} values)` : head;
  }
  return null;  // not a scalar: the caller lays it out
};
// a summary statistic {mean, std[, n, min, max]}: "mean ± std (n = …, min … max …)"
const isSummary = (v) => v && typeof v === 'object' && !Array.isArray(v) && typeof v.mean === 'number';
function summaryText(v) {
  let t = typeof v.std === 'number' ? `${fmt(v.mean)} ± ${fmt(v.std)}` : fmt(v.mean);
  const extra = [];
  if (typeof v.n === 'number') extra.push(`n = ${v.n}`);
  if (typeof v.min === 'number' && typeof v.max === 'number' && v.n !== 1) extra.push(`${fmt(v.min)} … ${fmt(v.max)}`);
  if (v.non_finite) extra.push(`${v.non_finite} not finite`);
  return extra.length ? `${t} (${extra.join(', ')})` : t;
}

// rows of objects (a curve: one row per k) as a small table: one column per leaf
function rowsTable(rows) {
  const flat = rows.map((r) => {
    const o = {};
    const walk = (v, p) => {
      if (isSummary(v)) o[p] = summaryText(v);
      else if (v && typeof v === 'object' && !Array.isArray(v)) for (const [k, x] of Object.entries(v)) walk(x, p ? `${p}.${k}` : k);
      else o[p] = fmt(v) ?? '';
    };
    walk(r, '');
    return o;
  });
  const cols = [...new Set(flat.flatMap((o) => Object.keys(o)))];
  const table = document.createElement('table');
  table.className = 'rows';
  const head = table.createTHead().insertRow();
  for (const c of cols) { const th = document.createElement('th'); th.textContent = c; head.appendChild(th); }
  const body = table.createTBody();
  for (const o of flat) {
    const tr = body.insertRow();
    for (const c of cols) tr.insertCell().textContent = o[c] ?? '';
  }
  return table;
}

function renderMetrics(metrics) {
  const tbody = $('metrics').querySelector('tbody');
  tbody.innerHTML = '';
  const row = (name, content) => {
    const tr = tbody.insertRow();
    tr.insertCell().textContent = name;
    const td = tr.insertCell();
    if (typeof content === 'string') td.textContent = content;
    else td.appendChild(content);
  };
  const walk = (obj, prefix) => {
    for (const [k, v] of Object.entries(obj)) {
      const name = prefix ? `${prefix}.${k}` : k;
      if (isSummary(v)) row(name, summaryText(v));
      else if (Array.isArray(v) && v.length && v.every((x) => x && typeof x === 'object' && !Array.isArray(x))) row(name, rowsTable(v));
      else if (v && typeof v === 'object' && !Array.isArray(v)) walk(v, name);
      else row(name, fmt(v) ?? JSON.stringify(v));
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

$('dataset-form').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  $('error').hidden = true;
  const file = $('ds-file').files[0];
  if (!file) { showError({ message: 'choose a CSV, .npy or .npz file first' }); return; }
  const q = new URLSearchParams();
  if ($('ds-inputs').value.trim()) q.set('inputs', $('ds-inputs').value.trim());
  if ($('ds-outputs').value.trim()) q.set('outputs', $('ds-outputs').value.trim());
  q.set('name', file.name);
  try { await datasetStored(await upload(`/v1/datasets?${q}`, file)); } catch (err) { showError(err); }
});

$('task-submit').addEventListener('click', async () => {
  $('error').hidden = true;
  try {
    await datasetStored(await api('/v1/datasets/tasks', { method: 'POST',
      body: JSON.stringify({ task: $('task-select').value, length: Number($('task-length').value) }) }));
  } catch (err) { showError(err); }
});

$('train-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  const body = { kind: 'train', dataset: $('train-dataset').value,
    reservoir: { size: Number($('train-size').value), leak_rate: Number($('train-leak').value), feedback: $('train-feedback').checked } };
  const names = (id) => $(id).value.split(',').map((s) => s.trim()).filter((s) => s);
  if ($('train-inputs').value.trim()) body.inputs = $('train-inputs').value.trim() === '-' ? [] : names('train-inputs');
  if ($('train-outputs').value.trim()) body.outputs = names('train-outputs');
  submit(body);
});

$('token').value = localStorage.getItem('rcnav-token') || '';
$('token').addEventListener('change', () => { localStorage.setItem('rcnav-token', token()); loadLists(); });
$('jobs-more').addEventListener('click', () => loadHistory(true).catch(showError));

loadLists();
