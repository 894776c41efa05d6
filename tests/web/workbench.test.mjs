// The dashboard as a workbench, in Debian's chromium at 1400×900 and 390×844
// against a real `herdlab serve` (free port, temporary database). Every page fails its
// test on a console error. Tests run in order: the first sees an empty database.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync, mkdtempSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServer, launchChromium } from '../../web/scripts/browser.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const bin = process.env.HERDLAB_BIN || join(root, 'build/herdlab');
const web = process.env.HERDLAB_WEB || join(root, 'web');

const shots = process.env.HERDLAB_SCREENSHOTS || join(root, 'build/screenshots');
mkdirSync(shots, { recursive: true });
const DESKTOP = { width: 1400, height: 900 };
const PHONE = { width: 390, height: 844 };
const BIG_SEED = '11420645306540834887';  // above 2^53: a JS number would make it ...835000

let server, base, browser;
const pages = [];

before(async () => {
  const dir = mkdtempSync(join(tmpdir(), 'herdlab-web13-'));
  ({ server, base } = await startServer(bin, join(dir, 'h.db'), web));
  browser = await launchChromium();
});

after(async () => {
  await browser?.close();
  server?.kill('SIGTERM');
});

// a page that fails on any console error (checked by done()); `allow` only for the
// browser's own log line of an answer the test asks for (a 400 from an invalid form)
async function open(path, viewport = DESKTOP, allow = null) {
  const page = await browser.newPage({ viewport, acceptDownloads: true });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error' && !(allow && allow.test(m.text()))) errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('dialog', (d) => d.accept());
  page.done = async () => { assert.deepEqual(errors, [], errors.join('; ')); await page.close(); };
  pages.push(page);
  await page.goto(base + path);
  return page;
}

const api = async (path, init) => {
  const r = await fetch(base + path, init);
  const text = await r.text();
  return { status: r.status, text, json: /json/.test(r.headers.get('content-type') || '') && text ? JSON.parse(text) : null };
};
const post = (path, body) => api(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: typeof body === 'string' ? body : JSON.stringify(body) });
async function submit(spec) {
  const r = await post('/experiments', spec);
  assert.equal(r.status, 201, r.text);
  return r.json.id;
}
const toEnd = async (id) => { await (await fetch(`${base}/experiments/${id}/events`)).text(); };
async function until(fn, what, ms = 30000) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}
const speedSpec = (name, seed) => ({ kind: 'speed', name, seed, params: { controllers: ['A'], active_speeds: [0.5, 1], trials: 6, duration: 300 } });

async function noSidewaysScroll(page, what) {
  const [scroll, width] = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
  assert.ok(scroll <= width + 1, `${what}: ${scroll} px wide on a ${width} px screen`);
}

test('an empty list says what to do, and Plotly is not loaded for it', async () => {
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments', viewport);
    await page.waitForSelector('#empty');
    assert.match(await page.textContent('#empty'), /No experiment yet: submit one or pick a preset/);
    assert.equal(await page.$$eval('#empty a', (as) => as.length), 2);
    assert.equal(await page.evaluate(() => performance.getEntriesByType('resource').filter((r) => r.name.includes('plotly')).length), 0);
    assert.equal(await page.title(), 'Experiments · herdlab');
    assert.equal(await page.getAttribute('nav a[href="#/experiments"]', 'aria-current'), 'page');
    await page.done();
  }
});

test('the list is sorted on the server, across pages, with aria-sort on the header', async () => {
  // 22 experiments: by name, "eval A+P" (submitted last) comes right before "eval P" (first)
  const ids = [await submit({ kind: 'evaluation', name: 'eval P', params: { trials: 1, duration: 1 } })];
  for (let i = 0; i < 20; i++) ids.push(await submit({ kind: 'evaluation', name: `zz ${String(i).padStart(2, '0')}`, params: { trials: 1, duration: 1 } }));
  ids.push(await submit({ kind: 'evaluation', name: 'eval A+P', params: { trials: 1, duration: 1 } }));
  for (const id of ids) await toEnd(id);
  const page = await open('/#/experiments');
  await page.waitForSelector('table.experiments');
  assert.equal(await page.getAttribute('th[data-sort=created]', 'aria-sort'), 'descending');
  await page.click('th[data-sort=name] button');
  await page.waitForFunction(() => document.querySelector('th[data-sort=name]')?.getAttribute('aria-sort') === 'ascending');
  const q = new URLSearchParams(page.url().split('?')[1]);
  assert.deepEqual([q.get('sort'), q.get('order')], ['name', 'asc']);
  const names = await page.$$eval('table.experiments tbody td.name a', (as) => as.map((a) => a.textContent));
  assert.deepEqual(names.slice(0, 2), ['eval A+P', 'eval P']);
  assert.equal(names.length, 20);
  assert.equal(await page.getAttribute('th[data-sort=created]', 'aria-sort'), 'none');
  // again: descending
  await page.click('th[data-sort=name] button');
  await page.waitForFunction(() => document.querySelector('th[data-sort=name]')?.getAttribute('aria-sort') === 'descending');
  assert.equal(await page.textContent('table.experiments tbody tr:first-child td.name a'), 'zz 19');
  // the summary columns: key parameters, success, completed, median completion, best F
  const heads = await page.$$eval('table.experiments thead th', (ths) => ths.map((t) => t.textContent.replace(/ [▲▼]$/, '')));
  for (const h of ['Key parameters', 'Success', 'Completed', 'Median completion', 'Best F']) assert.ok(heads.includes(h), `${h} in ${heads}`);
  assert.equal(await page.textContent(`tr[data-id="${ids[20]}"] td.key-params`), '1 × 1 s · A+P · m 3 · n_a 5 · n_p 5');
  assert.equal(await page.textContent(`tr[data-id="${ids[20]}"] td.best-f`), '—');
  // the whole list (not only this page) as CSV from the server, in this order
  assert.equal(await page.getAttribute('#list-csv', 'href'), '/experiments.csv?sort=name&order=desc');
  const csv = await page.evaluate(async () => (await fetch(document.querySelector('#list-csv').href)).text());
  assert.equal(csv.split('\n')[0], 'id,name,kind,status,created_at,started_at,finished_at,duration_s,estimate_s,eta_s,trials_done,trials_total,'
    + 'trials_stored,mean_success,completed_share,median_completion_time,best_fitness,trials,duration,key_params');
  const { total } = (await api('/experiments?limit=1')).json;
  assert.equal(csv.trim().split('\n').length, total + 1);
  assert.match(csv.split('\n')[1], /^\d+,zz 19,evaluation,done,/);
  assert.equal(await page.getAttribute('#list-csv', 'download'), 'experiments.csv');
  await page.done();
});

