// #/compare?ids=3,5: experiments side by side. One trace per experiment, cell by cell (or
// for evolutions the best F over generations), a table of the parameters in which their
// specs differ, survival curves of completion overlaid, and for two experiments the
// statistics of GET /compare per cell as a table and a forest plot: the difference of
// success (b − a, Newcombe's interval from the two Wilson 95 % intervals) and each side's
// median completion with its bootstrap 95 % interval, with the Mann-Whitney U test and
// its p-value raw and Holm-adjusted over the page's tests. #/compare?controllers=A,P runs
// controllers on the same trials.
import { el, fmt, getJson, getTrials, plotly, postJson, problemText } from './api.js';
import { flatten, TRIALS_DRAWN } from './experiment.js';
import { AXIS, COLOURS, SYMBOLS, differingKeys, draw, drawCellSurvival, figure, inOrder, layout, react, shortLabels } from './plots.js';
import { newcombe } from './stats.js';
import { go, params, viewSetter } from './view.js';

const label = (vars) => Object.entries(vars).filter(([, v]) => v !== null).map(([k, v]) => `${k}=${v}`).join(' ');

function specDiff(all) {
  const flat = all.map(({ e }) => flatten({ seed: e.spec.seed, params: e.spec.params, world: e.spec.world }));
  const keys = [...new Set(flat.flatMap(Object.keys))].filter((k) => new Set(flat.map((f) => JSON.stringify(f[k]))).size > 1);
  if (!keys.length) return el('p', { class: 'help' }, 'Their specs are the same but for the name.');
  const show = (v) => (v === undefined ? '—' : typeof v === 'object' ? JSON.stringify(v) : String(v));
  return el('table', { class: 'spec-diff', 'aria-label': 'parameters that differ' },
    el('thead', {}, el('tr', {}, el('th', { scope: 'col' }, 'parameter'), all.map(({ e }) => el('th', { scope: 'col' }, `#${e.id}`)))),
    el('tbody', {}, keys.map((k) => el('tr', {}, el('th', { scope: 'row' }, k), flat.map((f) => el('td', {}, show(f[k])))))));
}

const pText = (p) => (p == null ? '—' : p.toPrecision(3));
function statsTable(stats, cells) {
  const [a, b] = stats.experiments;
  const ci = (x) => (x ? `[${x.map((v) => (v == null ? 'never' : fmt(v))).join(', ')}]` : '');
  return el('table', { class: 'stats', 'aria-label': 'statistics per cell' },
    el('thead', {}, el('tr', {}, ['cell', `success ${a.label} [95 % CI]`, `success ${b.label} [95 % CI]`, 'difference b − a [95 % CI]', `median completion ${a.label} (s) [95 % CI]`,
      `median completion ${b.label} (s) [95 % CI]`, 'Mann–Whitney U', 'p (two-sided)', 'p (Holm)'].map((h) => el('th', { scope: 'col' }, h)))),
    el('tbody', {}, cells.map((c) => el('tr', {}, el('td', {}, label(c.vars)),
      el('td', {}, `${fmt(c.a.mean_success)} ${ci(c.a.success_ci95)}`), el('td', {}, `${fmt(c.b.mean_success)} ${ci(c.b.success_ci95)}`),
      el('td', { class: 'difference' }, `${fmt(c.difference)} ${ci(c.difference_ci95)}`),
      el('td', {}, `${c.a.completion_median == null ? 'never' : fmt(c.a.completion_median, 1)} ${ci(c.a.completion_median_ci95)}`),
      el('td', {}, `${c.b.completion_median == null ? 'never' : fmt(c.b.completion_median, 1)} ${ci(c.b.completion_median_ci95)}`),
      el('td', { class: 'u' }, fmt(c.mann_whitney_u, 1)), el('td', { class: 'p' }, pText(c.mann_whitney_p)), el('td', { class: 'p-holm' }, pText(c.mann_whitney_p_holm))))));
}

// /compare's cells in the numeric order of their variables, each with the difference of
// success b − a and its Newcombe interval
function withDifferences(stats) {
  return inOrder(stats.cells).map((c) => ({ ...c, difference: c.b.mean_success - c.a.mean_success,
    difference_ci95: newcombe(c.a.mean_success, c.a.success_ci95, c.b.mean_success, c.b.success_ci95) }));
}

