// #/experiment?id=N: the one page of an experiment, its results first: a summary line
// (success with its interval, trials completed, median completion with its interval; for
// an evolution the best F so far and the chosen controller), its status with a progress
// bar and ETA that move, timestamps, actions (cancel, resume, delete, clone into the
// form), the plots, the survival curves of completion, the cells (or an evolution's runs,
// the chosen one marked), the trials of a cell, each with a link to its exact replay
// (#/replay?experiment=N&cell=C&trial=I), and the resolved spec, collapsed, with the
// world's overrides as a diff from the defaults.
import { del, el, fmt, fmtCorrection, fmtDuration, fmtEta, fmtPace, fmtWorkers, getJson, getTrials, isFinal, isLive, patchJson, plotly, postJson, problemText } from './api.js';
import { COLOURS, allCells, cellTable, controllerTable, draw, drawCellSurvival, figure, inOrder } from './plots.js';
import { medianInterval, wilson } from './stats.js';
import { go, hashOf, onLeave, params, viewSetter } from './view.js';

// {a: {b: 1}} -> {"a.b": 1}
export function flatten(obj, prefix = '', out = {}) {
  for (const [k, v] of Object.entries(obj || {})) {
    const path = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === 'object' && !Array.isArray(v)) flatten(v, path, out);
    else out[path] = v;
  }
  return out;
}
const show = (v) => (v == null ? '—' : typeof v === 'object' ? JSON.stringify(v) : String(v));

let defaultWorld = null;  // today's defaults, from a dry run
async function worldDefaults() {
  if (!defaultWorld) defaultWorld = postJson('/experiments?dry_run=true', { kind: 'evaluation', params: { trials: 1, duration: 1 } }).then((r) => flatten(r.resolved.world));
  return defaultWorld;
}

async function specSection(e) {
  const spec = e.spec;
  const rows = [['kind', e.kind], ['seed', spec.seed], ...Object.entries(spec.params || {})];
  const params = el('table', { class: 'spec', 'aria-label': 'resolved parameters' },
    el('thead', {}, el('tr', {}, el('th', { scope: 'col' }, 'parameter'), el('th', { scope: 'col' }, 'value'))),
    el('tbody', {}, rows.map(([k, v]) => el('tr', {}, el('th', { scope: 'row' }, k), el('td', { class: 'value' }, show(v))))));
  const defaults = await worldDefaults().catch(() => ({}));
  const mine = flatten(spec.world);
  const changed = Object.keys(mine).filter((k) => JSON.stringify(mine[k]) !== JSON.stringify(defaults[k]));
  const diff = changed.length
    ? el('table', { class: 'world-diff', 'aria-label': 'world parameters that differ from the defaults' },
      el('thead', {}, el('tr', {}, ['world parameter', 'default', 'this experiment'].map((h) => el('th', { scope: 'col' }, h)))),
      el('tbody', {}, changed.map((k) => el('tr', { 'data-path': k }, el('th', { scope: 'row' }, k), el('td', {}, show(defaults[k])), el('td', {}, show(mine[k]))))))
    : el('p', { class: 'help', id: 'world-same' }, 'The world is the default one (every parameter as today\'s defaults).');
  return el('details', { class: 'spec', id: 'x-spec' }, el('summary', {}, 'Resolved spec'), el('div', { class: 'table-wrap' }, params),
    el('h3', {}, 'World: differences from the defaults'), el('div', { class: 'table-wrap' }, diff),
    el('p', {}, el('a', { href: `/experiments/${e.id}`, download: `experiment-${e.id}.json` }, 'the whole spec as JSON')));
}

