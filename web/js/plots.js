// Results per kind, drawn as the published figures are (docs/model.md §7: what each kind
// reports). Each draw function takes
// the /experiments/{id}/results JSON and a container, and (re)draws in place so that the
// plots update while the experiment runs. Plotly must be loaded (api.js plotly()).
import { el, fmt } from './api.js';

export const COLOURS = ['#0072B2', '#E69F00', '#009E73', '#D55E00', '#CC79A7', '#56B4E9', '#000000', '#F0E442'];

// Axis titles with units; a sweep's parameter path gets a readable name.
export const AXIS = {
  success: 'success (fraction in the goal region)',
  completion: 'completion time (s)',
  F: 'F (lower is better)',
  sigma: 'σ (genotype space)',
  generation: 'generation',
  m: 'shepherds m',
  n: 'elements n',
  n_a: 'active elements n_a',
  active_speed: 'active element speed (× 12.8 cm/s)',
  p: 'noise probability p',
};
const PATHS = {
  sensor_half_angle: 'sensor half-angle (°)', 'init_region.side': 'initialisation square side (cm)',
  'init_region.radius': 'initialisation disk radius (cm)', 'active.speed': 'active speed (× 12.8 cm/s)',
  'active.wheel_noise_std': 'active random walk σ (cm/s)', 'active.d_sh': 'active flight distance to shepherds (cm)',
  'active.d_el': 'active repulsion distance to elements (cm)', goal_region_radius: 'goal region radius (cm)',
  motor_noise: 'motor noise (fraction)', max_wheel_speed: 'top wheel speed (cm/s)',
};
export function paramName(path) {
  if (PATHS[path]) return PATHS[path];
  if (path.startsWith('sensor_noise.')) return `sensor noise ${path.slice(13).replace('_', ' ')} (probability)`;
  return path.replace(/[._]/g, ' ');
}

// the title sits below the toolbar (which takes the top 30 px), so neither covers the other
export function layout(title, extra = {}) {
  const out = { title: { text: title, font: { size: 14 }, x: 0, xanchor: 'left', xref: 'paper', y: 1, yref: 'container', yanchor: 'top', pad: { t: 34 } },
    margin: { l: 60, r: 15, t: 62, b: 55 }, legend: { orientation: 'h', y: -0.25 }, ...extra };
  for (const [k, v] of Object.entries(out))
    if (/^[xy]axis\d*$/.test(k) && typeof v?.title === 'string') out[k] = { automargin: true, ...v, title: { text: v.title } };
  return out;
}
// no upload to Plotly's cloud ("Share chart…") nor its logo: results here are unpublished
export const CONFIG = { responsive: true, displaylogo: false, showSendToCloud: false, showEditInChartStudio: false, plotlyServerURL: '',
  modeBarButtonsToRemove: ['sendChartToCloud', 'sendDataToCloud', 'editInChartStudio', 'lasso2d', 'select2d'], toImageButtonOptions: { format: 'svg' } };

// Plotly reads the text it draws (names, labels, titles, annotations) as its own markup:
// "<a href=...>" becomes a link, "<span style=...>" styles. Every such text is given to it
// with &, < and > as entities, which it draws as those characters: a name is only text.
export function plain(s) {
  return typeof s === 'string' ? s.replace(/&/g, '&amp;').replace(/</g, '&lt;').replace(/>/g, '&gt;') : s;
}
const plainAll = (v) => (Array.isArray(v) ? v.map(plain) : plain(v));
const plainTitle = (t) => (t && typeof t === 'object' ? { ...t, text: plain(t.text) } : plain(t));
function plainTrace(t) {
  const out = { ...t };
  for (const k of ['name', 'x', 'y', 'text', 'labels']) if (k in out) out[k] = plainAll(out[k]);
  if (out.legendgrouptitle) out.legendgrouptitle = plainTitle(out.legendgrouptitle);
  if (out.colorbar?.title) out.colorbar = { ...out.colorbar, title: plainTitle(out.colorbar.title) };
  return out;
}
function plainLayout(lay) {
  const out = { ...lay };
  if (out.title) out.title = plainTitle(out.title);
  for (const [k, v] of Object.entries(out)) {
    if (!/^[xy]axis\d*$/.test(k) || !v || typeof v !== 'object') continue;
    const axis = { ...v };
    if (axis.title) axis.title = plainTitle(axis.title);
    for (const a of ['categoryarray', 'tickvals', 'ticktext']) if (axis[a]) axis[a] = plainAll(axis[a]);
    out[k] = axis;
  }
  if (out.annotations) out.annotations = out.annotations.map((a) => ({ ...a, text: plain(a.text) }));
  return out;
}

