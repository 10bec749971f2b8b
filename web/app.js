// The rcnav web page: pick an environment or an experiment preset, or a dataset to train, sweep,
// evaluate or dream on, submit it as a job, watch its progress and plot the result with plotly.js
// (the environment's walls and objects, real and predicted / generated trajectories, the result's
// curves, a sweep's sortable leaderboard and heatmap, the metrics table); two jobs of the list
// side by side.
/* global Plotly */

const $ = (id) => document.getElementById(id);
const state = { environments: {}, poll: null, historyOffset: 0, datasets: [], models: [], ticked: [], compareRun: 0, watchGen: 0 };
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
    await loadModels();
    await loadHistory();
  } catch (err) {
    showError(err);
  }
}

// a select's options from a list, keeping the value chosen before when it is still listed (or
// choosing `select` when given)
function fillSelect(el, items, label, select) {
  const before = select || el.value;
  el.innerHTML = '';
  for (const it of items) option(el, it.id, label(it));
  if (before && items.some((it) => it.id === before)) el.value = before;
}

function datasetLabel(d) {
  const m = d.meta || {};
  const what = m.kind === 'table' ? `${m.name || 'table'}: ${(m.columns || []).slice(0, 6).join(', ')}` : `${m.environment} simulation`;
  return `${d.id} (${what}, ${m.rows || m.steps} rows)`;
}

function modelLabel(d) {
  const m = d.meta || {};
  const io = `${(m.inputs || []).join(',') || '—'} → ${(m.outputs || []).join(',')}`;
  const size = m.reservoir && m.reservoir.size ? `, ${m.reservoir.size} units` : '';
  const fb = m.reservoir && m.reservoir.feedback ? ', feedback' : '';
  return `${d.id} (${io}${size}${fb}${m.sweep ? ', best of a sweep' : ''})`;
}

// the datasets the train, sweep, evaluate and dream forms can use, newest first: uploads and tasks
// by name, simulations by environment; `select` is chosen in the train and sweep forms
async function loadDatasets(select) {
  const list = await api('/v1/datasets?limit=100');
  state.datasets = list.items;
  for (const id of ['train-dataset', 'sweep-dataset']) fillSelect($(id), list.items, datasetLabel, select);
  for (const id of ['eval-dataset', 'dream-dataset']) fillSelect($(id), list.items, datasetLabel);
  $('train-submit').disabled = list.items.length === 0;
  $('sweep-submit').disabled = list.items.length === 0;
  sweepDatasetChosen();
  modelChosen('eval');
  modelChosen('dream');
}

// the stored models (trained, or the best of a sweep), newest first
async function loadModels(select) {
  const list = await api('/v1/models?limit=100');
  const fresh = !state.models.length || (list.items[0] && list.items[0].id !== state.models[0].id);
  state.models = list.items;
  // a new model is the one to evaluate next
  const pick = select || (fresh && list.items[0] ? list.items[0].id : undefined);
  for (const f of ['eval', 'dream']) {
    fillSelect($(`${f}-model`), list.items, modelLabel, pick);
    modelChosen(f);
  }
  $('evaluate-submit').disabled = list.items.length === 0;
  $('dream-submit').disabled = list.items.length === 0;
}

async function loadStores() {
  await loadDatasets();
  await loadModels();
}

// a sweep needs test rows after its training rows: the end field suggests 80 % of the dataset
function sweepDatasetChosen() {
  const d = state.datasets.find((x) => x.id === $('sweep-dataset').value);
  const rows = d && d.meta ? d.meta.rows || d.meta.steps : 0;
  $('sweep-end').placeholder = rows ? `training rows, e.g. ${Math.floor(0.8 * rows)} of ${rows}` : '(training rows)';
}

