// What the browser tests and the reproduction page share: a real `herdlab serve` on a free
// loopback port, and Debian's chromium through playwright-core (never a downloaded browser).
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');

// Starts `bin serve --port 0 --db DB --web WEBDIR` and resolves to { server, base, stop }
// once it says where it listens (rejects after 30 s); stop() sends SIGTERM and resolves when
// the server has exited.
export function startServer(bin, db, webDir, extra = []) {
  const server = spawn(bin, ['serve', '--port', '0', '--db', db, '--web', webDir, ...extra], { stdio: ['ignore', 'ignore', 'pipe'] });
  // a test that fails (an uncaught error, process.exit) leaves no server behind
  const orphan = () => server.kill('SIGKILL');
  process.once('exit', orphan);
  const exited = new Promise((resolve) => server.once('exit', (code) => { process.off('exit', orphan); resolve(code); }));
  const stop = () => { server.kill('SIGTERM'); return exited; };
  return new Promise((resolve, reject) => {
    let log = '';
    const timer = setTimeout(() => { server.kill('SIGKILL'); reject(new Error(`herdlab serve did not start: ${log}`)); }, 30000);
    server.once('exit', () => { clearTimeout(timer); reject(new Error(`herdlab serve exited: ${log}`)); });  // no-op once resolved
    server.stderr.on('data', (d) => {
      log += d;
      const m = log.match(/serving on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) { clearTimeout(timer); resolve({ server, base: m[1], stop }); }
    });
  });
}

// What Chromium does beside each page that a test never shows, and costs it CPU: a second
// renderer per window for the address bar's popup (a WebUI page, made ready in advance), and
// a spare renderer kept warm for the next site. Without them a run page costs about 40 %
// less CPU (12 loads: 38.5 core-s against 22.2), and the browser tests, CPU-bound on two
// cores, take that much less time.
export const UNSEEN = ['WebUIOmniboxPopup', 'WebUIOmniboxAimPopup', 'WebUIOmniboxFullPopup', 'SpareRendererForSitePerProcess'];

// The features playwright-core disables (its --disable-features switch). Chromium takes
// the last --disable-features it is given, so ours must carry these too; they are read
// from playwright-core itself (pinned by the lockfile; tests/web/browser_launch.test.mjs
// checks the switch Chromium gets), and an empty list, with a warning, if its layout
// changed (then its own switch comes first and ours, last, carries UNSEEN alone).
export function playwrightDisabledFeatures() {
  try {
    const bundle = readFileSync(join(web, 'node_modules/playwright-core/lib/coreBundle.js'), 'utf8');
    const list = bundle.match(/\bdisabledFeatures = \[([^\]]*)\]/);
    return list ? [...list[1].replace(/\/\/[^\n]*/g, '').matchAll(/"([A-Za-z0-9]+)"/g)].map((m) => m[1]) : [];
  } catch {
    return [];
  }
}

// Headless /usr/bin/chromium, without the background connections this closed network refuses.
// (`executablePath`: another program in its place, for a test of the command line)
export async function launchChromium({ executablePath = '/usr/bin/chromium' } = {}) {
  const { chromium } = await import(pathToFileURL(join(web, 'node_modules/playwright-core/index.mjs')).href);
  const theirs = playwrightDisabledFeatures();
  if (!theirs.length) process.emitWarning('playwright-core\'s disabled features were not found in its bundle: Chromium runs with them enabled');
  return chromium.launch({
    executablePath, headless: true,
    ignoreDefaultArgs: theirs.length ? [`--disable-features=${theirs.join(',')}`] : [],
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-quic',
      `--disable-features=${[...theirs, ...UNSEEN].join(',')}`],
  });
}
