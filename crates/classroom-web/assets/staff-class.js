// staff-class: a class for its instructors and TAs — the join code to project, the
// roster (sign a student out, import a CSV), the assignments (and a new one), colleagues
// and the class's export. Everything comes from GET /api/classes/{id}; every change goes
// through dynClass.api (or postCsv below, for the roster's text/csv body) and the page
// reloads what it changed.
'use strict';

(function () {
  const el = dyn.el;
  const $ = (id) => document.getElementById(id);
  const classId = Number(location.pathname.split('/').pop());
  let data = null;

  function status(text, kind) {
    const s = $('status');
    s.textContent = text;
    s.className = `status ${kind || ''}`;
  }

  /** A message beside an action: `kind` is 'ok' or 'error'. */
  function say(id, text, kind) {
    const m = $(id);
    m.textContent = text || '';
    m.classList.remove('ok', 'error', 'warn');
    if (kind) m.classList.add(kind);
  }

  /** A code as students read it off the screen: groups of three (`ABC-DEF-GHJ`). */
  function grouped(code) {
    return (code.match(/.{1,3}/g) || []).join('-');
  }

  /** Unix ms as local date and time. */
  function when(ms) {
    return new Date(ms).toLocaleString([], { dateStyle: 'medium', timeStyle: 'short' });
  }

  /** Unix ms as a datetime-local value (local time, to the minute). */
  function localInput(ms) {
    const d = new Date(ms);
    const p = (n) => String(n).padStart(2, '0');
    return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())}T${p(d.getHours())}:${p(d.getMinutes())}`;
  }

  function attemptsText(a) {
    return a.attempts === 'worksheet' ? "the worksheet's" : `at most ${a.attempts.limit}`;
  }

  function phase(a) {
    const now = Date.now();
    if (now < a.opens_at) return ['upcoming', 'not open yet'];
    if (now < a.closes_at) return ['open', 'open'];
    return ['closed', 'closed'];
  }

  /** POST a CSV body (the roster route reads text/csv, not JSON) with the CSRF token. */
  async function postCsv(path, text) {
    const s = await dynClass.session();
    const r = await fetch(path, {
      method: 'POST',
      headers: { 'Content-Type': 'text/csv; charset=utf-8', 'X-CSRF-Token': s.csrf || '' },
      credentials: 'same-origin',
      body: text,
    });
    let body = null;
    try { body = await r.json(); } catch (_) { body = null; }
    if (!r.ok) {
      const e = new Error((body && body.error) || `${r.status} ${r.statusText}`);
      e.status = r.status;
      e.field = body && body.field;
      throw e;
    }
    return body;
  }

  function showClass() {
    const c = data.class;
    const instructor = c.role === 'instructor';
    document.title = `${c.name} — dynlab`;
    $('title').textContent = c.name;
    $('crumb').textContent = c.name;
    $('join-code').textContent = grouped(c.join_code);
    $('join-url').textContent = `${location.host}/class`;
    $('my-role').textContent = instructor ? 'an instructor' : 'a TA';
    $('export').href = `/api/classes/${classId}/export`;
    for (const e of document.querySelectorAll('[data-role="instructor"]')) e.hidden = !instructor;
    showAssignments();
    showRoster();
  }

  function showAssignments() {
    const body = $('assignments').tBodies[0];
    body.replaceChildren();
    for (const a of data.assignments) {
      const [cls, words] = phase(a);
      body.append(el('tr', { 'data-assignment': a.id },
        el('th', { scope: 'row' },
          el('a', { href: `/class/assignments/${a.id}`, text: a.title }), ' ',
          el('span', { class: `badge ${cls}`, text: words })),
        el('td', { 'data-label': 'Opens', text: when(a.opens_at) }),
        el('td', { 'data-label': 'Closes', text: when(a.closes_at) }),
        el('td', { class: 'num', 'data-label': 'Team size', text: a.team_size }),
        el('td', { 'data-label': 'Attempts', text: attemptsText(a) })));
    }
    $('assignments').hidden = data.assignments.length === 0;
    $('no-assignments').hidden = data.assignments.length > 0;
    const pick = $('roster-assignment');
    const chosen = pick.value;
    pick.replaceChildren(el('option', { value: '', text: 'no assignment (roster only)' }),
      ...data.assignments.map((a) => el('option', { value: a.id, text: a.title })));
    pick.value = chosen;
  }

  function showRoster() {
    const body = $('roster').tBodies[0];
    body.replaceChildren();
    for (const s of data.roster) {
      const out = el('button', {
        type: 'button', class: 'small', id: `sign-out-${s.id}`,
        text: 'Sign out', title: `End every session of ${s.name} (a lost phone, a shared computer)`,
        onclick: () => signOut(s),
      });
      out.hidden = !s.joined;
      body.append(el('tr', { 'data-student': s.id },
        el('th', { scope: 'row', text: s.name }),
        el('td', { text: s.student_number || '—' }),
        el('td', { class: s.joined ? 'joined' : 'ghost', text: s.joined ? 'yes' : 'not yet' }),
        el('td', {}, out)));
    }
    const joined = data.roster.filter((s) => s.joined).length;
    $('roster-count').textContent = data.roster.length
      ? `${data.roster.length} students, ${joined} joined` : '';
    $('roster').hidden = data.roster.length === 0;
    $('no-students').hidden = data.roster.length > 0;
  }

  async function signOut(s) {
    try {
      const r = await dynClass.api('POST', `/api/students/${s.id}/sign-out`);
      const n = r.sessions_ended;
      say('roster-msg', `${s.name}: ${n} session${n === 1 ? '' : 's'} ended; they sign in again with their personal code.`, 'ok');
    } catch (e) {
      say('roster-msg', `${s.name}: ${e.message}`, 'error');
    }
  }

  async function newCode() {
    if (!confirm('A new join code? The old one stops working at once (students already in the class stay in).')) return;
    try {
      const r = await dynClass.api('POST', `/api/classes/${classId}/join-code`);
      data.class.join_code = r.join_code;
      $('join-code').textContent = grouped(r.join_code);
      say('join-msg', 'A new code: the old one no longer works.', 'ok');
    } catch (e) {
      say('join-msg', e.message, 'error');
    }
  }

  async function importRoster() {
    const text = $('roster-csv').value;
    if (!text.trim()) {
      say('import-msg', 'Choose a file or paste the CSV first.', 'error');
      return;
    }
    const a = $('roster-assignment').value;
    const path = `/api/classes/${classId}/roster${a ? `?assignment=${a}` : ''}`;
    $('roster-import').disabled = true;
    try {
      const r = await postCsv(path, text);
      const parts = [`${r.students_created} added`, `${r.students_found} already in the class`];
      if (a) parts.push(`${r.teams_created} teams made`, `${r.placed} placed in teams`);
      say('import-msg', `Imported: ${parts.join(', ')}.`, 'ok');
      await load();
    } catch (e) {
      say('import-msg', e.message, 'error');
    } finally {
      $('roster-import').disabled = false;
    }
  }

  function readFile() {
    const f = $('roster-file').files[0];
    if (!f) return;
    f.text().then((t) => {
      $('roster-csv').value = t;
      say('import-msg', `${f.name}: ${t.split('\n').filter((l) => l.trim()).length} lines read; press Import.`, '');
    }, (e) => say('import-msg', `${f.name}: ${e.message}`, 'error'));
  }

  async function fillCatalog() {
    const list = await dynClass.api('GET', '/api/catalog');
    $('na-worksheet').replaceChildren(...list.map((w) =>
      el('option', { value: w.id, text: `${w.title} (${w.activity})` })));
    const start = new Date();
    start.setSeconds(0, 0);
    $('na-opens').value = localInput(start.getTime());
    $('na-closes').value = localInput(start.getTime() + 7 * 24 * 3600 * 1000);
  }

  /** The form's fields as the API's body, or throws naming the field. */
  function newAssignment() {
    const bad = (id, text) => { const e = new Error(text); e.input = id; throw e; };
    const opens = new Date($('na-opens').value).getTime();
    const closes = new Date($('na-closes').value).getTime();
    if (!Number.isFinite(opens)) bad('na-opens', 'Opens: choose a date and time.');
    if (!Number.isFinite(closes)) bad('na-closes', 'Closes: choose a date and time.');
    if (closes <= opens) bad('na-closes', 'Closes must be after it opens.');
    const size = Number($('na-team-size').value);
    if (!Number.isInteger(size) || size < 1 || size > 20) bad('na-team-size', 'Largest team: a whole number from 1 to 20.');
    const body = {
      worksheet: $('na-worksheet').value,
      opens_at: opens,
      closes_at: closes,
      team_size: size,
      attempts: 'worksheet',
    };
    const title = $('na-title').value.trim();
    if (title) body.title = title;
    if ($('na-attempts-limit').checked) {
      const n = Number($('na-limit').value);
      if (!Number.isInteger(n) || n < 1) bad('na-limit', 'Attempts: a whole number, at least 1.');
      body.attempts = { limit: n };
    }
    // Roles rotate from one assignment to the next (the server's rule).
    if ($('na-roles-none').checked) body.roles = null;
    else if ($('na-roles-open').checked) body.roles = { names: ['manager', 'recorder', 'skeptic', 'spokesperson'], submit: [] };
    return body;
  }

  const FIELD_INPUT = {
    worksheet: 'na-worksheet', title: 'na-title', opens_at: 'na-opens', closes_at: 'na-closes',
    team_size: 'na-team-size', attempts: 'na-limit',
  };

  async function createAssignment(ev) {
    ev.preventDefault();
    for (const id of Object.values(FIELD_INPUT)) $(id).removeAttribute('aria-invalid');
    let body;
    try {
      body = newAssignment();
    } catch (e) {
      $(e.input).setAttribute('aria-invalid', 'true');
      say('na-msg', e.message, 'error');
      return;
    }
    $('na-create').disabled = true;
    try {
      const a = await dynClass.api('POST', `/api/classes/${classId}/assignments`, body);
      say('na-msg', 'Created: ', 'ok');
      $('na-msg').append(el('a', { href: `/class/assignments/${a.id}`, id: 'na-created', text: a.title }), '.');
      $('na-title').value = '';
      await load();
    } catch (e) {
      const input = FIELD_INPUT[e.field];
      if (input) $(input).setAttribute('aria-invalid', 'true');
      say('na-msg', e.message, 'error');
    } finally {
      $('na-create').disabled = false;
    }
  }

  async function addStaff(ev) {
    ev.preventDefault();
    const username = $('staff-username').value.trim();
    if (!username) {
      say('staff-msg', 'Type the colleague\'s user name (an admin makes their account first).', 'error');
      return;
    }
    const role = $('staff-role').value;
    try {
      const r = await dynClass.api('POST', `/api/classes/${classId}/staff`, { username, role });
      say('staff-msg', `${r.added} now teaches this class as ${role === 'ta' ? 'a TA' : 'an instructor'}.`, 'ok');
      $('staff-username').value = '';
    } catch (e) {
      say('staff-msg', e.message, 'error');
    }
  }

  async function load() {
    data = await dynClass.api('GET', `/api/classes/${classId}`);
    showClass();
  }

  async function start() {
    $('new-code').addEventListener('click', newCode);
    $('roster-import').addEventListener('click', importRoster);
    $('roster-file').addEventListener('change', readFile);
    $('assignment-form').addEventListener('submit', createAssignment);
    $('staff-form').addEventListener('submit', addStaff);
    $('na-limit').addEventListener('focus', () => { $('na-attempts-limit').checked = true; });
    try {
      const me = await dynClass.session();
      if (!me.signed_in || me.kind !== 'staff') {
        status('', 'error');
        $('status').append('This page is for the class\'s staff: ', el('a', { href: '/class', text: 'sign in' }), ' first.');
        document.body.dataset.state = 'error';
        return;
      }
      await load();
      if (data.class.role === 'instructor') await fillCatalog();
      $('page').hidden = false;
      status('', '');
      document.body.dataset.state = 'ready';
    } catch (e) {
      status(e.status === 404 ? 'No such class among yours.' : `The class could not be loaded: ${e.message}`, 'error');
      document.body.dataset.state = 'error';
    }
  }

  start();
})();
