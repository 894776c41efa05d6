// Screenshots of the views, when asked: HERDLAB_SCREENSHOTS=DIR saves them there
// (docs/development.md, "The browser tests"). The default suite takes none: a tenth of the
// browser tests' CPU went into them.
import { mkdirSync } from 'node:fs';
import { join, resolve } from 'node:path';

export const shotsDir = process.env.HERDLAB_SCREENSHOTS ? resolve(process.env.HERDLAB_SCREENSHOTS) : null;
if (shotsDir) mkdirSync(shotsDir, { recursive: true });

// a screenshot of a page or a locator as DIR/name, with Playwright's options (fullPage)
export async function shot(target, name, options = {}) {
  if (shotsDir) await target.screenshot({ ...options, path: join(shotsDir, name) });
}
