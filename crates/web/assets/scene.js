// Draws a scene frame (view::Scene from the API) on a canvas: metres in, pixels out.
// Sizes in metres are hints; every part has a minimum size in pixels so small parts stay
// visible on a big scene (a 1 cm mass on a 2 m throw).
'use strict';

dyn.scene = (function () {
  const INK = '#2b2f36';
  const MIN = { mass: 5, spring: 4, rod: 3, block: 4, pivot: 5 };

  /** A view mapping scene metres to canvas pixels, equal scale on both axes, y up. */
  function viewOf(bounds, w, h, pad) {
    const [x0, x1, y0, y1] = bounds;
    const s = Math.min((w - 2 * pad) / Math.max(x1 - x0, 1e-9), (h - 2 * pad) / Math.max(y1 - y0, 1e-9));
    const ox = (w - s * (x1 - x0)) / 2;
    const oy = (h - s * (y1 - y0)) / 2;
    return {
      s,
      x: (x) => ox + (x - x0) * s,
      y: (y) => h - oy - (y - y0) * s,
    };
  }

  function line(ctx, a, b) {
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.stroke();
  }

  function lighter(hex, f) {
    const n = parseInt(hex.slice(1), 16);
    const c = [(n >> 16) & 255, (n >> 8) & 255, n & 255].map((v) => Math.round(v + (255 - v) * f));
    return `rgb(${c[0]},${c[1]},${c[2]})`;
  }

  const LABEL_FONT = '12px system-ui, sans-serif';
  const LABEL_H = 12;

  /** The area of the intersection of two boxes [x, y, w, h]. */
  function overlap(a, b) {
    const w = Math.min(a[0] + a[2], b[0] + b[2]) - Math.max(a[0], b[0]);
    const h = Math.min(a[1] + a[3], b[1] + b[3]) - Math.max(a[1], b[1]);
    return w > 0 && h > 0 ? w * h : 0;
  }

  /** How far the box [x, y, w, h] is from the circle [cx, cy, r]: negative when they meet. */
  function gap(box, c) {
    const dx = Math.max(box[0] - c[0], 0, c[0] - box[0] - box[2]);
    const dy = Math.max(box[1] - c[1], 0, c[1] - box[1] - box[3]);
    return Math.hypot(dx, dy) - c[2];
  }

  /** From the centre of the box [x, y, w, h] to that of the circle [cx, cy, r]. */
  function centreDistance(box, c) {
    return Math.hypot(box[0] + box[2] / 2 - c[0], box[1] + box[3] / 2 - c[1]);
  }

  /**
   * Writes each mass's label beside it. A place is good when the label covers no mass, no
   * label already written and no box of `reserved`, stays on the canvas, and has its
   * centre nearer the centre of its own mass than of any other (so that it is read as that
   * mass's label). The first good place of above right, right, left, above left, below
   * right, below left, above and below is taken, else the least bad one. `masses` are
   * circles [cx, cy, r] in CSS pixels; returns the labels written as
   * [x, y, w, h, index of their mass].
   */
  function placeLabels(ctx, labels, masses, w, h, reserved) {
    ctx.font = LABEL_FONT;
    ctx.textBaseline = 'top';
    ctx.fillStyle = INK;
    const written = reserved.slice();
    const placed = [];
    for (const { text, mass } of labels) {
      const [cx, cy, r] = mass;
      const tw = ctx.measureText(text).width;
      const th = LABEL_H;
      const right = cx + r + 3;
      const left = cx - r - 3 - tw;
      const up = cy - r - 2 - th / 2;
      const down = cy + r + 2 - th / 2;
      const level = cy - th / 2;
      const places = [
        [right, up], [right, level], [left, level], [left, up], [right, down], [left, down],
        [cx - tw / 2, cy - r - 3 - th], [cx - tw / 2, cy + r + 3],
      ];
      let best = null;
      let bestCost = Infinity;
      for (const [x, y] of places) {
        const box = [x, y, tw, th];
        const area = tw * th;
        // A label cut off by the edge is worse than one a little ambiguous.
        let cost = 4 * (area - overlap(box, [0, 0, w, h]));
        for (const o of written) cost += overlap(box, o);
        const own = centreDistance(box, mass);
        for (const m of masses) {
          if (m === mass) continue;
          if (gap(box, m) < 0) cost += area;
          else if (centreDistance(box, m) < own) cost += area / 4;
        }
        if (cost < bestCost) {
          best = box;
          bestCost = cost;
        }
        if (cost === 0) break;
      }
      ctx.fillText(text, best[0], best[1]);
      written.push(best);
      placed.push([...best, masses.indexOf(mass)]);
    }
    return placed;
  }

  const draw = {
    rod(ctx, v, s) {
      ctx.strokeStyle = '#5b6370';
      ctx.lineCap = 'round';
      ctx.lineWidth = Math.max(s.width * v.s, MIN.rod);
      line(ctx, [v.x(s.a[0]), v.y(s.a[1])], [v.x(s.b[0]), v.y(s.b[1])]);
    },
    spring(ctx, v, s) {
      // A coil as a zigzag: straight leads at both ends, 2·coils slanted segments between,
      // so it visibly stretches and compresses with the distance between its ends.
      const a = [v.x(s.a[0]), v.y(s.a[1])];
      const b = [v.x(s.b[0]), v.y(s.b[1])];
      const dx = b[0] - a[0];
      const dy = b[1] - a[1];
      const len = Math.hypot(dx, dy);
      ctx.strokeStyle = INK;
      ctx.lineWidth = 1.5;
      ctx.lineJoin = 'round';
      if (len < 1) return;
      const ux = dx / len;
      const uy = dy / len;
      const amp = Math.max(s.radius * v.s, MIN.spring);
      const lead = Math.min(0.12 * len, 12);
      const n = Math.max(2, 2 * (s.coils || 8));
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(a[0] + ux * lead, a[1] + uy * lead);
      for (let k = 0; k < n; k++) {
        const f = lead + (len - 2 * lead) * (k + 0.5) / n;
        const side = k % 2 === 0 ? amp : -amp;
        ctx.lineTo(a[0] + ux * f - uy * side, a[1] + uy * f + ux * side);
      }
      ctx.lineTo(b[0] - ux * lead, b[1] - uy * lead);
      ctx.lineTo(b[0], b[1]);
      ctx.stroke();
    },
    mass(ctx, v, s) {
      const r = Math.max(s.r * v.s, MIN.mass);
      const cx = v.x(s.c[0]);
      const cy = v.y(s.c[1]);
      ctx.fillStyle = dyn.tone(s.tone);
      ctx.strokeStyle = INK;
      ctx.lineWidth = 1.2;
      ctx.beginPath();
      ctx.arc(cx, cy, r, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      // Labels are written after all shapes, beside their masses (placeLabels).
      const mass = [cx, cy, r];
      v.masses.push(mass);
      if (s.label) v.labels.push({ text: s.label, mass });
    },
    block(ctx, v, s) {
      const w = Math.max(s.w * v.s, MIN.block);
      const h = Math.max(s.h * v.s, MIN.block);
      ctx.save();
      ctx.translate(v.x(s.c[0]), v.y(s.c[1]));
      ctx.rotate(-s.angle); // canvas y points down: a counter-clockwise angle turns the other way
      ctx.fillStyle = lighter(dyn.tone(s.tone), 0.45);
      ctx.strokeStyle = INK;
      ctx.lineWidth = 1.5;
      ctx.fillRect(-w / 2, -h / 2, w, h);
      ctx.strokeRect(-w / 2, -h / 2, w, h);
      ctx.restore();
    },
    pivot(ctx, v, s) {
      const r = Math.max(s.size * v.s, MIN.pivot);
      const cx = v.x(s.c[0]);
      const cy = v.y(s.c[1]);
      ctx.fillStyle = '#d9dde3';
      ctx.strokeStyle = INK;
      ctx.lineWidth = 1.2;
      ctx.beginPath();
      ctx.moveTo(cx, cy);
      ctx.lineTo(cx - 1.2 * r, cy + 2 * r);
      ctx.lineTo(cx + 1.2 * r, cy + 2 * r);
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
      ctx.fillStyle = '#fff';
      ctx.beginPath();
      ctx.arc(cx, cy, r * 0.55, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
    },
    ground(ctx, v, s) {
      const y = v.y(s.y);
      const x0 = v.x(s.x0);
      const x1 = v.x(s.x1);
      ctx.strokeStyle = INK;
      ctx.lineWidth = 2;
      line(ctx, [x0, y], [x1, y]);
      ctx.lineWidth = 1;
      for (let x = x0 + 6; x <= x1; x += 8) line(ctx, [x, y], [x - 6, y + 7]);
    },
    wall(ctx, v, s) {
      ctx.strokeStyle = INK;
      ctx.lineWidth = 2.5;
      ctx.lineCap = 'butt';
      line(ctx, [v.x(s.a[0]), v.y(s.a[1])], [v.x(s.b[0]), v.y(s.b[1])]);
    },
    path(ctx, v, s) {
      if (!s.points || s.points.length < 2) return;
      ctx.strokeStyle = '#8a919c';
      ctx.lineWidth = 1;
      ctx.setLineDash([5, 4]);
      ctx.beginPath();
      s.points.forEach((p, i) => (i ? ctx.lineTo(v.x(p[0]), v.y(p[1])) : ctx.moveTo(v.x(p[0]), v.y(p[1]))));
      ctx.stroke();
      ctx.setLineDash([]);
    },
  };

  /**
   * Draws frame `i` of `scene` filling the canvas; `trail` draws the traced paths up to
   * the frame. The canvas's backing store follows its CSS size and the pixel ratio.
   */
  function render(canvas, scene, i, { trail = true, clock = true } = {}) {
    const dpr = window.devicePixelRatio || 1;
    const w = canvas.clientWidth || canvas.width;
    const h = canvas.clientHeight || canvas.height;
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    const ctx = canvas.getContext('2d');
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = '#ffffff';
    ctx.fillRect(0, 0, w, h);
    if (!scene || !scene.frames || !scene.frames.length) return;
    const v = viewOf(scene.bounds, w, h, 14);
    v.masses = [];
    v.labels = [];
    const frame = scene.frames[Math.max(0, Math.min(i, scene.frames.length - 1))];
    if (trail) {
      for (const t of scene.trails || []) {
        ctx.strokeStyle = dyn.tone(t.tone);
        ctx.globalAlpha = 0.55;
        ctx.lineWidth = 1.5;
        ctx.beginPath();
        let started = false;
        for (let k = 0; k <= i && k < t.points.length; k++) {
          const p = t.points[k];
          if (p[0] === null || p[1] === null) continue;
          if (started) ctx.lineTo(v.x(p[0]), v.y(p[1]));
          else ctx.moveTo(v.x(p[0]), v.y(p[1]));
          started = true;
        }
        ctx.stroke();
        ctx.globalAlpha = 1;
      }
    }
    // The shapes every frame shares come first (sent once, as "fixed"), then the frame's.
    for (const s of [...(scene.fixed || []), ...frame.shapes]) {
      const f = draw[s.kind];
      if (f) f(ctx, v, s);
    }
    // The clock's corner is kept free. dynDrawn is read by the browser tests: where the
    // frame's masses and labels are, in CSS pixels.
    const corner = clock ? [[0, 0, 100, 26]] : [];
    const labels = placeLabels(ctx, v.labels, v.masses, w, h, corner);
    canvas.dynDrawn = { masses: v.masses, labels };
    if (clock) {
      ctx.fillStyle = INK;
      ctx.font = '13px system-ui, sans-serif';
      ctx.textBaseline = 'top';
      ctx.fillText(`t = ${frame.t.toFixed(3)} s`, 8, 8);
    }
  }

  return { render, viewOf };
})();
