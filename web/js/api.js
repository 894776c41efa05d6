// The REST API of herdlab serve (schema/openapi.json), as small promise helpers.
//
// Seeds are 64-bit: every "seed" number in an answer is kept as its decimal text (a JS
// number is exact only up to 2^53), and a seed of digits is sent back as a bare JSON number.
export function parseJson(text) {
  // `"seed":` only matches a key: inside a JSON string its quotes are escaped (\")
  return JSON.parse(text.replace(/"seed":\s*(\d+)/g, '"seed":"$1"'));
}
export function toJson(data) {
  return JSON.stringify(data).replace(/"seed":"(\d+)"/g, '"seed":$1');
}

// An experiment's statuses (jobs' Status): a live one may still change, a final one never
// will (it can be deleted, and a failed or cancelled one resumed).
export const LIVE_STATUSES = ['queued', 'running'];
export const FINAL_STATUSES = ['done', 'failed', 'cancelled'];
export const STATUSES = [...LIVE_STATUSES, ...FINAL_STATUSES];
export const isLive = (status) => LIVE_STATUSES.includes(status);
export const isFinal = (status) => FINAL_STATUSES.includes(status);

async function answer(r) {
  const text = await r.text();
  let body = {};
  try { body = text ? parseJson(text) : {}; } catch { body = { error: { message: text.slice(0, 200) } }; }
  if (!r.ok) throw Object.assign(new Error(body.error?.message || r.statusText), { status: r.status, body });
  return body;
}

export async function getJson(path) {
  return answer(await fetch(path));
}

// The stored trials of an experiment (of one cell, or run, if `cell` is given), page after
// page (the server answers at most 10,000 at a time); at most `max` of them, `more` when
// there are others.
export async function getTrials(id, { cell = null, max = 200000 } = {}) {
  const trials = [];
  let cursor = null;
  do {
    const q = new URLSearchParams({ limit: String(Math.min(10000, max - trials.length)) });
    if (cell != null) q.set('cell', cell);
    if (cursor) q.set('cursor', cursor);
    const page = await getJson(`/experiments/${id}/trials?${q}`);
    trials.push(...page.trials);
    cursor = page.next_cursor;
  } while (cursor && trials.length < max);
  return { trials, more: Boolean(cursor) };
}

// A server started with a token (herdlab serve --token-file) takes changes only with it.
// The user gives it once, when a change is first refused (401); it is kept in this tab's
// session storage, never in the page's address or in local storage.
const TOKEN_KEY = 'herdlab-token';

function askToken(refused) {
  return new Promise((resolve) => {
    const input = el('input', { type: 'password', id: 'token-input', autocomplete: 'off', required: '' });
    const form = el('form', { method: 'dialog' },
      el('h2', { id: 'token-title' }, 'This server needs its token'),
      el('p', {}, refused ? 'That token was not accepted. ' : '',
        'Changes (submit, cancel, resume, delete) need the token the server was started with. It is kept in this tab only.'),
      el('label', { for: 'token-input' }, 'Token '), input,
      el('div', { class: 'toolbar' }, el('button', { value: 'ok', id: 'token-ok' }, 'Use it'),
        el('button', { value: 'cancel', type: 'button', id: 'token-cancel', onclick: () => dialog.close('cancel') }, 'Cancel')));
    const dialog = el('dialog', { id: 'token-dialog', 'aria-labelledby': 'token-title' }, form);
    dialog.addEventListener('close', () => {
      const token = dialog.returnValue === 'ok' ? input.value.trim() : '';
      dialog.remove();
      resolve(token || null);
    });
    document.body.append(dialog);
    dialog.showModal();
  });
}

// Every change is JSON (the server refuses others: an HTML form cannot send it), with the
// token when there is one; a 401 asks for it (twice at most) and tries again.
async function change(method, path, body) {
  for (let asked = 0; ; asked++) {
    const token = sessionStorage.getItem(TOKEN_KEY);
    const headers = { 'Content-Type': 'application/json', ...(token ? { Authorization: `Bearer ${token}` } : {}) };
    const r = await fetch(path, { method, headers, body });
    if (r.status !== 401 || asked === 2) return r;
    const given = await askToken(Boolean(token));
    if (!given) return r;  // the user gave none: the 401 is the answer
    sessionStorage.setItem(TOKEN_KEY, given);
  }
}

export async function postJson(path, data) {
  return answer(await change('POST', path, toJson(data)));
}

// PATCH /experiments/{id} {name, tags, notes}: labels an experiment, answered with it
export async function patchJson(path, data) {
  return answer(await change('PATCH', path, toJson(data)));
}

export async function del(path) {
  const r = await change('DELETE', path);
  if (!r.ok) await answer(r);
}

// An action's failure, said at the top of the page (role=alert) when its view has no place
// of its own for it.
export function reportProblem(err) {
  let box = document.getElementById('notice');
  if (!box) {
    box = el('div', { id: 'notice', class: 'problem', role: 'alert' });
    document.querySelector('main')?.before(box);
  }
  box.textContent = err.status === 401 ? `Refused: ${err.message}` : problemText(err);
}

