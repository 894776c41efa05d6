// What the workbench's browser tests share (workbench_*.test.mjs): each file gets a real
// `herdlab serve` of its own (free port, temporary database) and Debian's chromium, pages
// at 1400×900 and 390×844 that fail their test on a console error, and the API helpers.
// Within a file the tests run in order; the first sees an empty database.
import { before, after } from 'node:test';
import assert from 'node:assert/strict';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServer, launchChromium } from '../../web/scripts/browser.mjs';
import { pagePool } from './pages.mjs';
import { tempDir } from './temp.mjs';
export { startServer };

export const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const bin = process.env.HERDLAB_BIN || join(root, 'build/herdlab');
export const web = process.env.HERDLAB_WEB || join(root, 'web');

export const DESKTOP = { width: 1400, height: 900 };
export const PHONE = { width: 390, height: 844 };
export const BIG_SEED = '11420645306540834887';  // above 2^53: a JS number would make it ...835000

export let base, browser, pool;  // pool: the pages the tests take in turn (pages.mjs)
let stopServer;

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

// a page that fails on any console error (checked by done()); `allow` only for the
// browser's own log line of an answer the test asks for (a 400 from an invalid form)
// (pages.mjs: done() gives the page back for the next open(), emptied). `fresh`: a new
// page, for a test of what the browser's empty HTTP cache asks and gets
export async function open(path, viewport = DESKTOP, allow = null, { fresh = false } = {}) {
  const page = fresh ? await browser.newPage({ viewport, acceptDownloads: true }) : await pool.take(viewport, { acceptDownloads: true });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error' && !(allow && allow.test(m.text()))) errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('dialog', (d) => d.accept());
  page.done = async () => { assert.deepEqual(errors, [], errors.join('; ')); await (fresh ? page.close() : pool.give(page)); };
  await page.goto(base + path);
  return page;
}

export const api = async (path, init) => {
  const r = await fetch(base + path, init);
  const text = await r.text();
  return { status: r.status, text, json: /json/.test(r.headers.get('content-type') || '') && text ? JSON.parse(text) : null };
};
export const post = (path, body) => api(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: typeof body === 'string' ? body : JSON.stringify(body) });
export async function submit(spec) {
  const r = await post('/experiments', spec);
  assert.equal(r.status, 201, r.text);
  return r.json.id;
}
export const toEnd = async (id) => { await (await fetch(`${base}/experiments/${id}/events`)).text(); };
export async function until(fn, what, ms = 30000) {
  const end = Date.now() + ms;
  for (;;) {
    const v = await fn();
    if (v) return v;
    if (Date.now() > end) throw new Error(`timed out waiting for ${what}`);
    await new Promise((r) => setTimeout(r, 50));
  }
}
export const speedSpec = (name, seed) => ({ kind: 'speed', name, seed, params: { controllers: ['A'], active_speeds: [0.5, 1], trials: 6, duration: 300 } });

export async function noSidewaysScroll(page, what) {
  const [scroll, width] = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
  assert.ok(scroll <= width + 1, `${what}: ${scroll} px wide on a ${width} px screen`);
}

