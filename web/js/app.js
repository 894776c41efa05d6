// The herdlab dashboard: a hash router over five views. The URL holds each view's state
// (#/experiments?kind=ratio&sort=name&order=asc, #/experiment?id=3&cell=2,
// #/new?kind=noise&quick=1, #/new?preset=noise:quick, #/new?clone=3,
// #/replay?experiment=3&cell=2&trial=7, #/compare?ids=3,5), so every view has a permalink.
// Each view is a module of its own: list.js, experiment.js, new.js, replay_view.js, compare.js.
import { el } from './api.js';
import { compareView } from './compare.js';
import { experimentView } from './experiment.js';
import { experimentsView } from './list.js';
import { newView } from './new.js';
import { replayView } from './replay_view.js';
import { newNavigation, viewRoot, viewSetter } from './view.js';

const ROUTES = { experiments: experimentsView, experiment: experimentView, new: newView, replay: replayView, compare: compareView };

async function route() {
  newNavigation();
  document.getElementById('notice')?.remove();  // the last view's problem
  const setView = viewSetter('Error');
  const name = (location.hash.slice(2).split('?')[0]) || 'experiments';
  const viewFn = ROUTES[name] || experimentsView;
  // the nav says where we are
  for (const a of document.querySelectorAll('nav a')) {
    if (a.getAttribute('href') === `#/${name}` || (name === 'experiment' && a.getAttribute('href') === '#/experiments')) a.setAttribute('aria-current', 'page');
    else a.removeAttribute('aria-current');
  }
  try {
    await viewFn(route);
  } catch (err) {
    setView(el('h1', {}, 'Something went wrong'), el('p', { class: 'problem' }, err.message));
  }
}
// the skip link moves the focus to the view (its href would be a route: #view)
document.getElementById('skip').addEventListener('click', (e) => { e.preventDefault(); viewRoot.focus(); });
window.addEventListener('hashchange', route);
route();