// A problem list from an error answer, as one line.
export function problemText(err) {
  return (err.body?.error?.details || []).map((d) => `${d.pointer}: ${d.problem}`).join('; ') || err.message;
}

// Plotly (1.5 MB) is loaded only when a view draws, so the list never waits for it.
let plotlyLoading = null;
export function plotly() {
  if (window.Plotly) return Promise.resolve(window.Plotly);
  if (!plotlyLoading) {
    plotlyLoading = new Promise((resolve, reject) => {
      const s = document.createElement('script');
      s.src = '/vendor/plotly.min.js';
      s.onload = () => resolve(window.Plotly);
      s.onerror = () => { plotlyLoading = null; reject(new Error('the plotting library did not load')); };
      document.head.append(s);
    });
  }
  return plotlyLoading;
}

export function fmtDuration(s) {
  if (s == null || !isFinite(s)) return '—';
  if (s > 0 && s < 0.05) return 'under 0.1 s';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600).toLocaleString('en')} h ${Math.round((s % 3600) / 60)} min`;
}

// A fitness F in a narrow column: four significant digits, a large or small one in three
// as 1.38e6 (not 1.382e+6)
export function fmtF(f) {
  const p = f.toPrecision(4);
  return p.includes('e') ? f.toExponential(2).replace('e+', 'e') : p;
}

// ", after the 4 ahead", ", after the one ahead", nothing when none is ahead, and ", after
// the work ahead" when how many is not known
const aheadText = (n) => (n > 1 ? `, after the ${n.toLocaleString('en')} ahead` : n === 1 ? ', after the one ahead' : n === 0 ? '' : ', after the work ahead');

// A live experiment's time left: "3 min 5 s left"; a queued one's ETA counts the work that
// runs and waits ahead of it on the pool (eta_counts_work_ahead): "≈ 4 min 10 s, after the
// 4 ahead" (the server's `ahead`: how many run or wait before it in the pool's order)
export function fmtEta(progress) {
  if (!progress?.eta_seconds) return '';
  if (!progress.eta_counts_work_ahead) return `${fmtDuration(progress.eta_seconds)} left`;
  return `≈ ${fmtDuration(progress.eta_seconds)}${aheadText(progress.ahead)}`;
}

// a dry run's "if submitted now": behind the work on the pool, or at its pace when that is
// slower than calibrated; '' when it would start at once on a pool as calibrated
export function fmtIfNow(r) {
  const now = r.if_submitted_now;
  if (!now) return '';
  // (it may start at once beside what runs, or wait: "on the pool before it" is both)
  const before = now.ahead === 1 ? 'the one' : `the ${now.ahead.toLocaleString('en')}`;
  if (now.ahead > 0) return `; submitted now${now.eta_seconds == null ? '' : `, done in ≈ ${fmtDuration(now.eta_seconds)}`}, with ${before} on the pool before it`;
  if (r.pool?.slower_than_calibrated) return `; ≈ ${fmtDuration(now.eta_seconds)} at this machine's pace now (${r.pool.pace.toFixed(1)}× slower than calibrated)`;
  return '';
}

// What the pool's pace says when this machine is slower than its calibration (GET
// /experiments' pool: wall seconds per estimated second), or ''
export function fmtPace(pool) {
  if (!pool?.slower_than_calibrated || !(pool.pace > 0)) return '';
  return `This machine runs ${pool.pace.toFixed(1)}× slower than calibrated: times follow what it gets now.`;
}

// "about 3 min 5 s", but "under 0.1 s" as it is
export const fmtAbout = (s) => { const d = fmtDuration(s); return d.startsWith('under') ? d : `about ${d}`; };
// "on 1 worker", "on 2 workers"
export const fmtWorkers = (n) => `${n} worker${n === 1 ? '' : 's'}`;

// what an estimate's correction from this machine's finished experiments says, or ''
// when it has none (jobs/running/cost_model.h: CostCorrection)
export function fmtCorrection(est) {
  if (!est || !(est.correction_from > 0) || !isFinite(est.correction)) return '';
  const runs = est.correction_from === 1 ? '1 finished run' : `${est.correction_from} finished runs`;
  return ` (×${est.correction.toFixed(2)} from ${runs} here)`;
}

// seconds an experiment has run: from its start to its end, or to now while it runs
export function runSeconds(e, now = Date.now()) {
  if (!e.started_at) return null;
  return ((e.finished_at ? Date.parse(e.finished_at) : now) - Date.parse(e.started_at)) / 1000;
}

export function fmt(x, digits = 3) {
  return x == null ? '—' : typeof x === 'number' ? (Number.isInteger(x) ? String(x) : x.toFixed(digits)) : String(x);
}

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) if (c != null) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}

// A CSV file of rows (arrays) for a download link.
export function csvHref(rows) {
  const cell = (v) => { const s = v == null ? '' : String(v); return /[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s; };
  return URL.createObjectURL(new Blob([rows.map((r) => r.map(cell).join(',')).join('\n') + '\n'], { type: 'text/csv' }));
}
