// Browser test of the web page: starts the real `rcnav serve` on a free loopback port, opens the
// page in headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core), submits a
// simulation from the form, waits for the job and checks that the plots and the metrics render.
//
//   RCNAV_BIN=build/server/rcnav node --test web/test/
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, existsSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
const webDir = resolve(here, '..');
const bin = process.env.RCNAV_BIN || resolve(webDir, '..', 'build', 'server', 'rcnav');
const chromiumPath = process.env.CHROMIUM || '/usr/bin/chromium';

// starts the server; resolves with { proc, base } once it printed its port
function startServer(dataDir, extra = []) {
  return new Promise((resolvePromise, reject) => {
    const proc = spawn(bin, ['serve', '--host', '127.0.0.1', '--port', '0', '--data-dir', dataDir, '--web-dir', webDir,
      '--workers', '1', '--job-threads', '2', '--grace', '1', '--quiet', ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    const timer = setTimeout(() => { proc.kill('SIGKILL'); reject(new Error(`server did not start: ${err}`)); }, 15000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^port (\d+)$/m);
      if (m) { clearTimeout(timer); resolvePromise({ proc, base: `http://127.0.0.1:${m[1]}` }); }
    });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => { clearTimeout(timer); reject(new Error(`server exited (${code}): ${err}`)); });
  });
}

function stopServer(proc) {
  return new Promise((resolvePromise) => {
    if (proc.exitCode !== null) { resolvePromise(); return; }
    const timer = setTimeout(() => proc.kill('SIGKILL'), 5000);
    proc.on('exit', () => { clearTimeout(timer); resolvePromise(); });
    proc.kill('SIGTERM');
  });
}

function launch(profileDir) {
  // a fresh --user-data-dir (playwright passes it to Chromium itself)
  return chromium.launchPersistentContext(profileDir, {
    executablePath: chromiumPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
  });
}

