// Results per kind, drawn as the published figures are (docs/model.md §7: what each kind
// reports). Each draw function takes
// the /experiments/{id}/results JSON and a container, and (re)draws in place so that the
// plots update while the experiment runs. Plotly must be loaded (api.js plotly()).
import { el, fmt } from './api.js';
import { byVars, compareValues, survival, wilson } from './stats.js';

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
    // an entry is its symbol and its name (about 6 px a letter at the legend's size)
    const longest = Math.max(0, ...traces.filter((t) => t.showlegend !== false).map((t) => String(t.name ?? '').length));
    const rows = Math.ceil(legends / Math.max(1, Math.floor((div.clientWidth || 600) / Math.max(110, 50 + 6 * longest))));
    const b = Math.max(lay.margin?.b ?? 55, 70 + 20 * rows);
    // the plot keeps at least 200 px of its own above a tall legend
    const height = lay.height ?? Math.max(div.clientHeight || 320, (lay.margin?.t ?? 62) + b + 200);
    lay = { ...lay, height, legend: { ...lay.legend, yref: 'container', y: 0, yanchor: 'bottom' }, margin: { ...lay.margin, b } };
  }
  const done = Plotly.react(div, traces, lay, CONFIG);
  for (const a of div.querySelectorAll('.modebar-btn, a')) a.setAttribute('tabindex', '-1');
  return done;
}

// the container's div of that id for a figure, made at its end the first time: a panel
// of the kind's own (class plot, data-plot) or a figure beside them (class figure,
// data-figure: the survival curves)
function slot(container, id, cls) {
  const attr = `data-${cls === 'plot' ? 'plot' : 'figure'}`;
  let div = container.querySelector(`[${attr}="${CSS.escape(id)}"]`);
  if (!div) {
    div = el('div', { class: cls, [attr]: id });
    container.append(div);
  }
  return div;
}
export const panel = (container, id) => slot(container, id, 'plot');
export const figure = (container, id) => slot(container, id, 'figure');

// the complete cells, then the partial ones of an unfinished experiment
export const allCells = (results) => [...(results.cells || []), ...(results.partial_cells || [])];
// what a partial cell's point or bar says of it
export const partialText = (c) => (c.partial ? `partial, ${c.trials} of ${c.of} trials` : '');
// Wilson 95 % interval of a cell's mean success, n = its trials
export const successCi = (c) => wilson(c.mean_success, c.trials);
// Plotly error bars of those intervals (asymmetric: never past 1 nor below 0)
export function wilsonBars(cells) {
  const ci = cells.map(successCi);
  return { type: 'data', symmetric: false, visible: true, array: cells.map((c, i) => ci[i][1] - c.mean_success),
    arrayminus: cells.map((c, i) => c.mean_success - ci[i][0]) };
}
// per point: [n, low, high, partial] for a hovertemplate (HOVER_N)
const hoverData = (c) => [c.trials, ...successCi(c), c.partial ? ` (${partialText(c)})` : ''];
const HOVER_N = '%{y:.3f} [%{customdata[1]:.3f}, %{customdata[2]:.3f}], n = %{customdata[0]}%{customdata[3]}';
// a partial cell is drawn lighter
const PARTIAL_OPACITY = 0.4;

// the cells' labels by the variables that differ between them (all of them if none does)
export const differingKeys = (cells) => Object.keys(cells[0]?.vars || {}).filter((k) => new Set(cells.map((c) => JSON.stringify(c.vars[k]))).size > 1);
export function shortLabels(cells, label = (c) => Object.entries(c.vars).filter(([, v]) => v !== null).map(([k, v]) => `${k}=${v}`).join(' ')) {
  const keys = differingKeys(cells);
  return cells.map((c) => (keys.length ? keys.map((k) => `${k}=${c.vars[k]}`).join(' ') : label(c)) || 'all');
}
// cells in the numeric order of their variables (the order of their keys)
export const inOrder = (cells) => [...cells].sort(byVars(Object.keys(cells[0]?.vars || {})));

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

