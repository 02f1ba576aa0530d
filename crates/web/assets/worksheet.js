// The worksheet page: the activity page (activity.js) with the team's numbers as its
// parameters, and the worksheet's questions beside it, checked by the server.
//
// This script runs before activity.js and makes the team's variant the page's source of
// parameters (window.dynSource): the form starts from the worksheet's numbers in their
// shown units ("15 deg"), the URL keeps ?seed=N (so a link reproduces the numbers), and
// "Reset" goes back to them.
//
// Progress lives in this browser (localStorage, one entry per worksheet and seed): the
// texts typed per question, oldest first, which is the engine's History. Each check sends
// it; the server replays it through the worksheet engine's check_answer and answers the
// verdict, with the key only once the question is closed. Nothing here judges an answer.
'use strict';

(function () {
  const parts = location.pathname.split('/').filter(Boolean); // activities, ID, worksheet
  const activityId = decodeURIComponent(parts[1] || '');
  const $ = (sel) => document.querySelector(sel);
  const enc = encodeURIComponent;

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
  // Sent as a number when it is one, else as typed, for the server to say what is wrong.
  const seed = /^[0-9]{1,16}$/.test(seedText) ? Number(seedText) : seedText;

  const state = {
    sheet: null, // GET /api/worksheets/{id}?seed=N
    history: { answers: {} }, // the engine's History
    verdicts: {}, // question id -> the last verdict shown
    storage: true,
  };

  function setStatus(kind, message) {
    const st = $('#ws-status');
    st.textContent = message || '';
    st.className = 'status ' + kind;
    document.body.dataset.sheet = kind;
  }

  // ---- progress in the browser ------------------------------------------------------------

  const storeKey = () => `dynlab.worksheet.${state.sheet.id}.${state.sheet.seed}`;

  function loadHistory() {
    let raw = null;
    try {
      raw = localStorage.getItem(storeKey());
    } catch (_) {
      state.storage = false;
    }
    if (!raw) return { answers: {} };
    try {
      const h = JSON.parse(raw);
      const answers = {};
      const ids = new Set(state.sheet.questions.map((q) => q.id));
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
      localStorage.setItem(storeKey(), JSON.stringify(state.history));
    } catch (_) {
      state.storage = false;
      $('#ws-about').prepend(dyn.el('strong', { text: 'This browser does not keep your answers (storage is off or full): they are lost on reload. ' }));
    }
  }

  // ---- the source of the activity page's parameters ---------------------------------------

  const sheetParams = () => new URLSearchParams((state.sheet && state.sheet.params) || {});

  window.dynSource = {
    name: () => activityId,
    async detail() {
      const [detail] = await Promise.all([
        dyn.fetchJson(`/api/activities/${enc(activityId)}`),
        loadSheet(),
      ]);
      return detail;
    },
    url: (kind) => `/api/activities/${enc(activityId)}/${kind}`,
    body: (b) => b,
    // The URL keeps the seed and whatever the student changed from the team's numbers.
    syncUrl(qs) {
      const mine = sheetParams();
      const out = new URLSearchParams();
      out.set('seed', seedText);
      for (const [k, v] of new URLSearchParams(qs)) if (mine.get(k) !== v) out.set(k, v);
      history.replaceState(null, '', `${location.pathname}?${out.toString()}`);
    },
    onDetail(detail) {
      $('#crumb-activity').href = `/activities/${enc(activityId)}`;
      document.title = `Worksheet: ${detail.title} — dynlab`;
    },
    onError: () => false,
    // The team's numbers, then what the URL changes (the seed is not a parameter).
    query() {
      const q = sheetParams();
      for (const [k, v] of new URLSearchParams(location.search)) if (k !== 'seed') q.set(k, v);
      return q;
    },
    preset: () => sheetParams(),
  };
  $('#reset').textContent = 'Reset to your numbers';

  // ---- the questions ------------------------------------------------------------------------

  const prettyUnit = (u) => u.replace(/\^2/g, '²').replace(/\^3/g, '³').replace(/\*/g, '·');
  const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;
  /** Points to two decimals (a third of a point is 0.33). */
  const pts = (v) => String(Number((v || 0).toFixed(2)));

  async function loadSheet() {
    setStatus('loading', 'Loading the questions…');
    try {
      const list = await dyn.fetchJson('/api/worksheets');
      const entry = list.find((w) => w.activity === activityId);
      if (!entry) throw new Error(`the activity '${activityId}' has no worksheet`);
      state.sheet = await dyn.fetchJson(`/api/worksheets/${enc(entry.id)}?seed=${enc(seedText)}`);
    } catch (e) {
      setStatus('error', 'No worksheet: ' + (e.field ? `${e.field} — ` : '') + e.message);
      $('#ws-seed').textContent = seedText;
      return;
    }
    showSheet();
  }

  function showSheet() {
    const s = state.sheet;
    $('#ws-title').textContent = s.title;
    $('#ws-seed').textContent = String(s.seed);
    $('#ws-intro').textContent = s.intro;
    $('#ws-given').textContent = s.given.length
      ? 'Drawn for your team: ' + s.given.map((g) => `${g.param} = ${g.text}`).join(', ') + ' (already set in the parameters).'
      : '';
    const list = $('#questions');
    list.textContent = '';
    s.questions.forEach((q) => list.append(questionItem(q)));
    state.history = loadHistory();
    showScore();
    restore();
  }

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
    return dyn.el('li', { class: 'question', id: `q-${q.id}`, 'data-question': q.id },
      dyn.el('p', { class: 'q-text' }, q.text, ' ', dyn.el('span', { class: 'note', text: `(${meta})` })),
      dyn.el('div', { class: 'answer-line' }, field, button),
      dyn.el('p', { class: 'verdict', id: `verdict-${q.id}`, role: 'status', 'aria-live': 'polite' }),
      dyn.el('p', { class: 'key', id: `key-${q.id}`, hidden: true }));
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

  function showScore() {
    const s = state.sheet;
    const verdicts = Object.values(state.verdicts);
    const points = verdicts.reduce((sum, v) => sum + (v.points || 0), 0);
    const closed = verdicts.filter((v) => v.closed).length;
    const score = $('#ws-score');
    score.textContent = `Score: ${pts(points)} of ${pts(s.points)} points · ${closed} of ${s.questions.length} questions done`;
    if (s.questions.some((q) => q.type === 'text')) {
      score.append(dyn.el('span', { class: 'note', text: ' (written answers are kept for you to compare; in a class the instructor marks them)' }));
    }
  }

  const api = (route) => `/api/worksheets/${enc(state.sheet.id)}/${route}`;
  const post = (route, body) => dyn.fetchJson(api(route), {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
  });

  /** After a reload: each question's verdict on its last answer, replayed by the server. */
  async function restore() {
    const any = Object.values(state.history.answers).some((t) => t.length);
    if (!any) {
      setStatus('ready', '');
      return;
    }
    setStatus('loading', 'Restoring your answers…');
    try {
      const p = await post('progress', { seed: state.sheet.seed, history: state.history });
      for (const { question, verdict } of p.questions) {
        if (!verdict) continue;
        const q = state.sheet.questions.find((x) => x.id === question);
        const texts = state.history.answers[question] || [];
        if (texts.length) setAnswerText(q, texts[texts.length - 1]);
        state.verdicts[question] = verdict;
        showVerdict(q, verdict);
      }
      showScore();
      setStatus('ready', '');
    } catch (e) {
      setStatus('error', 'Your answers could not be restored: ' + (e.field ? `${e.field} — ` : '') + e.message);
    }
  }

  async function check(q) {
    const text = answerText(q);
    const button = document.getElementById(`check-${q.id}`);
    const p = document.getElementById(`verdict-${q.id}`);
    button.disabled = true;
    p.className = 'verdict checking';
    p.textContent = 'Checking…';
    try {
      const v = await post('check', { seed: state.sheet.seed, question: q.id, history: state.history, answer: text });
      // What counted is kept (an unreadable answer costs nothing and is not kept).
      if (v.counted || v.status === 'recorded') {
        (state.history.answers[q.id] = state.history.answers[q.id] || []).push(text);
        saveHistory();
      }
      state.verdicts[q.id] = v;
      showVerdict(q, v);
      showScore();
      if (!v.closed) button.disabled = false;
    } catch (e) {
      p.className = 'verdict error';
      p.textContent = 'Not checked: ' + (e.field ? `${e.field} — ` : '') + e.message;
      button.disabled = false;
    }
  }

  $('#new-numbers').addEventListener('click', () => {
    location.assign(`${location.pathname}?seed=${randomSeed(seedText)}`);
  });
  $('#ws-forget').addEventListener('click', () => {
    if (!state.sheet) return;
    if (!window.confirm('Forget every answer of this seed in this browser and start over?')) return;
    try { localStorage.removeItem(storeKey()); } catch (_) { /* nothing kept anyway */ }
    location.reload();
  });
})();