// The experiment's labels, each saved as it is changed (PATCH /experiments/{id}): its name
// (on Enter or leaving the field), its tags as chips (a tag added with Enter or Add, one
// taken away with its ×; each links to the list of that tag) and its notes (Save notes).
// A refusal is said beside its field; what the server answers is what is shown.
function labelsSection(e, renamed) {
  const problems = {}, saved = el('span', { class: 'help', id: 'x-labels-saved', 'aria-live': 'polite' });
  const problem = (key) => (problems[key] = el('div', { class: 'problem', id: `p-x-${key}`, role: 'alert' }));
  const name = el('input', { id: 'x-name', value: e.name, maxlength: 200, autocomplete: 'off', 'aria-describedby': 'p-x-name',
    onchange: () => save('name', { name: name.value.trim() }) });
  const chips = el('ul', { class: 'tags', id: 'x-tags', 'aria-label': 'tags' });
  const tagInput = el('input', { id: 'x-tag', placeholder: 'a tag', maxlength: 50, autocomplete: 'off', 'aria-describedby': 'p-x-tags',
    onkeydown: (ev) => { if (ev.key === 'Enter') { ev.preventDefault(); addTag(); } } });
  const notes = el('textarea', { id: 'x-notes', rows: 3, maxlength: 10000, 'aria-describedby': 'p-x-notes' }, e.notes || '');
  const inputs = { name, tags: tagInput, notes };
  let tags = e.tags || [];
  function drawTags() {
    chips.replaceChildren(...tags.map((t) => el('li', { class: 'tag', 'data-tag': t }, el('a', { href: hashOf('experiments', { tag: t }) }, t),
      el('button', { type: 'button', class: 'untag', 'aria-label': `remove tag ${t}`, onclick: () => save('tags', { tags: tags.filter((x) => x !== t) }) }, '×'))));
    if (!tags.length) chips.append(el('li', { class: 'help' }, 'no tag'));
  }
  function addTag() {
    const t = tagInput.value.trim();
    if (t) save('tags', { tags: [...tags, t] }).then((ok) => { if (ok) tagInput.value = ''; });
  }
  async function save(key, change) {
    problems[key].textContent = '';
    inputs[key].removeAttribute('aria-invalid');
    saved.textContent = 'saving…';
    try {
      const now = await patchJson(`/experiments/${e.id}`, change);
      tags = now.tags || [];
      drawTags();
      if (key === 'name') renamed(now.name);
      saved.textContent = `${key} saved`;
      return true;
    } catch (err) {
      problems[key].textContent = problemText(err);
      inputs[key].setAttribute('aria-invalid', 'true');
      saved.textContent = '';
      return false;
    }
  }
  drawTags();
  return el('section', { class: 'labels', id: 'x-labels', 'aria-labelledby': 'x-labels-title' },
    el('h2', { id: 'x-labels-title', class: 'sr' }, 'Labels'),
    el('div', { class: 'field' }, el('label', { for: 'x-name' }, 'Name'), name, problem('name')),
    el('div', { class: 'field' }, el('label', { for: 'x-tag' }, 'Tags'), el('div', { class: 'tag-edit' }, chips, tagInput,
      el('button', { type: 'button', id: 'x-tag-add', onclick: addTag }, 'Add')), problem('tags')),
    el('div', { class: 'field notes' }, el('label', { for: 'x-notes' }, 'Notes'), notes,
      el('div', {}, el('button', { type: 'button', id: 'x-notes-save', onclick: () => save('notes', { notes: notes.value }) }, 'Save notes'), ' ', saved), problem('notes')));
}

function trialsTable(id, kind, cell, trials) {
  if (!trials.length) return el('p', {}, `No trial of ${kind === 'evolution' ? 'run' : 'cell'} ${cell} is stored yet.`);
  return el('table', { class: 'trials', 'aria-label': `trials of ${kind === 'evolution' ? 'run' : 'cell'} ${cell}` },
    el('thead', {}, el('tr', {}, ['trial', 'seed', 'success', 'completion (s)', 'F', 'replay'].map((h) => el('th', { scope: 'col' }, h)))),
    el('tbody', {}, trials.map((t) => el('tr', { 'data-trial': t.trial }, el('td', {}, t.trial), el('td', { class: 'seed' }, t.seed), el('td', {}, fmt(t.success)),
      el('td', {}, t.completion_time == null ? 'never' : fmt(t.completion_time, 1)), el('td', {}, t.fitness.toPrecision(4)),
      el('td', {}, el('a', { href: hashOf('replay', { experiment: id, cell: t.cell, trial: t.trial }), class: 'replay' }, `replay trial ${t.trial}`))))));
}

// how a run chose what it post-evaluated (runs from before selection chose their best)
function chosenText(c) {
  if (!c) return 'best-ever';
  if (c.method === 'mean') return 'mean (final distribution)';
  const at = c.candidate ? ` (gen ${c.candidate.generation}, #${c.candidate.candidate})` : '';
  if (c.method === 'reevaluate') return `reevaluate: best of ${c.reevaluated?.length ?? 0}${at}`;
  return `best-ever${at}`;
}