// an evolution: per run the best F so far (the generation's own best on hover), the mean
// F of each generation and, when it was rated (evaluate_every), the distribution mean's F
// on fresh trials; a log axis with a tick at every decade that the data span
export function drawEvolution(results, container) {
  const gens = results.generations || [];
  if (!gens.length) return noData(container, 'No generation yet: the plots appear with the first.');
  container.querySelector('.no-data')?.remove();
  const byRun = groupBy(gens, (g) => g.run);
  const fit = [], sig = [], values = [];
  for (const [run, rows] of byRun) {
    const c = COLOURS[run % COLOURS.length];
    const x = rows.map((g) => g.generation);
    let low = Infinity;
    const sofar = rows.map((g) => (low = Math.min(low, g.best_so_far_fitness ?? g.best, g.best)));
    values.push(...sofar, ...rows.map((g) => g.mean));
    fit.push({ x, y: sofar, name: `run ${run} best so far`, legendgroup: `r${run}`, mode: 'lines', line: { color: c, shape: 'hv' },
      customdata: rows.map((g) => g.best), hovertemplate: 'generation %{x}: best so far %{y:.3e}<br>this generation\'s best %{customdata:.3e}<extra></extra>' });
    fit.push({ x, y: rows.map((g) => g.mean), name: `run ${run} mean`, legendgroup: `r${run}`, mode: 'lines', line: { color: c, dash: 'dot' },
      hovertemplate: 'generation %{x}: mean %{y:.3e}<extra></extra>' });
    sig.push({ x, y: rows.map((g) => g.sigma), name: `run ${run}`, legendgroup: `r${run}`, showlegend: false, mode: 'lines', line: { color: c } });
    // the learning curve: the distribution mean rated on fresh trials (evaluate_every)
    const rated = rows.filter((g) => g.mean_evaluation);
    if (rated.length) {
      values.push(...rated.map((g) => g.mean_evaluation.mean_fitness));
      fit.push({ x: rated.map((g) => g.generation), y: rated.map((g) => g.mean_evaluation.mean_fitness), name: `run ${run} mean, fresh trials`,
        legendgroup: `r${run}`, mode: 'lines+markers', marker: { symbol: 'diamond', size: 7 }, line: { color: c, width: 3 },
        text: rated.map((g) => `success ${g.mean_evaluation.mean_success.toFixed(3)} over ${g.mean_evaluation.trials} trials`),
        hovertemplate: 'generation %{x}: F %{y:.3e}<br>%{text}<extra>learning curve</extra>' });
    }
  }
  const curve = gens.some((g) => g.mean_evaluation);
  // whole decades around the data, so that at least two ticks are drawn at any size
  const logs = values.filter((v) => v > 0).map(Math.log10);
  const lo = Math.floor(Math.min(...logs)), hi = Math.max(lo + 1, Math.ceil(Math.max(...logs)));
  const title = { ...layout('F over generations').title,
    subtitle: { text: curve ? 'best so far · mean · mean on fresh trials' : 'best so far · generation mean', font: { size: 12 } } };
  react(panel(container, 'fitness'), fit, layout('', { title, margin: { l: 60, r: 15, t: 96, b: 55 },
    yaxis: { type: 'log', title: AXIS.F, range: [lo, hi], dtick: 1, tick0: 0, exponentformat: 'power', showexponent: 'all' }, xaxis: { title: AXIS.generation } }));
  react(panel(container, 'sigma'), sig, layout('step size σ', { yaxis: { title: AXIS.sigma }, xaxis: { title: AXIS.generation } }));
}

// in the layout of docs/model.md §5: one column per reading I, each (vl, vr)
export function controllerTable(values, name) {
  const cells = [0, 1, 2, 3].map((I) => el('td', {}, `(${values[2 * I].toFixed(3)}, ${values[2 * I + 1].toFixed(3)})`));
  return el('table', { class: 'controller', 'aria-label': `controller ${name || ''}` },
    el('thead', {}, el('tr', {}, el('th', { scope: 'col' }, 'name'), [0, 1, 2, 3].map((I) => el('th', { scope: 'col' }, `I=${I}`)))),
    el('tbody', {}, el('tr', {}, el('td', {}, name || '—'), cells)));
}

