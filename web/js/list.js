// #/experiments?kind=ratio&status=running&name=…&tag=…&controller=…&param=shepherds:3&
// min_success=0.9&created_after=2026-12-24&offset=20&sort=name&order=asc: the list of
// experiments, filtered, sorted and paged on the server (every filter in the URL, so a view
// is a permalink), its live rows following one event stream (GET /events?ids=). The columns
// shown are the user's (kept in local storage), the ticked experiments stay ticked across
// pages and filters (kept in this tab's session storage).
import { STATUSES, del, el, fmt, fmtDuration, fmtEta, fmtF, fmtPace, getJson, isFinal, isLive, postJson, problemText, reportProblem, runSeconds } from './api.js';
import { KINDS } from './forms.js';
import { go, hashOf, onLeave, params, viewRoot, viewSetter } from './view.js';

const PAGE = 20;
// the server's filters (GET /experiments), each a parameter of the URL
const FILTERS = ['kind', 'status', 'name', 'tag', 'controller', 'param', 'min_success', 'created_after'];
// the filters typed as text: [name, label, attributes]; the name filter is live as it is typed
const TEXT_FILTERS = [['tag', 'tag', {}], ['controller', 'controller', {}],
  ['param', 'parameter', { placeholder: 'shepherds:3', title: 'FIELD:VALUE, comma separated: shepherds:3, parameters.init_region.side:100, world.passive.mu:10' }],
  ['min_success', 'min success', { inputmode: 'decimal', placeholder: '0 … 1', size: 6 }], ['created_after', 'created after', { type: 'date' }]];
const NAME_DELAY = 300;  // ms after the last key of the name search before the list is asked for
// the columns between the name and the actions: [id, label, sort field or null, shown unless chosen otherwise];
// names read A to Z first, numbers largest first
const COLUMNS = [['kind', 'Kind', 'kind', true], ['key_params', 'Key parameters', null, true], ['status', 'Status', 'status', true],
  ['progress', 'Progress', 'progress', true], ['created', 'Created', 'created', true], ['started', 'Started', 'started', false],
  ['finished', 'Finished', 'finished', false], ['duration', 'Duration', 'duration', true], ['estimate', 'Estimate', 'estimate', true],
  ['trials', 'Trials stored', 'trials', false], ['mean_success', 'Success', 'mean_success', true], ['completed', 'Completed', 'completed', true],
  ['median_completion_time', 'Median completion', 'median_completion_time', true], ['best_fitness', 'Best F', 'best_fitness', true],
  ['notes', 'Notes', null, false]];
const ASCENDING_FIRST = new Set(['name', 'kind', 'status', 'best_fitness']);

// The columns chosen (id → shown), over the defaults; a key parameter's column is "kp.m"
const COLUMNS_KEY = 'herdlab-list-columns';
const chosen = () => { try { return JSON.parse(localStorage.getItem(COLUMNS_KEY)) || {}; } catch { return {}; } };
function choose(id, shown) { localStorage.setItem(COLUMNS_KEY, JSON.stringify({ ...chosen(), [id]: shown })); }

// The ticked experiments, id → {name, status}, kept while the tab lives: a tick on one page
// stays when the list is paged, sorted or filtered (Compare can take two from two pages)
const TICKED_KEY = 'herdlab-ticked';
const ticked = new Map((() => { try { return JSON.parse(sessionStorage.getItem(TICKED_KEY)) || []; } catch { return []; } })());
const keepTicked = () => sessionStorage.setItem(TICKED_KEY, JSON.stringify([...ticked]));

// The control that redraws the list (a sort header, a page button, a filter) has the focus
// again in the list drawn anew, where it would otherwise fall to <body>: the selector of
// it, for the next drawing.
let refocus = null;
let chooserOpen = false;  // the column chooser stays open while its boxes are ticked
let moreFiltersOpen = null;  // "More filters" as the user left it (null: as the screen's width says)
const PHONE_WIDTH = '(max-width: 640px)';  // (as web/css/app.css)
let nameTimer = null;
function redraw(selector, p) {
  if (hashOf('experiments', p) === location.hash) return;
  refocus = selector;
  go('experiments', p);
}

