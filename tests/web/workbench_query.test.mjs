// The list as a query of its own: filters in the URL (a permalink), the live name search,
// the column chooser, ticks that stay across pages and filters; an experiment's labels
// (name, tags, notes) edited on its run page and shown on the list; the list on a phone.
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { DESKTOP, PHONE, base, open, api, submit, toEnd, noSidewaysScroll } from './workbench_common.mjs';
import { shot } from './shots.mjs';

const patch = (id, body) => api(`/experiments/${id}`, { method: 'PATCH', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
const hashQuery = (page) => new URLSearchParams(page.url().split('#')[1].split('?')[1] || '');
const REFUSED = /^Failed to load resource: the server responded with a status of 400/;  // a filter or a label the server refuses, as asked
const rowIds = (page) => page.$$eval('table.experiments tbody tr', (trs) => trs.map((t) => Number(t.dataset.id)));

const ids = {};
test('the filters live in the URL: a reload or a pasted URL gives the same filters, sort and page', async () => {
  // 24 evaluations: 22 with 3 shepherds ("Flock NN"), two with 4 ("Alpha one", "ALPHA two", tagged)
  ids.flock = [];
  for (let i = 0; i < 22; i++) ids.flock.push(await submit({ kind: 'evaluation', name: `Flock ${String(i).padStart(2, '0')}`, params: { trials: 1, duration: 1 } }));
  ids.alpha = [await submit({ kind: 'evaluation', name: 'Alpha one', params: { shepherds: 4, trials: 1, duration: 1 } }),
    await submit({ kind: 'evaluation', name: 'ALPHA two', params: { shepherds: 4, trials: 1, duration: 1 } })];
  for (const id of [...ids.flock, ...ids.alpha]) await toEnd(id);
  assert.equal((await patch(ids.alpha[0], { tags: ['pilot', 'm4'] })).status, 200);
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments', viewport, REFUSED);
    await page.waitForSelector('table.experiments');
    // the name search: any case, asked for as it is typed (no Enter), once the keys pause
    const asked = [];
    page.on('request', (r) => { if (/\/experiments\?/.test(r.url())) asked.push(new URL(r.url()).searchParams.get('name')); });
    await page.locator('input[name=name]').pressSequentially('alpha', { delay: 40 });
    await page.waitForFunction(() => /name=alpha/.test(location.hash) && document.querySelectorAll('table.experiments tbody tr').length === 2);
    assert.deepEqual(asked, ['alpha'], 'one request, after the last key');
    assert.deepEqual((await rowIds(page)).sort(), [...ids.alpha].sort());
    assert.equal(await page.evaluate(() => document.activeElement.name), 'name', 'the focus stays in the search');
    // a parameter's condition and the other filters, each in the URL
    await page.fill('input[name=name]', '');
    await page.waitForFunction(() => !/name=/.test(location.hash) && document.querySelectorAll('table.experiments tbody tr').length === 20);
    if (viewport === PHONE) {
      // on a phone the text filters wait under "More filters": the first experiments are on the first screen
      assert.equal(await page.$eval('#more-filters', (d) => d.open), false);
      const top = await page.$eval('table.experiments tbody tr:nth-child(3)', (r) => r.getBoundingClientRect().bottom);
      assert.ok(top < PHONE.height, `the third card ends at ${top} px of ${PHONE.height}`);
      await page.click('#more-filters summary');
    }
    assert.equal(await page.$eval('#more-filters', (d) => d.open), true);
    await page.fill('input[name=param]', 'shepherds:4');
    await page.press('input[name=param]', 'Enter');
    await page.waitForFunction(() => /param=shepherds%3A4/.test(location.hash) && document.querySelectorAll('table.experiments tbody tr').length === 2);
    // (the list drawn anew: the old one's select shows the choice at once, and a filter typed
    // into the old one would drop it)
    await page.$eval('table.experiments', (t) => { t.dataset.before = 'kind'; });
    await page.selectOption('select[name=kind]', 'evaluation');
    await page.waitForFunction(() => /kind=evaluation/.test(location.hash) && document.querySelector('select[name=kind]').value === 'evaluation'
      && !document.querySelector('table.experiments').dataset.before);
    await page.fill('input[name=tag]', 'pilot');
    await page.press('input[name=tag]', 'Enter');
    await page.waitForFunction((id) => /tag=pilot/.test(location.hash) && document.querySelectorAll('table.experiments tbody tr').length === 1
      && document.querySelector(`tr[data-id="${id}"]`), ids.alpha[0]);
    await page.fill('input[name=min_success]', '2');
    await page.press('input[name=min_success]', 'Enter');
    await page.waitForSelector('#filter-problem:has-text("min_success")');
    assert.equal(await page.getAttribute('input[name=min_success]', 'aria-invalid'), 'true');
    await page.fill('input[name=min_success]', '0');
    await page.press('input[name=min_success]', 'Enter');
    await page.waitForFunction(() => /min_success=0/.test(location.hash) && document.querySelectorAll('table.experiments tbody tr').length === 1);
    await page.fill('input[name=created_after]', '2999-01-01');
    await page.waitForSelector('#empty:has-text("No experiment matches these filters")');
    // a reload, and the URL pasted in another tab: the same filters in their fields, the same rows
    const url = page.url();
    assert.deepEqual(Object.fromEntries(hashQuery(page)), { kind: 'evaluation', param: 'shepherds:4', tag: 'pilot', min_success: '0', created_after: '2999-01-01', offset: '0' });
    await page.reload();
    await page.waitForSelector('#empty');
    assert.equal(await page.inputValue('input[name=created_after]'), '2999-01-01');
    assert.equal(await page.inputValue('input[name=tag]'), 'pilot');
    assert.ok(url.includes('created_after=2999-01-01'));
    await page.click('#filters-clear');
    await page.waitForFunction(() => document.querySelectorAll('table.experiments tbody tr').length === 20);
    // sort and page in the URL: a new tab opened on it shows that very page
    await page.click('th[data-sort=name] button');
    await page.waitForFunction(() => /sort=name/.test(location.hash) && document.querySelector('th[data-sort=name]').getAttribute('aria-sort') === 'ascending');
    await page.click('#page-next');
    await page.waitForFunction(() => /offset=20/.test(location.hash) && document.querySelector('#page-range').textContent.startsWith('21–'));
    const second = await rowIds(page);
    const other = await open(page.url().slice(base.length), viewport);
    await other.waitForFunction(() => document.querySelector('#page-range')?.textContent.startsWith('21–'));
    assert.deepEqual(await rowIds(other), second);
    assert.equal(await other.getAttribute('th[data-sort=name]', 'aria-sort'), 'ascending');
    await other.done();
    if (viewport === PHONE) await noSidewaysScroll(page, 'the list with its filters');
    await shot(page, `list-filters-${viewport.width}.png`, { fullPage: viewport === DESKTOP });
    await page.done();
  }
});

test('a column chooser shows and hides columns, the kind\'s key parameters too, and remembers them', async () => {
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments', viewport);
    await page.waitForSelector('table.experiments');
    assert.ok(await page.$('th[data-col=kind]'));
    assert.equal(await page.$('th[data-col="kp.m"]'), null);
    await page.click('#columns summary');
    await page.uncheck('#col-kind');
    await page.waitForFunction(() => !document.querySelector('th[data-col=kind]'));
    await page.check('#col-kp-m');
    await page.waitForSelector('th[data-col="kp.m"]', { state: 'attached' });  // (a phone's header shows only the sort buttons)
    assert.equal(await page.evaluate(() => document.activeElement.id), 'col-kp-m');
    assert.equal(await page.textContent(`tr[data-id="${ids.alpha[1]}"] td[data-col="kp.m"]`), '4');
    await page.check('#col-notes');
    await page.waitForSelector('th[data-col=notes]', { state: 'attached' });
    // remembered (local storage): a reload keeps the choice
    await page.reload();
    await page.waitForSelector('th[data-col="kp.m"]', { state: 'attached' });  // (a phone's header shows only the sort buttons)
    assert.equal(await page.$('th[data-col=kind]'), null);
    assert.ok(await page.$('th[data-col=notes]'));
    if (viewport === PHONE) await noSidewaysScroll(page, 'the list with other columns');
    await page.done();
  }
});

