// The dashboard as a workbench, in Debian's chromium: the list (sort, pages, bulk delete, phone
// cards) and the new-experiment form.
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DESKTOP, PHONE, BIG_SEED, base, open, api, post, submit, toEnd, noSidewaysScroll, until } from './workbench_common.mjs';
import { shot } from './shots.mjs';
import { fmtF } from '../../web/js/api.js';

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
  assert.equal(csv.split('\n')[0], 'id,name,kind,status,created_at,started_at,finished_at,wall_seconds,wall_estimate_seconds,wall_eta_seconds,'
    + 'trials_done,trials_total,trials_stored,mean_success,completed_share,median_completion_time,best_fitness,'
    + 'trials,trial_duration_simulated_s,key_params,tags,notes');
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
  await shot(page, 'phone-experiments.png');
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
  // (the speed form itself: the generalization's form may still be drawn while the run
  // page it went to loads, and what is typed into it is the generalization's)
  await page.waitForFunction(() => document.querySelector('#f-kind')?.value === 'speed' && document.querySelector('#f-trials'));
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
  await page.waitForSelector('table.spec', { state: 'attached' });  // in the spec's collapsed <details>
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

test('the form starts from the server\'s defaults of each kind (GET /kinds), not a copy of its own', async () => {
  const kinds = (await api('/kinds')).json;
  const params = Object.fromEntries(kinds.kinds.map((k) => [k.name, k.params]));
  for (const [kind, key, want] of [['generalization', 'shepherds', params.generalization.shepherds.join(', ')],
                                   ['evaluation', 'trials', String(params.evaluation.trials)],
                                   ['evolution', 'population', String(params.evolution.population)],
                                   ['speed', 'active_speeds', params.speed.active_speeds.join(', ')],
                                   ['ratio', 'controllers', params.ratio.controllers.map((c) => c.name).join(', ')]]) {
    const page = await open(`/#/new?kind=${kind}`);
    await page.waitForSelector(`#f-${key}`);
    assert.equal(await page.inputValue(`#f-${key}`), want, `${kind} ${key}`);
    await page.done();
  }
});

test('with eight experiments running the list holds one event stream, and opening one is not held up', async () => {
  const ids = [];
  for (let i = 0; i < 8; ++i) ids.push(await submit({ kind: 'ratio', name: `long ${i}`, params: { trials: 100, duration: 1500 } }));
  const page = await open('/#/experiments');
  const streams = [];
  page.on('request', (r) => { if (/\/events/.test(r.url())) streams.push(r.url()); });
  await page.reload();
  await page.waitForSelector(`tr[data-id="${ids[7]}"]`);
  await until(() => streams.length > 0, 'the list\'s event stream');
  assert.equal(streams.length, 1, streams.join(' '));
  assert.match(streams[0], new RegExp(`/events\\?ids=.*${ids[0]}`));
  // a stream per row held every connection the browser allows a server: this waited forever
  await page.click(`tr[data-id="${ids[3]}"] td.name a`);
  await page.waitForSelector('h1:has-text("long 3")', { timeout: 30000 });
  await page.done();
  for (const id of ids) await post(`/experiments/${id}/cancel`, {});
});

