//! Animations as GIF.
//!
//! Each GIF frame is the scene of every run at one instant, drawn as SVG and rasterised
//! anti-aliased by resvg (the same path as the PNG plots), then mapped onto one fixed
//! palette and written with the `gif` crate.
//!
//! **Timing.** GIF frames are chosen by time, not by row: frame k shows the scenes at
//! t = t0 + k · speed / fps, each run at its frame nearest that time (a run that has ended
//! holds its last frame). Delays are whole hundredths of a second, so they are rounded
//! cumulatively (frame k is shown at round(100 k / fps) cs): the GIF plays at `speed` ×
//! real time with no drift. The last frame is held one more second before the GIF loops.
//!
//! **Size.** At most [`MAX_FRAMES`] frames: a longer motion is shown at a lower frame rate
//! (same speed), so a default run stays near or under 2 MB. Frames after the first store
//! only the rectangle that changed, with unchanged pixels transparent, which the GIF's LZW
//! compresses to almost nothing.
//!
//! **Look.** Springs are zigzags of their number of coils that stretch and compress with
//! their length; rods have their width; masses are labelled discs; blocks are rotated
//! rectangles; pins are small triangles on a hatched base; the ground is hatched; reference
//! paths are dashed; trails are drawn up to the current frame. Sizes given in metres are
//! enforced to a minimum in pixels so that small parts stay visible on a big scene. Runs
//! are told apart by colour: run r draws the palette colour `tone + r`.

use crate::{RenderError, check_size, colour, rasterise, xml_escape};
use dynlab_activities::view::{Point, Scene, Shape};
use std::fmt::Write as _;
use std::io::Write;

/// The largest number of frames a GIF gets (see the module notes on size).
pub const MAX_FRAMES: usize = 600;

/// How to render an animation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GifOptions {
    /// Width in pixels (default 640).
    pub width: u32,
    /// Height in pixels (default 480).
    pub height: u32,
    /// Frames per second of playback, 1–50 (default 25; GIF viewers slow faster rates).
    pub fps: f64,
    /// Playback speed: simulated seconds per second shown (default 1 = real time).
    pub speed: f64,
}

impl Default for GifOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 480,
            fps: 25.0,
            speed: 1.0,
        }
    }
}

impl GifOptions {
    fn check(&self) -> Result<(), RenderError> {
        check_size(self.width, self.height)?;
        if !(self.fps.is_finite() && (1.0..=50.0).contains(&self.fps)) {
            return Err(RenderError::Size {
                field: "fps",
                message: format!("must be 1 to 50 frames per second, got {}", self.fps),
            });
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(RenderError::Size {
                field: "speed",
                message: format!("must be a positive number, got {}", self.speed),
            });
        }
        Ok(())
    }
}

/// The first time and the last of all the runs' frames.
fn time_span(scenes: &[Scene]) -> Option<(f64, f64)> {
    let t0 = scenes
        .iter()
        .filter_map(|s| s.frames.first().map(|f| f.t))
        .fold(f64::INFINITY, f64::min);
    let t1 = scenes
        .iter()
        .filter_map(|s| s.frames.last().map(|f| f.t))
        .fold(f64::NEG_INFINITY, f64::max);
    (t0.is_finite() && t1.is_finite()).then_some((t0, t1.max(t0)))
}

/// The GIF's timeline: the simulated time each frame shows and its delay (1/100 s).
///
/// `fps × duration / speed` frames plus the first, at most [`MAX_FRAMES`] (then spread
/// over the same playing time).
pub fn timeline(scenes: &[Scene], opts: &GifOptions) -> Result<Vec<(f64, u16)>, RenderError> {
    opts.check()?;
    let (t0, t1) =
        time_span(scenes).ok_or_else(|| RenderError::Empty("no frames to animate".to_string()))?;
    let playing = (t1 - t0) / opts.speed; // seconds on screen
    let wanted = (playing * opts.fps).floor() as usize + 1;
    let n = wanted.clamp(1, MAX_FRAMES);
    // Seconds on screen between frames: 1/fps, or longer when the frame count is capped.
    let gap = if wanted > MAX_FRAMES {
        playing / (n - 1) as f64
    } else {
        1.0 / opts.fps
    };
    let cs = |k: usize| (100.0 * gap * k as f64).round() as i64;
    Ok((0..n)
        .map(|k| {
            let t = (t0 + opts.speed * gap * k as f64).min(t1);
            let delay = if k + 1 < n {
                (cs(k + 1) - cs(k)).clamp(1, u16::MAX as i64) as u16
            } else {
                100 // hold the end for a second before looping
            };
            (t, delay)
        })
        .collect())
}

