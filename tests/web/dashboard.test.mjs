// The dashboard in a real browser: Debian's chromium driven by playwright-core against a
// real `herdlab serve` on a free port with a temporary database.
//   node --test tests/web/   (HERDLAB_BIN and HERDLAB_WEB may point elsewhere)
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServer, launchChromium } from '../../web/scripts/browser.mjs';
import { pagePool } from './pages.mjs';
import { tempDir } from './temp.mjs';
import { shot } from './shots.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.HERDLAB_BIN || join(root, 'build/herdlab');
const web = process.env.HERDLAB_WEB || join(root, 'web');

let base, browser, pool, stopServer;

before(async () => {
  // its experiments at the lowest priority: the long ones a test cancels take only the CPU
  // that the browser and the rest of the suite leave
  ({ base, stop: stopServer } = await startServer(bin, join(tempDir(), 'h.db'), web, ['--worker-nice', '19']));
  browser = await launchChromium();
  pool = pagePool(browser);
});

after(async () => {
  await browser?.close();
  await stopServer?.();
});

// a page that records console errors; shut() gives it back for the next test (pages.mjs)
const take = (viewport) => pool.take(viewport, { acceptDownloads: true });
const shut = (page) => pool.give(page);
async function open(path) {
  const page = await take({ width: 1280, height: 900 });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(base + path);
  return { page, errors };
}

async function submitQuick(page, kind, fill = {}) {
  await page.goto(`${base}/#/new?kind=${kind}&quick=1`);
  await page.waitForSelector('#f-trials');
  for (const [k, v] of Object.entries(fill)) await page.fill(`#f-${k}`, String(v));
  await page.click('button[type=submit]');
  await page.waitForURL(/#\/experiment\?id=\d+/);
  await page.waitForFunction(() => /^done/.test(document.querySelector('p.status')?.textContent || ''), null, { timeout: 60000 });
}

test('every view loads without console errors', async () => {
  for (const path of ['/#/experiments', '/#/new', '/#/new?kind=evolution', '/#/replay', '/#/compare']) {
    const { page, errors } = await open(path);
    await page.waitForSelector('h1');
    await shot(page, `${path.replace(/[^a-z]/g, '') || 'home'}.png`);
    assert.deepEqual(errors, [], `${path}: ${errors.join('; ')}`);
    await shut(page);
  }
});

test('an invalid value shows the server message next to its field', async () => {
  const { page } = await open('/#/new?kind=ratio&quick=1');
  await page.fill('#f-trials', '0');
  await page.waitForFunction(() => document.querySelector('#p-trials')?.textContent.includes('must be'));
  assert.match(await page.textContent('#p-trials'), /must be an integer in \[1, 1000000\]/);
  await page.fill('#f-trials', '2');
  await page.waitForFunction(() => document.querySelector('#p-trials')?.textContent === '');
  assert.match(await page.textContent('.estimate'), /trials/);
  await shut(page);
});

test('tiny experiments of each kind end with their plots drawn', async () => {
  const { page, errors } = await open('/#/experiments');
  const cases = [
    ['evaluation', { trials: 2, duration: 10 }, 1],
    ['generalization', { controllers: 'A, P', scenarios: 'active', shepherds: '2, 3', elements: '4', trials: 2, duration: 10 }, 2],
    ['ratio', { controllers: 'A', active_counts: '0, 5', trials: 2, duration: 10 }, 2],
    ['speed', { controllers: 'A', active_speeds: '0.5, 1', trials: 2, duration: 10 }, 2],
    ['noise', { controllers: 'A', scenarios: 'passive, combined', levels: '0, 1', trials: 1, duration: 10 }, 2],
    ['sweep', { controllers: 'A', parameters: '{"sensor_half_angle": [0, 2.5]}', trials: 2, duration: 10 }, 1],
    ['sweep', { controllers: 'A, P', parameters: '{"sensor_half_angle": [0, 2.5], "init_region.side": [200, 300]}', trials: 1, duration: 10 }, 2],
    ['evolution', { generations: 2, population: 4, trials: 1, duration: 10, runs: 2, post_evaluations: 2 }, 2],
  ];
  for (const [kind, fill, panels] of cases) {
    await submitQuick(page, kind, fill);
    // the estimate beside what it took, and its error only for a run of 1 s or more
    const id = new URL(page.url().replace('#/', '')).searchParams.get('id');
    const stored = await (await fetch(`${base}/experiments/${id}`)).json();
    await page.waitForFunction(() => /took/.test(document.querySelector('#x-cost')?.textContent || ''));
    const cost = await page.textContent('#x-cost');
    assert.match(cost, /^estimated .* on \d+ workers( \(×[\d.]+ from \d+ finished runs? here\))? · took /, cost);
    if (stored.wall_seconds < 1) assert.doesNotMatch(cost, /%/, `${kind}: ${cost}`);
    else assert.match(cost, /\(estimate [+−]\d+ %\)/, `${kind}: ${cost}`);
    await page.waitForFunction((n) => document.querySelectorAll('.plot .main-svg').length >= n, panels);
    const n = await page.$$eval('.plot', (ps) => ps.length);
    assert.equal(n, panels, `${kind}: ${n} panels`);
    if (kind === 'generalization') assert.equal(await page.$$eval('.plot .heatmaplayer', (x) => x.length), 2);
    if (kind === 'evolution') {
      // best and mean per run
      assert.equal(await page.$$eval('[data-plot=fitness] .scatterlayer .trace', (x) => x.length), 4);
      // axis titles are drawn (Plotly 3+ ignores titles given as plain strings)
      assert.deepEqual(await page.$$eval('[data-plot=fitness] .xtitle, [data-plot=fitness] .ytitle', (x) => x.map((t) => t.textContent)), ['generation', 'F (lower is better)']);
      // its legend sits under the x-axis title, not on it, and inside the figure
      const box = (sel) => page.$eval(`[data-plot=fitness] ${sel}`, (x) => { const r = x.getBoundingClientRect(); return { top: r.top, bottom: r.bottom }; });
      const [title, legend, figure] = [await box('.xtitle'), await box('.legend'), await box('.main-svg')];
      assert.ok(legend.top >= title.bottom - 1, `the legend (from ${legend.top}) on the axis title (to ${title.bottom})`);
      assert.ok(legend.bottom <= figure.bottom + 1, `the legend (to ${legend.bottom}) below the figure (to ${figure.bottom})`);
      await page.waitForSelector('table.controller');
    }
    if (kind === 'sweep' && panels === 2) assert.equal(await page.$$eval('.plot .heatmaplayer', (x) => x.length), 2);
    if (kind === 'sweep' && panels === 1) assert.equal(await page.$$eval('.plot .scatterlayer .trace', (x) => x.length), 1);
    if (kind === 'noise') assert.equal(await page.$$eval('[data-plot] .scatterlayer .trace', (x) => x.length), 2 * 4);
    await shot(page, `results-${kind}.png`, { fullPage: true });
  }
  assert.deepEqual(errors, []);
  await shut(page);
});

test('the progress bar moves while an experiment runs', async () => {
  const r = await fetch(`${base}/experiments`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ kind: 'ratio', name: 'long', params: { trials: 20, duration: 600 } }) });
  const { id } = await r.json();
  const { page } = await open('/#/experiments');
  const bar = `tr[data-id="${id}"] progress`;
  await page.waitForSelector(bar);
  const first = Number(await page.getAttribute(bar, 'value'));
  await page.waitForFunction(([sel, v]) => Number(document.querySelector(sel)?.value) > v, [bar, first], { timeout: 30000 });
  await shot(page, 'experiments.png');
  await fetch(`${base}/experiments/${id}/cancel`, { method: 'POST' });
  await shut(page);
});

