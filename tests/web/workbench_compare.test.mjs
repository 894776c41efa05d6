// The dashboard as a workbench, in Debian's chromium: compare, and the dashboard's
// defences (names as text, framing, its policy, the token).
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { bin, web, DESKTOP, PHONE, base, browser, open, api, submit, toEnd, until, speedSpec, noSidewaysScroll, startServer } from './workbench_common.mjs';
import { shot } from './shots.mjs';
import { tempDir } from './temp.mjs';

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
    await shot(page, `compare-stats${viewport === PHONE ? '-phone' : ''}.png`, { fullPage: true });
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
    if (viewport === DESKTOP) await shot(page, 'compare-overlay.png', { fullPage: true });
    await noSidewaysScroll(page, 'compare noise');
    await page.done();
  }
});

test('Plotly is sent gzipped and revalidated; text has 4.5:1 contrast', async () => {
  const id = await submit(speedSpec('gzip', 3));
  await toEnd(id);
  const page = await open(`/#/experiment?id=${id}`, DESKTOP, null, { fresh: true });  // nothing in its cache yet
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
  const dir = tempDir('herdlab-token-');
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
    await guarded.stop();
  }
});

test('compare: a forest plot per cell in numeric order, Holm-adjusted p beside the raw, survival curves overlaid', async () => {
  const spec = (name, seed) => ({ kind: 'speed', name, seed, params: { controllers: ['A'], active_speeds: [0, 0.5, 2, 0.125, 0.25, 1], trials: 6, duration: 300 } });
  const a = await submit(spec('forest one', 1)), b = await submit(spec('forest two', 2));
  await toEnd(a); await toEnd(b);
  const stats = (await api(`/compare?ids=${a},${b}`)).json;
  const cells = [...stats.cells].sort((x, y) => x.vars.active_speed - y.vars.active_speed);
  // Newcombe's interval of b − a from the two Wilson intervals
  const newcombe = (c) => {
    const d = c.b.mean_success - c.a.mean_success;
    return [d - Math.hypot(c.b.mean_success - c.b.success_ci95[0], c.a.success_ci95[1] - c.a.mean_success),
      d + Math.hypot(c.b.success_ci95[1] - c.b.mean_success, c.a.mean_success - c.a.success_ci95[0])];
  };
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/compare?ids=${a},${b}`, viewport);
    await page.waitForSelector('[data-plot=stats-success] .main-svg');
    const forest = await page.$eval('[data-plot=stats-success]', (d) => ({ y: d.data[0].y, x: d.data[0].x, up: d.data[0].error_x.array, down: d.data[0].error_x.arrayminus,
      legend: d.layout.showlegend, rows: d.layout.yaxis.title.text }));
    assert.deepEqual(forest.y, ['0', '0.125', '0.25', '0.5', '1', '2']);
    assert.equal(forest.rows, 'active_speed');
    cells.forEach((c, i) => {
      const [lo, hi] = newcombe(c);
      assert.ok(Math.abs(forest.x[i] - (c.b.mean_success - c.a.mean_success)) < 1e-12);
      assert.ok(Math.abs(forest.x[i] + forest.up[i] - Math.min(1, hi)) < 1e-9 && Math.abs(forest.x[i] - forest.down[i] - Math.max(-1, lo)) < 1e-9);
    });
    assert.equal(forest.legend, true);
    assert.ok(await page.$('[data-plot=stats-success] .legend'), 'a legend, even of one trace');
    // each side's median: one marker per experiment, in one colour (one controller)
    const medians = await page.$eval('[data-plot=stats-median]', (d) => d.data.map((t) => ({ y: t.y, symbol: t.marker.symbol.map((s) => s.replace('-open', '')), colour: [...new Set(t.marker.color)] })));
    assert.deepEqual(medians.map((m) => m.y), [forest.y, forest.y]);
    assert.deepEqual(medians.map((m) => [...new Set(m.symbol)]), [['circle'], ['diamond']]);
    assert.deepEqual(medians[0].colour, medians[1].colour);
    // the p-values: raw and Holm-adjusted, and how many tests the page shows
    assert.deepEqual(await page.$$eval('table.stats td.p-holm', (t) => t.map((x) => x.textContent)), cells.map((c) => c.mann_whitney_p_holm.toPrecision(3)));
    assert.deepEqual(await page.$$eval('table.stats td.p', (t) => t.map((x) => x.textContent)), cells.map((c) => c.mann_whitney_p.toPrecision(3)));
    assert.match(await page.textContent('#c-tests'), new RegExp(`^${stats.tests} tests on this page .*Holm-adjusted over these ${stats.tests}`));
    // the overlays: a colour per controller, a marker (boxes) or a dash (curves) per experiment
    const boxes = await page.$eval('#c-overlay [data-plot=completion]', (d) => d.data.map((t) => ({ colour: t.marker.color, symbol: t.marker.symbol })));
    assert.equal(boxes[0].colour, boxes[1].colour);
    assert.notEqual(boxes[0].symbol, boxes[1].symbol);
    await page.waitForSelector('#c-survival [data-figure=survival] .main-svg');
    const curves = await page.$eval('[data-figure=survival]', (d) => d.data.map((t) => ({ name: t.name, dash: t.line.dash, end: t.x.at(-1) })));
    assert.equal(curves.length, 12);
    assert.deepEqual(curves.slice(0, 2).map((c) => [c.name, c.dash]), [[`active_speed=0 #${a} (n 6)`, 'solid'], [`active_speed=0 #${b} (n 6)`, 'dash']]);
    assert.ok(curves.every((c) => c.end === 300));
    await shot(page, `compare-forest${viewport === PHONE ? '-phone' : ''}.png`, { fullPage: true });
    await noSidewaysScroll(page, 'compare forest');
    await page.done();
  }
});

test('compare: more cells than colours, a survival panel per cell with each experiment a colour and dash, in one legend', async () => {
  const spec = (name, seed) => ({ kind: 'ratio', name, seed, params: { controllers: ['A'], active_counts: [0, 1, 2, 3, 4, 5, 6, 7, 8, 9], trials: 2, duration: 5 } });
  const a = await submit(spec('ten counts one', 1)), b = await submit(spec('ten counts two', 2));
  await toEnd(a); await toEnd(b);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/compare?ids=${a},${b}`, viewport);
    await page.waitForSelector('#c-survival [data-figure=survival] .main-svg');
    const fig = await page.$eval('[data-figure=survival]', (d) => ({ curves: d.data.map((t) => ({ axis: t.xaxis, name: t.name, dash: t.line.dash, colour: t.line.color, legend: t.showlegend })),
      labels: d.layout.annotations.map((x) => x.text), legend: d.layout.showlegend }));
    assert.equal(fig.curves.length, 20);
    assert.equal(new Set(fig.curves.map((c) => c.axis)).size, 10, 'a panel per cell, both experiments in it');
    for (let n = 0; n < 10; n++) assert.ok(fig.labels.includes(`n_a=${n} n_p=${10 - n}`), `n_a=${n} in ${fig.labels}`);
    assert.equal(fig.legend, true);
    assert.deepEqual(fig.curves.filter((c) => c.legend).map((c) => [c.name, c.dash]), [[`#${a} (n 2)`, 'solid'], [`#${b} (n 2)`, 'dash']]);
    assert.equal(new Set(fig.curves.map((c) => c.colour)).size, 2, 'a colour per experiment');
    await shot(page.locator('#c-survival'), `compare-survival-panels-${viewport.width}.png`);
    await noSidewaysScroll(page, 'compare survival panels');
    await page.done();
  }
});