/// Writes the runs' scenes, overlaid, as an animated GIF; returns the number of frames.
pub fn gif(scenes: &[Scene], opts: &GifOptions, out: impl Write) -> Result<usize, RenderError> {
    gif_named(scenes, &[], opts, out)
}

/// [`gif()`], with the runs' names written in their colours in the top-right corner (for
/// several runs overlaid; at most 8 are listed).
pub fn gif_named(
    scenes: &[Scene],
    names: &[String],
    opts: &GifOptions,
    out: impl Write,
) -> Result<usize, RenderError> {
    let timeline = timeline(scenes, opts)?;
    let view = View::new(scenes, names, opts);
    let palette = Palette::new();
    let (w, h) = (opts.width as usize, opts.height as usize);
    let gif_err = |e: gif::EncodingError| RenderError::Gif(e.to_string());
    let mut enc = gif::Encoder::new(out, opts.width as u16, opts.height as u16, &palette.rgb)
        .map_err(gif_err)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
    let mut previous: Option<Vec<u8>> = None;
    for &(t, delay) in &timeline {
        let svg = view.svg(scenes, t);
        let pixmap = rasterise(&svg, opts.width, opts.height)?;
        let indexed = palette.index(pixmap.data());
        let frame = match &previous {
            None => gif::Frame {
                width: w as u16,
                height: h as u16,
                buffer: std::borrow::Cow::Borrowed(&indexed),
                delay,
                dispose: gif::DisposalMethod::Keep,
                ..gif::Frame::default()
            },
            Some(prev) => changed(prev, &indexed, w, h, delay),
        };
        enc.write_frame(&frame).map_err(gif_err)?;
        previous = Some(indexed);
    }
    Ok(timeline.len())
}

/// The frame that turns `prev` into `next`: the bounding box of the changed pixels, the
/// unchanged ones inside it transparent (a 1×1 transparent frame when nothing changed).
fn changed(prev: &[u8], next: &[u8], w: usize, h: usize, delay: u16) -> gif::Frame<'static> {
    let (mut x0, mut x1, mut y0, mut y1) = (w, 0, h, 0);
    for y in 0..h {
        let row = y * w;
        for x in 0..w {
            if prev[row + x] != next[row + x] {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0, 0, 0, 0);
    }
    let mut buffer = Vec::with_capacity((x1 - x0 + 1) * (y1 - y0 + 1));
    for y in y0..=y1 {
        for x in x0..=x1 {
            let i = y * w + x;
            buffer.push(if prev[i] == next[i] {
                TRANSPARENT
            } else {
                next[i]
            });
        }
    }
    gif::Frame {
        left: x0 as u16,
        top: y0 as u16,
        width: (x1 - x0 + 1) as u16,
        height: (y1 - y0 + 1) as u16,
        buffer: std::borrow::Cow::Owned(buffer),
        transparent: Some(TRANSPARENT),
        delay,
        dispose: gif::DisposalMethod::Keep,
        ..gif::Frame::default()
    }
}

/// One frame (the scenes at time `t`) as a PNG, to look at or to test.
pub fn frame_png(
    scenes: &[Scene],
    names: &[String],
    opts: &GifOptions,
    t: f64,
) -> Result<Vec<u8>, RenderError> {
    opts.check()?;
    let view = View::new(scenes, names, opts);
    rasterise(&view.svg(scenes, t), opts.width, opts.height)?
        .encode_png()
        .map_err(|e| RenderError::Raster(e.to_string()))
}

/// One frame as an SVG document.
pub fn frame_svg(
    scenes: &[Scene],
    names: &[String],
    opts: &GifOptions,
    t: f64,
) -> Result<String, RenderError> {
    opts.check()?;
    Ok(View::new(scenes, names, opts).svg(scenes, t))
}

/// The palette index left for "unchanged" pixels.
const TRANSPARENT: u8 = 255;

/// A fixed palette: the series colours exactly, 24 greys and a 6×6×6 colour cube for the
/// anti-aliased edges in between; index 255 is transparent.
struct Palette {
    rgb: Vec<u8>,
}

