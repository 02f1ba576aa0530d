// The worksheet page: the activity page (activity.js) with the team's numbers as its
// parameters, and the worksheet's questions beside it, checked by the server.
//
// This script runs before activity.js and makes the team's variant the page's source of
// parameters (window.dynSource): the form starts from the worksheet's numbers in their
// shown units ("15 deg"), each such field says so (and says "what if" once changed), and
// "Reset" goes back to them.
//
// Where the sheet comes from and where answers go is a backend. A page script may set
// `window.dynWorksheetBackend` before this one runs (the classroom's assignment page,
// whose answers the classroom keeps per team); otherwise it is self-study:
//
//   activity        the activity's id when known before load() (else the sheet's)
//   load()          → {sheet, progress}: the sheet as GET /api/worksheets/{id}?seed=N
//                     answers it, and the progress: a list of {question, verdict,
//                     answer, attempts?}, or a function answering a promise of one
//                     (an attempt: {who, mine, answer, status, message, at, mark?},
//                     mark: {text, comment?, awaiting?}, the staff's mark in words)
//                     (asked once the questions are shown), or null
//   submit(q, text) → the verdict of that answer (the backend keeps what counted)
//   watch(f)        optional: the backend calls f({progress, readOnly}) when the
//                   progress changed elsewhere (a teammate's answer)
//   readOnly        optional: why answers cannot be handed in now (null: they can)
//   keepInUrl()     what the page's URL keeps besides the values the student changed
//   onDetail(d)     optional: after the activity's description is shown
//   onError(e)      optional: true when it showed a failure to load itself
//   notes           optional: {reset, given, written}: words of the page's buttons
//   onParams(qs)    optional: the form's whole query after each run (a team room shares it)
//   onView(v)       optional: the overlays or the animation changed ({overlays, t, playing})
//   onDraft(q, t)   optional: the student typed or picked `t` as the answer to q
//   onFocus(q)      optional: the student moved into question q
//
// The page offers `window.dynSheet` to a backend that shares the sheet live:
// setDraft(q, text) puts a teammate's draft in the answer box unless the student has
// typed there (true when it did), and the event `dyn:sheet` on document says the
// questions are on the page.
//
// Self-study keeps progress in this browser (localStorage, one entry per worksheet and
// seed): the texts typed per question, oldest first, which is the engine's History. Each
// check sends it; the server replays it through the worksheet engine's check_answer and
// answers the verdict, with the key only once the question is closed. The URL keeps
// ?seed=N, so a link reproduces the numbers. Nothing here judges an answer.
'use strict';