test('a number field with text or nothing in it is an error beside it, and no estimate or submission is asked for with it', async () => {
  // both sizes at once, a page each: each step waits on the form's 300 ms pause
  const { total } = (await api('/experiments?limit=1')).json;
  await Promise.all([DESKTOP, PHONE].map(async (viewport) => {
    const page = await open('/#/new?kind=ratio&quick=1', viewport);
    await page.waitForSelector('#f-trials');
    await page.fill('#f-controllers', 'A');
    await page.fill('#f-active_counts', '0, 5');
    await page.waitForFunction(() => document.querySelector('#estimate')?.textContent.startsWith('20 trials'));
    const asked = [];  // every request that carries the form from here on
    page.on('request', (r) => { if (r.method() === 'POST') asked.push([r.url().slice(base.length), r.postData()]); });
    const valid = { trials: '12', duration: '30', seed: '7' };
    for (const [key, text, why] of [['trials', 'ten', '"ten" is not a number'], ['trials', '', 'is empty: give a whole number'],
                                    ['trials', '1.5', '"1.5" is not a whole number'], ['duration', 'ten', '"ten" is not a number'],
                                    ['duration', '', 'is empty: give a number'], ['seed', 'ten', '"ten" is not a seed']]) {
      const input = `#f-${key}`;
      await page.fill(input, '');
      if (text) await page.locator(input).pressSequentially(text);  // key by key, as typed
      await page.waitForFunction(([k, w]) => document.querySelector(`#p-${k}`)?.textContent.includes(w), [key, why]);
      assert.equal(await page.inputValue(input), text, 'the browser keeps what was typed');
      assert.equal(await page.getAttribute(input, 'aria-invalid'), 'true');
      assert.ok(await page.$eval(input, (i) => i.getAttribute('aria-describedby').split(' ').some((id) => document.getElementById(id)?.textContent.trim() === document.querySelector(`#p-${i.name}`).textContent.trim())),
        'aria-describedby names the message');
      assert.equal(await page.textContent('#estimate'), 'invalid: see the messages');
      // the message is beside its field, under it and in view
      const [field, message] = await Promise.all([input, `#p-${key}`].map((s) => page.$eval(s, (e) => e.getBoundingClientRect().toJSON())));
      assert.ok(message.top >= field.bottom && message.top - field.bottom < 80 && message.left >= 0 && message.right <= viewport.width,
        `${key}: the message at ${JSON.stringify(message)}, the field at ${JSON.stringify(field)}`);
      // submit is refused: the focus goes to the field, the page stays
      await page.click('#f-submit');
      await page.waitForFunction((k) => document.activeElement?.id === `f-${k}`, key);
      assert.match(page.url(), /#\/new/);
      // a valid value clears the error
      await page.fill(input, valid[key]);
      await page.waitForFunction((k) => !document.querySelector(`#f-${k}`).hasAttribute('aria-invalid') && document.querySelector(`#p-${k}`).textContent === ''
        && /^\d[\d,]* trials/.test(document.querySelector('#estimate').textContent), key);
    }
    assert.match(await page.textContent('#estimate'), /^24 trials/);  // 12 per cell, not the published 100
    // only estimates were asked for, each of a form whose numbers are numbers
    assert.ok(asked.length > 0);
    for (const [url, body] of asked) {
      assert.equal(url, '/experiments?dry_run=true', body);
      const spec = JSON.parse(body);
      assert.ok(Number.isInteger(spec.params.trials) && typeof spec.params.duration === 'number' && Number.isInteger(spec.seed), body);
    }
    assert.equal((await api('/experiments?limit=1')).json.total, total);
    await page.done();
  }));
});

// the contrast of two CSS colours "rgb(r, g, b)" (WCAG 2)
function contrast(a, b) {
  const lum = (c) => {
    const [r, g, bl] = c.match(/[\d.]+/g).slice(0, 3).map((v) => { const x = Number(v) / 255; return x <= 0.03928 ? x / 12.92 : ((x + 0.055) / 1.055) ** 2.4; });
    return 0.2126 * r + 0.7152 * g + 0.0722 * bl;
  };
  const [hi, lo] = [lum(a), lum(b)].sort((x, y) => y - x);
  return (hi + 0.05) / (lo + 0.05);
}

test('a sort or a page change leaves the focus on the control pressed; a skip link is the first Tab stop; the focus ring is seen', async () => {
  const { total } = (await api('/experiments?limit=1')).json;
  assert.ok(total > 20 && total <= 40, `${total} experiments: two pages`);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments', viewport);
    await page.waitForSelector('table.experiments');
    await page.keyboard.press('Tab');
    assert.equal(await page.evaluate(() => document.activeElement.textContent), 'Skip to content');
    const skip = await page.$eval('#skip', (a) => a.getBoundingClientRect().toJSON());
    assert.ok(skip.top >= 0 && skip.left >= 0 && skip.width > 0 && skip.bottom <= viewport.height, `the skip link at ${JSON.stringify(skip)} once focused`);
    await page.keyboard.press('Enter');
    assert.equal(await page.evaluate(() => document.activeElement.id), 'view');
    assert.match(page.url(), /#\/experiments$/);
    await page.keyboard.press('Tab');
    assert.ok(await page.evaluate(() => document.getElementById('view').contains(document.activeElement)), 'Tab goes on in the view');
    const focused = () => page.evaluate(() => { const a = document.activeElement; return [a.tagName, a.id, a.closest('th')?.dataset.sort ?? '', a.textContent].join('|'); });
    const ring = async () => {
      const [style, width, colour] = await page.evaluate(() => { const s = getComputedStyle(document.activeElement); return [s.outlineStyle, parseFloat(s.outlineWidth), s.outlineColor]; });
      assert.equal(style, 'solid');
      assert.ok(width >= 2, `a ring of ${width} px`);
      assert.ok(contrast(colour, 'rgb(255, 255, 255)') >= 3, `${colour} on white`);
    };
    // a sort, by the mouse and then by the keyboard: the header's button keeps the focus
    await page.click('th[data-sort=name] button');
    await page.waitForFunction(() => document.querySelector('th[data-sort=name]')?.getAttribute('aria-sort') === 'ascending');
    assert.equal(await focused(), 'BUTTON||name|Name ▲');
    await ring();
    await page.keyboard.press('Enter');
    await page.waitForFunction(() => document.querySelector('th[data-sort=name]')?.getAttribute('aria-sort') === 'descending');
    assert.equal(await focused(), 'BUTTON||name|Name ▼');
    // a page: on to the last one, where "next" is aria-disabled but keeps the focus, and back
    await page.click('#page-next');
    await page.waitForFunction(() => /offset=20/.test(location.hash) && !document.querySelector('#page-previous')?.hasAttribute('aria-disabled'));
    assert.equal(await focused(), 'BUTTON|page-next||next →');
    assert.equal(await page.getAttribute('#page-next', 'aria-disabled'), 'true');
    await ring();
    await page.keyboard.press('Enter');  // the last page: nothing to go to
    assert.match(page.url(), /offset=20/);
    assert.equal(await focused(), 'BUTTON|page-next||next →');
    await page.keyboard.press('Shift+Tab');
    assert.equal(await focused(), 'BUTTON|page-previous||← previous');
    await page.keyboard.press('Enter');
    await page.waitForFunction(() => /offset=0/.test(location.hash) && document.querySelector('#page-previous')?.getAttribute('aria-disabled') === 'true');
    assert.equal(await focused(), 'BUTTON|page-previous||← previous');
    // a filter too
    await page.focus('select[name=status]');
    await page.$eval('select[name=status]', (s) => { s.dataset.old = '1'; });
    await page.selectOption('select[name=status]', 'cancelled');
    await page.waitForFunction(() => /status=cancelled/.test(location.hash) && document.querySelector('select[name=status]:not([data-old])')?.value === 'cancelled');
    assert.equal(await page.evaluate(() => `${document.activeElement.tagName} ${document.activeElement.name}`), 'SELECT status');
    await page.done();
  }
});

test('from 1280 to 1400 px no column of the list is under its Actions column; a cancel from another client takes the Cancel button away', async () => {
  const evolution = await submit({ kind: 'evolution', name: 'evolved for the list', params: { generations: 2, population: 4, trials: 1, duration: 5, runs: 1, post_evaluations: 1 } });
  await toEnd(evolution);
  const id = await submit({ kind: 'ratio', name: 'cancelled elsewhere', params: { controllers: ['A', 'P', 'A+P'], active_counts: [0, 5, 10], trials: 20000, duration: 1500 } });
  await until(async () => (await api(`/experiments/${id}`)).json.status === 'running', 'running', 90000);
  const page = await open('/#/experiments', DESKTOP);
  const cancel = `tr[data-id="${id}"] td.actions button:text-is("Cancel")`;
  await page.waitForSelector(cancel);
  await page.waitForFunction((i) => document.querySelector(`tr[data-id="${i}"] .eta`)?.textContent !== '', id, { timeout: 30000 });
  for (const width of [1280, 1340, DESKTOP.width]) {
    await page.setViewportSize({ width, height: DESKTOP.height });
    const boxes = await page.evaluate(() => {
      const box = (e) => e.getBoundingClientRect().toJSON();
      const heads = [...document.querySelectorAll('table.experiments thead th')];
      const wrap = document.querySelector('.table-wrap');
      return { best: box(heads.find((h) => h.dataset.sort === 'best_fitness')), actions: box(heads.at(-1)), scrolls: wrap.scrollWidth > wrap.clientWidth,
        rows: [...document.querySelectorAll('table.experiments tbody tr')].map((tr) => [box(tr.querySelector('td.best-f')), box(tr.querySelector('td.actions'))]) };
    });
    const overlap = (a, b) => a.left < b.right - 0.5 && b.left < a.right - 0.5 && a.top < b.bottom && b.top < a.bottom;
    assert.equal(boxes.scrolls, false, `at ${width} px the list scrolls sideways`);
    assert.ok(boxes.actions.right <= width, `the Actions header ends at ${boxes.actions.right} of ${width}`);
    assert.ok(!overlap(boxes.best, boxes.actions), `at ${width} px the Best F header ${JSON.stringify(boxes.best)} under the Actions header ${JSON.stringify(boxes.actions)}`);
    for (const [best, actions] of boxes.rows) assert.ok(!overlap(best, actions), `at ${width} px a Best F cell ${JSON.stringify(best)} under its actions ${JSON.stringify(actions)}`);
    await shot(page, `experiments-${width}.png`);
  }
  assert.equal(await page.textContent(`tr[data-id="${evolution}"] td.best-f`), fmtF((await api(`/experiments/${evolution}`)).json.best_fitness));
  // cancelled elsewhere: the row hears it on the list's event stream (the view is not drawn anew)
  await page.$eval(`tr[data-id="${id}"]`, (tr) => { tr.dataset.before = 'the cancel'; });
  const r = await post(`/experiments/${id}/cancel`, {});
  assert.equal(r.status, 202, r.text);
  await page.waitForSelector(cancel, { state: 'detached', timeout: 90000 });
  assert.equal(await page.getAttribute(`tr[data-id="${id}"]`, 'data-before'), 'the cancel');
  assert.equal(await page.textContent(`tr[data-id="${id}"] td[data-label=Status]`), 'cancelled');
  assert.ok(await page.$(`tr[data-id="${id}"] td.actions button:text-is("Delete")`));
  await page.done();
});