test('the replay plays, pauses and scrubs', async () => {
  const { page, errors } = await open('/#/replay?controller=P&shepherds=3&active=5&passive=5&seed=2&duration=60');
  await page.waitForFunction(() => document.querySelector('#r-play')?.disabled === false);
  const frame = () => page.$eval('#r-info', (e) => Number(e.dataset.frame));
  assert.equal(await frame(), 0, 'starts at frame 0');
  const pixels = () => page.$eval('canvas', (c) => c.toDataURL());
  const before = await pixels();
  await page.click('#r-play');
  await page.waitForFunction(() => Number(document.querySelector('#r-info')?.dataset.frame) > 5);
  assert.notEqual(await pixels(), before, 'the canvas changes while playing');
  await page.click('#r-play');  // pause
  await page.waitForFunction(() => document.querySelector('#r-play')?.textContent === 'Play');
  const paused = await frame();
  await page.waitForTimeout(300);  // nothing may move while paused
  assert.equal(await frame(), paused, 'paused');
  await page.$eval('#r-scrub', (e) => { e.value = '100'; e.dispatchEvent(new Event('input')); });
  assert.equal(await frame(), 100, 'the scrubber seeks');
  assert.match(await page.textContent('#r-info'), /t = 10\.0 s, inside \d+ %/);
  assert.equal(await page.getAttribute('#r-csv', 'download'), 'trajectory.csv');
  // at the end the button reads Play again, and plays it from the start
  const last = await page.$eval('#r-scrub', (e) => Number(e.max));
  await page.selectOption('#r-speed', '100');
  await page.$eval('#r-scrub', (e) => { e.value = String(Number(e.max) - 3); e.dispatchEvent(new Event('input')); });
  await page.click('#r-play');
  await page.waitForFunction(() => document.querySelector('#r-play')?.textContent === 'Play', null, { timeout: 30000 });
  assert.equal(await frame(), last, 'stopped at the last frame');
  await page.click('#r-play');
  await page.waitForFunction((end) => { const f = Number(document.querySelector('#r-info')?.dataset.frame); return f > 0 && f < end; }, last, { timeout: 30000 });
  await page.click('#r-play');  // pause
  await shot(page, 'replay.png');
  assert.deepEqual(errors, [], errors.join('; '));
  await shut(page);
});

