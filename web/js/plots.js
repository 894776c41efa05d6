// Results per kind, drawn as the published figures are (docs/model.md §7: what each kind
// reports). Each draw function takes
// the /experiments/{id}/results JSON and a container, and (re)draws in place so that the
// plots update while the experiment runs.
import { el } from './api.js';

const COLOURS = ['#0072B2', '#E69F00', '#009E73', '#D55E00', '#CC79A7', '#56B4E9', '#000000', '#F0E442'];
// Plotly 3+ reads an axis title only as { text }: axis titles given as strings become that
function layout(title, extra = {}) {
  const out = { title: { text: title, font: { size: 14 } }, margin: { l: 55, r: 15, t: 35, b: 45 }, ...extra };
  for (const [k, v] of Object.entries(out))
    if (/^[xy]axis\d*$/.test(k) && typeof v?.title === 'string') out[k] = { ...v, title: { text: v.title } };
  return out;
}
const config = { responsive: true, displaylogo: false, toImageButtonOptions: { format: 'svg' } };

function panel(container, id) {
  let div = container.querySelector(`[data-plot="${id}"]`);
  if (!div) {
    div = el('div', { class: 'plot', 'data-plot': id });
    container.append(div);
  }
  return div;
}

function groupBy(items, key) {
  const m = new Map();
  for (const it of items) {
    const k = key(it);
    if (!m.has(k)) m.set(k, []);
    m.get(k).push(it);
  }
  return m;
}

export function drawEvolution(results, container) {
  const byRun = groupBy(results.generations || [], (g) => g.run);
  const fit = [], sig = [];
  for (const [run, gens] of byRun) {
    const c = COLOURS[run % COLOURS.length];
    const x = gens.map((g) => g.generation);
    fit.push({ x, y: gens.map((g) => g.best), name: `run ${run} best`, mode: 'lines', line: { color: c } });
    fit.push({ x, y: gens.map((g) => g.mean), name: `run ${run} mean`, mode: 'lines', line: { color: c, dash: 'dot' } });
    sig.push({ x, y: gens.map((g) => g.sigma), name: `run ${run}`, mode: 'lines', line: { color: c } });
  }
  Plotly.react(panel(container, 'fitness'), fit, layout('F over generations (best, mean)', { yaxis: { type: 'log', title: 'F' }, xaxis: { title: 'generation' } }), config);
  Plotly.react(panel(container, 'sigma'), sig, layout('σ', { xaxis: { title: 'generation' } }), config);
}

// in the layout of docs/model.md §5: one column per reading I, each (vl, vr)
export function controllerTable(values, name) {
  const cells = [0, 1, 2, 3].map((I) => el('td', {}, `(${values[2 * I].toFixed(3)}, ${values[2 * I + 1].toFixed(3)})`));
  return el('table', { class: 'controller', 'aria-label': `controller ${name || ''}` },
    el('thead', {}, el('tr', {}, el('th', {}, 'name'), [0, 1, 2, 3].map((I) => el('th', {}, `I=${I}`)))),
    el('tbody', {}, el('tr', {}, el('td', {}, name || '—'), cells)));
}

export function drawGeneralization(results, container) {
  const cells = results.cells || [];
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`)) {
    const ms = [...new Set(group.map((c) => c.vars.m))].sort((a, b) => a - b);
    const ns = [...new Set(group.map((c) => c.vars.n_a + c.vars.n_p))].sort((a, b) => a - b);
    const z = ms.map((m) => ns.map((n) => {
      const c = group.find((g) => g.vars.m === m && g.vars.n_a + g.vars.n_p === n);
      return c ? c.mean_success : null;
    }));
    Plotly.react(panel(container, key), [{ type: 'heatmap', x: ns.map(String), y: ms.map(String), z, zmin: 0, zmax: 1, colorscale: 'Viridis',
      texttemplate: '%{z:.2f}', hovertemplate: 'm=%{y} n=%{x}: %{z:.3f}<extra></extra>' }],
    layout(`success: ${key}`, { xaxis: { title: 'n', type: 'category' }, yaxis: { title: 'm', type: 'category' } }), config);
  }
}

// ratio and speed: completion-time box plots (quartiles of the cell) with success bars
export function drawCompletion(results, container, xvar) {
  const cells = results.cells || [];
  const xOf = (c) => (xvar === 'n_a' ? c.vars.n_a : c.vars.active_speed);
  const boxes = [], bars = [];
  let i = 0;
  for (const [ctrl, group] of groupBy(cells, (c) => c.vars.controller)) {
    const c = COLOURS[i++ % COLOURS.length];
    const done = group.filter((g) => g.completion_median != null);
    boxes.push({ type: 'box', name: ctrl, x: done.map(xOf), q1: done.map((g) => g.completion_q1 ?? g.completion_median),
      median: done.map((g) => g.completion_median), q3: done.map((g) => g.completion_q3 ?? g.completion_median),
      lowerfence: done.map((g) => g.completion_q1 ?? g.completion_median), upperfence: done.map((g) => g.completion_q3 ?? g.completion_median),
      marker: { color: c } });
    bars.push({ type: 'bar', name: ctrl, x: group.map(xOf), y: group.map((g) => g.mean_success), marker: { color: c } });
  }
  const xt = xvar === 'n_a' ? 'active elements n_a' : 'active speed (× shepherd)';
  Plotly.react(panel(container, 'completion'), boxes, layout('completion time (s), quartiles', { boxmode: 'group', xaxis: { title: xt } }), config);
  Plotly.react(panel(container, 'success'), bars, layout('success', { barmode: 'group', yaxis: { range: [0, 1] }, xaxis: { title: xt } }), config);
}

export function drawNoise(results, container) {
  const cells = results.cells || [];
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`)) {
    const traces = [];
    let i = 0;
    for (const [cond, g] of groupBy(group, (c) => `goal ${c.vars.noise_goal}, element ${c.vars.noise_element}`)) {
      traces.push({ x: g.map((c) => c.vars.p), y: g.map((c) => c.mean_success), name: cond, mode: 'lines+markers', line: { color: COLOURS[i++ % COLOURS.length] } });
    }
    Plotly.react(panel(container, key), traces, layout(`success: ${key}`, { xaxis: { title: 'p' }, yaxis: { range: [0, 1], title: 'success' } }), config);
  }
}