// the evaluate and dream forms default to the dataset the chosen model was trained on
function modelChosen(form) {
  const m = state.models.find((x) => x.id === $(`${form}-model`).value);
  const ds = m && m.meta ? m.meta.dataset : null;
  if (ds && state.datasets.some((d) => d.id === ds)) $(`${form}-dataset`).value = ds;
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
  clearPlots(mainView());
  closeCompare();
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
  // a job opened later (or a comparison) replaces this one: it no longer draws
  const gen = ++state.watchGen;
  const tick = async () => {
    try {
      const job = await api(`/v1/jobs/${id}`);
      if (gen !== state.watchGen) return;
      setStatus(job);
      if (job.state === 'queued' || job.state === 'running') {
        state.poll = setTimeout(tick, 300);
        return;
      }
      await loadHistory();
      if (job.state === 'succeeded') {
        // the job may have stored datasets or models the forms can now pick
        if (['simulate', 'train', 'sweep'].includes(job.kind)) await loadStores();
        const result = await api(`/v1/jobs/${id}/result`);
        if (gen === state.watchGen) await render(result, job, mainView());
      }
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
    // a tick box: two ticked jobs can be compared side by side
    const box = document.createElement('input');
    box.type = 'checkbox';
    box.className = 'compare-tick';
    box.title = 'compare';
    box.checked = state.ticked.includes(j.id);
    box.addEventListener('click', (ev) => ev.stopPropagation());
    box.addEventListener('change', () => tickJob(j.id, box.checked));
    tr.insertCell().appendChild(box);
    tr.addEventListener('click', () => { $('error').hidden = true; clearPlots(mainView()); closeCompare(); setStatus(j); watch(j.id); });
    tbody.appendChild(tr);
  }
  const shown = tbody.children.length;
  $('jobs-count').textContent = `${shown} of ${list.total} jobs`;
  $('jobs-more').hidden = list.next_offset === null || list.next_offset === undefined;
}

// ---- plots --------------------------------------------------------------------------------------

// where a job's result is drawn: the page's results section, or one column of the comparison
// ({map, sweep, plots, metrics} elements)
function mainView() {
  return { map: $('map-plot'), sweep: $('sweep'), plots: $('plots'), metrics: $('metrics'), onDraw: null };
}

function newView(parent) {
  const el = (tag, cls) => { const e = document.createElement(tag); e.className = cls; parent.appendChild(e); return e; };
  const map = el('div', 'plot map-plot');
  map.hidden = true;
  const sweep = el('div', 'sweep');
  sweep.hidden = true;
  const plots = el('div', 'plots');
  const metrics = el('table', 'metrics');
  metrics.innerHTML = '<thead><tr><th>metric</th><th>value</th></tr></thead><tbody></tbody>';
  return { map, sweep, plots, metrics, onDraw: null };
}

function purgeAll(root) {
  for (const d of root.querySelectorAll('.js-plotly-plot')) Plotly.purge(d);
}

function clearPlots(view) {
  Plotly.purge(view.map);
  view.map.dataset.traces = '0';
  view.map.hidden = true;
  purgeAll(view.sweep);
  view.sweep.innerHTML = '';
  view.sweep.hidden = true;
  purgeAll(view.plots);
  view.plots.innerHTML = '';
  view.metrics.querySelector('tbody').innerHTML = '';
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

function newPlotDiv(view, name) {
  const div = document.createElement('div');
  div.className = 'plot';
  div.dataset.name = name;
  view.plots.appendChild(div);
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

async function render(result, job, view) {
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
    view.map.hidden = false;
    plot(view.map, mapTraces, { title: { text: env ? `environment ${env.name}` : 'map' }, shapes,
      height: 640,
      xaxis: { title: { text: 'x (d.u.)' }, constrain: 'domain' }, yaxis: { title: { text: 'y (d.u.)' }, scaleanchor: 'x', scaleratio: 1, constrain: 'domain' } });
  }
  // curves against a parameter (k broken sensors)
  const curves = parameterCurves(arrays);
  if (curves) {
    plot(newPlotDiv(view, 'k'), curves.traces, { title: { text: 'test NMSE against the number of broken sensors k' },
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
    plot(newPlotDiv(view, channel), traces, { title: { text: channel }, xaxis: axisTitle(stepAxis ? 'test step' : 'step') });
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
    plot(newPlotDiv(view, names.join(', ')), names.map((n) => ({ y: arrays[n], mode: 'lines', name: n })),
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
    plot(newPlotDiv(view, k), traces, { title: { text: hints.title || k },
      xaxis: axisTitle(hints.x_label || 'step', hints.log_x), yaxis: axisTitle(hints.y_label || '', hints.log_y) });
  }
  // a sweep: its leaderboard and its metric over the parameters
  if (result.kind === 'sweep' || Array.isArray(result.leaderboard)) renderSweep(result, view);
  renderMetrics(job.metrics || result.metrics || {}, view.metrics);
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

function renderMetrics(metrics, table) {
  const tbody = table.querySelector('tbody');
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

// ---- sweeps -------------------------------------------------------------------------------------

const finite = (v) => typeof v === 'number' && Number.isFinite(v);
const isPlainObject = (v) => v && typeof v === 'object' && !Array.isArray(v);

// a metric of a leaderboard entry as {mean, std, n, per_seed}; a mean that is missing, null or not
// finite is null (it sorts last and is drawn as a gap)
function metricSummary(v, perSeed) {
  if (finite(v)) return { mean: v, std: null, n: null, per_seed: perSeed || null };
  if (!isPlainObject(v)) return { mean: null, std: null, n: null, per_seed: perSeed || null };
  return { mean: finite(v.mean) ? v.mean : null, std: finite(v.std) ? v.std : null,
    n: finite(v.n) ? v.n : null, per_seed: Array.isArray(v.per_seed) ? v.per_seed : (perSeed || null) };
}

// {a: {b: 1}} -> {"a.b": 1}: a grid field like input.scale is one parameter
function flatParams(p) {
  const o = {};
  const walk = (v, prefix) => {
    if (isPlainObject(v)) for (const [k, x] of Object.entries(v)) walk(x, prefix ? `${prefix}.${k}` : k);
    else if (prefix) o[prefix] = v;
  };
  walk(p, '');
  return o;
}

// a sweep result as {params: [names], metrics: [names], entries: [{rank, point, params, metrics, cost}]}.
// Each entry's `metrics` object ({name: {mean, std, n, per_seed}}) gives its metrics; a result
// without it has `nmse` ({mean, std, n}, `nmse_per_seed`) under the name "nmse".
function sweepModel(result) {
  const board = Array.isArray(result.leaderboard) ? result.leaderboard.filter(isPlainObject) : [];
  const rm = isPlainObject(result.metrics) ? result.metrics : {};
  const entries = board.map((e, i) => {
    const metrics = {};
    if (isPlainObject(e.metrics) && Object.keys(e.metrics).length) {
      for (const [k, v] of Object.entries(e.metrics)) metrics[k] = metricSummary(v);
    } else if (e.nmse !== undefined) {
      metrics.nmse = metricSummary(e.nmse, Array.isArray(e.nmse_per_seed) ? e.nmse_per_seed : null);
    }
    // the cost: every number of entry.cost ({seconds or wall_seconds, reservoir_steps, ...})
    const cost = {};
    if (isPlainObject(e.cost)) for (const [k, v] of Object.entries(e.cost)) if (typeof v === 'number' || v === null) cost[k] = v;
    return { rank: finite(e.rank) ? e.rank : i + 1, point: e.point, params: flatParams(e.params), metrics, cost };
  });
  const names = (listed, found) => {
    const out = [];
    for (const n of Array.isArray(listed) ? listed : []) {
      const name = typeof n === 'string' ? n : (isPlainObject(n) && typeof n.name === 'string' ? n.name : null);
      if (name && !out.includes(name)) out.push(name);
    }
    for (const n of found) if (!out.includes(n)) out.push(n);
    return out;
  };
  const params = names(rm.parameters, entries.flatMap((e) => Object.keys(e.params)));
  const metrics = names(rm.scores, entries.flatMap((e) => Object.keys(e.metrics)));
  return { params, metrics, entries, costs: names([], entries.flatMap((e) => Object.keys(e.cost))) };
}

// the leaderboard's columns: rank, each parameter, each metric (mean ± std), each number of the cost
function sweepColumns(sw) {
  const cols = [{ key: 'rank', label: 'rank', value: (e) => e.rank }];
  for (const p of sw.params) cols.push({ key: `param:${p}`, label: p, value: (e) => e.params[p] });
  for (const m of sw.metrics) {
    cols.push({ key: `metric:${m}`, label: `${m} (mean ± std)`, metric: m,
      value: (e) => (e.metrics[m] ? e.metrics[m].mean : null) });
  }
  for (const c of sw.costs) cols.push({ key: `cost:${c}`, label: c.replace(/_/g, ' '), value: (e) => e.cost[c] });
  return cols;
}

// a parameter's value as the grid gave it (0.3, not 0.3000)
const paramText = (v) => (typeof v === 'number' ? String(Number(v.toPrecision(6))) : (typeof v === 'string' ? v : JSON.stringify(v)));

const missing = (v) => v === null || v === undefined || (typeof v === 'number' && !Number.isFinite(v));

// entries ordered by one column; missing values last in either direction, ties by rank
function sortEntries(entries, col, dir) {
  const sign = dir === 'desc' ? -1 : 1;
  return [...entries].sort((a, b) => {
    const x = col.value(a), y = col.value(b);
    const mx = missing(x), my = missing(y);
    if (mx || my) return mx === my ? a.rank - b.rank : (mx ? 1 : -1);
    let c;
    if (typeof x === 'number' && typeof y === 'number') c = x - y;
    else c = String(x).localeCompare(String(y), undefined, { numeric: true });
    return c !== 0 ? sign * c : a.rank - b.rank;
  });
}

function leaderboardTable(sw) {
  const cols = sweepColumns(sw);
  const table = document.createElement('table');
  table.className = 'leaderboard';
  const head = table.createTHead().insertRow();
  const body = table.createTBody();
  const sort = { key: 'rank', dir: 'asc' };
  const fill = () => {
    const col = cols.find((c) => c.key === sort.key);
    body.innerHTML = '';
    for (const e of sortEntries(sw.entries, col, sort.dir)) {
      const tr = body.insertRow();
      tr.dataset.rank = String(e.rank);
      for (const c of cols) {
        const td = tr.insertCell();
        td.dataset.key = c.key;
        const v = c.value(e);
        td.dataset.value = missing(v) ? '' : String(v);
        if (c.metric) {
          const s = e.metrics[c.metric];
          const mean = document.createElement('span');
          mean.className = 'mean';
          mean.textContent = missing(v) ? '—' : fmt(v);
          td.appendChild(mean);
          if (s && s.std !== null && !missing(v)) {
            const std = document.createElement('span');
            std.className = 'std';
            std.textContent = ` ± ${fmt(s.std)}`;
            td.appendChild(std);
          }
          if (s && Array.isArray(s.per_seed)) td.title = `per seed: ${s.per_seed.map(fmt).join(', ')}`;
        } else if (c.key.startsWith('param:')) {
          td.textContent = v === undefined || v === null ? '—' : paramText(v);
        } else {
          td.textContent = missing(v) ? '—' : (fmt(v) ?? JSON.stringify(v));
        }
      }
    }
    for (const th of head.children) {
      const on = th.dataset.key === sort.key;
      th.setAttribute('aria-sort', on ? (sort.dir === 'asc' ? 'ascending' : 'descending') : 'none');
      th.querySelector('.arrow').textContent = on ? (sort.dir === 'asc' ? ' ▲' : ' ▼') : '';
    }
  };
  for (const c of cols) {
    const th = document.createElement('th');
    th.dataset.key = c.key;
    th.title = 'sort by this column';
    th.textContent = c.label;
    const arrow = document.createElement('span');
    arrow.className = 'arrow';
    th.appendChild(arrow);
    th.addEventListener('click', () => {
      sort.dir = sort.key === c.key && sort.dir === 'asc' ? 'desc' : 'asc';
      sort.key = c.key;
      fill();
    });
    head.appendChild(th);
  }
  fill();
  return table;
}

// the distinct values of a parameter over the entries, in order (numbers by value)
function paramValues(entries, p) {
  const seen = new Map();
  for (const e of entries) {
    const v = e.params[p];
    if (v === undefined) continue;
    const k = JSON.stringify(v);
    if (!seen.has(k)) seen.set(k, v);
  }
  const vals = [...seen.values()];
  const numeric = vals.every((v) => typeof v === 'number');
  vals.sort((a, b) => (numeric ? a - b : String(a).localeCompare(String(b), undefined, { numeric: true })));
  return { vals, numeric, keys: vals.map((v) => JSON.stringify(v)) };
}

// the lowest finite mean of a metric over the entries (the other parameters minimised), with it
function bestOf(entries, metric) {
  let best = null;
  for (const e of entries) {
    const s = e.metrics[metric];
    if (s && finite(s.mean) && (!best || s.mean < best.metrics[metric].mean)) best = e;
  }
  return best;
}

// log scale when the finite values are all positive and span more than 2 decades
const metricMeans = (sw, metric) => sw.entries.map((e) => (e.metrics[metric] ? e.metrics[metric].mean : null));
function wantsLog(values) {
  const f = values.filter(finite);
  if (!f.length || f.some((v) => v <= 0)) return false;
  return Math.max(...f) / Math.min(...f) > 100;
}

// the heatmap of a metric over two parameters: a cell is the best (lowest) mean of that metric over
// the points at that pair of values; no finite value is a gap
function sweepHeatmap(div, sw, px, py, metric) {
  const X = paramValues(sw.entries, px), Y = paramValues(sw.entries, py);
  const z = Y.keys.map(() => X.keys.map(() => null));
  const text = Y.keys.map(() => X.keys.map(() => 'no finite value'));
  const count = Y.keys.map(() => X.keys.map(() => 0));
  for (let j = 0; j < Y.keys.length; ++j) {
    for (let i = 0; i < X.keys.length; ++i) {
      const at = sw.entries.filter((e) => JSON.stringify(e.params[px]) === X.keys[i] && JSON.stringify(e.params[py]) === Y.keys[j]);
      count[j][i] = at.length;
      const best = bestOf(at, metric);
      if (best) {
        const s = best.metrics[metric];
        z[j][i] = s.mean;
        text[j][i] = s.std !== null ? `${fmt(s.mean)} ± ${fmt(s.std)}` : fmt(s.mean);
      }
    }
  }
  // the scale follows the metric over all points, whichever two parameters are shown
  const log = wantsLog(metricMeans(sw, metric));
  const zPlot = log ? z.map((row) => row.map((v) => (finite(v) ? Math.log10(v) : null))) : z;
  const others = sw.params.filter((p) => p !== px && p !== py);
  const colorbar = { title: { text: log ? `log₁₀ ${metric}` : metric } };
  if (log) {
    const f = zPlot.flat().filter(finite);
    const lo = Math.floor(Math.min(...f)), hi = Math.ceil(Math.max(...f));
    const ticks = [];
    for (let k = lo; k <= hi; ++k) ticks.push(k);
    colorbar.tickvals = ticks;
    colorbar.ticktext = ticks.map((k) => `1e${k}`);
  }
  const customdata = text.map((row, j) => row.map((t, i) => (others.length && count[j][i] > 1 ? `${t} (best of ${count[j][i]} points)` : t)));
  const trace = { type: 'heatmap', x: X.vals.map(paramText), y: Y.vals.map(paramText),
    z: zPlot, text: z.map((row) => row.map((v) => (finite(v) ? fmt(v) : ''))), customdata, colorscale: 'Viridis', reversescale: true, colorbar, hoverongaps: false,
    hovertemplate: `${px} = %{x}<br>${py} = %{y}<br>${metric}: %{customdata}<extra></extra>` };
  if (X.vals.length * Y.vals.length <= 64) { trace.texttemplate = '%{text}'; trace.textfont = { size: 10 }; }
  const title = others.length ? `${metric} (lowest mean over ${others.join(', ')})` : `${metric} (mean over seeds)`;
  plot(div, [trace], { title: { text: title }, xaxis: { title: { text: px }, type: 'category' },
    yaxis: { title: { text: py }, type: 'category' } });
  div.dataset.kind = 'heatmap';
  div.dataset.log = log ? '1' : '0';
  div.dataset.metric = metric;
  div.dataset.name = `sweep ${metric}`;
}

// one parameter: the metric's mean (± std) against it
function sweepLine(div, sw, p, metric) {
  const P = paramValues(sw.entries, p);
  const best = P.keys.map((k) => bestOf(sw.entries.filter((e) => JSON.stringify(e.params[p]) === k), metric));
  const y = best.map((e) => (e ? e.metrics[metric].mean : null));
  const std = best.map((e) => (e && e.metrics[metric].std !== null ? e.metrics[metric].std : 0));
  const log = wantsLog(metricMeans(sw, metric));
  const trace = { x: P.numeric ? P.vals : P.vals.map(paramText), y, mode: 'lines+markers', name: metric,
    marker: { size: 7 }, error_y: { type: 'data', array: std, visible: true, thickness: 1 },
    hovertemplate: `${p} = %{x}<br>${metric}: %{y:.4g}<extra></extra>` };
  plot(div, [trace], { title: { text: `${metric} against ${p}` },
    xaxis: { title: { text: p }, ...(P.numeric ? (wantsLog(P.vals) ? { type: 'log' } : {}) : { type: 'category' }) },
    yaxis: axisTitle(`${metric} (mean over seeds)`, log) });
  div.dataset.kind = 'line';
  div.dataset.log = log ? '1' : '0';
  div.dataset.metric = metric;
  div.dataset.name = `sweep ${metric}`;
}

function renderSweep(result, view) {
  const sw = sweepModel(result);
  const box = view.sweep;
  box.hidden = false;
  box.innerHTML = '';
  const head = document.createElement('h3');
  head.textContent = `leaderboard: ${sw.entries.length} points${sw.metrics.length ? `, ranked by ${sw.metrics[0]}` : ''}`;
  box.appendChild(head);
  if (!sw.entries.length) { head.textContent = 'leaderboard: no points'; return; }
  const scroll = document.createElement('div');
  scroll.className = 'board-scroll';
  scroll.appendChild(leaderboardTable(sw));
  box.appendChild(scroll);
  if (!sw.params.length || !sw.metrics.length) return;
  // the plot's controls: the metric, and with two or more parameters the heatmap's axes
  const controls = document.createElement('div');
  controls.className = 'sweep-controls';
  const select = (cls, label, names, value) => {
    const l = document.createElement('label');
    l.textContent = `${label} `;
    const s = document.createElement('select');
    s.className = cls;
    for (const n of names) option(s, n, n);
    s.value = value;
    l.appendChild(s);
    controls.appendChild(l);
    return s;
  };
  const two = sw.params.length >= 2;
  // the heatmap's axes at first: the two parameters with the most values (x the first listed)
  const counts = new Map(sw.params.map((p) => [p, paramValues(sw.entries, p).vals.length]));
  const axes = [...sw.params].sort((a, b) => counts.get(b) - counts.get(a)).slice(0, 2)
    .sort((a, b) => sw.params.indexOf(a) - sw.params.indexOf(b));
  const metricSel = select('sweep-metric', 'metric', sw.metrics, sw.metrics[0]);
  const xSel = select('sweep-x', two ? 'x axis' : 'parameter', sw.params, axes[0]);
  const ySel = two ? select('sweep-y', 'y axis', sw.params, axes[1]) : null;
  box.appendChild(controls);
  const div = document.createElement('div');
  div.className = 'plot sweep-plot';
  box.appendChild(div);
  const draw = () => {
    Plotly.purge(div);
    if (two) sweepHeatmap(div, sw, xSel.value, ySel.value, metricSel.value);
    else sweepLine(div, sw, xSel.value, metricSel.value);
    if (view.onDraw) view.onDraw();
  };
  // the two axes are two different parameters: choosing the other axis' one swaps them
  let last = { x: xSel.value, y: ySel ? ySel.value : null };
  xSel.addEventListener('change', () => { if (ySel && xSel.value === ySel.value) ySel.value = last.x; last = { x: xSel.value, y: ySel ? ySel.value : null }; draw(); });
  if (ySel) ySel.addEventListener('change', () => { if (xSel.value === ySel.value) xSel.value = last.y; last = { x: xSel.value, y: ySel.value }; draw(); });
  metricSel.addEventListener('change', draw);
  draw();
}

// ---- two jobs side by side ----------------------------------------------------------------------

function tickJob(id, on) {
  state.ticked = state.ticked.filter((x) => x !== id);
  if (on) state.ticked.push(id);
  // two at most: ticking a third unticks the oldest
  while (state.ticked.length > 2) state.ticked.shift();
  for (const box of document.querySelectorAll('#jobs .compare-tick')) box.checked = state.ticked.includes(box.closest('tr').dataset.id);
  $('compare-submit').disabled = state.ticked.length !== 2;
  $('compare-submit').textContent = state.ticked.length === 2 ? `compare ${state.ticked.join(' and ')}` : 'compare the two ticked jobs';
}

function closeCompare() {
  state.compareRun += 1;
  purgeAll($('compare-cols'));
  $('compare-cols').innerHTML = '';
  $('compare').hidden = true;
  delete $('compare').dataset.ready;
}

// the y extent of a plot's finite data (positive data only on a log axis)
function yExtent(div) {
  const log = div.layout && div.layout.yaxis && div.layout.yaxis.type === 'log';
  let lo = Infinity, hi = -Infinity;
  for (const t of div.data || []) {
    if (t.type === 'heatmap' || !Array.isArray(t.y)) continue;
    t.y.forEach((v, i) => {
      if (!finite(v) || (log && v <= 0)) return;
      const e = t.error_y && Array.isArray(t.error_y.array) && finite(t.error_y.array[i]) ? t.error_y.array[i] : 0;
      const a = log ? v : v - e, b = v + e;
      lo = Math.min(lo, log ? v : a);
      hi = Math.max(hi, b);
    });
  }
  return lo <= hi ? { lo, hi, log } : null;
}

// plots of the same name in both columns (a channel's desired / predicted, a sweep's metric) get one
// y range; heatmaps of the same metric on the same scale get one colour range
function shareRanges(views) {
  if (views.length !== 2) return;
  const byName = (v) => new Map([...v.plots.querySelectorAll('.plot'), ...v.sweep.querySelectorAll('.plot')]
    .filter((d) => d.data).map((d) => [d.dataset.name, d]));
  const [a, b] = views.map(byName);
  for (const [name, da] of a) {
    const db = b.get(name);
    if (!db) continue;
    if (da.dataset.kind === 'heatmap' || db.dataset.kind === 'heatmap') {
      if (da.dataset.kind !== db.dataset.kind || da.dataset.log !== db.dataset.log) continue;
      const zs = [da, db].flatMap((d) => d.data[0].z.flat().filter(finite));
      if (!zs.length) continue;
      const range = { zmin: Math.min(...zs), zmax: Math.max(...zs) };
      for (const d of [da, db]) { Plotly.restyle(d, { zmin: [range.zmin], zmax: [range.zmax] }); d.dataset.sharedZ = JSON.stringify([range.zmin, range.zmax]); }
      continue;
    }
    const ea = yExtent(da), eb = yExtent(db);
    if (!ea || !eb || ea.log !== eb.log) continue;
    let lo = Math.min(ea.lo, eb.lo), hi = Math.max(ea.hi, eb.hi);
    if (ea.log) { lo = Math.log10(lo); hi = Math.log10(hi); }
    const pad = hi > lo ? 0.05 * (hi - lo) : (Math.abs(hi) || 1) * 0.05;
    const range = [lo - pad, hi + pad];
    for (const d of [da, db]) { Plotly.relayout(d, { 'yaxis.range': range }); d.dataset.sharedY = JSON.stringify(range); }
  }
}

async function compareJobs(ids) {
  $('error').hidden = true;
  closeCompare();
  if (state.poll) clearTimeout(state.poll);
  state.watchGen += 1;
  clearPlots(mainView());
  const run = state.compareRun;
  $('compare').hidden = false;
  const views = ids.map((id) => {
    const col = document.createElement('div');
    col.className = 'compare-col';
    col.dataset.id = id;
    const h = document.createElement('h3');
    h.textContent = id;
    col.appendChild(h);
    const status = document.createElement('div');
    status.className = 'compare-status';
    col.appendChild(status);
    $('compare-cols').appendChild(col);
    const view = newView(col);
    return { ...view, col, head: h, status };
  });
  let drawn = 0;
  await Promise.all(views.map(async (view, i) => {
    try {
      let job = await api(`/v1/jobs/${ids[i]}`);
      // a job still running is waited for
      while (['queued', 'running'].includes(job.state) && run === state.compareRun) {
        view.status.textContent = `${job.state}…`;
        await new Promise((r) => setTimeout(r, 500));
        job = await api(`/v1/jobs/${ids[i]}`);
      }
      if (run !== state.compareRun) return;
      view.head.textContent = `${job.id}: ${job.kind}${job.subject ? ` of ${job.subject}` : ''}`;
      view.col.dataset.kind = job.kind;
      view.status.dataset.state = job.state;
      view.status.textContent = job.state + (job.error ? ` — ${job.error.code}: ${job.error.message}` : '');
      if (job.state !== 'succeeded') return;
      const result = await api(`/v1/jobs/${ids[i]}/result`);
      if (run !== state.compareRun) return;
      await render(result, job, view);
      drawn += 1;
    } catch (err) {
      view.status.textContent = String(err.message || err);
      view.status.dataset.state = 'failed';
    }
  }));
  if (run !== state.compareRun) return;
  for (const v of views) v.onDraw = () => shareRanges(views);
  if (drawn === 2) shareRanges(views);
  $('compare').dataset.ready = String(run);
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

// a JSON field of a form: its object, undefined when empty; a mistake names the field
function jsonField(id, name) {
  const text = $(id).value.trim();
  if (!text) return undefined;
  let v;
  try { v = JSON.parse(text); } catch (err) { throw new Error(`${name}: not JSON (${err.message})`); }
  if (!isPlainObject(v)) throw new Error(`${name}: give a JSON object, e.g. {"size": 50}`);
  return v;
}

// a number field: its number, undefined when empty
function numberField(id) {
  const text = $(id).value.trim();
  return text === '' ? undefined : Number(text);
}

function columnsField(id) {
  const text = $(id).value.trim();
  if (!text) return undefined;
  return text === '-' ? [] : text.split(',').map((s) => s.trim()).filter((s) => s);
}

$('sweep-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  $('error').hidden = true;
  let body;
  try {
    const grid = jsonField('sweep-grid', 'grid');
    if (!grid || !Object.keys(grid).length || !Object.values(grid).every((v) => Array.isArray(v) && v.length)) {
      throw new Error('grid: give each parameter a list of values, e.g. {"spectral_radius": [0.8, 1.1], "leak_rate": [0.3, 1]}');
    }
    body = { kind: 'sweep', dataset: $('sweep-dataset').value, grid, seeds: Number($('sweep-seeds').value), mode: $('sweep-mode').value };
    const fields = { inputs: columnsField('sweep-inputs'), outputs: columnsField('sweep-outputs'),
      reservoir: jsonField('sweep-reservoir', 'reservoir'), readout: jsonField('sweep-readout', 'readout'),
      washout: numberField('sweep-washout'), warmup: numberField('sweep-warmup'),
      end: numberField('sweep-end'), test_end: numberField('sweep-test-end') };
    for (const [k, v] of Object.entries(fields)) if (v !== undefined) body[k] = v;
  } catch (err) { showError(err); return; }
  submit(body);
});

$('evaluate-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  const body = { kind: 'evaluate', model: $('eval-model').value, dataset: $('eval-dataset').value, mode: $('eval-mode').value };
  for (const [k, id] of [['warmup', 'eval-warmup'], ['begin', 'eval-begin'], ['end', 'eval-end']]) {
    const v = numberField(id);
    if (v !== undefined) body[k] = v;
  }
  submit(body);
});

$('dream-form').addEventListener('submit', (ev) => {
  ev.preventDefault();
  submit({ kind: 'dream', model: $('dream-model').value, dataset: $('dream-dataset').value,
    prefix: Number($('dream-prefix').value), steps: Number($('dream-steps').value) });
});

$('eval-model').addEventListener('change', () => modelChosen('eval'));
$('sweep-dataset').addEventListener('change', sweepDatasetChosen);
$('dream-model').addEventListener('change', () => modelChosen('dream'));
$('compare-submit').addEventListener('click', () => { if (state.ticked.length === 2) compareJobs([...state.ticked]); });
$('compare-close').addEventListener('click', closeCompare);

$('token').value = localStorage.getItem('rcnav-token') || '';
$('token').addEventListener('change', () => { localStorage.setItem('rcnav-token', token()); loadLists(); });
$('jobs-more').addEventListener('click', () => loadHistory(true).catch(showError));

loadLists();