// A success heat map of cells over two variables (numeric order), each square's text its
// mean (and "partial k/N" for a partial cell), its hover the Wilson 95 % interval and n
function successMap(div, cells, xOf, yOf, title, xTitle, yTitle) {
  const xs = [...new Set(cells.map(xOf))].sort(compareValues), ys = [...new Set(cells.map(yOf))].sort(compareValues);
  const at = ys.map((y) => xs.map((x) => cells.find((c) => xOf(c) === x && yOf(c) === y)));
  const z = at.map((row) => row.map((c) => c?.mean_success ?? null));
  const customdata = at.map((row) => row.map((c) => (c ? hoverData(c) : [0, 0, 1, ''])));
  const text = at.map((row) => row.map((c) => (c?.partial ? `partial ${c.trials}/${c.of}` : '')));
  return react(div, [{ type: 'heatmap', x: xs.map(String), y: ys.map(String), z, zmin: 0, zmax: 1, colorscale: 'Viridis', customdata, text,
    colorbar: { title: { text: 'success' } }, texttemplate: '%{z:.2f}<br>%{text}',
    hovertemplate: `${yTitle} %{y}, ${xTitle} %{x}: ${HOVER_N.replace('%{y:.3f}', '%{z:.3f}')} trials<extra>Wilson 95 %</extra>` }],
  layout(title, { xaxis: { title: xTitle, type: 'category' }, yaxis: { title: yTitle, type: 'category' } }));
}

