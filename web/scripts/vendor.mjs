// Copies the plotting library from node_modules into vendor/, which herdlab serve serves:
// the dashboard then works offline and the server needs no Node.js at run time.
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
mkdirSync(join(web, 'vendor'), { recursive: true });
copyFileSync(join(web, 'node_modules/plotly.js-cartesian-dist-min/plotly-cartesian.min.js'), join(web, 'vendor/plotly.min.js'));
console.log('web/vendor/plotly.min.js');