// Draws and gives the plot an accessible name; its toolbar stays out of the tab order.
// Traces and layout carry plain text (see plain()); templates (hovertemplate) are the
// only markup, and name no user text but through %{...}.
export function react(div, traces, lay) {
  div.setAttribute('role', 'img');
  div.setAttribute('aria-label', lay.title?.text || 'plot');
  traces = traces.map(plainTrace);
  lay = plainLayout(lay);
  // a legend (more than one trace in it) goes under the x-axis title, at the figure's foot,
  // with room made for it: at a fraction of the plot's height it sat on that title
  const legends = traces.filter((t) => t.showlegend !== false).length;
  if (legends > 1 && lay.legend?.orientation === 'h' && lay.legend.yref !== 'container') {
    const rows = Math.ceil(legends / Math.max(1, Math.floor((div.clientWidth || 600) / 110)));
    lay = { ...lay, legend: { ...lay.legend, yref: 'container', y: 0, yanchor: 'bottom' },
      margin: { ...lay.margin, b: Math.max(lay.margin?.b ?? 55, 70 + 20 * rows) } };
  }
  const done = Plotly.react(div, traces, lay, CONFIG);
  for (const a of div.querySelectorAll('.modebar-btn, a')) a.setAttribute('tabindex', '-1');
  return done;
}

export function panel(container, id) {
  let div = container.querySelector(`[data-plot="${CSS.escape(id)}"]`);
  if (!div) {
    div = el('div', { class: 'plot', 'data-plot': id });
    container.append(div);
  }
  return div;
}

function noData(container, text) {
  if (!container.querySelector('.no-data')) container.append(el('p', { class: 'no-data help' }, text));
}

export function groupBy(items, key) {
  const m = new Map();
  for (const it of items) {
    const k = key(it);
    if (!m.has(k)) m.set(k, []);
    m.get(k).push(it);
  }
  return m;
}

export function drawEvolution(results, container) {
  const gens = results.generations || [];
  if (!gens.length) return noData(container, 'No generation yet: the plots appear with the first.');
  container.querySelector('.no-data')?.remove();
  const byRun = groupBy(gens, (g) => g.run);
  const fit = [], sig = [];
  for (const [run, rows] of byRun) {
    const c = COLOURS[run % COLOURS.length];
    const x = rows.map((g) => g.generation);
    fit.push({ x, y: rows.map((g) => g.best), name: `run ${run} best`, legendgroup: `r${run}`, mode: 'lines', line: { color: c } });
    fit.push({ x, y: rows.map((g) => g.mean), name: `run ${run} mean`, legendgroup: `r${run}`, mode: 'lines', line: { color: c, dash: 'dot' } });
    sig.push({ x, y: rows.map((g) => g.sigma), name: `run ${run}`, legendgroup: `r${run}`, showlegend: false, mode: 'lines', line: { color: c } });
    // the learning curve: the distribution mean rated on fresh trials (evaluate_every)
    const rated = rows.filter((g) => g.mean_evaluation);
    if (rated.length) {
      fit.push({ x: rated.map((g) => g.generation), y: rated.map((g) => g.mean_evaluation.mean_fitness), name: `run ${run} mean, fresh trials`,
        legendgroup: `r${run}`, mode: 'lines+markers', marker: { symbol: 'diamond', size: 7 }, line: { color: c, width: 3 },
        text: rated.map((g) => `success ${g.mean_evaluation.mean_success.toFixed(3)} over ${g.mean_evaluation.trials} trials`),
        hovertemplate: 'generation %{x}: F %{y:.3e}<br>%{text}<extra>learning curve</extra>' });
    }
  }
  const curve = gens.some((g) => g.mean_evaluation);
  react(panel(container, 'fitness'), fit, layout(curve ? 'F over generations (best, mean; the mean on fresh trials)' : 'F over generations (best, mean)', { yaxis: { type: 'log', title: AXIS.F, dtick: 1, exponentformat: 'power' }, xaxis: { title: AXIS.generation } }));
  react(panel(container, 'sigma'), sig, layout('step size σ', { yaxis: { title: AXIS.sigma }, xaxis: { title: AXIS.generation } }));
}

