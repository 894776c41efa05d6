// The herdlab dashboard: a hash router over four views. The URL holds each view's state
// (#/experiments?kind=ratio&offset=50, #/experiment?id=3, #/new?kind=noise&quick=1,
// #/replay?controller=P&seed=2), so every view has a permalink.
import { del, el, fmtDuration, getJson, postJson } from './api.js';
import { KINDS, fieldValue } from './forms.js';
import { cellTable, controllerTable, draw } from './plots.js';
import { Replay } from './replay.js';

const view = document.getElementById('view');
let cleanup = [];  // event sources and timers of the current view

function params() {
  const q = location.hash.split('?')[1] || '';
  return Object.fromEntries(new URLSearchParams(q));
}
function go(route, p = {}) {
  const q = new URLSearchParams(Object.entries(p).filter(([, v]) => v !== '' && v != null)).toString();
  location.hash = `#/${route}${q ? `?${q}` : ''}`;
}
// Each navigation has a token; a view that finishes loading after the user moved on
// (its token is no longer current) must not replace the newer view.
let currentToken = {};
function viewSetter() {
  const token = currentToken;
  return (...children) => {
    if (token !== currentToken) return false;
    cleanup.forEach((f) => f());
    cleanup = [];
    view.replaceChildren(...children);
    return true;
  };
}

// ---- experiments -------------------------------------------------------------------
const PAGE = 20;

async function experimentsView() {
  const setView = viewSetter();
  const p = params();
  const offset = Number(p.offset || 0);
  const q = new URLSearchParams({ limit: PAGE, offset });
  if (p.kind) q.set('kind', p.kind);
  if (p.status) q.set('status', p.status);
  if (p.name) q.set('name', p.name);
  const data = await getJson(`/experiments?${q}`);
  const select = (name, options) => el('label', {}, name,
    el('select', { name, onchange: (e) => go('experiments', { ...p, [name]: e.target.value, offset: 0 }) },
      el('option', { value: '' }, 'all'), options.map((o) => el('option', { value: o, selected: p[name] === o }, o))));
  const toolbar = el('div', { class: 'toolbar' },
    select('kind', Object.keys(KINDS)), select('status', ['queued', 'running', 'done', 'failed', 'cancelled']),
    el('label', {}, 'name', el('input', { name: 'name', value: p.name || '', onchange: (e) => go('experiments', { ...p, name: e.target.value, offset: 0 }) })));

  const sortKey = p.sort || 'id';
  const rows = [...data.experiments].sort((a, b) => {
    const va = sortKey === 'progress' ? a.progress.done / Math.max(1, a.progress.total) : a[sortKey];
    const vb = sortKey === 'progress' ? b.progress.done / Math.max(1, b.progress.total) : b[sortKey];
    return (va > vb ? -1 : va < vb ? 1 : 0) * (p.order === 'asc' ? -1 : 1);
  });
  const th = (key, label) => el('th', { scope: 'col' }, el('button', { onclick: () => go('experiments', { ...p, sort: key, order: sortKey === key && p.order !== 'asc' ? 'asc' : '' }) }, label));
  const body = el('tbody');
  const live = [];  // event sources to open once the view is in place
  for (const e of rows) {
    const bar = el('progress', { max: e.progress.total, value: e.progress.done, 'aria-label': `progress of ${e.name}` });
    const count = el('span', {}, ` ${e.progress.done}/${e.progress.total}`);
    const status = el('td', { class: `status-${e.status}` }, e.status);
    const actions = el('td', {});
    if (e.status === 'queued' || e.status === 'running') {
      actions.append(el('button', { onclick: async () => { await postJson(`/experiments/${e.id}/cancel`, {}); route(); } }, 'Cancel'));
      // live progress
      live.push(() => {
        const source = new EventSource(`/experiments/${e.id}/events`);
        source.addEventListener('progress', (m) => {
          const d = JSON.parse(m.data);
          bar.max = d.total; bar.value = d.done; count.textContent = ` ${d.done}/${d.total}`;
        });
        source.addEventListener('status', (m) => {
          const d = JSON.parse(m.data);
          status.textContent = d.status;
          status.className = `status-${d.status}`;
        });
        source.addEventListener('end', () => source.close());
        cleanup.push(() => source.close());
      });
    } else {
      actions.append(el('button', { onclick: async () => { if (confirm(`Delete experiment ${e.id}?`)) { await del(`/experiments/${e.id}`); route(); } } }, 'Delete'));
    }
    const duration = e.started_at ? ((e.finished_at ? Date.parse(e.finished_at) : Date.now()) - Date.parse(e.started_at)) / 1000 : null;
    body.append(el('tr', { 'data-id': e.id },
      el('td', {}, el('input', { type: 'checkbox', class: 'pick', value: e.id, 'data-kind': e.kind, 'aria-label': `select ${e.name}` }), ' ',
        el('a', { href: `#/experiment?id=${e.id}` }, e.name)), el('td', {}, e.kind), status,
      el('td', {}, bar, count), el('td', {}, new Date(e.created_at).toLocaleString()), el('td', {}, fmtDuration(duration)),
      el('td', {}, fmtDuration(e.estimate?.wall_seconds)), actions));
    actions.prepend(el('a', { href: `/experiments/${e.id}/trials.csv`, download: '', class: 'csv' }, 'trials.csv'), ' ');
  }
  const table = el('table', { class: 'experiments' },
    el('thead', {}, el('tr', {}, th('name', 'Name'), th('kind', 'Kind'), th('status', 'Status'), th('progress', 'Progress'),
      th('created_at', 'Created'), el('th', {}, 'Duration'), el('th', {}, 'Estimate'), el('th', {}, ''))), body);
  const compare = el('button', { id: 'compare', onclick: () => {
    const ids = [...document.querySelectorAll('input.pick:checked')].map((c) => c.value);
    if (ids.length) go('compare', { ids: ids.join(',') });
  } }, 'Compare selected');
  const pager = el('div', { class: 'toolbar' }, compare,
    el('button', { disabled: offset === 0, onclick: () => go('experiments', { ...p, offset: Math.max(0, offset - PAGE) }) }, '← newer'),
    el('span', {}, `${data.total ? offset + 1 : 0}–${Math.min(offset + PAGE, data.total)} of ${data.total}`),
    el('button', { disabled: offset + PAGE >= data.total, onclick: () => go('experiments', { ...p, offset: offset + PAGE }) }, 'older →'));
  if (setView(el('h1', {}, 'Experiments'), toolbar, el('div', { class: 'table-wrap' }, table), pager)) live.forEach((start) => start());
}

