// The herdlab dashboard: a hash router over five views. The URL holds each view's state
// (#/experiments?kind=ratio&sort=name&order=asc, #/experiment?id=3&cell=2,
// #/new?kind=noise&quick=1, #/new?preset=noise:quick, #/new?clone=3,
// #/replay?experiment=3&cell=2&trial=7, #/compare?ids=3,5), so every view has a permalink.
import { csvHref, del, el, fmt, fmtAbout, fmtCorrection, fmtDuration, fmtWorkers, getJson, postJson, problemText, reportProblem, runSeconds } from './api.js';
import { compareView } from './compare.js';
import { experimentView } from './experiment.js';
import { KINDS, fieldProblem, fieldValue } from './forms.js';
import { Replay } from './replay.js';
import { go, hashOf, newNavigation, onLeave, params, viewSetter } from './view.js';

// ---- experiments -------------------------------------------------------------------
const PAGE = 20;
// sortable columns: [query field, label]; names read A to Z first, numbers largest first
const COLUMNS = [['name', 'Name'], ['kind', 'Kind'], [null, 'Key parameters'], ['status', 'Status'], ['progress', 'Progress'], ['created', 'Created'],
  ['duration', 'Duration'], ['estimate', 'Estimate'], ['mean_success', 'Success'], ['completed', 'Completed'],
  ['median_completion_time', 'Median completion'], ['best_fitness', 'Best F']];
const ASCENDING_FIRST = new Set(['name', 'kind', 'status']);