// A forest plot: a row per cell (short labels, numeric order), the difference of success
// b − a with its interval against 0, and beside it each side's median completion with its
// interval (a colour per controller, a marker per experiment; "never" at the axis' end)
function drawForest(stats, cells, container) {
  // one variable differs: its values are the rows (in numeric order), its name the axis'
  const keys = differingKeys(cells);
  const y = keys.length === 1 ? cells.map((c) => String(c.vars[keys[0]])) : shortLabels(cells);
  const [a, b] = stats.experiments;
  const controllerOf = (side, c) => stats.experiments[side === 'a' ? 0 : 1].controller?.name ?? stats.experiments[side === 'a' ? 0 : 1].controller ?? c.vars.controller ?? '';
  const controllers = [...new Set(cells.flatMap((c) => [controllerOf('a', c), controllerOf('b', c)]))];
  const colour = (side) => cells.map((c) => COLOURS[controllers.indexOf(controllerOf(side, c)) % COLOURS.length]);
  const height = 150 + 34 * cells.length;
  const rows = { type: 'category', categoryarray: y, autorange: 'reversed', automargin: true, title: keys.length === 1 ? keys[0] : 'cell' };
  const success = el('div', { class: 'plot forest', 'data-plot': 'stats-success', style: `height: ${height}px` });
  const median = el('div', { class: 'plot forest', 'data-plot': 'stats-median', style: `height: ${height}px` });
  container.append(success, median);
  react(success, [{ type: 'scatter', mode: 'markers', orientation: 'h', name: `b − a: ${b.label} − ${a.label}`, y, x: cells.map((c) => c.difference),
    marker: { color: colour('b'), symbol: 'diamond', size: 10 }, error_x: { type: 'data', symmetric: false, visible: true,
      array: cells.map((c) => c.difference_ci95[1] - c.difference), arrayminus: cells.map((c) => c.difference - c.difference_ci95[0]) },
    hovertemplate: '%{y}: %{x:.3f}<extra>b − a, Newcombe 95 %</extra>' }],
  layout('success b − a, 95 % interval (Newcombe)', { height, showlegend: true, yaxis: rows,
    xaxis: { title: 'difference of success (b − a)', range: [-1.05, 1.05], zeroline: true, zerolinewidth: 2, zerolinecolor: '#767676' } }));
  // an end that is "never" is drawn to the axis' end
  const top = Math.max(1, ...cells.flatMap((c) => [c.a, c.b].flatMap((s) => [s.completion_median, ...s.completion_median_ci95]).filter((v) => v != null))) * 1.1;
  const med = (s, i, name) => ({ type: 'scatter', mode: 'markers', orientation: 'h', name, y,
    marker: { color: colour(s), symbol: cells.map((c) => `${SYMBOLS[i]}${c[s].completion_median == null ? '-open' : ''}`), size: 10 },
    x: cells.map((c) => c[s].completion_median ?? top),
    text: cells.map((c) => `${c[s].completion_median == null ? 'never' : `${fmt(c[s].completion_median, 1)} s`} [${c[s].completion_median_ci95.map((v) => (v == null ? 'never' : fmt(v, 1))).join(', ')}], n = ${c[s].trials}`),
    hovertemplate: '%{y}: %{text}<extra>%{fullData.name}</extra>',
    error_x: { type: 'data', symmetric: false, visible: true,
      array: cells.map((c) => (c[s].completion_median_ci95[1] ?? top) - (c[s].completion_median ?? top)),
      arrayminus: cells.map((c) => (c[s].completion_median ?? top) - (c[s].completion_median_ci95[0] ?? top)) } });
  success.before(el('p', { class: 'help forest-note' }, 'Left: the difference of success, b − a, with its 95 % interval; 0 is no difference. Right: each side\'s median completion with its 95 % interval; an open marker at the right end is "never" (fewer than half completed).'));
  react(median, [med('a', 0, a.label), med('b', 1, b.label)], layout('median completion, bootstrap 95 %', {
    height, showlegend: true, scattermode: 'group', yaxis: rows, xaxis: { title: AXIS.completion, range: [0, top * 1.05] } }));
}