test('bulk delete removes the experiments ticked', async () => {
  const a = await submit({ kind: 'evaluation', name: 'to delete 1', params: { trials: 1, duration: 1 } });
  const b = await submit({ kind: 'evaluation', name: 'to delete 2', params: { trials: 1, duration: 1 } });
  await toEnd(a); await toEnd(b);
  const page = await open('/#/experiments?name=to%20delete');
  await page.waitForSelector(`tr[data-id="${a}"]`);
  await page.check(`tr[data-id="${a}"] input.pick`);
  await page.check(`tr[data-id="${b}"] input.pick`);
  await page.click('#bulk-delete');
  await page.waitForSelector('#empty');
  assert.equal((await api(`/experiments/${a}`)).status, 404);
  assert.equal((await api(`/experiments/${b}`)).status, 404);
  await page.done();
});

test('on a phone the list is one card per experiment with its actions in view', async () => {
  const page = await open('/#/experiments', PHONE);
  await page.waitForSelector('table.experiments');
  await noSidewaysScroll(page, 'list');
  await page.screenshot({ path: join(shots, 'phone-experiments.png') });
  const rects = await page.$$eval('table.experiments tbody tr', (trs) => trs.slice(0, 3).map((tr) => {
    const buttons = [...tr.querySelectorAll('td.actions a, td.actions button')].map((b) => b.getBoundingClientRect());
    return { row: tr.getBoundingClientRect().width, actions: buttons.map((r) => [r.left, r.right, r.width]) };
  }));
  for (const r of rects) {
    assert.ok(r.row <= 390, `a card ${r.row} px wide`);
    assert.ok(r.actions.length >= 2);
    for (const [left, right, width] of r.actions) assert.ok(left >= 0 && right <= 390 && width > 0, `an action at ${left}–${right}`);
  }
  // the sort buttons are a line above the cards, seen where the keyboard reaches them
  const sorts = await page.$$eval('th[data-sort] button', (bs) => bs.map((b) => { const r = b.getBoundingClientRect(); return [r.width, r.height, r.right]; }));
  assert.ok(sorts.length >= 10);
  for (const [width, height, right] of sorts) assert.ok(width > 10 && height > 10 && right <= 390, `a sort button ${width}×${height} ending at ${right}`);
  await page.done();
});

test('on a desktop the list\'s actions are in view even when the table is wider than the window', async () => {
  const page = await open('/#/experiments', { width: 1024, height: 768 });
  await page.waitForSelector('table.experiments td.actions button');
  const [right, width] = await page.evaluate(() => [
    Math.max(...[...document.querySelectorAll('table.experiments tbody tr:first-child td.actions a, table.experiments tbody tr:first-child td.actions button')].map((b) => b.getBoundingClientRect().right)),
    window.innerWidth]);
  assert.ok(right <= width, `the last action ends at ${right} px in a ${width} px window`);
  await page.done();
});

test('the preset picker fills the form, shows that preset\'s estimate and stays selected', async () => {
  const { presets } = (await api('/presets')).json;
  const noise = presets.find((p) => p.name === 'noise' && p.quick);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/new', viewport);
    await page.waitForSelector('#f-preset option[value="noise:quick"]', { state: 'attached' });
    await page.selectOption('#f-preset', 'noise:quick');
    await page.waitForSelector('#f-levels');
    const want = `${noise.estimate.trials.toLocaleString('en')} trials`;
    await page.waitForFunction((w) => document.querySelector('#estimate')?.textContent.startsWith(w), want);
    assert.equal(await page.$eval('#f-preset', (s) => s.value), 'noise:quick');
    assert.equal(await page.isChecked('#f-quick'), true);
    assert.equal(await page.inputValue('#f-levels'), noise.spec.params.levels.join(', '));
    assert.equal(await page.inputValue('#f-name'), noise.spec.name);
    assert.equal(await page.$eval('#f-kind', (s) => s.value), 'noise');
    // it says what scale it is and how long it takes here
    assert.ok(noise.description.length > 0);
    assert.equal(await page.textContent('#preset-about'), noise.description);
    await noSidewaysScroll(page, 'new');
    await page.done();
  }
});

