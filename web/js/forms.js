// The new-experiment form: one field list per kind, with short help and the reduced values
// of the "quick" toggle. The defaults (the published study's values) are the server's
// (GET /kinds): a field starts with what the kind's spec resolves to.
const controllers = { key: 'controllers', label: 'Controllers', type: 'strs', quick: 'A, P, A+P',
  help: 'preset (A, P, A+P), stored or evolved names, comma separated' };
const scenarios = { key: 'scenarios', label: 'Scenarios', type: 'strs', quick: 'active, passive, combined',
  help: 'active (all n active), passive, combined (n/2 each)' };
const trials = (q = 10) => ({ key: 'trials', label: 'Trials per cell', type: 'int', quick: q, help: 'independent trials, each from a fresh random start' });
const duration = (q = 300) => ({ key: 'duration', label: 'Duration (s)', type: 'number', quick: q, help: 'simulated seconds per trial' });

// every kind: overrides of any world parameter (docs/model.md §7), as JSON
const world = { key: 'world', label: 'World overrides', type: 'json', quick: '',
  help: 'JSON of any world fields to change, e.g. {"sensor_half_angle": 5, "active": {"speed": 1}}; empty: the defaults' };

export const KINDS = {
  evaluation: [
    { key: 'controller', label: 'Controller', type: 'str', quick: 'A+P', help: 'a name, or 8 comma-separated values in [-1, 1]' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'active', label: 'Active elements', type: 'int', quick: 5, help: 'they flee shepherds' },
    { key: 'passive', label: 'Passive elements', type: 'int', quick: 5, help: 'they must be pushed' },
    trials(), duration()],
  generalization: [controllers, scenarios,
    { key: 'shepherds', label: 'Shepherds m', type: 'ints', quick: '5, 15', help: 'list' },
    { key: 'elements', label: 'Elements n', type: 'ints', quick: '10, 50', help: 'list' },
    trials(5), duration(300)],
  ratio: [controllers,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', quick: 10, help: 'n_a + n_p' },
    { key: 'active_counts', label: 'Active counts n_a', type: 'ints', quick: '0, 5, 10', help: 'list' },
    trials(), duration()],
  speed: [controllers,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'active', label: 'Active elements', type: 'int', quick: 10, help: '' },
    { key: 'passive', label: 'Passive elements', type: 'int', quick: 0, help: '' },
    { key: 'active_speeds', label: 'Active speeds', type: 'numbers', quick: '0, 0.5, 2', help: 'fractions of a shepherd\'s 12.8 cm/s' },
    trials(), duration()],
  noise: [controllers, scenarios,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', quick: 10, help: '' },
    { key: 'conditions', label: 'Noise conditions', type: 'json',
      quick: '[{"goal": "fp", "element": "fp"}, {"goal": "fp", "element": "fn"}, {"goal": "fn", "element": "fp"}, {"goal": "fn", "element": "fn"}]', help: 'which bits are noisy and how: goal and element each fp, fn or none' },
    { key: 'levels', label: 'Noise levels p', type: 'numbers', quick: '0, 0.5, 1', help: 'both probabilities of a condition equal p' },
    trials(5), duration()],
  sweep: [controllers,
    { key: 'scenarios', label: 'Scenarios', type: 'strs', quick: 'combined', help: '' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', quick: 10, help: '' },
    { key: 'parameters', label: 'Parameters', type: 'json',
      quick: '{"sensor_half_angle": [0, 2.5]}', help: 'a world field path → its values (a grid)' },
    trials(), duration()],
  evolution: [
    { key: 'scenario', label: 'Scenario', type: 'str', quick: 'combined', help: 'active, passive or combined (10 elements)' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', quick: 3, help: '' },
    { key: 'generations', label: 'Generations', type: 'int', quick: 10, help: 'per run' },
    { key: 'population', label: 'Population λ', type: 'int', quick: 10, help: 'CMA-ES candidates per generation' },
    { key: 'sigma0', label: 'σ0', type: 'number', quick: 0.72, help: 'initial step size (genotype space)' },
    { key: 'trials', label: 'Trials per candidate', type: 'int', quick: 3, help: '' },
    { key: 'duration', label: 'Duration (s)', type: 'number', quick: 120, help: '' },
    { key: 'runs', label: 'Runs', type: 'int', quick: 2, help: 'independent evolutions' },
    { key: 'post_evaluations', label: 'Post-evaluations', type: 'int', quick: 10, help: 'fresh trials for each run\'s choice' },
    { key: 'selection', label: 'Selection', type: 'str', quick: 'best-ever', help: 'each run\'s choice: best-ever (published), mean, or reevaluate (its top candidates re-rated)' },
    { key: 'evaluate_every', label: 'Rate the mean every', type: 'int', quick: 0, help: 'generations (0: never); draws the learning curve' },
    { key: 'controller_name', label: 'Save as', type: 'str', quick: '', help: 'name of the final controller (empty: generated)' }],
};
for (const fields of Object.values(KINDS)) fields.push(world);

const split = (s) => String(s).split(',').map((x) => x.trim()).filter((x) => x !== '');

// The seed: 64 bits, so text of digits (a JS number is exact only up to 2^53).
// The name: the server refuses an empty one
export const NAME = { key: 'name', label: 'Name', type: 'name' };
export const SEED = { key: 'seed', label: 'Seed', type: 'seed', help: 'the experiment seed, 0 … 18446744073709551615; every trial seed derives from it' };
const MAX_SEED = 2n ** 64n - 1n;

// a number as typed: digits with an optional sign, point and exponent (not "0x10", "1e",
// "Infinity" or "", which Number() would take or make 0); a whole one has digits only
const NUMBER = /^[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?$/i;
const WHOLE = /^[-+]?\d+$/;
// what is wrong with one number's text, or ''
function numberProblem(x, whole) {
  if (!NUMBER.test(x)) return `"${x}" is not a number`;
  return whole && !WHOLE.test(x) ? `"${x}" is not a whole number` : '';
}

// what is wrong with a number outside the range a field takes (GET /kinds: its minimum and
// maximum, in the server's words), or ''
function rangeProblem(x, range, whole) {
  const v = Number(x), lo = range?.minimum, hi = range?.maximum;
  if ((lo == null || v >= lo) && (hi == null || v <= hi)) return '';
  const what = whole ? 'an integer' : 'a number';
  if (lo != null && hi != null) return `must be ${what} in [${lo}, ${hi}], got ${x}`;
  return lo != null ? `must be at least ${lo}, got ${x}` : `must be at most ${hi}, got ${x}`;
}

// What is wrong with a field's text that the browser can tell: a number field empty, or
// with text that is not a number (or not a whole one where it must be) or outside the
// range the server gives for it (`schema`: the field's entry of GET /kinds' fields), a list
// element of that kind, a seed that is not 0 … 2^64 − 1, or world overrides that are not
// JSON; '' if nothing. A number field is never left to the server's default: it says so instead.
export function fieldProblem(f, text, schema = null) {
  const t = text.trim();
  switch (f.type) {
    case 'int': case 'number':
      return t === '' ? `is empty: give a${f.type === 'int' ? ' whole' : ''} number`
        : numberProblem(t, f.type === 'int') || rangeProblem(t, schema, f.type === 'int');
    case 'ints': case 'numbers': {
      const bad = split(text).map((x) => numberProblem(x, f.type === 'ints')).filter(Boolean);
      if (bad.length) return `${bad.join(', ')}; give ${f.type === 'ints' ? 'whole ' : ''}numbers separated by commas`;
      return split(text).map((x) => rangeProblem(x, schema?.items, f.type === 'ints')).filter(Boolean).join('; ');
    }
    case 'seed':
      return /^\d+$/.test(t) && BigInt(t) <= MAX_SEED ? '' : `${t === '' ? 'is empty' : `"${t}" is not a seed`}: give a whole number from 0 to ${MAX_SEED}`;
    case 'name':
      return t === '' ? 'must not be empty or only spaces' : '';
    case 'json':
      if (t === '') return '';
      try { JSON.parse(text); return ''; } catch (e) { return `is not valid JSON (${e.message}); e.g. {"active": {"speed": 1}}`; }
    default: return '';
  }
}

// A field's text as the JSON value the API expects (NaN and the like are left for the
// server to reject, with its message next to the field).
export function fieldValue(f, text) {
  switch (f.type) {
    case 'int': case 'number': return text.trim() === '' ? undefined : Number(text);
    case 'ints': case 'numbers': return split(text).map(Number);
    case 'strs': return split(text).map((c) => (/^[-\d.]+(;[-\d.]+){7}$/.test(c) ? c.split(';').map(Number) : c));
    case 'json': if (text.trim() === '') return undefined; try { return JSON.parse(text); } catch { return text; }
    default: {
      if (f.key === 'controller' && text.includes(',')) return split(text).map(Number);
      return text.trim() === '' ? undefined : text.trim();
    }
  }
}
