// The dashboard's duration format (web/js/api.js) and the form's own checks (forms.js), without a browser.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { fmtAbout, fmtCorrection, fmtDuration, fmtEta, fmtF, fmtIfNow, fmtWorkers } from '../../web/js/api.js';
import { KINDS, SEED, fieldProblem } from '../../web/js/forms.js';

test('durations read as seconds, minutes or hours, and a few milliseconds as under 0.1 s', () => {
  assert.equal(fmtDuration(0.012), 'under 0.1 s');  // not "0.0 s" beside a percentage
  assert.equal(fmtDuration(0), '0.0 s');
  assert.equal(fmtDuration(0.06), '0.1 s');
  assert.equal(fmtDuration(9.94), '9.9 s');
  assert.equal(fmtDuration(42), '42 s');
  assert.equal(fmtDuration(125), '2 min 5 s');
  assert.equal(fmtDuration(7260), '2 h 1 min');
  assert.equal(fmtDuration(null), '—');
  assert.equal(fmtDuration(Infinity), '—');
  assert.equal(fmtDuration(18750 * 3600), '18,750 h 0 min');
  assert.equal(fmtAbout(0.01), 'under 0.1 s');  // not "about under 0.1 s"
  assert.equal(fmtAbout(125), 'about 2 min 5 s');
  assert.equal(fmtWorkers(1), '1 worker');
  assert.equal(fmtWorkers(2), '2 workers');
});

test('the form says what the browser can tell of a field before the server is asked', () => {
  const field = (key) => KINDS.ratio.find((f) => f.key === key);
  assert.equal(fieldProblem(field('trials'), '2.5'), '"2.5" is not a whole number');
  assert.equal(fieldProblem(field('trials'), 'ten'), '"ten" is not a number');
  // empty is not the server's default: it says so
  assert.equal(fieldProblem(field('trials'), ' '), 'is empty: give a whole number');
  assert.equal(fieldProblem(field('duration'), ''), 'is empty: give a number');
  assert.equal(fieldProblem(field('trials'), '12'), '');
  for (const text of ['2.5', '.5', '1e3', '-0.25']) assert.equal(fieldProblem(field('duration'), text), '', text);
  for (const text of ['1e', '0x10', 'Infinity', '1,5']) assert.equal(fieldProblem(field('duration'), text), `"${text}" is not a number`, text);
  assert.match(fieldProblem(field('active_counts'), '0, 1.5'), /^"1.5" is not a whole number; give whole numbers/);
  // a seed: 0 … 2^64 − 1, as digits
  assert.equal(fieldProblem(SEED, '18446744073709551615'), '');
  assert.match(fieldProblem(SEED, '18446744073709551616'), /is not a seed: give a whole number from 0 to 18446744073709551615/);
  assert.match(fieldProblem(SEED, ''), /^is empty: give a whole number/);
  assert.match(fieldProblem(SEED, '-1'), /^"-1" is not a seed/);
  assert.match(fieldProblem(field('active_counts'), '0, 5, x'), /^"x" is not a number/);
  assert.equal(fieldProblem(field('active_counts'), '0, 5, 10'), '');
  assert.match(fieldProblem(field('world'), '{"active": '), /^is not valid JSON/);
  assert.equal(fieldProblem(field('world'), '{"active": {"speed": 1}}'), '');
  assert.equal(fieldProblem(field('world'), ''), '');
});

test('an estimate corrected by finished runs says by how much and from how many', () => {
  assert.equal(fmtCorrection({ wall_seconds: 3, correction: 1.0834, correction_from: 3 }), ' (×1.08 from 3 finished runs here)');
  assert.equal(fmtCorrection({ correction: 0.9, correction_from: 1 }), ' (×0.90 from 1 finished run here)');
  // none yet, or an estimate stored before corrections: nothing
  assert.equal(fmtCorrection({ correction: 1, correction_from: 0 }), '');
  assert.equal(fmtCorrection({ wall_seconds: 3 }), '');
  assert.equal(fmtCorrection(null), '');
});

test('a queued ETA names the work ahead, and a dry run says when it would be done if submitted now', () => {
  assert.equal(fmtEta({ eta_seconds: 125 }), '2 min 5 s left');
  assert.equal(fmtEta({ eta_seconds: 125, eta_counts_work_ahead: true, ahead: 4 }), '≈ 2 min 5 s, after the 4 ahead');
  assert.equal(fmtEta({ eta_seconds: 125, eta_counts_work_ahead: true, ahead: null }), '≈ 2 min 5 s, after the work ahead');
  assert.equal(fmtEta({ eta_seconds: 125, eta_counts_work_ahead: true, ahead: 1 }), '≈ 2 min 5 s, after the one ahead');
  assert.equal(fmtEta({ eta_seconds: 125, eta_counts_work_ahead: true, ahead: 0 }), '≈ 2 min 5 s');
  assert.equal(fmtEta({ eta_seconds: 125, eta_counts_work_ahead: true, ahead: 12000 }), '≈ 2 min 5 s, after the 12,000 ahead');
  assert.equal(fmtEta({ eta_seconds: null }), '');
  const pool = (pace) => ({ pace, pace_from: 1, slower_than_calibrated: pace > 1.25 });
  assert.equal(fmtIfNow({ if_submitted_now: { eta_seconds: 300, ahead: 3 }, pool: pool(1) }), '; submitted now, done in ≈ 5 min 0 s, with the 3 on the pool before it');
  assert.equal(fmtIfNow({ if_submitted_now: { eta_seconds: 300, ahead: 1 }, pool: pool(1) }), '; submitted now, done in ≈ 5 min 0 s, with the one on the pool before it');
  // nothing ahead: said only when the machine is slower than calibrated
  assert.equal(fmtIfNow({ if_submitted_now: { eta_seconds: 20, ahead: 0 }, pool: pool(1.1) }), '');
  assert.equal(fmtIfNow({ if_submitted_now: { eta_seconds: 20, ahead: 0 }, pool: pool(2) }), "; ≈ 20 s at this machine's pace now (2.0× slower than calibrated)");
  // a queue longer than the server plays out: how many, without a time
  assert.equal(fmtIfNow({ if_submitted_now: { eta_seconds: null, ahead: 100009 }, pool: pool(1) }), '; submitted now, with the 100,009 on the pool before it');
  assert.equal(fmtIfNow({}), '');
});

test('a fitness reads in four digits, a large one as 1.38e6', () => {
  assert.equal(fmtF(0.012345), '0.01235');
  assert.equal(fmtF(1234.5), '1235');  // (toPrecision rounds half to even in binary: 1234.5 is exact, so up)
  assert.equal(fmtF(1382345), '1.38e6');
  assert.equal(fmtF(2.5e-7), '2.50e-7');
});