// in the layout of docs/model.md §5: one column per reading I, each (vl, vr)
export function controllerTable(values, name) {
  const cells = [0, 1, 2, 3].map((I) => el('td', {}, `(${values[2 * I].toFixed(3)}, ${values[2 * I + 1].toFixed(3)})`));
  return el('table', { class: 'controller', 'aria-label': `controller ${name || ''}` },
    el('thead', {}, el('tr', {}, el('th', { scope: 'col' }, 'name'), [0, 1, 2, 3].map((I) => el('th', { scope: 'col' }, `I=${I}`)))),
    el('tbody', {}, el('tr', {}, el('td', {}, name || '—'), cells)));
}

export function drawGeneralization(results, container) {
  const cells = results.cells || [];
  if (!cells.length) return noData(container, 'No cell is complete yet: the heat maps appear as cells finish.');
  container.querySelector('.no-data')?.remove();
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`)) {
    const ms = [...new Set(group.map((c) => c.vars.m))].sort((a, b) => a - b);
    const ns = [...new Set(group.map((c) => c.vars.n_a + c.vars.n_p))].sort((a, b) => a - b);
    const z = ms.map((m) => ns.map((n) => group.find((g) => g.vars.m === m && g.vars.n_a + g.vars.n_p === n)?.mean_success ?? null));
    react(panel(container, key), [{ type: 'heatmap', x: ns.map(String), y: ms.map(String), z, zmin: 0, zmax: 1, colorscale: 'Viridis',
      colorbar: { title: { text: 'success' } }, texttemplate: '%{z:.2f}', hovertemplate: 'm=%{y} n=%{x}: %{z:.3f}<extra></extra>' }],
    layout(`success: ${key}`, { xaxis: { title: AXIS.n, type: 'category' }, yaxis: { title: AXIS.m, type: 'category' } }));
  }
}

// ratio and speed: completion-time box plots of the trials themselves (whiskers at
// 1.5 IQR, Plotly's rule), the count of never-completed trials written on each box, and
// success bars. `trials`: the experiment's trials (GET /experiments/{id}/trials).
export function drawCompletion(results, container, xvar, trials = []) {
  const cells = [...(results.cells || []), ...(results.partial_cells || [])].sort((a, b) => a.cell - b.cell);
  if (!cells.length) return noData(container, 'No trial is stored yet: the plots appear as trials finish.');
  container.querySelector('.no-data')?.remove();
  const xOf = (c) => String(xvar === 'n_a' ? c.vars.n_a : c.vars.active_speed);
  const byCell = groupBy(trials, (t) => t.cell);
  const categories = [...new Set(cells.map(xOf))];
  const groups = [...groupBy(cells, (c) => c.vars.controller)];
  const boxes = [], bars = [], notes = [];
  const crowded = cells.length > 8;
  if (crowded) notes.push({ x: 0, y: 1, xref: 'paper', yref: 'paper', xanchor: 'right', yanchor: 'bottom', showarrow: false,
    text: 'never', font: { size: 9, color: '#444' }, name: 'never-label' });
  groups.forEach(([ctrl, group], i) => {
    const colour = COLOURS[i % COLOURS.length];
    const x = [], y = [];
    for (const c of group) {
      const ts = byCell.get(c.cell) || [];
      for (const t of ts) if (t.completion_time != null) { x.push(xOf(c)); y.push(t.completion_time); }
      const never = ts.filter((t) => t.completion_time == null).length;
      // over its box: grouped boxes share a category's width (0.8) evenly; many boxes get
      // the bare count (one "never" label says what it is)
      const offset = groups.length > 1 ? (i - (groups.length - 1) / 2) * (0.8 / groups.length) : 0;
      notes.push({ x: categories.indexOf(xOf(c)) + offset, y: 1, xref: 'x', yref: 'paper', yanchor: 'bottom', showarrow: false,
        text: crowded ? String(never) : `never ${never}`, font: { size: crowded ? 9 : 10, color: '#444' },
        name: `never-${ctrl}-${c.cell}` });
    }
    boxes.push({ type: 'box', name: ctrl, x, y, boxpoints: 'outliers', marker: { color: colour }, legendgroup: ctrl,
      hovertemplate: '%{fullData.name}: %{y:.1f} s<extra></extra>' });
    bars.push({ type: 'bar', name: ctrl, x: group.map(xOf), y: group.map((g) => g.mean_success), marker: { color: colour }, legendgroup: ctrl, showlegend: false });
  });
  const xt = AXIS[xvar];
  react(panel(container, 'completion'), boxes, layout('completion times (trials that completed)', {
    boxmode: 'group', annotations: notes, margin: { l: 60, r: 15, t: 80, b: 55 },
    xaxis: { title: xt, type: 'category', categoryarray: categories }, yaxis: { title: AXIS.completion, rangemode: 'tozero' } }));
  react(panel(container, 'success'), bars, layout('mean success', { barmode: 'group', yaxis: { range: [0, 1], title: AXIS.success },
    xaxis: { title: xt, type: 'category', categoryarray: categories } }));
}

export function drawNoise(results, container) {
  const cells = results.cells || [];
  if (!cells.length) return noData(container, 'No cell is complete yet: the curves appear as cells finish.');
  container.querySelector('.no-data')?.remove();
  const condition = (c) => `goal ${c.vars.noise_goal}, element ${c.vars.noise_element}`;
  const conditions = [...new Set(cells.map(condition))];
  // compared experiments (compare.js) mark each cell's source: one dash per experiment
  const sources = [...new Set(cells.map((c) => c.source).filter(Boolean))];
  const series = (c) => (c.source ? `${condition(c)} · ${c.source}` : condition(c));
  let first = true;
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`)) {
    const traces = [];
    for (const [name, g] of groupBy(group, series)) {
      // one legend for the whole figure group: the conditions have the same colour in every panel
      traces.push({ x: g.map((c) => c.vars.p), y: g.map((c) => c.mean_success), name, legendgroup: name, showlegend: first,
        mode: 'lines+markers', line: { color: COLOURS[conditions.indexOf(condition(g[0])) % COLOURS.length],
          dash: ['solid', 'dash', 'dot', 'dashdot'][Math.max(0, sources.indexOf(g[0].source)) % 4] } });
    }
    react(panel(container, key), traces, layout(`success: ${key}`, { xaxis: { title: AXIS.p }, yaxis: { range: [0, 1], title: AXIS.success } }));
    first = false;
  }
}