test('ticks stay across pages and filters, are counted, and Compare takes two from two pages', async () => {
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open('/#/experiments?sort=name&order=asc', viewport);
    await page.waitForSelector('table.experiments');
    assert.equal(await page.textContent('#ticked-count'), 'none ticked');
    const [first] = await rowIds(page);
    await page.check(`tr[data-id="${first}"] input.pick`);
    assert.match(await page.textContent('#ticked-count'), /^1 ticked/);
    await page.click('#page-next');
    await page.waitForFunction(() => /offset=20/.test(location.hash) && document.querySelector('#page-range').textContent.startsWith('21–'));
    const [last] = await rowIds(page);
    await page.check(`tr[data-id="${last}"] input.pick`);
    assert.match(await page.textContent('#ticked-count'), /^2 ticked/);
    // a filter that hides both keeps them ticked; back on page one the first is still ticked
    await page.selectOption('select[name=status]', 'failed');
    await page.waitForSelector('#empty');
    assert.match(await page.textContent('#ticked-count'), /^2 ticked/);
    await page.goto(`${base}/#/experiments?sort=name&order=asc`);
    await page.waitForSelector(`tr[data-id="${first}"]`);
    assert.equal(await page.isChecked(`tr[data-id="${first}"] input.pick`), true);
    await page.click('#compare');
    await page.waitForURL(/#\/compare\?ids=/);
    assert.deepEqual(hashQuery(page).get('ids').split(',').map(Number), [first, last]);
    await page.goBack();
    await page.waitForSelector(`tr[data-id="${first}"]`);
    await page.click('#ticked-clear');
    assert.equal(await page.textContent('#ticked-count'), 'none ticked');
    assert.equal(await page.isChecked(`tr[data-id="${first}"] input.pick`), false);
    await page.done();
  }
});

