// The dashboard as a workbench, in Debian's chromium: the run page, replays, plots and
// evolutions.
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DESKTOP, PHONE, base, open, api, post, submit, toEnd, until, noSidewaysScroll } from './workbench_common.mjs';
import { shot } from './shots.mjs';
import { fmtF } from '../../web/js/api.js';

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
    if (viewport === DESKTOP) await shot(page, 'replay-fitted.png', { fullPage: true });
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
  await shot(page, 'run-page.png', { fullPage: true });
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
    assert.equal(await page.textContent(`tr[data-id="${evo.id}"] td.best-f`), fmtF(evo.best_fitness));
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

// the Wilson score 95 % interval of a mean success over n trials (as the server's compare)
const wilson = (p, n, z = 1.959963984540054) => {
  const d = 1 + z * z / n, c = (p + z * z / (2 * n)) / d, h = z / d * Math.sqrt(p * (1 - p) / n + z * z / (4 * n * n));
  return [Math.max(0, c - h), Math.min(1, c + h)];
};
const near = (a, b, what) => assert.ok(Math.abs(a - b) < 1e-9, `${what}: ${a} against ${b}`);
const speeds = [0, 0.5, 2, 0.125, 0.25, 1];  // in the order a user types them
let speedRun;

test('the run page puts its results first: a summary line at the top, the spec collapsed below', async () => {
  speedRun = await submit({ kind: 'speed', name: 'speeds in any order', seed: 1, params: { controllers: ['A'], active_speeds: speeds, trials: 6, duration: 300 } });
  await toEnd(speedRun);
  const { cells } = (await api(`/experiments/${speedRun}/results`)).json;
  const { trials } = (await api(`/experiments/${speedRun}/trials?limit=10000`)).json;
  const n = cells.reduce((s, c) => s + c.trials, 0), mean = cells.reduce((s, c) => s + c.mean_success * c.trials, 0) / n;
  const ci = wilson(mean, n), done = trials.filter((t) => t.completion_time != null).length;
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${speedRun}`, viewport);
    await page.waitForSelector('#x-summary [data-part=median]');
    const part = (p) => page.textContent(`#x-summary [data-part=${p}]`);
    assert.equal(await part('success'), `success ${mean.toFixed(3)} [${ci[0].toFixed(3)}, ${ci[1].toFixed(3)}] (Wilson 95 %, n = ${n} trials, over all 6 cells)`);
    assert.equal(await part('completed'), `completed ${done} of ${n} trials`);
    assert.match(await part('median'), /^median completion (never|\d+\.\d s) (\[(never|[\d.]+), (never|[\d.]+ s)\]|\(too few trials for a 95 % interval\))$/);
    assert.match(await page.textContent('#x-summary-note'), /Wilson score 95 %.*order statistics/);
    // first on the page, above the status and the plots; the spec closed, below the cells
    const top = (sel) => page.$eval(sel, (x) => x.getBoundingClientRect().top);
    assert.ok(await top('#x-summary') < await top('#x-status'));
    assert.ok(await top('#x-summary') < viewport.height / 3, 'the summary is at the top');
    assert.ok(await top('.plots') < await top('details#x-spec'));
    assert.ok(await top('table.cells') < await top('details#x-spec'));
    assert.equal(await page.$eval('details#x-spec', (d) => d.open), false);
    await shot(page, `run-summary${viewport === PHONE ? '-phone' : ''}.png`);
    await noSidewaysScroll(page, 'run page');
    await page.done();
  }
  // an evolution: its best F so far and the controller it chose, with that one's post-evaluation
  const [evo] = (await api('/experiments?kind=evolution&limit=1')).json.experiments;
  const r = (await api(`/experiments/${evo.id}/results`)).json;
  const best = Math.min(...r.runs.map((x) => x.best.fitness));
  const page = await open(`/#/experiment?id=${evo.id}`, PHONE);
  await page.waitForSelector('#x-summary [data-part=chosen]');
  assert.equal(await page.textContent('#x-summary [data-part=best]'), `best F so far ${best.toPrecision(4)}`);
  assert.match(await page.textContent('#x-summary [data-part=chosen]'), new RegExp(`^chosen controller ${r.final_controller.name}, run ${r.final_controller.run} \\(`));
  const pe = r.runs.find((x) => x.run === r.final_controller.run).post_evaluation;
  assert.match(await page.textContent('#x-summary [data-part=success]'), new RegExp(`^its success ${pe.mean_success.toFixed(3)} \\[${pe.success_ci95[0].toFixed(3)}, ${pe.success_ci95[1].toFixed(3)}\\]`));
  await page.done();
});