// evaluation and sweep: success per cell, in a chart that fits the number of swept
// parameters: a line over one, a heat map over two, bars otherwise
const BASE_VARS = ['controller', 'scenario', 'm', 'n_a', 'n_p'];
export function drawCells(results, container) {
  const cells = results.cells || [];
  if (!cells.length) return noData(container, 'No cell is complete yet: the plot appears as cells finish.');
  container.querySelector('.no-data')?.remove();
  const swept = Object.keys(cells[0].vars).filter((k) => !BASE_VARS.includes(k));
  const setup = (c) => `${c.vars.controller}${c.vars.scenario ? ` · ${c.vars.scenario}` : ''}`;
  if (swept.length === 1) {
    const [p] = swept;
    const traces = [...groupBy(cells, setup)].map(([key, g], i) => ({ x: g.map((c) => c.vars[p]), y: g.map((c) => c.mean_success), name: key,
      mode: 'lines+markers', error_y: { type: 'data', array: g.map((c) => c.std_success), visible: true }, line: { color: COLOURS[i % COLOURS.length] } }));
    react(panel(container, 'cells'), traces, layout(`success against ${paramName(p)} (± std)`, { xaxis: { title: paramName(p) }, yaxis: { range: [0, 1], title: AXIS.success } }));
    return;
  }
  if (swept.length === 2) {
    const [py, px] = swept;
    for (const [key, g] of groupBy(cells, setup)) {
      const xs = [...new Set(g.map((c) => c.vars[px]))].sort((a, b) => a - b), ys = [...new Set(g.map((c) => c.vars[py]))].sort((a, b) => a - b);
      const z = ys.map((y) => xs.map((x) => g.find((c) => c.vars[px] === x && c.vars[py] === y)?.mean_success ?? null));
      react(panel(container, key), [{ type: 'heatmap', x: xs.map(String), y: ys.map(String), z, zmin: 0, zmax: 1, colorscale: 'Viridis',
        colorbar: { title: { text: 'success' } }, texttemplate: '%{z:.2f}' }],
      layout(`success: ${key}`, { xaxis: { title: paramName(px), type: 'category' }, yaxis: { title: paramName(py), type: 'category' } }));
    }
    return;
  }
  const label = (c) => Object.entries(c.vars).filter(([k, v]) => v !== null && !['m', 'n_a', 'n_p'].includes(k)).map(([k, v]) => `${k}=${v}`).join(' ');
  react(panel(container, 'cells'), [{ type: 'bar', x: cells.map(label), y: cells.map((c) => c.mean_success),
    error_y: { type: 'data', array: cells.map((c) => c.std_success), visible: true }, marker: { color: COLOURS[0] } }],
  layout('success per cell (± std)', { yaxis: { range: [0, 1], title: AXIS.success }, xaxis: { title: 'cell' } }));
}

