// The REST API of herdlab serve (schema/openapi.json), as small promise helpers.
export async function getJson(path) {
  const r = await fetch(path);
  const body = await r.json();
  if (!r.ok) throw Object.assign(new Error(body.error?.message || r.statusText), { status: r.status, body });
  return body;
}

export async function postJson(path, data) {
  const r = await fetch(path, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(data) });
  const text = await r.text();
  const body = text ? JSON.parse(text) : {};
  if (!r.ok) throw Object.assign(new Error(body.error?.message || r.statusText), { status: r.status, body });
  return body;
}

export async function del(path) {
  // every change is JSON (the server refuses others: an HTML form cannot send it)
  const r = await fetch(path, { method: 'DELETE', headers: { 'Content-Type': 'application/json' } });
  if (!r.ok) throw new Error((await r.json()).error?.message || r.statusText);
}

export function fmtDuration(s) {
  if (s == null || !isFinite(s)) return '—';
  if (s < 60) return `${s.toFixed(s < 10 ? 1 : 0)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}

export function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}
