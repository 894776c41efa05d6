// #/experiments?kind=ratio&status=running&name=…&offset=20&sort=name&order=asc: the list of
// experiments, filtered, sorted and paged on the server, its live rows following one event
// stream (GET /events?ids=).
import { STATUSES, del, el, fmt, fmtDuration, getJson, isFinal, isLive, postJson, reportProblem, runSeconds } from './api.js';
import { KINDS } from './forms.js';
import { go, hashOf, onLeave, params, viewRoot, viewSetter } from './view.js';

const PAGE = 20;
// sortable columns: [query field, label]; names read A to Z first, numbers largest first
const COLUMNS = [['name', 'Name'], ['kind', 'Kind'], [null, 'Key parameters'], ['status', 'Status'], ['progress', 'Progress'], ['created', 'Created'],
  ['duration', 'Duration'], ['estimate', 'Estimate'], ['mean_success', 'Success'], ['completed', 'Completed'],
  ['median_completion_time', 'Median completion'], ['best_fitness', 'Best F']];
const ASCENDING_FIRST = new Set(['name', 'kind', 'status']);

// The control that redraws the list (a sort header, a page button, a filter) has the focus
// again in the list drawn anew, where it would otherwise fall to <body>: the selector of
// it, for the next drawing.
let refocus = null;
function redraw(selector, p) {
  if (hashOf('experiments', p) === location.hash) return;
  refocus = selector;
  go('experiments', p);
}

export async function experimentsView(route) {
  const setView = viewSetter('Experiments');
  const p = params();
  const focusBack = refocus;
  refocus = null;
  const offset = Number(p.offset || 0);
  const sort = p.sort || 'created';
  const order = p.order || (ASCENDING_FIRST.has(sort) ? 'asc' : 'desc');
  const q = new URLSearchParams({ limit: PAGE, offset, sort, order });
  for (const k of ['kind', 'status', 'name']) if (p[k]) q.set(k, p[k]);
  const data = await getJson(`/experiments?${q}`);
  const select = (name, options) => el('label', {}, name,
    el('select', { name, onchange: (e) => redraw(`select[name=${name}]`, { ...p, [name]: e.target.value, offset: 0 }) },
      el('option', { value: '' }, 'all'), options.map((o) => el('option', { value: o, selected: p[name] === o }, o))));
  const toolbar = el('div', { class: 'toolbar' },
    select('kind', Object.keys(KINDS)), select('status', STATUSES),
    el('label', {}, 'name', el('input', { name: 'name', value: p.name || '', onchange: (e) => go('experiments', { ...p, name: e.target.value, offset: 0 }) })));

  const th = ([key, label]) => (key == null ? el('th', { scope: 'col' }, label) : el('th', { scope: 'col', 'aria-sort': key === sort ? (order === 'asc' ? 'ascending' : 'descending') : 'none', 'data-sort': key },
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
    const bar = el('progress', { max: e.progress.total, value: e.progress.done, 'aria-label': `progress of ${e.name}` });
    const count = el('span', { class: 'count' }, ` ${e.progress.done}/${e.progress.total}`);
    const eta = el('span', { class: 'eta help' }, e.progress.eta_seconds && !isFinal(e.status) ? ` ${fmtDuration(e.progress.eta_seconds)} left` : '');
    const status = el('td', { class: `status-${e.status}`, 'data-label': 'Status' }, e.status);
    const duration = el('td', { 'data-label': 'Duration', class: 'duration' }, fmtDuration(runSeconds(e)));
    const actions = el('td', { class: 'actions', 'data-label': 'Actions' },
      el('a', { href: `/experiments/${e.id}/trials.csv`, download: '', class: 'csv' }, 'trials.csv'));
    const deleteButton = () => el('button', { type: 'button', onclick: () => { if (confirm(`Delete experiment ${e.id}?`)) del(`/experiments/${e.id}`).then(route, reportProblem); } }, 'Delete');
    const pick = el('input', { type: 'checkbox', class: 'pick', value: e.id, 'data-kind': e.kind, 'data-status': e.status, 'aria-label': `select ${e.name}` });
    const row = el('tr', { 'data-id': e.id, 'data-status': e.status });
    if (isLive(e.status)) {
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
    row.append(
      el('td', { class: 'name', 'data-label': 'Name' }, pick, ' ',
        el('a', { href: `#/experiment?id=${e.id}` }, e.name)),
      el('td', { 'data-label': 'Kind' }, e.kind), el('td', { 'data-label': 'Key parameters', class: 'key-params' }, e.key_params_text || '—'), status,
      el('td', { 'data-label': 'Progress' }, bar, count, eta), el('td', { 'data-label': 'Created' }, new Date(e.created_at).toLocaleString()), duration,
      el('td', { 'data-label': 'Estimate' }, fmtDuration(e.estimate?.wall_seconds)),
      el('td', { 'data-label': 'Success' }, fmt(e.mean_success)), el('td', { 'data-label': 'Completed' }, e.completed_share == null ? '—' : `${Math.round(e.completed_share * 100)} %`),
      // the median over every stored trial is computed when the experiment ends
      el('td', { 'data-label': 'Median completion', class: 'median' }, e.median_completion_time != null ? fmtDuration(e.median_completion_time)
        : e.trials_stored && isFinal(e.status) ? 'never' : '—'),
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
    const ids = picked().filter((c) => isFinal(c.dataset.status)).map((c) => c.value);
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
  // a page button at the end of the list is aria-disabled, not disabled: it keeps the focus
  // it had when it was pressed to get there
  const pageButton = (id, label, enabled, to) => el('button', { type: 'button', id, 'aria-disabled': !enabled && 'true',
    onclick: () => { if (enabled) redraw(`#${id}`, { ...p, offset: to }); } }, label);
  const pager = el('div', { class: 'toolbar' }, compare, bulk, csv,
    pageButton('page-previous', '← previous', offset > 0, Math.max(0, offset - PAGE)),
    el('span', {}, `${data.total ? offset + 1 : 0}–${Math.min(offset + PAGE, data.total)} of ${data.total}`),
    pageButton('page-next', 'next →', offset + PAGE < data.total, offset + PAGE));
  if (setView(el('h1', {}, 'Experiments'), toolbar, empty || el('div', { class: 'table-wrap' }, table), pager)) {
    if (focusBack) viewRoot.querySelector(focusBack)?.focus();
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
    onLeave(() => clearInterval(tick));
  } else {
    clearInterval(tick);
  }
}
