// `/class/assignments/{id}/live` (templates/staff-live.html): the instructor's live view.
//
// GET /api/assignments/{id}/live (a WebSocket) sends the whole view (`live`) and then
// every change of every team's room (`event`). Presence, drafts, notes and parameter
// changes are applied here as they come; a submission, a hand or new roles ask the
// server for the whole view again (`refresh`, at most twice a second), since a
// question's state is the server's to compute (src/live.rs of the classroom crate). A
// question being worked on with nothing new for `stuck_after_ms` shows as stuck too.
// The histograms come from the gradebook (GET /api/assignments/{id}/gradebook), asked
// for again after submissions. Hands are answered, messages sent and roles given through
// the REST routes (the roles editor sits outside the grid, which is redrawn on every
// event; a hint being typed survives the redraw).
'use strict';

(function () {
  const $ = (id) => document.getElementById(id);
  const el = (tag, attrs, ...kids) => dyn.el(tag, attrs, ...kids);
  const id = location.pathname.split('/').filter(Boolean)[2]; // class, assignments, ID, live
  const st = { view: null, socket: null, refreshTimer: null, bookTimer: null, retry: 1000, book: null };

  function setStatus(kind, text) {
    const s = $('status');
    s.className = `status ${kind}`;
    s.textContent = text;
    document.body.dataset.state = kind === 'error' ? 'error' : kind === 'loading' ? 'loading' : 'ready';
  }

  const n = (k, word) => `${k} ${word}${k === 1 ? '' : 's'}`;
  const ago = (ms) => {
    const s = Math.max(0, Math.round((Date.now() - ms) / 1000));
    return s < 60 ? `${s} s ago` : s < 3600 ? `${Math.round(s / 60)} min ago` : `${Math.round(s / 3600)} h ago`;
  };

  /** A question's state as shown: the server's, or stuck when worked on with nothing new. */
  function stateOf(q) {
    if (q.state === 'working' && q.last_at && Date.now() - q.last_at > st.view.stuck_after_ms) return 'stuck';
    return q.state;
  }

  // ---- drawing -------------------------------------------------------------------------------

  function showHands() {
    const list = $('hands');
    list.textContent = '';
    const hands = [];
    for (const t of st.view.teams) for (const h of t.hands) hands.push({ t, h });
    hands.sort((a, b) => a.h.raised_at - b.h.raised_at);
    for (const { t, h } of hands) {
      const button = el('button', { type: 'button', class: 'small', id: `answer-hand-${t.team_id}`, text: 'Answered' });
      button.addEventListener('click', async () => {
        button.disabled = true;
        try {
          await dynClass.api('POST', `/api/teams/${t.team_id}/hand/lower`, {});
        } catch (e) {
          button.disabled = false;
          setStatus('error', 'Not lowered: ' + e.message);
        }
      });
      list.append(el('li', { class: 'hand', 'data-team': t.name },
        el('strong', { text: t.name }), ` — ${h.by.name}${h.question ? ` on ${h.question}` : ''}, ${ago(h.raised_at)} `, button));
    }
    $('hands-count').textContent = String(hands.length);
    $('no-hands').hidden = hands.length > 0;
  }

  /** One member does most of the team's work: the participation cell says so. */
  function lopsided(work) {
    const total = (m) => m.runs + m.drafts + m.notes + m.submissions;
    const sum = work.reduce((s, m) => s + total(m), 0);
    if (sum < 6 || work.length < 2) return null;
    const top = work.reduce((a, b) => (total(a) >= total(b) ? a : b));
    return total(top) / sum > 0.7 ? top.name : null;
  }

  /** The roles editor of one team (outside the grid, which is redrawn on every event). */
  function editRoles(teamId) {
    const t = st.view.teams.find((x) => x.team_id === teamId);
    if (!t || !st.view.roles) return;
    const names = st.view.roles.names;
    $('roles-team').textContent = t.name;
    const table = $('roles-table');
    table.textContent = '';
    table.append(el('tr', {}, el('th', { text: 'member' }), ...names.map((n) => el('th', { text: n }))));
    for (const m of t.roles.members) {
      table.append(el('tr', { 'data-student': String(m.student_id) }, el('th', { scope: 'row', text: m.name }),
        ...names.map((n) => el('td', {}, el('input', {
          type: 'checkbox', value: n, id: `role-${m.student_id}-${n}`, 'aria-label': `${m.name}: ${n}`,
          ...(m.roles.includes(n) ? { checked: true } : {}),
        })))));
    }
    $('roles-msg').textContent = '';
    $('roles-panel').dataset.team = String(teamId);
    $('roles-panel').hidden = false;
    $('roles-panel').scrollIntoView({ block: 'nearest' });
  }

  async function giveRoles(ev) {
    ev.preventDefault();
    const teamId = Number($('roles-panel').dataset.team);
    const roles = {};
    for (const row of $('roles-table').querySelectorAll('tr[data-student]')) {
      roles[row.dataset.student] = [...row.querySelectorAll('input:checked')].map((i) => i.value);
    }
    $('roles-give').disabled = true;
    try {
      await dynClass.api('PUT', `/api/teams/${teamId}/roles`, { roles });
      $('roles-msg').className = 'msg ok';
      $('roles-msg').textContent = 'Given: the team sees its new roles.';
    } catch (e) {
      $('roles-msg').className = 'msg error';
      $('roles-msg').textContent = 'Not given: ' + e.message;
    } finally {
      $('roles-give').disabled = false;
    }
  }

  function showGrid() {
    // What the instructor is typing in a hint box survives the redraw.
    const typed = {};
    document.querySelectorAll('#grid input[id^="msg-"]').forEach((i) => { if (i.value) typed[i.id] = i.value; });
    const focused = document.activeElement && document.activeElement.id;
    showGridNow();
    for (const [k, val] of Object.entries(typed)) if ($(k)) $(k).value = val;
    if (focused && focused.startsWith('msg-') && $(focused)) $(focused).focus();
  }

  function showGridNow() {
    const v = st.view;
    const head = $('grid').querySelector('thead');
    head.textContent = '';
    const hr = el('tr', {}, el('th', { scope: 'col', text: 'team' }));
    for (const q of v.questions) hr.append(el('th', { scope: 'col', class: 'q', text: q }));
    head.append(hr);
    const body = $('grid').querySelector('tbody');
    body.textContent = '';
    for (const t of v.teams) {
      const here = new Map();
      for (const p of t.present) if (p.who.kind === 'student') here.set(p.who.id, p.question);
      const members = t.members.map((m) => {
        const r = t.roles.members.find((x) => x.student_id === m.student_id);
        const w = t.work.find((x) => x.student_id === m.student_id) || { runs: 0, drafts: 0, notes: 0, submissions: 0 };
        const where = here.has(m.student_id) ? (here.get(m.student_id) ? `on ${here.get(m.student_id)}` : 'here') : 'away';
        return el('li', { class: here.has(m.student_id) ? 'here' : 'away', 'data-student': m.name },
          el('span', { class: 'm-name', text: m.name }), r && r.roles.length ? ` — ${r.roles.join(', ')}` : '',
          el('span', { class: 'm-work', title: 'runs · drafts · notes · answers', text: [where, n(w.runs, 'run'), n(w.drafts, 'draft'), n(w.notes, 'note'), n(w.submissions, 'answer')].join(' · ') }));
      });
      const input = el('input', { type: 'text', maxlength: '1000', id: `msg-${t.team_id}`, 'aria-label': `a message to ${t.name}`, placeholder: `a hint to ${t.name}…`, autocomplete: 'off' });
      const form = el('form', { class: 'message-form small-form', novalidate: true }, input,
        el('button', { type: 'submit', class: 'small', text: 'Send' }));
      form.addEventListener('submit', (ev) => { ev.preventDefault(); send(t.team_id, input); });
      const who = lopsided(t.work);
      const row = el('tr', { id: `team-${t.team_id}`, 'data-team': t.name },
        el('th', { scope: 'row' }, el('strong', { text: t.name }), t.hands.length ? el('span', { class: 'badge hand-up', text: 'hand up' }) : '',
          ' ', el('a', { href: `/class/teams/${t.team_id}/room`, class: 'note', id: `room-link-${t.team_id}`, text: 'room' }),
          ' · ', el('a', { href: `/class/teams/${t.team_id}/report`, class: 'note', text: 'report' }),
          v.roles ? ' · ' : '', v.roles ? el('button', { type: 'button', class: 'link note', id: `roles-${t.team_id}`, text: 'roles', onclick: () => editRoles(t.team_id) }) : '',
          el('ul', { class: 'members' }, ...members),
          who ? el('p', { class: 'msg warn lopsided', text: `${who} does most of the work` }) : '',
          form));
      for (const qid of v.questions) {
        const q = t.questions[qid];
        const s = stateOf(q);
        const words = [s.replace('_', ' ')];
        if (q.attempts) words.push(`${q.attempts} attempt${q.attempts === 1 ? '' : 's'}${q.wrong ? `, ${q.wrong} wrong` : ''}`);
        if (q.last_at) words.push(ago(q.last_at));
        row.append(el('td', { class: `cell ${s}`, 'data-q': qid, 'data-state': s, title: words.join(' · ') },
          el('span', { class: 'cell-text', text: s === 'not_started' ? '·' : words[0] })));
      }
      body.append(row);
    }
  }

  async function send(teamId, input) {
    const text = input.value.trim();
    if (!text) return;
    input.disabled = true;
    try {
      await dynClass.api('POST', `/api/assignments/${id}/messages`, teamId === null ? { text } : { team_id: teamId, text });
      input.value = '';
      if (teamId === null) $('to-all-msg').textContent = 'Sent to every team.';
    } catch (e) {
      setStatus('error', 'Not sent: ' + e.message);
    } finally {
      input.disabled = false;
    }
  }

  /** A histogram of each numeric question's submitted values (SI), with the most common
   * wrong answers and their diagnosis (the gradebook's statistics). */
  function showHistograms() {
    const box = $('histograms');
    box.textContent = '';
    if (!st.book) return;
    for (const s of st.book.stats) {
      if (!s.values.length) continue;
      const lo = Math.min(...s.values);
      const hi = Math.max(...s.values);
      const bins = 12;
      const counts = new Array(bins).fill(0);
      for (const x of s.values) counts[hi > lo ? Math.min(bins - 1, Math.floor(((x - lo) / (hi - lo)) * bins)) : 0] += 1;
      const max = Math.max(...counts);
      const ns = 'http://www.w3.org/2000/svg';
      const svg = document.createElementNS(ns, 'svg');
      svg.setAttribute('viewBox', '0 0 240 60');
      svg.setAttribute('class', 'hist');
      svg.setAttribute('role', 'img');
      svg.setAttribute('aria-label', `${s.values.length} values from ${lo.toPrecision(4)} to ${hi.toPrecision(4)} (SI)`);
      counts.forEach((c, i) => {
        const r = document.createElementNS(ns, 'rect');
        const h = max ? (c / max) * 56 : 0;
        r.setAttribute('x', String(i * 20 + 1));
        r.setAttribute('y', String(58 - h));
        r.setAttribute('width', '18');
        r.setAttribute('height', String(h));
        svg.append(r);
      });
      const wrong = s.common_wrong.slice(0, 3).map((w) => el('li', {
        text: `${w.answer} — ${w.count} time${w.count === 1 ? '' : 's'}${w.diagnosis_message ? `: ${w.diagnosis_message}` : w.off_percent !== null && w.off_percent !== undefined ? ` (${w.off_percent > 0 ? '+' : ''}${w.off_percent}% off the key)` : ''}`,
      }));
      box.append(el('figure', { class: 'q-hist', 'data-q': s.question },
        el('figcaption', {}, el('strong', { text: s.question }), ` · ${s.teams_correct} of ${st.book.teams.length} teams right · ${s.values.length} values, ${lo.toPrecision(4)} to ${hi.toPrecision(4)} (SI)`),
        svg, wrong.length ? el('ul', { class: 'common-wrong' }, ...wrong) : ''));
    }
  }

  function showAll() {
    showHands();
    showGrid();
  }

  // ---- from the server -----------------------------------------------------------------------

  function askRefresh() {
    clearTimeout(st.refreshTimer);
    st.refreshTimer = setTimeout(() => {
      if (st.socket && st.socket.readyState === WebSocket.OPEN) st.socket.send(JSON.stringify({ type: 'refresh' }));
    }, 500);
  }

  async function loadBook() {
    try {
      st.book = await dynClass.api('GET', `/api/assignments/${id}/gradebook`);
      showHistograms();
    } catch (_) { /* the grid still shows; the next submission asks again */ }
  }
  function askBook() {
    clearTimeout(st.bookTimer);
    st.bookTimer = setTimeout(loadBook, 2000);
  }

  function onEvent(e) {
    const t = st.view.teams.find((x) => x.team_id === e.team_id);
    if (!t) {
      askRefresh(); // a team made since
      return;
    }
    const touch = (q) => {
      const s = t.questions[q];
      if (!s) return;
      s.last_at = e.at;
      if (s.state === 'not_started') s.state = 'working';
    };
    const workOf = (who) => who && who.kind === 'student' && t.work.find((m) => m.student_id === who.id);
    switch (e.kind) {
      case 'enter':
        t.present = t.present.filter((p) => p.conn !== e.presence.conn).concat([e.presence]);
        break;
      case 'leave':
        t.present = t.present.filter((p) => p.conn !== e.conn);
        break;
      case 'focus':
        t.present = t.present.map((p) => (p.conn === e.conn ? { ...p, question: e.question } : p));
        break;
      case 'draft':
        if (e.draft.text) touch(e.draft.question);
        if (workOf(e.by)) workOf(e.by).drafts += 1;
        break;
      case 'note':
        touch(e.note.question);
        if (workOf(e.by)) workOf(e.by).notes += 1;
        break;
      case 'params':
        if (workOf(e.by)) workOf(e.by).runs += 1;
        break;
      case 'submitted':
        askRefresh();
        askBook();
        return;
      case 'hand':
      case 'roles':
        askRefresh();
        return;
      default:
        return;
    }
    showGrid();
  }

  function connect() {
    const socket = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/api/assignments/${encodeURIComponent(id)}/live`);
    st.socket = socket;
    socket.addEventListener('message', (ev) => {
      const m = JSON.parse(ev.data);
      if (m.type === 'live') {
        st.view = m;
        st.retry = 1000;
        $('page').hidden = false;
        document.body.dataset.live = 'live';
        setStatus('ready', `Live: ${m.teams.length} team${m.teams.length === 1 ? '' : 's'}.`);
        showAll();
      } else if (m.type === 'event' && st.view) {
        if (m.kind === 'resync') askRefresh();
        else onEvent(m);
      }
    });
    socket.addEventListener('close', () => {
      document.body.dataset.live = 'offline';
      setStatus('loading', 'Reconnecting…');
      setTimeout(connect, st.retry);
      st.retry = Math.min(st.retry * 2, 15000);
    });
  }

  async function start() {
    let me;
    try {
      me = await dynClass.session();
    } catch (e) {
      setStatus('error', 'The classroom did not answer: ' + e.message);
      return;
    }
    if (!me.signed_in || me.kind !== 'staff') {
      setStatus('error', 'The live view is for the class’s instructors and TAs: sign in on the classroom page.');
      return;
    }
    try {
      const a = await dynClass.api('GET', `/api/assignments/${id}`);
      const title = (a.assignment || a).title;
      $('title').textContent = `Live: ${title}`;
      document.title = `Live: ${title} — dynlab`;
      $('crumb-assignment').textContent = title;
      $('crumb-assignment').href = `/class/assignments/${id}`;
    } catch (e) {
      setStatus('error', e.status === 404 ? 'No such assignment in your classes.' : 'The assignment did not load: ' + e.message);
      return;
    }
    $('to-all').addEventListener('submit', (ev) => { ev.preventDefault(); send(null, $('to-all-text')); });
    $('roles-form').addEventListener('submit', giveRoles);
    $('roles-cancel').addEventListener('click', () => { $('roles-panel').hidden = true; });
    connect();
    loadBook();
    // Ages and time-stuck cells move on by themselves.
    setInterval(() => { if (st.view) showAll(); }, 15000);
  }
  start();
})();
