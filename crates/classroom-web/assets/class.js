// `/class` (templates/class.html): after GET /api/session, the sign-in forms (join a
// class, sign in again, staff sign-in), a student's assignments, or a staff member's
// classes with a form for a new one and a button for a demo class. A join answers the
// personal rejoin code, which is shown here once: the server keeps only its hash.
'use strict';

(function () {
  const $ = (sel) => document.querySelector(sel);
  const enc = encodeURIComponent;

  function setState(kind, message) {
    const st = $('#status');
    st.textContent = message || '';
    st.className = 'status ' + kind;
    document.body.dataset.state = kind;
  }

  function show(section) {
    for (const id of ['signed-out', 'student', 'staff']) $('#' + id).hidden = id !== section;
  }

  // ---- signed out -----------------------------------------------------------------------

  dynClass.onSubmit($('#join-form'), async () => {
    const body = { join_code: $('#join-code').value, name: $('#join-name').value };
    const number = $('#join-number').value.trim();
    if (number) body.student_number = number;
    const joined = await dynClass.api('POST', '/api/session/join', body);
    $('#rejoin-code').textContent = dynClass.code(joined.rejoin_code);
    $('#rejoin-shown').hidden = false;
    await student();
    $('#rejoin-done').focus();
  }, (e) => (e.status === 401 ? 'join_code' : null));

  dynClass.onSubmit($('#rejoin-form'), async () => {
    await dynClass.api('POST', '/api/session/rejoin', {
      join_code: $('#rejoin-join-code').value,
      name: $('#rejoin-name').value,
      rejoin_code: $('#rejoin-code-in').value,
    });
    await student();
  });

  dynClass.onSubmit($('#login-form'), async () => {
    const me = await dynClass.api('POST', '/api/session/login', {
      username: $('#login-username').value,
      password: $('#login-password').value,
    });
    $('#login-password').value = '';
    await staff(me);
  });

  $('#rejoin-done').addEventListener('click', () => {
    $('#rejoin-shown').hidden = true;
    $('#my-assignments-title').focus();
  });

  // ---- a student ----------------------------------------------------------------------------

  /** "Open until …", "Opens …" or "Closed …", with the times in local time. */
  function when(a, open) {
    if (open) return { kind: 'open', text: `Open until ${dynClass.when(a.closes_at)}` };
    if (Date.now() < a.opens_at) return { kind: 'later', text: `Opens ${dynClass.when(a.opens_at)}` };
    return { kind: 'closed', text: `Closed since ${dynClass.when(a.closes_at)}` };
  }

  async function student() {
    const mine = await dynClass.api('GET', '/api/my/assignments');
    $('#student-hello').textContent = `Signed in as ${mine.name}.`;
    const list = $('#my-assignments');
    list.textContent = '';
    // Open ones first (the soonest to close first), then those to come, then the closed
    // ones (the latest first).
    const rank = { open: 0, later: 1, closed: 2 };
    const rows = mine.assignments.map((m) => ({ ...m, w: when(m.assignment, m.open) }));
    rows.sort((x, y) => rank[x.w.kind] - rank[y.w.kind]
      || (x.w.kind === 'closed' ? y.assignment.closes_at - x.assignment.closes_at
        : x.w.kind === 'open' ? x.assignment.closes_at - y.assignment.closes_at
          : x.assignment.opens_at - y.assignment.opens_at));
    for (const { assignment: a, team, w } of rows) {
      const href = `/class/a/${enc(a.id)}`;
      list.append(dyn.el('li', { class: 'card class-item', 'data-assignment': a.id },
        dyn.el('h3', {}, dyn.el('a', { href, text: a.title })),
        dyn.el('p', { class: 'when' }, dyn.el('span', { class: `badge ${w.kind}`, text: w.kind === 'open' ? 'open' : w.kind === 'later' ? 'not open yet' : 'closed' }), ' ', w.text),
        dyn.el('p', { class: 'team' }, team
          ? `Team ${team.name}: ${team.members.map((m) => m.name).join(', ')}`
          : 'No team yet: make one or join one on the assignment’s page.'),
        dyn.el('p', { class: 'go' }, dyn.el('a', { href, text: team ? 'Open the worksheet →' : 'Choose a team →' }))));
    }
    $('#no-assignments').hidden = mine.assignments.length > 0;
    show('student');
  }

  // ---- staff ------------------------------------------------------------------------------

  async function staff(me) {
    const classes = await dynClass.api('GET', '/api/classes');
    $('#staff-hello').textContent = `Signed in as ${me.name} (${me.username}).`;
    const list = $('#my-classes');
    list.textContent = '';
    for (const c of classes) {
      list.append(dyn.el('li', { class: 'card class-item', 'data-class': c.id },
        dyn.el('h3', {}, dyn.el('a', { href: `/class/classes/${enc(c.id)}`, text: c.name })),
        dyn.el('p', { class: 'note' }, `${c.role === 'ta' ? 'TA' : 'Instructor'} · join code `,
          dyn.el('span', { class: 'code', text: dynClass.code(c.join_code) }))));
    }
    $('#no-classes').hidden = classes.length > 0;
    show('staff');
  }

  dynClass.onSubmit($('#class-form'), async () => {
    const c = await dynClass.api('POST', '/api/classes', { name: $('#class-name').value });
    location.assign(`/class/classes/${enc(c.id)}`);
  });

  // The demo class takes a few seconds (15 joins and some 60 answers, each checked):
  // the button stays disabled and the line says so until its page opens.
  $('#demo-make').addEventListener('click', async (ev) => {
    const button = ev.currentTarget;
    const line = $('#demo-progress');
    button.disabled = true;
    line.className = 'status loading';
    line.textContent = 'Making the demo class: students joining, teams forming, answers checked… (a few seconds)';
    document.body.dataset.demo = 'making';
    try {
      const demo = await dynClass.api('POST', '/api/classes/demo');
      line.textContent = 'Made: opening it…';
      location.assign(`/class/classes/${enc(demo.class_id)}`);
    } catch (e) {
      button.disabled = false;
      line.className = 'status error';
      line.textContent = 'No demo class: ' + e.message;
      document.body.dataset.demo = 'error';
    }
  });

  // ---- signing out --------------------------------------------------------------------------

  async function signOut(button) {
    button.disabled = true;
    try {
      await dynClass.api('POST', '/api/session/logout');
      dynClass.forget();
      location.reload();
    } catch (e) {
      button.disabled = false;
      setState('error', 'Not signed out: ' + e.message);
    }
  }
  for (const id of ['student-sign-out', 'staff-sign-out']) {
    const b = document.getElementById(id);
    b.addEventListener('click', () => signOut(b));
  }

  async function start() {
    try {
      const me = await dynClass.session();
      if (!me.signed_in) show('signed-out');
      else if (me.kind === 'student') await student();
      else await staff(me);
      setState('ready', '');
    } catch (e) {
      setState('error', 'The classroom did not answer: ' + e.message);
    }
  }
  start();
})();
