// `/class/a/{id}` (templates/student-assignment.html): a student's assignment. Without
// a team, the team panel (make a team, or join one with its code); with one, the
// worksheet page on the team's variant, whose answers go to the classroom.
//
// This script runs before worksheet.js and gives it its backend
// (window.dynWorksheetBackend, described in worksheet.js): the sheet and the team's work
// from GET /api/my/assignments/{id}, each answer to POST …/submit (the verdict comes back
// once it is stored). The server holds the history, so there is no seed in the URL, no
// "new numbers" and nothing kept in this browser; the team's work is asked for again
// every 10 s (and after each answer, and at once when the room says a teammate handed
// one in).
//
// The page is the team's room (room.js): parameters, drafts, notes, who is here and the
// roles are shared live over a WebSocket; this script starts it and forwards the
// worksheet page's hooks to it.
'use strict';

(function () {
  const $ = (sel) => document.querySelector(sel);
  // `/class/a/{assignment}` for a student; `/class/teams/{team}/room` for the staff, who
  // watch a team's room read-only (its report's data: the sheet, the work, whole).
  const parts = location.pathname.split('/').filter(Boolean); // class, a, ID | class, teams, ID, room
  const watching = parts[1] === 'teams';
  const id = parts[2];
  const path = watching ? `/api/teams/${encodeURIComponent(id)}/report` : `/api/my/assignments/${encodeURIComponent(id)}`;
  /** How often the team's work is asked for again, ms. */
  const POLL_MS = 10000;
  /** …and while the team room is live (it pushes teammates' answers). */
  const LIVE_POLL_MS = 60000;
  let lastRefresh = 0;

  let me = null; // GET /api/session
  let page = null; // the last GET of the assignment: {assignment, open, team, sheet, work}
  let watcher = null;
  let room = null; // window.dynRoom's, once the student has a team
  let ready; // resolves the first load once the student has a team
  const first = new Promise((resolve, reject) => { ready = { resolve, reject }; });
  first.catch(() => {}); // load() reports it; this only keeps the rejection handled

  const setClass = (kind) => { document.body.dataset.class = kind; };

  /** Why answers cannot be handed in now, or null. */
  /** Past the assignment's close (notes and drafts are refused then too). */
  const closedNow = (p) => Date.now() >= p.assignment.closes_at;

  function readOnly(p) {
    if (watching) return `You are watching team ${p.team.name}’s room: what they do appears here as they do it. Notes you add are hints the team reads.`;
    if (p.open) return null;
    const a = p.assignment;
    return Date.now() < a.opens_at
      ? `This assignment opens ${dynClass.when(a.opens_at)}: the questions can be answered from then.`
      : `This assignment closed ${dynClass.when(a.closes_at)}: the questions are read-only.`;
  }

  function showWhen(p) {
    const a = p.assignment;
    const line = $('#a-when');
    line.textContent = '';
    const open = p.open !== undefined ? p.open : Date.now() >= a.opens_at && Date.now() < a.closes_at;
    const kind = open ? 'open' : Date.now() < a.opens_at ? 'later' : 'closed';
    line.append(dyn.el('span', { class: `badge ${kind}`, text: kind === 'open' ? 'open' : kind === 'later' ? 'not open yet' : 'closed' }), ' ',
      open ? `Open until ${dynClass.when(a.closes_at)}` : kind === 'later' ? `Opens ${dynClass.when(a.opens_at)}` : `Closed since ${dynClass.when(a.closes_at)}`);
  }

  function showTeam(team) {
    $('#team-name').textContent = team.name;
    $('#team-size').textContent = `(${team.members.length} of ${page.assignment.team_size})`;
    $('#team-members').textContent = team.members
      .map((m) => (me.kind === 'student' && m.student_id === me.id ? `${m.name} (you)` : m.name)).join(', ');
    $('#team-code').textContent = dynClass.code(team.code);
    $('#team-report').href = `/class/teams/${encodeURIComponent(team.id)}/report`;
    if (watching) $('#team-report').textContent = 'The team’s report, to print';
  }

  /** Points as the worksheet page shows them: at most two decimals. */
  const pts = (x) => String(Math.round(x * 100) / 100);

  /** The staff's mark of a free-text answer in words; the team's latest recorded answer
   * (the one the gradebook counts) says so while it waits for one. */
  function markOf(q, s, latest) {
    if (q.type !== 'text' || s.status !== 'recorded') return undefined;
    if (s.mark) {
      return {
        text: `Mark: ${pts(s.mark.points)} of ${pts(q.points)} point${q.points === 1 ? '' : 's'} — marked by ${s.mark.marked_by}`,
        comment: s.mark.comment || null,
      };
    }
    return s === latest ? { text: 'Awaiting the instructor’s mark.', awaiting: true } : undefined;
  }

  /** The team's work as the worksheet page's progress: per question, the last verdict,
   * the last answer, and every answer with who handed it in (and a free-text answer's
   * mark). */
  function progressOf(p) {
    const byQuestion = {};
    for (const s of p.work.submissions) (byQuestion[s.question] = byQuestion[s.question] || []).push(s);
    return p.sheet.questions.map((q) => {
      const subs = byQuestion[q.id] || [];
      const last = subs[subs.length - 1];
      const recorded = subs.filter((s) => s.status === 'recorded');
      const latest = recorded[recorded.length - 1];
      return {
        question: q.id,
        verdict: last ? last.verdict : null,
        answer: last ? last.answer : undefined,
        attempts: subs.map((s) => ({
          who: s.student_name,
          mine: s.student_id === me.id,
          answer: s.answer,
          status: s.verdict.status,
          message: s.verdict.message,
          at: s.created_at,
          mark: markOf(q, s, latest),
        })),
      };
    });
  }

  function fail(message, link) {
    setClass('error');
    $('#title').textContent = 'Assignment';
    const box = $('#class-message');
    box.textContent = '';
    box.append(dyn.el('p', { text: message }));
    if (link) box.append(dyn.el('p', {}, dyn.el('a', { href: link.href, text: link.text })));
    box.hidden = false;
  }

  // ---- the team: make one, join one, leave ----------------------------------------------------

  async function withTeam() {
    page = await dynClass.api('GET', path);
    if (!page.team) throw new Error('no team');
    $('#team-panel').hidden = true;
    showTeam(page.team);
    setClass('team');
    ready.resolve(page);
  }

  dynClass.onSubmit($('#make-team'), async () => {
    await dynClass.api('POST', `${path}/team`, { name: $('#team-name-in').value });
    await withTeam();
  });
  dynClass.onSubmit($('#join-team'), async () => {
    await dynClass.api('POST', `${path}/team`, { code: $('#team-code-in').value });
    await withTeam();
  });
  $('#leave-team').addEventListener('click', async (ev) => {
    const button = ev.currentTarget;
    if (!window.confirm(`Leave team ${page.team.name}? Its answers stay the team’s; you can join a team again with its code.`)) return;
    button.disabled = true;
    try {
      await dynClass.api('POST', `${path}/team`, { leave: true });
      location.reload();
    } catch (e) {
      button.disabled = false;
      $('#ws-status').textContent = 'Not left: ' + e.message;
      $('#ws-status').className = 'status error';
    }
  });

  // ---- the team's work, asked for again --------------------------------------------------------

  let refreshing = false;
  let again = false;
  async function refresh() {
    if (!page || !page.team) return;
    if (refreshing) {
      again = true;
      return;
    }
    refreshing = true;
    lastRefresh = Date.now();
    try {
      const p = await dynClass.api('GET', path);
      // Moved to another team (or out of it) by the staff: another variant, a new page.
      if (!p.team || p.team.id !== page.team.id) {
        location.reload();
        return;
      }
      page = p;
      showTeam(p.team);
      showWhen(p);
      document.body.classList.remove('class-stale');
      if (watcher) watcher({ progress: progressOf(p), readOnly: readOnly(p) });
    } catch (e) {
      if (e.status === 401) {
        fail('You have been signed out. Sign in again on the classroom page (with your name and personal code).', { href: '/class', text: 'To the classroom →' });
        return;
      }
      // A network hiccup: the next round tries again.
      document.body.classList.add('class-stale');
    } finally {
      refreshing = false;
      if (again) {
        again = false;
        refresh();
      }
    }
  }

  function enterRoom() {
    if (room || !page || !page.team || !window.dynRoom) return;
    room = window.dynRoom.start(page.team.id, me, {
      submitted: () => refresh(),
      closed: () => location.reload(),
      readOnly: () => Boolean(page && (watching ? closedNow(page) : readOnly(page))),
    });
  }
  first.then(enterRoom, () => {});

  window.dynWorksheetBackend = {
    onParams: (qs) => { if (room) room.params(qs); },
    onView: (v) => { if (room) room.view(v); },
    onDraft: (q, text) => { if (room) room.draft(q, text); },
    onFocus: (q) => { if (room) room.focus(q); },
    activity: null, // the sheet's
    readOnly: null,
    notes: {
      reset: 'Reset to your team’s numbers',
      given: 'Your team’s numbers',
      written: 'your instructor marks the written answers',
    },
    keepInUrl: () => new URLSearchParams(),
    async load() {
      const p = await first;
      this.readOnly = readOnly(p);
      return { sheet: p.sheet, progress: progressOf(p) };
    },
    async submit(question, answer) {
      try {
        const r = await dynClass.api('POST', `${path}/submit`, { question, answer });
        return r.verdict;
      } finally {
        refresh();
      }
    },
    watch(f) {
      watcher = f;
      // While the room is live it says when a teammate hands in an answer: the work is
      // then asked for once a minute only (for the staff's marks).
      setInterval(() => {
        if (document.hidden) return;
        if (document.body.dataset.room === 'live' && Date.now() - lastRefresh < LIVE_POLL_MS) return;
        refresh();
      }, POLL_MS);
      document.addEventListener('visibilitychange', () => { if (!document.hidden) refresh(); });
    },
    onDetail(detail) {
      const title = page.assignment.title;
      $('#title').textContent = title;
      $('#crumb-title').textContent = title;
      document.title = `${title} — dynlab`;
      $('#summary').prepend(dyn.el('strong', { text: `${detail.title}. ` }));
    },
    onError(e) {
      if (document.body.dataset.class !== 'error') fail('The worksheet did not load: ' + e.message);
      return true;
    },
  };

  async function start() {
    try {
      me = await dynClass.session();
    } catch (e) {
      fail('The classroom did not answer: ' + e.message);
      ready.reject(e);
      return;
    }
    if (watching && me.signed_in && me.kind === 'staff') {
      try {
        page = await dynClass.api('GET', path);
      } catch (e) {
        fail(e.status === 404 ? 'No such team in your classes.' : 'The team did not load: ' + e.message,
          { href: '/class', text: 'My classes →' });
        ready.reject(e);
        return;
      }
      $('#leave-team').hidden = true;
      $('#room-hand').hidden = true;
      $('#title').textContent = page.assignment.title;
      $('#crumb-title').textContent = `${page.assignment.title}: team ${page.team.name}`;
      document.title = `Team ${page.team.name}: ${page.assignment.title} — dynlab`;
      showWhen(page);
      showTeam(page.team);
      setClass('team');
      ready.resolve(page);
      return;
    }
    if (!me.signed_in || me.kind !== 'student') {
      const staff = me.signed_in && me.kind === 'staff';
      fail(staff
        ? 'This is a student’s page. Staff see the assignment, its teams and their work on its staff page.'
        : 'Sign in first: join your class, or sign in again, on the classroom page.',
      staff
        ? { href: `/class/assignments/${encodeURIComponent(id)}`, text: 'The assignment’s staff page →' }
        : { href: '/class', text: 'To the classroom →' });
      ready.reject(new Error(staff ? 'signed in as staff' : 'not signed in'));
      return;
    }
    try {
      page = await dynClass.api('GET', path);
    } catch (e) {
      fail(e.status === 404
        ? 'No such assignment in your class.'
        : 'The assignment did not load: ' + e.message, { href: '/class', text: 'My assignments →' });
      ready.reject(e);
      return;
    }
    $('#title').textContent = page.assignment.title;
    $('#crumb-title').textContent = page.assignment.title;
    document.title = `${page.assignment.title} — dynlab`;
    showWhen(page);
    if (page.team) {
      showTeam(page.team);
      setClass('team');
      ready.resolve(page);
    } else {
      setClass('no-team');
      $('#team-panel').hidden = false;
    }
  }
  start();
})();