async function experimentsView() {
  const setView = viewSetter('Experiments');
  const p = params();
  const offset = Number(p.offset || 0);
  const sort = p.sort || 'created';
  const order = p.order || (ASCENDING_FIRST.has(sort) ? 'asc' : 'desc');
  const q = new URLSearchParams({ limit: PAGE, offset, sort, order });
  for (const k of ['kind', 'status', 'name']) if (p[k]) q.set(k, p[k]);
  const data = await getJson(`/experiments?${q}`);
  const select = (name, options) => el('label', {}, name,
    el('select', { name, onchange: (e) => go('experiments', { ...p, [name]: e.target.value, offset: 0 }) },
      el('option', { value: '' }, 'all'), options.map((o) => el('option', { value: o, selected: p[name] === o }, o))));
  const toolbar = el('div', { class: 'toolbar' },
    select('kind', Object.keys(KINDS)), select('status', ['queued', 'running', 'done', 'failed', 'cancelled']),
    el('label', {}, 'name', el('input', { name: 'name', value: p.name || '', onchange: (e) => go('experiments', { ...p, name: e.target.value, offset: 0 }) })));

  const th = ([key, label]) => (key == null ? el('th', { scope: 'col' }, label) : el('th', { scope: 'col', 'aria-sort': key === sort ? (order === 'asc' ? 'ascending' : 'descending') : 'none', 'data-sort': key },
    el('button', { type: 'button', onclick: () => go('experiments', { ...p, sort: key, offset: 0,
      order: key === sort ? (order === 'asc' ? 'desc' : 'asc') : (ASCENDING_FIRST.has(key) ? 'asc' : 'desc') }) },
    label, key === sort ? (order === 'asc' ? ' ▲' : ' ▼') : '')));
  const body = el('tbody');
  // the live rows' handlers by experiment id: one event stream for them all (GET /events),
  // opened once the view is in place (a stream per row held a connection each, and a
  // browser has six per server: with six live experiments every other request waited)
  const live = new Map();
  const running = [];  // [experiment, duration cell] ticking every second
  for (const e of data.experiments) {
    const bar = el('progress', { max: e.progress.total, value: e.progress.done, 'aria-label': `progress of ${e.name}` });
    const count = el('span', { class: 'count' }, ` ${e.progress.done}/${e.progress.total}`);
    const eta = el('span', { class: 'eta help' }, e.progress.eta_seconds && !['done', 'failed', 'cancelled'].includes(e.status) ? ` ${fmtDuration(e.progress.eta_seconds)} left` : '');
    const status = el('td', { class: `status-${e.status}`, 'data-label': 'Status' }, e.status);
    const duration = el('td', { 'data-label': 'Duration', class: 'duration' }, fmtDuration(runSeconds(e)));
    const actions = el('td', { class: 'actions', 'data-label': 'Actions' },
      el('a', { href: `/experiments/${e.id}/trials.csv`, download: '', class: 'csv' }, 'trials.csv'));
    const deleteButton = () => el('button', { type: 'button', onclick: () => { if (confirm(`Delete experiment ${e.id}?`)) del(`/experiments/${e.id}`).then(route, reportProblem); } }, 'Delete');
    const pick = el('input', { type: 'checkbox', class: 'pick', value: e.id, 'data-kind': e.kind, 'data-status': e.status, 'aria-label': `select ${e.name}` });
    const row = el('tr', { 'data-id': e.id, 'data-status': e.status });
    if (e.status === 'queued' || e.status === 'running') {
      const cancel = el('button', { type: 'button', onclick: () => postJson(`/experiments/${e.id}/cancel`, {}).then(route, reportProblem) }, 'Cancel');
      actions.append(cancel);
      if (e.started_at) running.push([e, duration]);
      live.set(e.id, {
        progress(d) {
          bar.max = d.total; bar.value = d.done; count.textContent = ` ${d.done}/${d.total}`;
          eta.textContent = d.eta_seconds ? ` ${fmtDuration(d.eta_seconds)} left` : '';
        },
        status(d) {
          status.textContent = d.status;
          status.className = `status-${d.status}`;
          if (d.status === 'running' && !e.started_at) { e.started_at = new Date().toISOString(); running.push([e, duration]); }
          row.dataset.status = d.status;
          pick.dataset.status = d.status;
          if (['done', 'failed', 'cancelled'].includes(d.status)) {
            e.finished_at = e.finished_at || new Date().toISOString();
            eta.textContent = '';
            // it has ended: what it offers now is Delete, as the list drawn anew would
            if (cancel.isConnected) cancel.replaceWith(deleteButton());
          }
        },
      });
    } else {
      actions.append(deleteButton());
    }
    row.append(
      el('td', { class: 'name', 'data-label': 'Name' }, pick, ' ',
        el('a', { href: `#/experiment?id=${e.id}` }, e.name)),
      el('td', { 'data-label': 'Kind' }, e.kind), el('td', { 'data-label': 'Key parameters', class: 'key-params' }, e.key_params_text || '—'), status,
      el('td', { 'data-label': 'Progress' }, bar, count, eta), el('td', { 'data-label': 'Created' }, new Date(e.created_at).toLocaleString()), duration,
      el('td', { 'data-label': 'Estimate' }, fmtDuration(e.estimate?.wall_seconds)),
      el('td', { 'data-label': 'Success' }, fmt(e.mean_success)), el('td', { 'data-label': 'Completed' }, e.completed_share == null ? '—' : `${Math.round(e.completed_share * 100)} %`),
      // the median over every stored trial is computed when the experiment ends
      el('td', { 'data-label': 'Median completion', class: 'median' }, e.median_completion_time != null ? fmtDuration(e.median_completion_time)
        : e.trials_stored && ['done', 'failed', 'cancelled'].includes(e.status) ? 'never' : '—'),
      el('td', { 'data-label': 'Best F', class: 'best-f' }, e.best_fitness == null ? '—' : e.best_fitness.toPrecision(4)),
      actions);
    body.append(row);
  }
  // the running ones' durations go on
  const tick = setInterval(() => { for (const [e, cell] of running) cell.textContent = fmtDuration(runSeconds(e)); }, 1000);

  const filtered = p.kind || p.status || p.name;
  const empty = data.total === 0 ? el('p', { class: 'empty', id: 'empty' }, filtered ? 'No experiment matches these filters. ' : 'No experiment yet: ',
    el('a', { href: '#/new' }, 'submit one'), ' or ', el('a', { href: '#/new?preset=ratio:quick' }, 'pick a preset'), '.') : null;
  const table = data.total === 0 ? null : el('table', { class: 'experiments' },
    el('thead', {}, el('tr', {}, COLUMNS.map(th), el('th', { scope: 'col' }, 'Actions'))), body);
  const picked = () => [...document.querySelectorAll('input.pick:checked')];
  const compare = el('button', { type: 'button', id: 'compare', onclick: () => {
    const ids = picked().map((c) => c.value);
    if (ids.length) go('compare', { ids: ids.join(',') });
  } }, 'Compare selected');
  const bulk = el('button', { type: 'button', id: 'bulk-delete', onclick: async () => {
    const ids = picked().filter((c) => ['done', 'failed', 'cancelled'].includes(c.dataset.status)).map((c) => c.value);
    if (!ids.length || !confirm(`Delete ${ids.length} experiment${ids.length > 1 ? 's' : ''} (${ids.join(', ')})?`)) return;
    try {
      for (const id of ids) await del(`/experiments/${id}`);
    } catch (err) {
      reportProblem(err);
      return;
    }
    route();
  } }, 'Delete selected');
  // the whole list with these filters and this order, from the server (GET /experiments.csv)
  const csvQuery = new URLSearchParams({ sort, order });
  for (const k of ['kind', 'status', 'name']) if (p[k]) csvQuery.set(k, p[k]);
  const csv = el('a', { id: 'list-csv', href: `/experiments.csv?${csvQuery}`, download: 'experiments.csv' }, 'the list as CSV');
  const pager = el('div', { class: 'toolbar' }, compare, bulk, csv,
    el('button', { type: 'button', disabled: offset === 0, onclick: () => go('experiments', { ...p, offset: Math.max(0, offset - PAGE) }) }, '← previous'),
    el('span', {}, `${data.total ? offset + 1 : 0}–${Math.min(offset + PAGE, data.total)} of ${data.total}`),
    el('button', { type: 'button', disabled: offset + PAGE >= data.total, onclick: () => go('experiments', { ...p, offset: offset + PAGE }) }, 'next →'));
  if (setView(el('h1', {}, 'Experiments'), toolbar, empty || el('div', { class: 'table-wrap' }, table), pager)) {
    if (live.size) {
      const source = new EventSource(`/events?ids=${[...live.keys()].join(',')}`);
      const ended = new Set();
      const on = (type) => (m) => { const d = JSON.parse(m.data); live.get(d.id)?.[type](d); };
      source.addEventListener('progress', on('progress'));
      source.addEventListener('status', on('status'));
      source.addEventListener('end', (m) => {
        const d = JSON.parse(m.data);
        if (d.id != null) ended.add(d.id);
        if (d.id == null || ended.size === live.size) source.close();  // (the server stops, or every one has ended)
      });
      onLeave(() => source.close());
    }
    onLeave(() => clearInterval(tick));
  } else {
    clearInterval(tick);
  }
}