// submits a job through the API and waits for its end; returns the job
async function runJob(base, body) {
  const res = await fetch(`${base}/v1/jobs`, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  let job = await res.json();
  assert.equal(res.status, 202, JSON.stringify(job));
  for (let i = 0; i < 600 && ['queued', 'running'].includes(job.state); ++i) {
    await new Promise((r) => setTimeout(r, 100));
    job = await (await fetch(`${base}/v1/jobs/${job.id}`)).json();
  }
  assert.equal(job.state, 'succeeded', JSON.stringify(job.error));
  return job;
}

// opens a job from the history table (after a reload, so that jobs submitted through the API are
// listed) and waits for its metrics; returns what the page drew
async function openJob(page, id) {
  await page.reload();
  await page.waitForSelector(`#jobs tbody tr[data-id="${id}"]`);
  await page.click(`#jobs tbody tr[data-id="${id}"]`);
  await page.waitForFunction((jid) => document.querySelector('#job-id').textContent === jid
    && document.querySelector('#status').dataset.state === 'succeeded'
    && document.querySelectorAll('#metrics tbody tr').length > 0, id);
  return page.evaluate(() => ({
    mapShown: !document.querySelector('#map-plot').hidden,
    map: (document.querySelector('#map-plot').data || []).map((t) => ({ name: t.name, mode: t.mode, n: t.x ? t.x.length : 0 })),
    plots: [...document.querySelectorAll('#plots .plot')].map((d) => ({
      name: d.dataset.name,
      xaxis: d.layout && d.layout.xaxis ? d.layout.xaxis.type || 'linear' : null,
      yaxis: d.layout && d.layout.yaxis ? d.layout.yaxis.type || 'linear' : null,
      traces: (d.data || []).map((t) => ({ name: t.name, x: t.x, n: t.y.length, error: !!t.error_y })),
    })),
    metrics: [...document.querySelectorAll('#metrics > tbody > tr')].map((tr) => [tr.children[0].textContent, tr.children[1].textContent]),
    subject: document.querySelector(`#jobs tbody tr[data-id="${document.querySelector('#job-id').textContent}"] td:nth-child(3)`)?.textContent,
  }));
}

// no metrics cell shows a missing count or a JSON dump
function assertReadableMetrics(metrics, what) {
  for (const [name, value] of metrics) {
    assert.ok(!/undefined|NaN|\{"/.test(value), `${what}: metric ${name} reads '${value}'`);
  }
}

test('the page submits a simulation and an experiment and plots the map, the paths and the metrics', { timeout: 120000 }, async () => {
  assert.ok(existsSync(bin), `no rcnav binary at ${bin} (set RCNAV_BIN)`);
  assert.ok(existsSync(join(webDir, 'node_modules', 'plotly.js-dist-min', 'plotly.min.js')), 'run scripts/setup.sh (npm packages)');
  const work = mkdtempSync(join(tmpdir(), 'rcnav-web-'));
  const { proc, base } = await startServer(join(work, 'data'));
  let browser;
  try {
    browser = await launch(join(work, 'profile'));
    const page = browser.pages()[0] || await browser.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(base + '/');
    assert.equal(await page.title(), 'rcnav — reservoir computing for robot navigation');
    // the environments list comes from the API
    await page.waitForFunction(() => document.querySelectorAll('#env-select option').length > 0);
    const envs = await page.$$eval('#env-select option', (os) => os.map((o) => o.value));
    assert.ok(envs.includes('e1'), `environments: ${envs}`);
    await page.selectOption('#env-select', 'e1');
    await page.fill('#sim-steps', '3000');
    await page.fill('#sim-seed', '5');
    await page.click('#simulate-submit');

    await page.waitForFunction(() => ['succeeded', 'failed'].includes(document.querySelector('#status').dataset.state),
      null, { timeout: 60000 });
    assert.equal(await page.$eval('#status', (e) => e.dataset.state), 'succeeded', await page.$eval('#error', (e) => e.textContent));

    // the map: walls, locations and the robot's path, drawn by plotly as SVG
    await page.waitForFunction(() => Number(document.querySelector('#map-plot').dataset.traces) >= 2);
    const map = await page.$eval('#map-plot', (div) => ({
      svg: div.querySelectorAll('svg.main-svg').length,
      traces: div.querySelectorAll('.scatterlayer .trace').length,
      names: (div.data || []).map((t) => t.name),
      pathPoints: (div.data || []).filter((t) => /real path/.test(t.name)).map((t) => t.x.length),
      shapes: div.querySelectorAll('.shapelayer path').length,
    }));
    assert.ok(map.svg > 0, 'plotly drew no SVG');
    assert.ok(map.traces >= 2, `traces drawn: ${map.traces}`);
    assert.ok(map.names.includes('walls'), `trace names: ${map.names}`);
    assert.equal(map.pathPoints.length, 1, `trace names: ${map.names}`);
    assert.ok(map.pathPoints[0] > 100, `path points: ${map.pathPoints}`);
    // the drawn path is the job's result, read back through the API
    const job = await page.$eval('#job-id', (e) => e.textContent);
    const result = await (await fetch(`${base}/v1/jobs/${job}/result`)).json();
    assert.equal(map.pathPoints[0], result.arrays.trajectories[0].x.length);

    // the metrics table
    const rows = await page.$$eval('#metrics tbody tr', (trs) => trs.map((tr) => [...tr.children].map((td) => td.textContent)));
    const metrics = Object.fromEntries(rows);
    assert.equal(metrics.steps, '3000');
    assert.equal(metrics.robots, '1');
    // and the job history lists it
    const history = await page.$$eval('#jobs tbody tr td:first-child', (tds) => tds.map((t) => t.textContent));
    assert.ok(history.includes(job));

    // an experiment preset from the second form (one run, to stay quick): its arrays are plotted
    const presets = await page.$$eval('#exp-select option', (os) => os.map((o) => o.value).filter((v) => v));
    if (presets.length > 0) {
      await page.selectOption('#exp-select', presets[0]);
      await page.fill('#exp-runs', '1');
      await page.click('#experiment-submit');
      await page.waitForFunction((old) => document.querySelector('#job-id').textContent !== old, job);
      await page.waitForFunction(() => ['succeeded', 'failed'].includes(document.querySelector('#status').dataset.state),
        null, { timeout: 60000 });
      assert.equal(await page.$eval('#status', (e) => e.dataset.state), 'succeeded', await page.$eval('#error', (e) => e.textContent));
      await page.waitForFunction(() => document.querySelectorAll('#metrics tbody tr').length > 0);
      const drawn = await page.$$eval('.plot', (divs) => divs.map((d) => d.querySelectorAll('.scatterlayer .trace').length));
      assert.ok(drawn.some((n) => n > 0), `no plot drew a trace for preset ${presets[0]}: ${drawn}`);
      const expJob = await page.$eval('#job-id', (e) => e.textContent);
      const expResult = await (await fetch(`${base}/v1/jobs/${expJob}/result`)).json();
      assert.equal(expResult.name, presets[0]);
      assert.equal(expResult.config.runs, 1);
    }
    // the experiment's metrics: summaries read "mean ± std (n = …)", no JSON, and the job list says
    // which preset ran
    if (presets.length > 0) {
      const view = await openJob(page, await page.$eval('#job-id', (e) => e.textContent));
      assertReadableMetrics(view.metrics, presets[0]);
      assert.equal(view.subject, presets[0]);
    }

    // a train job on the simulated data: no empty map box, the validation curve against λ on a log axis
    const ds = result.dataset || (await (await fetch(`${base}/v1/datasets`)).json()).items.find((d) => d.job_id === job).id;
    const train = await runJob(base, { kind: 'train', dataset: ds, reservoir: { size: 40, seed: 1, feedback: true }, washout: 50, end: 2000 });
    let view = await openJob(page, train.id);
    assert.equal(view.mapShown, false, JSON.stringify(view.map));
    const cv = view.plots.find((p) => p.name === 'cv');
    assert.ok(cv, `train plots: ${JSON.stringify(view.plots.map((p) => p.name))}`);
    assert.equal(cv.xaxis, 'log');
    assert.ok(cv.traces[0].n >= 2 && cv.traces.some((t) => /chosen/.test(t.name)), JSON.stringify(cv.traces.map((t) => t.name)));
    assertReadableMetrics(view.metrics, 'train');
    assert.equal(view.subject, ds);

    // evaluate: desired and predicted of each output channel in one plot (one y axis), the paths on the map
    const evaluate = await runJob(base, { kind: 'evaluate', model: train.metrics.model, dataset: ds, begin: 2000 });
    view = await openJob(page, evaluate.id);
    const channels = view.plots.filter((p) => p.traces.length === 2 && p.traces.map((t) => t.name).sort().join() === 'desired,predicted');
    assert.equal(channels.length, 2, JSON.stringify(view.plots.map((p) => [p.name, p.traces.map((t) => t.name)])));
    assert.ok(view.mapShown && view.map.some((t) => /predicted path/.test(t.name)), JSON.stringify(view.map));
    assertReadableMetrics(view.metrics, 'evaluate');
    assert.equal(view.subject, `${train.metrics.model} on ${ds}`);

    // faulty sensors (a small inline copy of the preset): the NMSE curves against k, the number of
    // broken sensors, on a log axis with error bars; its environment alone is no map
    const fcfg = (await (await fetch(`${base}/v1/experiments/faulty_sensors_e5`)).json()).config;
    Object.assign(fcfg, { name: 'faulty_small', runs: 1 });
    fcfg.simulation.steps = 40000;
    fcfg.protocol.train_samples = 600;
    fcfg.protocol.test_samples = 150;
    fcfg.reservoir.size = 60;
    fcfg.broken.k = [0, 4, 8, 17];
    fcfg.readout.cv = null;
    const faulty = await runJob(base, { kind: 'experiment', config: fcfg });
    view = await openJob(page, faulty.id);
    const kplot = view.plots.find((p) => p.name === 'k');
    assert.ok(kplot, JSON.stringify(view.plots.map((p) => p.name)));
    assert.equal(kplot.yaxis, 'log');
    assert.deepEqual(kplot.traces.map((t) => t.name).sort(), ['setup2', 'setup2_one_step', 'setup4', 'setup4_one_step']);
    for (const t of kplot.traces) assert.deepEqual(t.x, [0, 4, 8, 17]);
    assert.ok(kplot.traces.every((t) => t.error));
    assert.equal(view.mapShown, false);
    assertReadableMetrics(view.metrics, 'faulty sensors');
    assert.equal(view.subject, 'faulty_small');

    // path (small inline copy): the three targets are markers, not a line through the walls
    const pcfg = (await (await fetch(`${base}/v1/experiments/path_e4`)).json()).config;
    Object.assign(pcfg, { name: 'path_small', runs: 1 });
    pcfg.reservoir.size = 60;
    pcfg.readout.cv = null;
    pcfg.simulation.steps = 30000;
    pcfg.split = { test: 300, train: 600, washout: 50 };
    Object.assign(pcfg.dream, { steps: 300, windows: [100, 300] });
    const path = await runJob(base, { kind: 'experiment', config: pcfg });
    view = await openJob(page, path.id);
    const targets = view.map.find((t) => t.name === 'targets');
    assert.ok(targets, JSON.stringify(view.map));
    assert.equal(targets.mode, 'markers');
    assert.equal(targets.n, 3);
    assert.ok(view.plots.some((p) => p.traces.length === 2 && p.traces.some((t) => t.name === 'pose_error')), 'pose errors share a plot');
    assertReadableMetrics(view.metrics, 'path');

    // a user's CSV uploaded from the form, then a task generated and trained on from the train form
    await page.reload();
    await page.waitForFunction(() => document.querySelectorAll('#env-select option').length > 0);
    const csv = 't,u,y\n' + Array.from({ length: 400 }, (_, t) => `${t},${Math.sin(0.1 * t)},${Math.sin(0.1 * (t + 1))}`).join('\n') + '\n';
    await page.setInputFiles('#ds-file', { name: 'mine.csv', mimeType: 'text/csv', buffer: Buffer.from(csv) });
    await page.fill('#ds-inputs', 'u');
    await page.fill('#ds-outputs', 'y');
    await page.click('#dataset-submit');
    await page.waitForFunction(() => /^ds_/.test(document.querySelector('#dataset-status').dataset.id || ''));
    const uploaded = await page.$eval('#dataset-status', (e) => ({ id: e.dataset.id, text: e.textContent }));
    assert.match(uploaded.text, /400 rows, columns t, u, y/);
    assert.equal(await page.$eval('#train-dataset', (e) => e.value), uploaded.id);
    const stored = await (await fetch(`${base}/v1/datasets/${uploaded.id}`)).json();
    assert.deepEqual(stored.meta.inputs, ['u']);
    // a bad file: the error names the line and the column, nothing stored
    await page.setInputFiles('#ds-file', { name: 'bad.csv', mimeType: 'text/csv', buffer: Buffer.from('a,b\n1,x\n') });
    await page.click('#dataset-submit');
    await page.waitForFunction(() => !document.querySelector('#error').hidden);
    assert.match(await page.$eval('#error', (e) => e.textContent), /400 invalid_argument: body: line 2 \(byte 4\), column 'b'/);
    // a memory-capacity task, trained on from the form: the job runs and its metrics read well
    await page.selectOption('#task-select', 'memory_capacity');
    await page.fill('#task-length', '600');
    await page.click('#task-submit');
    await page.waitForFunction((old) => (document.querySelector('#dataset-status').dataset.id || old) !== old, uploaded.id);
    const task = await page.$eval('#dataset-status', (e) => e.dataset.id);
    assert.equal(await page.$eval('#train-dataset', (e) => e.value), task);
    await page.fill('#train-size', '30');
    await page.click('#train-submit');
    await page.waitForFunction(() => document.querySelector('#status').textContent.startsWith('train: succeeded'), null, { timeout: 60000 });
    await page.waitForFunction(() => document.querySelectorAll('#metrics tbody tr').length > 0);
    const trained = await page.$$eval('#metrics > tbody > tr', (trs) => trs.map((tr) => [tr.children[0].textContent, tr.children[1].textContent]));
    assertReadableMetrics(trained, 'train from the form');
    assert.equal(Object.fromEntries(trained).reservoir_size, '30');
    assert.deepEqual(errors, []);
  } finally {
    if (browser) await browser.close();
    await stopServer(proc);
    rmSync(work, { recursive: true, force: true });
  }
});

test('a 401 from before the token was typed leaves the page once the token is set', { timeout: 60000 }, async () => {
  const work = mkdtempSync(join(tmpdir(), 'rcnav-web-token-'));
  const { proc, base } = await startServer(join(work, 'data'), ['--token', 'sesame']);
  let browser;
  try {
    browser = await launch(join(work, 'profile'));
    const page = browser.pages()[0] || await browser.newPage();
    await page.goto(base + '/');
    await page.waitForFunction(() => !document.querySelector('#error').hidden);
    assert.match(await page.$eval('#error', (e) => e.textContent), /401/);
    await page.fill('#token', 'sesame');
    await page.dispatchEvent('#token', 'change');
    await page.waitForFunction(() => document.querySelectorAll('#env-select option').length > 0);
    assert.equal(await page.$eval('#error', (e) => e.hidden), true, await page.$eval('#error', (e) => e.textContent));
  } finally {
    if (browser) await browser.close();
    await stopServer(proc);
    rmSync(work, { recursive: true, force: true });
  }
});

// the leaderboard as the page shows it: each row's rank and the data-value of every cell by column
function readBoard(page) {
  return page.$$eval('#sweep table.leaderboard tbody tr', (trs) => trs.map((tr) => {
    const o = { row: Number(tr.dataset.rank) };
    for (const td of tr.children) o[td.dataset.key] = { value: td.dataset.value, text: td.textContent };
    return o;
  }));
}

async function sortBy(page, key) {
  await page.click(`#sweep table.leaderboard th[data-key="${key}"]`);
  return readBoard(page);
}

function readSweepPlot(page, root = '#sweep') {
  return page.$eval(`${root} .sweep-plot`, (div) => ({
    kind: div.dataset.kind, log: div.dataset.log, metric: div.dataset.metric,
    traces: (div.data || []).map((t) => ({ type: t.type || 'scatter', x: t.x, y: t.y, z: t.z, customdata: t.customdata,
      colorbar: t.colorbar ? t.colorbar.title.text : null, ticktext: t.colorbar ? t.colorbar.ticktext : null })),
    xaxis: div.layout.xaxis.title.text, yaxis: div.layout.yaxis.title.text, ylog: div.layout.yaxis.type === 'log',
  }));
}

const waitState = (page, kind) => page.waitForFunction((k) => {
  const s = document.querySelector('#status');
  return s.textContent.startsWith(`${k}: succeeded`) || s.dataset.state === 'failed';
}, kind, { timeout: 60000 });

// a 2 x 2 x 2 sweep result in the format with per-entry metrics and cost, one point without a
// finite free-run NMSE and one (spectral radius, leak rate) pair without any
function syntheticSweep() {
  const leaderboard = [];
  let point = 0;
  for (const sr of [0.8, 1.2]) {
    for (const leak of [0.3, 1]) {
      for (const size of [20, 40]) {
        const one = 0.01 * (1 + point);
        const free = sr === 1.2 && leak === 1 ? null : (sr === 0.8 && leak === 0.3 && size === 40 ? null : 10 ** (point % 4 - 3) * (size === 20 ? 2 : 1));
        leaderboard.push({ point, params: { spectral_radius: sr, leak_rate: leak, size },
          metrics: { free_run_nmse: { mean: free, std: free === null ? null : free / 10, n: 2, per_seed: [free, free] },
            one_step_nmse: { mean: one, std: one / 5, n: 2, per_seed: [one, one] } },
          cost: { wall_seconds: 0.01 * (8 - point), reservoir_steps: 1000 * size } });
        point += 1;
      }
    }
  }
  // ranked by free_run_nmse, missing last
  const key = (e) => (e.metrics.free_run_nmse.mean === null ? Infinity : e.metrics.free_run_nmse.mean);
  leaderboard.sort((a, b) => key(a) - key(b) || a.point - b.point);
  leaderboard.forEach((e, i) => { e.rank = i + 1; });
  return { kind: 'sweep', leaderboard, arrays: {},
    metrics: { points: 8, seeds: 2, trials: 16, mode: 'free', scores: ['free_run_nmse', 'one_step_nmse'],
      parameters: ['spectral_radius', 'leak_rate', 'size'], best: { params: leaderboard[0].params } } };
}

test('the page runs a sweep: a sortable leaderboard, a heatmap, evaluate and dream forms, two jobs side by side', { timeout: 150000 }, async () => {
  assert.ok(existsSync(bin), `no rcnav binary at ${bin} (set RCNAV_BIN)`);
  const work = mkdtempSync(join(tmpdir(), 'rcnav-web-sweep-'));
  const { proc, base } = await startServer(join(work, 'data'));
  let browser;
  try {
    browser = await launch(join(work, 'profile'));
    const page = browser.pages()[0] || await browser.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(base + '/');
    await page.waitForFunction(() => document.querySelectorAll('#env-select option').length > 0);

    // a NARMA-10 task from the task form, then a 2 x 2 grid x 2 seeds of 30-unit reservoirs
    await page.selectOption('#task-select', 'narma');
    await page.fill('#task-length', '800');
    await page.click('#task-submit');
    await page.waitForFunction(() => /^ds_/.test(document.querySelector('#dataset-status').dataset.id || ''));
    const ds = await page.$eval('#dataset-status', (e) => e.dataset.id);
    assert.equal(await page.$eval('#sweep-dataset', (e) => e.value), ds);
    // a grid that is not JSON is refused on the page, naming the field
    await page.fill('#sweep-grid', '{"leak_rate": [0.3, 1]');
    await page.click('#sweep-submit');
    await page.waitForFunction(() => !document.querySelector('#error').hidden);
    assert.match(await page.$eval('#error', (e) => e.textContent), /^grid: not JSON/);
    await page.fill('#sweep-reservoir', '{"size": 30, "seed": 1, "feedback": true}');
    await page.fill('#sweep-grid', '{"spectral_radius": [0.8, 1.1], "leak_rate": [0.3, 1]}');
    await page.fill('#sweep-readout', '{"cv": null, "ridge": {"lambda": 1e-6}}');
    await page.fill('#sweep-seeds', '2');
    await page.fill('#sweep-end', '500');
    await page.fill('#sweep-test-end', '800');
    await page.click('#sweep-submit');
    await waitState(page, 'sweep');
    assert.equal(await page.$eval('#status', (e) => e.dataset.state), 'succeeded', await page.$eval('#error', (e) => e.textContent));
    await page.waitForFunction(() => document.querySelectorAll('#sweep table.leaderboard tbody tr').length > 0);
    const sweepId = await page.$eval('#job-id', (e) => e.textContent);
    const job = await (await fetch(`${base}/v1/jobs/${sweepId}`)).json();
    assert.deepEqual(job.request.grid, { spectral_radius: [0.8, 1.1], leak_rate: [0.3, 1] });
    assert.equal(job.request.seeds, 2);
    assert.equal(job.request.reservoir.size, 30);
    assert.equal(job.request.test_end, 800);
    const result = await (await fetch(`${base}/v1/jobs/${sweepId}/result`)).json();
    // the ranking score: the first of metrics.scores, or "nmse" of a result without per-entry metrics
    const score = Array.isArray(result.metrics.scores) && result.metrics.scores.length ? result.metrics.scores[0]
      : (result.leaderboard[0].metrics ? Object.keys(result.leaderboard[0].metrics)[0] : 'nmse');
    const entries = result.leaderboard.map((e) => ({ rank: e.rank, sr: e.params.spectral_radius, leak: e.params.leak_rate,
      mean: e.metrics ? e.metrics[score].mean : e.nmse.mean }));
    const metricKey = `metric:${score}`;
    assert.equal(entries.length, 4);
    assert.ok(entries.every((e) => Number.isFinite(e.mean)), JSON.stringify(entries));
    const spansDecades = Math.max(...entries.map((e) => e.mean)) / Math.min(...entries.map((e) => e.mean)) > 100;

    // the leaderboard: best first, mean ± std; a click on a header sorts by it, a second click reverses
    let board = await readBoard(page);
    assert.deepEqual(board.map((r) => r.row), [1, 2, 3, 4]);
    assert.match(board[0][metricKey].text, /^\S+ ± \S+$/);
    const byRank = [...entries].sort((a, b) => a.rank - b.rank);
    assert.deepEqual(board.map((r) => Number(r[metricKey].value)), byRank.map((e) => e.mean));
    board = await sortBy(page, metricKey);
    assert.deepEqual(board.map((r) => Number(r[metricKey].value)), [...entries].map((e) => e.mean).sort((a, b) => a - b));
    board = await sortBy(page, metricKey);
    assert.deepEqual(board.map((r) => Number(r[metricKey].value)), [...entries].map((e) => e.mean).sort((a, b) => b - a));
    assert.deepEqual(board.map((r) => r.row), [4, 3, 2, 1]);
    assert.equal(await page.$eval(`#sweep th[data-key="${metricKey}"]`, (th) => th.getAttribute('aria-sort')), 'descending');
    board = await sortBy(page, 'param:spectral_radius');
    const bySr = (dir) => [...entries].sort((a, b) => dir * (a.sr - b.sr) || a.rank - b.rank).map((e) => e.rank);
    assert.deepEqual(board.map((r) => r.row), bySr(1));
    assert.deepEqual(board.map((r) => Number(r['param:spectral_radius'].value)), [0.8, 0.8, 1.1, 1.1]);
    board = await sortBy(page, 'param:spectral_radius');
    assert.deepEqual(board.map((r) => r.row), bySr(-1));
    board = await sortBy(page, 'rank');
    assert.deepEqual(board.map((r) => r.row), [1, 2, 3, 4]);
    // a metric column per metric, a column per number of the entries' cost
    const heads = await page.$$eval('#sweep table.leaderboard th', (ths) => ths.map((t) => t.dataset.key));
    const first = result.leaderboard[0];
    for (const m of Object.keys(first.metrics || { nmse: 1 })) assert.ok(heads.includes(`metric:${m}`), `${m}: ${heads}`);
    for (const c of Object.keys(first.cost || {})) assert.ok(heads.includes(`cost:${c}`), `${c}: ${heads}`);

    // the heatmap: the metric over the two parameters, one cell per pair (x: columns, y: rows)
    let heat = await readSweepPlot(page);
    assert.equal(heat.kind, 'heatmap');
    assert.equal(heat.traces.length, 1);
    assert.equal(heat.traces[0].type, 'heatmap');
    const cell = (xName, yName, xv, yv) => {
      const m = entries.find((e) => e[xName] === xv && e[yName] === yv).mean;
      return spansDecades ? Math.log10(m) : m;
    };
    const expectGrid = (xName, xs, yName, ys) => ys.map((yv) => xs.map((xv) => cell(xName, yName, xv, yv)));
    const names = { leak_rate: 'leak', spectral_radius: 'sr' };
    const axisX = heat.xaxis, axisY = heat.yaxis;
    assert.deepEqual([axisX, axisY].sort(), ['leak_rate', 'spectral_radius']);
    const vals = { leak_rate: [0.3, 1], spectral_radius: [0.8, 1.1] };
    assert.equal(heat.traces[0].z.length, 2);
    assert.ok(heat.traces[0].z.every((row) => row.length === 2));
    assert.deepEqual(heat.traces[0].x, vals[axisX].map(String));
    assert.deepEqual(heat.traces[0].y, vals[axisY].map(String));
    assert.deepEqual(heat.traces[0].z, expectGrid(names[axisX], vals[axisX], names[axisY], vals[axisY]));
    assert.equal(heat.log, spansDecades ? '1' : '0');
    // choosing the y parameter for the x axis swaps the axes: the grid is transposed
    await page.selectOption('#sweep .sweep-x', axisY);
    heat = await readSweepPlot(page);
    assert.equal(heat.xaxis, axisY);
    assert.equal(heat.yaxis, axisX);
    assert.equal(await page.$eval('#sweep .sweep-y', (s) => s.value), axisX);
    assert.deepEqual(heat.traces[0].z, expectGrid(names[axisY], vals[axisY], names[axisX], vals[axisX]));

    // evaluate and dream the sweep's best model from their forms (the model's dataset is the default)
    const best = result.metrics.best.model;
    await page.waitForFunction((m) => [...document.querySelectorAll('#eval-model option')].some((o) => o.value === m), best);
    await page.selectOption('#eval-model', best);
    assert.equal(await page.$eval('#eval-dataset', (e) => e.value), ds);
    await page.fill('#eval-begin', '500');
    await page.click('#evaluate-submit');
    await waitState(page, 'evaluate');
    assert.equal(await page.$eval('#status', (e) => e.dataset.state), 'succeeded', await page.$eval('#error', (e) => e.textContent));
    const evalId = await page.$eval('#job-id', (e) => e.textContent);
    assert.equal((await (await fetch(`${base}/v1/jobs/${evalId}`)).json()).request.begin, 500);
    await page.selectOption('#dream-model', best);
    assert.equal(await page.$eval('#dream-dataset', (e) => e.value), ds);
    await page.fill('#dream-prefix', '500');
    await page.fill('#dream-steps', '200');
    await page.click('#dream-submit');
    await waitState(page, 'dream');
    assert.equal(await page.$eval('#status', (e) => e.dataset.state), 'succeeded', await page.$eval('#error', (e) => e.textContent));
    const dreamId = await page.$eval('#job-id', (e) => e.textContent);
    await page.waitForFunction(() => document.querySelectorAll('#plots .plot').length > 0);

    // the two ticked jobs side by side: each column its own plots, channel y on one shared y range
    await page.waitForSelector(`#jobs tr[data-id="${dreamId}"] .compare-tick`);
    assert.equal(await page.$eval('#compare-submit', (b) => b.disabled), true);
    await page.check(`#jobs tr[data-id="${evalId}"] .compare-tick`);
    await page.check(`#jobs tr[data-id="${dreamId}"] .compare-tick`);
    assert.equal(await page.$eval('#job-id', (e) => e.textContent), dreamId, 'a tick opened a job');
    await page.click('#compare-submit');
    await page.waitForSelector('#compare[data-ready]');
    const cols = await page.$$eval('#compare .compare-col', (cs) => cs.map((c) => ({
      id: c.dataset.id, kind: c.dataset.kind,
      left: c.getBoundingClientRect().left, top: c.getBoundingClientRect().top,
      metrics: c.querySelectorAll('table.metrics tbody tr').length,
      plots: [...c.querySelectorAll('.plots .plot')].map((d) => ({ name: d.dataset.name, shared: d.dataset.sharedY,
        range: d.layout.yaxis.range, traces: (d.data || []).map((t) => ({ name: t.name, y: t.y })) })),
    })));
    assert.equal(cols.length, 2);
    assert.deepEqual(cols.map((c) => c.id), [evalId, dreamId]);
    assert.deepEqual(cols.map((c) => c.kind), ['evaluate', 'dream']);
    assert.ok(cols[1].left > cols[0].left + 100 && Math.abs(cols[1].top - cols[0].top) < 2, `columns side by side: ${JSON.stringify(cols.map((c) => [c.left, c.top]))}`);
    assert.ok(cols.every((c) => c.metrics > 0));
    const chA = cols[0].plots.find((p) => p.name === 'y'), chB = cols[1].plots.find((p) => p.name === 'y');
    assert.ok(chA && chB, JSON.stringify(cols.map((c) => c.plots.map((p) => p.name))));
    assert.deepEqual(chA.traces.map((t) => t.name).sort(), ['desired', 'predicted']);
    assert.deepEqual(chB.traces.map((t) => t.name).sort(), ['generated', 'real']);
    assert.ok(chA.shared && chA.shared === chB.shared, `${chA.shared} / ${chB.shared}`);
    assert.deepEqual(chA.range, chB.range);
    const all = [...chA.traces, ...chB.traces].flatMap((t) => t.y);
    assert.ok(chA.range[0] <= Math.min(...all) && chA.range[1] >= Math.max(...all), `${chA.range} vs ${Math.min(...all)} .. ${Math.max(...all)}`);
    // the main results make way for the comparison
    assert.equal(await page.$$eval('#plots .plot', (ds) => ds.length), 0);

    // a third tick unticks the oldest; a sweep next to a dream: the leaderboard in its column
    await page.check(`#jobs tr[data-id="${sweepId}"] .compare-tick`);
    assert.deepEqual(await page.$$eval('#jobs .compare-tick', (bs) => bs.filter((b) => b.checked).map((b) => b.closest('tr').dataset.id)).then((a) => a.sort()), [dreamId, sweepId].sort());
    await page.click('#compare-submit');
    await page.waitForSelector('#compare[data-ready]');
    const sweepCol = await page.$eval(`#compare .compare-col[data-id="${sweepId}"]`, (c) => ({
      rows: c.querySelectorAll('table.leaderboard tbody tr').length,
      heat: (c.querySelector('.sweep-plot').data || [])[0].type,
    }));
    assert.deepEqual(sweepCol, { rows: 4, heat: 'heatmap' });
    await page.click('#compare-close');
    assert.equal(await page.$eval('#compare', (e) => e.hidden), true);

    // the result format with per-entry metrics and cost (three parameters, null means): served in
    // place of the sweep's result
    const fake = syntheticSweep();
    const route = (url) => new URL(url).pathname === `/v1/jobs/${sweepId}/result`;
    await page.route(route, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(fake) }));
    await openJob(page, sweepId);
    await page.waitForFunction(() => document.querySelectorAll('#sweep table.leaderboard tbody tr').length === 8);
    const fakeHeads = await page.$$eval('#sweep table.leaderboard th', (ths) => ths.map((t) => t.dataset.key));
    assert.deepEqual(fakeHeads, ['rank', 'param:spectral_radius', 'param:leak_rate', 'param:size', 'metric:free_run_nmse', 'metric:one_step_nmse', 'cost:wall_seconds', 'cost:reservoir_steps']);
    const frees = fake.leaderboard.map((e) => e.metrics.free_run_nmse.mean);
    const finiteFree = frees.filter((v) => v !== null);
    board = await sortBy(page, 'metric:free_run_nmse');
    assert.deepEqual(board.map((r) => r['metric:free_run_nmse'].value), [...finiteFree.sort((a, b) => a - b).map(String), '', '', '']);
    assert.deepEqual(board.slice(5).map((r) => r['metric:free_run_nmse'].text), ['—', '—', '—']);
    board = await sortBy(page, 'metric:free_run_nmse');
    assert.deepEqual(board.map((r) => r['metric:free_run_nmse'].value), [...finiteFree.sort((a, b) => b - a).map(String), '', '', '']);
    board = await sortBy(page, 'cost:wall_seconds');
    assert.deepEqual(board.map((r) => Number(r['cost:wall_seconds'].value)), fake.leaderboard.map((e) => e.cost.wall_seconds).sort((a, b) => a - b));
    // the first score spans more than two decades: log10 with a labelled colour bar; a cell is the
    // lowest mean over the sizes; the pair without a finite value is a gap
    heat = await readSweepPlot(page);
    assert.equal(heat.metric, 'free_run_nmse');
    assert.equal(heat.log, '1');
    assert.equal(heat.xaxis, 'spectral_radius');
    assert.equal(heat.yaxis, 'leak_rate');
    assert.match(heat.traces[0].colorbar, /log₁₀ free_run_nmse/);
    assert.ok(heat.traces[0].ticktext.includes('1e-3'), JSON.stringify(heat.traces[0].ticktext));
    const lowest = (sr, leak) => {
      const v = fake.leaderboard.filter((e) => e.params.spectral_radius === sr && e.params.leak_rate === leak)
        .map((e) => e.metrics.free_run_nmse.mean).filter((x) => x !== null);
      return v.length ? Math.log10(Math.min(...v)) : null;
    };
    assert.deepEqual(heat.traces[0].z, [0.3, 1].map((leak) => [0.8, 1.2].map((sr) => lowest(sr, leak))));
    assert.equal(heat.traces[0].z[1][1], null);
    assert.match(heat.traces[0].customdata[0][0], /best of 2 points/);
    // the other metric, over the size and the leak rate: linear, every cell finite
    await page.selectOption('#sweep .sweep-metric', 'one_step_nmse');
    await page.selectOption('#sweep .sweep-x', 'size');
    heat = await readSweepPlot(page);
    assert.equal(heat.log, '0');
    assert.equal(heat.xaxis, 'size');
    assert.deepEqual(heat.traces[0].x, ['20', '40']);
    assert.ok(heat.traces[0].z.flat().every((v) => typeof v === 'number'));

    // one parameter, in the format without per-entry metrics (nmse, no scores or parameters
    // listed): the NMSE against it, a null mean a gap, on a log axis (3 decades)
    await page.unroute(route);
    const one = { kind: 'sweep', arrays: {}, metrics: { points: 4, seeds: 2, trials: 8, mode: 'free' },
      leaderboard: [[0.1, 1e-3], [0.3, 1e-1], [0.6, 1], [1, null]].map(([leak, m], i) => ({ rank: i + 1, point: i, params: { leak_rate: leak },
        nmse: { mean: m, std: m === null ? null : m / 4, n: 2 }, nmse_per_seed: [m, m] })) };
    await page.route(route, (r) => r.fulfill({ status: 200, contentType: 'application/json', body: JSON.stringify(one) }));
    await openJob(page, sweepId);
    await page.waitForFunction(() => document.querySelectorAll('#sweep table.leaderboard tbody tr').length === 4);
    assert.deepEqual(await page.$$eval('#sweep table.leaderboard th', (ths) => ths.map((t) => t.dataset.key)), ['rank', 'param:leak_rate', 'metric:nmse']);
    const line = await readSweepPlot(page);
    assert.equal(line.kind, 'line');
    assert.equal(line.metric, 'nmse');
    assert.equal(line.traces[0].type, 'scatter');
    assert.deepEqual(line.traces[0].x, [0.1, 0.3, 0.6, 1]);
    assert.deepEqual(line.traces[0].y, [1e-3, 1e-1, 1, null]);
    assert.equal(line.ylog, true);
    assert.equal(await page.$$eval('#sweep .sweep-y', (s) => s.length), 0);
    await page.unroute(route);
    assert.deepEqual(errors, []);
  } finally {
    if (browser) await browser.close();
    await stopServer(proc);
    rmSync(work, { recursive: true, force: true });
  }
});