// ---- one experiment -------------------------------------------------------------------
async function experimentView() {
  const setView = viewSetter();
  const { id } = params();
  const e = await getJson(`/experiments/${id}`);
  const head = el('p', { class: 'status' });
  const plots = el('div', { class: 'plots' });
  const extra = el('div');
  const csv = ['trials', e.kind === 'evolution' ? 'generations' : 'cells'];
  const links = el('p', { class: 'links' }, csv.map((w) => el('a', { href: `/experiments/${id}/${w}.csv`, download: '' }, `${w}.csv`)),
    el('a', { href: `/experiments/${id}/results` }, 'results.json'));
  // provenance: what produced it (null for experiments stored before herdlab recorded it)
  const pv = e.provenance;
  const made = el('p', { class: 'provenance' }, pv
    ? `Made by herdlab ${pv.herdlab_version} (commit ${pv.git_commit}), Box2D ${pv.box2d_version}, ${pv.compiler}`
    : 'Made by an unknown herdlab version (stored before herdlab recorded it)');
  if (!setView(el('h1', {}, `${e.name} `, el('small', {}, `(${e.kind}, #${id})`)), head, made, links, plots, extra)) return;

  const refresh = async () => {
    const [now, results] = await Promise.all([getJson(`/experiments/${id}`), getJson(`/experiments/${id}/results`)]);
    head.textContent = `${now.status}: ${now.progress.done} of ${now.progress.total} trials` +
      (now.progress.eta_seconds ? `, about ${fmtDuration(now.progress.eta_seconds)} left` : '') + (now.error ? ` (${now.error})` : '');
    head.className = `status status-${now.status}`;
    draw(e.kind, results, plots);
    extra.replaceChildren();
    if (e.kind === 'evolution' && results.final_controller) {
      const v = results.final_controller.values;
      extra.append(el('h2', {}, `Final controller ${results.final_controller.name || ''}`), el('div', { class: 'table-wrap' }, controllerTable(v, results.final_controller.name)),
        el('p', {}, el('a', { href: `#/replay?controller=${v.map((x) => x.toFixed(4)).join(',')}` }, 'Replay it')));
    } else if (e.kind !== 'evolution') {
      extra.append(el('h2', {}, 'Cells'), el('div', { class: 'table-wrap' }, cellTable(results)));
    }
  };
  await refresh();
  if (e.status === 'queued' || e.status === 'running') {
    // redraw at most once a second while it runs
    let pending = null;
    const source = new EventSource(`/experiments/${id}/events`);
    const soon = () => { if (!pending) pending = setTimeout(() => { pending = null; refresh(); }, 1000); };
    for (const t of ['progress', 'generation', 'status']) source.addEventListener(t, soon);
    source.addEventListener('end', () => { source.close(); refresh(); });
    cleanup.push(() => { source.close(); clearTimeout(pending); });
  }
}