// ---- new experiment -------------------------------------------------------------------
// what was typed, per kind and field, kept across the kind and quick switches
const typed = {};

// a spec's value as a field's text
function textOf(f, v) {
  if (v == null) return '';
  if (f.type === 'strs') return v.map((c) => (typeof c === 'string' ? c : Array.isArray(c) ? c.join(';') : c.name || c.values.join(';'))).join(', ');
  if (f.type === 'json') return JSON.stringify(v);
  if (f.key === 'controller' && typeof v === 'object') return Array.isArray(v) ? v.join(', ') : v.name || v.values.join(', ');
  return Array.isArray(v) ? v.join(', ') : String(v);
}

// GET /kinds, once per page: {kind: params with their defaults}
let kindsOnce;
function kindDefaults() {
  kindsOnce ||= getJson('/kinds').then((d) => Object.fromEntries(d.kinds.map((k) => [k.name, k.params]))).catch((e) => { kindsOnce = undefined; throw e; });
  return kindsOnce;
}

async function newView() {
  const setView = viewSetter('New experiment');
  const p = params();
  // a preset (#/new?preset=noise:quick) or a stored experiment (#/new?clone=3) fills the form
  const presets = await getJson('/presets').then((d) => d.presets).catch(() => []);
  // every kind's defaults, as the server resolves them (GET /kinds)
  const kinds = await kindDefaults();
  const presetKey = (pr) => `${pr.name}${pr.quick ? ':quick' : ''}`;
  const preset = presets.find((pr) => presetKey(pr) === p.preset);
  let source = preset?.spec;
  if (p.clone) {
    const e = await getJson(`/experiments/${encodeURIComponent(p.clone)}`);
    source = { ...e.submitted, kind: e.kind, name: `${e.name} (clone)`, seed: e.spec.seed };
  }
  const kind = KINDS[source?.kind] ? source.kind : KINDS[p.kind] ? p.kind : 'evaluation';
  const quick = preset ? preset.quick : p.quick === '1';
  const fields = KINDS[kind];
  // a field's default: the server's for this kind ('' for one it leaves out: world
  // overrides, a name to save under)
  const fieldDefault = (f) => textOf(f, kinds[kind]?.[f.key]);
  const mine = (typed[kind] ||= {});
  if (source) for (const k of Object.keys(mine)) delete mine[k];
  const start = (f) => {
    if (mine[f.key] !== undefined) return mine[f.key];
    if (source) {
      const v = f.key === 'world' ? source.world : source.params?.[f.key];
      return v === undefined ? fieldDefault(f) : textOf(f, v);
    }
    return quick ? String(f.quick) : fieldDefault(f);
  };
  const inputs = {}, problems = {};
  const general = el('div', { class: 'problem', role: 'alert', id: 'p-general' });
  const estimate = el('div', { class: 'estimate', 'aria-live': 'polite', id: 'estimate' }, '…');
  const confirmBox = el('div', { class: 'confirm', id: 'confirm', hidden: true });
  const field = (key, label, input, help = '') => {
    inputs[key] = input;
    problems[key] = el('div', { class: 'problem', id: `p-${key}`, 'data-problem': key });
    input.setAttribute('aria-describedby', `h-${key} p-${key}`);
    input.addEventListener('input', () => { mine[key] = input.value; });
    return el('div', { class: 'field' }, el('label', { for: `f-${key}` }, label, input), el('div', { class: 'help', id: `h-${key}` }, help), problems[key]);
  };
  const name = el('input', { id: 'f-name', name: 'name', value: mine.name ?? source?.name ?? `${kind}${quick ? ' (quick)' : ''}` });
  // a seed is text: 64-bit seeds are exact only as digits (a JS number has 53 bits)
  const seed = el('input', { id: 'f-seed', name: 'seed', inputmode: 'numeric', autocomplete: 'off', value: mine.seed ?? String(source?.seed ?? 1) });

  const kindSelect = el('select', { id: 'f-kind', onchange: (ev) => go('new', { kind: ev.target.value, quick: quick ? 1 : '' }) },
    Object.keys(KINDS).map((k) => el('option', { value: k, selected: k === kind }, k)));
  const quickBox = el('input', { type: 'checkbox', id: 'f-quick', checked: quick, onchange: (ev) => go('new', { kind, quick: ev.target.checked ? 1 : '' }) });
  const presetSelect = el('select', { id: 'f-preset', onchange: (ev) => go('new', ev.target.value ? { preset: ev.target.value } : { kind, quick: quick ? 1 : '' }) },
    el('option', { value: '' }, '—'), presets.map((pr) => el('option', { value: presetKey(pr), selected: pr === preset, title: pr.description || '' }, `${pr.title}${pr.quick ? ' (quick)' : ''}`)));
  // what the chosen preset is: its scale and how long it took on the development machine
  const presetAbout = preset?.description ? el('p', { class: 'help', id: 'preset-about' }, preset.description) : '';

  const form = el('form', { novalidate: true, onsubmit: submit },
    el('div', { class: 'toolbar' }, el('label', {}, 'Kind', kindSelect), el('label', { class: 'check' }, quickBox, 'Quick first look'), el('label', {}, 'Published analysis', presetSelect)), presetAbout,
    field('name', 'Name', name), field('seed', 'Seed', seed, 'the experiment seed, 0 … 18446744073709551615; every trial seed derives from it'));
  for (const f of fields) {
    const attrs = { id: `f-${f.key}`, name: f.key, value: start(f) };
    if (f.type === 'int' || f.type === 'number') Object.assign(attrs, { type: 'number', step: f.type === 'int' ? 1 : 'any', inputmode: f.type === 'int' ? 'numeric' : 'decimal' });
    const input = f.type === 'json' ? el('textarea', { ...attrs, rows: 2 }, start(f)) : el('input', attrs);
    form.append(field(f.key, f.label, input, f.help));
  }
  form.append(general, estimate, confirmBox, el('button', { type: 'submit', id: 'f-submit' }, 'Submit'));
  if (!setView(el('h1', {}, 'New experiment'), form)) return;

  function spec() {
    const out = { kind, name: name.value, seed: seed.value.trim(), params: {} };
    for (const f of fields) {
      const v = fieldValue(f, inputs[f.key].value);
      if (v === undefined) continue;
      if (f.key === 'world') out.world = v;
      else out.params[f.key] = v;
    }
    if (/^\d+$/.test(out.seed)) return out;  // sent as a bare number (api.js toJson)
    out.seed = out.seed === '' ? undefined : out.seed;  // the server says what is wrong
    return out;
  }
  function showProblems(err) {
    Object.values(problems).forEach((d) => { d.textContent = ''; });
    Object.values(inputs).forEach((i) => i.removeAttribute('aria-invalid'));
    general.textContent = '';
    const details = err?.body?.error?.details || [];
    for (const d of details) {
      const parts = d.pointer.split('/');
      const key = parts[1] === 'params' ? parts[2] : parts[1];
      if (problems[key]) {
        problems[key].textContent += `${parts.length > 3 || parts[1] === 'world' ? `${d.pointer}: ` : ''}${d.problem} `;
        inputs[key].setAttribute('aria-invalid', 'true');
      } else general.textContent += `${d.pointer || '/'}: ${d.problem} `;
    }
    if (err && !details.length) general.textContent = err.message;
  }
  let timer = null, last = null, confirmed = false;
  // what the browser can tell before asking the server: text that is not a number, or a
  // world override that is not JSON (the server could only say "got a string")
  function localProblems() {
    const details = [];
    for (const f of fields) {
      const why = fieldProblem(f, inputs[f.key].value);
      if (why) details.push({ pointer: f.key === 'world' ? '/world' : `/params/${f.key}`, problem: why });
    }
    return details.length ? { body: { error: { details } } } : null;
  }
  async function check() {
    const local = localProblems();
    if (local) {
      last = null;
      estimate.textContent = 'invalid: see the messages';
      showProblems(local);
      return false;
    }
    try {
      const r = await postJson('/experiments?dry_run=true', spec());
      showProblems(null);
      last = r.estimate;
      estimate.textContent = `${last.trials.toLocaleString('en')} trials, ${fmtDuration(last.simulated_seconds)} simulated, ${fmtAbout(last.wall_seconds)} on ${fmtWorkers(last.workers)}${fmtCorrection(last)}`;
      return true;
    } catch (err) {
      last = null;
      estimate.textContent = 'invalid: see the messages';
      showProblems(err);
      return false;
    }
  }
  form.addEventListener('input', () => { confirmed = false; confirmBox.hidden = true; clearTimeout(timer); timer = setTimeout(check, 300); });
  onLeave(() => clearTimeout(timer));
  async function submit(ev) {
    ev.preventDefault();
    clearTimeout(timer);
    if (!(await check())) {
      form.querySelector('[aria-invalid=true]')?.focus();
      return;
    }
    // above 10 minutes, ask first (the defaults are the published scale)
    if (last && last.wall_seconds > 600 && !confirmed) {
      confirmBox.replaceChildren(el('p', {}, `This is ${fmtAbout(last.wall_seconds)} of work (${last.trials.toLocaleString('en')} trials). Queue it anyway?`),
        el('button', { type: 'button', id: 'f-confirm', onclick: () => { confirmed = true; form.requestSubmit(); } }, 'Queue it'), ' ',
        el('button', { type: 'button', onclick: () => { confirmBox.hidden = true; quickBox.focus(); } }, 'Not now'));
      confirmBox.hidden = false;
      confirmBox.querySelector('#f-confirm').focus();
      return;
    }
    try {
      const r = await postJson('/experiments', spec());
      for (const k of Object.keys(mine)) delete mine[k];
      go('experiment', { id: r.id });
    } catch (err) {
      showProblems(err);
      form.querySelector('[aria-invalid=true]')?.focus();
    }
  }
  check();
}