(function () {
  const $ = (sel) => document.querySelector(sel);
  const enc = encodeURIComponent;

  /** Self-study: the seed in the URL, the answers in this browser. */
  function selfStudy() {
    const parts = location.pathname.split('/').filter(Boolean); // activities, ID, worksheet
    const activityId = decodeURIComponent(parts[1] || '');

    /** A short seed for a new team: short links, easy to read out in class. */
    const randomSeed = (not) => {
      for (;;) {
        const s = 1 + Math.floor(Math.random() * 999999);
        if (String(s) !== not) return s;
      }
    };

    const query = new URLSearchParams(location.search);
    let seedText = (query.get('seed') || '').trim();
    if (seedText === '') {
      seedText = String(randomSeed(''));
      query.delete('seed');
      const rest = query.toString();
      history.replaceState(null, '', `${location.pathname}?seed=${seedText}${rest ? '&' + rest : ''}`);
    }
    $('#ws-seed').textContent = seedText;

    let sheet = null;
    let kept = { answers: {} }; // the engine's History
    const storeKey = () => `dynlab.worksheet.${sheet.id}.${sheet.seed}`;

    function loadHistory() {
      let raw = null;
      try {
        raw = localStorage.getItem(storeKey());
      } catch (_) {
        raw = null;
      }
      if (!raw) return { answers: {} };
      try {
        const h = JSON.parse(raw);
        const answers = {};
        const ids = new Set(sheet.questions.map((q) => q.id));
        for (const [q, texts] of Object.entries((h && h.answers) || {})) {
          if (ids.has(q) && Array.isArray(texts)) answers[q] = texts.filter((t) => typeof t === 'string');
        }
        return { answers };
      } catch (_) {
        return { answers: {} };
      }
    }

    function saveHistory() {
      try {
        localStorage.setItem(storeKey(), JSON.stringify(kept));
      } catch (_) {
        $('#ws-about').prepend(dyn.el('strong', { text: 'This browser does not keep your answers (storage is off or full): they are lost on reload. ' }));
      }
    }

    const post = (route, body) => dyn.fetchJson(`/api/worksheets/${enc(sheet.id)}/${route}`, {
      method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
    });

    /** After a reload: each question's verdict on its last answer, replayed by the server. */
    async function replay() {
      const p = await post('progress', { seed: sheet.seed, history: kept });
      return p.questions.map(({ question, verdict }) => {
        const texts = kept.answers[question] || [];
        return { question, verdict, answer: texts.length ? texts[texts.length - 1] : undefined };
      });
    }

    $('#new-numbers').addEventListener('click', () => {
      location.assign(`${location.pathname}?seed=${randomSeed(seedText)}`);
    });
    $('#ws-forget').addEventListener('click', () => {
      if (!sheet) return;
      if (!window.confirm('Forget every answer of this seed in this browser and start over?')) return;
      try { localStorage.removeItem(storeKey()); } catch (_) { /* nothing kept anyway */ }
      location.reload();
    });

    return {
      activity: activityId,
      async load() {
        const list = await dyn.fetchJson('/api/worksheets');
        const entry = list.find((w) => w.activity === activityId);
        if (!entry) throw new Error(`the activity '${activityId}' has no worksheet`);
        sheet = await dyn.fetchJson(`/api/worksheets/${enc(entry.id)}?seed=${enc(seedText)}`);
        kept = loadHistory();
        const any = Object.values(kept.answers).some((t) => t.length);
        return { sheet, progress: any ? replay : null };
      },
      async submit(question, answer) {
        const v = await post('check', { seed: sheet.seed, question, history: kept, answer });
        // What counted is kept (an unreadable answer costs nothing and is not kept).
        if (v.counted || v.status === 'recorded') {
          (kept.answers[question] = kept.answers[question] || []).push(answer);
          saveHistory();
        }
        return v;
      },
      readOnly: null,
      keepInUrl: () => new URLSearchParams({ seed: seedText }),
    };
  }

  const backend = window.dynWorksheetBackend || selfStudy();
  const notes = Object.assign({
    reset: 'Reset to your numbers',
    given: 'Drawn for your team',
    written: 'written answers are kept for you to compare; in a class the instructor marks them',
  }, backend.notes || {});

  const state = {
    activity: backend.activity || null,
    sheet: null,
    loadError: null,
    verdicts: {}, // question id -> the last verdict shown
    filled: {}, // question id -> the answer text this page last put in or sent
    busy: {}, // question id -> true while its answer is being checked
    readOnly: null,
  };

  function setStatus(kind, message) {
    const st = $('#ws-status');
    st.textContent = message || '';
    st.className = 'status ' + kind;
    document.body.dataset.sheet = kind;
  }

  // ---- the source of the activity page's parameters ---------------------------------------

  const sheetParams = () => new URLSearchParams((state.sheet && state.sheet.params) || {});
  /** The model file of a worksheet on a model (null for one of dynlab's activities). */
  const modelText = () => (state.sheet && state.sheet.model) || null;

  window.dynSource = {
    name: () => state.activity,
    async detail() {
      if (state.activity) {
        const [detail] = await Promise.all([
          dyn.fetchJson(`/api/activities/${enc(state.activity)}`),
          loadSheet(),
        ]);
        return detail;
      }
      // The activity is the sheet's: it comes first.
      await loadSheet();
      if (!state.sheet) throw state.loadError;
      state.activity = state.sheet.activity;
      // A worksheet on a model file: the page is the model's (the model API runs it).
      if (modelText()) {
        return dyn.fetchJson('/api/models/detail', {
          method: 'POST',
          headers: { 'Content-Type': 'application/json' },
          body: JSON.stringify({ model: modelText() }),
        });
      }
      return dyn.fetchJson(`/api/activities/${enc(state.activity)}`);
    },
    url: (kind) => (modelText() ? `/api/models/${kind}` : `/api/activities/${enc(state.activity)}/${kind}`),
    body: (b) => (modelText() ? { model: modelText(), ...b } : b),
    // The URL keeps what the backend keeps and what the student changed from the team's
    // numbers; each field of the team's numbers says whether it still holds them.
    syncUrl(qs) {
      if (backend.onParams) backend.onParams(qs);
      const mine = sheetParams();
      const out = backend.keepInUrl();
      for (const [k, v] of new URLSearchParams(qs)) if (mine.get(k) !== v) out.set(k, v);
      const s = out.toString();
      history.replaceState(null, '', s ? `${location.pathname}?${s}` : location.pathname);
      markTeamNumbers();
    },
    onDetail(detail) {
      const crumb = $('#crumb-activity');
      if (crumb) crumb.href = modelText() ? '/models' : `/activities/${enc(state.activity)}`;
      document.title = `Worksheet: ${detail.title} — dynlab`;
      if (backend.onDetail) backend.onDetail(detail);
    },
    onError: (e) => Boolean(backend.onError && backend.onError(e)),
    // The team's numbers, then what the URL changes (the seed is not a parameter; on a
    // locked sheet, not the team's numbers either).
    query() {
      const q = sheetParams();
      const fixed = state.sheet && state.sheet.lock ? new Set(q.keys()) : new Set();
      for (const [k, v] of new URLSearchParams(location.search)) {
        if (k !== 'seed' && !fixed.has(k)) q.set(k, v);
      }
      return q;
    },
    preset: () => sheetParams(),
    onView: (v) => { if (backend.onView) backend.onView(v); },
  };
  $('#reset').textContent = notes.reset;

  /** Beside each field the worksheet sets: its value for this team, and "what if" once
   * the student has changed it (the questions are about the team's numbers). */
  function markTeamNumbers() {
    if (!state.sheet) return;
    const drawn = new Set(state.sheet.given.map((g) => g.param));
    for (const [name, text] of sheetParams()) {
      const row = document.querySelector(`#params .field[data-param="${CSS.escape(name)}"]`);
      const input = document.getElementById('in-' + name);
      if (!row || !input) continue;
      let note = document.getElementById('team-' + name);
      if (!note) {
        note = dyn.el('p', { class: 'team-value', id: 'team-' + name });
        row.insertBefore(note, row.querySelector('.hint'));
        row.classList.add('team-number');
      }
      const whose = drawn.has(name) ? "your team's number" : "the worksheet's value";
      if (state.sheet.lock) {
        // Fixed by the worksheet: the field shows the team's number and cannot change.
        input.value = text;
        input.readOnly = true;
        const slider = document.getElementById('sl-' + name);
        if (slider) slider.disabled = true;
        row.classList.add('locked');
        note.textContent = '';
        note.append(`${whose[0].toUpperCase()}${whose.slice(1)}, fixed by the worksheet: `,
          dyn.el('strong', { text }));
        continue;
      }
      const changed = input.value.trim() !== text.trim();
      row.classList.toggle('what-if', changed);
      note.textContent = '';
      note.append(changed ? `What if? The questions are about ${whose}, ` : `${whose[0].toUpperCase()}${whose.slice(1)}: `,
        dyn.el('strong', { text }), changed ? ' (Reset returns to it).' : '');
    }
  }

  // ---- the questions ------------------------------------------------------------------------

  const prettyUnit = (u) => u.replace(/\^2/g, '²').replace(/\^3/g, '³').replace(/\*/g, '·');
  const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;
  /** Points to two decimals (a third of a point is 0.33). */
  const pts = (v) => String(Number((v || 0).toFixed(2)));
  const question = (id) => state.sheet.questions.find((x) => x.id === id);

  async function loadSheet() {
    setStatus('loading', 'Loading the questions…');
    let loaded;
    try {
      loaded = await backend.load();
      state.sheet = loaded.sheet;
    } catch (e) {
      state.loadError = e;
      setStatus('error', 'No worksheet: ' + (e.field ? `${e.field} — ` : '') + e.message);
      return;
    }
    showSheet();
    let progress = loaded.progress;
    if (typeof progress === 'function') {
      setStatus('loading', 'Restoring your answers…');
      try {
        progress = await progress();
      } catch (e) {
        setStatus('error', 'Your answers could not be restored: ' + (e.field ? `${e.field} — ` : '') + e.message);
        return;
      }
    }
    showProgress({ progress, readOnly: backend.readOnly });
    setStatus('ready', '');
    if (backend.watch) backend.watch(showProgress);
  }

  function showSheet() {
    const s = state.sheet;
    $('#ws-title').textContent = s.title;
    const seed = $('#ws-seed');
    if (seed) seed.textContent = String(s.seed);
    $('#ws-intro').textContent = s.intro;
    $('#ws-given').textContent = s.given.length
      ? `${notes.given}: ` + s.given.map((g) => `${g.param} = ${g.text}`).join(', ') + ' (already set in the parameters).'
      : '';
    const list = $('#questions');
    list.textContent = '';
    s.questions.forEach((q) => list.append(questionItem(q)));
    showScore();
    document.dispatchEvent(new CustomEvent('dyn:sheet'));
  }

  window.dynSheet = {
    setDraft(id, text) {
      const q = state.sheet && question(id);
      if (!q || state.busy[q.id] || !mayFill(q)) return false;
      setAnswerText(q, text);
      state.filled[q.id] = text;
      return true;
    },
  };

  function questionItem(q) {
    const inputId = `ans-${q.id}`;
    const meta = `${plural(q.points, 'point')} · ${plural(q.attempts, 'attempt')}`;
    let field;
    if (q.type === 'choice') {
      field = dyn.el('div', { class: 'choices', role: 'radiogroup', 'aria-label': `choices for ${q.id}` });
      q.choices.forEach((c, i) => {
        const id = `${inputId}-${i + 1}`;
        field.append(dyn.el('label', { for: id, class: 'choice' },
          dyn.el('input', { type: 'radio', id, name: inputId, value: String(i + 1) }),
          ` (${String.fromCharCode(97 + i)}) ${c}`));
      });
    } else if (q.type === 'plot') {
      const select = dyn.el('select', { id: inputId, 'aria-label': `the plot for ${q.id}` },
        dyn.el('option', { value: '', text: 'choose a plot…' }));
      for (const p of q.plots) select.append(dyn.el('option', { value: p.id, text: p.title }));
      field = select;
    } else if (q.type === 'text') {
      field = dyn.el('textarea', { id: inputId, rows: 3, 'aria-label': `your answer to ${q.id}` });
    } else {
      const unit = q.unit ? prettyUnit(q.unit) : '';
      field = dyn.el('div', { class: 'input-line' },
        dyn.el('input', {
          id: inputId, type: 'text', autocomplete: 'off', spellcheck: 'false', inputmode: 'text',
          'aria-label': `your answer to ${q.id}${unit ? ' in ' + unit : ''}`,
          placeholder: 'your answer',
          onkeydown: (e) => { if (e.key === 'Enter') { e.preventDefault(); check(q); } },
        }),
        dyn.el('span', { class: 'unit', text: unit || '(no unit)' }));
    }
    const button = dyn.el('button', {
      type: 'button', id: `check-${q.id}`, class: 'check',
      text: q.type === 'text' ? 'Save' : 'Check',
      onclick: () => check(q),
    });
    const item = dyn.el('li', { class: 'question', id: `q-${q.id}`, 'data-question': q.id },
      dyn.el('p', { class: 'q-text' }, q.text, ' ', dyn.el('span', { class: 'note', text: `(${meta})` })),
      dyn.el('div', { class: 'answer-line' }, field, button),
      dyn.el('p', { class: 'verdict', id: `verdict-${q.id}`, role: 'status', 'aria-live': 'polite' }),
      dyn.el('p', { class: 'key', id: `key-${q.id}`, hidden: true }));
    if (backend.onDraft) {
      const typed = () => backend.onDraft(q.id, answerText(q));
      field.addEventListener('input', typed);
      field.addEventListener('change', typed);
    }
    if (backend.onFocus) item.addEventListener('focusin', () => backend.onFocus(q.id));
    return item;
  }

  function answerText(q) {
    if (q.type === 'choice') {
      const picked = document.querySelector(`input[name="${CSS.escape('ans-' + q.id)}"]:checked`);
      return picked ? picked.value : '';
    }
    return document.getElementById(`ans-${q.id}`).value;
  }

  function setAnswerText(q, text) {
    if (q.type === 'choice') {
      const r = document.getElementById(`ans-${q.id}-${text}`);
      if (r) r.checked = true;
      return;
    }
    const el = document.getElementById(`ans-${q.id}`);
    if (q.type === 'plot' && ![...el.options].some((o) => o.value === text)) return;
    el.value = text;
  }

  /** An answer as the student would read it: a choice's letter and words, a plot's title. */
  function answerLabel(q, text) {
    if (q.type === 'choice') {
      const i = Number(text) - 1;
      return q.choices[i] === undefined ? text : `(${String.fromCharCode(97 + i)}) ${q.choices[i]}`;
    }
    if (q.type === 'plot') {
      const p = q.plots.find((x) => x.id === text);
      return p ? p.title : text;
    }
    return text;
  }

  function showVerdict(q, v) {
    const item = document.getElementById(`q-${q.id}`);
    const p = document.getElementById(`verdict-${q.id}`);
    p.className = `verdict ${v.status}`;
    p.dataset.status = v.status;
    p.textContent = '';
    p.append(dyn.el('span', { class: 'message', text: v.message }));
    if (v.status !== 'recorded' && v.status !== 'invalid') {
      const used = v.attempts - v.attempts_left;
      const earned = v.credit > 0 || v.closed
        ? ` · earned ${pts(v.points)} of ${pts(v.max_points)} ${v.max_points === 1 ? 'point' : 'points'}`
        : '';
      p.append(dyn.el('span', { class: 'tally', text: `Attempts used: ${used} of ${v.attempts}${earned}` }));
    }
    const key = document.getElementById(`key-${q.id}`);
    if (v.key) {
      key.textContent = '';
      key.append('Key: ', dyn.el('strong', { text: v.key }));
      key.hidden = false;
    }
    item.classList.toggle('closed', Boolean(v.closed));
    item.dataset.status = v.status;
    item.querySelectorAll('input, select, textarea, button.check').forEach((e) => { e.disabled = Boolean(v.closed); });
  }

  /** The attempts made on `q` so far, each with who handed it in (the classroom's). */
  function showAttempts(q, attempts) {
    const item = document.getElementById(`q-${q.id}`);
    let box = document.getElementById(`attempts-${q.id}`);
    if (!attempts.length) {
      if (box) box.remove();
      return;
    }
    if (!box) {
      box = dyn.el('details', { class: 'attempts', id: `attempts-${q.id}`, open: true },
        dyn.el('summary'), dyn.el('ol'));
      item.append(box);
    }
    box.querySelector('summary').textContent = `Your team's answers (${attempts.length})`;
    const list = box.querySelector('ol');
    list.textContent = '';
    for (const a of attempts) {
      const when = a.at ? new Date(a.at).toLocaleTimeString([], { hour: '2-digit', minute: '2-digit' }) : '';
      list.append(dyn.el('li', { class: `attempt ${a.status}`, 'data-status': a.status },
        dyn.el('span', { class: 'a-answer', text: answerLabel(q, a.answer) }),
        dyn.el('span', { class: 'a-who', text: ` — submitted by ${a.who}${a.mine ? ' (you)' : ''}${when ? ' at ' + when : ''}` }),
        dyn.el('span', { class: 'a-message', text: a.message }),
        a.mark ? dyn.el('span', { class: `a-mark${a.mark.awaiting ? ' awaiting' : ''}`, text: a.mark.text }) : null,
        a.mark && a.mark.comment ? dyn.el('span', { class: 'a-comment', text: a.mark.comment }) : null));
    }
  }

  /** The page's place in the work: what each question holds now, and whether answers can
   * still be handed in. A field the student is typing in is left alone. */
  function showProgress({ progress, readOnly }) {
    if (!state.sheet) return;
    for (const item of progress || []) {
      const q = question(item.question);
      if (!q || state.busy[q.id]) continue;
      if (item.verdict) {
        if (item.answer !== undefined && mayFill(q)) {
          setAnswerText(q, item.answer);
          state.filled[q.id] = item.answer;
        }
        state.verdicts[q.id] = item.verdict;
        showVerdict(q, item.verdict);
      }
      if (item.attempts) showAttempts(q, item.attempts);
    }
    state.readOnly = readOnly || null;
    showReadOnly();
    showScore();
  }

  /** True when the answer box of `q` holds nothing the student typed since this page
   * last filled it (and they are not typing in it). */
  function mayFill(q) {
    const line = document.querySelector(`#q-${CSS.escape(q.id)} .answer-line`);
    if (line && line.contains(document.activeElement)) return false;
    const now = answerText(q);
    return now === '' || now === state.filled[q.id];
  }

  function showReadOnly() {
    let note = $('#ws-closed');
    if (state.readOnly && !note) {
      note = dyn.el('p', { id: 'ws-closed', class: 'ws-closed', role: 'status' });
      $('#questions').before(note);
    }
    if (note) {
      note.textContent = state.readOnly || '';
      note.hidden = !state.readOnly;
    }
    if (!state.readOnly) return;
    document.querySelectorAll('#questions input, #questions select, #questions textarea, #questions button.check')
      .forEach((e) => { e.disabled = true; });
  }

  function showScore() {
    const s = state.sheet;
    const verdicts = Object.values(state.verdicts);
    const points = verdicts.reduce((sum, v) => sum + (v.points || 0), 0);
    const closed = verdicts.filter((v) => v.closed).length;
    const score = $('#ws-score');
    score.textContent = `Score: ${pts(points)} of ${pts(s.points)} points · ${closed} of ${s.questions.length} questions done`;
    if (s.questions.some((q) => q.type === 'text')) {
      score.append(dyn.el('span', { class: 'note', text: ` (${notes.written})` }));
    }
  }

  async function check(q) {
    if (state.readOnly) return;
    const text = answerText(q);
    const button = document.getElementById(`check-${q.id}`);
    const p = document.getElementById(`verdict-${q.id}`);
    button.disabled = true;
    state.busy[q.id] = true;
    p.className = 'verdict checking';
    p.textContent = 'Checking…';
    try {
      const v = await backend.submit(q.id, text);
      state.filled[q.id] = text;
      state.verdicts[q.id] = v;
      showVerdict(q, v);
      showScore();
      if (!v.closed) button.disabled = false;
    } catch (e) {
      p.className = 'verdict error';
      p.textContent = 'Not checked: ' + (e.field ? `${e.field} — ` : '') + e.message;
      button.disabled = false;
    } finally {
      state.busy[q.id] = false;
      showReadOnly();
    }
  }
})();
