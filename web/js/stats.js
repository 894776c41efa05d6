// The statistics the dashboard works out itself, from what the server gives: the Wilson
// interval of a mean success (as jobs/src/stats/compare_stats.cpp wilsonInterval does for
// GET /compare), Newcombe's interval of a difference of two such means, a distribution-free
// interval of a median from the order statistics, and survival steps of completion times.

const Z95 = 1.959963984540054;

// Wilson score interval of a mean success p (a fraction in [0, 1]) over n trials, clamped
// to [0, 1]; [0, 1] without trials
export function wilson(p, n, z = Z95) {
  if (!(n > 0) || p == null) return [0, 1];
  const z2 = z * z, denom = 1 + z2 / n;
  const centre = (p + z2 / (2 * n)) / denom;
  const half = (z / denom) * Math.sqrt(Math.max(0, (p * (1 - p)) / n + z2 / (4 * n * n)));
  return [Math.max(0, centre - half), Math.min(1, centre + half)];
}

// Newcombe's hybrid score interval of b − a from each side's mean and Wilson interval
// (Newcombe 1998, method 10), within [−1, 1]
export function newcombe(a, ciA, b, ciB) {
  const d = b - a;
  const lo = d - Math.sqrt((b - ciB[0]) ** 2 + (ciA[1] - a) ** 2);
  const hi = d + Math.sqrt((ciB[1] - b) ** 2 + (a - ciA[0]) ** 2);
  return [Math.max(-1, lo), Math.min(1, hi)];
}

// The median of completion times (null: never completed, later than every time) with a
// 95 % distribution-free interval: the order statistics x(k) and x(n−k+1) with k the
// largest rank such that P(Binomial(n, ½) < k) ≤ 2.5 %. `null` for "never"; an end is
// undefined when there are too few trials (n < 6) for a 95 % interval.
export function medianInterval(times) {
  const n = times.length;
  if (!n) return null;
  const xs = times.map((t) => (t == null ? Infinity : t)).sort((x, y) => x - y);
  const at = (i) => (xs[i] === Infinity ? null : xs[i]);
  const median = n % 2 ? xs[(n - 1) / 2] : (xs[n / 2 - 1] + xs[n / 2]) / 2;
  // P(X < k) for X ~ Binomial(n, 1/2), in logs so that large n do not overflow
  let logC = 0, below = 0, k = 0;
  for (let j = 0; j < n; j++) {
    const pj = Math.exp(logC - n * Math.LN2);
    if (below + pj > 0.025) break;
    below += pj;
    k = j + 1;
    logC += Math.log((n - j) / (j + 1));
  }
  return { median: median === Infinity || Number.isNaN(median) ? null : median, n,
    ci: k >= 1 ? [at(k - 1), at(n - k)] : undefined };
}

// The share of trials not yet complete against time, from 1 down: a step at each
// completion time, and the trials that never completed censored at `duration` (the end
// point). {x, y, never, n} for a Plotly line with shape 'hv'.
export function survival(times, duration) {
  const done = times.filter((t) => t != null).sort((a, b) => a - b);
  const n = times.length;
  const x = [0], y = [1];
  done.forEach((t, i) => { x.push(t); y.push((n - i - 1) / n); });
  const end = Math.max(duration || 0, done.at(-1) ?? 0);
  x.push(end); y.push((n - done.length) / n);
  return { x, y, never: n - done.length, n, end };
}

// values in numeric order where both are numbers (speeds 0, 0.125, 0.25, 0.5, 1, 2), else as text
export function compareValues(a, b) {
  if (typeof a === 'number' && typeof b === 'number') return a - b;
  if (a == null || b == null) return (a == null) - (b == null);
  return String(a).localeCompare(String(b), 'en', { numeric: true });
}

// cells ordered by their variables, each compared in numeric order, in the order of `keys`
export function byVars(keys) {
  return (p, q) => {
    for (const k of keys) {
      const d = compareValues(p.vars[k], q.vars[k]);
      if (d) return d;
    }
    return 0;
  };
}
