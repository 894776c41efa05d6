// Prints a cells.csv (herdlab run --csv) as a Markdown table.
//   node docs/scripts/table.mjs CELLS.csv                 one row per cell
//   node docs/scripts/table.mjs CELLS.csv --pivot PARAM   one row per setup, a column per value
//                                                          of PARAM: "success / median completion"
//   --only controller=A,scenario=active                   keep the rows that match (repeatable)
import { readFileSync } from 'node:fs';

const args = process.argv.slice(2);
if (args.length === 0 || args[0].startsWith('--')) {
  console.error('usage: node docs/scripts/table.mjs CELLS.csv [--pivot PARAM] [--only k=v,...]');
  process.exit(2);
}
const file = args[0];
let pivot = null;
const only = [];
for (let i = 1; i < args.length; i++) {
  if (args[i] === '--pivot') pivot = args[++i];
  else if (args[i] === '--only') only.push(Object.fromEntries(args[++i].split(',').map((kv) => kv.split('='))));
  else { console.error(`table.mjs: unknown argument ${args[i]}`); process.exit(2); }
}

const [header, ...lines] = readFileSync(file, 'utf8').trim().split('\n');
const cols = header.split(',');
const rows = lines.map((l) => Object.fromEntries(l.split(',').map((v, i) => [cols[i], v])))
  .filter((r) => only.length === 0 || only.some((o) => Object.entries(o).every(([k, v]) => r[k] === v)));
// the columns that say what a cell is: everything between cell and trials but m, n_a, n_p when constant
const setupCols = cols.slice(cols.indexOf('cell') + 1, cols.indexOf('trials'));
const varying = setupCols.filter((c) => new Set(rows.map((r) => r[c])).size > 1 || c === 'controller');
const success = (r) => Number(r.mean_success).toFixed(2);
const completion = (r) => (r.completion_median === '' ? 'never' : `${Math.round(Number(r.completion_median))} s`);

if (!pivot) {
  const head = [...varying, 'success (mean ± sd)', 'completed', 'median completion'];
  console.log(`| ${head.join(' | ')} |`);
  console.log(`|${head.map(() => '---').join('|')}|`);
  for (const r of rows)
    console.log(`| ${[...varying.map((c) => r[c]), `${success(r)} ± ${Number(r.std_success).toFixed(2)}`,
      `${r.completed}/${r.trials}`, completion(r)].join(' | ')} |`);
} else {
  if (!cols.includes(pivot)) { console.error(`table.mjs: ${file} has no column ${pivot}`); process.exit(2); }
  const keys = varying.filter((c) => c !== pivot);
  const values = [...new Set(rows.map((r) => r[pivot]))];
  const groups = new Map();
  for (const r of rows) {
    const k = keys.map((c) => r[c]).join('\u0000');
    if (!groups.has(k)) groups.set(k, { key: keys.map((c) => r[c]), by: {} });
    groups.get(k).by[r[pivot]] = r;
  }
  const head = [...keys, ...values.map((v) => `${pivot} = ${v}`)];
  console.log(`| ${head.join(' | ')} |`);
  console.log(`|${head.map(() => '---').join('|')}|`);
  for (const g of groups.values())
    console.log(`| ${[...g.key, ...values.map((v) => (g.by[v] ? `${success(g.by[v])} / ${completion(g.by[v])}` : ''))].join(' | ')} |`);
}
