// The dashboard with many live experiments: ten long ones queued or running, the list and
// the run page stay quick on at most two event streams, and a queued experiment's ETA counts
// the work ahead of it; the machine's pace and the form's ranges from GET /kinds.
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DESKTOP, PHONE, base, open, api, post, submit, toEnd } from './workbench_common.mjs';
import { shot } from './shots.mjs';

// Each view change is waited for (never slept for) and timed. The target is 2 s; what is
// asserted is the bound that tells a hang (a view waiting for a connection the browser
// will not give it waits forever) from a slow moment of a machine shared with the rest of
// the suite. Each step's time is reported (t.diagnostic) beside the target.
const TARGET_MS = 2000;
const STEP = { timeout: 10000 };
const timed = [];
async function step(name, fn) {
  const t0 = performance.now();
  await fn();
  timed.push([name, Math.round(performance.now() - t0)]);
}
const live = [];

// the event streams (/events, /experiments/N/events) the page holds open, and the most at once
function streams(page) {
  const open = new Set();
  const seen = { most: 0, open };
  const ended = (r) => open.delete(r);
  page.on('request', (r) => { if (/\/events(\?|$)/.test(r.url())) { open.add(r); seen.most = Math.max(seen.most, open.size); } });
  page.on('requestfinished', ended);
  page.on('requestfailed', ended);
  return seen;
}

test('with ten live experiments, opening one, sorting and paging never wait on a connection, on at most two event streams', async (t) => {
  for (let i = 0; i < 15; i++) await toEnd(await submit({ kind: 'evaluation', name: `short ${i}`, params: { trials: 1, duration: 1 } }));
  for (let i = 0; i < 10; i++) live.push(await submit({ kind: 'ratio', name: `live ${i}`, params: { trials: 100, duration: 1500 } }));
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments', viewport);
    const seen = streams(page);
    await page.reload();
    await page.waitForSelector(`tr[data-id="${live[9]}"]`);
    // a sort: the other way round
    await step(`sort at ${viewport.width} px`, async () => {
      await page.click('th[data-sort=created] button');
      await page.waitForFunction((first) => document.querySelector('th[data-sort=created]')?.getAttribute('aria-sort') === 'ascending'
        && document.querySelector('table.experiments tbody tr')?.dataset.id !== String(first), live[9], STEP);
    });
    // a page and back
    await step(`next page at ${viewport.width} px`, async () => {
      await page.click('#page-next');
      await page.waitForFunction(() => document.querySelector('#page-range')?.textContent.startsWith('21–'), null, STEP);
    });
    await step(`previous page at ${viewport.width} px`, async () => {
      await page.click('#page-previous');
      await page.waitForFunction(() => document.querySelector('#page-range')?.textContent.startsWith('1–'), null, STEP);
    });
    await page.click('th[data-sort=created] button');
    await page.waitForSelector(`tr[data-id="${live[9]}"]`, STEP);
    // open one: its page, with its status
    await step(`open one at ${viewport.width} px`, async () => {
      await page.click(`tr[data-id="${live[9]}"] td.name a`);
      await page.waitForSelector('h1:has-text("live 9")', STEP);
      await page.waitForSelector('#x-status:has-text("of 3300 trials")', STEP);
    });
    await shot(page, `live-run-${viewport.width}.png`);
    await page.goBack();
    await page.waitForSelector(`tr[data-id="${live[0]}"]`, STEP);
    assert.ok(seen.most >= 1 && seen.most <= 2, `${seen.most} event streams open at once`);
    assert.ok(seen.open.size <= 1, `${seen.open.size} still open on the list`);
    await page.done();
  }
  for (const [name, ms] of timed) t.diagnostic(`${name}: ${ms} ms (target ${TARGET_MS} ms)`);
});

test('a queued experiment\'s ETA counts the work ahead of it, on the list and its page; a slower machine is said', async () => {
  const queued = live.at(-1);
  const e = (await api(`/experiments/${queued}`)).json;
  assert.equal(e.status, 'queued');
  assert.equal(e.progress.eta_counts_work_ahead, true);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments?status=queued', viewport);
    await page.waitForSelector(`tr[data-id="${queued}"]`);
    const eta = await page.textContent(`tr[data-id="${queued}"] .eta`);
    assert.match(eta, /^ ≈ .+, after the \d+ ahead$/);
    const ahead = Number(eta.match(/after the (\d+) ahead/)[1]);
    const running = (await api('/experiments?status=running&limit=1')).json.total;
    assert.ok(ahead >= running && ahead <= live.length - 1, `${ahead} ahead with ${running} running`);
    // the run page, with a pool that runs 1.6 times slower than calibrated (the answer changed on its way)
    await page.route(/\/experiments\/\d+$/, async (route) => {
      const r = await route.fetch();
      const body = await r.json();
      body.pool = { pace: 1.6, pace_from: 4, slower_than_calibrated: true };
      await route.fulfill({ response: r, json: body });
    });
    await page.goto(`${base}/#/experiment?id=${queued}`);
    await page.waitForSelector('#x-status:has-text("ahead")');
    assert.match(await page.textContent('#x-status'), /^queued: 0 of 3,?300 trials, ≈ .+, after the \d+ ahead$/);
    assert.equal(await page.textContent('#x-pace'), 'This machine runs 1.6× slower than calibrated: times follow what it gets now.');
    await shot(page, `queued-eta-${viewport.width}.png`);
    // the page keeps refreshing: an answer on its way when the page closes is let go
    await page.unrouteAll({ behavior: 'ignoreErrors' });
    await page.done();
  }
  for (const id of live) await post(`/experiments/${id}/cancel`, {});
});

test('the form checks a number\'s range from GET /kinds beside the field, before asking the server', async () => {
  const kinds = (await api('/kinds')).json;
  const shepherds = kinds.kinds.find((k) => k.name === 'ratio').fields.shepherds;
  const counts = kinds.kinds.find((k) => k.name === 'ratio').fields.active_counts.items;
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/new?kind=ratio&quick=1', viewport);
    await page.waitForSelector('#f-shepherds');
    await page.waitForFunction(() => /trials/.test(document.querySelector('#estimate')?.textContent));
    const asked = [];
    page.on('request', (r) => { if (r.method() === 'POST') asked.push(r.postData()); });
    await page.fill('#f-shepherds', String(shepherds.maximum + 1));
    await page.waitForFunction(() => document.querySelector('#p-shepherds').textContent !== '');
    assert.equal(await page.textContent('#p-shepherds'), `must be an integer in [${shepherds.minimum}, ${shepherds.maximum}], got ${shepherds.maximum + 1} `);
    assert.equal(await page.getAttribute('#f-shepherds', 'aria-invalid'), 'true');
    await page.fill('#f-active_counts', `0, ${counts.minimum - 1}`);
    await page.waitForFunction(() => document.querySelector('#p-active_counts').textContent !== '');
    assert.match(await page.textContent('#p-active_counts'), new RegExp(`in \\[${counts.minimum}, ${counts.maximum}\\], got ${counts.minimum - 1}`));
    assert.equal(await page.textContent('#estimate'), 'invalid: see the messages');
    assert.deepEqual(asked, [], 'the server is not asked');
    await page.fill('#f-shepherds', '3');
    await page.fill('#f-active_counts', '0, 5');
    await page.waitForFunction(() => document.querySelector('#p-shepherds').textContent === '' && /trials/.test(document.querySelector('#estimate').textContent));
    await page.done();
  }
});
