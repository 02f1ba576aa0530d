// The video page's numerics, with no DOM: grayscale frames, template matching by
// normalised cross-correlation, calibration, kinematics by finite differences, smoothing,
// angles about a pivot and the period from zero crossings. video.js drives it.
'use strict';

dyn.track = (function () {
  /**
   * A frame's luminance (Rec. 601 weights) as a Float32Array, from canvas ImageData.
   * Colour carries little for a tracker of shapes and costs three times the work.
   */
  function gray(imageData) {
    const { data, width, height } = imageData;
    const g = new Float32Array(width * height);
    for (let i = 0, j = 0; j < g.length; i += 4, j++) {
      g[j] = 0.299 * data[i] + 0.587 * data[i + 1] + 0.114 * data[i + 2];
    }
    return { g, width, height };
  }

  /**
   * The template: the (2r+1)² patch centred on the pixel nearest to point p, with its
   * mean removed and its norm, plus the sub-pixel offset of p from that pixel (kept so a
   * match reports the marked point itself, not the patch centre). Null when the patch
   * does not fit in the frame.
   */
  function template(frame, p, r) {
    const cx = Math.round(p.x);
    const cy = Math.round(p.y);
    if (cx - r < 0 || cy - r < 0 || cx + r >= frame.width || cy + r >= frame.height) return null;
    const n = 2 * r + 1;
    const t = new Float32Array(n * n);
    let mean = 0;
    for (let j = 0; j < n; j++) {
      for (let i = 0; i < n; i++) {
        const v = frame.g[(cy - r + j) * frame.width + (cx - r + i)];
        t[j * n + i] = v;
        mean += v;
      }
    }
    mean /= n * n;
    let norm = 0;
    for (let k = 0; k < t.length; k++) {
      t[k] -= mean;
      norm += t[k] * t[k];
    }
    return { t, r, n, norm: Math.sqrt(norm), dx: p.x - cx, dy: p.y - cy };
  }

  /** NCC of the template against the frame's patch centred on pixel (cx, cy), in [−1, 1]. */
  function nccAt(frame, tpl, cx, cy) {
    const { r, n, t } = tpl;
    if (cx - r < 0 || cy - r < 0 || cx + r >= frame.width || cy + r >= frame.height) return -Infinity;
    const w = frame.width;
    const g = frame.g;
    let s = 0;
    let s2 = 0;
    let st = 0;
    for (let j = 0; j < n; j++) {
      const row = (cy - r + j) * w + (cx - r);
      const trow = j * n;
      for (let i = 0; i < n; i++) {
        const v = g[row + i];
        s += v;
        s2 += v * v;
        st += v * t[trow + i];
      }
    }
    const m = n * n;
    // Σ(v − v̄)(t) = Σ v t because t has zero mean; Σ(v − v̄)² = Σv² − (Σv)²/m.
    const varv = s2 - (s * s) / m;
    if (varv <= 1e-9 || tpl.norm <= 1e-9) return 0;
    return st / (Math.sqrt(varv) * tpl.norm);
  }

  /**
   * The vertex offset of the parabola through (−1, a), (0, b), (1, c), in [−0.5, 0.5]:
   * the sub-pixel position of a correlation peak (the classic three-point estimator).
   */
  function parabola(a, b, c) {
    const d = a - 2 * b + c;
    if (!(d < 0)) return 0;
    const off = (0.5 * (a - c)) / d;
    return Math.max(-0.5, Math.min(0.5, off));
  }

  /**
   * Finds the template in `frame` within `radius` pixels of `predicted` (the marked point's
   * predicted position). Returns {x, y, score}: the marked point's new position (sub-pixel)
   * and the peak's NCC, or null when no patch position fits in the frame.
   */
  function match(frame, tpl, predicted, radius) {
    const pcx = Math.round(predicted.x - tpl.dx);
    const pcy = Math.round(predicted.y - tpl.dy);
    let best = -Infinity;
    let bx = 0;
    let by = 0;
    for (let v = -radius; v <= radius; v++) {
      for (let u = -radius; u <= radius; u++) {
        const c = nccAt(frame, tpl, pcx + u, pcy + v);
        if (c > best) {
          best = c;
          bx = pcx + u;
          by = pcy + v;
        }
      }
    }
    if (!Number.isFinite(best)) return null;
    const l = nccAt(frame, tpl, bx - 1, by);
    const rr = nccAt(frame, tpl, bx + 1, by);
    const up = nccAt(frame, tpl, bx, by - 1);
    const dn = nccAt(frame, tpl, bx, by + 1);
    const ox = Number.isFinite(l) && Number.isFinite(rr) ? parabola(l, best, rr) : 0;
    const oy = Number.isFinite(up) && Number.isFinite(dn) ? parabola(up, best, dn) : 0;
    return { x: bx + ox + tpl.dx, y: by + oy + tpl.dy, score: best };
  }

  /** The constant-velocity prediction from the last two positions (or the last one). */
  function predict(prev, last, gap) {
    if (!prev) return { x: last.x, y: last.y };
    const k = gap || 1;
    return { x: last.x + (last.x - prev.x) * k, y: last.y + (last.y - prev.y) * k };
  }

  // ---- Calibration ----

  /** Metres per unit, for the length units a student types. */
  const LENGTH_UNITS = {
    m: 1, metre: 1, meter: 1, metres: 1, meters: 1,
    cm: 0.01, mm: 0.001, km: 1000,
    in: 0.0254, inch: 0.0254, inches: 0.0254, '"': 0.0254,
    ft: 0.3048, foot: 0.3048, feet: 0.3048, "'": 0.3048,
    yd: 0.9144, yard: 0.9144, yards: 0.9144,
  };

  /**
   * Reads a length such as "1 m", "30 cm", "12in", "1.5 ft" into metres. A bare number is
   * metres. Throws an Error naming what is wrong.
   */
  function parseLength(text) {
    const m = String(text).trim().match(/^([+]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z"']*)$/);
    if (!m) throw new Error(`'${text}' is not a length: type a number and a unit, e.g. 1 m, 30 cm, 12 in`);
    const v = Number(m[1]);
    const unit = m[2] === '' ? 'm' : m[2].toLowerCase();
    const f = LENGTH_UNITS[unit];
    if (f === undefined) throw new Error(`unknown length unit '${m[2]}': use m, cm, mm, in, ft or yd`);
    if (!(v > 0)) throw new Error('the length must be positive');
    return v * f;
  }

  /**
   * Pixel → world: origin o (pixels), axis angle a (radians, counter-clockwise from the
   * image's +x as seen on screen), scale s (metres per pixel). Image y points down, world
   * y points up.
   */
  function toWorld(p, cal) {
    const dx = p.x - cal.origin.x;
    const dy = cal.origin.y - p.y;
    const c = Math.cos(cal.angle);
    const s = Math.sin(cal.angle);
    return { x: (dx * c + dy * s) * cal.scale, y: (-dx * s + dy * c) * cal.scale };
  }

  // ---- Kinematics ----

  /**
   * Savitzky–Golay smoothing (quadratic, odd window w) of values at uniform spacing; the
   * ends use the shortened window's linear fit so nothing is dropped. w ≤ 2 returns a copy.
   */
  function smooth(ys, w) {
    const n = ys.length;
    if (!(w >= 3) || n < 3) return ys.slice();
    const h = Math.floor(w / 2);
    const out = new Array(n);
    for (let i = 0; i < n; i++) {
      const lo = Math.max(0, i - h);
      const hi = Math.min(n - 1, i + h);
      if (i - lo === h && hi - i === h) {
        // Quadratic least squares over the symmetric window, evaluated at its centre.
        let s0 = 0;
        let s2 = 0;
        let y0 = 0;
        let y2 = 0;
        for (let k = -h; k <= h; k++) {
          s0 += 1;
          s2 += k * k;
          y0 += ys[i + k];
          y2 += k * k * ys[i + k];
        }
        let s4 = 0;
        for (let k = -h; k <= h; k++) s4 += k ** 4;
        out[i] = (s4 * y0 - s2 * y2) / (s0 * s4 - s2 * s2);
      } else {
        // Near an end: a straight line through the points available.
        let sx = 0;
        let sy = 0;
        let sxx = 0;
        let sxy = 0;
        let m = 0;
        for (let k = lo; k <= hi; k++) {
          sx += k; sy += ys[k]; sxx += k * k; sxy += k * ys[k]; m++;
        }
        const den = m * sxx - sx * sx;
        const b = den !== 0 ? (m * sxy - sx * sy) / den : 0;
        out[i] = (sy - b * sx) / m + b * i;
      }
    }
    return out;
  }

  /**
   * First and second derivatives of y(t) at each sample by central differences on the
   * (possibly non-uniform) times; null at the ends, where a central difference has no
   * neighbour.
   */
  function derivatives(t, y) {
    const n = t.length;
    const v = new Array(n).fill(null);
    const a = new Array(n).fill(null);
    for (let i = 1; i + 1 < n; i++) {
      const h1 = t[i] - t[i - 1];
      const h2 = t[i + 1] - t[i];
      v[i] = (y[i + 1] - y[i - 1]) / (h1 + h2);
      a[i] = (2 * ((y[i + 1] - y[i]) / h2 - (y[i] - y[i - 1]) / h1)) / (h1 + h2);
    }
    return { v, a };
  }

  /**
   * The angle about the pivot, from the downward vertical, counter-clockwise positive
   * (world axes, y up), unwrapped so a full turn does not jump by 2π.
   */
  function angles(points, pivot) {
    const out = [];
    let prev = null;
    for (const p of points) {
      let th = Math.atan2(p.x - pivot.x, -(p.y - pivot.y));
      if (prev !== null) {
        while (th - prev > Math.PI) th -= 2 * Math.PI;
        while (th - prev < -Math.PI) th += 2 * Math.PI;
      }
      out.push(th);
      prev = th;
    }
    return out;
  }

  /**
   * The period of an oscillation from the upward zero crossings of y − mean (located by
   * linear interpolation): (last − first crossing) / (number of periods between them).
   * Null with fewer than two upward crossings (less than one full period).
   */
  function period(t, y) {
    if (t.length < 4) return null;
    // The midpoint of the range, not the mean: the mean of a partial swing is biased.
    let lo = Infinity;
    let hi = -Infinity;
    for (const v of y) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    const mid = (lo + hi) / 2;
    const ups = [];
    const downs = [];
    for (let i = 1; i < t.length; i++) {
      const a = y[i - 1] - mid;
      const b = y[i] - mid;
      if (a === b) continue;
      const tc = t[i - 1] + (t[i] - t[i - 1]) * (a / (a - b));
      if (a < 0 && b >= 0) ups.push(tc);
      else if (a >= 0 && b < 0) downs.push(tc);
    }
    const est = [];
    if (ups.length >= 2) est.push([(ups[ups.length - 1] - ups[0]) / (ups.length - 1), ups.length - 1]);
    if (downs.length >= 2) est.push([(downs[downs.length - 1] - downs[0]) / (downs.length - 1), downs.length - 1]);
    if (!est.length) return null;
    // Weighted by the number of periods each direction spans.
    const w = est.reduce((s, e) => s + e[1], 0);
    return { T: est.reduce((s, e) => s + e[0] * e[1], 0) / w, periods: Math.max(...est.map((e) => e[1])) };
  }

  /**
   * The largest and smallest values of a sampled oscillation, each interior peak refined
   * by the parabola through it and its two neighbours (the samples straddle a peak, so
   * the largest sample underestimates it by up to ½ ω² A (Δt/2)²). The end samples count
   * as they are (a pendulum released from rest starts at its extreme).
   */
  function extremes(y) {
    let hi = Math.max(y[0], y[y.length - 1]);
    let lo = Math.min(y[0], y[y.length - 1]);
    for (let i = 1; i + 1 < y.length; i++) {
      const [a, b, c] = [y[i - 1], y[i], y[i + 1]];
      const d = a - 2 * b + c;
      const peak = (b >= a && b >= c) || (b <= a && b <= c);
      const v = peak && d !== 0 && Math.abs((c - a) / (2 * d)) <= 1 ? b - ((c - a) ** 2) / (8 * d) : b;
      hi = Math.max(hi, v);
      lo = Math.min(lo, v);
    }
    return { hi, lo };
  }

  /**
   * The angular speed just after an impact that starts a swing from rest (the ballistic
   * pendulum), from θ, ω, α sampled at frames (ω, α by central differences; null where
   * undefined). The rest angle θr is the mean of the frames before the motion (the first
   * frame departing from θr by more than 5 % of the largest departure, less one frame that
   * may straddle the hit). At the first frame i whose differences use only moving frames,
   * the swing has already slowed: energy along the swing, d(ω²/2)/dθ = α with α ∝ θ − θr
   * near the bottom, gives ω0² = ωi² − αi (θi − θr), which undoes it.
   * Returns {omega, frame, rest} or null when no rest is seen before the motion (fewer than
   * two still frames: within 1 % of the largest departure, at under 10 % of the speed after)
   * or the motion is too short.
   */
  function omegaAfterImpact(theta, omega, alpha) {
    const n = theta.length;
    if (n < 6) return null;
    const r0 = theta[0];
    let peak = 0;
    for (const v of theta) peak = Math.max(peak, Math.abs(v - r0));
    if (!(peak > 0)) return null;
    const i0 = theta.findIndex((v) => Math.abs(v - r0) > 0.05 * peak);
    const restFrames = i0 - 1;
    if (restFrames < 2 || i0 + 2 >= n) return null;
    let rest = 0;
    for (let k = 0; k < restFrames; k++) rest += theta[k];
    rest /= restFrames;
    const i = i0 + 1;
    if (omega[i] === null || alpha[i] === null) return null;
    // At rest means still, then a jump in speed: a pendulum released at frame 0 speeds up
    // gradually (its first frames already move at a good fraction of the later speed).
    for (let k = 0; k < restFrames; k++) if (Math.abs(theta[k] - rest) > 0.01 * peak) return null;
    for (let k = 1; k + 1 < restFrames; k++) if (Math.abs(omega[k]) > 0.1 * Math.abs(omega[i])) return null;
    const w2 = omega[i] * omega[i] - alpha[i] * (theta[i] - rest);
    return { omega: Math.sqrt(Math.max(w2, omega[i] * omega[i])) * Math.sign(omega[i]), frame: i, rest };
  }

  return { extremes, omegaAfterImpact, gray, template, nccAt, match, predict, parabola, parseLength, toWorld, smooth, derivatives, angles, period };
})();
