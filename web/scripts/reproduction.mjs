// Writes docs/reproduction.md from a run of docs/reproduce.sh: serves that run's database
// with `herdlab serve`, opens each experiment in the dashboard (Debian's chromium through
// playwright-core), exports each of its plots as PNG with Plotly.toImage (what the plots'
// camera button does), and turns the JSON results into tables.
//   node web/scripts/reproduction.mjs [RUN_DIR] [DOC]   (build/reproduction, docs/reproduction.md)
//   node web/scripts/reproduction.mjs --full [RUN_DIR] [DOC]
//        (the published scale, from `docs/reproduce.sh --full`: build/reproduction-full,
//         docs/reproduction-full.md)
import { existsSync, mkdirSync, readFileSync, writeFileSync } from 'node:fs';
import { join, dirname, relative } from 'node:path';
import { fileURLToPath } from 'node:url';
import { startServer, launchChromium } from './browser.mjs';

const root = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const args = process.argv.slice(2);
const full = args[0] === '--full';
if (full) args.shift();
const run = args[0] || join(root, full ? 'build/reproduction-full' : 'build/reproduction');
const doc = args[1] || join(root, full ? 'docs/reproduction-full.md' : 'docs/reproduction.md');
const images = join(dirname(doc), full ? 'reproduction-full' : 'reproduction');
mkdirSync(images, { recursive: true });

const titles = JSON.parse(readFileSync(join(root, 'presets/titles.json'), 'utf8'));
const times = Object.fromEntries(readFileSync(join(run, 'times.tsv'), 'utf8').trim().split('\n').map((l) => l.split('\t')));
// the full scale: what docs/reproduce.sh --full ran (times.tsv), in its order
const names = full ? Object.keys(times) : ['evolution-A', 'evolution-P', 'evolution-AP', 'generalization', 'ratio', 'speed', 'noise'];
const results = Object.fromEntries(names.map((n) => [n, JSON.parse(readFileSync(join(run, `${n}.json`), 'utf8'))]));

// ---- numbers ----
const fmt = (x, d = 2) => (x === null || x === undefined ? '–' : Number(x).toFixed(d));
const sci = (x) => (x === null || x === undefined ? '–' : Number(x).toExponential(2));
function table(header, rows) {
  return [`| ${header.join(' | ')} |`, `|${header.map(() => '---').join('|')}|`, ...rows.map((r) => `| ${r.join(' | ')} |`)].join('\n');
}
// one table: a row per value of rowKey, a column per value of colKey, cell(c) in each
function pivot(cells, rowKey, colKey, cell, rowTitle) {
  const rows = [...new Set(cells.map(rowKey))];
  const cols = [...new Set(cells.map(colKey))];
  const at = new Map(cells.map((c) => [`${rowKey(c)}|${colKey(c)}`, c]));
  return table([rowTitle, ...cols.map(String)], rows.map((r) => [String(r), ...cols.map((k) => (at.has(`${r}|${k}`) ? cell(at.get(`${r}|${k}`)) : ''))]));
}
const successAndMedian = (c) => `${fmt(c.mean_success)} / ${fmt(c.completion_median, 0)}`;

function evolutionTables(r) {
  const runs = table(['run', 'generations', 'stop', 'best F (evolution)', 'post-evaluation: mean F', 'mean success', 'completed'],
    r.runs.map((o) => [o.run, o.generations, o.stop_reason, sci(o.best.fitness), sci(o.post_evaluation.mean_fitness),
      fmt(o.post_evaluation.mean_success), `${o.post_evaluation.completed} / ${o.post_evaluation.trials}`]));
  const fc = r.final_controller;
  return `${runs}\n\nFinal controller \`${fc.name}\` (run ${fc.run}; v0 … v7, the order of docs/model.md §5): ` +
    `\`[${fc.values.map((v) => v.toFixed(3)).join(', ')}]\``;
}