test('the form: errors next to their fields with aria-invalid, focus on the first, and a confirmation above 10 minutes', async () => {
  const page = await open('/#/new?kind=ratio', DESKTOP, /^Failed to load resource: the server responded with a status of 400/);
  await page.waitForSelector('#f-trials');
  assert.equal(await page.title(), 'New experiment · herdlab');
  await page.fill('#f-name', '');
  await page.fill('#f-trials', '0');
  await page.click('#f-submit');
  await page.waitForFunction(() => document.querySelector('#f-trials')?.getAttribute('aria-invalid') === 'true');
  assert.match(await page.textContent('#p-trials'), /must be an integer in \[1, 1000000\]/);
  assert.match(await page.getAttribute('#f-trials', 'aria-describedby'), /p-trials/);
  assert.match(await page.textContent('#p-name'), /\S/);
  assert.equal(await page.getAttribute('#f-name', 'aria-invalid'), 'true');
  assert.equal(await page.evaluate(() => document.activeElement.id), 'f-name');
  // the published scale of a generalization (hours): asked first
  await page.goto(`${base}/#/new?kind=generalization`);
  await page.waitForSelector('#f-elements');
  await page.waitForFunction(() => /trials/.test(document.querySelector('#estimate')?.textContent));
  await page.click('#f-submit');
  await page.waitForSelector('#confirm:not([hidden]) #f-confirm');
  assert.match(page.url(), /#\/new/);
  assert.match(await page.textContent('#confirm'), /Queue it anyway/);
  await page.click('#f-confirm');
  await page.waitForURL(/#\/experiment\?id=\d+/);
  const id = Number(new URL(page.url().replace('#/', '')).searchParams.get('id'));
  await post(`/experiments/${id}/cancel`, {});
  // a kind switch keeps what was typed
  await page.goto(`${base}/#/new?kind=speed`);
  await page.waitForSelector('#f-trials');
  await page.fill('#f-trials', '7');
  await page.click('#f-quick');
  await page.waitForFunction(() => document.querySelector('#f-quick')?.checked);
  assert.equal(await page.inputValue('#f-trials'), '7');
  await page.done();
});

test('a seed above 2^53 is kept exact from the form to the run page', async () => {
  const page = await open('/#/new?kind=evaluation&quick=1');
  await page.waitForSelector('#f-seed');
  await page.fill('#f-seed', BIG_SEED);
  await page.fill('#f-trials', '1');
  await page.fill('#f-duration', '2');
  await page.click('#f-submit');
  await page.waitForURL(/#\/experiment\?id=\d+/);
  const id = new URL(page.url().replace('#/', '')).searchParams.get('id');
  assert.match((await api(`/experiments/${id}`)).text, new RegExp(`"seed":${BIG_SEED}[,}]`));
  await page.waitForSelector('table.spec');
  assert.ok((await page.$$eval('table.spec tr', (trs) => trs.map((t) => t.textContent))).includes(`seed${BIG_SEED}`));
  // and in a replay: the request carries the seed digit for digit
  const sent = [];
  page.on('request', (r) => { if (r.url().endsWith('/trials')) sent.push(r.postData()); });
  await page.goto(`${base}/#/replay?controller=A%2BP&seed=${BIG_SEED}&duration=5`);
  await page.waitForFunction(() => document.querySelector('#r-play')?.disabled === false);
  assert.equal(await page.inputValue('#r-seed'), BIG_SEED);
  assert.match(sent[0], new RegExp(`"seed":${BIG_SEED}[,}]`));
  await page.done();
});

test('the replay fits every frame, has a scale bar and draws sensor cones', async () => {
  for (const viewport of [DESKTOP, PHONE]) {
    // the case of the issue: 300 s of A+P, seed 3 (284 of 3001 frames had a body off the canvas)
    const page = await open('/#/replay?controller=A%2BP&shepherds=3&active=5&passive=5&seed=3&duration=300', viewport);
    await page.waitForFunction(() => document.querySelector('#r-play')?.disabled === false, null, { timeout: 30000 });
    assert.equal(await page.$eval('canvas', (c) => c.dataset.offCanvas), '0');
    const cm = Number(await page.$eval('canvas', (c) => c.dataset.scaleCm));
    assert.ok([1, 2, 5].includes(cm / 10 ** Math.floor(Math.log10(cm))), `scale bar of ${cm} cm`);
    // cones: translucent pixels in a reading's colour (a ray would leave none)
    const translucent = await page.$eval('canvas', (c) => {
      const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
      let n = 0;
      for (let i = 0; i < d.length; i += 4) if (d[i + 3] > 0 && d[i + 3] < 255) n++;
      return n;
    });
    assert.ok(translucent > 100, `${translucent} translucent pixels`);
    if (viewport === DESKTOP) await page.screenshot({ path: join(shots, 'replay-fitted.png'), fullPage: true });
    await noSidewaysScroll(page, 'replay');
    await page.done();
  }
});

test('a run page: every trial links to its exact replay, the world diff, clone into the form, partial cells', async () => {
  const id = await submit({ kind: 'ratio', name: 'wide sensor', seed: 5, world: { sensor_half_angle: 5 },
    params: { controllers: ['A'], active_counts: [0, 10], trials: 3, duration: 20 } });
  await toEnd(id);
  const page = await open(`/#/experiment?id=${id}&cell=1`);
  await page.waitForSelector('table.trials');
  assert.equal(await page.title(), `wide sensor · experiment ${id} · herdlab`);
  const hrefs = await page.$$eval('table.trials a.replay', (as) => as.map((a) => a.getAttribute('href')));
  assert.deepEqual(hrefs, [0, 1, 2].map((i) => `#/replay?experiment=${id}&cell=1&trial=${i}`));
  assert.deepEqual(await page.$$eval('tr[data-path=sensor_half_angle] td', (tds) => tds.map((t) => t.textContent)), ['2.5', '5']);
  assert.equal(await page.$$eval('table.world-diff tbody tr', (t) => t.length), 1);
  await page.screenshot({ path: join(shots, 'run-page.png'), fullPage: true });
  // every cell row links to its trials
  assert.deepEqual(await page.$$eval('table.cells tbody a', (as) => as.map((a) => a.getAttribute('href'))),
    [0, 1].map((c) => `#/experiment?id=${id}&cell=${c}`));
  // box plots from the trials: every completed trial is a point of its box, the never-completed counted on it
  const { trials } = (await api(`/experiments/${id}/trials`)).json;
  await page.waitForSelector('[data-plot=completion] .main-svg');
  const drawn = await page.$eval('[data-plot=completion]', (d) => ({ y: d.data.flatMap((t) => t.y), notes: d.layout.annotations.map((a) => a.text), q1: d.data.some((t) => t.q1) }));
  assert.equal(drawn.y.length, trials.filter((t) => t.completion_time != null).length);
  assert.equal(drawn.q1, false, 'boxes come from the trials, not from quartiles');
  assert.deepEqual(drawn.notes, [0, 1].map((c) => `never ${trials.filter((t) => t.cell === c && t.completion_time == null).length}`));
  assert.deepEqual(await page.$$eval('[data-plot=completion] .xtitle, [data-plot=completion] .ytitle', (x) => x.map((t) => t.textContent)),
    ['active elements n_a', 'completion time (s)']);
  // the exact replay of trial 2 (any index, not only 0)
  await page.click('table.trials tr[data-trial="2"] a.replay');
  await page.waitForSelector('#r-check');
  assert.match(await page.textContent('#r-check'), /reproduces the stored outcome exactly/);
  assert.equal(await page.inputValue('#r-seed'), trials.find((t) => t.cell === 1 && t.trial === 2).seed);
  assert.equal(await page.inputValue('#r-active'), '10');
  // running the form after it says that this is a new trial in today's default world
  await page.click('main form button[type=submit]');
  await page.waitForSelector('#r-new-trial');
  assert.match(await page.textContent('#r-new-trial'), new RegExp(`not experiment ${id}'s stored world`));
  assert.equal(await page.$('#r-check'), null);
  // clone into the form
  await page.goto(`${base}/#/experiment?id=${id}`);
  await page.click('#x-clone');
  await page.waitForSelector('#f-world');
  assert.equal(await page.inputValue('#f-name'), 'wide sensor (clone)');
  assert.equal(await page.inputValue('#f-trials'), '3');
  assert.equal(await page.inputValue('#f-seed'), '5');
  assert.deepEqual(JSON.parse(await page.inputValue('#f-world')), { sensor_half_angle: 5 });
  await page.done();
});

test('a cancelled experiment shows the cells it has trials of; the duration in the list is live', async () => {
  const id = await submit({ kind: 'ratio', name: 'cancel me', params: { controllers: ['A'], active_counts: [0, 10], trials: 20000, duration: 1500 } });
  // 40,000 trials of 1500 s: hours of work, so it is still running when the cancel comes on any machine
  await until(async () => (await api(`/experiments/${id}`)).json.status === 'running', 'running');
  const list = await open('/#/experiments');
  const cell = `tr[data-id="${id}"] td.duration`;
  await list.waitForSelector(cell);
  const first = await list.textContent(cell);
  await list.waitForFunction(([sel, was]) => document.querySelector(sel)?.textContent !== was, [cell, first], { timeout: 10000 });
  await list.done();
  await until(async () => (await api(`/experiments/${id}`)).json.progress.done >= 5, '5 trials');
  const cancel = await post(`/experiments/${id}/cancel`, {});
  assert.equal(cancel.status, 202, cancel.text);
  // a running trial stops within a simulated second; the serve workers run niced, so allow for load
  await until(async () => (await api(`/experiments/${id}`)).json.status === 'cancelled', 'cancelled', 90000);
  const rows = (await api(`/experiments/${id}/trials.csv`)).text.trim().split('\n').length - 1;
  const page = await open(`/#/experiment?id=${id}`);
  await page.waitForSelector('table.cells');
  const shown = await page.$$eval('table.cells tbody tr', (trs) => trs.map((t) => t.textContent));
  assert.ok(shown.length >= 1);
  assert.ok(shown.some((t) => /of 20000 \(partial\)/.test(t)), shown.join(' | '));
  const counted = await page.$$eval('table.cells tbody tr td:nth-child(7)', (tds) => tds.reduce((s, t) => s + parseInt(t.textContent, 10), 0));
  assert.equal(counted, rows);
  assert.match(await page.textContent('#x-status'), /^cancelled/);
  assert.ok(await page.$('#x-resume'));
  await page.done();
});

test('plots: no cloud upload, no logo, titles clear of the toolbar, toolbars out of the tab order', async () => {
  const id = await submit({ kind: 'noise', name: 'noise panels', params: { controllers: ['A'], scenarios: ['passive'], levels: [0, 1], trials: 1, duration: 5 } });
  await toEnd(id);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${id}`, viewport);
    await page.waitForSelector('.plot .main-svg');
    await page.hover('.plot');
    assert.equal(await page.$$eval('.modebar-btn', (b) => b.filter((x) => /share|cloud|chart studio/i.test(x.getAttribute('data-title') || '')).length), 0);
    assert.equal(await page.$$eval('.modebar-btn--logo', (b) => b.length), 0);
    assert.ok(await page.$$eval('.modebar-btn', (b) => b.length) > 0);
    assert.equal(await page.$$eval('.modebar-btn', (b) => b.filter((x) => x.getAttribute('tabindex') !== '-1').length), 0);
    const overlaps = await page.$$eval('.plot', (plots) => plots.filter((p) => {
      const t = p.querySelector('.gtitle')?.getBoundingClientRect(), m = p.querySelector('.modebar')?.getBoundingClientRect();
      return t && m && m.width > 0 && t.left < m.right && m.left < t.right && t.top < m.bottom && m.top < t.bottom;
    }).length);
    assert.equal(overlaps, 0, 'a toolbar covers a title');
    assert.equal(await page.getAttribute('.plot', 'role'), 'img');
    assert.match(await page.getAttribute('.plot', 'aria-label'), /success/);
    // on a phone no table loses columns: every header and cell of the cells table is shown
    const hidden = await page.$$eval('table.cells th, table.cells td', (cs) => cs.filter((c) => getComputedStyle(c).display === 'none').length);
    assert.equal(hidden, 0);
    assert.ok(await page.$$eval('table.cells thead th', (t) => t.map((x) => x.textContent)).then((h) => h.includes('noise_goal') && h.includes('noise_element')));
    await noSidewaysScroll(page, 'noise results');
    await page.done();
  }
});

test('"Replay it" from an evolution uses its scenario and the exact controller; its table keeps I=3 on a phone', async () => {
  const id = await submit({ kind: 'evolution', name: 'evo active', params: { scenario: 'active', generations: 1, population: 4, trials: 1, duration: 5, runs: 2, post_evaluations: 2 } });
  await toEnd(id);
  const results = (await api(`/experiments/${id}/results`)).json;
  const values = results.final_controller.values;
  const page = await open(`/#/experiment?id=${id}`, PHONE);
  await page.waitForSelector('table.controller');
  assert.ok(await page.$eval('table.controller', (t) => [...t.querySelectorAll('th')].some((th) => th.textContent === 'I=3' && getComputedStyle(th).display !== 'none')));
  assert.equal(await page.$$eval('table.runs tr.chosen', (t) => t.length), 1);
  const fresh = new URLSearchParams((await page.getAttribute('#x-replay-fresh', 'href')).split('?')[1]);
  assert.deepEqual(fresh.get('controller').split(',').map(Number), values);  // every digit, not 4 decimals
  assert.equal(fresh.get('active'), '10');
  assert.equal(fresh.get('passive'), '0');
  await page.click('#x-replay-post');
  await page.waitForSelector('#r-check');
  assert.match(await page.textContent('#r-check'), /exactly/);
  assert.equal(await page.inputValue('#r-active'), '10');
  assert.equal(await page.inputValue('#r-passive'), '0');
  assert.deepEqual((await page.inputValue('#r-controller')).split(',').map(Number), values);
  await page.done();
});

test('the list shows an evolution\'s best F and key parameters, at both sizes', async () => {
  const [evo] = (await api('/experiments?kind=evolution&limit=1')).json.experiments;
  assert.ok(evo.best_fitness > 0);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments?kind=evolution', viewport);
    await page.waitForSelector(`tr[data-id="${evo.id}"]`);
    assert.equal(await page.textContent(`tr[data-id="${evo.id}"] td.best-f`), evo.best_fitness.toPrecision(4));
    assert.match(await page.textContent(`tr[data-id="${evo.id}"] td.key-params`), /^1 × 5 s · active · m 3 · generations 1 · λ 4 · runs 2$/);
    assert.match(await page.textContent(`tr[data-id="${evo.id}"] td.median`), evo.median_completion_time == null ? /^never$/ : /\d s$/);
    if (viewport === PHONE) await noSidewaysScroll(page, 'list of evolutions');
    await page.done();
  }
});

test('an evolution rated every generation draws its learning curve and says what each run chose, with intervals', async () => {
  const id = await submit({ kind: 'evolution', name: 'evo curve', params: { generations: 2, population: 4, trials: 1, duration: 5, runs: 1, post_evaluations: 3,
    selection: 'mean', evaluate_every: 1, evaluate_trials: 2 } });
  await toEnd(id);
  const results = (await api(`/experiments/${id}/results`)).json;
  assert.equal(results.runs[0].learning_curve.length, 2);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${id}`, viewport);
    await page.waitForSelector('[data-plot=fitness] .main-svg');
    // best and mean of the generations, and the curve of the mean on fresh trials
    assert.equal(await page.$$eval('[data-plot=fitness] .scatterlayer .trace', (x) => x.length), 3);
    assert.ok((await page.$$eval('[data-plot=fitness] .legendtext', (x) => x.map((t) => t.textContent))).includes('run 0 mean, fresh trials'));
    const row = await page.$$eval('table.runs tbody tr td', (t) => t.map((x) => x.textContent));
    assert.ok(row.includes('mean (final distribution)'), row.join(' | '));
    const pe = results.runs[0].post_evaluation;
    assert.ok(row.some((c) => c.startsWith(pe.mean_success.toFixed(3)) && c.includes(`[${pe.success_ci95[0].toFixed(3)}, ${pe.success_ci95[1].toFixed(3)}]`)), row.join(' | '));
    await page.done();
  }
});

test('compare: real links that wrap on a phone, statistics per cell, and kinds that cannot be mixed', async () => {
  const a = await submit(speedSpec('speed one', 1)), b = await submit(speedSpec('speed two', 2));
  await toEnd(a); await toEnd(b);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/compare?ids=${a},${b}`, viewport);
    await page.waitForSelector('#c-stats table.stats');
    const anchors = await page.$$eval('#c-links a', (as) => as.map((x) => x.getAttribute('href')));
    assert.deepEqual(anchors, [`#/experiment?id=${a}`, `/experiments/${a}/trials.csv`, `#/experiment?id=${b}`, `/experiments/${b}/trials.csv`]);
    await noSidewaysScroll(page, 'compare');
    const stats = (await api(`/compare?ids=${a},${b}`)).json;
    assert.equal(await page.$$eval('table.stats tbody tr', (t) => t.length), stats.cells.length);
    assert.deepEqual(await page.$$eval('table.stats td.p', (t) => t.map((x) => x.textContent)), stats.cells.map((c) => c.mann_whitney_p.toPrecision(3)));
    assert.equal(await page.getAttribute('#c-stats-csv', 'href'), `/compare?ids=${a},${b}&format=csv`);
    // one kind: the speed figures with both experiments on the same axes, box plots side by side
    await page.waitForSelector('#c-overlay [data-plot=completion] .main-svg');
    const boxes = await page.$eval('#c-overlay [data-plot=completion]', (d) => d.data.map((t) => ({ name: t.name, n: t.y.length })));
    const done = async (id) => (await api(`/experiments/${id}/trials`)).json.trials.filter((t) => t.completion_time != null).length;
    assert.deepEqual(boxes, [{ name: `A #${a}`, n: await done(a) }, { name: `A #${b}`, n: await done(b) }]);
    assert.equal(await page.$eval('#c-overlay [data-plot=completion]', (d) => d.layout.boxmode), 'group');
    await page.waitForSelector('[data-plot=stats-success] .main-svg');
    await page.screenshot({ path: join(shots, `compare-stats${viewport === PHONE ? '-phone' : ''}.png`), fullPage: true });
    await page.done();
  }
  const evo = await submit({ kind: 'evolution', name: 'evo to mix', params: { generations: 1, population: 4, trials: 1, duration: 5, runs: 1, post_evaluations: 1 } });
  await toEnd(evo);
  const page = await open(`/#/compare?ids=${a},${evo}`);
  await page.waitForSelector('#c-stats .note');
  assert.match(await page.textContent('#c-note'), /cannot be drawn on one axis/);
  assert.equal(await page.$$eval('.barlayer', (b) => b.length), 0);
  assert.match(await page.textContent('#c-stats'), /evolution/);
  await page.done();
  // two kinds that share cells: what can be compared, and what cannot
  const ratio = await submit({ kind: 'ratio', name: 'ratio to mix', params: { controllers: ['A'], active_counts: [10], trials: 2, duration: 5 } });
  await toEnd(ratio);
  const mixed = await open(`/#/compare?ids=${a},${ratio}`);
  await mixed.waitForSelector('#c-stats table.stats, #c-stats .note');
  const text = await mixed.textContent('#c-note');
  assert.match(text, /can be compared on what they share \(controller, m, n_a, n_p, scenario\)/);
  assert.match(text, new RegExp(`active_speed only in #${a} \\(speed\\) cannot be compared`));
  await mixed.done();
});