export function drawGeneralization(results, container) {
  const cells = allCells(results);
  if (!cells.length) return noData(container, 'No trial is stored yet: the heat maps appear as trials finish.');
  container.querySelector('.no-data')?.remove();
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`))
    successMap(panel(container, key), group, (c) => c.vars.n_a + c.vars.n_p, (c) => c.vars.m, `success: ${key}`, AXIS.n, AXIS.m);
}

// Compared experiments (compare.js overlay) mark each cell with its experiment's index
// (`origin`) and its own controller (`base`): one colour per controller, and per
// experiment a marker, a fill and a dash of its own.
export const SYMBOLS = ['circle', 'diamond', 'square', 'triangle-up'];
export const DASHES = ['solid', 'dash', 'dot', 'dashdot'];
const PATTERNS = ['', '/', '.', 'x'];
const controllerOf = (c) => c.base ?? c.vars.controller;

// ratio and speed: completion-time box plots of the trials themselves (whiskers at
// 1.5 IQR, Plotly's rule), the count of never-completed trials written on each box, and
// success bars with their Wilson 95 % interval (a partial cell lighter, and said so).
// `trials`: the experiment's trials (GET /experiments/{id}/trials).
export function drawCompletion(results, container, xvar, trials = []) {
  const xOf = (c) => String(xvar === 'n_a' ? c.vars.n_a : c.vars.active_speed);
  const cells = allCells(results).sort((a, b) => compareValues(a.vars[xvar], b.vars[xvar]) || a.cell - b.cell);
  if (!cells.length) return noData(container, 'No trial is stored yet: the plots appear as trials finish.');
  container.querySelector('.no-data')?.remove();
  const byCell = groupBy(trials, (t) => t.cell);
  const categories = [...new Set(cells.map(xOf))];
  const groups = [...groupBy(cells, (c) => c.vars.controller)];
  const controllers = [...new Set(cells.map(controllerOf))];
  const boxes = [], bars = [], notes = [];
  const crowded = cells.length > 8;
  if (crowded) notes.push({ x: 0, y: 1, xref: 'paper', yref: 'paper', xanchor: 'right', yanchor: 'bottom', showarrow: false,
    text: 'never', font: { size: 9, color: '#444' }, name: 'never-label' });
  groups.forEach(([ctrl, group], i) => {
    const colour = COLOURS[controllers.indexOf(controllerOf(group[0])) % COLOURS.length];
    const origin = group[0].origin ?? 0;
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
    boxes.push({ type: 'box', name: ctrl, x, y, boxpoints: 'outliers', marker: { color: colour, symbol: SYMBOLS[origin % SYMBOLS.length] }, legendgroup: ctrl,
      ...(origin % 2 ? { fillcolor: 'rgba(255,255,255,0)' } : {}), hovertemplate: '%{fullData.name}: %{y:.1f} s<extra></extra>' });
    bars.push({ type: 'bar', name: ctrl, x: group.map(xOf), y: group.map((g) => g.mean_success), legendgroup: ctrl, showlegend: false,
      marker: { color: colour, opacity: group.map((g) => (g.partial ? PARTIAL_OPACITY : 1)), pattern: { shape: PATTERNS[origin % PATTERNS.length] } },
      error_y: wilsonBars(group), customdata: group.map(hoverData), text: group.map(partialText), textposition: 'inside', insidetextanchor: 'start',
      hovertemplate: `%{fullData.name}, %{x}: ${HOVER_N} trials<extra>Wilson 95 %</extra>` });
  });
  const xt = AXIS[xvar];
  react(panel(container, 'completion'), boxes, layout('completion times (trials that completed)', {
    boxmode: 'group', annotations: notes, margin: { l: 60, r: 15, t: 80, b: 55 },
    xaxis: { title: xt, type: 'category', categoryarray: categories }, yaxis: { title: AXIS.completion, rangemode: 'tozero' } }));
  react(panel(container, 'success'), bars, layout('mean success, Wilson 95 % interval', { barmode: 'group', yaxis: { range: [0, 1], title: AXIS.success },
    xaxis: { title: xt, type: 'category', categoryarray: categories } }));
}

// a colour with alpha, for a band
const tint = (hex, alpha) => `rgba(${[1, 3, 5].map((i) => parseInt(hex.slice(i, i + 2), 16)).join(',')},${alpha})`;
// the Wilson 95 % band of a curve of cells as a filled shape behind it (a shape, so that
// the figure's traces stay its curves)
function band(xs, cells, colour) {
  const ci = cells.map(successCi);
  const pts = [...xs.map((x, i) => `${x},${ci[i][1]}`), ...xs.map((x, i) => `${x},${ci[i][0]}`).reverse()];
  return { type: 'path', path: `M ${pts.join(' L ')} Z`, xref: 'x', yref: 'y', layer: 'below', fillcolor: tint(colour, 0.12), line: { width: 0 } };
}

export function drawNoise(results, container) {
  const cells = allCells(results).sort((a, b) => a.vars.p - b.vars.p);
  if (!cells.length) return noData(container, 'No trial is stored yet: the curves appear as trials finish.');
  container.querySelector('.no-data')?.remove();
  const condition = (c) => `goal ${c.vars.noise_goal}, element ${c.vars.noise_element}`;
  const conditions = [...new Set(cells.map(condition))];
  // compared experiments (compare.js) mark each cell's source: one dash per experiment
  const sources = [...new Set(cells.map((c) => c.source).filter(Boolean))];
  const series = (c) => (c.source ? `${condition(c)} · ${c.source}` : condition(c));
  let first = true;
  for (const [key, group] of groupBy(cells, (c) => `${c.vars.controller} · ${c.vars.scenario}`)) {
    const traces = [], shapes = [];
    for (const [name, g] of groupBy(group, series)) {
      // one legend for the whole figure group: the conditions have the same colour in every panel
      const colour = COLOURS[conditions.indexOf(condition(g[0])) % COLOURS.length];
      const x = g.map((c) => c.vars.p);
      shapes.push(band(x, g, colour));
      traces.push({ x, y: g.map((c) => c.mean_success), name, legendgroup: name, showlegend: first,
        mode: 'lines+markers', line: { color: colour, dash: DASHES[Math.max(0, sources.indexOf(g[0].source)) % DASHES.length] },
        // a partial cell's point is open
        marker: { color: colour, symbol: g.map((c) => (c.partial ? 'circle-open' : 'circle')), size: 7 },
        customdata: g.map(hoverData), hovertemplate: `p %{x}: ${HOVER_N} trials<extra>%{fullData.name}</extra>` });
    }
    react(panel(container, key), traces, layout(`success: ${key} (band: Wilson 95 %)`, { shapes,
      xaxis: { title: AXIS.p }, yaxis: { range: [0, 1], title: AXIS.success } }));
    first = false;
  }
}

// evaluation and sweep: success per cell with its Wilson 95 % interval, in a chart that
// fits the number of swept parameters: a line over one, a heat map over two, bars
// otherwise; one cell (an evaluation) with its trials: their distribution
const BASE_VARS = ['controller', 'scenario', 'm', 'n_a', 'n_p'];
export function drawCells(results, container, trials = []) {
  const cells = inOrder(allCells(results));
  if (!cells.length) return noData(container, 'No trial is stored yet: the plot appears as trials finish.');
  container.querySelector('.no-data')?.remove();
  const swept = Object.keys(cells[0].vars).filter((k) => !BASE_VARS.includes(k));
  const setup = (c) => `${c.vars.controller}${c.vars.scenario ? ` · ${c.vars.scenario}` : ''}`;
  if (swept.length === 1) {
    const [p] = swept;
    const traces = [...groupBy(cells, setup)].map(([key, g], i) => ({ x: g.map((c) => c.vars[p]), y: g.map((c) => c.mean_success), name: key,
      mode: 'lines+markers', error_y: wilsonBars(g), line: { color: COLOURS[i % COLOURS.length] },
      marker: { symbol: g.map((c) => (c.partial ? 'circle-open' : 'circle')), size: 7 },
      customdata: g.map(hoverData), hovertemplate: `%{x}: ${HOVER_N} trials<extra>%{fullData.name}</extra>` }));
    react(panel(container, 'cells'), traces, layout(`success against ${paramName(p)} (Wilson 95 %)`, { xaxis: { title: paramName(p) }, yaxis: { range: [0, 1], title: AXIS.success } }));
    return;
  }
  if (swept.length === 2) {
    const [py, px] = swept;
    for (const [key, g] of groupBy(cells, setup))
      successMap(panel(container, key), g, (c) => c.vars[px], (c) => c.vars[py], `success: ${key}`, paramName(px), paramName(py));
    return;
  }
  if (cells.length === 1 && trials.length) return drawDistribution(cells[0], trials, panel(container, 'cells'));
  const label = (c) => Object.entries(c.vars).filter(([k, v]) => v !== null && !['m', 'n_a', 'n_p'].includes(k)).map(([k, v]) => `${k}=${v}`).join(' ');
  react(panel(container, 'cells'), [{ type: 'bar', x: cells.map(label), y: cells.map((c) => c.mean_success), error_y: wilsonBars(cells),
    marker: { color: COLOURS[0], opacity: cells.map((c) => (c.partial ? PARTIAL_OPACITY : 1)) }, text: cells.map(partialText), textposition: 'inside',
    customdata: cells.map(hoverData), hovertemplate: `%{x}: ${HOVER_N} trials<extra>Wilson 95 %</extra>` }],
  layout('success per cell (Wilson 95 %)', { yaxis: { range: [0, 1], title: AXIS.success }, xaxis: { title: 'cell' } }));
}

// One cell's trials: a histogram of their success (tenths) beside one of their completion
// times, the never-completed counted at the right of it, in one figure of two panels
function drawDistribution(cell, trials, div) {
  // side by side where there is room, one above the other on a phone
  div.classList.add('wide');
  const wide = (div.clientWidth || 600) >= 600;
  const done = trials.filter((t) => t.completion_time != null).map((t) => t.completion_time);
  const never = trials.length - done.length;
  const ci = successCi(cell);
  react(div, [
    { type: 'histogram', x: trials.map((t) => t.success), xbins: { start: 0, end: 1.0001, size: 0.1 }, name: 'success', marker: { color: COLOURS[0] },
      hovertemplate: 'success %{x}: %{y} trials<extra></extra>' },
    { type: 'histogram', x: done, xaxis: 'x2', yaxis: 'y2', name: 'completion time', marker: { color: COLOURS[1] }, nbinsx: 20,
      hovertemplate: '%{x} s: %{y} trials<extra></extra>' }],
  layout(`${trials.length} trials: success ${cell.mean_success.toFixed(3)} [${ci[0].toFixed(3)}, ${ci[1].toFixed(3)}]`, {
    grid: { rows: wide ? 1 : 2, columns: wide ? 2 : 1, pattern: 'independent', ygap: 0.45, xgap: 0.15 }, showlegend: false, bargap: 0.05,
    margin: { l: 50, r: 15, t: 62, b: 55 }, ...(wide ? {} : { height: 560 }),
    xaxis: { title: 'success per trial', range: [0, 1] }, yaxis: { title: 'trials', rangemode: 'tozero' },
    xaxis2: { title: `completion time (s); never: ${never}`, rangemode: 'tozero' }, yaxis2: { title: 'trials', rangemode: 'tozero' },
    annotations: done.length ? [] : [{ xref: 'x2 domain', yref: 'y2 domain', x: 0.5, y: 0.5, showarrow: false, text: `no trial completed (never: ${never})` }] }));
}

// The cells (complete, then partial ones of an unfinished experiment), each with a link
// to its trials. `trialsHref(cell)` gives that link.
export function cellTable(results, trialsHref) {
  const cells = allCells(results).sort((a, b) => a.cell - b.cell);
  if (!cells.length) return el('p', {}, 'No trial is stored yet.');
  const keys = Object.keys(cells[0].vars);
  const head = el('tr', {}, el('th', { scope: 'col' }, 'cell'), keys.map((k) => el('th', { scope: 'col' }, k)),
    ['trials', 'success [Wilson 95 %]', 'std', 'completed', 'median completion (s)'].map((h) => el('th', { scope: 'col' }, h)));
  const rows = cells.map((c) => el('tr', { 'data-cell': c.cell }, el('td', {}, el('a', { href: trialsHref(c.cell) }, `cell ${c.cell}`)),
    keys.map((k) => el('td', {}, c.vars[k] ?? '')),
    el('td', {}, c.partial ? `${c.trials} of ${c.of} (partial)` : c.trials), el('td', { class: 'success' }, `${c.mean_success.toFixed(3)} [${successCi(c).map((v) => v.toFixed(3)).join(', ')}]`),
    el('td', {}, c.std_success.toFixed(3)), el('td', {}, c.completed), el('td', {}, c.completion_median == null ? 'never' : fmt(c.completion_median, 1))));
  return el('table', { class: 'cells' }, el('thead', {}, head), el('tbody', {}, rows));
}

// Completion as survival curves: per curve ({name, colour, dash, times, duration}, a
// time null for a trial that never completed) the share of trials not yet complete
// against time, from 1 down in steps, the never-completed censored at the duration (the
// cross at a curve's end). The legend is always shown.
// a curve's trace: the share not yet complete against time (steps), the cross at its end
// at the share that never completed
function survivalTrace(c) {
  const s = survival(c.times, c.duration);
  const last = s.x.length - 1;
  return { x: s.x, y: s.y, name: `${c.name} (n ${s.n})`, mode: 'lines+markers', line: { shape: 'hv', color: c.colour, dash: c.dash || 'solid' },
    marker: { color: c.colour, symbol: 'x-thin-open', size: s.x.map((_, i) => (i === last ? 10 : 0)), line: { width: 2, color: c.colour } },
    text: s.x.map((_, i) => (i === last ? `never: ${s.never} of ${s.n}, censored at ${fmt(s.end, 0)} s` : `${Math.round(s.y[i] * s.n)} of ${s.n} not yet complete`)),
    hovertemplate: '%{x:.1f} s: %{y:.2f}<br>%{text}<extra>%{fullData.name}</extra>' };
}

export function drawSurvival(div, curves, title = 'trials not yet complete (censored at the duration)') {
  const traces = curves.map(survivalTrace);
  // a legend line for each curve at most, below the plot, and the figure as tall as it needs
  // as tall as its legend needs (react makes room below the plot for it)
  const longest = Math.max(...traces.map((t) => t.name.length));
  const height = 330 + 20 * Math.ceil(traces.length / Math.max(1, Math.floor((div.clientWidth || 600) / Math.max(110, 50 + 6 * longest))));
  div.style.height = `${height}px`;
  return react(div, traces, layout(title, { height, showlegend: true, margin: { l: 60, r: 15, t: 62, b: 55 },
    xaxis: { title: 'time (s)', rangemode: 'tozero' }, yaxis: { title: 'share not yet complete', range: [0, 1.02] } }));
}

// More cells than colours: a small panel per cell (its label above it), on one time axis
// and one share axis, as many panels a row as fit (at least 170 px each, at most 4). Each
// panel's curves are an experiment each (a colour and a dash per experiment, in the legend
// once); one experiment's panels need no legend.
export const SURVIVAL_PANEL_WIDTH = 170;
export function drawSurvivalPanels(div, panels, title) {
  div.classList.add('wide');  // the whole row of a figure grid: room for the panels
  const width = div.clientWidth || 600;
  const columns = Math.max(1, Math.min(4, Math.floor(width / SURVIVAL_PANEL_WIDTH)));
  const rows = Math.ceil(panels.length / columns);
  const traces = [], annotations = [], axes = {};
  const inLegend = new Set();
  panels.forEach((panel, i) => {
    const n = i ? String(i + 1) : '';
    for (const c of panel.curves) {
      // a compared experiment's curve is named after it (its legend entry), one alone after its panel
      const key = c.legend ?? null;
      traces.push({ ...survivalTrace(key == null ? c : { ...c, name: key }), legendgroup: key ?? undefined,
        showlegend: key != null && !inLegend.has(key), xaxis: `x${n}`, yaxis: `y${n}` });
      if (key != null) inLegend.add(key);
    }
    const last = Math.floor(i / columns) === rows - 1 || i + columns >= panels.length;
    axes[`xaxis${n}`] = { rangemode: 'tozero', matches: i ? 'x' : undefined, showticklabels: last, title: last ? { text: 'time (s)', font: { size: 11 } } : undefined };
    axes[`yaxis${n}`] = { range: [0, 1.02], matches: i ? 'y' : undefined, showticklabels: i % columns === 0, dtick: 0.5 };
    annotations.push({ text: panel.name, xref: `x${n} domain`, yref: `y${n} domain`, x: 0, y: 1, xanchor: 'left', yanchor: 'bottom', showarrow: false, font: { size: 11 } });
  });
  // the experiments' legend (when there are several) at the figure's foot, below the last time axis
  const legend = inLegend.size > 1 ? 30 : 0;
  const height = 74 + rows * 140 + 45 + legend;
  div.style.height = `${height}px`;
  return react(div, traces, layout(title, { height, showlegend: legend > 0, annotations, ...axes,
    grid: { rows, columns, pattern: 'independent', xgap: 0.12, ygap: 0.32 },
    margin: { l: 45, r: 10, t: 74, b: 45 + legend }, legend: { orientation: 'h', x: 0, xanchor: 'left', yref: 'container', y: 0, yanchor: 'bottom' } }));
}

// The survival curves of an experiment's cells (or an evolution's runs) from its trials;
// `duration` of each cell. Cells of compared experiments (`origin`) share a colour per
// label and get a dash per experiment; with more labels than colours, a panel per label.
// What it drew: 'curves', 'panels', or false (no trials).
export function drawCellSurvival(cells, trials, div, durationOf, title) {
  const byCell = groupBy(trials, (t) => t.cell);
  const shown = cells.filter((c) => byCell.has(c.cell));
  if (!shown.length) return false;
  const labels = shortLabels(shown.map((c) => (c.base ? { ...c, vars: { ...c.vars, controller: c.base } } : c)));
  const keys = [...new Set(labels)];
  const times = (c) => byCell.get(c.cell).map((t) => t.completion_time);
  if (keys.length > COLOURS.length) {
    const one = shown.every((c) => c.origin == null);
    drawSurvivalPanels(div, keys.map((k) => {
      const mine = shown.filter((_, i) => labels[i] === k);
      // the controller's name alone ("A+P n_a=3"): a panel is narrow
      const name = k.replace(/(^| )controller=/, '$1');
      return { name: one ? `${name} (n ${times(mine[0]).length})` : name, curves: mine.map((c) => ({ name: k, legend: one ? null : (c.source ?? `experiment ${c.origin + 1}`),
        colour: COLOURS[(c.origin ?? 0) % COLOURS.length], dash: DASHES[(c.origin ?? 0) % DASHES.length], times: times(c), duration: durationOf(c) })) };
    }), title);
    return 'panels';
  }
  drawSurvival(div, shown.map((c, i) => ({ name: c.origin != null ? `${labels[i]} ${c.source ?? ''}`.trim() : labels[i],
    colour: COLOURS[keys.indexOf(labels[i]) % COLOURS.length], dash: DASHES[(c.origin ?? 0) % DASHES.length],
    times: times(c), duration: durationOf(c) })), title);
  return 'curves';
}

export function draw(kind, results, container, trials) {
  if (kind === 'evolution') return drawEvolution(results, container);
  if (kind === 'generalization') return drawGeneralization(results, container);
  if (kind === 'ratio') return drawCompletion(results, container, 'n_a', trials);
  if (kind === 'speed') return drawCompletion(results, container, 'active_speed', trials);
  if (kind === 'noise') return drawNoise(results, container);
  return drawCells(results, container, trials);
}