test('every figure shows its uncertainty and n; a partial cell is drawn as partial', async () => {
  const { cells } = (await api(`/experiments/${speedRun}/results`)).json;
  const bySpeed = [...cells].sort((a, b) => a.vars.active_speed - b.vars.active_speed);
  const gen = await submit({ kind: 'generalization', name: 'gen with n', params: { controllers: ['A'], scenarios: ['active'], shepherds: [2, 3], elements: [4], trials: 3, duration: 10 } });
  const noise = await submit({ kind: 'noise', name: 'noise bands', params: { controllers: ['A'], scenarios: ['passive'], conditions: [{ goal: 'fp', element: 'none' }], levels: [0, 0.5, 1], trials: 3, duration: 5 } });
  await toEnd(gen); await toEnd(noise);
  const [cancelled] = (await api('/experiments?status=cancelled&kind=ratio&limit=1')).json.experiments;
  const partial = (await api(`/experiments/${cancelled.id}/results`)).json.partial_cells;
  assert.ok(partial.length >= 1);
  for (const viewport of [DESKTOP, PHONE]) {
    // success bars: Wilson 95 %, never past 1 nor below 0, speeds in numeric order
    const page = await open(`/#/experiment?id=${speedRun}`, viewport);
    await page.waitForSelector('[data-plot=success] .main-svg');
    const bars = await page.$eval('[data-plot=success]', (d) => d.data.map((t) => ({ x: t.x, y: t.y, up: t.error_y.array, down: t.error_y.arrayminus })));
    assert.deepEqual(bars[0].x, ['0', '0.125', '0.25', '0.5', '1', '2']);
    bySpeed.forEach((c, i) => {
      const [lo, hi] = wilson(c.mean_success, c.trials);
      near(bars[0].y[i] + bars[0].up[i], hi, `upper end at ${c.vars.active_speed}`);
      near(bars[0].y[i] - bars[0].down[i], lo, `lower end at ${c.vars.active_speed}`);
      assert.ok(hi <= 1 && lo >= 0);
    });
    assert.deepEqual(await page.$eval('[data-plot=completion]', (d) => d.layout.xaxis.categoryarray), ['0', '0.125', '0.25', '0.5', '1', '2']);
    await page.done();
    // a heat map's hover gives n and the interval
    const map = await open(`/#/experiment?id=${gen}`, viewport);
    await map.waitForSelector('.plot .heatmaplayer');
    const h = await map.$eval('.plot[data-plot]', (d) => ({ custom: d.data[0].customdata, hover: d.data[0].hovertemplate, z: d.data[0].z }));
    assert.match(h.hover, /n = %\{customdata\[0\]\}/);
    assert.deepEqual(h.custom.map((row) => row[0][0]), [3, 3]);
    const gc = (await api(`/experiments/${gen}/results`)).json.cells.find((c) => c.vars.m === 2);
    near(h.custom[0][0][2], wilson(gc.mean_success, 3)[1], 'upper end on hover');
    await map.done();
    // noise curves with a band each (a shape behind the curve: the traces stay the curves)
    const curves = await open(`/#/experiment?id=${noise}`, viewport);
    await curves.waitForSelector('[data-plot="A · passive"] .main-svg');
    const n = await curves.$eval('[data-plot="A · passive"]', (d) => ({ traces: d.data.length, shapes: (d.layout.shapes || []).filter((s) => s.type === 'path' && /Z$/.test(s.path)).length }));
    assert.deepEqual(n, { traces: 1, shapes: 1 });
    await curves.done();
    // the cancelled ratio: its partial cells drawn lighter and said to be partial
    const part = await open(`/#/experiment?id=${cancelled.id}`, viewport);
    await part.waitForSelector('[data-plot=success] .main-svg');
    const drawn = await part.$eval('[data-plot=success]', (d) => d.data.flatMap((t) => t.text.map((text, i) => ({ text, opacity: t.marker.opacity[i] }))));
    for (const c of partial) assert.ok(drawn.some((b) => b.text === `partial, ${c.trials} of ${c.of} trials` && b.opacity < 1), JSON.stringify(drawn));
    assert.doesNotMatch(await part.textContent('main'), /no cell is complete yet/i);
    if (viewport === DESKTOP) await shot(part, 'run-partial.png', { fullPage: true });
    await part.done();
  }
});