test('compare: noise experiments share each panel\'s axes, one dash per experiment', async () => {
  const noise = (seed) => submit({ kind: 'noise', name: `noise ${seed}`, seed, params: { controllers: ['A'], scenarios: ['passive'],
    conditions: [{ goal: 'fp', element: 'none' }], levels: [0, 0.5, 1], trials: 1, duration: 5 } });
  const a = await noise(1), b = await noise(2);
  await toEnd(a); await toEnd(b);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/compare?ids=${a},${b}`, viewport);
    await page.waitForSelector('#c-overlay [data-plot="A · passive"] .main-svg');
    const traces = await page.$eval('#c-overlay [data-plot="A · passive"]', (d) => d.data.map((t) => ({ name: t.name, dash: t.line.dash, x: t.x })));
    assert.deepEqual(traces.map((t) => t.name), [`goal fp, element none · #${a}`, `goal fp, element none · #${b}`]);
    assert.deepEqual(traces.map((t) => t.dash), ['solid', 'dash']);
    assert.deepEqual(traces[0].x, [0, 0.5, 1]);
    assert.equal(await page.$$eval('#c-overlay .plot', (p) => p.length), 1);  // one panel: the same axes
    if (viewport === DESKTOP) await page.screenshot({ path: join(shots, 'compare-overlay.png'), fullPage: true });
    await noSidewaysScroll(page, 'compare noise');
    await page.done();
  }
});