impl Palette {
    fn new() -> Self {
        let mut rgb = Vec::with_capacity(256 * 3);
        for k in 0..crate::PALETTE.len() {
            rgb.extend_from_slice(&colour(k));
        }
        for g in 0..24u32 {
            let v = (g * 255 / 23) as u8;
            rgb.extend_from_slice(&[v, v, v]);
        }
        for r in 0..6u32 {
            for g in 0..6u32 {
                for b in 0..6u32 {
                    rgb.extend_from_slice(&[(r * 51) as u8, (g * 51) as u8, (b * 51) as u8]);
                }
            }
        }
        while rgb.len() < 256 * 3 {
            rgb.extend_from_slice(&[255, 0, 255]);
        }
        Self { rgb }
    }

    /// Maps premultiplied RGBA pixels (opaque: the frames are drawn on white) to the
    /// nearest palette entry, caching each colour seen.
    fn index(&self, rgba: &[u8]) -> Vec<u8> {
        let mut cache: std::collections::HashMap<[u8; 3], u8> = std::collections::HashMap::new();
        rgba.chunks_exact(4)
            .map(|p| {
                let c = [p[0], p[1], p[2]];
                *cache.entry(c).or_insert_with(|| self.nearest(c))
            })
            .collect()
    }

    fn nearest(&self, c: [u8; 3]) -> u8 {
        let mut best = (u32::MAX, 0u8);
        for (i, e) in self.rgb.chunks_exact(3).take(255).enumerate() {
            let d: u32 = (0..3)
                .map(|k| {
                    let d = c[k] as i32 - e[k] as i32;
                    (d * d) as u32
                })
                .sum();
            if d < best.0 {
                best = (d, i as u8);
            }
        }
        best.1
    }
}

/// Where the scene goes on the picture: metres to pixels, the same scale both ways.
struct View {
    width: u32,
    height: u32,
    scale: f64,
    x0: f64,
    y0: f64,
    header: String,
    /// Decimals of the time stamp: enough to see it move frame by frame.
    decimals: usize,
    names: Vec<String>,
}

/// Room at the top for the time stamp (px).
const HEADER: f64 = 40.0;
/// Margin around the scene (px).
const PAD: f64 = 10.0;

impl View {
    fn new(scenes: &[Scene], names: &[String], opts: &GifOptions) -> Self {
        let mut b = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for s in scenes {
            b[0] = b[0].min(s.bounds[0]);
            b[1] = b[1].max(s.bounds[1]);
            b[2] = b[2].min(s.bounds[2]);
            b[3] = b[3].max(s.bounds[3]);
        }
        if !(b.iter().all(|v| v.is_finite()) && b[1] > b[0] && b[3] > b[2]) {
            b = [-1.0, 1.0, -1.0, 1.0];
        }
        let (w, h) = (opts.width as f64, opts.height as f64);
        let (aw, ah) = ((w - 2.0 * PAD).max(1.0), (h - HEADER - 2.0 * PAD).max(1.0));
        let scale = (aw / (b[1] - b[0])).min(ah / (b[3] - b[2]));
        // Centre the scene in the free area.
        let x0 = b[0] - 0.5 * (aw / scale - (b[1] - b[0])) - PAD / scale;
        let y0 = b[3] + 0.5 * (ah / scale - (b[3] - b[2])) + (PAD + HEADER) / scale;
        let frame_step = opts.speed / opts.fps;
        let decimals = (-frame_step.log10()).ceil().clamp(2.0, 6.0) as usize;
        Self {
            width: opts.width,
            height: opts.height,
            scale,
            x0,
            y0,
            header: speed_text(opts.speed),
            decimals,
            names: names.iter().take(8).cloned().collect(),
        }
    }

    fn px(&self, p: Point) -> (f64, f64) {
        ((p[0] - self.x0) * self.scale, (self.y0 - p[1]) * self.scale)
    }