function withInterval(text, ci, f) {
  if (text == null) return '—';
  return Array.isArray(ci) ? `${text} [${f(ci[0])}, ${f(ci[1])}]` : text;
}

function runsTable(id, results) {
  const chosen = results.final_controller?.run;
  const runs = results.runs || [];
  if (!runs.length) return el('p', {}, 'No run has finished yet.');
  return el('table', { class: 'runs', 'aria-label': 'runs and their post-evaluation' },
    el('thead', {}, el('tr', {}, ['run', 'generations', 'stop', 'best F (evolution)', 'chosen', 'post-evaluated F (95 % CI)', 'success (95 % CI)', 'completed', 'median completion (s)', 'trials'].map((h) => el('th', { scope: 'col' }, h)))),
    el('tbody', {}, runs.map((r) => {
      const pe = r.post_evaluation || {};
      return el('tr', { 'data-run': r.run, class: r.run === chosen ? 'chosen' : '' },
        el('td', {}, r.run === chosen ? [`${r.run} `, el('strong', {}, '(chosen)')] : r.run), el('td', {}, r.generations), el('td', {}, r.stop_reason),
        el('td', {}, r.best?.fitness?.toPrecision(4) ?? '—'), el('td', {}, chosenText(r.chosen)),
        el('td', {}, withInterval(pe.mean_fitness?.toPrecision(4), pe.fitness_ci95, (x) => x.toPrecision(3))),
        el('td', {}, withInterval(pe.mean_success?.toFixed(3), pe.success_ci95, (x) => x.toFixed(3))),
        el('td', {}, pe.completed ?? '—'), el('td', {}, pe.median_completion_time == null ? 'never' : fmt(pe.median_completion_time, 1)),
        el('td', {}, el('a', { href: hashOf('experiment', { id, cell: r.run }) }, `trials of run ${r.run}`)));
    })));
}

// The trials the figures are drawn from: every one up to TRIALS_DRAWN, beyond that an
// even share of it from each cell (or run), so that every cell has its curve
export const TRIALS_DRAWN = 20000;
async function readTrials(id, stored, cells) {
  if (stored <= TRIALS_DRAWN) return getTrials(id, { max: TRIALS_DRAWN });
  const each = Math.max(1, Math.floor(TRIALS_DRAWN / Math.max(1, cells.length)));
  const out = { trials: [], more: false };
  for (const c of cells) {
    const got = await getTrials(id, { cell: c.cell, max: each });
    out.trials.push(...got.trials);
    out.more ||= got.more;
  }
  return out;
}

// "412.0 s [380.2, never]": a median completion with its distribution-free 95 % interval
function medianText(m) {
  if (!m) return '—';
  const t = (v) => (v == null ? 'never' : `${fmt(v, 1)} s`);
  return `${t(m.median)} ${m.ci ? `[${t(m.ci[0]).replace(' s', '')}, ${t(m.ci[1])}]` : '(too few trials for a 95 % interval)'}`;
}
const part = (name, label, text) => el('span', { class: 'part', 'data-part': name }, el('span', { class: 'label' }, label), ' ', text);

