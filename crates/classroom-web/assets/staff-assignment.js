// staff-assignment: an assignment for its class's staff — the teams (drag a student to
// another team, or the "move to…" list: the keyboard's and the phone's way), the
// free-text answers to mark (GET …/unmarked: points and a comment, POST
// /api/submissions/{id}/mark), the gradebook per team and per student, each question's
// statistics (a histogram of the submitted values, the most common wrong answers with
// the checker's diagnosis), and a team's work (its numbers and every attempt, verdicts
// whole: staff see the key once the question is closed for the team; a free-text
// answer with its mark, to mark again there).
//
// Sources: GET /api/assignments/{id} (the assignment and its teams), its gradebook, the
// answers to mark, its
// class (the role, the roster, the other assignments to copy teams from), and, for the
// questions' words, the catalogue and the lab's GET /api/worksheets/{id} when the
// assignment's worksheet is one of the lab's (an uploaded one shows question ids only).
'use strict';

(function () {
  const el = dyn.el;
  const $ = (id) => document.getElementById(id);
  const assignmentId = Number(location.pathname.split('/').pop());
  const state = {
    assignment: null, // the assignment
    teams: [], // its teams, with members
    cls: null, // GET /api/classes/{id}: class, roster, assignments
    book: null, // the gradebook
    unmarked: [], // GET …/unmarked: the free-text answers without a mark, oldest first
    sheet: null, // the lab's description of the worksheet (question texts, units), or null
    activity: null, // the worksheet's activity, when it is in the catalogue
  };
  $('live-link').href = `/class/assignments/${assignmentId}/live`;
  $('reports-link').href = `/class/assignments/${assignmentId}/reports`;

  function status(text, kind) {
    const s = $('status');
    s.textContent = text;
    s.className = `status ${kind || ''}`;
  }

  function say(id, text, kind) {
    const m = $(id);
    m.textContent = text || '';
    m.classList.remove('ok', 'error', 'warn');
    if (kind) m.classList.add(kind);
  }

  function when(ms, seconds) {
    const o = { dateStyle: 'medium', timeStyle: seconds ? 'medium' : 'short' };
    return new Date(ms).toLocaleString([], o);
  }

  function localInput(ms) {
    const d = new Date(ms);
    const p = (n) => String(n).padStart(2, '0');
    return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())}T${p(d.getHours())}:${p(d.getMinutes())}`;
  }

  /** Points as the gradebook shows them: at most two decimals. */
  function pts(p) {
    return String(Math.round(p * 100) / 100);
  }

  function grouped(code) {
    return (code.match(/.{1,3}/g) || []).join('-');
  }

  function question(id) {
    return state.sheet && state.sheet.questions.find((q) => q.id === id);
  }

  // ---- the assignment ---------------------------------------------------------------

  function showAbout() {
    const a = state.assignment;
    document.title = `${a.title} — dynlab`;
    $('title').textContent = a.title;
    $('crumb').textContent = a.title;
    const link = $('worksheet');
    link.textContent = state.sheet ? state.sheet.title : a.worksheet_id;
    if (state.activity) link.href = `/activities/${state.activity}/worksheet`;
    else link.removeAttribute('href');
    $('opens').textContent = when(a.opens_at);
    $('closes').textContent = when(a.closes_at);
    $('team-size').textContent = `${a.team_size} students`;
    $('attempts').textContent = a.attempts === 'worksheet'
      ? "the worksheet's" : `at most ${a.attempts.limit} per question`;
    const now = Date.now();
    const [cls, words] = now < a.opens_at ? ['upcoming', 'not open yet']
      : now < a.closes_at ? ['open', 'open for answers'] : ['closed', 'closed'];
    $('phase').className = `badge ${cls}`;
    $('phase').textContent = words;
    $('t-opens').value = localInput(a.opens_at);
    $('t-closes').value = localInput(a.closes_at);
    $('csv').href = `/api/assignments/${assignmentId}/gradebook.csv`;
  }

  async function saveTimes(ev) {
    ev.preventDefault();
    const opens = new Date($('t-opens').value).getTime();
    const closes = new Date($('t-closes').value).getTime();
    if (!Number.isFinite(opens) || !Number.isFinite(closes)) {
      say('times-msg', 'Choose both a date and a time.', 'error');
      return;
    }
    if (closes <= opens) {
      say('times-msg', 'It must close after it opens.', 'error');
      return;
    }
    try {
      state.assignment = await dynClass.api('PUT', `/api/assignments/${assignmentId}/times`,
        { opens_at: opens, closes_at: closes });
      showAbout();
      say('times-msg', `Saved: open from ${when(opens)} to ${when(closes)}.`, 'ok');
    } catch (e) {
      say('times-msg', e.message, 'error');
    }
  }

  // ---- teams --------------------------------------------------------------------------

  function unassigned() {
    const placed = new Set(state.teams.flatMap((t) => t.members.map((m) => m.student_id)));
    return state.cls.roster.filter((s) => !placed.has(s.id))
      .map((s) => ({ student_id: s.id, name: s.name }));
  }

  function teamOf(studentId) {
    const t = state.teams.find((x) => x.members.some((m) => m.student_id === studentId));
    return t ? t.id : null;
  }

  /** The "move to…" list of one student: every other team, and "no team". */
  function moveSelect(m, from) {
    const s = el('select', {
      id: `move-${m.student_id}`, class: 'move',
      'aria-label': `Move ${m.name} to another team`,
    }, el('option', { value: '', text: 'move to…' }));
    for (const t of state.teams) {
      if (t.id !== from) s.append(el('option', { value: String(t.id), text: t.name }));
    }
    if (from !== null) s.append(el('option', { value: 'none', text: 'no team' }));
    s.addEventListener('change', () => {
      if (!s.value) return;
      move(m.student_id, s.value === 'none' ? null : Number(s.value));
    });
    return s;
  }

  function memberList(members, from, empty) {
    const ul = el('ul', { class: 'members' });
    for (const m of members) {
      const li = el('li', { draggable: 'true', 'data-student': m.student_id },
        el('span', { class: 'grip', 'aria-hidden': 'true', text: '⠿' }),
        el('span', { class: 'name', text: m.name }),
        moveSelect(m, from));
      li.addEventListener('dragstart', (e) => {
        e.dataTransfer.setData('text/plain', String(m.student_id));
        e.dataTransfer.effectAllowed = 'move';
        li.classList.add('dragging');
      });
      li.addEventListener('dragend', () => li.classList.remove('dragging'));
      ul.append(li);
    }
    if (!members.length) ul.append(el('li', { class: 'empty', text: empty }));
    return ul;
  }

  /** A card takes a dropped student into its team (`teamId` null: out of every team). */
  function dropTarget(card, teamId) {
    card.addEventListener('dragover', (e) => {
      if (!e.dataTransfer.types.includes('text/plain')) return;
      e.preventDefault();
      e.dataTransfer.dropEffect = 'move';
      card.classList.add('drop');
    });
    card.addEventListener('dragleave', (e) => {
      if (!card.contains(e.relatedTarget)) card.classList.remove('drop');
    });
    card.addEventListener('drop', (e) => {
      e.preventDefault();
      card.classList.remove('drop');
      const sid = Number(e.dataTransfer.getData('text/plain'));
      if (Number.isInteger(sid) && sid > 0 && teamOf(sid) !== teamId) move(sid, teamId);
    });
  }

  function showTeams() {
    const size = state.assignment.team_size;
    const box = $('teams');
    box.replaceChildren();
    for (const t of state.teams) {
      const over = t.members.length > size;
      const card = el('article', {
        class: `card team${over ? ' over' : ''}`, id: `team-${t.id}`, 'data-team': t.id,
        'aria-labelledby': `team-h-${t.id}`,
      },
      el('header', {},
        el('h3', { id: `team-h-${t.id}`, text: t.name }),
        el('span', { class: 'count', text: `${t.members.length} / ${size}` })),
      el('p', { class: 'codes' }, 'code ', el('code', { text: grouped(t.code) }),
        ' · seed ', el('code', { text: t.seed })),
      memberList(t.members, t.id, 'no one yet'),
      over ? el('p', { class: 'warn', text: `Over the largest team (${size}): students joining are held to it, staff are not.` }) : null,
      el('p', { class: 'buttons' }, el('button', {
        type: 'button', class: 'small', id: `open-work-${t.id}`, text: 'See its work',
        onclick: () => openWork(t.id),
      })));
      dropTarget(card, t.id);
      box.append(card);
    }
    const free = unassigned();
    const none = el('article', {
      class: 'card team none', id: 'team-none', 'data-team': '', 'aria-labelledby': 'team-h-none',
    },
    el('header', {}, el('h3', { id: 'team-h-none', text: 'Without a team' }),
      el('span', { class: 'count', text: String(free.length) })),
    memberList(free, null, 'every student has a team'));
    dropTarget(none, null);
    box.append(none);

    const n = state.teams.length;
    $('teams-count').textContent = `${n} team${n === 1 ? '' : 's'}, ${free.length} student${free.length === 1 ? '' : 's'} without one`;
    const overs = state.teams.filter((t) => t.members.length > size).map((t) => t.name);
    say('teams-warn', overs.length
      ? `Over the largest team (${size}): ${overs.join(', ')}.` : '', overs.length ? 'warn' : '');
    $('random').disabled = free.length === 0;
    $('random').title = free.length ? `Put the ${free.length} students without a team into new teams of at most ${size}`
      : 'Every student has a team';
    const others = state.cls.assignments.filter((a) => a.id !== assignmentId);
    const pick = $('copy-from');
    const chosen = pick.value;
    pick.replaceChildren(...(others.length
      ? others.map((a) => el('option', { value: String(a.id), text: a.title }))
      : [el('option', { value: '', text: 'no other assignment' })]));
    if (others.some((a) => String(a.id) === chosen)) pick.value = chosen;
    pick.disabled = !others.length || n > 0;
    $('copy').disabled = pick.disabled;
    $('copy').title = n > 0 ? 'Teams are copied only into an assignment without teams' : '';
  }

  /** After a change to the teams: show them, and the gradebook that follows them. */
  async function teamsChanged(teams, message) {
    state.teams = teams;
    showTeams();
    say('teams-msg', message, 'ok');
    try {
      state.book = await dynClass.api('GET', `/api/assignments/${assignmentId}/gradebook`);
      showGrades();
      showStats();
    } catch (e) {
      say('teams-msg', `${message} (the gradebook could not be reloaded: ${e.message})`, 'error');
    }
  }

  function nameOf(studentId) {
    const s = state.cls.roster.find((x) => x.id === studentId);
    return s ? s.name : `student ${studentId}`;
  }

  async function move(studentId, teamId) {
    const to = teamId === null ? 'no team' : (state.teams.find((t) => t.id === teamId) || {}).name;
    try {
      const teams = await dynClass.api('POST', `/api/assignments/${assignmentId}/members`,
        { student_id: studentId, team_id: teamId });
      await teamsChanged(teams, `${nameOf(studentId)} moved to ${to}.`);
    } catch (e) {
      showTeams();
      say('teams-msg', `${nameOf(studentId)}: ${e.message}`, 'error');
    }
  }

  /** POST …/teams; true when the server made them. */
  async function makeTeams(body, what) {
    let teams;
    const before = state.teams.length;
    try {
      teams = await dynClass.api('POST', `/api/assignments/${assignmentId}/teams`, body);
    } catch (e) {
      say('teams-msg', e.message, 'error');
      return false;
    }
    await teamsChanged(teams, what(teams.length - before));
    return true;
  }

  // ---- the gradebook ------------------------------------------------------------------

  function teamButton(teamId, name) {
    return el('button', {
      type: 'button', class: 'link', text: name, title: `See ${name}'s work`,
      onclick: () => openWork(teamId),
    });
  }

  function showGrades() {
    const b = state.book;
    const max = Object.fromEntries(b.stats.map((s) => [s.question, s.max_points]));
    const qHead = (q) => el('th', { scope: 'col', class: 'num', title: question(q) ? question(q).text : q },
      el('code', { text: q }), el('span', { class: 'of', text: `/${pts(max[q])}` }));

    const tt = $('team-grades');
    tt.tHead.replaceChildren(el('tr', {}, el('th', { scope: 'col', text: 'Team' }),
      ...b.questions.map(qHead),
      el('th', { scope: 'col', class: 'num', text: `Total /${pts(b.max_total)}` }),
      el('th', { scope: 'col', class: 'num', text: 'Attempts' })));
    tt.tBodies[0].replaceChildren(...b.teams.map((t) => {
      const attempts = Object.values(t.questions).reduce((n, g) => n + g.attempts, 0);
      return el('tr', { 'data-team': t.team_id },
        el('th', { scope: 'row' }, teamButton(t.team_id, t.name),
          el('span', { class: 'who', text: t.members.join(', ') || 'no members' })),
        ...b.questions.map((q) => {
          const g = t.questions[q] || { points: 0, attempts: 0 };
          return el('td', { class: `num${g.points > 0 ? '' : ' ghost'}`, 'data-q': q },
            el('span', { class: 'points', text: pts(g.points) }),
            g.attempts ? el('span', { class: 'att', title: `${g.attempts} attempts`, text: ` (${g.attempts})` }) : null);
        }),
        el('td', { class: 'num total', text: pts(t.total) }),
        el('td', { class: 'num attempts', text: attempts }));
    }));
    if (!b.teams.length) {
      tt.tBodies[0].append(el('tr', {}, el('td', { colspan: b.questions.length + 3, class: 'ghost', text: 'No team yet.' })));
    }

    const st = $('student-grades');
    st.tHead.replaceChildren(el('tr', {},
      el('th', { scope: 'col', text: 'Student' }),
      el('th', { scope: 'col', class: 'sid', text: 'Student id' }),
      el('th', { scope: 'col', text: 'Team' }),
      el('th', { scope: 'col', class: 'num', text: `Total /${pts(b.max_total)}` }),
      el('th', { scope: 'col', class: 'num', text: 'Own attempts' })));
    st.tBodies[0].replaceChildren(...b.students.map((s) => el('tr', { 'data-student': s.student_id },
      el('th', { scope: 'row', text: s.name }),
      el('td', { class: 'sid', text: s.student_number || '—' }),
      el('td', { class: s.team ? 'team' : 'team ghost', text: s.team || 'no team' }),
      el('td', { class: 'num total', text: pts(s.total) }),
      el('td', { class: 'num attempts', text: s.attempts }))));
  }

  // ---- statistics ---------------------------------------------------------------------

  function quantile(sorted, p) {
    const i = (sorted.length - 1) * p;
    const lo = Math.floor(i);
    return sorted[lo] + (sorted[Math.min(lo + 1, sorted.length - 1)] - sorted[lo]) * (i - lo);
  }

  /**
   * Bins of the submitted values. The range is the bulk of them (within 6 robust
   * standard deviations of the median, 1.4826 × the median absolute deviation): a unit
   * slip (× 57.3 for degrees read as radians, × 1000 for grams as kilograms) would
   * otherwise squash every other answer into one bar, so those are counted in a bar at
   * each end instead. Rice's rule for the number of bins (2 n^⅓), 5 to 12.
   */
  function bins(values) {
    const v = values.filter(Number.isFinite).sort((a, b) => a - b);
    if (!v.length) return null;
    const med = quantile(v, 0.5);
    const mad = quantile(v.map((x) => Math.abs(x - med)).sort((a, b) => a - b), 0.5);
    const reach = mad > 0 ? 6 * 1.4826 * mad : Math.abs(med) * 0.5 || 1;
    const bulk = v.filter((x) => Math.abs(x - med) <= reach);
    let lo = bulk[0];
    let hi = bulk[bulk.length - 1];
    if (hi - lo <= 1e-12 * Math.max(Math.abs(lo), Math.abs(hi))) {
      const pad = Math.abs(lo) * 0.05 || 0.5;
      lo -= pad;
      hi += pad;
    }
    const k = Math.max(5, Math.min(12, Math.ceil(2 * Math.cbrt(bulk.length))));
    const width = (hi - lo) / k;
    const counts = new Array(k).fill(0);
    let below = 0;
    let above = 0;
    for (const x of v) {
      if (x < lo) below++;
      else if (x > hi) above++;
      else counts[Math.min(k - 1, Math.floor((x - lo) / width))]++;
    }
    return { lo, hi, width, counts, below, above, n: v.length };
  }

  function histogram(values) {
    const h = bins(values);
    if (!h) return el('p', { class: 'note', text: 'No number submitted yet.' });
    const top = Math.max(1, h.below, h.above, ...h.counts);
    const bars = el('div', { class: 'bars' });
    const bar = (count, cls, label) => {
      const b = el('div', { class: `bar ${cls}`, title: `${label}: ${count}`, 'data-count': count },
        el('span', { class: 'fill' }), el('span', { class: 'n', text: count || '' }));
      // The CSP allows styles set through the CSSOM (not a style attribute).
      b.firstChild.style.height = `${(100 * count) / top}%`;
      return b;
    };
    if (h.below) bars.append(bar(h.below, 'out', `below ${dyn.short(h.lo)}`));
    h.counts.forEach((c, i) => {
      const a = h.lo + i * h.width;
      bars.append(bar(c, '', `${dyn.short(a)} to ${dyn.short(a + h.width)}`));
    });
    if (h.above) bars.append(bar(h.above, 'out', `above ${dyn.short(h.hi)}`));
    const outside = h.below + h.above;
    const summary = `${h.n} values from ${dyn.short(h.lo)} to ${dyn.short(h.hi)}${outside ? `, ${outside} outside` : ''}`;
    return el('figure', { class: 'hist' },
      el('div', { class: 'plot', role: 'img', 'aria-label': `Histogram: ${summary}` }, bars),
      el('div', { class: 'axis', 'aria-hidden': 'true' },
        el('span', { text: h.below ? `< ${dyn.short(h.lo)}` : dyn.short(h.lo) }),
        el('span', { text: dyn.short((h.lo + h.hi) / 2) }),
        el('span', { text: h.above ? `> ${dyn.short(h.hi)}` : dyn.short(h.hi) })),
      el('figcaption', { text: `Submitted values, SI units: ${summary}.` }));
  }

  function showStats() {
    const b = state.book;
    const nTeams = b.teams.length;
    $('stats').replaceChildren(...b.stats.map((s) => {
      const q = question(s.question);
      const numeric = !q || q.type === 'numeric';
      const card = el('article', { class: 'card qstat', id: `stat-${s.question}`, 'data-question': s.question },
        el('h3', {}, el('code', { text: s.question }),
          el('span', { class: 'note', text: ` ${pts(s.max_points)} point${s.max_points === 1 ? '' : 's'}${q && q.unit ? ` · in ${q.unit}` : ''}` })),
        q ? el('p', { class: 'q-text', text: q.text }) : null,
        el('dl', { class: 'facts small' },
          el('div', {}, el('dt', { text: 'Mean score' }), el('dd', { class: 'mean', text: `${Math.round(100 * s.mean_score)} %` })),
          // A free-text answer uses no attempt: the counts would read 0.
          numeric ? el('div', {}, el('dt', { text: 'Teams tried' }), el('dd', { class: 'attempted', text: `${s.teams_attempted} of ${nTeams}` })) : null,
          numeric ? el('div', {}, el('dt', { text: 'Teams scoring' }), el('dd', { class: 'correct', text: `${s.teams_correct}` })) : null));
      if (numeric) {
        card.append(histogram(s.values));
      } else if (q && q.type === 'text') {
        const left = !s.teams_attempted ? 'none handed in yet'
          : s.awaiting_mark ? `${s.awaiting_mark} waiting in “To mark”` : 'every team’s latest one marked';
        card.append(el('p', { class: 'note', text: `Free-text answers: ${left}. Each team’s are in its work.` }));
      }
      if (s.common_wrong.length) {
        card.append(el('h4', { text: 'Most common wrong answers' }),
          el('ol', { class: 'wrong' }, ...s.common_wrong.map((w) => el('li', {},
            el('span', { class: 'answer', text: w.answer }),
            el('span', { class: 'count', text: ` × ${w.count}` }),
            w.diagnosis_message ? el('span', { class: 'diagnosis', 'data-kind': w.diagnosis, text: `This is ${w.diagnosis_message}` }) : null))));
      }
      return card;
    }));
  }

  // ---- marking free-text answers ------------------------------------------------------

  /** The most points a question gives (the gradebook's statistics), or null. */
  function maxPoints(q) {
    const s = state.book && state.book.stats.find((x) => x.question === q);
    return s ? s.max_points : null;
  }

  function teamName(teamId) {
    const t = state.teams.find((x) => x.id === teamId);
    return t ? t.name : `team ${teamId}`;
  }

  /** A mark in words: "1.5 of 2 points, marked by Prof. Gray". */
  function markWords(m, max) {
    return `${pts(m.points)}${max === null ? '' : ` of ${pts(max)}`} point${m.points === 1 && max === null ? '' : 's'}, marked by ${m.marked_by}`;
  }

  /**
   * The form that marks submission `s` (ids prefixed with `prefix`, unique on the page):
   * points from 0 to the question's, a comment, "Mark". A refusal shows beside the field
   * it names; `done(mark)` runs once the mark is stored.
   */
  function markForm(s, prefix, done) {
    const max = maxPoints(s.question);
    const id = `${prefix}-${s.id}`;
    const old = s.mark || null;
    const points = el('input', {
      id: `${id}-points`, type: 'number', min: '0', max: max === null ? null : String(max), step: 'any',
      inputmode: 'decimal', 'data-field': 'points', class: 'mark-points', required: true,
      value: old ? String(old.points) : null, 'aria-describedby': `err-${id}-points`,
    });
    const comment = el('textarea', {
      id: `${id}-comment`, rows: '2', maxlength: '2000', 'data-field': 'comment', class: 'mark-comment',
      placeholder: 'for the team (optional)', 'aria-describedby': `err-${id}-comment`,
    });
    if (old && old.comment) comment.value = old.comment;
    const form = el('form', { class: 'mark-form', id: `${id}-form`, novalidate: true, 'data-submission': s.id },
      el('div', { class: 'field points-field' },
        el('label', { for: points.id, text: 'Points' }),
        el('span', { class: 'points-of' }, points, max === null ? null : el('span', { class: 'of', text: ` of ${pts(max)}` })),
        el('p', { class: 'field-error', id: `err-${points.id}`, role: 'alert' })),
      el('div', { class: 'field comment-field' },
        el('label', { for: comment.id, text: 'Comment' }), comment,
        el('p', { class: 'field-error', id: `err-${comment.id}`, role: 'alert' })),
      el('p', { class: 'form-error', role: 'alert' }),
      el('p', { class: 'buttons' }, el('button', {
        type: 'submit', id: `${id}-submit`, class: 'primary', text: old ? 'Mark again' : 'Mark',
      })));
    dynClass.onSubmit(form, async () => {
      const p = points.value.trim() === '' ? NaN : Number(points.value);
      if (!Number.isFinite(p) || p < 0 || (max !== null && p > max)) {
        const e = new Error(max === null ? 'A number of points, 0 or more.' : `A number of points from 0 to ${pts(max)}.`);
        e.field = 'points';
        throw e;
      }
      const body = { points: p };
      if (comment.value.trim()) body.comment = comment.value;
      const mark = await dynClass.api('POST', `/api/submissions/${s.id}/mark`, body);
      await done(mark);
    });
    return form;
  }

  function showUnmarked() {
    const list = $('mark-list');
    const n = state.unmarked.length;
    $('mark-count').textContent = n ? `${n} answer${n === 1 ? '' : 's'}` : '';
    $('mark-none').hidden = n > 0;
    list.replaceChildren(...state.unmarked.map((s) => {
      const q = question(s.question);
      return el('li', { class: 'mark-item', id: `tomark-${s.id}`, 'data-submission': s.id, 'data-team': s.team_id },
        el('p', { class: 'mark-meta' },
          teamButton(s.team_id, teamName(s.team_id)),
          el('span', { class: 'who', text: ` · ${s.student_name} · ${when(s.created_at)}` })),
        el('p', { class: 'mark-q' }, el('code', { text: s.question }),
          q ? el('span', { class: 'q-text', text: ` ${q.text}` }) : null),
        el('blockquote', { class: 'mark-answer', text: s.answer }),
        markForm(s, 'tomark', (m) => marked(s, m)));
    }));
  }

  /** After a mark: the queue, the gradebook and (if open) the team's work again. */
  async function marked(s, m) {
    const words = `${teamName(s.team_id)}, ${s.question}: ${markWords(m, maxPoints(s.question))}.`;
    state.unmarked = state.unmarked.filter((x) => x.id !== s.id);
    showUnmarked();
    say('mark-msg', `Marked — ${words}`, 'ok');
    try {
      const [book, unmarked] = await Promise.all([
        dynClass.api('GET', `/api/assignments/${assignmentId}/gradebook`),
        dynClass.api('GET', `/api/assignments/${assignmentId}/unmarked`),
      ]);
      state.book = book;
      state.unmarked = unmarked;
      showGrades();
      showStats();
      showUnmarked();
    } catch (e) {
      say('mark-msg', `Marked — ${words} (the gradebook could not be reloaded: ${e.message})`, 'error');
    }
    if (!$('work').hidden && $('work').dataset.team === String(s.team_id)) openWork(s.team_id, true);
  }

  // ---- a team's work ------------------------------------------------------------------

  /** Opens the team's work (`again`: reloads it where it is, after a mark). */
  async function openWork(teamId, again) {
    const panel = $('work');
    panel.hidden = false;
    panel.dataset.team = String(teamId);
    panel.dataset.state = 'loading';
    if (!again) {
      $('work-body').replaceChildren();
      $('work-status').textContent = 'Loading…';
      $('work-status').className = 'status loading';
      panel.scrollIntoView({ block: 'start' });
      panel.focus({ preventScroll: true });
    }
    try {
      const w = await dynClass.api('GET', `/api/teams/${teamId}/work`);
      if (panel.dataset.team !== String(teamId)) return; // another team was asked for since
      $('work-body').replaceChildren();
      showWork(w);
      $('work-status').textContent = '';
      $('work-status').className = 'status';
      panel.dataset.state = 'ready';
    } catch (e) {
      $('work-status').textContent = `The team's work could not be loaded: ${e.message}`;
      $('work-status').className = 'status error';
      panel.dataset.state = 'error';
    }
  }

  function statusWords(s) {
    return s.replace(/_/g, ' ');
  }

  function showWork(w) {
    const t = w.team;
    $('work-h').textContent = `${t.name}: its work`;
    const body = $('work-body');
    const lab = state.activity
      ? el('a', { href: `/activities/${state.activity}/worksheet?seed=${t.seed}`, text: 'open its numbers in the lab' })
      : null;
    body.append(el('p', { class: 'codes' },
      t.members.length ? `${t.members.map((m) => m.name).join(', ')} · ` : 'no members · ',
      'code ', el('code', { text: grouped(t.code) }), ' · seed ', el('code', { text: t.seed }),
      lab ? ' · ' : null, lab));
    body.append(el('h3', { text: 'Its numbers' }),
      w.given.length
        ? el('ul', { class: 'given' }, ...w.given.map((g) => el('li', { 'data-param': g.param },
          el('code', { text: g.param }), ` = ${g.text}`)))
        : el('p', { class: 'note', text: 'The worksheet draws no numbers: every team has the same.' }));
    body.append(el('h3', { text: `Attempts (${w.submissions.length})` }));
    if (!w.submissions.length) {
      body.append(el('p', { class: 'note', text: 'No answer submitted yet.' }));
      return;
    }
    const rows = w.submissions.map((s) => {
      const v = s.verdict || {};
      const verdict = el('td', { class: 'verdict-cell' },
        el('span', { class: `badge ${s.status}`, text: statusWords(s.status) }), ' ',
        el('span', { class: 'message', text: v.message || '' }));
      if (v.key) verdict.append(el('span', { class: 'key' }, 'Key: ', el('strong', { text: v.key })));
      // A recorded (free-text) answer: its mark, and the form to mark it (again).
      const text = s.status === 'recorded';
      const max = text ? maxPoints(s.question) : null;
      if (text) {
        verdict.append(s.mark
          ? el('span', { class: 'mark' }, el('strong', { class: 'mark-points', text: markWords(s.mark, max) }),
            s.mark.comment ? el('span', { class: 'mark-comment-text', text: s.mark.comment }) : null)
          : el('span', { class: 'mark awaiting', text: 'not marked yet' }));
        verdict.append(el('details', { class: 'remark' },
          el('summary', { text: s.mark ? 'Mark again' : 'Mark it' }),
          markForm(s, 'remark', (m) => marked(s, m))));
      }
      // data-label: a phone shows each attempt as a block, the labels before the cells.
      return el('tr', { 'data-submission': s.id, class: s.counted ? '' : 'uncounted' },
        el('td', { class: 'when', text: when(s.created_at, true) }),
        el('td', { class: 'who', 'data-label': 'Who', text: s.student_name }),
        el('td', { class: 'question', 'data-label': 'Question' }, el('code', { text: s.question })),
        el('td', { class: 'answer', 'data-label': 'Answer', text: s.answer }),
        verdict,
        el('td', {
          class: 'num points', 'data-label': 'Points',
          text: text ? (s.mark ? `${pts(s.mark.points)} / ${pts(max)}` : `— / ${pts(max)}`)
            : v.max_points !== undefined ? `${pts(s.points)} / ${pts(v.max_points)}` : pts(s.points),
        }));
    });
    body.append(el('div', { class: 'table-wrap' }, el('table', { class: 'results attempts stack', id: 'work-attempts' },
      el('thead', {}, el('tr', {}, ...['When', 'Who', 'Question', 'Answer', 'Verdict', 'Points']
        .map((h) => el('th', { scope: 'col', text: h })))),
      el('tbody', {}, ...rows))));
  }

  // ---- start --------------------------------------------------------------------------

  /** The catalogue's activity and the lab's words for the questions, when it has them. */
  async function describeSheet() {
    try {
      const list = await dynClass.api('GET', '/api/catalog');
      const entry = list.find((w) => w.id === state.assignment.worksheet_id);
      if (!entry) return;
      state.activity = entry.activity;
      const seed = state.teams.length ? state.teams[0].seed : 0;
      state.sheet = await dynClass.api('GET', `/api/worksheets/${encodeURIComponent(entry.id)}?seed=${seed}`);
    } catch (_) {
      // The page works without the words: question ids stand in.
      state.sheet = null;
    }
  }

  async function start() {
    $('times-form').addEventListener('submit', saveTimes);
    $('random').addEventListener('click', () => makeTeams({ random: true },
      (n) => `${n} new team${n === 1 ? '' : 's'}, at random.`));
    $('copy').addEventListener('click', () => {
      const from = Number($('copy-from').value);
      const name = $('copy-from').selectedOptions[0].textContent;
      makeTeams({ copy_from: from }, (n) => `${n} teams copied from ${name}.`);
    });
    $('team-form').addEventListener('submit', (ev) => {
      ev.preventDefault();
      const name = $('team-name').value.trim();
      if (!name) {
        say('teams-msg', 'Give the new team a name.', 'error');
        return;
      }
      makeTeams({ name }, () => `Team ${name} made: move students into it.`)
        .then((made) => { if (made) $('team-name').value = ''; });
    });
    $('work-close').addEventListener('click', () => { $('work').hidden = true; });
    try {
      const me = await dynClass.session();
      if (!me.signed_in || me.kind !== 'staff') {
        status('', 'error');
        $('status').append('This page is for the class\'s staff: ', el('a', { href: '/class', text: 'sign in' }), ' first.');
        document.body.dataset.state = 'error';
        return;
      }
      const [a, book, unmarked] = await Promise.all([
        dynClass.api('GET', `/api/assignments/${assignmentId}`),
        dynClass.api('GET', `/api/assignments/${assignmentId}/gradebook`),
        dynClass.api('GET', `/api/assignments/${assignmentId}/unmarked`),
      ]);
      state.assignment = a.assignment;
      state.teams = a.teams;
      state.book = book;
      state.unmarked = unmarked;
      const [cls] = await Promise.all([
        dynClass.api('GET', `/api/classes/${state.assignment.class_id}`),
        describeSheet(),
      ]);
      state.cls = cls;
      $('crumb-class').textContent = cls.class.name;
      $('crumb-class').href = `/class/classes/${cls.class.id}`;
      for (const e of document.querySelectorAll('[data-role="instructor"]')) {
        e.hidden = cls.class.role !== 'instructor';
      }
      showAbout();
      showTeams();
      showUnmarked();
      showGrades();
      showStats();
      $('page').hidden = false;
      status('', '');
      document.body.dataset.state = 'ready';
    } catch (e) {
      status(e.status === 404 ? 'No such assignment in your classes.' : `The assignment could not be loaded: ${e.message}`, 'error');
      document.body.dataset.state = 'error';
    }
  }

  start();
})();
