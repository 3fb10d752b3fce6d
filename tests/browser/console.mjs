// The console in headless Chromium (scripts/browser-test.sh starts the server and passes
// its address): a bad field refused; the Fig. 10 case at full speed, paused at 50 s, the
// rotary-speed slider to 40 rad/s (stick-slip goes on), then a second run with the speed
// ramped to 90 rad/s (it ends), overlaid; a third with the LQR switched in at 40 s from
// the drive menu (it ends); each run's downloaded time series must equal
// `drillsim run` of its downloaded scenario-as-run file; a screenshot for the README.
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
    const n = 1000000, cols = data.names, s = new Series(cols);
    for (let i0 = 0; i0 < n; i0 += 10000) {
      const rows = [];
      for (let i = i0; i < i0 + 10000; i++) {
        const t = i * 1e-4;
        rows.push(cols.map((c, j) => (j === 0 ? t : c === 'stuck' ? +(Math.sin(t) > 0.9) : 1e3 * Math.sin(t * j) + Math.sin(37 * t))));
      }
      s.push(rows);
    }
    data = s; previous = null; duration = 100;
    const time = () => { const t0 = performance.now(); for (let k = 0; k < 5; k++) PANELS.forEach(drawPanel); return (performance.now() - t0) / 5; };
    view.x0 = 0; view.x1 = 100; const whole = time();
    view.x0 = 40; view.x1 = 41; const zoomed = time();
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