    /// The SVG of every run at time `t`, in run order (the first run on top last).
    fn svg(&self, scenes: &[Scene], t: f64) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif"><rect width="{w}" height="{h}" fill="white"/>"#,
            w = self.width,
            h = self.height
        );
        let mut labels = Labels::default();
        for (r, scene) in scenes.iter().enumerate().rev() {
            let Some(i) = nearest_frame(scene, t) else {
                continue;
            };
            for trail in &scene.trails {
                let pts = &trail.points[..(i + 1).min(trail.points.len())];
                let c = hex(colour(trail.tone + r));
                polyline(
                    &mut s,
                    self,
                    pts,
                    &format!(r#"stroke="{c}" stroke-width="1.6" stroke-opacity="0.55""#),
                );
            }
            let all = [&scene.backdrop[..], &scene.frames[i].shapes[..]];
            for shape in all.iter().flat_map(|part| part.iter()) {
                self.shape(&mut s, shape, r, &all, &mut labels);
            }
        }
        // Labels beside masses go last, on top, wherever they read clearly.
        let room = [0.0, HEADER, self.width as f64, self.height as f64 - HEADER];
        for ((text, ..), [x, y, _, h]) in labels.beside.iter().zip(labels.place(room)) {
            let _ = write!(
                s,
                r#"<text x="{x:.1}" y="{:.1}" font-size="{LABEL_SIZE}" fill="{INK}">{}</text>"#,
                y + h - 3.0,
                xml_escape(text)
            );
        }
        let _ = write!(
            s,
            r##"<text x="10" y="21" font-size="16" fill="black">t = {t:.d$} s</text><text x="10" y="37" font-size="12" fill="#555555">{}</text>"##,
            xml_escape(&self.header),
            d = self.decimals
        );
        for (r, name) in self.names.iter().enumerate() {
            let _ = write!(
                s,
                r#"<text x="{x}" y="{y}" font-size="13" text-anchor="end" fill="{c}">{n}</text>"#,
                x = self.width as f64 - 10.0,
                y = 18.0 + 16.0 * r as f64,
                c = hex(colour(r)),
                n = xml_escape(name)
            );
        }
        s.push_str("</svg>");
        s
    }

    /// Draws `shape`, one of `all` (the backdrop and the frame's shapes), which labels
    /// look at to stay clear of the rods and springs that meet at their point. A mass's
    /// disc goes into `labels`, and so does its label unless it is written inside.
    fn shape(
        &self,
        s: &mut String,
        shape: &Shape,
        run: usize,
        all: &[&[Shape]; 2],
        labels: &mut Labels,
    ) {
        match shape {
            Shape::Ground { y, .. } => {
                // The ground of these problems is unbounded: draw it across the picture
                // (the activity's x0..x1 only say where it must at least be visible).
                let (a, b) = (
                    (0.0, self.px([0.0, *y]).1),
                    (self.width as f64, self.px([0.0, *y]).1),
                );
                let _ = write!(
                    s,
                    r#"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="{INK}" stroke-width="2"/>"#,
                    a.0, a.1, b.0, b.1
                );
                hatch(s, a, b);
            }
            Shape::Wall { a, b } => {
                let (a, b) = (self.px(*a), self.px(*b));
                let _ = write!(
                    s,
                    r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#666666" stroke-width="3" stroke-linecap="round"/>"##,
                    a.0, a.1, b.0, b.1
                );
            }
            Shape::Path { points } => {
                polyline(
                    s,
                    self,
                    points,
                    r##"stroke="#888888" stroke-width="1.3" stroke-dasharray="6 5""##,
                );
            }
            Shape::Rod { a, b, width } => {
                let (a, b) = (self.px(*a), self.px(*b));
                let wpx = (width * self.scale).max(3.0);
                let _ = write!(
                    s,
                    r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#5a5a5a" stroke-width="{wpx:.1}" stroke-linecap="round"/>"##,
                    a.0, a.1, b.0, b.1
                );
            }
            Shape::Spring {
                a,
                b,
                coils,
                radius,
            } => {
                let pts = zigzag(
                    self.px(*a),
                    self.px(*b),
                    (*coils).max(1),
                    (radius * self.scale).max(4.0),
                );
                let mut d = String::new();
                for (k, p) in pts.iter().enumerate() {
                    let _ = write!(
                        d,
                        "{}{:.1},{:.1} ",
                        if k == 0 { "M" } else { "L" },
                        p.0,
                        p.1
                    );
                }
                let _ = write!(
                    s,
                    r#"<path d="{d}" fill="none" stroke="{INK}" stroke-width="1.6" stroke-linejoin="round"/>"#
                );
            }
            Shape::Mass { c, r, tone, label } => {
                let (x, y) = self.px(*c);
                let rpx = (r * self.scale).max(5.0);
                let fill = hex(colour(tone + run));
                let _ = write!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="{rpx:.1}" fill="{fill}" stroke="{INK}" stroke-width="1.2"/>"#
                );
                if !label.is_empty() {
                    // Inside a disc big enough to hold it, else beside it.
                    let size = (0.8 * rpx).clamp(10.0, 15.0);
                    if rpx >= 1.1 * size {
                        let _ = write!(
                            s,
                            r#"<text x="{x:.1}" y="{:.1}" font-size="{size:.1}" text-anchor="middle" fill="white">{}</text>"#,
                            y + 0.35 * size,
                            xml_escape(label)
                        );
                    } else {
                        // Written once every shape is drawn (Labels::place).
                        let (ux, uy) = label_side(*c, all);
                        let disc = labels.discs.len();
                        labels.beside.push((label.clone(), disc, (ux, -uy)));
                    }
                }
                labels.discs.push((x, y, rpx));
            }
            Shape::Block {
                c,
                w,
                h,
                angle,
                tone,
            } => {
                let (x, y) = self.px(*c);
                let (wp, hp) = ((w * self.scale).max(6.0), (h * self.scale).max(6.0));
                let fill = hex(colour(tone + run));
                // SVG's y points down, so a counter-clockwise angle is a negative rotation.
                let _ = write!(
                    s,
                    r#"<rect x="{:.1}" y="{:.1}" width="{wp:.1}" height="{hp:.1}" fill="{fill}" fill-opacity="0.85" stroke="{INK}" stroke-width="1.2" transform="translate({x:.1} {y:.1}) rotate({:.2})"/>"#,
                    -0.5 * wp,
                    -0.5 * hp,
                    -angle.to_degrees()
                );
            }
            Shape::Pivot { c, size } => {
                let (x, y) = self.px(*c);
                let r = (size * self.scale).max(4.0);
                // A support near the top of the picture hangs from above (a pendulum's
                // ceiling); elsewhere it stands on a base below.
                let up = if y < 0.3 * self.height as f64 {
                    -1.0
                } else {
                    1.0
                };
                let base = y + up * 2.2 * r;
                let _ = write!(
                    s,
                    r##"<path d="M{x:.1},{y:.1} L{:.1},{base:.1} L{:.1},{base:.1} Z" fill="#dddddd" stroke="{INK}" stroke-width="1.2"/>"##,
                    x - 1.4 * r,
                    x + 1.4 * r,
                );
                hatch_side(s, (x - 2.0 * r, base), (x + 2.0 * r, base), up);
                let _ = write!(
                    s,
                    r#"<circle cx="{x:.1}" cy="{y:.1}" r="{:.1}" fill="white" stroke="{INK}" stroke-width="1.4"/>"#,
                    0.6 * r
                );
            }
        }
    }
}