// two generalizations: the difference of their success (second minus first) per m × n
function differenceMaps(all, container) {
  const [a, b] = all.map(({ r }) => r.cells || []);
  const key = (c) => `${c.vars.controller} · ${c.vars.scenario}`;
  const plots = el('div', { class: 'plots' });
  for (const group of new Set(a.map(key))) {
    const ga = a.filter((c) => key(c) === group), gb = b.filter((c) => key(c) === group);
    if (!gb.length) continue;
    const ms = [...new Set(ga.map((c) => c.vars.m))].sort((x, y) => x - y), ns = [...new Set(ga.map((c) => c.vars.n_a + c.vars.n_p))].sort((x, y) => x - y);
    const at = (g, m, n) => g.find((c) => c.vars.m === m && c.vars.n_a + c.vars.n_p === n)?.mean_success;
    const z = ms.map((m) => ns.map((n) => (at(ga, m, n) == null || at(gb, m, n) == null ? null : at(gb, m, n) - at(ga, m, n))));
    const div = el('div', { class: 'plot', 'data-plot': `diff ${group}` });
    plots.append(div);
    react(div, [{ type: 'heatmap', x: ns.map(String), y: ms.map(String), z, zmin: -1, zmax: 1, zmid: 0, colorscale: 'RdBu', reversescale: true,
      colorbar: { title: { text: 'Δ success' } }, texttemplate: '%{z:.2f}' }],
    layout(`success #${all[1].e.id} − #${all[0].e.id}: ${group}`, { xaxis: { title: AXIS.n, type: 'category' }, yaxis: { title: AXIS.m, type: 'category' } }));
  }
  if (plots.children.length) container.append(el('h2', {}, 'Difference of success'), plots);
}

// Experiments of one kind on the same figures: their cells (and trials) merged into one
// result, each experiment's controllers named with its id ("A+P #3"), so that the kind's
// own plot overlays them: ratio and speed box plots side by side per n_a or speed, sweep
// curves on one axis. Noise keeps the controller (its panels) and marks each experiment
// as a curve's source, so both experiments' curves share each panel's axes.
function overlay(all, trialsOf) {
  const kind = all[0].e.kind;
  const cells = [], partial = [], trials = [];
  let offset = 0;
  all.forEach(({ e, r }, i) => {
    const tag = `#${e.id}`;
    // origin and base: the figures' marker, fill or dash per experiment and colour per controller
    const move = (c) => ({ ...c, cell: c.cell + offset, source: tag, origin: i, base: c.vars.controller,
      vars: kind === 'noise' ? c.vars : { ...c.vars, controller: `${c.vars.controller} ${tag}` } });
    cells.push(...(r.cells || []).map(move));
    partial.push(...(r.partial_cells || []).map(move));
    trials.push(...(trialsOf[i] || []).map((t) => ({ ...t, cell: t.cell + offset })));
    offset += 1 + Math.max(-1, ...[...(r.cells || []), ...(r.partial_cells || [])].map((c) => c.cell));
  });
  return { kind, results: { cells, partial_cells: partial }, trials };
}

// what two kinds share: the cell variables both have, and those only one has
function sharedVariables(all) {
  const varsOf = ({ r }) => new Set(Object.keys([...(r.cells || []), ...(r.partial_cells || [])][0]?.vars || {}));
  const sets = all.map(varsOf);
  const shared = [...sets[0]].filter((k) => sets.every((s) => s.has(k)));
  const own = all.map(({ e }, i) => [e, [...sets[i]].filter((k) => !shared.includes(k))]).filter(([, ks]) => ks.length);
  return `Different kinds (${[...new Set(all.map(({ e }) => e.kind))].join(', ')}): their cells can be compared on what they share (${shared.join(', ') || 'nothing'}), and success is drawn per cell on those; ${
    own.map(([e, ks]) => `${ks.join(', ')} only in #${e.id} (${e.kind})`).join('; ') || 'no variable is only in one'} cannot be compared, and each kind's own figure is on its run page.`;
}

