// #/replay?controller=A%2BP&seed=1…, #/replay?experiment=3&cell=2&trial=7: a trial on a
// canvas (replay.js), run from the form or a stored trial replayed in its own world.
import { csvHref, el, fmt, getJson, postJson, problemText } from './api.js';
import { Replay } from './replay.js';
import { hashOf, onLeave, params, viewSetter } from './view.js';

export async function replayView() {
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