// The results in one line: success with its Wilson 95 % interval over the trials stored,
// how many completed, the median completion with its interval; an evolution's best F so
// far and the controller it chose, with that controller's post-evaluation.
function summaryParts(e, now, results, trials, more) {
  const sample = more ? ` of the ${trials.length.toLocaleString('en')} trials read` : '';
  const median = (ts) => part('median', 'median completion', `${medianText(medianInterval(ts.map((t) => t.completion_time)))}${sample}`);
  if (e.kind === 'evolution') {
    const runs = results.runs || [];
    const best = Math.min(...runs.map((r) => r.best?.fitness ?? Infinity), ...(results.generations || []).map((g) => g.best_so_far_fitness ?? g.best));
    const parts = [part('best', 'best F so far', Number.isFinite(best) ? best.toPrecision(4) : '— (no generation yet)')];
    const fc = results.final_controller;
    const run = runs.find((r) => r.run === fc?.run);
    if (!fc || !run) return [...parts, part('chosen', 'chosen controller', 'none yet (chosen when the runs end)')];
    const pe = run.post_evaluation || {};
    const ci = pe.success_ci95 || wilson(pe.mean_success, pe.trials);
    return [...parts, part('chosen', 'chosen controller', `${fc.name || '—'}, run ${fc.run} (${chosenText(run.chosen)})`),
      part('success', 'its success', `${fmt(pe.mean_success)} [${fmt(ci[0])}, ${fmt(ci[1])}] (Wilson 95 %, n = ${pe.trials} post-evaluation trials)`),
      part('completed', 'completed', `${pe.completed} of ${pe.trials} trials`), median(trials.filter((t) => t.cell === fc.run))];
  }
  const cells = allCells(results);
  const n = cells.reduce((s, c) => s + c.trials, 0);
  if (!n) return [part('success', 'success', 'no trial is stored yet')];
  const mean = cells.reduce((s, c) => s + c.mean_success * c.trials, 0) / n;
  const ci = wilson(mean, n);
  const over = cells.length > 1 ? `, over all ${cells.length} cells` : '';
  const done = cells.reduce((s, c) => s + c.completed, 0);
  return [part('success', 'success', `${mean.toFixed(3)} [${ci[0].toFixed(3)}, ${ci[1].toFixed(3)}] (Wilson 95 %, n = ${n.toLocaleString('en')} trials${over})`),
    part('completed', 'completed', `${done.toLocaleString('en')} of ${n.toLocaleString('en')} trials${n < now.progress.total ? ` (${now.progress.total.toLocaleString('en')} planned)` : ''}`),
    median(trials)];
}

