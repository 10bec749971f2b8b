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