// ---- new experiment -------------------------------------------------------------------
async function newView() {
  const setView = viewSetter();
  const p = params();
  const kind = KINDS[p.kind] ? p.kind : 'evaluation';
  const quick = p.quick === '1';
  const fields = KINDS[kind];
  const inputs = {}, problems = {};
  const general = el('div', { class: 'problem', role: 'alert' });
  const estimate = el('div', { class: 'estimate', 'aria-live': 'polite' }, '…');
  const name = el('input', { id: 'f-name', name: 'name', value: `${kind}${quick ? ' (quick)' : ''}` });
  const seed = el('input', { id: 'f-seed', name: 'seed', type: 'number', value: 1, min: 0 });

  const kindSelect = el('select', { id: 'f-kind', onchange: (ev) => go('new', { kind: ev.target.value, quick: quick ? 1 : '' }) },
    Object.keys(KINDS).map((k) => el('option', { value: k, selected: k === kind }, k)));
  const quickBox = el('input', { type: 'checkbox', id: 'f-quick', checked: quick, onchange: (ev) => go('new', { kind, quick: ev.target.checked ? 1 : '' }) });
  const presetSelect = el('select', { id: 'f-preset', onchange: (ev) => { if (ev.target.value) applyPreset(JSON.parse(ev.target.value)); } }, el('option', { value: '' }, '—'));
  getJson('/presets').then((d) => {
    for (const pr of d.presets)
      presetSelect.append(el('option', { value: JSON.stringify(pr.spec) }, `${pr.title}${pr.quick ? ' (quick)' : ''}`));
  }).catch(() => {});

  const form = el('form', { novalidate: true, onsubmit: submit },
    el('div', { class: 'toolbar' }, el('label', {}, 'Kind', kindSelect), el('label', {}, 'Quick first look', quickBox), el('label', {}, 'Published analysis', presetSelect)),
    el('div', { class: 'field' }, el('label', { for: 'f-name' }, 'Name', name)),
    el('div', { class: 'field' }, el('label', { for: 'f-seed' }, 'Seed', seed)));
  for (const f of fields) {
    const input = el('input', { id: `f-${f.key}`, name: f.key, value: quick ? f.quick : f.value, 'aria-describedby': `h-${f.key}` });
    inputs[f.key] = input;
    problems[f.key] = el('div', { class: 'problem', id: `p-${f.key}`, 'data-problem': f.key });
    form.append(el('div', { class: 'field' }, el('label', { for: `f-${f.key}` }, f.label, input), el('div', { class: 'help', id: `h-${f.key}` }, f.help), problems[f.key]));
  }
  form.append(general, estimate, el('button', { type: 'submit' }, 'Submit'));
  if (!setView(el('h1', {}, 'New experiment'), form)) return;

  function applyPreset(spec) {
    go('new', { kind: spec.kind, quick: quick ? 1 : '' });
    setTimeout(() => {
      for (const [k, v] of Object.entries(spec.params || {})) {
        const input = document.getElementById(`f-${k}`);
        if (input) input.value = Array.isArray(v) ? v.join(', ') : typeof v === 'object' ? JSON.stringify(v) : v;
      }
      document.getElementById('f-name').value = spec.name;
      check();
    }, 50);
  }
  function spec() {
    const params_ = {};
    for (const f of fields) {
      const v = fieldValue(f, inputs[f.key].value);
      if (v !== undefined) params_[f.key] = v;
    }
    return { kind, name: name.value, seed: Number(seed.value), params: params_ };
  }
  function showProblems(err) {
    Object.values(problems).forEach((d) => { d.textContent = ''; });
    general.textContent = '';
    const details = err?.body?.error?.details || [];
    for (const d of details) {
      const key = d.pointer.split('/')[2];
      if (d.pointer.startsWith('/params/') && problems[key]) problems[key].textContent += `${d.problem} `;
      else general.textContent += `${d.pointer || '/'}: ${d.problem} `;
    }
    if (err && !details.length) general.textContent = err.message;
  }
  let timer = null;
  async function check() {
    try {
      const r = await postJson('/experiments?dry_run=true', spec());
      showProblems(null);
      const e = r.estimate;
      estimate.textContent = `${e.trials.toLocaleString()} trials, ${fmtDuration(e.simulated_seconds)} simulated, about ${fmtDuration(e.wall_seconds)} on ${e.workers} workers`;
    } catch (err) {
      estimate.textContent = 'invalid: see the messages';
      showProblems(err);
    }
  }
  form.addEventListener('input', () => { clearTimeout(timer); timer = setTimeout(check, 300); });
  cleanup.push(() => clearTimeout(timer));
  async function submit(ev) {
    ev.preventDefault();
    try {
      const r = await postJson('/experiments', spec());
      go('experiment', { id: r.id });
    } catch (err) {
      showProblems(err);
    }
  }
  check();
}