/// The colour of lines and labels.
const INK: &str = "#333333";

/// The font size of the labels written beside masses (px).
const LABEL_SIZE: f64 = 12.0;

/// The width of `text` at [`LABEL_SIZE`] in DejaVu Sans, from its advance widths in five
/// classes (digits and most lower-case letters are 0.61–0.64 em).
fn label_width(text: &str) -> f64 {
    let em: f64 = text
        .chars()
        .map(|c| match c {
            'i' | 'j' | 'l' | '.' | ',' | ':' | ';' | '\'' | '|' | ' ' => 0.3,
            'f' | 'r' | 't' | '(' | ')' | '-' | '[' | ']' => 0.42,
            'm' | 'w' | 'M' | 'W' => 0.98,
            c if c.is_ascii_uppercase() => 0.74,
            _ => 0.64,
        })
        .sum();
    em * LABEL_SIZE
}

/// A frame's masses, and the labels to write beside them once every shape is drawn.
#[derive(Default)]
struct Labels {
    /// Discs in pixels: centre x, centre y, radius.
    discs: Vec<(f64, f64, f64)>,
    /// A label's text, the index of its disc, and the side it prefers (a unit vector in
    /// pixel axes, y down).
    beside: Vec<(String, usize, (f64, f64))>,
}

impl Labels {
    /// Where to write each label of `beside`, as boxes [x, y, w, h] (pixels, y down). A
    /// place is good when the label covers no disc and no label placed before it, stays
    /// inside the box `room` (the picture below its header), and has its centre nearer
    /// the centre of its own disc than of any other (so that it is read as that mass's
    /// label). The first good place is taken of: the preferred side, right, left, above
    /// left, below right, below left, above, below, above right; else the least bad.
    fn place(&self, room: [f64; 4]) -> Vec<[f64; 4]> {
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let mut placed: Vec<[f64; 4]> = Vec::with_capacity(self.beside.len());
        for (text, disc, preferred) in &self.beside {
            let (cx, cy, r) = self.discs[*disc];
            let (w, h) = (label_width(text), LABEL_SIZE);
            let area = w * h;
            let sides = [
                *preferred,
                (1.0, 0.0),
                (-1.0, 0.0),
                (-d, -d),
                (d, d),
                (-d, d),
                (0.0, -1.0),
                (0.0, 1.0),
                (d, -d),
            ];
            let mut best = [0.0; 4];
            let mut best_cost = f64::INFINITY;
            for (ux, uy) in sides {
                // Far enough along the side for the box to clear the disc by 3 px.
                let far = r + 3.0 + ux.abs() * w / 2.0 + uy.abs() * h / 2.0;
                let (x, y) = (cx + ux * far, cy + uy * far);
                let b = [x - w / 2.0, y - h / 2.0, w, h];
                // A label cut off by the edge is worse than one a little ambiguous.
                let mut cost = 4.0 * (area - overlap(b, room));
                cost += placed.iter().map(|&o| overlap(b, o)).sum::<f64>();
                let own = (x - cx).hypot(y - cy);
                for (k, &(ox, oy, or)) in self.discs.iter().enumerate() {
                    if k == *disc {
                        continue;
                    }
                    if gap(b, (ox, oy, or)) < 0.0 {
                        cost += area;
                    } else if (x - ox).hypot(y - oy) < own {
                        cost += area / 4.0;
                    }
                }
                if cost < best_cost {
                    (best, best_cost) = (b, cost);
                }
                if cost == 0.0 {
                    break;
                }
            }
            placed.push(best);
        }
        placed
    }
}

