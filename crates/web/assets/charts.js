// Plots (view::Plot from the API) as interactive uPlot charts: zoom by dragging
// (double-click resets), hover read-out, click a legend entry to hide its series.
// Overlaid runs ("ghosts") are drawn faded and dashed under the current run.
'use strict';

dyn.charts = (function () {
  const HEIGHT = 260;

  function sorted(xs) {
    for (let i = 1; i < xs.length; i++) if (!(xs[i] >= xs[i - 1])) return false;
    return true;
  }

  function sameX(list) {
    const x = list[0].x;
    return list.every((s) => s.x.length === x.length && s.x.every((v, i) => v === x[i]));
  }

  /** Equal scales in x and y (trajectories): widen the narrower range to the plot's aspect. */
  function equalRanges(list, w, h) {
    let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
    for (const s of list) {
      s.x.forEach((x, i) => {
        const y = s.y[i];
        if (x === null || y === null) return;
        x0 = Math.min(x0, x); x1 = Math.max(x1, x);
        y0 = Math.min(y0, y); y1 = Math.max(y1, y);
      });
    }
    if (!Number.isFinite(x0)) return null;
    const pw = Math.max(w - 70, 50);
    const ph = Math.max(h - 60, 50);
    const span = Math.max((x1 - x0) / pw, (y1 - y0) / ph, 1e-12) * 1.08;
    const cx = (x0 + x1) / 2;
    const cy = (y0 + y1) / 2;
    return { x: [cx - span * pw / 2, cx + span * pw / 2], y: [cy - span * ph / 2, cy + span * ph / 2] };
  }

  /**
   * A y range that survives a curve constant to rounding (a conserved energy): uPlot's
   * own range finds no ticks in a span of 1e-15 J, so widen it to ±0.1 % of the value.
   */
  function flatSafe(u, min, max) {
    if (min === null || max === null || !Number.isFinite(min) || !Number.isFinite(max)) return [0, 1];
    const mag = Math.max(Math.abs(min), Math.abs(max));
    if (max - min <= 1e-9 * mag || max === min) {
      const c = (min + max) / 2;
      const h = mag > 0 ? 1e-3 * mag : 1;
      return [c - h, c + h];
    }
    return uPlot.rangeNum(min, max, 0.1, true);
  }

  /** The series to draw: the run's, then each ghost's, faded. */
  function collect(plot, ghosts) {
    const out = [];
    plot.series.forEach((s, i) => out.push({ ...s, color: dyn.tone(i), ghost: false }));
    ghosts.forEach((g, gi) => {
      const gp = g.plots.find((p) => p.id === plot.id);
      if (!gp) return;
      gp.series.forEach((s, i) => {
        // A reference curve the overlaid run shares with this one (R = L0) is drawn once.
        const same = plot.series.find((c) => c.label === s.label && c.style === s.style &&
          c.x.length === s.x.length && c.x.every((v, k) => v === s.x[k] && c.y[k] === s.y[k]));
        if (s.style === 'dashed' && same) return;
        out.push({ ...s, label: `${s.label} (${g.name})`, color: dyn.tone(i), ghost: true, gi });
      });
    });
    return out;
  }

  function seriesOpts(s) {
    const o = {
      label: s.label,
      stroke: s.ghost ? s.color + '66' : s.color,
      width: s.ghost ? 1.25 : 1.75,
      spanGaps: false,
      value: (u, v) => dyn.short(v),
    };
    if (s.style === 'dashed' || s.ghost) o.dash = s.style === 'dashed' ? [6, 4] : [2, 3];
    if (s.style === 'points') {
      o.paths = () => null;
      o.points = { show: true, size: 6, fill: s.color, stroke: s.color };
    } else {
      o.points = { show: false };
    }
    return o;
  }

  /**
   * Draws `plot` into `box` (replacing what was there); returns the uPlot instance.
   * Time plots share one x and use uPlot's aligned mode; curves in the plane (R against
   * θ, a trajectory) are not monotonic in x and use its x-y mode.
   */
  function draw(box, plot, ghosts, readout) {
    box.textContent = '';
    const list = collect(plot, ghosts).filter((s) => s.x.length > 0);
    const width = Math.max(box.clientWidth, 240);
    const aligned = list.length > 0 && list.every((s) => sorted(s.x));
    let data;
    let mode = 1;
    if (aligned && sameX(list)) {
      data = [list[0].x, ...list.map((s) => s.y)];
    } else if (aligned) {
      data = uPlot.join(list.map((s) => [s.x, s.y]));
    } else {
      mode = 2;
      data = [null, ...list.map((s) => [s.x, s.y])];
    }
    const ranges = plot.equal_aspect ? equalRanges(list, width, HEIGHT) : null;
    const xs = { time: false, distr: plot.x_log ? 3 : 1 };
    const ys = { distr: plot.y_log ? 3 : 1 };
    if (ranges) {
      xs.range = () => ranges.x;
      ys.range = () => ranges.y;
    } else if (!plot.y_log) {
      ys.range = flatSafe;
    }
    const opts = {
      mode,
      width,
      height: HEIGHT,
      scales: { x: xs, y: ys },
      legend: { live: mode === 1 },
      cursor: { drag: { x: true, y: mode === 2 } },
      axes: [
        { label: plot.x_label, values: (u, vals) => vals.map(dyn.short), size: 40, labelSize: 20 },
        { label: plot.y_label, values: (u, vals) => vals.map(dyn.short), size: 60, labelSize: 20 },
      ],
      series: mode === 1
        ? [{ label: plot.x_label, value: (u, v) => dyn.short(v) }, ...list.map(seriesOpts)]
        : [{}, ...list.map((s) => ({ ...seriesOpts(s), facets: [{ scale: 'x', auto: true }, { scale: 'y', auto: true }] }))],
      hooks: {
        setCursor: [
          (u) => {
            const { left, top } = u.cursor;
            if (left === undefined || left < 0 || top < 0) {
              readout.textContent = '\u00a0';
              return;
            }
            readout.textContent = `${plot.x_label} = ${dyn.short(u.posToVal(left, 'x'))}, ` +
              `${plot.y_label} = ${dyn.short(u.posToVal(top, 'y'))}`;
          },
        ],
      },
    };
    return new uPlot(opts, data, box);
  }

  /** The chart as a PNG: its canvas on white, with the title above. */
  function png(u, title) {
    const src = u.ctx.canvas;
    const pad = 30;
    const c = document.createElement('canvas');
    c.width = src.width;
    c.height = src.height + pad * (window.devicePixelRatio || 1);
    const ctx = c.getContext('2d');
    ctx.fillStyle = '#fff';
    ctx.fillRect(0, 0, c.width, c.height);
    ctx.fillStyle = '#222';
    const dpr = window.devicePixelRatio || 1;
    ctx.font = `${14 * dpr}px system-ui, sans-serif`;
    ctx.fillText(title, 10 * dpr, 20 * dpr);
    ctx.drawImage(src, 0, pad * dpr);
    return new Promise((resolve) => c.toBlob(resolve, 'image/png'));
  }

  return { draw, png };
})();
