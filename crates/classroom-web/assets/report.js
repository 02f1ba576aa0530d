// Team reports (templates/report.html): one team's (`/class/teams/{id}/report`, GET
// /api/teams/{id}/report) or every team's of an assignment (`/class/assignments/{id}/
// reports`, GET /api/assignments/{id}/reports, for the staff). Each shows the team's
// variant, its members and roles (and the staff's changes of them), every question with
// the team's last answer and verdict, its attempts (who, when), the mark of a written
// answer, the key once the question is closed (a student's verdicts carry it only then),
// the team's notes and the staff's messages.
'use strict';

(function () {
  const $ = (id) => document.getElementById(id);
  const el = dyn.el;
  const parts = location.pathname.split('/').filter(Boolean); // class, teams|assignments, ID, report(s)
  const kind = parts[1];
  const id = parts[2];
  const when = (ms) => new Date(ms).toLocaleString([], { dateStyle: 'medium', timeStyle: 'short' });
  const pts = (x) => String(Math.round((x || 0) * 100) / 100);

  function setStatus(k, text) {
    const s = $('status');
    s.className = `status ${k}`;
    s.textContent = text;
    document.body.dataset.state = k === 'error' ? 'error' : k === 'ready' ? 'ready' : 'loading';
  }

  /** An answer as written on the sheet: a choice's words, a plot's title. */
  function shown(q, text) {
    if (q.type === 'choice') {
      const i = Number(text) - 1;
      return q.choices[i] === undefined ? text : `(${String.fromCharCode(97 + i)}) ${q.choices[i]}`;
    }
    if (q.type === 'plot') {
      const p = q.plots.find((x) => x.id === text);
      return p ? `the plot “${p.title}”` : text;
    }
    return text;
  }

  function report(r) {
    const roleOf = (sid) => {
      const m = r.roles.members.find((x) => x.student_id === sid);
      return m && m.roles.length ? m.roles.join(', ') : '';
    };
    const subs = r.work.submissions || [];
    const article = el('article', { class: 'report', 'data-team': r.team.name },
      el('h1', { text: `${r.assignment.title} — team ${r.team.name}` }),
      el('p', { class: 'meta', text: `${r.sheet.title} · variant ${r.sheet.seed} · printed ${when(Date.now())}` }));
    // Members and roles.
    article.append(el('h2', { text: 'Team' }));
    const members = el('table', {}, el('tr', {}, el('th', { text: 'member' }), el('th', { text: 'role' }), el('th', { text: 'answers handed in' })));
    for (const m of r.team.members) {
      members.append(el('tr', {}, el('td', { text: m.name }), el('td', { text: roleOf(m.student_id) || '—' }),
        el('td', { text: String(subs.filter((s) => s.student_id === m.student_id).length) })));
    }
    article.append(members);
    if (r.role_changes.length) {
      const nameOf = (sid) => (r.team.members.find((m) => m.student_id === Number(sid)) || { name: `student ${sid}` }).name;
      article.append(el('p', { class: 'meta', text: 'Roles given by the staff: ' + r.role_changes.map((c) =>
        `${when(c.at)} by ${c.by}: ${Object.entries(c.roles).map(([sid, list]) => `${nameOf(sid)} ${list.join(', ')}`).join('; ')}`).join(' · ') }));
    }
    // The variant.
    article.append(el('h2', { text: 'Your numbers' }), el('p', { text: r.sheet.intro }));
    if (r.sheet.given.length) {
      article.append(el('p', { class: 'meta', text: r.sheet.given.map((g) => `${g.param} = ${g.text}`).join(', ') }));
    }
    // The questions.
    article.append(el('h2', { text: 'Answers' }));
    let total = 0;
    r.sheet.questions.forEach((q, i) => {
      const mine = subs.filter((s) => s.question === q.id);
      const last = mine[mine.length - 1];
      const best = mine.reduce((b, s) => Math.max(b, s.status === 'recorded' ? (s.mark ? s.mark.points : 0) : s.points), 0);
      const points = q.type === 'text' ? (last && last.mark ? last.mark.points : 0) : best;
      total += points;
      const box = el('section', { class: 'r-question', 'data-question': q.id },
        el('p', { class: 'q-text' }, el('strong', { text: `${i + 1}. ` }), q.text, el('span', { class: 'meta', text: ` (${pts(points)} of ${pts(q.points)} point${q.points === 1 ? '' : 's'})` })));
      if (last) {
        const v = last.verdict || {};
        box.append(el('p', { class: 'r-final' }, 'Answer: ', el('strong', { text: shown(q, last.answer) }), ' ',
          el('span', { class: `r-status ${last.status}`, text: last.status.replace(/_/g, ' ') }), ' ', el('span', { class: 'meta', text: v.message || '' })));
        if (v.key) box.append(el('p', { class: 'r-key' }, 'Key: ', el('strong', { text: v.key })));
        if (last.mark) {
          box.append(el('p', { class: 'r-key', text: `Mark: ${pts(last.mark.points)} of ${pts(q.points)} — ${last.mark.marked_by}${last.mark.comment ? `: ${last.mark.comment}` : ''}` }));
        }
        if (mine.length > 1) {
          box.append(el('ol', { class: 'r-attempts' }, ...mine.map((s) => el('li', {
            text: `${shown(q, s.answer)} — ${s.status.replace(/_/g, ' ')}, by ${s.student_name}, ${when(s.created_at)}`,
          }))));
        }
      } else {
        box.append(el('p', { class: 'r-final meta', text: 'Not answered.' }));
      }
      const notes = r.notes.filter((n) => n.question === q.id);
      if (notes.length) {
        box.append(el('p', { class: 'meta', text: 'Notes:' }), el('ul', { class: 'r-notes' }, ...notes.map((n) => el('li', {
          text: `${n.by.name}${n.by.kind === 'staff' ? ' (instructor)' : ''}: ${n.text}`,
        }))));
      }
      article.append(box);
    });
    article.append(el('p', { class: 'r-total' }, el('strong', { text: `Score: ${pts(total)} of ${pts(r.sheet.points)} points` })));
    if (r.messages.length) {
      article.append(el('h2', { text: 'Messages from the staff' }), el('ul', { class: 'r-notes' }, ...r.messages.map((m) => el('li', {
        text: `${when(m.at)}, ${m.by.name}${m.team_id === null ? ' (to every team)' : ''}: ${m.text}`,
      }))));
    }
    return article;
  }

  async function start() {
    $('print').addEventListener('click', () => window.print());
    let list;
    try {
      if (kind === 'teams') list = [await dynClass.api('GET', `/api/teams/${encodeURIComponent(id)}/report`)];
      else list = (await dynClass.api('GET', `/api/assignments/${encodeURIComponent(id)}/reports`)).reports;
    } catch (e) {
      setStatus('error', e.status === 404 ? 'No such team or assignment among yours.'
        : e.status === 401 ? 'Sign in first, on the classroom page.' : 'The report did not load: ' + e.message);
      return;
    }
    const box = $('reports');
    for (const r of list) box.append(report(r));
    if (list.length) {
      const a = list[0].assignment;
      $('crumb-assignment').textContent = a.title;
      document.title = `${kind === 'teams' ? `Team ${list[0].team.name}` : 'Every team'}: ${a.title} — dynlab`;
      $('crumb').textContent = kind === 'teams' ? `Team ${list[0].team.name}` : 'Every team’s report';
    }
    setStatus('ready', list.length ? '' : 'No team yet.');
  }
  start();
})();