test('Plotly is sent gzipped and revalidated; text has 4.5:1 contrast', async () => {
  const id = await submit(speedSpec('gzip', 3));
  await toEnd(id);
  const page = await open(`/#/experiment?id=${id}`);
  await page.waitForSelector('.plot .main-svg');
  const plotly = await page.evaluate(() => performance.getEntriesByType('resource').find((r) => r.name.endsWith('/vendor/plotly.min.js')));
  assert.ok(plotly.encodedBodySize > 0 && plotly.encodedBodySize < plotly.decodedBodySize / 2, `${plotly.encodedBodySize} of ${plotly.decodedBodySize} bytes`);
  const r = await fetch(`${base}/vendor/plotly.min.js`, { headers: { 'Accept-Encoding': 'gzip' } });
  assert.equal(r.headers.get('content-encoding'), 'gzip');
  assert.match(r.headers.get('cache-control'), /max-age/);
  const again = await fetch(`${base}/vendor/plotly.min.js`, { headers: { 'Accept-Encoding': 'gzip', 'If-None-Match': r.headers.get('etag') } });
  assert.equal(again.status, 304);
  // the dashboard's own modules and CSS too: compressed by the server, revalidated
  for (const file of ['/js/app.js', '/js/plots.js', '/css/app.css']) {
    const entry = await page.evaluate((f) => performance.getEntriesByType('resource').find((x) => x.name.endsWith(f)), file);
    assert.ok(entry.encodedBodySize > 0 && entry.encodedBodySize < entry.decodedBodySize / 2, `${file}: ${entry.encodedBodySize} of ${entry.decodedBodySize} bytes`);
    const own = await fetch(base + file, { headers: { 'Accept-Encoding': 'gzip' } });
    assert.equal(own.headers.get('content-encoding'), 'gzip', file);
    assert.equal(own.headers.get('cache-control'), 'no-cache', file);
    const same = await fetch(base + file, { headers: { 'Accept-Encoding': 'gzip', 'If-None-Match': own.headers.get('etag') } });
    assert.equal(same.status, 304, file);
  }
  // status colours, muted and error text against white
  const ratios = await page.evaluate(() => {
    const lum = (rgb) => {
      const [r, g, b] = rgb.match(/\d+/g).slice(0, 3).map((v) => { const c = Number(v) / 255; return c <= 0.03928 ? c / 12.92 : ((c + 0.055) / 1.055) ** 2.4; });
      return 0.2126 * r + 0.7152 * g + 0.0722 * b;
    };
    const out = {};
    for (const cls of ['status-done', 'status-failed', 'status-running', 'status-cancelled', 'problem', 'help']) {
      const e = document.createElement('span');
      e.className = cls;
      e.textContent = 'x';
      document.body.append(e);
      out[cls] = (1.05) / (lum(getComputedStyle(e).color) + 0.05);
      e.remove();
    }
    return out;
  });
  for (const [cls, ratio] of Object.entries(ratios)) assert.ok(ratio >= 4.5, `${cls}: ${ratio.toFixed(2)}:1`);
  await page.done();
});