/// The area two boxes [x, y, w, h] share.
fn overlap(a: [f64; 4], b: [f64; 4]) -> f64 {
    let w = (a[0] + a[2]).min(b[0] + b[2]) - a[0].max(b[0]);
    let h = (a[1] + a[3]).min(b[1] + b[3]) - a[1].max(b[1]);
    if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
}

/// How far the box [x, y, w, h] is from the disc (cx, cy, r): negative when they meet.
fn gap(b: [f64; 4], (cx, cy, r): (f64, f64, f64)) -> f64 {
    let dx = (b[0] - cx).max(cx - b[0] - b[2]).max(0.0);
    let dy = (b[1] - cy).max(cy - b[1] - b[3]).max(0.0);
    dx.hypot(dy) - r
}

/// The direction (scene axes, unit length) in which to write a mass's label: away from
/// the rods and springs attached to it, up and to the right when it is free.
fn label_side(c: Point, shapes: &[&[Shape]; 2]) -> (f64, f64) {
    let (mut dx, mut dy) = (0.0, 0.0);
    let near = |p: &Point| (p[0] - c[0]).hypot(p[1] - c[1]) < 1e-9 * (1.0 + c[0].hypot(c[1]));
    for shape in shapes.iter().flat_map(|part| part.iter()) {
        if let Shape::Rod { a, b, .. } | Shape::Spring { a, b, .. } = shape {
            let other = if near(a) {
                b
            } else if near(b) {
                a
            } else {
                continue;
            };
            let (ex, ey) = (other[0] - c[0], other[1] - c[1]);
            let len = ex.hypot(ey);
            if len > 0.0 {
                dx -= ex / len;
                dy -= ey / len;
            }
        }
    }
    let len = dx.hypot(dy);
    if len < 1e-6 {
        (
            std::f64::consts::FRAC_1_SQRT_2,
            std::f64::consts::FRAC_1_SQRT_2,
        )
    } else {
        (dx / len, dy / len)
    }
}

/// Short diagonal strokes under a horizontal line from `a` to `b` (pixels): the
/// engineering sign for fixed ground.
fn hatch(s: &mut String, a: (f64, f64), b: (f64, f64)) {
    hatch_side(s, a, b, 1.0);
}