test('more cells than colours: a survival panel per cell, each labelled, on shared axes, and no sideways scroll', async () => {
  const counts = [0, 1, 2, 3, 4, 5, 6, 7, 8];
  const id = await submit({ kind: 'ratio', name: 'eighteen cells', params: { controllers: ['A', 'A+P'], active_counts: counts, trials: 2, duration: 5 } });
  await toEnd(id);
  const { cells } = (await api(`/experiments/${id}/results`)).json;
  assert.equal(cells.length, 18);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${id}`, viewport);
    await page.waitForSelector('#x-survival [data-figure=survival] .main-svg');
    const fig = await page.$eval('[data-figure=survival]', (d) => ({ axes: d.data.map((t) => t.xaxis), names: d.data.map((t) => t.name),
      labels: d.layout.annotations.map((a) => a.text), legend: d.layout.showlegend, grid: d.layout.grid, width: d.getBoundingClientRect().width }));
    assert.equal(new Set(fig.axes).size, 18, 'a panel (its own axes) per cell');
    assert.equal(fig.legend, false, 'the panels are labelled: no legend');
    assert.match(await page.textContent('#x-survival-note'), /A panel per cell: more than 8 curves would share colours/);
    for (const c of cells) {
      const mine = fig.labels.filter((l) => l.startsWith(`${c.vars.controller} n_a=${c.vars.n_a} `) && l.endsWith(' (n 2)'));
      assert.equal(mine.length, 1, `${JSON.stringify(c.vars)} in ${fig.labels}`);
    }
    assert.equal(fig.grid.rows * fig.grid.columns >= 18, true);
    assert.ok(fig.width / fig.grid.columns >= 150, `${fig.grid.columns} panels a row in ${fig.width} px`);
    assert.equal(fig.grid.columns, viewport === PHONE ? 2 : 4, 'two panels a row on a phone, four on a desktop');
    await page.$eval('#x-survival', (s) => s.scrollIntoView());
    await shot(page.locator('#x-survival'), `run-survival-panels-${viewport.width}.png`);
    await noSidewaysScroll(page, 'survival panels');
    await page.done();
  }
});

test('completion time as survival curves per cell: never-completed trials censored at the duration', async () => {
  const { trials } = (await api(`/experiments/${speedRun}/trials?limit=10000`)).json;
  const { cells } = (await api(`/experiments/${speedRun}/results`)).json;
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${speedRun}`, viewport);
    await page.waitForSelector('#x-survival [data-figure=survival] .main-svg');
    const curves = await page.$eval('[data-figure=survival]', (d) => d.data.map((t) => ({ name: t.name, x: t.x, y: t.y, shape: t.line.shape })));
    assert.equal(curves.length, 6);
    const inOrder = [...cells].sort((a, b) => a.vars.active_speed - b.vars.active_speed);
    inOrder.forEach((c, i) => {
      const mine = trials.filter((t) => t.cell === c.cell);
      const done = mine.filter((t) => t.completion_time != null).map((t) => t.completion_time).sort((a, b) => a - b);
      const curve = curves[i];
      assert.equal(curve.name, `active_speed=${c.vars.active_speed} (n ${mine.length})`);
      assert.equal(curve.shape, 'hv');
      assert.deepEqual(curve.x, [0, ...done, 300], 'a step at each completion, the end at the duration');
      assert.equal(curve.y[0], 1);
      assert.equal(curve.y.at(-1), (mine.length - done.length) / mine.length, 'the never-completed are the share left at the end');
    });
    assert.ok(await page.$eval('[data-figure=survival]', (d) => d.layout.showlegend));
    assert.match(await page.textContent('#x-survival-note'), /censored at the duration/);
    if (viewport === DESKTOP) await shot(page, 'run-survival.png', { fullPage: true });
    await noSidewaysScroll(page, 'survival');
    await page.done();
  }
});