function sweepTables(name, r) {
  const cells = r.cells;
  const v = (c) => c.vars;
  if (name === 'generalization') {
    const groups = [...new Set(cells.map((c) => `${v(c).controller} on ${v(c).scenario}`))];
    return 'Mean success per m (rows) × n (columns):\n\n' + groups.map((g) => `**${g}**\n\n` +
      pivot(cells.filter((c) => `${v(c).controller} on ${v(c).scenario}` === g), (c) => v(c).m, (c) => v(c).n_a + v(c).n_p, (c) => fmt(c.mean_success), 'm')).join('\n\n');
  }
  if (name === 'ratio') return 'Mean success / median completion time (s; – when fewer than half completed), per active count n_a (of 10):\n\n' +
    pivot(cells, (c) => v(c).n_a, (c) => v(c).controller, successAndMedian, 'n_a');
  if (name === 'speed') return 'Mean success / median completion time (s), per active-element speed (of the shepherds\' speed):\n\n' +
    pivot(cells, (c) => v(c).active_speed, (c) => v(c).controller, successAndMedian, 'speed');
  return 'Mean success per noise level p (columns), for each controller, scenario and condition (goal sensor / element sensor). ' +
    'At p = 0 the four conditions are the same noise-free world, but each cell draws its own initial states (docs/model.md §8: a seed per ' +
    `cell and trial), so their spread at p = 0 is the sampling error of ${r.spec.params.trials} trials:\n\n` +
    pivot(cells, (c) => `${v(c).controller}, ${v(c).scenario}, ${v(c).noise_goal}/${v(c).noise_element}`, (c) => v(c).p, (c) => fmt(c.mean_success), 'controller, scenario, goal/element');
}

// ---- plots, from the dashboard ----
const { server, base } = await startServer(join(root, 'build/herdlab'), join(run, 'reproduction.db'), join(root, 'web'));
const browser = await launchChromium();
const plots = {};
try {
  for (const name of names) {
    const id = results[name].experiment.id;
    const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
    await page.goto(`${base}/#/experiment?id=${id}`);
    await page.waitForFunction(() => /^done/.test(document.querySelector('p.status')?.textContent || '') &&
      document.querySelectorAll('.js-plotly-plot').length > 0, null, { timeout: 60000 });
    const exported = await page.evaluate(async () => Promise.all([...document.querySelectorAll('.js-plotly-plot')].map(async (d) => ({
      title: d.layout?.title?.text || '',
      png: await Plotly.toImage(d, { format: 'png', width: 760, height: 420, scale: 1 }),
    }))));
    plots[name] = exported.map(({ title, png }, k) => {
      const file = join(images, `${name}-${k + 1}.png`);
      writeFileSync(file, Buffer.from(png.split(',')[1], 'base64'));
      return { title, path: relative(dirname(doc), file) };
    });
    await page.close();
  }
} finally {
  await browser.close();
  server.kill('SIGTERM');
}

// ---- the document ----
const total = names.reduce((s, n) => s + Number(times[n]), 0);
const hm = (sec) => (sec >= 3600 ? `${Math.floor(sec / 3600)} h ${Math.round((sec % 3600) / 60)} min` : sec >= 60 ? `${Math.round(sec / 60)} min` : `${sec.toFixed(0)} s`);
// what the numbers show, written by hand after the run: docs/reproduction-full/NAME.md
const said = (n) => { const f = join(images, `${n}.md`); return existsSync(f) ? readFileSync(f, 'utf8').trim() + '\n\n' : ''; };
let md;
if (full) {
  md = `# The published analyses at the published scale

The sweep analyses of the study, run with this project's own commands on the 2-core
development machine, one after another, into one database:

\`\`\`sh
bash docs/reproduce.sh --full               # herdlab run SPEC, for each spec below
node web/scripts/reproduction.mjs --full    # this page: the dashboard's plots as PNG, the tables
\`\`\`

Each is \`build/herdlab run SPEC --db build/reproduction-full/reproduction.db --threads 2 --csv
build/reproduction-full/NAME --out build/reproduction-full/NAME.json\`, timed. The seeds are the
specs' own, so these numbers come out the same on every machine; only the times differ. The
controllers are the published A, P and A+P (docs/model.md §5), in the world of docs/model.md
(the random walk in wheel units, §9.1).

| analysis | spec | trials | estimated (\`--estimate\`) | wall time (2 threads) |
|---|---|---|---|---|
${names.map((n) => `| ${titles[n] || n} | \`${results[n].experiment.name}\` | ${results[n].experiment.progress.total.toLocaleString('en')} | ${hm(results[n].experiment.estimate.wall_seconds)} | ${hm(Number(times[n]))} |`).join('\n')}
| all | | | | ${hm(total)} |