/// [`hatch`] below the line (`side` = 1) or above it (`side` = −1).
fn hatch_side(s: &mut String, a: (f64, f64), b: (f64, f64), side: f64) {
    let (lo, hi) = (a.0.min(b.0), a.0.max(b.0));
    let mut d = String::new();
    let mut x = lo + 4.0;
    while x <= hi {
        let _ = write!(
            d,
            "M{:.1},{:.1} L{:.1},{:.1} ",
            x,
            a.1,
            x - 7.0,
            a.1 + side * 7.0
        );
        x += 9.0;
    }
    let _ = write!(s, r##"<path d="{d}" stroke="#555555" stroke-width="1"/>"##);
}

fn polyline(s: &mut String, view: &View, pts: &[Point], style: &str) {
    let mut d = String::new();
    let mut pen_up = true;
    for p in pts {
        if !(p[0].is_finite() && p[1].is_finite()) {
            pen_up = true; // a missing point breaks the line
            continue;
        }
        let q = view.px(*p);
        let _ = write!(
            d,
            "{}{:.1},{:.1} ",
            if pen_up { "M" } else { "L" },
            q.0,
            q.1
        );
        pen_up = false;
    }
    if !d.is_empty() {
        let _ = write!(s, r#"<path d="{d}" fill="none" {style}/>"#);
    }
}

/// A spring from `a` to `b` (pixels): straight leads, then `coils` zigzag turns of
/// amplitude `radius` across the line, so the turns spread as it stretches.
pub(crate) fn zigzag(a: (f64, f64), b: (f64, f64), coils: u32, radius: f64) -> Vec<(f64, f64)> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len = dx.hypot(dy);
    if len < 1e-9 {
        return vec![a, b];
    }
    let (ux, uy) = (dx / len, dy / len);
    let (nx, ny) = (-uy, ux);
    // Leads: 12 % of the length at each end, at most 12 px.
    let lead = (0.12 * len).min(12.0);
    let body = len - 2.0 * lead;
    // Each zig at least 3 px long, so a spring that is short on screen reads as a
    // spring with fewer turns instead of a black smudge.
    let n = (2 * coils as usize).min((body / 3.0).floor().max(2.0) as usize);
    let mut pts = vec![a, (a.0 + ux * lead, a.1 + uy * lead)];
    for k in 0..n {
        let f = (k as f64 + 0.5) / n as f64;
        let side = if k % 2 == 0 { 1.0 } else { -1.0 };
        let along = lead + f * body;
        pts.push((
            a.0 + ux * along + nx * side * radius,
            a.1 + uy * along + ny * side * radius,
        ));
    }
    pts.push((b.0 - ux * lead, b.1 - uy * lead));
    pts.push(b);
    pts
}

/// The index of the scene's frame nearest time `t` (the last one after it ends).
fn nearest_frame(scene: &Scene, t: f64) -> Option<usize> {
    let f = &scene.frames;
    if f.is_empty() {
        return None;
    }
    let k = f.partition_point(|fr| fr.t < t);
    Some(if k == 0 {
        0
    } else if k >= f.len() {
        f.len() - 1
    } else if (f[k].t - t).abs() < (t - f[k - 1].t).abs() {
        k
    } else {
        k - 1
    })
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The speed for the corner of the picture: `real time`, or `×0.05 real time (slow motion)`.
fn speed_text(speed: f64) -> String {
    if (speed - 1.0).abs() < 1e-12 {
        "real time".to_string()
    } else {
        let how = if speed < 1.0 {
            "slow motion"
        } else {
            "fast forward"
        };
        format!("×{speed} real time ({how})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_spring_stretches_keeping_its_turns_and_ends() {
        for len in [100.0, 300.0] {
            let pts = zigzag((10.0, 20.0), (10.0 + len, 20.0), 8, 5.0);
            // Both ends, two lead ends, and two zigs per turn.
            assert_eq!(pts.len(), 4 + 16);
            assert_eq!(pts[0], (10.0, 20.0));
            assert_eq!(pts[pts.len() - 1], (10.0 + len, 20.0));
            // The zigs reach the coil radius on alternate sides.
            for (k, p) in pts[2..18].iter().enumerate() {
                let side = if k % 2 == 0 { 1.0 } else { -1.0 };
                assert!((p.1 - 20.0 - side * 5.0).abs() < 1e-12);
            }
        }
        // Squeezed to 20 px it keeps zigs at least 3 px apart: fewer of them.
        assert!(zigzag((0.0, 0.0), (20.0, 0.0), 8, 5.0).len() < 20);
    }

    /// Labels placed for `discs` (each labelled, preferring above right) in a 640 × 480
    /// picture with a 40 px header: none covers a disc or another label or leaves the
    /// room below the header, and each has its centre nearest its own disc's.
    fn assert_labels_read_clearly(discs: &[(f64, f64, f64)], texts: &[&str]) {
        let d = std::f64::consts::FRAC_1_SQRT_2;
        let labels = Labels {
            discs: discs.to_vec(),
            beside: texts
                .iter()
                .enumerate()
                .map(|(k, t)| (t.to_string(), k, (d, -d)))
                .collect(),
        };
        let boxes = labels.place([0.0, 40.0, 640.0, 440.0]);
        for (i, b) in boxes.iter().enumerate() {
            assert!(b[0] >= 0.0 && b[1] >= 40.0 && b[0] + b[2] <= 640.0 && b[1] + b[3] <= 480.0);
            // Checked here without the placement's own helpers: two boxes meet when
            // both their x and their y intervals do; a disc meets a box when the box's
            // point nearest its centre lies within its radius.
            for (j, o) in boxes.iter().enumerate() {
                let meet = b[0] < o[0] + o[2]
                    && o[0] < b[0] + b[2]
                    && b[1] < o[1] + o[3]
                    && o[1] < b[1] + b[3];
                assert!(i == j || !meet, "labels {i} and {j} meet: {boxes:?}");
            }
            let centre = (b[0] + b[2] / 2.0, b[1] + b[3] / 2.0);
            let own = (centre.0 - discs[i].0).hypot(centre.1 - discs[i].1);
            for (k, &(cx, cy, r)) in discs.iter().enumerate() {
                let near = (cx.clamp(b[0], b[0] + b[2]), cy.clamp(b[1], b[1] + b[3]));
                let covered = (near.0 - cx).hypot(near.1 - cy) < r;
                assert!(!covered, "label {i} covers disc {k}: {boxes:?}");
                let other = (centre.0 - cx).hypot(centre.1 - cy);
                assert!(
                    k == i || own < other,
                    "label {i} reads as disc {k}'s: {boxes:?}"
                );
            }
        }
    }

    #[test]
    fn labels_beside_crowded_masses_read_as_theirs() {
        // A lone mass keeps its label on the side it prefers, here up and right: above
        // the disc, right of its centre.
        let lone = Labels {
            discs: vec![(100.0, 100.0, 5.0)],
            beside: vec![("m".into(), 0, (0.6, -0.8))],
        };
        let b = lone.place([0.0, 40.0, 640.0, 440.0])[0];
        assert!(b[0] + b[2] / 2.0 > 105.0 && b[1] + b[3] < 95.0, "{b:?}");
        // Three small balls stacked and touching (the stacked-balls drop, far away).
        assert_labels_read_clearly(
            &[
                (320.0, 410.0, 8.0),
                (320.0, 397.0, 5.0),
                (320.0, 387.0, 5.0),
            ],
            &["1", "2", "3"],
        );
        // Two masses 6 px apart (the spring throw at its start), and a long label.
        assert_labels_read_clearly(&[(66.0, 306.0, 5.0), (72.0, 306.0, 5.0)], &["m1", "m2"]);
        // A small mass against a big one on its right, whose disc reaches over the small
        // one's preferred place.
        assert_labels_read_clearly(&[(100.0, 100.0, 5.0), (125.0, 100.0, 15.0)], &["m", "M"]);
        // A long label at the right edge, just below the header, with a mass to its left.
        assert_labels_read_clearly(&[(630.0, 50.0, 5.0), (590.0, 52.0, 5.0)], &["bullet", "D"]);
    }

    #[test]
    fn frames_are_taken_by_time() {
        use dynlab_activities::view::Frame;
        let scene = Scene {
            bounds: [0.0, 1.0, 0.0, 1.0],
            backdrop: Vec::new(),
            frames: [0.0, 0.1, 0.2, 0.35]
                .iter()
                .map(|&t| Frame {
                    t,
                    shapes: Vec::new(),
                })
                .collect(),
            trails: Vec::new(),
            speed: 1.0,
        };
        assert_eq!(nearest_frame(&scene, 0.12), Some(1));
        assert_eq!(nearest_frame(&scene, 0.3), Some(3));
        assert_eq!(nearest_frame(&scene, 9.0), Some(3)); // held at the end
        assert_eq!(nearest_frame(&scene, -1.0), Some(0));
    }
}
