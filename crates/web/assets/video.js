// The video page: open a clip (or image frames) locally, step through it, calibrate,
// mark and auto-track points, and turn the tracks into a table, plots, a period and a
// swing angle, a CSV for `dynlab fit` and a project file. Nothing is uploaded: frames are
// decoded by the browser and analysed here (tracker.js); only a fit's table of numbers
// goes to the server (/api/fit), on request.
'use strict';

(function () {
  const $ = (s) => document.querySelector(s);
  const T = dyn.track;
  const canvas = $('#frame');
  const ctx = canvas.getContext('2d');
  // The decoded frame, untouched by the marks drawn over it (the tracker reads this one).
  const raw = document.createElement('canvas');
  const rawCtx = raw.getContext('2d', { willReadFrequently: true });

  const state = {
    source: null, // {kind: 'video', name, video} | {kind: 'frames', name, files}
    width: 0,
    height: 0,
    frames: 0,
    fps: null, // frame spacing in the file
    rec: null, // the camera's rate (slow motion); null = same as fps
    frame: 0,
    shownFrame: -1,
    stick: [], // pixel points
    lengthText: '1 m',
    origin: null,
    angleDeg: 0,
    pivot: null,
    tracks: [{ name: 'A', points: new Map() }],
    current: 0,
    mode: 'mark',
    tracking: false,
    stopRequested: false,
    template: null, // {track, tpl}
    projectFile: null, // the clip a project opened without its clip was made from
    charts: [],
    fitCharts: [],
  };

  // ---------- small helpers ----------

  function setStatus(text, kind) {
    const s = $('#status');
    s.textContent = text;
    s.className = 'status' + (kind ? ' ' + kind : '');
  }

  function fieldError(id, message) {
    const input = $('#in-' + id);
    const err = $('#err-' + id);
    if (err) err.textContent = message || '';
    if (input) input.setAttribute('aria-invalid', message ? 'true' : 'false');
  }

  /** A positive number typed in a field, or an Error naming the field. */
  function positive(id, what) {
    const text = $('#in-' + id).value.trim();
    const v = Number(text);
    if (text === '' || !Number.isFinite(v) || v <= 0) throw Object.assign(new Error(`${what}: '${text}' is not a positive number`), { field: id });
    return v;
  }

  const track = () => state.tracks[state.current];
  const recFps = () => state.rec || state.fps;

  /** The calibration: origin, angle, metres per pixel (null scale = pixels). */
  function calibration() {
    let scale = null;
    let length = null;
    if (state.stick.length === 2) {
      try {
        length = T.parseLength(state.lengthText);
        const px = Math.hypot(state.stick[1].x - state.stick[0].x, state.stick[1].y - state.stick[0].y);
        if (px > 0) scale = length / px;
        fieldError('length', '');
      } catch (e) {
        fieldError('length', e.message);
      }
    }
    return {
      origin: state.origin || { x: 0, y: state.height },
      angle: (state.angleDeg * Math.PI) / 180,
      scale: scale || 1,
      calibrated: scale !== null,
      length,
    };
  }

  // ---------- frames ----------

  let seekChain = Promise.resolve();

  /** Decodes frame k into `raw` (serialised: one seek at a time). */
  function load(k) {
    seekChain = seekChain.then(() => decode(k)).catch((e) => {
      setStatus('Could not decode frame ' + k + ': ' + e.message, 'error');
    });
    return seekChain;
  }

  /**
   * Seeks and waits until the new frame is on show. 'seeked' alone is not enough: Chromium
   * sometimes fires it before the decoded frame replaces the old one, and drawImage then
   * copies the previous frame (a tracker would see the ball one frame late). A frame
   * callback (requestVideoFrameCallback) comes when the new frame is presented; if none
   * comes (the seek landed on the frame already shown), a short timeout ends the wait.
   */
  function seek(v, target) {
    return new Promise((resolve, reject) => {
      let seeked = false;
      let presented = !('requestVideoFrameCallback' in v);
      let timer = null;
      const cleanup = () => {
        v.removeEventListener('seeked', onSeeked);
        v.removeEventListener('error', onError);
        clearTimeout(timer);
      };
      const finish = () => {
        if (seeked && presented) { cleanup(); resolve(); }
      };
      const onSeeked = () => {
        seeked = true;
        if (!presented) timer = setTimeout(() => { presented = true; finish(); }, 400);
        finish();
      };
      const onError = () => { cleanup(); reject(new Error('the browser cannot decode this video')); };
      if (!presented) v.requestVideoFrameCallback(() => { presented = true; finish(); });
      v.addEventListener('seeked', onSeeked);
      v.addEventListener('error', onError);
      v.currentTime = target;
    });
  }

  async function decode(k) {
    const src = state.source;
    if (!src) return;
    if (src.kind === 'video') {
      const v = src.video;
      // The middle of frame k, so rounding in the decoder cannot land on a neighbour.
      // Until the rate is known (typed or measured) only the first frame can be shown.
      const target = state.fps ? (k + 0.5) / state.fps : 0;
      if (Math.abs(v.currentTime - target) > 1e-6 || state.shownFrame < 0) {
        await seek(v, target);
      }
      rawCtx.drawImage(v, 0, 0, state.width, state.height);
    } else {
      const bmp = await createImageBitmap(src.files[k]);
      rawCtx.clearRect(0, 0, raw.width, raw.height);
      rawCtx.drawImage(bmp, 0, 0);
      bmp.close();
    }
    state.shownFrame = k;
  }

  async function show(k) {
    if (!state.source) return;
    k = Math.max(0, Math.min(state.frames - 1, Math.round(k)));
    state.frame = k;
    await load(k);
    draw();
    $('#scrub').value = String(k);
    $('#frame-out').textContent = `${k + 1} / ${state.frames} · t = ${dyn.short(k / recFps())} s`;
    document.body.dataset.frame = String(k);
  }

  function frameGray() {
    return T.gray(rawCtx.getImageData(0, 0, raw.width, raw.height));
  }

  // ---------- drawing ----------

  /**
   * Puts the canvas on whole CSS pixels: a frame shown at a fractional position is
   * resampled (blurred by half a pixel) and a click cannot land on a pixel's corner.
   * Set through the CSSOM, which the page's style policy allows.
   */
  function snap() {
    canvas.style.transform = '';
    const r = canvas.getBoundingClientRect();
    const dx = Math.round(r.left) - r.left;
    const dy = Math.round(r.top) - r.top;
    if (Math.abs(dx) > 1e-3 || Math.abs(dy) > 1e-3) canvas.style.transform = `translate(${dx}px, ${dy}px)`;
  }
  window.addEventListener('resize', snap);
  window.addEventListener('scroll', snap, { passive: true });

  function dot(p, r, color, fill) {
    ctx.beginPath();
    ctx.arc(p.x, p.y, r, 0, 2 * Math.PI);
    if (fill) { ctx.fillStyle = color; ctx.fill(); } else { ctx.strokeStyle = color; ctx.lineWidth = 2; ctx.stroke(); }
  }

  function draw() {
    snap();
    ctx.drawImage(raw, 0, 0);
    const cal = calibration();
    // Axes at the origin, rotated by the axis angle (screen y is down).
    const o = cal.origin;
    const len = Math.min(state.width, state.height) * 0.12;
    const axis = (a, color, label) => {
      const e = { x: o.x + len * Math.cos(a), y: o.y - len * Math.sin(a) };
      ctx.strokeStyle = color; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(o.x, o.y); ctx.lineTo(e.x, e.y); ctx.stroke();
      ctx.fillStyle = color; ctx.font = '13px system-ui, sans-serif'; ctx.fillText(label, e.x + 3, e.y - 3);
    };
    axis(cal.angle, '#d1452f', 'x');
    axis(cal.angle + Math.PI / 2, '#2e9d48', 'y');
    if (state.stick.length) {
      ctx.strokeStyle = '#e08a12'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(state.stick[0].x, state.stick[0].y);
      if (state.stick[1]) ctx.lineTo(state.stick[1].x, state.stick[1].y);
      ctx.stroke();
      state.stick.forEach((p) => dot(p, 4, '#e08a12', false));
    }
    if (state.pivot) {
      const p = state.pivot;
      ctx.strokeStyle = '#8a56c2'; ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(p.x - 7, p.y); ctx.lineTo(p.x + 7, p.y); ctx.moveTo(p.x, p.y - 7); ctx.lineTo(p.x, p.y + 7); ctx.stroke();
    }
    state.tracks.forEach((tr, i) => {
      const color = dyn.tone(i);
      const pts = [...tr.points.entries()].sort((a, b) => a[0] - b[0]);
      ctx.strokeStyle = color + '99'; ctx.lineWidth = 1;
      ctx.beginPath();
      pts.forEach(([, p], j) => (j ? ctx.lineTo(p.x, p.y) : ctx.moveTo(p.x, p.y)));
      ctx.stroke();
      for (const [f, p] of pts) {
        if (f === state.frame) dot(p, 7, color, false);
        else dot(p, 1.5, color, true);
      }
    });
  }

  // ---------- opening ----------

  async function openVideo(file) {
    const video = document.createElement('video');
    video.muted = true;
    video.playsInline = true;
    video.preload = 'auto';
    const url = URL.createObjectURL(file);
    video.src = url;
    try {
      await new Promise((resolve, reject) => {
        video.addEventListener('loadeddata', resolve, { once: true });
        video.addEventListener('error', () => reject(new Error(`this browser cannot decode '${file.name}' (try WebM/VP9 or MP4/H.264)`)), { once: true });
      });
    } catch (e) {
      URL.revokeObjectURL(url);
      throw e;
    }
    if (video.duration === Infinity) {
      // A recorder's WebM may carry no length: a seek far ahead makes the browser find it.
      await new Promise((resolve) => {
        video.addEventListener('durationchange', resolve, { once: true });
        setTimeout(resolve, 3000);
        video.currentTime = 1e7;
      });
    }
    if (!(Number.isFinite(video.duration) && video.duration > 0 && video.videoWidth > 0)) {
      URL.revokeObjectURL(url);
      throw new Error(`this browser cannot decode '${file.name}': it finds no frames or no length in it (is the file cut short?); try WebM/VP9 or MP4/H.264`);
    }
    const fps = await measureFps(video);
    begin({ kind: 'video', name: file.name, video }, video.videoWidth, video.videoHeight);
    if (fps) {
      $('#in-fps').value = String(fps);
      $('#fps-note').textContent = `measured from the file: ${fps} fps (edit if wrong)`;
    } else {
      $('#fps-note').textContent = 'the browser cannot tell: type the frame rate';
    }
    applyFps();
    await show(0);
    update();
  }

  /**
   * The file's frame rate from the media times of presented frames while it plays
   * (requestVideoFrameCallback); the smallest spacing is one frame, since callbacks may
   * skip frames but never split one. Null when the browser cannot tell.
   */
  async function measureFps(video) {
    if (!('requestVideoFrameCallback' in video)) return null;
    const times = [];
    const got = new Promise((resolve) => {
      const step = (now, meta) => {
        times.push(meta.mediaTime);
        if (times.length >= 90) resolve();
        else video.requestVideoFrameCallback(step);
      };
      video.requestVideoFrameCallback(step);
      setTimeout(resolve, 4000);
    });
    try {
      await video.play();
    } catch (_) {
      return null;
    }
    await got;
    video.pause();
    const d = [];
    for (let i = 1; i < times.length; i++) if (times[i] - times[i - 1] > 1e-5) d.push(times[i] - times[i - 1]);
    if (d.length < 2) return null;
    // Containers round timestamps (WebM to 1 ms: 33, 34, 33 ms at 30 fps), so one delta
    // is not the rate: count the frames each delta spans and divide by the total time.
    const dmin = Math.min(...d);
    const frames = d.reduce((s, x) => s + Math.round(x / dmin), 0);
    const fps = frames / d.reduce((s, x) => s + x, 0);
    // Near a standard rate (29.97 and 30 are 0.1 % apart, within the rounding above), take
    // the one whose frame times k/rate reproduce the observed media times best.
    const standard = [23.976, 24, 25, 29.97, 30, 48, 50, 59.94, 60, 90, 100, 119.88, 120, 240];
    const misfit = (r) => Math.max(...times.map((m) => Math.abs(m - Math.round(m * r) / r)));
    const near = standard.filter((r) => Math.abs(fps / r - 1) < 0.005)
      .sort((a, b) => misfit(a) - misfit(b))[0];
    return near || Math.round(fps * 100) / 100;
  }

  function begin(source, width, height) {
    if (state.source && state.source.kind === 'video') URL.revokeObjectURL(state.source.video.src);
    // A new clip starts a new analysis, unless it is the clip of the project just opened.
    if (state.projectFile !== source.name) {
      state.tracks = [{ name: 'A', points: new Map() }];
      state.current = 0;
      state.stick = [];
      state.origin = null;
      state.pivot = null;
      state.template = null;
    }
    state.projectFile = null;
    state.source = source;
    state.width = width;
    state.height = height;
    state.shownFrame = -1;
    canvas.width = raw.width = width;
    canvas.height = raw.height = height;
    document.body.dataset.state = 'ready';
    setStatus(`${source.name}: ${width}×${height}. Click on the frame to mark the current track; ←/→ step.`);
  }

  async function openFrames(files) {
    const list = [...files].filter((f) => f.type.startsWith('image/') || /\.(png|jpe?g|webp|bmp|gif)$/i.test(f.name));
    if (!list.length) throw new Error('no image files among the selection');
    list.sort((a, b) => a.name.localeCompare(b.name, undefined, { numeric: true }));
    const first = await createImageBitmap(list[0]);
    begin({ kind: 'frames', name: list[0].name.replace(/[-_ .]*\d*\.\w+$/, '') || 'frames', files: list }, first.width, first.height);
    first.close();
    state.frames = list.length;
    if (!$('#in-fps').value) $('#in-fps').value = '30';
    $('#fps-note').textContent = 'image frames carry no rate: type it';
    applyFps();
    await show(0);
    update();
  }

  /** Reads the two rate fields; the frame count of a video follows the file's rate. */
  function applyFps() {
    try {
      state.fps = positive('fps', 'frames per second');
      fieldError('fps', '');
    } catch (e) {
      fieldError('fps', e.message);
      return false;
    }
    const recText = $('#in-rec').value.trim();
    if (recText === '') {
      state.rec = null;
      fieldError('rec', '');
    } else {
      try {
        state.rec = positive('rec', 'recorded at');
        fieldError('rec', '');
      } catch (e) {
        fieldError('rec', e.message);
      }
    }
    if (state.source && state.source.kind === 'video') {
      state.frames = Math.max(1, Math.round(state.source.video.duration * state.fps));
    }
    $('#scrub').max = String(Math.max(0, state.frames - 1));
    return true;
  }

  // ---------- clicks and keys ----------

  function pointer(e) {
    const r = canvas.getBoundingClientRect();
    return { x: ((e.clientX - r.left) * canvas.width) / r.width, y: ((e.clientY - r.top) * canvas.height) / r.height };
  }

  function setMode(m) {
    state.mode = m;
    document.querySelectorAll('button.mode').forEach((b) => b.setAttribute('aria-pressed', String(b.id === 'mode-' + m)));
    const hints = {
      mark: 'Click the point to track in this frame.',
      stick: state.stick.length === 1 ? 'Click the other end of the stick.' : 'Click one end of the scale stick.',
      origin: 'Click the origin of the axes.',
      axis: 'Click a point along the +x direction from the origin.',
      pivot: 'Click the pivot.',
    };
    if (state.source) setStatus(hints[m]);
  }

  // The x axis's arrow tip can be dragged round the origin to set the axis angle.
  let drag = null;
  function axisTip() {
    const cal = calibration();
    const len = Math.min(state.width, state.height) * 0.12;
    return { x: cal.origin.x + len * Math.cos(cal.angle), y: cal.origin.y - len * Math.sin(cal.angle) };
  }
  canvas.addEventListener('pointerdown', (e) => {
    if (!state.source || state.tracking) return;
    const p = pointer(e);
    const tip = axisTip();
    if (Math.hypot(p.x - tip.x, p.y - tip.y) <= 8) {
      drag = { moved: false };
      canvas.setPointerCapture(e.pointerId);
      e.preventDefault();
    }
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const p = pointer(e);
    const o = calibration().origin;
    if (Math.hypot(p.x - o.x, p.y - o.y) < 3) return;
    drag.moved = true;
    state.angleDeg = Math.round(((Math.atan2(o.y - p.y, p.x - o.x) * 180) / Math.PI) * 100) / 100;
    $('#in-angle').value = String(state.angleDeg);
    draw();
  });
  canvas.addEventListener('pointerup', () => {
    if (!drag) return;
    // The click that follows a drag is not a mark.
    if (drag.moved) suppressClick = true;
    drag = null;
    update();
  });
  let suppressClick = false;

  canvas.addEventListener('click', async (e) => {
    if (suppressClick) { suppressClick = false; return; }
    if (!state.source || state.tracking) return;
    const p = pointer(e);
    switch (state.mode) {
      case 'stick':
        if (state.stick.length >= 2) state.stick = [];
        state.stick.push(p);
        if (state.stick.length === 2) setMode('mark'); else setMode('stick');
        break;
      case 'origin':
        state.origin = p;
        setMode('mark');
        break;
      case 'axis': {
        const o = calibration().origin;
        state.angleDeg = Math.round(((Math.atan2(o.y - p.y, p.x - o.x) * 180) / Math.PI) * 100) / 100;
        $('#in-angle').value = String(state.angleDeg);
        setMode('mark');
        break;
      }
      case 'pivot':
        state.pivot = p;
        setMode('mark');
        break;
      default:
        track().points.set(state.frame, { x: p.x, y: p.y, score: null });
        state.template = null;
        if ($('#advance').checked && state.frame + 1 < state.frames) {
          update();
          await show(state.frame + 1);
          return;
        }
    }
    update();
  });

  document.addEventListener('keydown', (e) => {
    if (!state.source) return;
    const t = e.target;
    if (t && (t.tagName === 'INPUT' || t.tagName === 'SELECT' || t.tagName === 'TEXTAREA') && t.type !== 'range') return;
    if (e.key === 'ArrowRight') { e.preventDefault(); show(state.frame + 1); }
    if (e.key === 'ArrowLeft') { e.preventDefault(); show(state.frame - 1); }
  });

  // ---------- automatic tracking ----------

  /** The last tracked point before frame k and the one before it (for the prediction). */
  function history(points, k) {
    const before = [...points.keys()].filter((f) => f < k).sort((a, b) => b - a);
    return before.slice(0, 2).map((f) => ({ f, p: points.get(f) }));
  }

  async function autoTrack() {
    if (!state.source || state.tracking) return;
    const tr = track();
    // Out-of-range settings are brought into range (and shown so), not refused.
    const clamp = (id, lo, hi, def, round) => {
      let v = Number($(id).value);
      if ($(id).value.trim() === '' || !Number.isFinite(v)) v = def;
      v = Math.min(hi, Math.max(lo, round ? Math.round(v) : v));
      $(id).value = String(v);
      return v;
    };
    const r = clamp('#in-patch', 3, 40, 10, true);
    const radius = clamp('#in-search', 1, 80, 12, true);
    const thresh = clamp('#in-thresh', 0, 1, 0.8, false);
    await show(state.frame);
    let start = state.frame;
    if (tr.points.has(start)) {
      const tpl = T.template(frameGray(), tr.points.get(start), r);
      if (!tpl) { setStatus('The marked point is too close to the edge for a template: mark it further in.', 'error'); return; }
      state.template = { track: state.current, tpl };
    } else if (!state.template || state.template.track !== state.current) {
      setStatus('Mark the point in this frame first (click it), then auto-track.', 'error');
      return;
    } else {
      start -= 1; // continue after a skipped frame with the template already made
    }
    state.tracking = true;
    state.stopRequested = false;
    $('#stop').disabled = false;
    $('#auto').disabled = true;
    document.body.dataset.state = 'tracking';
    const t0 = performance.now();
    let n = 0;
    let message = null;
    for (let k = start + 1; k < state.frames; k++) {
      if (state.stopRequested) { message = `Stopped at frame ${k + 1}.`; break; }
      await show(k);
      const h = history(tr.points, k);
      if (!h.length) break;
      const gap = h.length === 2 ? (k - h[0].f) / (h[0].f - h[1].f) : 1;
      const predicted = T.predict(h[1] ? h[1].p : null, h[0].p, gap);
      const m = T.match(frameGray(), state.template.tpl, predicted, radius);
      if (!m || m.score < thresh) {
        message = `Lost the point at frame ${k + 1} (match score ${m ? m.score.toFixed(2) : 'none'} < ${thresh}): ` +
          'mark it by hand and auto-track again, or skip the frame.';
        break;
      }
      tr.points.set(k, m);
      n++;
      draw();
      if (n % 10 === 0) renderTable();
    }
    const ms = performance.now() - t0;
    state.tracking = false;
    $('#stop').disabled = true;
    $('#auto').disabled = false;
    document.body.dataset.state = message && message.startsWith('Lost') ? 'lost' : 'ready';
    update();
    const rate = n > 0 ? ` (${(n / (ms / 1000)).toFixed(0)} frames/s)` : '';
    setStatus((message || `Tracked to the last frame.`) + ` ${n} frames tracked${rate}.`, message && message.startsWith('Lost') ? 'error' : '');
  }

  // ---------- the analysis of a track ----------

  /** Everything derived from a track: rows and series in world units. */
  function analyse(tr) {
    const cal = calibration();
    const u = cal.calibrated ? 'm' : 'px';
    const frames = [...tr.points.keys()].sort((a, b) => a - b);
    const fps = recFps() || 1;
    const t = frames.map((f) => f / fps);
    const pts = frames.map((f) => T.toWorld(tr.points.get(f), cal));
    const w = Math.max(1, Math.round(Number($('#in-smooth').value) || 1));
    const xs = T.smooth(pts.map((p) => p.x), w);
    const ys = T.smooth(pts.map((p) => p.y), w);
    const dx = T.derivatives(t, xs);
    const dy = T.derivatives(t, ys);
    const out = {
      unit: u, frames, t, x: pts.map((p) => p.x), y: pts.map((p) => p.y),
      vx: dx.v, vy: dy.v, ax: dx.a, ay: dy.a,
      score: frames.map((f) => tr.points.get(f).score),
      theta: null,
    };
    if (state.pivot) {
      const pv = T.toWorld(state.pivot, cal);
      const th = T.angles(frames.map((f, i) => ({ x: xs[i], y: ys[i] })), pv);
      const thRaw = T.angles(pts, pv);
      const d = T.derivatives(t, th);
      out.theta = thRaw;
      out.omega = d.v;
      out.alpha = d.a;
      out.r = pts.map((p) => Math.hypot(p.x - pv.x, p.y - pv.y));
    }
    return out;
  }

  const degMode = () => $('#in-angle-unit').value === 'deg';
  const ang = (v) => (v === null ? null : degMode() ? (v * 180) / Math.PI : v);

  /** The table's columns: key, header (with unit), values. */
  function columns(a) {
    const u = a.unit;
    const au = degMode() ? '°' : 'rad';
    const cols = [
      ['frame', 'frame', a.frames],
      ['t', 't [s]', a.t],
      ['x', `x [${u}]`, a.x],
      ['y', `y [${u}]`, a.y],
      ['vx', `vx [${u}/s]`, a.vx],
      ['vy', `vy [${u}/s]`, a.vy],
      ['ax', `ax [${u}/s²]`, a.ax],
      ['ay', `ay [${u}/s²]`, a.ay],
    ];
    if (a.theta) {
      cols.push(['theta', `θ [${au}]`, a.theta.map(ang)]);
      cols.push(['omega', `ω [${au}/s]`, a.omega.map(ang)]);
      cols.push(['alpha', `α [${au}/s²]`, a.alpha.map(ang)]);
    }
    cols.push(['score', 'score', a.score]);
    return cols;
  }

  function renderTable() {
    const a = analyse(track());
    const cols = columns(a);
    const table = $('#table');
    table.textContent = '';
    table.append(dyn.el('thead', {}, dyn.el('tr', {}, ...cols.map(([k, h]) => dyn.el('th', { 'data-col': k, text: h })))));
    const body = dyn.el('tbody');
    a.frames.forEach((f, i) => {
      body.append(dyn.el('tr', { 'data-frame': f }, ...cols.map(([k, , vs]) => {
        const v = vs[i];
        const text = k === 'frame' ? String(f + 1) : k === 'score' ? (v === null ? 'hand' : v.toFixed(3)) : dyn.human(v);
        return dyn.el('td', { class: 'num', 'data-col': k, 'data-value': v === null ? '' : String(v), text });
      })));
    });
    table.append(body);
    $('#table-note').textContent = `${track().name}: ${a.frames.length} points` +
      (calibration().calibrated ? '' : ' · not calibrated (pixels, y up from the bottom left)');
    const fitCol = $('#fit-col');
    const keep = fitCol.value;
    fitCol.textContent = '';
    for (const [k, h] of cols) if (k !== 'frame' && k !== 't' && k !== 'score') fitCol.append(dyn.el('option', { value: k, text: `${h} against t` }));
    if ([...fitCol.options].some((o) => o.value === keep)) fitCol.value = keep;
    return a;
  }

  /** The complete elliptic integral K(k) by the arithmetic–geometric mean (A&S 17.6). */
  function ellipticK(k) {
    let a = 1;
    let b = Math.sqrt(1 - k * k);
    for (let i = 0; i < 30 && Math.abs(a - b) > 1e-15; i++) [a, b] = [(a + b) / 2, Math.sqrt(a * b)];
    return Math.PI / (2 * a);
  }

  function renderResults(a) {
    const body = $('#results tbody');
    body.textContent = '';
    const links = $('#links');
    links.textContent = '';
    const row = (key, label, value, unit, note) => body.append(dyn.el('tr', { 'data-key': key },
      dyn.el('th', { text: label }), dyn.el('td', { class: 'num value', 'data-value': String(value), text: dyn.human(value) }),
      dyn.el('td', { text: unit }), dyn.el('td', { class: 'meaning', text: note || '' })));
    const cal = calibration();
    if (cal.calibrated) row('scale', 'scale', 1 / cal.scale, 'px/m', `stick ${dyn.short(cal.length)} m`);
    row('points', 'points', a.frames.length, '', `${track().name}`);
    if (!a.theta || a.frames.length < 3) return;
    const deg = 180 / Math.PI;
    const L = a.r.reduce((s, v) => s + v, 0) / a.r.length;
    row('L', 'L (pivot to point, mean)', L, a.unit, 'the pendulum length if the point is the bob\'s centre');
    const { hi, lo } = T.extremes(a.theta);
    const phiMax = Math.max(Math.abs(hi), Math.abs(lo));
    row('phi_max', 'φ_max (largest swing from the vertical)', phiMax * deg, '°', 'for the ballistic pendulum');
    const amp = (hi - lo) / 2;
    row('amplitude', 'θ amplitude (half peak-to-peak)', amp * deg, '°', '');
    // ω just after the impact (a swing from rest), corrected for the slowing before the
    // first frame that can measure it; without rest frames before the motion there is
    // no impact to speak of.
    const hit = T.omegaAfterImpact(a.theta, a.omega, a.alpha);
    if (hit) {
      row('omega_after', 'ω just after the impact', Math.abs(hit.omega), 'rad/s',
        `at frame ${a.frames[hit.frame] + 1}, corrected by energy to the hit`);
    }
    const P = T.period(a.t, a.theta);
    const query = new URLSearchParams();
    if (P) {
      row('period', 'period T (zero crossings)', P.T, 's', `${P.periods} full period${P.periods === 1 ? '' : 's'}`);
      if (a.unit === 'm') {
        const K = ellipticK(Math.sin(amp / 2));
        const g = L * ((4 * K) / P.T) ** 2;
        row('g', 'g from T, L and the amplitude', g, 'm/s²', 'L (4 K(sin(θ₀/2)) / T)²');
        query.set('L', `${dyn.human(L)} m`);
        query.set('theta0', `${dyn.human(amp * deg)} deg`);
        query.set('T_measured', `${dyn.human(P.T)} s`);
        links.append(dyn.el('a', { id: 'to-pendulum-g', href: `/activities/pendulum-g?${query}`, text: 'Open pendulum-g with L, θ₀ and T' }));
      }
    }
    const bq = new URLSearchParams({ phi_max: `${dyn.human(phiMax * deg)} deg` });
    links.append(' ', dyn.el('a', { id: 'to-ballistic', href: `/activities/ballistic-pendulum?${bq}`, text: 'Open ballistic-pendulum with φ_max' }));
  }

  function figure(box, plot, store) {
    const chartBox = dyn.el('div', { class: 'chart' });
    const readout = dyn.el('p', { class: 'readout', 'aria-live': 'off', text: '\u00a0' });
    box.append(dyn.el('figure', { class: 'card plot', 'data-plot': plot.id },
      dyn.el('figcaption', {}, dyn.el('span', { text: plot.title })), chartBox, readout));
    store.push(dyn.charts.draw(chartBox, plot, [], readout));
  }

  function renderCharts(a) {
    state.charts.forEach((u) => u.destroy());
    state.charts = [];
    const box = $('#charts');
    box.textContent = '';
    if (a.frames.length < 2) return;
    const u = a.unit;
    const s = (label, x, y, style) => ({ label, x, y, style: style || 'line' });
    const plots = [
      { id: 'x_t', title: 'x(t)', x_label: 't [s]', y_label: `x [${u}]`, series: [s('x', a.t, a.x)] },
      { id: 'y_t', title: 'y(t)', x_label: 't [s]', y_label: `y [${u}]`, series: [s('y', a.t, a.y)] },
    ];
    if (a.theta) plots.push({ id: 'theta_t', title: 'θ(t)', x_label: 't [s]', y_label: `θ [${degMode() ? '°' : 'rad'}]`, series: [s('θ', a.t, a.theta.map(ang))] });
    plots.push({ id: 'path', title: 'path y(x)', x_label: `x [${u}]`, y_label: `y [${u}]`, equal_aspect: true, series: [s(track().name, a.x, a.y)] });
    for (const p of plots) figure(box, p, state.charts);
  }

  function update() {
    draw();
    const a = renderTable();
    renderResults(a);
    renderCharts(a);
    const cal = calibration();
    $('#cal-out').textContent = cal.calibrated
      ? `stick ${dyn.short(Math.hypot(state.stick[1].x - state.stick[0].x, state.stick[1].y - state.stick[0].y))} px = ${dyn.short(cal.length)} m → ${dyn.short(1 / cal.scale)} px/m`
      : state.stick.length === 1 ? 'one end marked: click the other' : 'no stick yet: positions are in pixels';
    refreshTrackList();
  }

  function refreshTrackList() {
    const sel = $('#in-track');
    sel.textContent = '';
    state.tracks.forEach((t, i) => sel.append(dyn.el('option', { value: String(i), text: `${t.name} (${t.points.size})` })));
    sel.value = String(state.current);
    if (document.activeElement !== $('#in-name')) $('#in-name').value = track().name;
  }

  // ---------- CSV, project ----------

  /** The track as CSV with "name [unit]" headers, the format `dynlab fit` reads. */
  function csv() {
    const a = analyse(track());
    const cols = columns(a).filter(([k]) => k !== 'score');
    const header = cols.map(([k, h]) => (k === 'frame' ? 'frame' : h.replace('θ', 'theta').replace('ω', 'omega').replace('α', 'alpha')
      .replace('°', 'deg').replace('s²', 's^2')));
    // Every cell is a number (the CLI refuses gaps): at the ends, where a central
    // difference has no neighbour, the derivatives repeat the nearest one.
    const fill = (vs) => vs.map((v, i) => {
      if (v !== null) return v;
      for (let d = 1; d < vs.length; d++) {
        if (i + d < vs.length && vs[i + d] !== null) return vs[i + d];
        if (i - d >= 0 && vs[i - d] !== null) return vs[i - d];
      }
      return 0;
    });
    const data = cols.map(([k, , vs]) => (k === 'frame' ? vs.map((f) => f + 1) : fill(vs)));
    const lines = [header.join(',')];
    for (let i = 0; i < a.frames.length; i++) lines.push(data.map((vs) => String(vs[i])).join(','));
    return lines.join('\n') + '\n';
  }

  function project() {
    return {
      dynlab_video_project: 1,
      file: state.source ? state.source.name : null,
      width: state.width,
      height: state.height,
      frames: state.frames,
      fps: state.fps,
      recorded_fps: state.rec,
      calibration: { stick: state.stick, length: state.lengthText, origin: state.origin, angle_deg: state.angleDeg },
      pivot: state.pivot,
      tracks: state.tracks.map((t) => ({
        name: t.name,
        points: [...t.points.entries()].sort((a, b) => a[0] - b[0]).map(([f, p]) => [f, p.x, p.y, p.score]),
      })),
      current: state.current,
      settings: {
        patch: Number($('#in-patch').value), search: Number($('#in-search').value),
        threshold: Number($('#in-thresh').value), smoothing: Number($('#in-smooth').value),
        angles: $('#in-angle-unit').value,
      },
    };
  }

  const isPoint = (p) => p && Number.isFinite(p.x) && Number.isFinite(p.y);

  /** Reads a project; throws an Error naming the bad field. */
  function restore(pj) {
    if (!pj || pj.dynlab_video_project !== 1) throw new Error('not a dynlab video project (no "dynlab_video_project": 1)');
    if (!Array.isArray(pj.tracks) || !pj.tracks.length) throw new Error('tracks: the project has none');
    const tracks = pj.tracks.map((t, i) => {
      if (!Array.isArray(t.points)) throw new Error(`tracks[${i}].points: not a list`);
      const points = new Map();
      for (const q of t.points) {
        if (!Array.isArray(q) || !Number.isInteger(q[0]) || !Number.isFinite(q[1]) || !Number.isFinite(q[2])) throw new Error(`tracks[${i}].points: [frame, x, y, score] expected`);
        points.set(q[0], { x: q[1], y: q[2], score: Number.isFinite(q[3]) ? q[3] : null });
      }
      return { name: String(t.name || `track ${i + 1}`), points };
    });
    const c = pj.calibration || {};
    state.stick = Array.isArray(c.stick) ? c.stick.filter(isPoint).slice(0, 2) : [];
    state.lengthText = typeof c.length === 'string' ? c.length : '1 m';
    state.origin = isPoint(c.origin) ? c.origin : null;
    state.angleDeg = Number.isFinite(c.angle_deg) ? c.angle_deg : 0;
    state.pivot = isPoint(pj.pivot) ? pj.pivot : null;
    state.tracks = tracks;
    state.current = Math.min(Math.max(0, Number(pj.current) || 0), tracks.length - 1);
    $('#in-length').value = state.lengthText;
    $('#in-angle').value = String(state.angleDeg);
    if (Number.isFinite(pj.fps)) $('#in-fps').value = String(pj.fps);
    $('#in-rec').value = Number.isFinite(pj.recorded_fps) ? String(pj.recorded_fps) : '';
    const s = pj.settings || {};
    if (Number.isFinite(s.patch)) $('#in-patch').value = String(s.patch);
    if (Number.isFinite(s.search)) $('#in-search').value = String(s.search);
    if (Number.isFinite(s.threshold)) $('#in-thresh').value = String(s.threshold);
    if (Number.isFinite(s.smoothing)) $('#in-smooth').value = String(s.smoothing);
    if (s.angles === 'rad' || s.angles === 'deg') $('#in-angle-unit').value = s.angles;
    if (!state.source) {
      // Without the clip the analysis still shows: tables, plots, results.
      state.projectFile = pj.file || null;
      state.width = pj.width || 0;
      state.height = pj.height || 0;
      state.fps = Number(pj.fps) || null;
      state.rec = Number.isFinite(pj.recorded_fps) ? pj.recorded_fps : null;
    } else {
      applyFps();
    }
    update();
    setStatus(`Opened the project of ${pj.file || 'a clip'}` + (state.source ? '.' : ': open the same clip to see the frames.'));
  }

  // ---------- fit (server) ----------

  async function fit() {
    const a = analyse(track());
    const key = $('#fit-col').value;
    const col = columns(a).find(([k]) => k === key);
    const errBox = $('#fit-error');
    errBox.hidden = true;
    if (!col) return;
    const keep = a.t.map((_, i) => col[2][i] !== null);
    const header = col[1];
    const unit = (header.match(/\[(.*)\]/) || [null, ''])[1];
    const body = {
      columns: [
        { name: 't', unit: 's', values: a.t.filter((_, i) => keep[i]) },
        { name: key, unit, values: col[2].filter((_, i) => keep[i]) },
      ],
      x: 't',
      y: key,
      model: $('#fit-model').value,
    };
    let r;
    try {
      r = await dyn.fetchJson('/api/fit', { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    } catch (e) {
      errBox.textContent = `Fit refused (${e.field || 'fit'}): ${e.message}`;
      errBox.hidden = false;
      return;
    }
    const table = $('#fit-params');
    table.textContent = '';
    table.append(dyn.el('thead', {}, dyn.el('tr', {}, ...['parameter', 'value', '± σ', 'unit'].map((h) => dyn.el('th', { text: h })))));
    const tb = dyn.el('tbody');
    for (const p of r.params) {
      tb.append(dyn.el('tr', { 'data-key': p.name }, dyn.el('th', { text: p.name }),
        dyn.el('td', { class: 'num value', 'data-value': String(p.value), text: dyn.human(p.value) }),
        dyn.el('td', { class: 'num sigma', 'data-value': String(p.sigma), text: dyn.human(p.sigma) }),
        dyn.el('td', { text: p.unit })));
    }
    tb.append(dyn.el('tr', {}, dyn.el('th', { text: 's (residual scatter)' }), dyn.el('td', { class: 'num', text: dyn.human(r.s) }), dyn.el('td', {}), dyn.el('td', { text: unit })));
    table.append(dyn.el('caption', { text: r.formula }), tb);
    const xs = body.columns[0].values;
    state.fitPlots = [
      { id: 'fit', title: `${r.formula}`, x_label: 't [s]', y_label: header,
        series: [{ label: 'measured', x: xs, y: body.columns[1].values, style: 'points' }, { label: 'fit', x: r.curve.x, y: r.curve.y, style: 'line' }] },
      { id: 'residuals', title: 'residuals', x_label: 't [s]', y_label: `residual [${unit}]`,
        series: [{ label: 'residual', x: xs, y: r.residuals, style: 'points' }] },
    ];
    renderFitCharts();
    document.body.dataset.fit = String(Number(document.body.dataset.fit || 0) + 1);
  }

  function renderFitCharts() {
    state.fitCharts.forEach((u) => u.destroy());
    state.fitCharts = [];
    const box = $('#fit-charts');
    box.textContent = '';
    for (const p of state.fitPlots || []) figure(box, p, state.fitCharts);
  }

  // Charts are drawn at the width of their column: a change of width redraws them.
  let resizeTimer = null;
  let chartWidth = window.innerWidth;
  window.addEventListener('resize', () => {
    clearTimeout(resizeTimer);
    resizeTimer = setTimeout(() => {
      if (window.innerWidth === chartWidth) return;
      chartWidth = window.innerWidth;
      renderCharts(analyse(track()));
      renderFitCharts();
    }, 200);
  });

  // ---------- wiring ----------

  const guard = (f) => async (...args) => {
    try {
      await f(...args);
    } catch (e) {
      setStatus(e.message, 'error');
      document.body.dataset.state = 'error';
    }
  };

  $('#in-video').addEventListener('change', guard(async (e) => {
    if (e.target.files[0]) { setStatus('Opening…', 'loading'); await openVideo(e.target.files[0]); }
  }));
  $('#in-frames').addEventListener('change', guard(async (e) => {
    if (e.target.files.length) { setStatus('Opening…', 'loading'); await openFrames(e.target.files); }
  }));
  for (const id of ['#in-fps', '#in-rec']) {
    $(id).addEventListener('change', guard(async () => {
      if (applyFps() && state.source) { update(); await show(Math.min(state.frame, state.frames - 1)); }
    }));
  }
  $('#in-length').addEventListener('change', () => { state.lengthText = $('#in-length').value; update(); });
  $('#in-angle').addEventListener('change', () => {
    const v = Number($('#in-angle').value);
    if (!Number.isFinite(v)) { fieldError('angle', `'${$('#in-angle').value}' is not a number of degrees`); return; }
    fieldError('angle', '');
    state.angleDeg = v;
    update();
  });
  for (const m of ['stick', 'origin', 'axis', 'mark', 'pivot']) {
    $('#mode-' + m).addEventListener('click', () => {
      if (m === 'stick') state.stick = [];
      setMode(m);
      draw();
    });
  }
  $('#in-track').addEventListener('change', () => { state.current = Number($('#in-track').value); update(); });
  $('#add-track').addEventListener('click', () => {
    const name = String.fromCharCode(65 + (state.tracks.length % 26)) + (state.tracks.length >= 26 ? state.tracks.length : '');
    state.tracks.push({ name, points: new Map() });
    state.current = state.tracks.length - 1;
    setMode('mark');
    update();
  });
  $('#in-name').addEventListener('change', () => { track().name = $('#in-name').value.trim() || track().name; update(); });
  $('#auto').addEventListener('click', guard(autoTrack));
  $('#stop').addEventListener('click', () => { state.stopRequested = true; });
  $('#skip').addEventListener('click', guard(async () => {
    track().points.delete(state.frame);
    update();
    await show(state.frame + 1);
  }));
  $('#unmark').addEventListener('click', () => { track().points.delete(state.frame); update(); });
  for (const id of ['#in-smooth', '#in-angle-unit']) $(id).addEventListener('change', update);
  $('#first').addEventListener('click', () => show(0));
  $('#prev').addEventListener('click', () => show(state.frame - 1));
  $('#next').addEventListener('click', () => show(state.frame + 1));
  $('#scrub').addEventListener('input', () => show(Number($('#scrub').value)));
  $('#in-goto').addEventListener('change', () => {
    const text = $('#in-goto').value.trim();
    const m = text.match(/^([\d.]+)\s*(s)?$/);
    if (!m) { setStatus(`go to: '${text}' is neither a frame number nor a time like 0.4 s`, 'error'); return; }
    show(m[2] ? Number(m[1]) * recFps() : Number(m[1]) - 1);
  });
  $('#dl-csv').addEventListener('click', () => {
    const base = (state.source ? state.source.name.replace(/\.\w+$/, '') : 'video');
    dyn.download(new Blob([csv()], { type: 'text/csv' }), `${base}-${track().name}.csv`);
  });
  $('#dl-project').addEventListener('click', () => {
    const base = (state.source ? state.source.name.replace(/\.\w+$/, '') : 'video');
    dyn.download(new Blob([JSON.stringify(project(), null, 1)], { type: 'application/json' }), `${base}.dynlab-video.json`);
  });
  $('#in-project').addEventListener('change', guard(async (e) => {
    const f = e.target.files[0];
    if (!f) return;
    let pj;
    try {
      pj = JSON.parse(await f.text());
    } catch (err) {
      throw new Error(`${f.name} is not JSON: ${err.message}`);
    }
    restore(pj);
  }));
  $('#fit').addEventListener('click', guard(fit));

  // For tests and the console: the state and the CSV, read-only in spirit.
  window.__video = { state, csv, project, analyse: () => analyse(track()) };
  update();
})();
