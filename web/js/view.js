// The router's shared state: the URL's parameters, navigation, and the current view
// (its title, and the event sources and timers to close when it is left).
export const viewRoot = document.getElementById('view');
let cleanup = [];
export function onLeave(f) { cleanup.push(f); }

export function params() {
  const q = location.hash.split('?')[1] || '';
  return Object.fromEntries(new URLSearchParams(q));
}
export function hashOf(route, p = {}) {
  const q = new URLSearchParams(Object.entries(p).filter(([, v]) => v !== '' && v != null)).toString();
  return `#/${route}${q ? `?${q}` : ''}`;
}
export function go(route, p = {}) { location.hash = hashOf(route, p); }

// Each navigation has a token; a view that finishes loading after the user moved on
// (its token is no longer current) must not replace the newer view.
let currentToken = {};
export function newNavigation() { currentToken = {}; }
// The setter's current() says whether its view is still the one shown: a view that opens
// an event source after awaiting must ask, or the source outlives it (its onLeave would
// never run).
export function viewSetter(title) {
  const token = currentToken;
  const set = (...children) => {
    if (token !== currentToken) return false;
    cleanup.forEach((f) => f());
    cleanup = [];
    viewRoot.replaceChildren(...children);
    document.title = `${title} · herdlab`;
    return true;
  };
  set.current = () => token === currentToken;
  return set;
}
