// The new-experiment form: one field list per kind with the defaults of docs/model.md §7 (the published
// study's values), short help, and the reduced values of the "quick" toggle.
const controllers = { key: 'controllers', label: 'Controllers', type: 'strs', value: 'A, P, A+P', quick: 'A, P, A+P',
  help: 'preset (A, P, A+P), stored or evolved names, comma separated' };
const scenarios = { key: 'scenarios', label: 'Scenarios', type: 'strs', value: 'active, passive, combined', quick: 'active, passive, combined',
  help: 'active (all n active), passive, combined (n/2 each)' };
const trials = (v = 100, q = 10) => ({ key: 'trials', label: 'Trials per cell', type: 'int', value: v, quick: q, help: 'independent trials, each from a fresh random start' });
const duration = (v = 1500, q = 300) => ({ key: 'duration', label: 'Duration (s)', type: 'number', value: v, quick: q, help: 'simulated seconds per trial' });

// every kind: overrides of any world parameter (docs/model.md §7), as JSON
const world = { key: 'world', label: 'World overrides', type: 'json', value: '', quick: '',
  help: 'JSON of any world fields to change, e.g. {"sensor_half_angle": 5, "active": {"speed": 1}}; empty: the defaults' };

export const KINDS = {
  evaluation: [
    { key: 'controller', label: 'Controller', type: 'str', value: 'A+P', quick: 'A+P', help: 'a name, or 8 comma-separated values in [-1, 1]' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'active', label: 'Active elements', type: 'int', value: 5, quick: 5, help: 'they flee shepherds' },
    { key: 'passive', label: 'Passive elements', type: 'int', value: 5, quick: 5, help: 'they must be pushed' },
    trials(), duration()],
  generalization: [controllers, scenarios,
    { key: 'shepherds', label: 'Shepherds m', type: 'ints', value: '5, 10, 15, 20, 25', quick: '5, 15', help: 'list' },
    { key: 'elements', label: 'Elements n', type: 'ints', value: '10, 20, 30, 40, 50, 60, 70, 80, 90, 100', quick: '10, 50', help: 'list' },
    trials(100, 5), duration(1500, 300)],
  ratio: [controllers,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', value: 10, quick: 10, help: 'n_a + n_p' },
    { key: 'active_counts', label: 'Active counts n_a', type: 'ints', value: '0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10', quick: '0, 5, 10', help: 'list' },
    trials(), duration()],
  speed: [controllers,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'active', label: 'Active elements', type: 'int', value: 10, quick: 10, help: '' },
    { key: 'passive', label: 'Passive elements', type: 'int', value: 0, quick: 0, help: '' },
    { key: 'active_speeds', label: 'Active speeds', type: 'numbers', value: '0, 0.125, 0.25, 0.5, 1, 2', quick: '0, 0.5, 2', help: 'fractions of a shepherd\'s 12.8 cm/s' },
    trials(), duration()],
  noise: [controllers, scenarios,
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', value: 10, quick: 10, help: '' },
    { key: 'conditions', label: 'Noise conditions', type: 'json', value: '[{"goal": "fp", "element": "fp"}, {"goal": "fp", "element": "fn"}, {"goal": "fn", "element": "fp"}, {"goal": "fn", "element": "fn"}]',
      quick: '[{"goal": "fp", "element": "fp"}, {"goal": "fp", "element": "fn"}, {"goal": "fn", "element": "fp"}, {"goal": "fn", "element": "fn"}]', help: 'which bits are noisy and how: goal and element each fp, fn or none' },
    { key: 'levels', label: 'Noise levels p', type: 'numbers', value: '0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1', quick: '0, 0.5, 1', help: 'both probabilities of a condition equal p' },
    trials(100, 5), duration()],
  sweep: [controllers,
    { key: 'scenarios', label: 'Scenarios', type: 'strs', value: 'combined', quick: 'combined', help: '' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'elements', label: 'Elements n', type: 'int', value: 10, quick: 10, help: '' },
    { key: 'parameters', label: 'Parameters', type: 'json', value: '{"sensor_half_angle": [0, 1, 2.5, 5], "init_region.side": [100, 200, 300]}',
      quick: '{"sensor_half_angle": [0, 2.5]}', help: 'a world field path → its values (a grid)' },
    trials(), duration()],
  evolution: [
    { key: 'scenario', label: 'Scenario', type: 'str', value: 'combined', quick: 'combined', help: 'active, passive or combined (10 elements)' },
    { key: 'shepherds', label: 'Shepherds m', type: 'int', value: 3, quick: 3, help: '' },
    { key: 'generations', label: 'Generations', type: 'int', value: 500, quick: 10, help: 'per run' },
    { key: 'population', label: 'Population λ', type: 'int', value: 20, quick: 10, help: 'CMA-ES candidates per generation' },
    { key: 'sigma0', label: 'σ0', type: 'number', value: 0.72, quick: 0.72, help: 'initial step size (genotype space)' },
    { key: 'trials', label: 'Trials per candidate', type: 'int', value: 20, quick: 3, help: '' },
    { key: 'duration', label: 'Duration (s)', type: 'number', value: 600, quick: 120, help: '' },
    { key: 'runs', label: 'Runs', type: 'int', value: 30, quick: 2, help: 'independent evolutions' },
    { key: 'post_evaluations', label: 'Post-evaluations', type: 'int', value: 100, quick: 10, help: 'fresh trials for each run\'s choice' },
    { key: 'selection', label: 'Selection', type: 'str', value: 'best-ever', quick: 'best-ever', help: 'each run\'s choice: best-ever (published), mean, or reevaluate (its top candidates re-rated)' },
    { key: 'evaluate_every', label: 'Rate the mean every', type: 'int', value: 0, quick: 0, help: 'generations (0: never); draws the learning curve' },
    { key: 'controller_name', label: 'Save as', type: 'str', value: '', quick: '', help: 'name of the final controller (empty: generated)' }],
};
for (const fields of Object.values(KINDS)) fields.push(world);

const split = (s) => String(s).split(',').map((x) => x.trim()).filter((x) => x !== '');

// What is wrong with a field's text that the browser can tell: a number or list element
// that is not a number, or world overrides that are not JSON; '' if nothing.
export function fieldProblem(f, text) {
  const notNumber = (x) => x.trim() !== '' && !Number.isFinite(Number(x));
  switch (f.type) {
    case 'int': case 'number': return notNumber(text) ? `"${text.trim()}" is not a number` : '';
    case 'ints': case 'numbers': {
      const bad = split(text).filter(notNumber);
      return bad.length ? `${bad.map((x) => `"${x}"`).join(', ')} ${bad.length === 1 ? 'is' : 'are'} not a number; give numbers separated by commas` : '';
    }
    case 'json':
      if (text.trim() === '') return '';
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