test('compare overlays the experiments chosen in the list', async () => {
  const ids = [];
  for (const seed of [1, 2]) {
    const r = await fetch(`${base}/experiments`, { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ kind: 'speed', name: `cmp ${seed}`, seed, params: { controllers: ['A'], active_speeds: [0.5, 1], trials: 2, duration: 5 } }) });
    ids.push((await r.json()).id);
  }
  for (const id of ids) await (await fetch(`${base}/experiments/${id}/events`)).text();  // to the end
  const { page, errors } = await open('/#/experiments?kind=speed');
  for (const id of ids) await page.check(`tr[data-id="${id}"] input.pick`);
  await page.click('#compare');
  await page.waitForURL(/#\/compare\?ids=/);
  // one kind: its own figures with both experiments on the same axes (box plots side by side)
  await page.waitForSelector('#c-overlay [data-plot=completion] .main-svg');
  await page.waitForSelector('#c-overlay [data-plot=success] .barlayer .trace');
  // (5 s trials rarely complete: the boxes are counted in the figure's data, not in its drawing)
  assert.deepEqual(await page.$eval('#c-overlay [data-plot=completion]', (d) => d.data.map((t) => t.type)), ['box', 'box']);
  assert.equal(await page.$$eval('#c-overlay [data-plot=success] .barlayer .trace', (t) => t.length), 2);
  await shot(page, 'compare.png');
  // and controllers, on the same trials
  await page.goto(`${base}/#/compare`);
  await page.fill('#c-controllers', 'A, P');
  await page.click('#c-go');
  await page.waitForSelector('[data-plot=compare] .barlayer .trace', { timeout: 60000 }).catch(async (e) => {
    throw new Error(`${e.message}; page says: ${await page.textContent('main')}`);
  });
  const bars = await page.$$eval('[data-plot=compare] .barlayer .trace .point', (t) => t.length);
  assert.equal(bars, 2 * 2);  // success and completion for each controller
  assert.match(page.url(), /#\/compare\?controllers=A%2C\+P|#\/compare\?controllers=A,\+?P/);
  assert.deepEqual(errors, []);
  await shut(page);
});

test('a phone-sized screen: no sideways scrolling, and every control reachable by keyboard', async () => {
  const page = await take({ width: 390, height: 844 });
  for (const path of ['/#/experiments', '/#/new?kind=noise', '/#/replay']) {
    await page.goto(base + path);
    await page.waitForSelector('h1');
    const [scroll, width] = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
    assert.ok(scroll <= width + 1, `${path}: ${scroll} px wide on a ${width} px screen`);
  }
  // Tab reaches the form's fields in order
  await page.goto(base + '/#/new?kind=evaluation');
  await page.waitForSelector('#f-trials');
  const focused = new Set();
  for (let i = 0; i < 30; i++) {
    await page.keyboard.press('Tab');
    focused.add(await page.evaluate(() => document.activeElement?.id || document.activeElement?.tagName));
  }
  for (const id of ['f-kind', 'f-name', 'f-trials', 'f-duration']) assert.ok(focused.has(id), `${id} is not reachable by Tab`);
  await shot(page, 'phone-new.png');
  await shut(page);
});

test('CSV links download files with the right header', async () => {
  const { page } = await open('/#/experiments');
  await submitQuick(page, 'speed', { controllers: 'A', active_speeds: '1', trials: 2, duration: 5 });
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('a[href$="trials.csv"]')]);
  const path = await download.path();
  const { readFileSync } = await import('node:fs');
  const text = readFileSync(path, 'utf8');
  assert.equal(text.split('\n')[0], 'experiment_id,kind,cell,controller,scenario,m,n_a,n_p,active_speed,trial,seed,success,completion_time,fitness');
  assert.equal(text.trim().split('\n').length, 3);
  assert.match(download.suggestedFilename(), /^experiment-\d+-speed__quick_-trials\.csv$/);
  await shut(page);
});