Made by herdlab ${results[names[0]].provenance?.herdlab_version ?? ''} at commit \`${results[names[0]].provenance?.git_commit ?? 'unknown'}\`.
${existsSync(join(run, 'note.md')) ? `${readFileSync(join(run, 'note.md'), 'utf8').trim()}\n` : ''}
`;
  for (const name of names) {
    const r = results[name];
    md += `## ${titles[name] || name}\n\n`;
    md += `${r.experiment.progress.total.toLocaleString('en')} trials of ${r.spec.params.duration ?? 1500} s, ${hm(Number(times[name]))} here.\n\n`;
    md += said(name) + sweepTables(name, r) + '\n\n';
    for (const p of plots[name]) md += `![${p.title}](${p.path})\n\n`;
  }
} else {
md = `# Reproducing the published analyses, at quick scale

The seven quick presets (\`presets/quick/\`) run with this project's own commands on the
2-core development machine, one after another, into one database:

\`\`\`sh
bash docs/reproduce.sh                      # herdlab run presets/quick/NAME.json, for each NAME
node web/scripts/reproduction.mjs           # this page: the dashboard's plots as PNG, the tables
\`\`\`

\`docs/reproduce.sh\` runs, for each preset,
\`build/herdlab run presets/quick/NAME.json --db build/reproduction/reproduction.db --threads 2
--csv build/reproduction/NAME --out build/reproduction/NAME.json\` and times it. The plots are
the dashboard's own (\`#/experiment?id=N\`), exported with Plotly's image export, as the
camera button of every plot does. The seeds are the presets' (1), so these numbers come out
the same on every machine; only the times differ.

The quick presets are far smaller than the study (2 CMA-ES runs of 20 generations with
λ = 10 and 3 trials of 300 s, instead of 30 runs of 500 generations; 5–10 trials per cell
instead of 100; 600 s trials instead of 1,500 s): they show that every analysis runs end
to end and what its output looks like, not the published effect sizes. The sweeps use the
published controllers A, P and A+P (docs/model.md §5); the evolutions evolve their own.

The sweeps at the published scale are in [reproduction-full.md](reproduction-full.md).

| preset | what | trials | estimated (\`--estimate\`) | wall time (2 threads) |
|---|---|---|---|---|
${names.map((n) => `| \`${n}\` | ${titles[n]} | ${results[n].experiment.progress.total} | ${results[n].experiment.estimate.wall_seconds.toFixed(0)} s | ${Number(times[n]).toFixed(1)} s |`).join('\n')}
| all | | | | ${total.toFixed(0)} s |

`;
// the medium-scale evolution (docs/reproduction-medium.md, written by hand from its run:
// it takes hours, not minutes) stays in the page when the quick presets are run again
const medium = join(root, 'docs/reproduction-medium.md');
if (existsSync(medium)) md += readFileSync(medium, 'utf8') + '\n';
for (const name of names) {
  const r = results[name];
  md += `## ${titles[name]} (\`${name}\`)\n\n`;
  md += `\`build/herdlab run presets/quick/${name}.json\`: ${Number(times[name]).toFixed(1)} s.\n\n`;
  md += (r.kind === 'evolution' ? evolutionTables(r) : sweepTables(name, r)) + '\n\n';
  for (const p of plots[name]) md += `![${p.title}](${p.path})\n\n`;
}
}
writeFileSync(doc, md);
console.log(`wrote ${doc} and ${Object.values(plots).flat().length} images in ${images}`);
