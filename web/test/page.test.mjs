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
function startServer(dataDir) {
  return new Promise((resolvePromise, reject) => {
    const proc = spawn(bin, ['serve', '--host', '127.0.0.1', '--port', '0', '--data-dir', dataDir, '--web-dir', webDir,
      '--workers', '1', '--job-threads', '2', '--grace', '1', '--quiet'], { stdio: ['ignore', 'pipe', 'pipe'] });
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

test('the page submits a simulation and an experiment and plots the map, the paths and the metrics', { timeout: 120000 }, async () => {
  assert.ok(existsSync(bin), `no rcnav binary at ${bin} (set RCNAV_BIN)`);
  assert.ok(existsSync(join(webDir, 'node_modules', 'plotly.js-dist-min', 'plotly.min.js')), 'run scripts/setup.sh (npm packages)');
  const work = mkdtempSync(join(tmpdir(), 'rcnav-web-'));
  const { proc, base } = await startServer(join(work, 'data'));
  let browser;
  try {
    // a fresh --user-data-dir (playwright passes it to Chromium itself)
    browser = await chromium.launchPersistentContext(join(work, 'profile'), {
      executablePath: chromiumPath,
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
        '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    });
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
    assert.deepEqual(errors, []);
  } finally {
    if (browser) await browser.close();
    await stopServer(proc);
    rmSync(work, { recursive: true, force: true });
  }
});