test('two generalizations compare as a difference heat map', async () => {
  const gen = (seed) => submit({ kind: 'generalization', name: `gen ${seed}`, seed, params: { controllers: ['A'], scenarios: ['active'], shepherds: [2, 3], elements: [4], trials: 2, duration: 10 } });
  const a = await gen(1), b = await gen(2);
  await toEnd(a); await toEnd(b);
  const page = await open(`/#/compare?ids=${a},${b}`);
  await page.waitForSelector('[data-plot^="diff"] .heatmaplayer');
  const z = await page.$eval('[data-plot^="diff"]', (d) => d.data[0].z);
  const ra = (await api(`/experiments/${a}/results`)).json.cells, rb = (await api(`/experiments/${b}/results`)).json.cells;
  const success = (cells, m) => cells.find((c) => c.vars.m === m).mean_success;
  assert.deepEqual(z.map((row) => row[0]), [2, 3].map((m) => success(rb, m) - success(ra, m)));
  await page.done();
});

test('a name is text in every plot: no link, no style from it', async () => {
  const evil = '<a href="https://evil.example/phish">x</a><span style="font-size:80px;color:red">big</span>';
  const evo = (name, seed) => submit({ kind: 'evolution', name, seed, params: { generations: 2, population: 4, trials: 1, duration: 5, runs: 1, post_evaluations: 1 } });
  const a = await evo(evil, 1), b = await evo('plain', 2);
  await toEnd(a); await toEnd(b);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/compare?ids=${a},${b}`, viewport);
    await page.waitForSelector('.legendtext');
    const legend = await page.$$eval('.legendtext', (ts) => ts.map((t) => t.textContent));
    assert.ok(legend.includes(`${evil} (#${a})`), legend.join(' | '));
    assert.equal(await page.$$eval('a', (as) => as.filter((x) => /evil\.example/.test(x.getAttribute('href') || x.getAttribute('xlink:href') || '')).length), 0);
    assert.equal(await page.$$eval('svg [style*="80px"]', (s) => s.length), 0);
    await page.done();
  }
});

