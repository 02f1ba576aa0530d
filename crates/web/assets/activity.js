// The activity page: a form built from the API's parameter table, runs on every change
// (debounced, stale requests aborted), results, charts, the animation, overlays,
// downloads, and a URL that reproduces the run.
//
// `window.dynPage.apply(query)` sets the form to a query's values and runs, and
// `window.dynPage.setView(view)` takes another's overlays and animation time; a source's
// `onView(view)` hears this page's (a team room shares them so).
//
// What it runs comes from a source: an activity of the API by default, or whatever a
// page script set as `window.dynSource` before this one ran (the model editor: a model
// typed in the page). The page can rebuild itself for a new source description through
// `window.dynPage.reload()`.
'use strict';

(function () {
  const id = decodeURIComponent(location.pathname.split('/').filter(Boolean).pop() || '');
  const source = window.dynSource || {
    name: () => id,
    detail: () => dyn.fetchJson(`/api/activities/${encodeURIComponent(id)}`),
    url: (kind) => `/api/activities/${encodeURIComponent(id)}/${kind}`,
    body: (b) => b,
    syncUrl: (qs) => history.replaceState(null, '', location.pathname + (qs ? '?' + qs : '')),
    onDetail: () => {},
    onError: () => false,
    query: () => new URLSearchParams(location.search),
  };
  const NUMERIC_FIELDS = ['method', 'dt', 'rtol', 'atol', 'samples'];
  const $ = (sel) => document.querySelector(sel);
  const state = {
    detail: null,
    last: null, // the last successful answer
    lastBody: null,
    ghosts: [], // overlaid runs: {name, plots, results}
    controller: null,
    timer: null,
    runs: 0,
    charts: [],
    player: null,
    unknownQuery: {}, // query keys that are not parameters: sent so the server names them
  };

  function setState(s, message) {
    document.body.dataset.state = s;
    const st = $('#status');
    st.textContent = message || '';
    st.className = 'status ' + s;
  }

  // ---- the form ------------------------------------------------------------------

  // A default as the field shows it: 7 significant digits (314.1593, not
  // 314.1592653589793). An untouched field is never sent, so the run uses the exact
  // default whatever the field shows.
  const seven = (v) => String(Number(v.toPrecision(7)));
  function initialText(p) {
    if (p.kind === 'choice') return p.default_si;
    if (p.default_si === null) return '';
    if (Array.isArray(p.default_si)) return p.default_si.map(seven).join(', ');
    return seven(p.default_si);
  }

  /** A slider's span for a quantity: its bounds where finite, else around the default. */
  function sliderRange(p) {
    const d = p.default_si;
    let lo = d > 0 ? d * 0.1 : d < 0 ? d * 3 : -1;
    let hi = d > 0 ? d * 3 : d < 0 ? d * 0.1 : 1;
    if (p.min && p.max) {
      lo = p.min.value;
      hi = p.max.value;
    } else if (p.min) {
      lo = Math.max(lo, p.min.value);
      if (lo >= hi) hi = lo + Math.max(Math.abs(d), 1);
    } else if (p.max) {
      hi = Math.min(hi, p.max.value);
      if (lo >= hi) lo = hi - Math.max(Math.abs(d), 1);
    }
    // A round step (1, 2 or 5 × 10^n) and ends on multiples of it, so the values a
    // slider gives are the short numbers a student would type (and the URL carries).
    const raw = (hi - lo) / 200;
    const e = Math.pow(10, Math.floor(Math.log10(raw)));
    const step = [1, 2, 5, 10].map((f) => f * e).find((s) => s >= raw);
    const tidy = (v) => Number(v.toPrecision(12));
    lo = tidy(Math.ceil(lo / step) * step);
    hi = tidy(Math.floor(hi / step) * step);
    if (p.min && !p.min.inclusive && lo <= p.min.value) lo = tidy(lo + step);
    if (p.max && !p.max.inclusive && hi >= p.max.value) hi = tidy(hi - step);
    return { lo, hi, step };
  }

  function fieldError(name, message) {
    const err = document.getElementById('err-' + name);
    const input = document.getElementById('in-' + name);
    if (err) err.textContent = message || '';
    if (input) {
      if (message) input.setAttribute('aria-invalid', 'true');
      else input.removeAttribute('aria-invalid');
    }
    return Boolean(err);
  }

  function clearErrors() {
    document.querySelectorAll('.field-error').forEach((e) => (e.textContent = ''));
    document.querySelectorAll('[aria-invalid]').forEach((e) => e.removeAttribute('aria-invalid'));
    $('#run-error').textContent = '';
    $('#run-error').hidden = true;
  }

  function buildForm(detail, query) {
    const box = $('#params');
    for (const p of detail.params) {
      const inputId = 'in-' + p.name;
      const unit = p.unit ? dyn.el('span', { class: 'unit', text: p.unit }) : null;
      let input;
      if (p.kind === 'choice') {
        input = dyn.el('select', { id: inputId, name: p.name, 'data-initial': p.default_si, 'aria-describedby': 'hint-' + p.name + ' err-' + p.name });
        for (const c of p.choices) input.append(dyn.el('option', { value: c, text: c }));
        input.value = p.default_si;
      } else {
        input = dyn.el('input', {
          id: inputId, name: p.name, type: 'text', inputmode: p.kind === 'choice' ? null : 'text',
          autocomplete: 'off', spellcheck: 'false', placeholder: p.default_si === null ? p.default : null,
          'aria-describedby': 'hint-' + p.name + ' err-' + p.name,
        });
        input.value = initialText(p);
        input.dataset.initial = initialText(p);
      }
      if (query.has(p.name)) input.value = query.get(p.name);
      const label = dyn.el('label', { for: inputId }, dyn.el('span', { class: 'sym', text: p.symbol }), ' ', dyn.el('span', { class: 'pname', text: p.name === p.symbol ? '' : `(${p.name})` }));
      const row = dyn.el('div', { class: 'field', 'data-param': p.name },
        label,
        dyn.el('div', { class: 'input-line' }, input, unit),
        dyn.el('p', { class: 'hint', id: 'hint-' + p.name, text: [p.meaning, p.range === 'any' ? 'any value' : p.range, `default ${p.default}`].filter(Boolean).join('; ') }),
        dyn.el('p', { class: 'field-error', id: 'err-' + p.name, role: 'alert' }));
      if (p.kind === 'quantity' && typeof p.default_si === 'number' && Number.isFinite(p.default_si)) {
        const r = sliderRange(p);
        const slider = dyn.el('input', {
          type: 'range', id: 'sl-' + p.name, min: r.lo, max: r.hi, step: r.step, value: p.default_si,
          'aria-label': `${p.symbol} slider (${p.unit || 'no unit'})`, class: 'slider',
        });
        const n = Number(input.value);
        if (Number.isFinite(n)) slider.value = n;
        slider.addEventListener('input', () => {
          input.value = String(Number(Number(slider.value).toPrecision(4)));
          schedule(150);
        });
        row.insertBefore(slider, row.querySelector('.hint'));
      }
      input.addEventListener(p.kind === 'choice' ? 'change' : 'input', () => schedule(p.kind === 'choice' ? 0 : 500));
      if (p.kind !== 'choice') input.addEventListener('change', () => schedule(0));
      input.addEventListener('keydown', (e) => { if (e.key === 'Enter') { e.preventDefault(); schedule(0); } });
      box.append(row);
    }
    for (const [k, v] of query) {
      if (!detail.params.some((p) => p.name === k) && !NUMERIC_FIELDS.includes(k)) state.unknownQuery[k] = v;
    }

    // Numerics.
    const method = $('#in-method');
    for (const m of detail.methods) {
      method.append(dyn.el('option', { value: m.name, text: `${m.name}${m.adaptive ? ' (adaptive)' : ' (fixed step)'}` }));
    }
    const n = detail.numerics;
    method.value = query.get('method') || n.method;
    method.dataset.initial = n.method;
    const fields = { dt: String(n.dt), rtol: String(n.rtol), atol: String(n.atol), samples: String(n.samples) };
    for (const [k, v] of Object.entries(fields)) {
      const el = $('#in-' + k);
      el.dataset.initial = v;
      el.value = query.get(k) || v;
      if (!state.numericsWired) {
        el.addEventListener('input', () => schedule(500));
        el.addEventListener('change', () => schedule(0));
      }
    }
    $('#in-samples').max = n.max_samples;
    if (!state.numericsWired) method.addEventListener('change', () => { showNumerics(); schedule(0); });
    state.numericsWired = true;
    showNumerics();
  }

  function isAdaptive() {
    const m = state.detail.methods.find((x) => x.name === $('#in-method').value);
    return !m || m.adaptive;
  }

  function showNumerics() {
    const adaptive = isAdaptive();
    $('#f-dt').hidden = adaptive;
    $('#f-rtol').hidden = !adaptive;
    $('#f-atol').hidden = !adaptive;
  }

  /** The request body and the URL query of the form: only what differs from defaults. */
  function request() {
    const params = { ...state.unknownQuery };
    const query = new URLSearchParams();
    for (const [k, v] of Object.entries(state.unknownQuery)) query.set(k, v);
    for (const p of state.detail.params) {
      const el = document.getElementById('in-' + p.name);
      const text = el.value.trim();
      if (text === (el.dataset.initial || '').trim()) continue;
      if (text === '' && p.default_si === null) continue;
      params[p.name] = text;
      query.set(p.name, text);
    }
    const body = { params };
    const method = $('#in-method').value;
    if (method !== $('#in-method').dataset.initial) {
      body.method = method;
      query.set('method', method);
    }
    const fields = isAdaptive() ? ['rtol', 'atol', 'samples'] : ['dt', 'samples'];
    for (const k of fields) {
      const el = $('#in-' + k);
      const text = el.value.trim();
      if (text === el.dataset.initial) continue;
      // dt may carry a unit ("2 ms"); the others are plain numbers.
      const num = Number(text);
      body[k] = k === 'dt' && !Number.isFinite(num) ? text : text === '' ? null : Number.isFinite(num) ? num : text;
      query.set(k, text);
    }
    return { body, query };
  }

  // ---- running --------------------------------------------------------------------

  function schedule(ms) {
    clearTimeout(state.timer);
    state.timer = setTimeout(run, ms);
  }

  async function run() {
    const { body, query } = request();
    source.syncUrl(query.toString());
    if (state.controller) state.controller.abort();
    const controller = new AbortController();
    state.controller = controller;
    setState('loading', 'Running…');
    const t0 = performance.now();
    try {
      const answer = await dyn.fetchJson(source.url('run'), {
        method: 'POST',
        headers: { 'Content-Type': 'application/json' },
        body: JSON.stringify(source.body(body)),
        signal: controller.signal,
      }, (r) => { state.serverTiming = r.headers.get('server-timing'); }, (s, k, n) => {
        if (controller === state.controller) setState('loading', `The server is busy: trying again in ${s} s (${k} of ${n})…`);
      });
      if (controller !== state.controller) return;
      const t1 = performance.now();
      clearErrors();
      state.last = answer;
      state.lastBody = body;
      state.lastQuery = query.toString();
      render(answer);
      const t2 = performance.now();
      const server = /dur=([0-9.]+)/.exec(state.serverTiming || '');
      // Measured for the speed goal (slider to redrawn plots under 100 ms, debounce aside).
      window.__timing = { server_ms: server ? Number(server[1]) : null, fetch_ms: t1 - t0, render_ms: t2 - t1, total_ms: t2 - t0 };
      state.runs += 1;
      document.body.dataset.runs = String(state.runs);
      const s = answer.stats;
      $('#numerics').classList.toggle('closed-form', !s);
      const how = s ? `${answer.method.name}: ${s.n_accepted} steps, ${s.n_rhs} RHS evaluations` : 'closed-form model: nothing to integrate';
      const ms = `server ${server ? Number(server[1]).toFixed(1) : '?'} ms, shown in ${(t2 - t0).toFixed(0)} ms`;
      setState('ready', `${how} · ${ms}`);
    } catch (e) {
      if (e.name === 'AbortError') return;
      if (controller !== state.controller) return;
      clearErrors();
      const placed = (e.field && fieldError(e.field, e.message)) || source.onError(e);
      if (!placed) {
        $('#run-error').textContent = e.field ? `${e.field}: ${e.message}` : e.message;
        $('#run-error').hidden = false;
      }
      document.body.classList.add('stale');
      setState('error', 'Not run: ' + (e.field ? `${e.field} — ` : '') + e.message);
    }
  }

  // ---- showing a run -------------------------------------------------------------------

  function render(answer) {
    document.body.classList.remove('stale');
    renderResults(answer);
    renderCharts(answer);
    state.player.load(answer.scene);
    // Sliders follow the values the server read (units converted).
    for (const p of state.detail.params) {
      const sl = document.getElementById('sl-' + p.name);
      const v = answer.params[p.name];
      if (sl && typeof v === 'number') sl.value = v;
    }
  }

  function renderResults(answer) {
    const table = $('#results');
    table.textContent = '';
    const head = dyn.el('tr', {}, dyn.el('th', { scope: 'col', text: 'result' }), dyn.el('th', { scope: 'col', class: 'num', text: 'this run' }));
    state.ghosts.forEach((g) => head.append(dyn.el('th', { scope: 'col', class: 'num ghost', text: g.name })));
    head.append(dyn.el('th', { scope: 'col', text: 'unit' }), dyn.el('th', { scope: 'col', text: 'meaning' }));
    table.append(dyn.el('thead', {}, head));
    const tbody = dyn.el('tbody');
    for (const r of state.detail.results) {
      const v = answer.results[r.key];
      const row = dyn.el('tr', { 'data-key': r.key },
        dyn.el('th', { scope: 'row' }, dyn.el('code', { text: r.key })),
        dyn.el('td', { class: 'num value', text: dyn.human(v) }));
      state.ghosts.forEach((g) => row.append(dyn.el('td', { class: 'num ghost', text: dyn.human(g.results[r.key]) })));
      row.append(dyn.el('td', { class: 'unit', text: v === null ? '' : r.unit }), dyn.el('td', { class: 'meaning', text: r.meaning }));
      tbody.append(row);
    }
    table.append(tbody);
  }

  function renderCharts(answer) {
    const box = $('#charts');
    state.charts.forEach((c) => c.u && c.u.destroy());
    state.charts = [];
    box.textContent = '';
    for (const plot of answer.plots) {
      const chartBox = dyn.el('div', { class: 'chart' });
      const readout = dyn.el('p', { class: 'readout', 'aria-live': 'off', text: '\u00a0' });
      const pngButton = dyn.el('button', { type: 'button', class: 'small', text: 'PNG', 'aria-label': `Download “${plot.title}” as PNG` });
      const card = dyn.el('figure', { class: 'card plot', 'data-plot': plot.id },
        dyn.el('figcaption', {}, dyn.el('span', { text: plot.title }), pngButton),
        chartBox, readout);
      box.append(card);
      const entry = { plot, u: dyn.charts.draw(chartBox, plot, state.ghosts, readout), box: chartBox, readout };
      pngButton.addEventListener('click', async () => {
        const blob = await dyn.charts.png(entry.u, plot.title);
        if (blob) dyn.download(blob, `${source.name()}-${plot.id}.png`);
      });
      state.charts.push(entry);
    }
  }

  // Charts follow the width of the page.
  // Only a change of width redraws them (a taller window does not).
  let resizeTimer = null;
  let chartWidth = window.innerWidth;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      if (window.innerWidth === chartWidth) return;
      chartWidth = window.innerWidth;
      if (state.last) renderCharts(state.last);
    }, 200);
  });

  // ---- the animation --------------------------------------------------------------------

  function player() {
    const canvas = $('#scene');
    const play = $('#play');
    const scrub = $('#scrub');
    const speed = $('#speed');
    const speedOut = $('#speed-out');
    const trail = $('#trail');
    let scene = null;
    let frame = 0;
    let playing = true;
    let simT = 0;
    let lastWall = null;

    function fitCanvas() {
      if (!scene) return;
      const [x0, x1, y0, y1] = scene.bounds;
      const w = canvas.clientWidth || 600;
      const aspect = (y1 - y0) / Math.max(x1 - x0, 1e-9);
      canvas.style.height = Math.round(Math.min(460, Math.max(220, w * aspect))) + 'px';
    }
    function show() {
      dyn.scene.render(canvas, scene, frame, { trail: trail.checked });
      scrub.value = frame;
      scrub.setAttribute('aria-valuetext', scene ? `t = ${scene.frames[frame].t.toFixed(3)} s` : '');
    }
    function frameAt(t) {
      const f = scene.frames;
      let lo = 0;
      let hi = f.length - 1;
      while (lo < hi) {
        const mid = (lo + hi + 1) >> 1;
        if (f[mid].t <= t) lo = mid; else hi = mid - 1;
      }
      return lo;
    }
    function tick(now) {
      if (playing && scene && scene.frames.length > 1) {
        if (lastWall !== null) {
          const f = scene.frames;
          simT += ((now - lastWall) / 1000) * scene.speed * Number(speed.value);
          if (simT > f[f.length - 1].t) simT = f[0].t; // loop
          frame = frameAt(simT);
          show();
        }
        lastWall = now;
      } else {
        lastWall = null;
      }
      requestAnimationFrame(tick);
    }
    function setPlaying(p) {
      playing = p;
      play.textContent = p ? 'Pause' : 'Play';
      play.setAttribute('aria-pressed', String(p));
    }
    play.addEventListener('click', () => {
      setPlaying(!playing);
      announceView();
    });
    scrub.addEventListener('input', () => {
      setPlaying(false);
      frame = Number(scrub.value);
      simT = scene ? scene.frames[frame].t : 0;
      show();
      announceView();
    });
    speed.addEventListener('input', () => { speedOut.textContent = `${Number(speed.value)}×`; });
    trail.addEventListener('change', show);
    window.addEventListener('resize', () => { fitCanvas(); show(); });
    if (window.matchMedia && window.matchMedia('(prefers-reduced-motion: reduce)').matches) setPlaying(false);
    else setPlaying(true);
    requestAnimationFrame(tick);
    return {
      at: () => ({ t: simT, playing }),
      seek(t, p) {
        simT = t;
        if (scene && scene.frames.length) frame = frameAt(t);
        setPlaying(p);
        show();
      },
      load(s) {
        const keepT = simT;
        scene = s;
        scrub.max = Math.max(0, s.frames.length - 1);
        const f = s.frames;
        simT = f.length && keepT <= f[f.length - 1].t ? keepT : (f[0] ? f[0].t : 0);
        frame = f.length ? frameAt(simT) : 0;
        $('#speed-note').textContent = s.speed !== 1 ? `(1× here is ${s.speed}× real time)` : '';
        fitCanvas();
        show();
      },
    };
  }

  // ---- overlays and downloads --------------------------------------------------------------

  function describe(body) {
    const parts = Object.entries(body.params).map(([k, v]) => `${k}=${v}`);
    for (const k of NUMERIC_FIELDS) if (body[k] !== undefined) parts.push(`${k}=${body[k]}`);
    return parts.length ? parts.join(', ') : 'defaults';
  }

  function ghost(body, query, answer) {
    return { name: `run ${state.ghostCount = (state.ghostCount || 0) + 1}: ${describe(body)}`, plots: answer.plots, results: answer.results, query };
  }

  /** The view a source may share (a team room): the overlays' queries, the animation. */
  function viewNow() {
    const a = state.player ? state.player.at() : { t: 0, playing: true };
    return { overlays: state.ghosts.map((g) => g.query || ''), t: a.t, playing: a.playing };
  }
  function announceView() {
    if (source.onView) source.onView(viewNow());
  }

  /** A request body from a query of the form (what `request()` makes from the fields). */
  function bodyOf(qs) {
    const body = { params: {} };
    for (const [k, v] of new URLSearchParams(qs)) {
      if (!NUMERIC_FIELDS.includes(k)) body.params[k] = v;
      else if (k === 'method') body.method = v;
      else {
        const num = Number(v);
        body[k] = k === 'dt' && !Number.isFinite(num) ? v : Number.isFinite(num) ? num : v;
      }
    }
    return body;
  }

  /** Takes a view another shared: the same overlays (each run here from its query) and
   * the animation at the same time, playing or not. */
  async function setView(view) {
    if (!state.detail) return;
    const want = (view.overlays || []).slice(-4);
    const have = state.ghosts.map((g) => g.query || '');
    if (want.join('\n') !== have.join('\n')) {
      const ghosts = [];
      for (const q of want) {
        const old = state.ghosts.find((g) => g.query === q);
        if (old) {
          ghosts.push(old);
          continue;
        }
        try {
          const body = bodyOf(q);
          const answer = await dyn.fetchJson(source.url('run'), {
            method: 'POST',
            headers: { 'Content-Type': 'application/json' },
            body: JSON.stringify(source.body(body)),
          });
          ghosts.push(ghost(body, q, answer));
        } catch (_) { /* an overlay that does not run here is left out */ }
      }
      state.ghosts = ghosts;
      $('#clear-overlay').disabled = !ghosts.length;
      if (state.last) render(state.last);
    }
    if (state.player && typeof view.t === 'number') state.player.seek(view.t, Boolean(view.playing));
  }

  function wireButtons() {
    $('#overlay').addEventListener('click', () => {
      if (!state.last) return;
      if (state.ghosts.length >= 4) state.ghosts.shift();
      state.ghosts.push(ghost(state.lastBody, state.lastQuery, state.last));
      $('#clear-overlay').disabled = false;
      render(state.last);
      announceView();
    });
    $('#clear-overlay').addEventListener('click', () => {
      state.ghosts = [];
      $('#clear-overlay').disabled = true;
      if (state.last) render(state.last);
      announceView();
    });
    $('#reset').addEventListener('click', () => {
      for (const el of document.querySelectorAll('#params input[type=text], #params select, #numerics input, #numerics select')) {
        if (el.dataset.initial !== undefined) el.value = el.dataset.initial;
      }
      // A source may start from values of its own (the worksheet: the team's numbers).
      if (source.preset) {
        for (const [k, v] of source.preset()) {
          const el = document.getElementById('in-' + k);
          if (el) el.value = v;
        }
      }
      state.unknownQuery = {};
      showNumerics();
      schedule(0);
    });
    $('#dl-json').addEventListener('click', () => {
      if (!state.last) return;
      dyn.download(new Blob([JSON.stringify(state.last, null, 1)], { type: 'application/json' }), `${source.name()}.json`);
    });
    const fileDownload = async (kind, type) => {
      try {
        const r = await dyn.fetchPatiently(source.url(kind), {
          method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(source.body(state.lastBody || {})),
        });
        if (!r.ok) throw new Error((await r.json()).error);
        dyn.download(new Blob([await r.arrayBuffer()], { type }), `${source.name()}.${kind}`);
      } catch (e) {
        $('#run-error').textContent = `${kind.toUpperCase()} download failed: ${e.message}`;
        $('#run-error').hidden = false;
      }
    };
    $('#dl-csv').addEventListener('click', () => fileDownload('csv', 'text/csv'));
    const xlsx = $('#dl-xlsx');
    // The spreadsheet export appears when the server offers it (the render crate's hook).
    xlsx.hidden = !state.detail.downloads.includes('xlsx');
    xlsx.addEventListener('click', () => fileDownload('xlsx', 'application/vnd.openxmlformats-officedocument.spreadsheetml.sheet'));
  }

  // ---- start -----------------------------------------------------------------------------

  function showDetail(detail) {
    state.detail = detail;
    document.title = `${detail.title} — dynlab`;
    $('#title').textContent = detail.title;
    $('#crumb-title').textContent = detail.title;
    $('#summary').textContent = detail.summary;
    // The experiments measured from a video: point the student at the video page.
    if (!window.dynSource && (id === 'pendulum-g' || id === 'ballistic-pendulum')) {
      $('#summary').append(' ', dyn.el('a', { id: 'video-link', href: '/video', text: 'Measure it from a video of your own →' }));
    }
    // Every activity's equations open in the model editor, to change and run.
    if (!window.dynSource) {
      $('#summary').append(' ', dyn.el('a', {
        id: 'model-link', href: `/models?example=${encodeURIComponent(`activities/${id}.toml`)}`,
        text: 'Open its equations as a model →',
      }));
    }
    // Its worksheet: the questions with a team's own numbers, checked.
    if (!window.dynSource) {
      dyn.fetchJson('/api/worksheets').then((list) => {
        if (!list.some((w) => w.activity === id) || document.getElementById('worksheet-link')) return;
        $('#summary').append(' ', dyn.el('a', {
          id: 'worksheet-link', href: `/activities/${encodeURIComponent(id)}/worksheet`,
          text: 'Worksheet: its questions with your own numbers →',
        }));
      }).catch(() => {});
    }
    $('#statement').textContent = detail.statement;
    source.onDetail(detail);
  }

  async function start() {
    setState('loading', 'Loading…');
    let detail;
    try {
      detail = await source.detail();
    } catch (e) {
      setState('error', e.message);
      if (!source.onError(e)) $('#title').textContent = 'Activity not found';
      return;
    }
    showDetail(detail);
    buildForm(detail, source.query());
    if (!state.player) state.player = player();
    wireButtons();
    await run();
  }

  /** Rebuilds the page for the source's new description (an edited model), keeping
   * the values typed for parameters it still has and the numerics. */
  async function reload() {
    if (!state.detail) return start();
    setState('loading', 'Loading…');
    let detail;
    try {
      detail = await source.detail();
    } catch (e) {
      clearErrors();
      if (!source.onError(e)) {
        $('#run-error').textContent = e.message;
        $('#run-error').hidden = false;
      }
      document.body.classList.add('stale');
      setState('error', 'Not run: ' + e.message);
      return;
    }
    const { query } = request();
    const keep = new URLSearchParams();
    for (const [k, v] of query) {
      if (NUMERIC_FIELDS.includes(k) || detail.params.some((p) => p.name === k)) keep.set(k, v);
    }
    document.querySelectorAll('#params .field').forEach((f) => f.remove());
    $('#in-method').textContent = '';
    state.unknownQuery = {};
    state.ghosts = [];
    $('#clear-overlay').disabled = true;
    clearErrors();
    showDetail(detail);
    buildForm(detail, keep);
    await run();
  }

  /** Sets the form to the values of a query (a teammate's parameters, shared by a team
   * room: every field not in it back to its start) and runs. */
  function apply(qs) {
    if (!state.detail) return;
    const q = new URLSearchParams(qs);
    for (const el of document.querySelectorAll('#params input[type=text], #params select, #numerics input, #numerics select')) {
      if (el.dataset.initial !== undefined) el.value = el.dataset.initial;
    }
    for (const [k, v] of q) {
      const el = document.getElementById('in-' + k);
      if (el) el.value = v;
    }
    showNumerics();
    schedule(0);
  }

  window.dynPage = { reload, apply, setView };
  start();
})();