// ---- replay ---------------------------------------------------------------------------
async function replayView() {
  const setView = viewSetter();
  const p = params();
  const ctl = await getJson('/controllers').catch(() => ({ controllers: [] }));
  const val = (k, d) => (p[k] !== undefined ? p[k] : d);
  const field = (k, label, d, attrs = {}) => el('label', {}, label, el('input', { id: `r-${k}`, name: k, value: val(k, d), ...attrs }));
  const controller = el('input', { id: 'r-controller', name: 'controller', list: 'r-controllers', value: val('controller', 'A+P') });
  const list = el('datalist', { id: 'r-controllers' }, ctl.controllers.map((c) => el('option', { value: c.name })));
  const form = el('form', { class: 'toolbar', onsubmit: (e) => { e.preventDefault(); run(); } },
    el('label', {}, 'Controller', controller, list), field('shepherds', 'Shepherds', 3, { type: 'number', min: 1 }),
    field('active', 'Active', 5, { type: 'number', min: 0 }), field('passive', 'Passive', 5, { type: 'number', min: 0 }),
    field('seed', 'Seed', 1, { type: 'number', min: 0 }), field('duration', 'Duration (s)', 300, { type: 'number', min: 1 }),
    el('button', { type: 'submit' }, 'Run'));
  const problem = el('div', { class: 'problem', role: 'alert' });
  const canvas = el('canvas', { width: 640, height: 640, 'aria-label': 'replay' });
  const playBtn = el('button', { id: 'r-play', disabled: true }, 'Play');
  const speed = el('select', { id: 'r-speed', 'aria-label': 'speed' }, [1, 5, 10, 30, 100].map((s) => el('option', { value: s, selected: s === 10 }, `${s}×`)));
  const scrub = el('input', { id: 'r-scrub', type: 'range', min: 0, max: 0, value: 0, 'aria-label': 'time' });
  const info = el('span', { id: 'r-info' }, '');
  const download = el('a', { id: 'r-csv', download: 'trajectory.csv', hidden: true }, 'trajectory.csv');
  const shown = setView(el('h1', {}, 'Replay a trial'), form, problem, el('div', { class: 'replay-controls' }, playBtn, speed, scrub, info, download), canvas,
    el('p', { class: 'help' }, 'shepherds blue, active elements vermillion, passive green; a sensor ray is grey (nothing), orange (element), sky blue (goal) or purple (both)'));
  if (!shown) return;
  let replay = null;
  cleanup.push(() => replay?.pause());
  playBtn.addEventListener('click', () => {
    if (!replay) return;
    if (replay.playing) { replay.pause(); playBtn.textContent = 'Play'; } else { replay.play(); playBtn.textContent = 'Pause'; }
  });
  speed.addEventListener('change', () => { if (replay) replay.speed = Number(speed.value); });
  scrub.addEventListener('input', () => replay?.seek(Number(scrub.value)));
  async function run() {
    const ctext = controller.value.trim();
    const body = {
      controller: ctext.includes(',') ? ctext.split(',').map(Number) : ctext,
      shepherds: Number(document.getElementById('r-shepherds').value), active: Number(document.getElementById('r-active').value),
      passive: Number(document.getElementById('r-passive').value), seed: Number(document.getElementById('r-seed').value),
      duration: Number(document.getElementById('r-duration').value), trajectory: { every: 1 },
    };
    history.replaceState(null, '', `#/replay?${new URLSearchParams({ controller: ctext, shepherds: body.shepherds, active: body.active, passive: body.passive, seed: body.seed, duration: body.duration })}`);
    problem.textContent = '';
    try {
      const r = await postJson('/trials', body);
      replay?.pause();
      replay = new Replay(canvas, r.trajectory, (frame, t, inside) => {
        scrub.value = frame;
        info.textContent = `t = ${t.toFixed(1)} s, inside ${(inside * 100).toFixed(0)} %`;
        info.dataset.frame = frame;
      });
      replay.speed = Number(speed.value);
      scrub.max = r.trajectory.frames.length - 1;
      // the frames as tidy CSV: one row per body and frame
      const rows = ['t,body,kind,x,y,heading,reading'];
      r.trajectory.frames.forEach((f) => {
        let sh = 0;
        f.poses.forEach(([x, y, h], i) => {
          const kind = r.trajectory.kinds[i];
          rows.push(`${f.t},${i},${kind},${x},${y},${h},${kind === 'shepherd' ? f.readings[sh++] : ''}`);
        });
      });
      download.href = URL.createObjectURL(new Blob([rows.join('\n') + '\n'], { type: 'text/csv' }));
      download.hidden = false;
      playBtn.disabled = false;
      playBtn.textContent = 'Play';
    } catch (err) {
      problem.textContent = (err.body?.error?.details || []).map((d) => `${d.pointer}: ${d.problem}`).join('; ') || err.message;
    }
  }
  if (p.controller) run();
}