test('an evaluation shows the distribution of its trials, not one bar', async () => {
  const id = await submit({ kind: 'evaluation', name: 'one cell', seed: 4, params: { controller: 'A', trials: 12, duration: 300 } });
  await toEnd(id);
  const { trials } = (await api(`/experiments/${id}/trials`)).json;
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${id}`, viewport);
    await page.waitForSelector('[data-plot=cells] .main-svg');
    const d = await page.$eval('[data-plot=cells]', (x) => x.data.map((t) => ({ type: t.type, n: t.x.length, x: t.x })));
    assert.deepEqual(d.map((t) => t.type), ['histogram', 'histogram']);
    assert.deepEqual(d[0].x, trials.map((t) => t.success));
    assert.equal(d[1].n, trials.filter((t) => t.completion_time != null).length);
    assert.match(await page.$eval('[data-plot=cells]', (x) => x.layout.xaxis2.title.text), new RegExp(`never: ${trials.filter((t) => t.completion_time == null).length}$`));
    if (viewport === PHONE) await shot(page, 'run-evaluation-phone.png', { fullPage: true });
    await page.done();
  }
});

test('the evolution plot reads at both sizes: a tick at every decade, a whole title, best so far and the rated mean', async () => {
  const [evo] = (await api('/experiments?kind=evolution&limit=5')).json.experiments.filter((e) => e.name === 'evo curve');
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${evo.id}`, viewport);
    await page.waitForSelector('[data-plot=fitness] .main-svg');
    const lay = await page.$eval('[data-plot=fitness]', (d) => ({ range: d.layout.yaxis.range, dtick: d.layout.yaxis.dtick, names: d.data.map((t) => t.name) }));
    assert.ok(lay.range.every(Number.isInteger) && lay.range[1] > lay.range[0], `whole decades: ${lay.range}`);
    assert.equal(lay.dtick, 1);
    const ticks = await page.$$eval('[data-plot=fitness] .yaxislayer-above .ytick', (t) => t.length);
    assert.equal(ticks, lay.range[1] - lay.range[0] + 1, 'a tick at every decade');
    assert.deepEqual(lay.names, ['run 0 best so far', 'run 0 mean', 'run 0 mean, fresh trials']);
    // the title and its subtitle are whole: inside the figure
    const fits = await page.$eval('[data-plot=fitness]', (d) => {
      const box = d.getBoundingClientRect();
      return [...d.querySelectorAll('.gtitle, .gtitle-subtitle')].map((t) => t.getBoundingClientRect()).every((r) => r.width > 0 && r.left >= box.left - 1 && r.right <= box.right + 1);
    });
    assert.ok(fits, 'a title is cut');
    if (viewport === PHONE) await shot(page, 'run-evolution-phone.png', { fullPage: true });
    await page.done();
  }
});

test('clicking a cell brings its trials table into view', async () => {
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${speedRun}`, viewport);
    await page.waitForSelector('table.cells tbody a');
    await page.click('table.cells tbody tr:nth-child(3) a');
    await page.waitForSelector('table.trials');
    await page.waitForFunction(() => { const r = document.querySelector('#x-trials-title').getBoundingClientRect(); return r.top >= -1 && r.bottom <= innerHeight + 1; });
    assert.match(await page.textContent('#x-trials-title'), /^Trials of cell 2$/);
    await page.done();
  }
});
