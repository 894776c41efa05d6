// Pages that a test file's tests take in turn, instead of a new page each.
//
// A new page costs Chromium a new renderer process and its first navigation. Loading a run
// page in a new page took 1.22 s and about 1.6 core-seconds; loading it again in a page that
// has been used took 0.46 s and 0.7 (12 loads each, one run). The browser tests, CPU-bound on
// two cores, load a few hundred pages.
//
// A page given back is emptied first, so that the next test gets what a new page would give it
// (the browser's HTTP cache aside): its listeners and routes removed, the storage of the origin
// it shows cleared, the mouse moved to the corner, and the page left on about:blank (which
// also closes its event streams and stops its timers). A test of another origin, or of the
// page's history, takes a new page of its own.

// the events a test may listen to (not close or crash: playwright-core's own listen to those)
const TEST_EVENTS = ['console', 'pageerror', 'dialog', 'request', 'requestfinished', 'requestfailed', 'response', 'download', 'popup',
  'framenavigated', 'frameattached', 'framedetached', 'load', 'domcontentloaded', 'websocket', 'worker', 'filechooser'];

export function pagePool(browser) {
  const idle = new Map();  // the context options (as JSON) → pages ready for them
  const keyOf = new WeakMap();  // a page → the options it was made with (as JSON)
  return {
    // a page of that viewport, made with those context options if a new one is needed
    async take(viewport, options = {}) {
      const key = JSON.stringify(options);
      const ready = idle.get(key) || [];
      for (let page = ready.pop(); page; page = ready.pop()) {
        if (page.isClosed()) continue;
        await page.setViewportSize(viewport);
        return page;
      }
      const page = await browser.newPage({ ...options, viewport });
      keyOf.set(page, key);
      return page;
    },
    async give(page) {
      if (page.isClosed()) return;
      await page.unrouteAll({ behavior: 'ignoreErrors' });
      for (const type of TEST_EVENTS) page.removeAllListeners(type);
      if (/^https?:/.test(page.url())) {
        // the tab's sessionStorage, and everything the origin stores (localStorage, IndexedDB,
        // Cache Storage, service workers, cookies); the HTTP cache stays
        await page.evaluate(() => sessionStorage.clear()).catch(() => {});
        const cdp = await page.context().newCDPSession(page);
        await cdp.send('Storage.clearDataForOrigin', { origin: new URL(page.url()).origin, storageTypes: 'all' });
        await cdp.detach();
      }
      await page.mouse.move(0, 0);
      await page.goto('about:blank');
      const key = keyOf.get(page);
      if (!idle.has(key)) idle.set(key, []);
      idle.get(key).push(page);
    },
  };
}