test('the run page edits the name, tags and notes (PATCH), with errors beside the field; the list shows the tags and filters on a click', async () => {
  const id = ids.alpha[1];
  for (const viewport of [DESKTOP, PHONE]) {
    const page = await open(`/#/experiment?id=${id}`, viewport, REFUSED);
    await page.waitForSelector('#x-labels #x-name');
    const name = `ALPHA two (${viewport.width})`;
    await page.fill('#x-name', name);
    await page.press('#x-name', 'Enter');
    await page.waitForFunction((n) => document.querySelector('#x-title-name').textContent === n, name);
    assert.equal((await api(`/experiments/${id}`)).json.name, name);
    assert.match(await page.title(), new RegExp(`^ALPHA two \\(${viewport.width}\\) · experiment`));
    // a tag added with Enter, one with Add; a comma is refused beside the field
    await page.fill('#x-tag', `field${viewport.width}`);
    await page.press('#x-tag', 'Enter');
    await page.waitForSelector(`#x-tags li[data-tag="field${viewport.width}"]`);
    await page.fill('#x-tag', 'a,b');
    await page.click('#x-tag-add');
    await page.waitForFunction(() => document.querySelector('#p-x-tags').textContent.length > 0);
    assert.match(await page.textContent('#p-x-tags'), /tags/);
    assert.equal(await page.getAttribute('#x-tag', 'aria-invalid'), 'true');
    await page.fill('#x-tag', 'review');
    await page.click('#x-tag-add');
    await page.waitForSelector('#x-tags li[data-tag=review]');
    assert.equal(await page.textContent('#p-x-tags'), '');
    assert.equal(await page.getAttribute('#x-tag', 'aria-invalid'), null);
    await page.click('#x-tags li[data-tag=review] button');
    await page.waitForSelector('#x-tags li[data-tag=review]', { state: 'detached' });
    await page.fill('#x-notes', 'two lines:\nthe second');
    await page.click('#x-notes-save');
    await page.waitForSelector('#x-labels-saved:has-text("notes saved")');
    const e = (await api(`/experiments/${id}`)).json;
    assert.ok(e.tags.includes(`field${viewport.width}`) && !e.tags.includes('review'), e.tags.join(';'));
    assert.equal(e.notes, 'two lines:\nthe second');
    await shot(page, `run-labels-${viewport.width}.png`);
    // on the list: the tags as chips; a click lists that tag's experiments
    await page.goto(`${base}/#/experiments`);
    const chip = `tr[data-id="${id}"] a.tag:text-is("field${viewport.width}")`;
    await page.waitForSelector(chip);
    await page.click(chip);
    await page.waitForFunction((t) => new URLSearchParams(location.hash.split('?')[1]).get('tag') === t && document.querySelectorAll('table.experiments tbody tr').length === 1, `field${viewport.width}`);
    assert.equal(await page.inputValue('input[name=tag]'), `field${viewport.width}`);
    // experiments.csv carries them
    const csv = await page.evaluate(async () => (await fetch(document.querySelector('#list-csv').href)).text());
    assert.match(csv, new RegExp(`field${viewport.width}(;[^,]*)?,"two lines:\\nthe second"`));
    await page.done();
  }
});

test('on a phone twenty experiments are compact cards, their actions in reach, the list no taller than three screens', async () => {
  const page = await open('/#/experiments', PHONE);
  await page.waitForSelector('table.experiments');
  assert.equal((await rowIds(page)).length, 20);
  await noSidewaysScroll(page, 'the list of 20');
  await shot(page, 'phone-list-20.png', { fullPage: true });
  const box = await page.evaluate(() => {
    const rect = (e) => e.getBoundingClientRect().toJSON();
    return { table: rect(document.querySelector('table.experiments')),
      rows: [...document.querySelectorAll('table.experiments tbody tr')].map((tr) => ({ row: rect(tr),
        actions: [...tr.querySelectorAll('td.actions a, td.actions button, input.pick, td.name > a')].map(rect) })) };
  });
  assert.ok(box.table.height <= 3 * PHONE.height, `the list is ${box.table.height} px tall, over three screens of ${PHONE.height}`);
  for (const r of box.rows) {
    assert.ok(r.row.height <= 130, `a card ${r.row.height} px tall`);
    assert.ok(r.actions.length >= 4, 'open, tick, trials.csv and cancel or delete');
    for (const a of r.actions) assert.ok(a.left >= 0 && a.right <= PHONE.width && a.width >= 16 && a.height >= 16, `an action at ${JSON.stringify(a)}`);
  }
  await page.done();
});
