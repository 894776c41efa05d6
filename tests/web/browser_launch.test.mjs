// The command line Chromium gets from launchChromium (web/scripts/browser.mjs): one
// --disable-features switch (Chromium takes the last), carrying playwright-core's features
// and ours. A program in Chromium's place writes down its arguments and exits.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { chmodSync, readFileSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { launchChromium, playwrightDisabledFeatures, UNSEEN } from '../../web/scripts/browser.mjs';
import { tempDir } from './temp.mjs';

test('one --disable-features switch, with playwright-core\'s features and ours', async () => {
  const theirs = playwrightDisabledFeatures();
  assert.ok(theirs.includes('PaintHolding') && theirs.includes('HttpsUpgrades'), `read from playwright-core: ${theirs}`);
  const dir = tempDir('herdlab-launch-');
  const fake = join(dir, 'chromium');
  writeFileSync(fake, `#!/bin/sh\nprintf '%s\\n' "$@" > '${join(dir, 'args')}'\nexit 1\n`);
  chmodSync(fake, 0o755);
  await assert.rejects(launchChromium({ executablePath: fake }));
  const args = readFileSync(join(dir, 'args'), 'utf8').split('\n');
  const switches = args.filter((a) => a.startsWith('--disable-features='));
  assert.equal(switches.length, 1, switches.join(' '));
  const features = switches[0].slice('--disable-features='.length).split(',');
  for (const f of [...theirs, ...UNSEEN]) assert.ok(features.includes(f), `${f} in ${switches[0]}`);
});