// ---- compare ---------------------------------------------------------------------------
// Several experiments side by side: one trace per experiment, cell by cell (or, for
// evolutions, the best F over generations of each).
async function compareView() {
  const setView = viewSetter();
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
      const runs = await Promise.all(names.map((c) => postJson('/trials', { controller: c.includes(';') ? c.split(';').map(Number) : c, trials: 10, duration: 600, seed: 1 })));
      Plotly.react(plot, [
        { type: 'bar', name: 'mean success', x: names, y: runs.map((r) => r.mean_success), error_y: { type: 'data', array: runs.map((r) => r.std_success), visible: true }, marker: { color: '#0072B2' } },
        { type: 'bar', name: 'completed (of 10)', x: names, y: runs.map((r) => r.completed / 10), marker: { color: '#E69F00' } }],
      { barmode: 'group', title: { text: 'controllers on the same 10 trials', font: { size: 14 } }, yaxis: { range: [0, 1] }, margin: { l: 55, r: 15, t: 35, b: 45 } }, { responsive: true, displaylogo: false });
    } catch (err) {
      problem.textContent = (err.body?.error?.details || []).map((d) => `${d.pointer}: ${d.problem}`).join('; ') || err.message;
    }
    return;
  }
  const all = await Promise.all(ids.map(async (id) => ({ e: await getJson(`/experiments/${id}`), r: await getJson(`/experiments/${id}/results`) })));
  const kinds = new Set(all.map((x) => x.e.kind));
  const note = el('p', { class: 'help' }, kinds.size > 1 ? `different kinds (${[...kinds].join(', ')}): cells are matched by their variables` : '');
  const links = el('p', { class: 'links' }, all.map(({ e }) => [el('a', { href: `#/experiment?id=${e.id}` }, `${e.name} (#${e.id})`),
    el('a', { href: `/experiments/${e.id}/trials.csv`, download: '' }, 'trials.csv')]));
  if (!setView(el('h1', {}, 'Compare'), links, note, plot)) return;
  const label = (c) => Object.entries(c.vars).filter(([, v]) => v !== null).map(([k, v]) => `${k}=${v}`).join(' ');
  const traces = all.map(({ e, r }) => {
    if (e.kind === 'evolution') {
      const best = new Map();
      for (const g of r.generations || []) best.set(g.generation, Math.min(best.get(g.generation) ?? Infinity, g.best));
      return { x: [...best.keys()], y: [...best.values()], name: `${e.name} (#${e.id})`, mode: 'lines' };
    }
    return { type: 'bar', x: (r.cells || []).map(label), y: (r.cells || []).map((c) => c.mean_success), name: `${e.name} (#${e.id})` };
  });
  const evo = kinds.has('evolution');
  Plotly.react(plot, traces, { barmode: 'group', margin: { l: 55, r: 15, t: 35, b: 120 },
    title: { text: evo ? 'best F over generations' : 'success per cell', font: { size: 14 } },
    yaxis: evo ? { type: 'log' } : { range: [0, 1] } }, { responsive: true, displaylogo: false });
}

// ---- router -----------------------------------------------------------------------------
const ROUTES = { experiments: experimentsView, experiment: experimentView, new: newView, replay: replayView, compare: compareView };

async function route() {
  currentToken = {};
  const setView = viewSetter();
  const name = (location.hash.slice(2).split('?')[0]) || 'experiments';
  const viewFn = ROUTES[name] || experimentsView;
  try {
    await viewFn();
  } catch (err) {
    setView(el('h1', {}, 'Something went wrong'), el('p', { class: 'problem' }, err.message));
  }
}
window.addEventListener('hashchange', route);
route();
