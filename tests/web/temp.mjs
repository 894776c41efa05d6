// Temporary folders for a browser test file: a fresh one for each call, removed when the
// file's process exits (after its servers have stopped: startServer's stop() waits for
// that). A file whose tests failed keeps its folders for a look, and names them.
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const made = [];
process.on('exit', (code) => {
  for (const dir of made) {
    if (code === 0) rmSync(dir, { recursive: true, force: true });
    else process.stderr.write(`kept the temporary folder ${dir}\n`);
  }
});

export function tempDir(prefix = 'herdlab-web-') {
  const dir = mkdtempSync(join(tmpdir(), prefix));
  made.push(dir);
  return dir;
}
