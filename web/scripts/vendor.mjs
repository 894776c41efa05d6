// Copies the plotting library from node_modules into vendor/, which herdlab serve serves:
// the dashboard then works offline and the server needs no Node.js at run time. Also
// writes vendor/plotly.min.js.gz, which the server sends to clients that accept gzip
// (1.5 MB becomes about 0.45 MB).
import { copyFileSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { gzipSync, constants } from 'node:zlib';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
mkdirSync(join(web, 'vendor'), { recursive: true });
const out = join(web, 'vendor/plotly.min.js');
copyFileSync(join(web, 'node_modules/plotly.js-cartesian-dist-min/plotly-cartesian.min.js'), out);
writeFileSync(`${out}.gz`, gzipSync(readFileSync(out), { level: constants.Z_BEST_COMPRESSION }));
console.log('web/vendor/plotly.min.js web/vendor/plotly.min.js.gz');
