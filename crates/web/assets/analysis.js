// The data-analysis page: a table typed, pasted or opened from a local CSV file goes to
// the analysis API as text (/api/analyze/pendulum-g, /api/analyze/restitution, or
// /api/table then /api/fit), and the answers come back with their standard errors, the
// plots (T0² against L with error bars and the line, residuals; a fit and its residuals)
// and links that carry the measurement into the activities.
'use strict';

(function () {
  const $ = (s) => document.querySelector(s);
  const KINDS = {
    'pendulum-g': {
      help: 'Columns: L (length), and T (period) or N (swings) with total (their time); optional sigma_L, sigma_T or sigma_total, and theta0 (release amplitude, needed for the amplitude correction).',
      title: 'g from the pendulum trials',
    },
    restitution: {
      help: 'Columns: h_drop and h_rebound (lengths); optional ball (rows of one ball are repeated drops) and sigma_h (the reading uncertainty of a height).',
      title: 'Restitution from the drop tests',
    },
    fit: {
      help: 'Any table: choose the x and y columns and a model; the parameters come with their standard errors from the covariance s² (JᵀJ)⁻¹.',
      title: 'Curve fit',
    },
  };
  const state = {
    kind: 'pendulum-g',
    examples: null,
    texts: {}, // what is in the text area, per experiment (switching keeps each)
    charts: [],
    plots: [], // what the charts draw, kept to redraw them at a new width
    analyses: 0,
    busy: null,
  };

  // ---------- formatting ----------

  /** As the command line's fmt_num: 6 significant digits, trailing zeros dropped. */
  function fmtNum(v) {
    if (v === 0 || !Number.isFinite(v)) return String(v);
    const a = Math.abs(v);
    if (a >= 1e-4 && a < 1e6) {
      const decimals = Math.max(0, 5 - Math.floor(Math.log10(a)));
      const s = v.toFixed(decimals);
      return s.includes('.') ? s.replace(/0+$/, '').replace(/\.$/, '') : s;
    }
    return v.toExponential(5).replace(/\.?0+e/, 'e').replace('e+', 'e');
  }

  /**
   * A value with its standard error as a lab report (and `dynlab analyze`) writes it:
   * the error to two significant digits and the value to the same decimal place.
   */
  function pm(v, s) {
    if (s !== null && s !== undefined && s > 0 && Number.isFinite(s)) {
      const decimals = Math.max(0, 1 - Math.floor(Math.log10(s)));
      return `${v.toFixed(decimals)} ± ${s.toFixed(decimals)}`;
    }
    return fmtNum(v);
  }

  const DEG = 180 / Math.PI;

  // ---------- page state ----------

  function setState(s, message) {
    document.body.dataset.state = s;
    const st = $('#status');
    st.textContent = message || '';
    st.className = 'status ' + s;
  }

  function showError(e) {
    const box = $('#error');
    const where = e.field ? `${e.field}: ` : '';
    box.textContent = `${where}${e.message}`;
    box.hidden = false;
    $('#in-csv').setAttribute('aria-invalid', 'true');
    $('#err-csv').textContent = e.field && e.field !== 'csv' ? `see the column ${e.field}` : '';
    setState('error', 'The table was refused: see the message.');
  }

  function clearOutput() {
    $('#error').hidden = true;
    $('#in-csv').setAttribute('aria-invalid', 'false');
    $('#err-csv').textContent = '';
    for (const u of state.charts) u.destroy();
    state.charts = [];
    state.plots = [];
    $('#charts').textContent = '';
    $('#summary tbody').textContent = '';
    $('#rows').textContent = '';
    $('#links').textContent = '';
    $('#results-card').hidden = true;
    $('#rows-card').hidden = true;
  }

  function exampleNote() {
    const ex = state.examples && state.examples[state.kind];
    const note = $('#csv-note');
    if (!ex) { note.textContent = ''; return; }
    const text = $('#in-csv').value;
    note.textContent = text === ex.csv
      ? `The example ${ex.file} is synthetic: made by dynlab from known values (its first line says which), not measured. Replace it with your own table.`
      : `Lines starting with # are notes. The example is ${ex.file}.`;
  }

  function setKind(kind, keepText) {
    if (!keepText) state.texts[state.kind] = $('#in-csv').value;
    state.kind = kind;
    document.body.dataset.kind = kind;
    $(`input[name=kind][value="${kind}"]`).checked = true;
    $('#kind-help').textContent = KINDS[kind].help;
    $('#fit-set').hidden = kind !== 'fit';
    const ex = state.examples && state.examples[kind];
    $('#in-csv').value = state.texts[kind] !== undefined ? state.texts[kind] : (ex ? ex.csv : '');
    if (kind === 'fit' && ex && $('#in-csv').value === ex.csv) $('#fit-model').value = ex.model;
    exampleNote();
  }

  // ---------- tables and charts ----------

  function row(key, label, value, sigma, unit, note) {
    return dyn.el('tr', { 'data-key': key },
      dyn.el('th', { text: label }),
      dyn.el('td', { class: 'num value', 'data-value': String(value), 'data-sigma': sigma === null || sigma === undefined ? '' : String(sigma), text: pm(value, sigma) }),
      dyn.el('td', { class: 'unit-cell', text: unit }),
      dyn.el('td', { class: 'meaning', text: note || '' }));
  }

  function grid(headers, rows) {
    const t = $('#rows');
    t.textContent = '';
    t.append(dyn.el('thead', {}, dyn.el('tr', {}, ...headers.map((h) => dyn.el('th', { text: h })))));
    const body = dyn.el('tbody');
    for (const r of rows) body.append(r);
    t.append(body);
    $('#rows-card').hidden = false;
  }

  function figure(plot) {
    const chartBox = dyn.el('div', { class: 'chart' });
    const readout = dyn.el('p', { class: 'readout', 'aria-live': 'off', text: '\u00a0' });
    $('#charts').append(dyn.el('figure', { class: 'card plot', 'data-plot': plot.id },
      dyn.el('figcaption', {}, dyn.el('span', { text: plot.title })), chartBox, readout));
    state.charts.push(plot.bars ? errorChart(chartBox, plot, readout) : dyn.charts.draw(chartBox, plot, [], readout));
  }

  /**
   * Points with vertical error bars (±σ), and optionally a line, in uPlot: the bars are
   * drawn by a draw hook on the chart's canvas, the axes fitted to include them.
   * plot.bars = {x, y, sigma, label}; plot.line = {x, y, label} | null.
   */
  function errorChart(box, plot, readout) {
    box.textContent = '';
    const b = plot.bars;
    const order = b.x.map((_, i) => i).sort((i, j) => b.x[i] - b.x[j]);
    const px = order.map((i) => b.x[i]);
    const py = order.map((i) => b.y[i]);
    const ps = order.map((i) => b.sigma[i] || 0);
    const tables = [[px, py]];
    if (plot.line) tables.push([plot.line.x, plot.line.y]);
    const data = uPlot.join(tables);
    let lo = Infinity;
    let hi = -Infinity;
    py.forEach((y, i) => { lo = Math.min(lo, y - ps[i]); hi = Math.max(hi, y + ps[i]); });
    if (plot.line) plot.line.y.forEach((y) => { lo = Math.min(lo, y); hi = Math.max(hi, y); });
    const pad = (hi - lo) * 0.08 || Math.abs(hi) * 0.01 || 1;
    const x0 = Math.min(...px, ...(plot.line ? plot.line.x : []));
    const x1 = Math.max(...px, ...(plot.line ? plot.line.x : []));
    const xpad = plot.whole ? 0.5 : (x1 - x0) * 0.04 || Math.abs(x1) * 0.01 || 1;
    const color = dyn.tone(0);
    const series = [
      { label: plot.x_label, value: (u, v) => dyn.short(v) },
      { label: b.label, stroke: color, paths: () => null, points: { show: true, size: 7, fill: color, stroke: color }, value: (u, v) => dyn.short(v) },
    ];
    if (plot.line) series.push({ label: plot.line.label, stroke: dyn.tone(1), width: 1.75, points: { show: false }, spanGaps: true, value: (u, v) => dyn.short(v) });
    const sigmaAt = new Map(px.map((x, i) => [x + ':' + py[i], ps[i]]));
    const opts = {
      width: Math.max(box.clientWidth, 240),
      height: 260,
      // Padded in x too, so the first and last points (and their bars) are not cut.
      scales: { x: { time: false, range: () => [x0 - xpad, x1 + xpad] }, y: { range: () => [lo - pad, hi + pad] } },
      // The caption names what is drawn; a legend would repeat it.
      legend: { show: false },
      axes: [
        // Balls are counted: ticks only at whole numbers then.
        { label: plot.x_label, values: (u, vals) => vals.map(dyn.short), size: 40, labelSize: 20, ...(plot.whole ? { incrs: [1, 2, 5, 10] } : {}) },
        { label: plot.y_label, values: (u, vals) => vals.map(dyn.short), size: 60, labelSize: 20 },
      ],
      series,
      hooks: {
        draw: [(u) => {
          const ctx = u.ctx;
          ctx.save();
          ctx.strokeStyle = color;
          ctx.lineWidth = 1.5 * (window.devicePixelRatio || 1);
          const cap = 4 * (window.devicePixelRatio || 1);
          u.data[0].forEach((x, k) => {
            const y = u.data[1][k];
            if (y === null || y === undefined) return;
            const s = sigmaAt.get(x + ':' + y) || 0;
            if (!(s > 0)) return;
            const cx = u.valToPos(x, 'x', true);
            const y0 = u.valToPos(y - s, 'y', true);
            const y1 = u.valToPos(y + s, 'y', true);
            ctx.beginPath();
            ctx.moveTo(cx, y0); ctx.lineTo(cx, y1);
            ctx.moveTo(cx - cap, y0); ctx.lineTo(cx + cap, y0);
            ctx.moveTo(cx - cap, y1); ctx.lineTo(cx + cap, y1);
            ctx.stroke();
          });
          ctx.restore();
        }],
        setCursor: [(u) => {
          const { left, top } = u.cursor;
          readout.textContent = left === undefined || left < 0 || top < 0 ? '\u00a0'
            : `${plot.x_label} = ${dyn.short(u.posToVal(left, 'x'))}, ${plot.y_label} = ${dyn.short(u.posToVal(top, 'y'))}`;
        }],
      },
    };
    return new uPlot(opts, data, box);
  }

  function drawPlots(plots) {
    state.plots = plots;
    for (const p of plots) figure(p);
  }

  // ---------- the three analyses ----------

  const post = (url, body) => dyn.fetchJson(url, { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });

  function pendulum(r) {
    const tbody = $('#summary tbody');
    const reg = r.regression;
    const wm = r.weighted_mean;
    if (reg) {
      tbody.append(row('g_regression', 'g from the T0² against L line (4π²/slope)', reg.g, reg.sigma_g, 'm/s²', 'T0: the small-angle period; the intercept absorbs an offset in L'));
      tbody.append(row('slope', 'slope of T0² against L', reg.slope, reg.sigma_slope, 's²/m', ''));
      tbody.append(row('intercept', 'intercept', reg.intercept, reg.sigma_intercept, 's²', ''));
    }
    if (wm) tbody.append(row('g_mean', 'g, weighted mean of the trials', wm.g, wm.sigma_g, 'm/s²', 'inverse-variance weights, amplitude-corrected'));
    if (!reg) tbody.append(dyn.el('tr', {}, dyn.el('td', { colspan: '4', class: 'meaning', text: 'Three or more different lengths give g from the T0² against L line too.' })));
    const n = r.source === 'N, total';
    const headers = ['#', 'L [m]', 'σ_L [m]', ...(n ? ['N', 'total [s]'] : []), 'T [s]', 'σ_T [s]', 'θ0 [°]', 'g_small [m/s²]', 'g (amplitude-corrected) [m/s²]', ''];
    const rows = r.trials.map((t) => {
      const q = new URLSearchParams({
        L: `${t.L} m`, theta0: `${t.theta0} rad`, T_measured: `${t.T} s`,
      });
      if (t.sigma_T > 0) q.set('sigma_T', `${t.sigma_T} s`);
      if (t.sigma_L > 0) q.set('sigma_L', `${t.sigma_L} m`);
      const cells = [String(t.row), fmtNum(t.L), fmtNum(t.sigma_L), ...(n ? [String(t.N), fmtNum(t.total)] : []), fmtNum(t.T), fmtNum(t.sigma_T), fmtNum(t.theta0 * DEG), fmtNum(t.g_small)];
      return dyn.el('tr', { 'data-row': String(t.row) },
        ...cells.map((c) => dyn.el('td', { class: 'num', text: c })),
        dyn.el('td', { class: 'num value', 'data-value': String(t.g_corrected), 'data-sigma': String(t.sigma_g), text: pm(t.g_corrected, t.sigma_g) }),
        dyn.el('td', {}, dyn.el('a', { class: 'to-activity', href: `/activities/pendulum-g?${q}`, text: 'in pendulum-g' })));
    });
    grid(headers, rows);
    $('#rows-title').textContent = `Per trial (${r.trials.length})`;
    // The best g (the line's, else the mean's) into the activity, at the first trial's
    // length and amplitude: its periods are then the ones this g predicts.
    const best = reg ? reg.g : wm ? wm.g : null;
    if (best !== null) {
      const t = r.trials[0];
      const q = new URLSearchParams({ L: `${t.L} m`, theta0: `${t.theta0} rad`, g: `${best} m/s^2` });
      $('#links').append(dyn.el('a', { id: 'to-pendulum-g', href: `/activities/pendulum-g?${q}`, text: `Open pendulum-g with the measured g (${pm(best, reg ? reg.sigma_g : wm.sigma_g)} m/s²)` }));
    }
    const L = r.trials.map((t) => t.L);
    const y = r.trials.map((t) => t.T0_squared);
    const s = r.trials.map((t) => t.sigma_T0_squared);
    const plots = [];
    if (reg) {
      const lo = Math.min(...L);
      const hi = Math.max(...L);
      const lx = [lo, hi];
      plots.push({ id: 't0sq_l', title: 'T0² against L, with ±σ bars and the least-squares line', x_label: 'L [m]', y_label: 'T0² [s²]',
        bars: { x: L, y, sigma: s, label: 'trials' }, line: { x: lx, y: lx.map((v) => reg.intercept + reg.slope * v), label: 'line' } });
      plots.push({ id: 'residuals', title: 'Residuals of the line', x_label: 'L [m]', y_label: 'T0² − line [s²]',
        bars: { x: L, y: reg.residuals, sigma: s, label: 'residual' }, line: { x: lx, y: [0, 0], label: 'zero' } });
    } else {
      plots.push({ id: 'g_trials', title: 'g per trial (±σ)', x_label: 'L [m]', y_label: 'g [m/s²]',
        bars: { x: L, y: r.trials.map((t) => t.g_corrected), sigma: r.trials.map((t) => t.sigma_g), label: 'g' }, line: null });
    }
    drawPlots(plots);
    return reg ? `g = ${pm(reg.g, reg.sigma_g)} m/s² from ${r.trials.length} trials` : `${r.trials.length} trials analysed`;
  }

  function drops(r) {
    const tbody = $('#summary tbody');
    r.balls.forEach((b, i) => {
      const note = `${b.drops.length} drop${b.drops.length === 1 ? '' : 's'}: ${b.drops.map((e) => e.toFixed(3)).join(', ')}`;
      const tr = row(`e_${i + 1}`, `e of ${b.ball}`, b.e, b.sigma_e, '', note);
      tr.dataset.ball = b.ball;
      tbody.append(tr);
    });
    const set = dyn.el('code', { id: 'set-text', text: `--set ${r.set}` });
    tbody.append(dyn.el('tr', {}, dyn.el('th', { text: 'for stacked-balls' }), dyn.el('td', { colspan: '3' }, set, ' (floor–ball values, bottom ball first)')));
    const q = new URLSearchParams({ n: String(r.stacked_balls.n), e: r.stacked_balls.e });
    const links = $('#links');
    links.append(dyn.el('a', { id: 'to-stacked-balls', href: `/activities/stacked-balls?${q}`, text: `Open stacked-balls with e = ${r.stacked_balls.e}` }));
    if (r.stacked_balls.n !== 3) links.append(' ', dyn.el('span', { class: 'note', text: `(the activity's masses are for 3 balls: give m, one mass per ball)` }));
    const x = r.balls.map((_, i) => i + 1);
    drawPlots([{ id: 'e_balls', title: 'e per ball (mean ± σ; balls in table order)', x_label: `ball (${r.balls.map((b, i) => `${i + 1} = ${b.ball}`).join(', ')})`, y_label: 'e',
      whole: true, bars: { x, y: r.balls.map((b) => b.e), sigma: r.balls.map((b) => b.sigma_e || 0), label: 'e' }, line: null }]);
    return `e of ${r.balls.length} ball${r.balls.length === 1 ? '' : 's'}`;
  }

  function fillColumns(table) {
    const numeric = table.columns.filter((c) => Array.isArray(c.values));
    if (numeric.length < 2) {
      const e = new Error(`a fit needs two columns of numbers; the table has ${numeric.map((c) => c.name).join(', ') || 'none'}`);
      e.field = 'csv';
      throw e;
    }
    const label = (c) => (c.unit ? `${c.name} [${c.unit}]` : c.name);
    const ex = state.examples && state.examples.fit;
    for (const [id, fallback] of [['#fit-x', 0], ['#fit-y', 1]]) {
      const sel = $(id);
      const keep = sel.value;
      sel.textContent = '';
      for (const c of numeric) sel.append(dyn.el('option', { value: c.name, text: label(c) }));
      const names = numeric.map((c) => c.name);
      const preferred = ex && ex[id === '#fit-x' ? 'x' : 'y'];
      sel.value = names.includes(keep) ? keep : names.includes(preferred) ? preferred : names[fallback];
    }
    return numeric;
  }

  /** "L = 1.5 m, theta0 = 12 deg" → {L: "1.5 m", theta0: "12 deg"}. */
  function parseParams(text) {
    const out = {};
    for (const part of text.split(',').map((p) => p.trim()).filter(Boolean)) {
      const i = part.indexOf('=');
      if (i < 1) {
        const e = new Error(`'${part}' should be NAME = value, e.g. L = 1.5 m`);
        e.field = 'fit-params';
        throw e;
      }
      out[part.slice(0, i).trim()] = part.slice(i + 1).trim();
    }
    return out;
  }

  /** An activity's parameters estimated from the measured column (POST /api/fit/activity). */
  async function activityFit(x, y) {
    const estimate = $('#fit-estimate').value.split(',').map((n) => n.trim()).filter(Boolean);
    const r = await post('/api/fit/activity', {
      columns: [x, y], x: x.name, y: y.name, activity: $('#fit-activity').value,
      estimate, params: parseParams($('#fit-params').value),
    });
    const tbody = $('#summary tbody');
    for (const p of r.params) tbody.append(row(p.name, p.name, p.value, p.sigma, p.unit, `estimated from ${r.column.name}`));
    tbody.append(row('s', 's (residual scatter)', r.s, null, r.column.unit, `${r.dof} degrees of freedom, ${r.runs} runs of the model`));
    $('#results-title').textContent = `${r.activity} fitted to ${y.name} against ${x.name}`;
    const ylab = r.column.unit ? `${r.column.name} [${r.column.unit}]` : r.column.name;
    drawPlots([
      { id: 'fit', title: `${r.activity} with the estimates`, x_label: 't [s]', y_label: ylab,
        series: [{ label: 'measured', x: r.t, y: r.measured, style: 'points' }, { label: 'model', x: r.t, y: r.fitted, style: 'line' }] },
      { id: 'residuals', title: 'Residuals (measured − model)', x_label: 't [s]', y_label: r.column.unit ? `residual [${r.column.unit}]` : 'residual',
        series: [{ label: 'residual', x: r.t, y: r.residuals, style: 'points' }] },
    ].map((p) => sortedPoints(p)));
    return `${r.params.map((p) => p.name).join(', ')} of ${r.activity} from ${r.t.length} points`;
  }

  async function curveFit(table) {
    const numeric = fillColumns(table);
    const x = numeric.find((c) => c.name === $('#fit-x').value);
    const y = numeric.find((c) => c.name === $('#fit-y').value);
    $('#fit-activity-set').hidden = $('#fit-model').value !== 'activity';
    if ($('#fit-model').value === 'activity') return activityFit(x, y);
    const r = await post('/api/fit', { columns: [x, y], x: x.name, y: y.name, model: $('#fit-model').value });
    const tbody = $('#summary tbody');
    for (const p of r.params) tbody.append(row(p.name, p.name, p.value, p.sigma, p.unit, ''));
    tbody.append(row('s', 's (residual scatter)', r.s, null, y.unit, `${r.dof} degrees of freedom`));
    $('#results-title').textContent = `${r.formula} fitted to ${y.name} against ${x.name}`;
    const label = (c) => (c.unit ? `${c.name} [${c.unit}]` : c.name);
    drawPlots([
      { id: 'fit', title: `${r.formula}`, x_label: label(x), y_label: label(y),
        series: [{ label: 'measured', x: x.values, y: y.values, style: 'points' }, { label: 'fit', x: r.curve.x, y: r.curve.y, style: 'line' }] },
      { id: 'residuals', title: 'Residuals (measured − fit)', x_label: label(x), y_label: y.unit ? `residual [${y.unit}]` : 'residual',
        series: [{ label: 'residual', x: x.values, y: r.residuals, style: 'points' }] },
    ].map((p) => sortedPoints(p)));
    return `${r.params.length} parameters from ${x.values.length} points`;
  }

  /** A scatter whose x is out of order is drawn by uPlot in x-y mode; sorting the
   * points keeps the aligned mode (and its live legend) for ordinary tables. */
  function sortedPoints(plot) {
    for (const s of plot.series) {
      const order = s.x.map((_, i) => i).sort((i, j) => s.x[i] - s.x[j]);
      s.x = order.map((i) => s.x[i]);
      s.y = order.map((i) => s.y[i]);
    }
    return plot;
  }

  async function analyse() {
    const csv = $('#in-csv').value;
    state.texts[state.kind] = csv;
    exampleNote();
    const ticket = {};
    state.busy = ticket;
    setState('loading', 'Analysing…');
    let summary;
    let answer;
    try {
      if (state.kind === 'fit') {
        answer = await post('/api/table', { csv });
      } else {
        answer = await post(`/api/analyze/${state.kind}`, { csv });
      }
      if (state.busy !== ticket) return;
      clearOutput();
      $('#results-title').textContent = KINDS[state.kind].title;
      $('#results-card').hidden = false;
      if (state.kind === 'pendulum-g') summary = pendulum(answer);
      else if (state.kind === 'restitution') summary = drops(answer);
      else summary = await curveFit(answer);
    } catch (e) {
      if (state.busy !== ticket) return;
      clearOutput();
      showError(e);
      return;
    }
    if (state.busy !== ticket) return;
    state.analyses += 1;
    document.body.dataset.analyses = String(state.analyses);
    setState('ready', summary);
  }

  // ---------- wiring ----------

  const guard = (f) => async (...args) => {
    try {
      await f(...args);
    } catch (e) {
      showError(e);
    }
  };

  for (const input of document.querySelectorAll('input[name=kind]')) {
    input.addEventListener('change', guard(async () => {
      if (!input.checked) return;
      setKind(input.value, false);
      await analyse();
    }));
  }
  $('#analyse').addEventListener('click', guard(analyse));
  $('#in-csv').addEventListener('input', exampleNote);
  $('#in-csv').addEventListener('keydown', (e) => {
    if (e.key === 'Enter' && (e.ctrlKey || e.metaKey)) { e.preventDefault(); guard(analyse)(); }
  });
  $('#in-file').addEventListener('change', guard(async (e) => {
    const f = e.target.files[0];
    if (!f) return;
    // Read here, in the browser: only the text goes to the server.
    $('#in-csv').value = await f.text();
    $('#csv-note').textContent = `Opened ${f.name} (${f.size} bytes).`;
    state.texts[state.kind] = $('#in-csv').value;
    await analyse();
    $('#csv-note').textContent = `Opened ${f.name} (${f.size} bytes).`;
  }));
  $('#example').addEventListener('click', guard(async () => {
    delete state.texts[state.kind];
    setKind(state.kind, true);
    await analyse();
  }));
  for (const id of ['#fit-x', '#fit-y', '#fit-model', '#fit-activity']) $(id).addEventListener('change', guard(analyse));
  for (const id of ['#fit-estimate', '#fit-params']) {
    $(id).addEventListener('keydown', (e) => { if (e.key === 'Enter') { e.preventDefault(); guard(analyse)(); } });
  }

  // Charts are drawn at the width of their column: a change of width redraws them.
  let resizeTimer = null;
  let chartWidth = window.innerWidth;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      if (window.innerWidth === chartWidth) return;
      chartWidth = window.innerWidth;
      const plots = state.plots;
      for (const u of state.charts) u.destroy();
      state.charts = [];
      $('#charts').textContent = '';
      drawPlots(plots);
    }, 200);
  });

  async function start() {
    try {
      state.examples = await dyn.fetchJson('/api/analyze/examples');
      for (const a of await dyn.fetchJson('/api/activities')) {
        $('#fit-activity').append(dyn.el('option', { value: a.id, text: a.title }));
      }
      $('#fit-activity').value = 'pendulum-g';
    } catch (e) {
      setState('error', `Cannot load the examples: ${e.message}`);
      return;
    }
    const wanted = new URLSearchParams(location.search).get('kind');
    setKind(KINDS[wanted] ? wanted : 'pendulum-g', true);
    await analyse();
  }

  window.__analysis = { state, pm, fmtNum };
  start();
})();
