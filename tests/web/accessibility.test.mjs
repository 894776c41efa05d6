// axe-core (web/node_modules, pinned by web/package-lock.json) on every view that a user
// works in: the list, the run page of an experiment with plots, the new-experiment form and
// compare, at 1400×900 and 390×844; no "serious" or "critical" violation.
// (workbench_common.mjs: the server, the browser and the helpers these tests share).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { join } from 'node:path';
import { root, base, pool, DESKTOP, PHONE, submit, toEnd, speedSpec } from './workbench_common.mjs';

const AXE = join(root, 'web/node_modules/axe-core/axe.min.js');

// a page that lets the test add axe's script (the dashboard's policy refuses inline scripts)
async function open(path, viewport) {
  const page = await pool.take(viewport, { bypassCSP: true });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.done = async () => { assert.deepEqual(errors, [], errors.join('; ')); await pool.give(page); };
  await page.goto(base + path);
  return page;
}

async function violations(page) {
  await page.addScriptTag({ path: AXE });
  const found = await page.evaluate(async () => (await window.axe.run(document, { resultTypes: ['violations'] })).violations
    .filter((v) => v.impact === 'serious' || v.impact === 'critical')
    .map((v) => `${v.id} (${v.impact}): ${v.nodes.slice(0, 3).map((n) => n.target.join(' ')).join(' | ')}`));
  return found;
}

test('no serious or critical axe violation on the list, a run page with plots, the form and compare, at both sizes', async () => {
  const a = await submit(speedSpec('axe a', 1));
  const b = await submit(speedSpec('axe b', 2));
  await toEnd(a); await toEnd(b);
  const views = [['list', '/#/experiments', 'table.experiments'],
    ['run page', `/#/experiment?id=${a}`, '[data-plot] .main-svg'],
    ['new form', '/#/new?kind=ratio', '#estimate:has-text("trials")'],
    ['compare', `/#/compare?ids=${a},${b}`, '#c-overlay [data-plot] .main-svg']];
  const problems = [];
  for (const viewport of [DESKTOP, PHONE]) {
    for (const [name, path, ready] of views) {
      const page = await open(path, viewport);
      await page.waitForSelector(ready, { timeout: 60000 });
      for (const v of await violations(page)) problems.push(`${name} at ${viewport.width} px: ${v}`);
      await page.done();
    }
  }
  assert.deepEqual(problems, []);
});