// The cells (complete, then partial ones of an unfinished experiment), each with a link
// to its trials. `trialsHref(cell)` gives that link.
export function cellTable(results, trialsHref) {
  const cells = [...(results.cells || []), ...(results.partial_cells || [])].sort((a, b) => a.cell - b.cell);
  if (!cells.length) return el('p', {}, 'No trial is stored yet.');
  const keys = Object.keys(cells[0].vars);
  const head = el('tr', {}, el('th', { scope: 'col' }, 'cell'), keys.map((k) => el('th', { scope: 'col' }, k)),
    ['trials', 'success', 'std', 'completed', 'median completion (s)'].map((h) => el('th', { scope: 'col' }, h)));
  const rows = cells.map((c) => el('tr', { 'data-cell': c.cell }, el('td', {}, el('a', { href: trialsHref(c.cell) }, `cell ${c.cell}`)),
    keys.map((k) => el('td', {}, c.vars[k] ?? '')),
    el('td', {}, c.partial ? `${c.trials} of ${c.of} (partial)` : c.trials), el('td', {}, c.mean_success.toFixed(3)),
    el('td', {}, c.std_success.toFixed(3)), el('td', {}, c.completed), el('td', {}, c.completion_median == null ? 'never' : fmt(c.completion_median, 1))));
  return el('table', { class: 'cells' }, el('thead', {}, head), el('tbody', {}, rows));
}

export function draw(kind, results, container, trials) {
  if (kind === 'evolution') return drawEvolution(results, container);
  if (kind === 'generalization') return drawGeneralization(results, container);
  if (kind === 'ratio') return drawCompletion(results, container, 'n_a', trials);
  if (kind === 'speed') return drawCompletion(results, container, 'active_speed', trials);
  if (kind === 'noise') return drawNoise(results, container);
  return drawCells(results, container);
}
