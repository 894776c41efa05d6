// #/new?kind=noise&quick=1, #/new?preset=noise:quick, #/new?clone=3: the new-experiment
// form (its fields per kind: forms.js), with the cost estimate as it changes.
import { el, fmtAbout, fmtCorrection, fmtDuration, fmtIfNow, fmtWorkers, getJson, postJson } from './api.js';
import { KINDS, NAME, SEED, fieldProblem, fieldValue } from './forms.js';
import { go, onLeave, params, viewSetter } from './view.js';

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

// GET /kinds, once per page: {kind: {params: params with their defaults, fields: what each takes (its range)}}
let kindsOnce;
function kindDefaults() {
  kindsOnce ||= getJson('/kinds').then((d) => Object.fromEntries(d.kinds.map((k) => [k.name, k]))).catch((e) => { kindsOnce = undefined; throw e; });
  return kindsOnce;
}

export async function newView() {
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
  const fieldDefault = (f) => textOf(f, kinds[kind]?.params?.[f.key]);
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
    field('name', 'Name', name), field(SEED.key, SEED.label, seed, SEED.help));
  for (const f of fields) {
    const attrs = { id: `f-${f.key}`, name: f.key, value: start(f) };
    // a number is text the form checks itself (fieldProblem): an input of type=number
    // would keep "e" of "ten" and give '' for it, which the server took for its default
    if (f.type === 'int' || f.type === 'number') Object.assign(attrs, { inputmode: f.type === 'int' ? 'numeric' : 'decimal', autocomplete: 'off' });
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
    return out;  // the seed's digits are sent as a bare number (api.js toJson)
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
  // what the browser can tell before asking the server: a number field empty or with text
  // that is not a number (never sent: the server would take its default for it), a seed out
  // of 64 bits, or a world override that is not JSON (the server could only say "got a
  // string"); while there is one, neither an estimate nor a submission is asked for
  function localProblems() {
    const details = [];
    for (const f of [NAME, SEED, ...fields]) {
      const why = fieldProblem(f, inputs[f.key].value, kinds[kind]?.fields?.[f.key]);
      if (why) details.push({ pointer: f.key === 'world' || f === SEED || f === NAME ? `/${f.key}` : `/params/${f.key}`, problem: why });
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
      estimate.textContent = `${last.trials.toLocaleString('en')} trials, ${fmtDuration(last.simulated_seconds)} simulated, ${fmtAbout(last.wall_seconds)} on ${fmtWorkers(last.workers)}${fmtCorrection(last)}${fmtIfNow(r)}`;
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
