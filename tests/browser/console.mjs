// The console in headless Chromium (scripts/browser-test.sh starts the server and passes
// its address): a bad field refused; the Fig. 10 case at full speed, paused at 50 s, the
// rotary-speed slider to 40 rad/s (stick-slip goes on), then a second run with the speed
// ramped to 90 rad/s (it ends), overlaid; a third with the LQR switched in at 40 s from
// the drive menu (it ends); each run's downloaded time series must equal
// `drillsim run` of its downloaded scenario-as-run file; a record replayed (uploaded, then
// the example), its rows charted as they arrive and its summary drillsim replay's; a
// screenshot for the README.
import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import { mkdtempSync, readFileSync, mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { tmpdir } from 'node:os';

const [base, drillsim, shot] = process.argv.slice(2);
const work = mkdtempSync(join(tmpdir(), 'drillsim-browser-'));
let passed = 0, failed = 0;
function check(what, ok, detail = '') {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
  if (ok) passed++; else failed++;
}

const context = await chromium.launchPersistentContext(join(work, 'profile'), {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  acceptDownloads: true,
  viewport: { width: 1400, height: 1050 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const failures = [];
try {
  const page = context.pages()[0] || await context.newPage();
  page.on('pageerror', (e) => failures.push('page error: ' + e.message));
  // Offline: every request goes to drillsim itself.
  const outside = [];
  page.on('request', (r) => { if (!r.url().startsWith(base.replace(/\/$/, ''))) outside.push(r.url()); });
  await page.goto(base);
  await page.waitForSelector('#builtin option[value="fig10"]', { state: 'attached' });
  await page.waitForSelector('.field[data-path="operation.wob_n"] input');
  // A bad value is refused next to its field with the CLI's message.
  await page.fill('.field[data-path="operation.wob_n"] input', '-5');
  await page.press('.field[data-path="operation.wob_n"] input', 'Tab');
  const msg = await page.waitForSelector('.field.bad[data-path="operation.wob_n"] .msg', { timeout: 5000 })
    .then((m) => m.textContent()).catch(() => '');
  check('a bad WOB is refused next to the field', msg.includes('operation.wob_n = -5'), msg);
  await page.fill('.field[data-path="operation.wob_n"] input', '175000');
  await page.press('.field[data-path="operation.wob_n"] input', 'Tab');
  await page.waitForFunction(() => !document.querySelector('.field.bad'));

  await page.selectOption('#speed', '0');

  // One run: paused at 50 s, the sliders set, resumed; its metrics, files and the check
  // that `drillsim run` of its scenario as run repeats it.
  async function steeredRun(label, ramp, moves, pauseAt = 50) {
    await page.fill('#pause-at', String(pauseAt));
    const started = Date.now();
    await page.click('#start');
    await page.waitForSelector('body[data-status="paused"]', { timeout: 60000 });
    const t = await page.textContent('#status');
    check(`${label}: the run pauses at ${pauseAt} s`, t.includes(`t = ${pauseAt}.00`), t);
    await page.fill('#ramp', String(ramp));
    for (const [id, value] of moves) {
      await page.$eval('#steer-note', (e) => { e.textContent = ''; });
      if (id === '#drive-kind') {
        await page.selectOption(id, value);
        await page.click('#drive-switch');
      } else await page.fill(id, String(value));
      await page.waitForFunction(() => document.getElementById('steer-note').textContent.includes('applied at'));
    }
    await page.click('#pause');
    await page.waitForSelector('body[data-status="done"]', { timeout: 120000 });
    console.log(`${label}: done in ${((Date.now() - started) / 1000).toFixed(1)} s wall`);
    const m = {};
    for (const k of ['stick_slip', 'ssi', 'stuck_fraction']) m[k] = await page.textContent('#m-' + k);
    const alarms = await page.$$eval('#alarms li[data-kind="schedule"]', (l) => l.map((x) => x.textContent));
    check(`${label}: the live changes are listed as schedule events`, alarms.length === moves.length, alarms.join(' | '));
    const csv = await download('#dl-timeseries-csv', label + '-timeseries.csv');
    const toml = await download('#dl-scenario-toml', label + '-scenario.toml');
    const summary = JSON.parse(readFileSync(await download('#dl-summary-json', label + '-summary.json'), 'utf8'));
    check(`${label}: the metrics table shows summary.json's SSI`, m.ssi === summary.metrics.ssi.toFixed(3), `${m.ssi} vs ${summary.metrics.ssi}`);
    const text = readFileSync(toml, 'utf8');
    check(`${label}: the scenario as run has the live changes`, (text.match(/note = "live"/g) || []).length === moves.length);
    const out = join(work, label + '-rerun');
    execFileSync(drillsim, ['run', toml, '--quiet', '--out', out]);
    const a = readFileSync(csv, 'utf8').trim().split('\n'), b = readFileSync(join(out, 'timeseries.csv'), 'utf8').trim().split('\n');
    let worst = 0;
    const identical = a.length === b.length && a.every((l, i) => l === b[i]);
    if (!identical && a.length === b.length) {
      for (let i = 1; i < a.length; i++) {
        const x = a[i].split(','), y = b[i].split(',');
        for (let j = 0; j < x.length; j++) worst = Math.max(worst, Math.abs(+x[j] - +y[j]) / Math.max(1, Math.abs(+y[j])));
      }
    }
    check(`${label}: the downloaded CSV equals drillsim run of the scenario as run`, identical || (a.length === b.length && worst < 1e-9),
      identical ? `identical, ${a.length - 1} rows` : `rows ${a.length} vs ${b.length}, worst relative difference ${worst}`);
    return m;
  }
  async function download(id, name) {
    const [d] = await Promise.all([page.waitForEvent('download'), page.click(id)]);
    const path = join(work, name);
    await d.saveAs(path);
    return path;
  }
  // The gesture: 40 rad/s at 50 s. Below the linear threshold (44.4 rad/s, README)
  // steady drilling is unstable: the stick-slip goes on, as the table must say.
  const m40 = await steeredRun('40 rad/s', 0, [['#rpm', 40]]);
  check('40 rad/s: the metrics table shows the stick-slip goes on', m40.stick_slip === 'yes',
    `stick-slip ${m40.stick_slip}, SSI ${m40.ssi}, stuck fraction ${m40.stuck_fraction}`);
  // Out of stick-slip by hand: the speed ramped to 90 rad/s over 10 s (mitigate-rpm's
  // schedule, given live), overlaid on the first run.
  const m90 = await steeredRun('90 rad/s', 10, [['#rpm', 90]]);
  check('90 rad/s: the metrics table shows the stick-slip ended', m90.stick_slip === 'no' && +m90.stuck_fraction === 0,
    `stick-slip ${m90.stick_slip}, SSI ${m90.ssi}, stuck fraction ${m90.stuck_fraction}`);
  // Replay: a 20 s Fig. 10 observer run's record uploaded, replayed at 10× its time (the
  // rows arrive while it runs), the summary's SSI the one `drillsim replay` gives.
  const recDir = join(work, 'recorded');
  execFileSync(drillsim, ['run', 'fig10-observer', '--set', 'simulation.duration_s=20', '--set', 'simulation.metrics_window_s=5', '--quiet', '--out', recDir]);
  const record = join(recDir, 'record.csv');
  execFileSync(drillsim, ['replay', record, '--scenario', 'fig10-observer', '--window', '5:20', '--quiet', '--out', join(work, 'replay-cli')]);
  const cli = JSON.parse(readFileSync(join(work, 'replay-cli', 'summary.json'), 'utf8'));
  await page.setInputFiles('#replay-file', record);
  await page.waitForSelector('#replay-start:not([disabled])');
  await page.selectOption('#replay-scenario', 'fig10-observer');
  await page.fill('#replay-window', '5:20');
  await page.selectOption('#replay-speed', '10');
  const replayStarted = Date.now();
  await page.click('#replay-start');
  await page.waitForSelector('body[data-replay="running"]');
  await page.waitForTimeout(700);
  const midway = await page.evaluate(() => ({ n: replayCharts.data.n, status: document.body.dataset.replay }));
  check('replay: rows arrive while the record is replayed', midway.n > 0 && midway.status === 'running', `${midway.n} rows, ${midway.status}`);
  await page.waitForSelector('body[data-replay="done"]', { timeout: 30000 });
  const wall = (Date.now() - replayStarted) / 1000;
  check('replay: paced at 10× the record\'s 20 s', wall > 1.5 && wall < 10, `${wall.toFixed(1)} s wall`);
  const rssi = await page.textContent('#r-ssi');
  const rows = await page.evaluate(() => replayCharts.data.n);
  check('replay: the summary shows drillsim replay\'s SSI', rssi === cli.estimates.ssi.toFixed(3), `${rssi} vs ${cli.estimates.ssi}`);
  check('replay: every update charted', rows === 2001, `${rows} rows`);
  const rms = await page.textContent('#r-rms').catch(() => '');
  check('replay: scored against the recorded bit speed', rms.startsWith(cli.score.bit_speed_rms_rad_s.toFixed(3)), rms);
  // A column the record lacks: the library's message under the form.
  await page.click('#replay .mapping summary');
  await page.fill('#map-table_speed', 'TopRPM:rpm');
  await page.click('#replay-start');
  await page.waitForSelector('#replay-error:not([hidden])');
  const bad = await page.textContent('#replay-error');
  check('replay: a column the record lacks is refused by name', bad.includes('no column `TopRPM`'), bad);
  await page.fill('#map-table_speed', '');
  // The example: a 30 s Fig. 10 run recorded on the server, replayed as fast as possible.
  await page.click('#replay-example');
  await page.waitForFunction(() => document.getElementById('replay-record').textContent.startsWith('fig10-observer-30s'), null, { timeout: 30000 });
  await page.selectOption('#replay-speed', '0');
  await page.click('#replay-start');
  await page.waitForSelector('body[data-replay="done"]', { timeout: 30000 });
  const ex = await page.textContent('#r-record');
  const exWindow = await page.textContent('#r-window');
  check('replay: the example record replays to its summary', ex.includes('3001 samples') && exWindow.startsWith('10.00–30.00'), `${ex}; ${exWindow}`);
  check('no request left drillsim', outside.length === 0, outside.join(' '));
  // The picture: the whole run, the cursor at 60 s on the speed chart.
  const box = await page.locator('#charts canvas').first().boundingBox();
  await page.mouse.move(box.x + 52 + (box.width - 60) * 0.6, box.y + 60);
  await page.waitForTimeout(200);
  if (shot) {
    mkdirSync(join(shot, '..'), { recursive: true });
    await page.screenshot({ path: shot, fullPage: true });
    console.log('wrote ' + shot);
  }
  // Then the LQR (Fig. 11's drive) switched in live at 40 s, from the drive menu.
  const lqr = await steeredRun('LQR', 0, [['#drive-kind', 'lqr']], 40);
  check('LQR at 40 s: the metrics table shows the stick-slip ended', lqr.stick_slip === 'no',
    `stick-slip ${lqr.stick_slip}, SSI ${lqr.ssi}, stuck fraction ${lqr.stuck_fraction}`);
  // 10⁶ rows a series: the time of a frame of the four charts (whole run and zoomed), with
  // the page's own drawing code on synthetic rows. Printed, not asserted (docs/serve.md).
  const frames = await page.evaluate(() => {
    const n = 1000000, cols = runCharts.data.names, s = new Series(cols);
    for (let i0 = 0; i0 < n; i0 += 10000) {
      const rows = [];
      for (let i = i0; i < i0 + 10000; i++) {
        const t = i * 1e-4;
        rows.push(cols.map((c, j) => (j === 0 ? t : c === 'stuck' ? +(Math.sin(t) > 0.9) : 1e3 * Math.sin(t * j) + Math.sin(37 * t))));
      }
      s.push(rows);
    }
    const c = runCharts;
    c.data = s; c.previous = null; c.t0 = 0; c.t1 = 100;
    const time = () => { const t0 = performance.now(); for (let k = 0; k < 5; k++) c.panels.forEach((p) => c.drawPanel(p)); return (performance.now() - t0) / 5; };
    c.view.x0 = 0; c.view.x1 = 100; const whole = time();
    c.view.x0 = 40; c.view.x1 = 41; const zoomed = time();
    return { rows: s.n, whole, zoomed };
  });
  console.log(`charts with ${frames.rows} rows a series: a frame of the four charts ${frames.whole.toFixed(0)} ms (whole run), ${frames.zoomed.toFixed(1)} ms (1 s zoomed)`);
  check('the charts draw 10⁶ rows a series', frames.rows === 1000000 && frames.whole > 0);
  check('no script errors in the page', failures.length === 0, failures.join(' | '));
} catch (e) {
  check('the browser session', false, e.message);
} finally {
  await context.close();
}
console.log(`browser test: ${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