test('the dashboard cannot be framed by another page, and runs under its own policy without a violation', async () => {
  const reply = await fetch(base + '/');
  assert.match(reply.headers.get('content-security-policy'), /frame-ancestors 'none'/);
  assert.equal(reply.headers.get('x-frame-options'), 'DENY');
  const page = await browser.newPage({ viewport: DESKTOP });
  const blocked = [];
  page.on('console', (m) => blocked.push(m.text()));
  await page.setContent(`<iframe id="f" src="${base}/#/experiments" width="800" height="600"></iframe>`);
  await until(() => blocked.some((t) => /frame-ancestors|refused to (display|frame)/i.test(t)), 'the refusal to frame', 10000);
  const frame = page.frames().find((f) => f !== page.mainFrame());
  assert.equal(await frame.$('#app, nav, main'), null, 'nothing of the dashboard is drawn in the frame');
  await page.close();
});

test('with a token the dashboard asks for it once, keeps it in the tab, and says when a change is refused', async () => {
  const dir = mkdtempSync(join(tmpdir(), 'herdlab-token-'));
  const token = 'a-token-of-24-characters';
  writeFileSync(join(dir, 'token'), `${token}\n`);
  const guarded = await startServer(bin, join(dir, 'h.db'), web, ['--token-file', join(dir, 'token')]);
  try {
    const submitWith = async (name) => {
      const r = await fetch(`${guarded.base}/experiments`, { method: 'POST', headers: { 'Content-Type': 'application/json', Authorization: `Bearer ${token}` },
        body: JSON.stringify({ kind: 'ratio', name, params: { trials: 100, duration: 1500 } }) });
      assert.equal(r.status, 201);
      return (await r.json()).id;
    };
    const a = await submitWith('guarded one'), b = await submitWith('guarded two');
    for (const viewport of [DESKTOP, PHONE]) {
      const page = await browser.newPage({ viewport });
      const errors = [];
      page.on('pageerror', (e) => errors.push(String(e)));
      page.on('dialog', (d) => d.accept());
      await page.goto(`${guarded.base}/#/experiments`);
      const row = (id) => page.locator(`tr[data-id="${id}"]`);
      // the user gives none: the refusal is said
      await row(viewport === DESKTOP ? a : b).getByRole('button', { name: 'Cancel' }).click();
      await page.waitForSelector('#token-dialog[open]');
      await page.click('#token-cancel');
      assert.match(await page.textContent('#notice'), /token/i);
      // a wrong one, then the right one
      await row(viewport === DESKTOP ? a : b).getByRole('button', { name: 'Cancel' }).click();
      await page.fill('#token-input', 'not-the-right-token-at-all');
      await page.click('#token-ok');
      await page.waitForSelector('#token-dialog[open]');
      assert.match(await page.textContent('#token-dialog'), /not accepted/);
      await page.fill('#token-input', token);
      await page.click('#token-ok');
      const id = viewport === DESKTOP ? a : b;
      await until(async () => (await (await fetch(`${guarded.base}/experiments/${id}`)).json()).status === 'cancelled', 'the cancel');
      assert.equal(await page.evaluate(() => sessionStorage.getItem('herdlab-token')), token);
      assert.equal(await page.evaluate(() => localStorage.length), 0);
      assert.ok(!page.url().includes(token));
      // kept: the next change goes through without asking. The list was drawn again at
      // once, while the cancel was under way; its row's Cancel turns into Delete when the
      // experiment's status event says it has ended, without a reload
      await page.waitForSelector(`tr[data-id="${id}"][data-status="cancelled"] button:has-text("Delete")`);
      assert.equal(await row(id).getByRole('button', { name: 'Cancel' }).count(), 0);
      await row(id).getByRole('button', { name: 'Delete' }).click();
      await until(async () => (await fetch(`${guarded.base}/experiments/${id}`)).status === 404, 'the delete');
      assert.equal(await page.locator('#token-dialog').count(), 0);
      assert.deepEqual(errors, []);
      await page.close();
    }
  } finally {
    guarded.server.kill('SIGTERM');
  }
});