// a key parameter's value as a cell's text
const keyText = (v) => (v == null ? '—' : Array.isArray(v) ? v.map(keyText).join(', ') : typeof v === 'object' ? JSON.stringify(v) : fmt(v));
// a time in the list: the time alone today, the day and time this year, else the date; the
// full time on hover (a narrow column: the list fits without scrolling from about 1280 px)
function when(at) {
  if (!at) return '—';
  const d = new Date(at), now = new Date();
  const time = d.toLocaleTimeString(undefined, { hour: '2-digit', minute: '2-digit' });
  const text = d.toDateString() === now.toDateString() ? time
    : d.getFullYear() === now.getFullYear() ? `${d.toLocaleDateString(undefined, { month: 'short', day: 'numeric' })}, ${time}` : d.toLocaleDateString();
  return el('time', { datetime: at, title: d.toLocaleString() }, text);
}

export async function experimentsView(route) {
  const setView = viewSetter('Experiments');
  const p = params();
  const focusBack = refocus;
  refocus = null;
  clearTimeout(nameTimer);
  const offset = Number(p.offset || 0);
  const sort = p.sort || 'created';
  const order = p.order || (ASCENDING_FIRST.has(sort) ? 'asc' : 'desc');
  const filters = new URLSearchParams();
  for (const k of FILTERS) if (p[k]) filters.set(k, p[k]);
  // a filter the server refuses (param=shepherds, min_success=2) is said beside it; the list is then empty
  let data = { experiments: [], total: 0 }, refused = null;
  try {
    data = await getJson(`/experiments?${new URLSearchParams({ limit: PAGE, offset, sort, order })}&${filters}`);
  } catch (err) {
    if (err.status !== 400) throw err;
    refused = err;
  }
  const problemOf = (name) => (refused?.body?.error?.details || []).filter((d) => d.pointer === name).map((d) => d.problem).join('; ');
  const filterProblem = el('div', { class: 'problem', role: 'alert', id: 'filter-problem' }, refused ? problemText(refused) : '');
  const invalid = (name) => (problemOf(name) ? { 'aria-invalid': 'true', 'aria-describedby': 'filter-problem' } : {});
  const to = (name, value) => ({ ...p, [name]: value, offset: 0 });
  const select = (name, options) => el('label', {}, name,
    el('select', { name, onchange: (e) => redraw(`select[name=${name}]`, to(name, e.target.value)) },
      el('option', { value: '' }, 'all'), options.map((o) => el('option', { value: o, selected: p[name] === o }, o))));
  // the name search asks again as it is typed, once the keys pause; what was typed while
  // the list was asked for stays in the field drawn anew
  const typedName = focusBack === 'input[name=name]' ? viewRoot.querySelector('input[name=name]')?.value : undefined;
  const nameInput = el('input', { name: 'name', type: 'search', value: typedName ?? p.name ?? '', autocomplete: 'off', ...invalid('name'),
    oninput: (e) => { clearTimeout(nameTimer); nameTimer = setTimeout(() => redraw('input[name=name]', to('name', e.target.value.trim())), NAME_DELAY); } });
  const textFilter = ([name, label, attrs]) => el('label', {}, label, el('input', { name, value: p[name] || '', autocomplete: 'off', ...attrs, ...invalid(name),
    onchange: (e) => redraw(`input[name=${name}]`, to(name, e.target.value.trim())) }));
  const filtered = FILTERS.some((k) => p[k]);
  // kind, status and name always; the text filters under "More filters", open on a wide
  // screen, and on a phone once one is set or it was opened (so they take no half screen)
  const more = TEXT_FILTERS.filter(([name]) => p[name]).length;
  const moreOpen = moreFiltersOpen ?? (more > 0 || !matchMedia(PHONE_WIDTH).matches);
  const moreFilters = el('details', { class: 'more-filters', id: 'more-filters', open: moreOpen, ontoggle: (e) => { moreFiltersOpen = e.target.open; } },
    el('summary', {}, more ? `More filters (${more} set)` : 'More filters'), el('div', { class: 'toolbar' }, TEXT_FILTERS.map(textFilter)));
  const toolbar = el('div', { class: 'toolbar filters', role: 'search', 'aria-label': 'filters' },
    select('kind', Object.keys(KINDS)), select('status', STATUSES), el('label', {}, 'name', nameInput), moreFilters,
    filtered ? el('a', { href: hashOf('experiments', { sort: p.sort, order: p.order }), id: 'filters-clear' }, 'clear filters') : '');

  // the columns: the fixed ones, then one per key parameter of the experiments on this page
  const keys = [...new Set(data.experiments.flatMap((e) => Object.keys(e.key_params || {})))];
  const columns = [...COLUMNS, ...keys.map((k) => [`kp.${k}`, k, null, false])];
  const choice = chosen();
  const shown = columns.filter(([id, , , byDefault]) => choice[id] ?? byDefault);
  const chooser = el('details', { class: 'columns', id: 'columns', open: chooserOpen, ontoggle: (e) => { chooserOpen = e.target.open; } },
    el('summary', {}, 'Columns'),
    el('fieldset', {}, el('legend', { class: 'sr' }, 'columns shown'), columns.map(([id, label, , byDefault]) => el('label', { class: 'check' },
      el('input', { type: 'checkbox', id: `col-${id.replace('.', '-')}`, 'data-col': id, checked: choice[id] ?? byDefault,
        onchange: (e) => { choose(id, e.target.checked); refocus = `#col-${id.replace('.', '-')}`; route(); } }),
      id.startsWith('kp.') ? `key parameter ${label}` : label))));

  const th = ([id, label, key]) => (key == null ? el('th', { scope: 'col', 'data-col': id }, label) : el('th', { scope: 'col', 'data-col': id, 'aria-sort': key === sort ? (order === 'asc' ? 'ascending' : 'descending') : 'none', 'data-sort': key },
    el('button', { type: 'button', onclick: () => redraw(`th[data-sort=${key}] button`, { ...p, sort: key, offset: 0,
      order: key === sort ? (order === 'asc' ? 'desc' : 'asc') : (ASCENDING_FIRST.has(key) ? 'asc' : 'desc') }) },
    label, key === sort ? (order === 'asc' ? ' ▲' : ' ▼') : '')));
  const body = el('tbody');
  // the live rows' handlers by experiment id: one event stream for them all (GET /events),
  // opened once the view is in place (a stream per row held a connection each, and a
  // browser has six per server: with six live experiments every other request waited)
  const live = new Map();
  const running = [];  // [experiment, duration cell] ticking every second
  for (const e of data.experiments) {
    const id = String(e.id);
    if (ticked.has(id)) ticked.set(id, { name: e.name, status: e.status });
    const bar = el('progress', { max: e.progress.total, value: e.progress.done, 'aria-label': `progress of ${e.name}` });
    const count = el('span', { class: 'count' }, ` ${e.progress.done}/${e.progress.total}`);
    const eta = el('span', { class: 'eta help' }, isFinal(e.status) ? '' : ` ${fmtEta(e.progress)}`);
    const status = el('td', { class: `status-${e.status}`, 'data-label': 'Status' }, e.status);
    const duration = el('td', { 'data-label': 'Duration', class: 'duration' }, fmtDuration(runSeconds(e)));
    const actions = el('td', { class: 'actions', 'data-label': 'Actions' },
      el('a', { href: `/experiments/${e.id}/trials.csv`, download: '', class: 'csv' }, 'trials.csv'));
    const deleteButton = () => el('button', { type: 'button', onclick: () => { if (confirm(`Delete experiment ${e.id}?`)) del(`/experiments/${e.id}`).then(() => { untick([id]); route(); }, reportProblem); } }, 'Delete');
    const pick = el('input', { type: 'checkbox', class: 'pick', value: e.id, 'data-kind': e.kind, 'data-status': e.status, 'aria-label': `select ${e.name}`, checked: ticked.has(id),
      onchange: (ev) => { if (ev.target.checked) ticked.set(id, { name: e.name, status: pick.dataset.status }); else ticked.delete(id); keepTicked(); showTicked(); } });
    const row = el('tr', { 'data-id': e.id, 'data-status': e.status });
    if (isLive(e.status)) {
      const cancel = el('button', { type: 'button', onclick: () => postJson(`/experiments/${e.id}/cancel`, {}).then(route, reportProblem) }, 'Cancel');
      actions.append(cancel);
      if (e.started_at) running.push([e, duration]);
      live.set(e.id, {
        progress(d) {
          bar.max = d.total; bar.value = d.done; count.textContent = ` ${d.done}/${d.total}`;
          eta.textContent = ` ${fmtEta(d)}`;
        },
        status(d) {
          status.textContent = d.status;
          status.className = `status-${d.status}`;
          if (d.status === 'running' && !e.started_at) { e.started_at = new Date().toISOString(); running.push([e, duration]); }
          row.dataset.status = d.status;
          pick.dataset.status = d.status;
          if (ticked.has(id)) { ticked.get(id).status = d.status; keepTicked(); }
          if (!isLive(d.status)) {
            e.finished_at = e.finished_at || new Date().toISOString();
            eta.textContent = '';
            // it has ended (here or in another client): what it offers now is Delete, as the
            // list drawn anew would; nothing once it is deleted
            if (cancel.isConnected) cancel.replaceWith(isFinal(d.status) ? deleteButton() : '');
          }
        },
      });
    } else {
      actions.append(deleteButton());
    }
    // the tags as chips: a click filters on that tag
    const tags = (e.tags || []).length ? el('span', { class: 'tags' }, e.tags.map((t) => el('a', { class: 'tag', href: hashOf('experiments', to('tag', t)), title: `only the experiments tagged ${t}` }, t))) : '';
    const cells = {
      kind: el('td', { 'data-label': 'Kind' }, e.kind), key_params: el('td', { 'data-label': 'Key parameters', class: 'key-params', title: e.key_params_text }, e.key_params_text || '—'), status,
      progress: el('td', { 'data-label': 'Progress', class: 'progress' }, bar, count, eta), created: el('td', { 'data-label': 'Created' }, when(e.created_at)),
      started: el('td', { 'data-label': 'Started' }, when(e.started_at)), finished: el('td', { 'data-label': 'Finished' }, when(e.finished_at)), duration,
      estimate: el('td', { 'data-label': 'Estimate' }, fmtDuration(e.estimate?.wall_seconds)), trials: el('td', { 'data-label': 'Trials stored' }, fmt(e.trials_stored)),
      mean_success: el('td', { 'data-label': 'Success', class: 'success' }, fmt(e.mean_success)),
      completed: el('td', { 'data-label': 'Completed' }, e.completed_share == null ? '—' : `${Math.round(e.completed_share * 100)} %`),
      // the median over every stored trial is computed when the experiment ends
      median_completion_time: el('td', { 'data-label': 'Median completion', class: 'median' }, e.median_completion_time != null ? fmtDuration(e.median_completion_time)
        : e.trials_stored && isFinal(e.status) ? 'never' : '—'),
      best_fitness: el('td', { 'data-label': 'Best F', class: 'best-f', title: e.best_fitness ?? undefined }, e.best_fitness == null ? '—' : fmtF(e.best_fitness)),
      notes: el('td', { 'data-label': 'Notes', class: 'notes' }, e.notes || ''),
    };
    for (const td of Object.values(cells)) if (/^(—|)$/.test(td.textContent)) td.classList.add('none');
    row.append(
      el('td', { class: 'name', 'data-label': 'Name' }, pick, ' ', el('a', { href: `#/experiment?id=${e.id}` }, e.name), tags),
      ...shown.map(([col, label]) => cells[col] || el('td', { 'data-label': label, 'data-col': col, class: 'key-param' }, keyText(e.key_params?.[label]))),
      actions);
    body.append(row);
  }
  // the running ones' durations go on
  const tick = setInterval(() => { for (const [e, cell] of running) cell.textContent = fmtDuration(runSeconds(e)); }, 1000);

  const empty = data.total === 0 ? el('p', { class: 'empty', id: 'empty' }, filtered ? 'No experiment matches these filters. ' : 'No experiment yet: ',
    el('a', { href: '#/new' }, 'submit one'), ' or ', el('a', { href: '#/new?preset=ratio:quick' }, 'pick a preset'), '.') : null;
  const table = data.total === 0 ? null : el('table', { class: 'experiments' },
    el('thead', {}, el('tr', {}, th(['name', 'Name', 'name']), shown.map(th), el('th', { scope: 'col' }, 'Actions'))), body);

  // what is ticked, on any page: how many, and a way to untick them all
  const tickedCount = el('span', { id: 'ticked-count', 'aria-live': 'polite' });
  const clearTicks = el('button', { type: 'button', id: 'ticked-clear', onclick: () => untick([...ticked.keys()]) }, 'Clear ticks');
  function showTicked() {
    const n = ticked.size;
    const names = [...ticked.values()].map((t) => t.name);
    tickedCount.textContent = n ? `${n} ticked${n <= 3 ? ` (${names.join(', ')})` : ''}` : 'none ticked';
    clearTicks.hidden = !n;
  }
  function untick(ids) {
    for (const i of ids) ticked.delete(String(i));
    keepTicked();
    for (const c of viewRoot.querySelectorAll('input.pick')) c.checked = ticked.has(c.value);
    showTicked();
  }
  showTicked();
  const compare = el('button', { type: 'button', id: 'compare', onclick: () => {
    if (ticked.size) go('compare', { ids: [...ticked.keys()].join(',') });
  } }, 'Compare ticked');
  const bulk = el('button', { type: 'button', id: 'bulk-delete', onclick: async () => {
    const ids = [...ticked].filter(([, t]) => isFinal(t.status)).map(([i]) => i);
    if (!ids.length || !confirm(`Delete ${ids.length} experiment${ids.length > 1 ? 's' : ''} (${ids.join(', ')})?`)) return;
    try {
      for (const i of ids) { await del(`/experiments/${i}`); untick([i]); }
    } catch (err) {
      reportProblem(err);
      return;
    }
    route();
  } }, 'Delete ticked');
  // the whole list with these filters and this order, from the server (GET /experiments.csv)
  const csv = el('a', { id: 'list-csv', href: `/experiments.csv?${new URLSearchParams({ sort, order })}${filtered ? `&${filters}` : ''}`, download: 'experiments.csv' }, 'the list as CSV');
  // a page button at the end of the list is aria-disabled, not disabled: it keeps the focus
  // it had when it was pressed to get there
  const pageButton = (id, label, enabled, at) => el('button', { type: 'button', id, 'aria-disabled': !enabled && 'true',
    onclick: () => { if (enabled) redraw(`#${id}`, { ...p, offset: at }); } }, label);
  const pager = el('div', { class: 'toolbar pager' }, el('span', { class: 'ticked' }, tickedCount, ' ', clearTicks), compare, bulk, csv,
    pageButton('page-previous', '← previous', offset > 0, Math.max(0, offset - PAGE)),
    el('span', { id: 'page-range' }, `${data.total ? offset + 1 : 0}–${Math.min(offset + PAGE, data.total)} of ${data.total}`),
    pageButton('page-next', 'next →', offset + PAGE < data.total, offset + PAGE));
  const paceText = fmtPace(data.pool);
  const pace = paceText ? el('p', { class: 'note', id: 'list-pace' }, paceText) : '';
  if (setView(el('h1', {}, 'Experiments'), toolbar, filterProblem, pace, chooser, empty || el('div', { class: 'table-wrap' }, table), pager)) {
    if (focusBack) {
      const back = viewRoot.querySelector(focusBack);
      back?.focus();
      if (back?.type === 'search') back.setSelectionRange(back.value.length, back.value.length);
      // keys typed while the list was asked for: asked for in turn
      if (typedName !== undefined && typedName.trim() !== (p.name || '')) back.dispatchEvent(new Event('input'));
    }
    if (live.size) {
      const source = new EventSource(`/events?ids=${[...live.keys()].join(',')}`);
      const ended = new Set();
      const on = (type) => (m) => { const d = JSON.parse(m.data); live.get(d.id)?.[type](d); };
      source.addEventListener('progress', on('progress'));
      source.addEventListener('status', on('status'));
      source.addEventListener('end', (m) => {
        const d = JSON.parse(m.data);
        if (d.id != null) ended.add(d.id);
        // an end at the stream's start says how it ended ("deleted" with no status before it)
        if (d.status) live.get(d.id)?.status(d);
        if (d.id == null || ended.size === live.size) source.close();  // (the server stops, or every one has ended)
      });
      onLeave(() => source.close());
    }
    onLeave(() => { clearInterval(tick); clearTimeout(nameTimer); });
  } else {
    clearInterval(tick);
  }
}
