// What the browser tests and the reproduction page share: a real `herdlab serve` on a free
// loopback port, and Debian's chromium through playwright-core (never a downloaded browser).
import { spawn } from 'node:child_process';
import { join, dirname } from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');

// Starts `bin serve --port 0 --db DB --web WEBDIR` and resolves to { server, base } once it
// says where it listens (rejects after 30 s).
export function startServer(bin, db, webDir, extra = []) {
  const server = spawn(bin, ['serve', '--port', '0', '--db', db, '--web', webDir, ...extra], { stdio: ['ignore', 'ignore', 'pipe'] });
  return new Promise((resolve, reject) => {
    let log = '';
    const timer = setTimeout(() => reject(new Error(`herdlab serve did not start: ${log}`)), 30000);
    server.stderr.on('data', (d) => {
      log += d;
      const m = log.match(/serving on (http:\/\/127\.0\.0\.1:\d+)/);
      if (m) { clearTimeout(timer); resolve({ server, base: m[1] }); }
    });
  });
}

// Headless /usr/bin/chromium, without the background connections this closed network refuses.
export async function launchChromium() {
  const { chromium } = await import(pathToFileURL(join(web, 'node_modules/playwright-core/index.mjs')).href);
  return chromium.launch({
    executablePath: '/usr/bin/chromium', headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-quic'],
  });
}