export async function experimentView(route) {
  const p = params();
  const id = p.id;
  const setView = viewSetter(`Experiment ${id}`);
  const e = await getJson(`/experiments/${encodeURIComponent(id)}`);
  const head = el('p', { class: 'status', id: 'x-status' });
  const bar = el('progress', { id: 'x-progress', max: e.progress.total, value: e.progress.done, 'aria-label': 'progress' });
  const times = el('p', { class: 'help', id: 'x-times' });
  const cost = el('p', { class: 'help', id: 'x-cost' });
  const pace = el('p', { class: 'note', id: 'x-pace' });
  // provenance: what produced it (null for experiments stored before herdlab recorded it)
  const pv = e.provenance;
  const made = el('p', { class: 'help provenance', id: 'x-provenance' }, pv
    ? `Made by herdlab ${pv.herdlab_version} (commit ${pv.git_commit}), Box2D ${pv.box2d_version}, ${pv.compiler}`
    : 'Made by an unknown herdlab version (stored before herdlab recorded it)');
  const actions = el('div', { class: 'toolbar actions', id: 'x-actions' });
  const problem = el('div', { class: 'problem', role: 'alert' });
  const plots = el('div', { class: 'plots' });
  const boxNote = el('p', { class: 'help', id: 'x-box-note' });
  const extra = el('div', { id: 'x-extra' });
  const trialsBox = el('section', { id: 'x-trials' });
  const summary = el('p', { class: 'summary', id: 'x-summary', 'aria-live': 'polite' });
  const summaryNote = el('p', { class: 'help', id: 'x-summary-note' }, 'Success: the mean over trials with its Wilson score 95 % interval (n = trials). ' +
    'Median completion: a never-completed trial counts as later than any time; its 95 % interval is distribution-free, from the order statistics (binomial ranks).');
  const survivalFigure = el('div', { class: 'plots' });
  const survivalNote = el('p', { class: 'help', id: 'x-survival-note' });
  const survivalBox = el('section', { id: 'x-survival', hidden: true }, el('h2', {}, 'Completion over time'), survivalNote, survivalFigure);
  const csv = ['trials', e.kind === 'evolution' ? 'generations' : 'cells'];
  const links = el('ul', { class: 'links' }, csv.map((w) => el('li', {}, el('a', { href: `/experiments/${id}/${w}.csv`, download: '' }, `${w}.csv`))),
    el('li', {}, el('a', { href: `/experiments/${id}/results` }, 'results.json')));
  const titleName = el('span', { id: 'x-title-name' }, e.name);
  const title = el('h1', {}, titleName, ' ', el('small', {}, `(${e.kind}, #${id})`));
  const renamed = (name) => { titleName.textContent = name; document.title = `${name} · experiment ${id} · herdlab`; };
  const labels = labelsSection(e, renamed);
  if (!setView(title, summary, summaryNote, labels, head, pace, bar, times, cost, actions, problem, boxNote, plots, survivalBox, extra, trialsBox, links, await specSection(e), made)) return;
  renamed(e.name);

  const act = (label, fn, attrs = {}) => el('button', { type: 'button', ...attrs, onclick: async () => {
    try { await fn(); } catch (err) { problem.textContent = problemText(err); }
  } }, label);
  function drawActions(now) {
    actions.replaceChildren();
    if (isLive(now.status)) actions.append(act('Cancel', async () => { await postJson(`/experiments/${id}/cancel`, {}); }, { id: 'x-cancel' }));
    if (now.status === 'failed' || now.status === 'cancelled') actions.append(act('Resume', async () => { await postJson(`/experiments/${id}/resume`, {}); route(); }, { id: 'x-resume' }));
    if (isFinal(now.status))
      actions.append(act('Delete', async () => { if (confirm(`Delete experiment ${id}?`)) { await del(`/experiments/${id}`); go('experiments'); } }, { id: 'x-delete' }));
    actions.append(el('a', { href: hashOf('new', { clone: id }), id: 'x-clone', class: 'button' }, 'Clone into the form'));
  }
  // the status, times, estimate and actions: from the experiment's own answer alone, so they
  // are there at once (before Plotly, the results and the trials are read)
  function drawStatus(now) {
    // a queued one's ETA counts the work ahead of it on the pool
    const eta = isFinal(now.status) ? '' : fmtEta(now.progress);
    head.textContent = `${now.status}: ${now.progress.done} of ${now.progress.total} trials` +
      (eta ? `, ${eta.endsWith(' left') ? `about ${eta}` : eta}` : '') + (now.error ? ` (${now.error})` : '');
    pace.textContent = isFinal(now.status) ? '' : fmtPace(now.pool);
    head.className = `status status-${now.status}`;
    bar.max = now.progress.total; bar.value = now.progress.done;
    const t = (label, at) => (at ? `${label} ${new Date(at).toLocaleString()}` : null);
    times.textContent = [t('created', now.created_at), t('started', now.started_at), t('finished', now.finished_at)].filter(Boolean).join(' · ');
    // the estimate beside what it took (wall_seconds: the time it ran, over every process)
    const est = now.estimate && now.estimate.wall_seconds;
    cost.textContent = [est != null ? `estimated ${fmtDuration(est)} on ${fmtWorkers(now.estimate.workers)}${fmtCorrection(now.estimate)}` : null,
      now.wall_seconds != null ? `${now.status === 'done' ? 'took' : 'ran so far'} ${fmtDuration(now.wall_seconds)}` : null,
      // under a second the start-up dominates: no error then (as in /metrics)
      now.estimate_error != null && now.wall_seconds >= 1 ? `(estimate ${now.estimate_error >= 0 ? '+' : '−'}${Math.abs(Math.round(100 * now.estimate_error))} %)` : null]
      .filter(Boolean).join(' · ');
    drawActions(now);
  }
  drawStatus(e);
  await plotly();
  // an evolution's cells, for its trials: its runs' post-evaluations
  const cellsOf = (results) => (e.kind === 'evolution' ? (results.runs || []).map((r) => ({ cell: r.run, vars: { run: r.run } })) : inOrder(allCells(results)));
  let scrolled = false;
  const refresh = async () => {
    // the status first: the results read after it are at least as new (a "done" page has its final controller)
    const now = await getJson(`/experiments/${id}`);
    if (!setView.current()) return now;  // (the user moved on: nothing more is read)
    drawStatus(now);
    const results = await getJson(`/experiments/${id}/results`);
    const { trials, more } = await readTrials(id, now.progress.done, cellsOf(results));
    boxNote.textContent = more ? `The figures are drawn from ${trials.length.toLocaleString('en')} of the trials (up to ${Math.floor(TRIALS_DRAWN / Math.max(1, cellsOf(results).length)).toLocaleString('en')} of each cell, in trial order); the tables and the success count every trial.` : '';
    summary.replaceChildren(...summaryParts(e, now, results, trials, more).flatMap((x, i) => (i ? [' · ', x] : [x])));
    draw(e.kind, results, plots, trials);
    const duration = e.spec.params?.duration;
    const chosen = results.final_controller?.run;
    const curveCells = cellsOf(results).map((c) => (e.kind === 'evolution' && c.cell === chosen ? { ...c, vars: { run: `${c.cell} (chosen)` } } : c));
    survivalBox.hidden = false;  // drawn in view: hidden, a figure would take Plotly's default width
    const drawn = drawCellSurvival(curveCells, trials, figure(survivalFigure, 'survival'), () => duration,
      `${e.kind === 'evolution' ? 'post-evaluations' : 'trials'} not yet complete (censored at ${fmt(duration, 0)} s)`);
    survivalBox.hidden = !drawn;
    survivalNote.textContent = `Per ${e.kind === 'evolution' ? 'run' : 'cell'}, the share of its trials that have not completed by each time: a step down at each completion; a trial that never completed is censored at the duration (the cross at each curve's end, at the share that never completed).${drawn === 'panels' ? ` A panel per ${e.kind === 'evolution' ? 'run' : 'cell'}: more than ${COLOURS.length} curves would share colours.` : ''}${more ? ' From the trials read (see above).' : ''}`;
    extra.replaceChildren();
    const cellHref = (c) => hashOf('experiment', { id, cell: c });
    if (e.kind === 'evolution') {
      const fc = results.final_controller;
      if (fc) {
        const v = fc.values, cfg = e.spec.params;
        // the evolution's own setup: its scenario (10 elements) or its counts
        const n = { active: [10, 0], passive: [0, 10], combined: [5, 5] }[cfg.scenario] || [cfg.active, cfg.passive];
        const counts = { shepherds: cfg.shepherds, active: n[0], passive: n[1], duration: cfg.duration };
        extra.append(el('h2', {}, `Final controller ${fc.name || ''}`), el('div', { class: 'table-wrap' }, controllerTable(v, fc.name)),
          el('ul', { class: 'links' },
            el('li', {}, el('a', { id: 'x-replay-post', href: hashOf('replay', { experiment: id, cell: fc.run, trial: 0 }) }, `Replay it: post-evaluation trial 0 of run ${fc.run}`)),
            el('li', {}, el('a', { id: 'x-replay-fresh', href: hashOf('replay', { controller: v.join(','), ...counts, seed: 1 }) }, `Replay it in a fresh trial (${n[0]} + ${n[1]})`))));
      }
      extra.append(el('h2', {}, 'Runs'), el('div', { class: 'table-wrap' }, runsTable(id, results)));
    } else {
      extra.append(el('h2', {}, 'Cells'), el('div', { class: 'table-wrap' }, cellTable(results, cellHref)));
    }
    if (p.cell != null) {
      const shown = 1000;
      const { trials: list, more } = await getTrials(id, { cell: p.cell, max: shown });
      trialsBox.replaceChildren(el('h2', { id: 'x-trials-title' }, `Trials of ${e.kind === 'evolution' ? 'run' : 'cell'} ${p.cell}`),
        ...(more ? [el('p', { class: 'help', id: 'x-trials-more' }, `The first ${shown.toLocaleString('en')} trials; all of them are in `,
          el('a', { href: `/experiments/${id}/trials.csv` }, 'trials.csv'), '.')] : []),
        el('div', { class: 'table-wrap' }, trialsTable(id, e.kind, Number(p.cell), list)));
      // the cell's trials are what was asked for: in view (not below the whole page), once
      if (!scrolled) { scrolled = true; trialsBox.scrollIntoView({ block: 'start' }); }
    }
    return now;
  };
  const first = await refresh();
  // (the user may have moved on while it was read: then no stream is opened)
  if (isLive(first.status) && setView.current()) {
    // redraw at most once a second while it runs
    let pending = null;
    const source = new EventSource(`/experiments/${id}/events`);
    const soon = () => { if (!pending) pending = setTimeout(() => { pending = null; refresh(); }, 1000); };
    for (const ev of ['progress', 'generation', 'status']) source.addEventListener(ev, soon);
    source.addEventListener('end', () => { source.close(); refresh(); });
    onLeave(() => { source.close(); clearTimeout(pending); });
  }
}
