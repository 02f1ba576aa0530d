// The index: one card per activity, each with its apparatus drawn from the first frame
// of a short run (the same drawing code as the activity page's animation).
'use strict';

(async function () {
  const status = document.getElementById('status');
  const cards = document.getElementById('cards');
  let list;
  try {
    list = await dyn.fetchJson('/api/activities');
  } catch (e) {
    status.textContent = 'Could not load the activities: ' + e.message;
    status.className = 'status error';
    document.body.dataset.state = 'error';
    return;
  }
  status.textContent = '';
  status.className = 'status';
  // The activities with a worksheet get a link to it (a failure only hides the links).
  const sheets = await dyn.fetchJson('/api/worksheets').catch(() => []);
  const drawn = list.map(async (a) => {
    const canvas = dyn.el('canvas', { class: 'thumb', role: 'img', 'aria-label': `diagram of ${a.title}` });
    const card = dyn.el('li', { class: 'card activity-card', 'data-id': a.id },
      dyn.el('a', { href: `/activities/${a.id}` },
        canvas,
        dyn.el('h2', { text: a.title }),
        dyn.el('p', { text: a.summary }),
        dyn.el('code', { text: a.id })));
    if (sheets.some((w) => w.activity === a.id)) {
      card.append(dyn.el('p', { class: 'card-links' },
        dyn.el('a', { class: 'worksheet-link', href: `/activities/${a.id}/worksheet`, text: 'Worksheet →' })));
    }
    cards.append(card);
    try {
      const run = await dyn.fetchJson(`/api/activities/${a.id}/run`, {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify({ samples: 2 }),
      });
      dyn.scene.render(canvas, run.scene, 0, { trail: false, clock: false });
    } catch (e) {
      canvas.replaceWith(dyn.el('p', { class: 'thumb-missing', text: 'diagram unavailable' }));
    }
  });
  await Promise.all(drawn);
  document.body.dataset.state = 'ready';
})();
