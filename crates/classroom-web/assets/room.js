// The team room (`GET /api/teams/{id}/room`, a WebSocket; the protocol is in
// src/room.rs): the assignment page shared live by a team. student-sheet.js starts it
// once the student has a team and forwards the worksheet page's hooks:
//
//   params(qs)       a run of the form's values: shared unless it is what the room has
//   draft(q, text)   typed into an answer box: shared (debounced; queued while offline)
//   focus(q)         the question the student is on
//   view(v)          the overlays or the animation changed (at most four a second)
//
// What comes from the room: the parameters (the form follows and runs), the overlays
// (each run here from its parameters) and the animation's time, each draft
// (into the answer box unless the student typed there), the note thread under each
// question, who is here and on which question, the roles, raised hands, the staff's
// messages, and a teammate's submission (the page asks for the team's work again at
// once).
//
// Drafts are kept in this browser until the server acknowledged them (localStorage,
// per team), so a draft typed while the connection is down is sent when it is back,
// even after a reload. The connection comes back by itself (1 s, 2 s, … up to 15 s).
'use strict';

window.dynRoom = (function () {
  const $ = (sel) => document.querySelector(sel);
  const DRAFT_MS = 400; // typing pause before a draft is sent
  const PING_MS = 20000;

  function start(teamId, me, on) {
    const pendingKey = `dynlab-room-${teamId}-pending`;
    const st = {
      socket: null,
      open: false,
      version: 0,
      you: null,
      params: null, // the room's parameter query as this page last had it
      baseline: null, // the page's own first query (not a change of anyone's)
      present: [],
      roles: null,
      hands: [],
      messages: [], // the staff's, to this team and to everyone
      notes: {}, // question -> [note]
      drafts: {}, // question -> draft
      pending: loadPending(), // question -> text not yet acknowledged
      sent: {}, // ref -> question
      ref: 0,
      timers: {},
      retry: 1000,
      closedForGood: false,
    };

    function loadPending() {
      try {
        return JSON.parse(localStorage.getItem(pendingKey) || '{}') || {};
      } catch (_) {
        return {};
      }
    }
    function savePending() {
      try {
        localStorage.setItem(pendingKey, JSON.stringify(st.pending));
      } catch (_) { /* private mode: kept in memory only */ }
    }

    function send(msg) {
      if (!st.open) return false;
      st.socket.send(JSON.stringify(msg));
      return true;
    }
    function sendDraft(q) {
      if (!(q in st.pending)) return;
      const ref = ++st.ref;
      st.sent[ref] = { q, text: st.pending[q] };
      send({ type: 'draft', question: q, text: st.pending[q], ref });
    }

    // ---- showing the room ----------------------------------------------------------------

    const isMe = (kind, id) => kind === me.kind && id === me.id;
    const nameOf = (who) => (isMe(who.kind, who.id) ? `${who.name} (you)` : who.name);

    function showPresence() {
      const line = $('#room-line');
      if (!line) return;
      line.textContent = '';
      const status = dyn.el('span', { class: `room-status ${st.open ? 'live' : 'offline'}`, id: 'room-status',
        text: st.open ? 'Live' : 'Reconnecting…' });
      line.append(status, ' ');
      const seen = new Map();
      for (const p of st.present) {
        const key = `${p.who.kind}:${p.who.id}`;
        if (!seen.has(key) || p.question) seen.set(key, p);
      }
      const here = [...seen.values()].map((p) => {
        const roles = roleOf(p.who);
        return dyn.el('span', { class: `here${p.who.kind === 'staff' ? ' staff' : ''}`, 'data-who': p.who.name },
          nameOf(p.who), roles ? ` · ${roles}` : '', p.question ? ` · on ${p.question}` : '');
      });
      line.append('Here now: ');
      here.forEach((h, i) => line.append(i ? ', ' : '', h));
      const absent = (st.roles ? st.roles.members : []).filter((m) => !seen.has(`student:${m.student_id}`));
      if (absent.length) {
        line.append(dyn.el('span', { class: 'note', text: ` · not here: ${absent.map((m) => {
          const r = roleOf({ kind: 'student', id: m.student_id });
          return r ? `${m.name} (${r})` : m.name;
        }).join(', ')}` }));
      }
      const hand = st.hands[0];
      const button = $('#room-hand');
      if (button) {
        button.textContent = hand ? 'Lower the hand' : 'Raise a hand';
        button.setAttribute('aria-pressed', String(Boolean(hand)));
        button.disabled = Boolean(on.readOnly && on.readOnly()) && !hand;
      }
      const handNote = $('#room-hand-note');
      if (handNote) handNote.textContent = hand ? `Hand raised by ${hand.by.name}${hand.question ? ` about ${hand.question}` : ''}: the instructor has been told.` : '';
    }

    function roleOf(who) {
      if (!st.roles || who.kind !== 'student') return '';
      const m = st.roles.members.find((x) => x.student_id === who.id);
      return m && m.roles.length ? m.roles.join(', ') : '';
    }

    function showRoles() {
      const box = $('#room-roles');
      if (!box || !st.roles) return;
      box.textContent = '';
      if (st.roles.source === 'none') {
        box.hidden = true;
        return;
      }
      box.hidden = false;
      const mine = st.roles.members.find((m) => isMe('student', m.student_id));
      const canSubmit = !st.roles.submit.length || (mine && mine.roles.some((r) => st.roles.submit.includes(r)));
      box.append(dyn.el('strong', { text: 'Roles: ' }),
        st.roles.members.map((m) => `${isMe('student', m.student_id) ? 'you' : m.name} — ${m.roles.join(', ') || 'no role'}`).join('; '), '. ');
      if (!canSubmit && me.kind === 'student') {
        const who = st.roles.members.filter((m) => m.roles.some((r) => st.roles.submit.includes(r))).map((m) => m.name);
        box.append(dyn.el('span', { class: 'note', id: 'room-submit-note',
          text: `Only the ${st.roles.submit.join(' or ')} (${who.join(', ')}) hands in answers: what you type is shared with the team as a draft.` }));
      }
      document.body.classList.toggle('room-may-submit', Boolean(canSubmit));
    }

    function showNotes(q) {
      const item = document.getElementById(`q-${q}`);
      if (!item) return;
      let box = document.getElementById(`notes-${q}`);
      const list = st.notes[q] || [];
      const readOnly = Boolean(on.readOnly && on.readOnly());
      if (box && Boolean(box.dataset.readOnly) !== readOnly) {
        box.remove();
        box = null;
      }
      if (!box && readOnly) {
        // A closed assignment: the thread is kept, nothing is added.
        box = dyn.el('details', { class: 'notes', id: `notes-${q}`, 'data-read-only': '1' }, dyn.el('summary'), dyn.el('ol', { class: 'note-list' }));
        item.append(box);
      } else if (!box) {
        const input = dyn.el('input', { type: 'text', id: `note-in-${q}`, maxlength: '500', autocomplete: 'off',
          'aria-label': `a note on ${q} for your team`, placeholder: 'a note for your team…' });
        const form = dyn.el('form', { class: 'note-form' }, input,
          dyn.el('button', { type: 'submit', class: 'small', id: `note-add-${q}`, text: 'Add note' }));
        form.addEventListener('submit', (ev) => {
          ev.preventDefault();
          const text = input.value.trim();
          if (!text) return;
          if (send({ type: 'note', question: q, text, ref: ++st.ref })) input.value = '';
        });
        box = dyn.el('details', { class: 'notes', id: `notes-${q}` }, dyn.el('summary'), dyn.el('ol', { class: 'note-list' }), form);
        item.append(box);
      }
      box.querySelector('summary').textContent = `Team notes (${list.length})`;
      const ol = box.querySelector('ol');
      ol.textContent = '';
      for (const n of list) {
        ol.append(dyn.el('li', { class: `note-item${n.by.kind === 'staff' ? ' hint' : ''}` },
          dyn.el('span', { class: 'n-who', text: `${nameOf(n.by)}${n.by.kind === 'staff' ? ' (instructor)' : ''}: ` }),
          dyn.el('span', { class: 'n-text', text: n.text })));
      }
      if (list.length && !box.dataset.seen) {
        box.open = true;
        box.dataset.seen = '1';
      }
    }

    function showDraft(d) {
      const item = document.getElementById(`q-${d.question}`);
      if (!item) return;
      if (isMe(d.by.kind, d.by.id) && !(d.question in st.pending)) {
        // My own draft, from another tab or before a reload: fill an empty box.
        if (window.dynSheet) window.dynSheet.setDraft(d.question, d.text);
      } else if (window.dynSheet && !(d.question in st.pending)) {
        window.dynSheet.setDraft(d.question, d.text);
      }
      let who = document.getElementById(`draft-by-${d.question}`);
      if (!who) {
        who = dyn.el('p', { class: 'draft-by note', id: `draft-by-${d.question}` });
        item.querySelector('.answer-line').after(who);
      }
      who.textContent = d.text ? `Draft by ${nameOf(d.by)}: “${d.text}”` : '';
    }

    function showMessages() {
      const box = $('#room-messages');
      if (!box) return;
      box.textContent = '';
      box.hidden = !st.messages.length;
      for (const m of st.messages.slice(-3)) {
        box.append(dyn.el('p', { class: 'room-message' },
          dyn.el('strong', { text: `${m.by.name}${m.team_id === null ? ' (to every team)' : ''}: ` }), m.text));
      }
    }

    function showAll() {
      showMessages();
      showPresence();
      showRoles();
      if (!document.getElementById('questions')) return;
      for (const d of Object.values(st.drafts)) showDraft(d);
      document.querySelectorAll('#questions li.question').forEach((li) => showNotes(li.dataset.question));
    }
    document.addEventListener('dyn:sheet', showAll);

    // ---- what comes from the server --------------------------------------------------------

    function applySnapshot(s) {
      st.version = s.version;
      st.you = s.you;
      st.present = s.present;
      st.roles = s.roles;
      st.hands = s.hands;
      st.messages = s.messages;
      st.notes = {};
      for (const n of s.notes) (st.notes[n.question] = st.notes[n.question] || []).push(n);
      st.drafts = {};
      for (const d of s.drafts) st.drafts[d.question] = d;
      if (s.params && s.params !== st.params) {
        st.params = s.params;
        // Before the page's first run the form is not built: params() applies it then.
        if (st.baseline !== null && window.dynPage) window.dynPage.apply(s.params);
      }
      // The team's overlays and animation (once the page has run).
      st.view = s.view;
      if (st.baseline !== null && window.dynPage && window.dynPage.setView && s.view.overlays.length) {
        window.dynPage.setView(s.view);
      }
      showAll();
      // What was typed while offline goes now.
      for (const q of Object.keys(st.pending)) sendDraft(q);
      document.body.dataset.room = 'live';
    }

    function applyEvent(e) {
      if (e.version !== st.version + 1) {
        // A gap: events were missed. The whole state instead.
        send({ type: 'snapshot' });
        return;
      }
      st.version = e.version;
      switch (e.kind) {
        case 'params':
          if (e.query !== st.params) {
            st.params = e.query;
            if (window.dynPage) window.dynPage.apply(e.query);
          }
          break;
        case 'draft':
          st.drafts[e.draft.question] = e.draft;
          showDraft(e.draft);
          break;
        case 'note':
          (st.notes[e.note.question] = st.notes[e.note.question] || []).push(e.note);
          showNotes(e.note.question);
          break;
        case 'enter':
          st.present = st.present.filter((p) => p.conn !== e.presence.conn).concat([e.presence]);
          showPresence();
          break;
        case 'leave':
          st.present = st.present.filter((p) => p.conn !== e.conn);
          showPresence();
          break;
        case 'focus':
          st.present = st.present.map((p) => (p.conn === e.conn ? { ...p, question: e.question } : p));
          showPresence();
          break;
        case 'roles':
          st.roles = e.roles;
          showRoles();
          showPresence();
          break;
        case 'hand':
          st.hands = st.hands.filter((h) => h.id !== e.hand.id);
          if (!e.hand.lowered_at) st.hands.push(e.hand);
          showPresence();
          break;
        case 'view': {
          st.lastView = JSON.stringify(e.view);
          const mine = st.you && e.by && e.by.kind === st.you.who.kind && e.by.id === st.you.who.id;
          if (!mine && window.dynPage && window.dynPage.setView) window.dynPage.setView(e.view);
          break;
        }
        case 'submitted':
          if (on.submitted) on.submitted(e);
          break;
        case 'message':
          st.messages = st.messages.filter((m) => m.id !== e.message.id).concat([e.message]);
          showMessages();
          break;
        default:
          break;
      }
    }

    function onMessage(m) {
      if (m.type === 'snapshot') applySnapshot(m);
      else if (m.type === 'event') applyEvent(m);
      else if (m.type === 'ack') {
        const s = st.sent[m.ref];
        delete st.sent[m.ref];
        // Stored: unless typed again since, no longer pending.
        if (s && st.pending[s.q] === s.text) {
          delete st.pending[s.q];
          savePending();
        }
      } else if (m.type === 'error') {
        const s = st.sent[m.ref];
        delete st.sent[m.ref];
        if (s && st.pending[s.q] === s.text) {
          // Refused for good (too long, say): not sent again.
          delete st.pending[s.q];
          savePending();
        }
        const line = $('#room-error');
        if (line) {
          line.textContent = `Not shared: ${m.field ? m.field + ' — ' : ''}${m.error}`;
          line.hidden = false;
          clearTimeout(st.timers.error);
          st.timers.error = setTimeout(() => { line.hidden = true; }, 8000);
        }
      }
    }

    function connect() {
      const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/api/teams/${encodeURIComponent(teamId)}/room`;
      const socket = new WebSocket(url);
      st.socket = socket;
      socket.addEventListener('open', () => {
        st.open = true;
        st.retry = 1000;
      });
      socket.addEventListener('message', (ev) => {
        try {
          onMessage(JSON.parse(ev.data));
        } catch (e) {
          console.error('room message', e);
        }
      });
      socket.addEventListener('close', (ev) => {
        st.open = false;
        document.body.dataset.room = 'offline';
        showPresence();
        if (ev.code === 4401 || ev.code === 1008) {
          // Signed out or moved to another team: the page itself must reload.
          st.closedForGood = true;
          if (on.closed) on.closed(ev.code);
          return;
        }
        setTimeout(connect, st.retry);
        st.retry = Math.min(st.retry * 2, 15000);
      });
    }

    setInterval(() => send({ type: 'ping' }), PING_MS);
    const hand = $('#room-hand');
    if (hand) {
      hand.addEventListener('click', () => send({ type: 'hand', raised: !st.hands.length, ref: ++st.ref }));
    }
    connect();

    return {
      params(qs) {
        if (st.baseline === null) {
          // The page's own first run: not anyone's change; the room's parameters, if
          // it has some already, replace it.
          st.baseline = qs;
          if (st.params === null) st.params = qs;
          else if (st.params !== qs && window.dynPage) window.dynPage.apply(st.params);
          if (st.view && st.view.overlays.length && window.dynPage && window.dynPage.setView) window.dynPage.setView(st.view);
          return;
        }
        if (qs === st.params || !st.you || (st.you && st.you.staff)) return;
        st.params = qs;
        send({ type: 'params', query: qs });
      },
      draft(q, text) {
        st.pending[q] = text;
        savePending();
        clearTimeout(st.timers[q]);
        st.timers[q] = setTimeout(() => sendDraft(q), DRAFT_MS);
      },
      focus(q) {
        send({ type: 'focus', question: q });
      },
      view(v) {
        // A drag of the time slider: at most four a second, the last one always.
        st.pendingView = v;
        if (st.timers.view) return;
        st.timers.view = setTimeout(() => {
          st.timers.view = null;
          const next = st.pendingView;
          const text = JSON.stringify(next);
          if (text === st.lastView || !st.you || st.you.staff) return;
          st.lastView = text;
          send({ type: 'view', view: next });
        }, 250);
      },
      state: st,
    };
  }

  return { start };
})();