// evaluation and sweep: success per cell, in a chart that fits the number of swept
// parameters: a line over one, a heat map over two, bars otherwise
const BASE_VARS = ['controller', 'scenario', 'm', 'n_a', 'n_p'];
export function drawCells(results, container) {
  const cells = results.cells || [];
  if (!cells.length) return;  // the chart's shape follows the first cells
  const swept = cells.length ? Object.keys(cells[0].vars).filter((k) => !BASE_VARS.includes(k)) : [];
  const setup = (c) => `${c.vars.controller}${c.vars.scenario ? ` · ${c.vars.scenario}` : ''}`;
  if (swept.length === 1) {
    const [p] = swept;
    const traces = [...groupBy(cells, setup)].map(([key, g], i) => ({ x: g.map((c) => c.vars[p]), y: g.map((c) => c.mean_success), name: key,
      mode: 'lines+markers', error_y: { type: 'data', array: g.map((c) => c.std_success), visible: true }, line: { color: COLOURS[i % COLOURS.length] } }));
    Plotly.react(panel(container, 'cells'), traces, layout(`success against ${p} (± std)`, { xaxis: { title: p }, yaxis: { range: [0, 1] } }), config);
    return;
  }
  if (swept.length === 2) {
    const [py, px] = swept;
    for (const [key, g] of groupBy(cells, setup)) {
      const xs = [...new Set(g.map((c) => c.vars[px]))].sort((a, b) => a - b), ys = [...new Set(g.map((c) => c.vars[py]))].sort((a, b) => a - b);
      const z = ys.map((y) => xs.map((x) => g.find((c) => c.vars[px] === x && c.vars[py] === y)?.mean_success ?? null));
      Plotly.react(panel(container, key), [{ type: 'heatmap', x: xs.map(String), y: ys.map(String), z, zmin: 0, zmax: 1, colorscale: 'Viridis', texttemplate: '%{z:.2f}' }],
        layout(`success: ${key}`, { xaxis: { title: px, type: 'category' }, yaxis: { title: py, type: 'category' } }), config);
    }
    return;
  }
  const label = (c) => Object.entries(c.vars).filter(([k, v]) => v !== null && !['m', 'n_a', 'n_p'].includes(k)).map(([k, v]) => `${k}=${v}`).join(' ');
  Plotly.react(panel(container, 'cells'), [{ type: 'bar', x: cells.map(label), y: cells.map((c) => c.mean_success),
    error_y: { type: 'data', array: cells.map((c) => c.std_success), visible: true }, marker: { color: COLOURS[0] } }],
  layout('success per cell (± std)', { yaxis: { range: [0, 1] } }), config);
}

export function cellTable(results) {
  const cells = results.cells || [];
  if (!cells.length) return el('p', {}, 'No cell is complete yet.');
  const keys = Object.keys(cells[0].vars);
  const head = el('tr', {}, keys.map((k) => el('th', {}, k)), ['trials', 'success', 'std', 'completed', 'median completion (s)'].map((h) => el('th', {}, h)));
  const rows = cells.map((c) => el('tr', {}, keys.map((k) => el('td', {}, c.vars[k] ?? '')), el('td', {}, c.trials), el('td', {}, c.mean_success.toFixed(3)),
    el('td', {}, c.std_success.toFixed(3)), el('td', {}, c.completed), el('td', {}, c.completion_median == null ? 'never' : c.completion_median.toFixed(1))));
  return el('table', { class: 'cells' }, el('thead', {}, head), el('tbody', {}, rows));
}

export function draw(kind, results, container) {
  if (kind === 'evolution') return drawEvolution(results, container);
  if (kind === 'generalization') return drawGeneralization(results, container);
  if (kind === 'ratio') return drawCompletion(results, container, 'n_a');
  if (kind === 'speed') return drawCompletion(results, container, 'active_speed');
  if (kind === 'noise') return drawNoise(results, container);
  return drawCells(results, container);
}