// ---- replay ---------------------------------------------------------------------------
async function replayView() {
  const setView = viewSetter('Replay');
  const p = params();
  const stored = p.experiment != null && p.cell != null && p.trial != null;
  const ctl = await getJson('/controllers').catch(() => ({ controllers: [] }));
  const val = (k, d) => (p[k] !== undefined ? p[k] : d);
  const field = (k, label, d, attrs = {}) => el('label', {}, label, el('input', { id: `r-${k}`, name: k, value: val(k, d), ...attrs }));
  const controller = el('input', { id: 'r-controller', name: 'controller', list: 'r-controllers', value: val('controller', 'A+P') });
  const list = el('datalist', { id: 'r-controllers' }, ctl.controllers.map((c) => el('option', { value: c.name })));
  const form = el('form', { class: 'toolbar', onsubmit: (e) => { e.preventDefault(); run(); } },
    el('label', {}, 'Controller', controller, list), field('shepherds', 'Shepherds', 3, { type: 'number', min: 1 }),
    field('active', 'Active', 5, { type: 'number', min: 0 }), field('passive', 'Passive', 5, { type: 'number', min: 0 }),
    field('seed', 'Seed', '1', { inputmode: 'numeric', autocomplete: 'off' }), field('duration', 'Duration (s)', 300, { type: 'number', min: 1 }),
    el('button', { type: 'submit' }, 'Run'));
  const about = el('div', { id: 'r-about' });
  const problem = el('div', { class: 'problem', role: 'alert' });
  const canvas = el('canvas', { width: 640, height: 640, role: 'img', 'aria-label': 'the trial replayed' });
  const playBtn = el('button', { type: 'button', id: 'r-play', disabled: true }, 'Play');
  const speed = el('select', { id: 'r-speed', 'aria-label': 'speed' }, [1, 5, 10, 30, 100].map((s) => el('option', { value: s, selected: s === 10 }, `${s}×`)));
  const scrub = el('input', { id: 'r-scrub', type: 'range', min: 0, max: 0, value: 0, 'aria-label': 'time' });
  const info = el('span', { id: 'r-info' }, '');
  const download = el('a', { id: 'r-csv', download: 'trajectory.csv', hidden: true }, 'trajectory.csv');
  const shown = setView(el('h1', {}, 'Replay a trial'), about, form, problem, el('div', { class: 'replay-controls' }, playBtn, speed, scrub, info, download), canvas,
    el('p', { class: 'help' }, 'shepherds blue, active elements vermillion, passive green; a sensor cone is grey (nothing), orange (element), sky blue (goal) or purple (both); the bar bottom left is to scale'));
  if (!shown) return;
  let replay = null;
  onLeave(() => replay?.pause());
  playBtn.addEventListener('click', () => {
    if (!replay) return;
    if (replay.playing) { replay.pause(); playBtn.textContent = 'Play'; } else { replay.play(); playBtn.textContent = 'Pause'; }
  });
  speed.addEventListener('change', () => { if (replay) replay.speed = Number(speed.value); });
  scrub.addEventListener('input', () => replay?.seek(Number(scrub.value)));
  const value = (k) => document.getElementById(`r-${k}`).value.trim();
  function show(trajectory) {
    replay?.pause();
    replay = new Replay(canvas, trajectory, (frame, t, inside) => {
      scrub.value = frame;
      info.textContent = `t = ${t.toFixed(1)} s, inside ${(inside * 100).toFixed(0)} %`;
      info.dataset.frame = frame;
    });
    replay.onEnd = () => { playBtn.textContent = 'Play'; };  // at the end: Play plays it again
    canvas.dataset.scaleCm = replay.scaleBar.cm;
    replay.speed = Number(speed.value);
    scrub.max = trajectory.frames.length - 1;
    // the frames as tidy CSV: one row per body and frame
    const rows = [['t', 'body', 'kind', 'x', 'y', 'heading', 'reading']];
    trajectory.frames.forEach((f) => {
      let sh = 0;
      f.poses.forEach(([x, y, h], i) => {
        const kind = trajectory.kinds[i];
        rows.push([f.t, i, kind, x, y, h, kind === 'shepherd' ? f.readings[sh++] : '']);
      });
    });
    download.href = csvHref(rows);
    download.hidden = false;
    playBtn.disabled = false;
    playBtn.textContent = 'Play';
  }
  async function run() {
    const ctext = value('controller');
    const body = {
      controller: ctext.includes(',') ? ctext.split(',').map(Number) : ctext,
      shepherds: Number(value('shepherds')), active: Number(value('active')), passive: Number(value('passive')),
      seed: value('seed'), duration: Number(value('duration')), trajectory: { every: 1 },
    };
    history.replaceState(null, '', hashOf('replay', { controller: ctext, shepherds: body.shepherds, active: body.active, passive: body.passive, seed: body.seed, duration: body.duration }));
    // after a stored trial, say that this is another trial (the form has no world overrides)
    about.replaceChildren(...(stored ? [el('p', { class: 'note', id: 'r-new-trial' }, `A new trial of the form's setup in today's default world, not experiment ${p.experiment}'s stored world: it may differ from the stored trial, which `,
      el('a', { href: hashOf('replay', { experiment: p.experiment, cell: p.cell, trial: p.trial }) }, 'replays here'), '.')] : []));
    problem.textContent = '';
    try {
      show((await postJson('/trials', body)).trajectory);
    } catch (err) {
      problem.textContent = problemText(err);
    }
  }
  // a stored trial: its own world, setup and seed, from the server
  async function runStored() {
    try {
      const r = await getJson(`/experiments/${encodeURIComponent(p.experiment)}/replay?${new URLSearchParams({ cell: p.cell, trial: p.trial })}`);
      const s = r.setup;
      controller.value = s.controller.values.join(',');
      for (const k of ['shepherds', 'active', 'passive', 'seed', 'duration']) document.getElementById(`r-${k}`).value = s[k];
      const same = r.outcome.fitness === r.stored.fitness && r.outcome.success === r.stored.success && r.outcome.completion_time === r.stored.completion_time;
      const vars = Object.entries(r.vars).map(([k, v]) => `${k} = ${v}`).join(', ');
      about.replaceChildren(el('p', {}, 'Trial ', el('strong', {}, r.trial), ` of ${r.kind === 'evolution' ? 'run' : 'cell'} ${r.cell} (${vars}) of `,
        el('a', { href: `#/experiment?id=${r.experiment_id}&cell=${r.cell}` }, `experiment ${r.experiment_id}`),
        `: ${s.controller.name || 'controller'}, seed ${s.seed}, ${s.shepherds} shepherds, ${s.active} + ${s.passive} elements, ${s.duration} s, in the experiment's stored world.`),
      el('p', { id: 'r-check', class: same ? 'ok' : 'problem' }, same
        ? `The replay reproduces the stored outcome exactly: success ${fmt(r.stored.success)}, completion ${r.stored.completion_time == null ? 'never' : `${r.stored.completion_time} s`}, F ${r.stored.fitness}.`
        : `The replay differs from the stored outcome (stored F ${r.stored.fitness}, replayed ${r.outcome.fitness}).`));
      show(r.trajectory);
    } catch (err) {
      problem.textContent = problemText(err);
    }
  }
  if (stored) runStored();
  else if (p.controller) run();
}

// ---- router -----------------------------------------------------------------------------
const ROUTES = { experiments: experimentsView, experiment: experimentView, new: newView, replay: replayView, compare: compareView };

async function route() {
  newNavigation();
  document.getElementById('notice')?.remove();  // the last view's problem
  const setView = viewSetter('Error');
  const name = (location.hash.slice(2).split('?')[0]) || 'experiments';
  const viewFn = ROUTES[name] || experimentsView;
  // the nav says where we are
  for (const a of document.querySelectorAll('nav a')) {
    if (a.getAttribute('href') === `#/${name}` || (name === 'experiment' && a.getAttribute('href') === '#/experiments')) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  try {
    await viewFn(route);
  } catch (err) {
    setView(el('h1', {}, 'Something went wrong'), el('p', { class: 'problem' }, err.message));
  }
}
window.addEventListener('hashchange', route);
route();