export async function compareView() {
  const setView = viewSetter('Compare');
  const p = params();
  const ids = (p.ids || '').split(',').filter(Boolean);
  const plot = el('div', { class: 'plot', 'data-plot': 'compare' });
  // controllers: the same trials (seeds) for each, through POST /trials
  const ctlInput = el('input', { id: 'c-controllers', value: p.controllers || 'A, P, A+P', 'aria-label': 'controllers to compare' });
  const ctlForm = el('form', { class: 'toolbar', onsubmit: (e) => { e.preventDefault(); go('compare', { controllers: ctlInput.value }); } },
    el('label', {}, 'Controllers (names, or 8 values separated by ;)', ctlInput), el('button', { type: 'submit', id: 'c-go' }, 'Compare controllers'));
  const problem = el('div', { class: 'problem', role: 'alert' });
  if (!ids.length) {
    if (!setView(el('h1', {}, 'Compare'), el('p', { class: 'help' }, 'Tick experiments in the list to compare them, or compare controllers on 10 trials of 3 shepherds, 5 + 5 elements, 600 s:'),
      ctlForm, problem, plot)) return;
    if (!p.controllers) return;
    const names = p.controllers.split(',').map((c) => c.trim()).filter(Boolean);
    try {
      const [runs] = await Promise.all([Promise.all(names.map((c) => postJson('/trials', { controller: c.includes(';') ? c.split(';').map(Number) : c, trials: 10, duration: 600, seed: 1 }))), plotly()]);
      react(plot, [
        { type: 'bar', name: 'mean success', x: names, y: runs.map((r) => r.mean_success), error_y: { type: 'data', array: runs.map((r) => r.std_success), visible: true }, marker: { color: COLOURS[0] } },
        { type: 'bar', name: 'completed (of 10)', x: names, y: runs.map((r) => r.completed / 10), marker: { color: COLOURS[1] } }],
      layout('controllers on the same 10 trials', { barmode: 'group', yaxis: { range: [0, 1], title: 'fraction' }, xaxis: { title: 'controller' } }));
    } catch (err) {
      problem.textContent = problemText(err);
    }
    return;
  }
  const [all] = await Promise.all([Promise.all(ids.map(async (id) => ({ e: await getJson(`/experiments/${encodeURIComponent(id)}`), r: await getJson(`/experiments/${encodeURIComponent(id)}/results`) }))), plotly()]);
  const kinds = new Set(all.map((x) => x.e.kind));
  const evo = kinds.has('evolution');
  const mixed = evo && kinds.size > 1;
  const note = el('p', { class: 'note', id: 'c-note' }, mixed
    ? `These cannot be drawn on one axis: an evolution's result is F over generations (log scale), the ${[...kinds].filter((k) => k !== 'evolution').join(', ')} experiments' is success per cell. Compare evolutions with evolutions, or the evolved controller in an evaluation.`
    : kinds.size > 1 ? sharedVariables(all) : '');
  // real links, one per line on a phone
  const links = el('ul', { class: 'links', id: 'c-links' }, all.map(({ e }) => el('li', {}, el('a', { href: `#/experiment?id=${e.id}` }, `${e.name} (#${e.id}, ${e.kind})`), ' · ',
    el('a', { href: `/experiments/${e.id}/trials.csv`, download: '' }, 'trials.csv'))));
  const stats = el('section', { id: 'c-stats' });
  const survivalFigure = el('div', { class: 'plots' });
  const survival = el('section', { id: 'c-survival', hidden: true }, el('h2', {}, 'Completion over time, overlaid'),
    el('p', { class: 'help', id: 'c-survival-note' }), survivalFigure);
  if (!setView(el('h1', {}, 'Compare'), links, note, el('h2', {}, 'Parameters that differ'), el('div', { class: 'table-wrap' }, specDiff(all)), mixed ? '' : plot, survival, stats)) return;
  const sameKind = kinds.size === 1 && !evo;
  const overlays = el('div', { class: 'plots', id: 'c-overlay' });
  if (sameKind) {
    // the kind's own figures, every experiment on the same axes, and their survival curves
    const read = await Promise.all(all.map(({ e }) => getTrials(e.id, { max: TRIALS_DRAWN })));
    const o = overlay(all, read.map((d) => d.trials));
    plot.replaceWith(el('h2', {}, `The ${o.kind} figures, overlaid`), overlays);
    draw(o.kind, o.results, overlays, o.trials);
    const durations = all.map(({ e }) => e.spec.params?.duration);
    survival.hidden = false;  // drawn in view: hidden, a figure would take Plotly's default width
    const drawn = drawCellSurvival(inOrder([...o.results.cells, ...o.results.partial_cells]), o.trials, figure(survivalFigure, 'survival'),
      (c) => durations[c.origin], 'trials not yet complete (censored at the duration)');
    survival.hidden = !drawn;
    survival.querySelector('#c-survival-note').textContent = `Per cell of each experiment, the share of its trials not yet complete by each time; ${
      drawn === 'panels' ? `a panel per cell (more than ${COLOURS.length} would share colours), a colour and a dash per experiment: ` : 'one colour per cell, '}${
      all.map(({ e }, i) => `${['solid', 'dashed', 'dotted', 'dash-dotted'][i % 4]} #${e.id}`).join(', ')}; a never-completed trial is censored at its experiment's duration (the cross).${
      read.some((d) => d.more) ? ` From the first ${TRIALS_DRAWN.toLocaleString('en')} trials of each experiment (in cell order).` : ''}`;
  } else if (!mixed) {
    const traces = all.map(({ e, r }, i) => {
      if (e.kind === 'evolution') {
        const best = new Map();
        for (const g of r.generations || []) best.set(g.generation, Math.min(best.get(g.generation) ?? Infinity, g.best));
        return { x: [...best.keys()], y: [...best.values()], name: `${e.name} (#${e.id})`, mode: 'lines', line: { color: COLOURS[i % COLOURS.length] } };
      }
      return { type: 'bar', x: (r.cells || []).map((c) => label(c.vars)), y: (r.cells || []).map((c) => c.mean_success), name: `${e.name} (#${e.id})`, marker: { color: COLOURS[i % COLOURS.length] } };
    });
    react(plot, traces, layout(evo ? 'best F over generations' : 'success per cell', { barmode: 'group', margin: { l: 60, r: 15, t: 62, b: 120 },
      yaxis: evo ? { type: 'log', title: AXIS.F, dtick: 1, exponentformat: 'power' } : { range: [0, 1], title: AXIS.success }, xaxis: { title: evo ? AXIS.generation : 'cell', automargin: true } }));
  }
  if (ids.length === 2 && all.every(({ e }) => e.kind === 'generalization')) differenceMaps(all, stats);
  if (ids.length !== 2) {
    stats.append(el('p', { class: 'help' }, 'Tick exactly two experiments for the statistics of each cell.'));
    return;
  }
  try {
    const s = await getJson(`/compare?ids=${ids.join(',')}`);
    const cells = withDifferences(s);
    const tests = s.tests ?? cells.filter((c) => c.mann_whitney_p != null).length;
    stats.append(el('h2', {}, 'Statistics per cell'),
      ...s.notes.map((n) => el('p', { class: 'note' }, n)),
      ...(cells.length ? [el('p', { id: 'c-tests' }, `${tests} ${tests === 1 ? 'test' : 'tests'} on this page (a Mann–Whitney U test per cell); ` +
        `"p (Holm)" is each p-value ${s.p_adjustment === 'holm' ? 'Holm-adjusted' : 'adjusted'} over these ${tests}, so that reading every cell at 0.05 keeps the chance of any false finding at 0.05; "p (two-sided)" is the raw one.`),
      el('div', { class: 'plots forests' }), el('div', { class: 'table-wrap', tabindex: 0, role: 'region', 'aria-label': 'statistics per cell (scrolls sideways)' }, statsTable(s, cells)),
      el('p', {}, el('a', { id: 'c-stats-csv', href: `/compare?ids=${ids.join(',')}&format=csv`, download: '' }, 'these statistics as CSV'))] : []),
      el('p', { class: 'help' }, 'Success: the mean over trials with a Wilson score interval (n = trials); its difference b − a with Newcombe\'s interval from the two Wilson intervals; median completion: never-completed trials count as infinitely late, percentile bootstrap of 2,000 resamples; Mann–Whitney U of completion times, two-sided (exact without ties up to 25 trials a side, otherwise normal with tie correction), and Holm\'s step-down adjustment over the page\'s tests.'));
    if (cells.length) drawForest(s, cells, stats.querySelector('.forests'));
  } catch (err) {
    stats.append(el('p', { class: 'problem' }, problemText(err)));
  }
}
