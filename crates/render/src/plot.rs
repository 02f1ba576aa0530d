//! Plots as SVG and PNG.
//!
//! One drawing path: plotters writes the SVG, laid out with the embedded font; the PNG is
//! that SVG rasterised by resvg with the same font, anti-aliased. So the two files always
//! show the same picture, and neither needs a system font.
//!
//! What a plot shows follows from its [`Plot`] description alone, so the same writer serves
//! an activity's plots, an overlay of several runs, the error-against-step-size plots of
//! `compare` (log axes) and the heat maps of a two-parameter `sweep`:
//! - the title, and both axis labels with their units as the activity wrote them;
//! - a legend when there is more than one series;
//! - [`Style::Line`] solid, [`Style::Dashed`] dashed (references), [`Style::Points`] markers;
//! - the same scale on both axes when `equal_aspect` (trajectories keep their shape);
//! - log axes, where non-positive values cannot be drawn and are skipped;
//! - a heat map of cells with a colour bar labelled `z_label`.
//!
//! Missing values (NaN, and non-positive values on a log axis) break a line rather than
//! bend it to zero; a plot with no finite point at all still draws its axes.
//!
//! ```
//! use dynlab_activities::view::{Plot, Series, Style};
//! let plot = Plot {
//!     id: "demo".into(),
//!     title: "A parabola".into(),
//!     x_label: "t [s]".into(),
//!     y_label: "y [m]".into(),
//!     equal_aspect: false,
//!     x_log: false,
//!     y_log: false,
//!     series: vec![Series {
//!         label: "y".into(),
//!         x: vec![0.0, 1.0, 2.0],
//!         y: vec![0.0, 1.0, f64::NAN],
//!         style: Style::Line,
//!     }],
//!     heatmap: None,
//! };
//! let svg = dynlab_render::plot::svg(&plot, 640, 480).unwrap();
//! assert!(svg.contains("t [s]") && svg.contains("y [m]"));
//! let png = dynlab_render::plot::png(&plot, 640, 480).unwrap();
//! assert_eq!(&png[1..4], b"PNG");
//! ```

use crate::{FAMILY, FONT, RenderError, check_size, colour, rasterise};
use dynlab_activities::view::{Heatmap, Plot, Style};
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::ops::Range;
use std::sync::Once;

/// Width of the colour bar beside a heat map (px).
const BAR_WIDTH: u32 = 110;
/// Outer margin of the chart (px).
const MARGIN: u32 = 12;
/// Room for the x tick labels and the x-axis label (px).
const X_AREA: u32 = 52;
/// Room for the y tick labels and the y-axis label (px).
const Y_AREA: u32 = 78;

fn draw_err<E: std::fmt::Debug>(e: E) -> RenderError {
    RenderError::Draw(format!("{e:?}"))
}

/// Makes the embedded font the one plotters measures text with. Registering can only
/// fail for a corrupt font file, which the tests would catch.
fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        if plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_err() {
            // Unreachable with the font shipped in assets/; text would then fail to draw
            // and `svg` report a Draw error rather than panic.
        }
    });
}

/// The plot as an SVG document of `width` × `height` pixels.
pub fn svg(plot: &Plot, width: u32, height: u32) -> Result<String, RenderError> {
    check_size(width, height)?;
    register_font();
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let title_px = (height / 24).clamp(14, 26);
        let body = root
            .titled(&plot.title, (FAMILY, title_px).into_font().color(&BLACK))
            .map_err(draw_err)?;
        let (main, bar) = match &plot.heatmap {
            Some(_) if width > 3 * BAR_WIDTH => {
                let (w, _) = body.dim_in_pixel();
                let (m, b) = body.split_horizontally(w - BAR_WIDTH);
                (m, Some(b))
            }
            _ => (body, None),
        };
        let (xr, yr) = ranges(plot, main.dim_in_pixel());
        // Tick spacing (about 8 ticks per axis) sets the decimals of the tick labels.
        let step = |r: &Range<f64>, log: bool| {
            if log {
                f64::NAN
            } else {
                (r.end - r.start) / 8.0
            }
        };
        let steps = (step(&xr, plot.x_log), step(&yr, plot.y_log));
        match (plot.x_log, plot.y_log) {
            (false, false) => chart(&main, plot, xr, yr, steps)?,
            (true, false) => chart(&main, plot, xr.log_scale(), yr, steps)?,
            (false, true) => chart(&main, plot, xr, yr.log_scale(), steps)?,
            (true, true) => chart(&main, plot, xr.log_scale(), yr.log_scale(), steps)?,
        }
        if let (Some(h), Some(bar)) = (&plot.heatmap, bar) {
            colour_bar(&bar, h)?;
        }
        root.present().map_err(draw_err)?;
    }
    Ok(out)
}

/// The plot as an anti-aliased PNG of `width` × `height` pixels.
pub fn png(plot: &Plot, width: u32, height: u32) -> Result<Vec<u8>, RenderError> {
    let svg = svg(plot, width, height)?;
    rasterise(&svg, width, height)?
        .encode_png()
        .map_err(|e| RenderError::Raster(e.to_string()))
}

/// Whether a value can be drawn on an axis.
fn drawable(v: f64, log: bool) -> bool {
    v.is_finite() && (!log || v > 0.0)
}

/// The axis ranges: every drawable point with a small margin; decades on log axes; the
/// same metres per pixel on both axes when the plot asks for equal aspect.
fn ranges(plot: &Plot, area: (u32, u32)) -> (Range<f64>, Range<f64>) {
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for s in &plot.series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if drawable(x, plot.x_log) && drawable(y, plot.y_log) {
                xs.push(x);
                ys.push(y);
            }
        }
    }
    if let Some(h) = &plot.heatmap {
        let (ex, ey) = (edges(&h.x), edges(&h.y));
        xs.extend(ex.iter().copied().filter(|v| drawable(*v, plot.x_log)));
        ys.extend(ey.iter().copied().filter(|v| drawable(*v, plot.y_log)));
    }
    let tight = plot.heatmap.is_some();
    let mut xr = span(&xs, plot.x_log, tight);
    let mut yr = span(&ys, plot.y_log, tight);
    if plot.equal_aspect && !plot.x_log && !plot.y_log {
        let pw = area.0.saturating_sub(2 * MARGIN + Y_AREA).max(1) as f64;
        let ph = area.1.saturating_sub(2 * MARGIN + X_AREA).max(1) as f64;
        let (sx, sy) = ((xr.end - xr.start) / pw, (yr.end - yr.start) / ph);
        // Widen the axis that has fewer metres per pixel about its centre.
        if sx > sy {
            let c = 0.5 * (yr.start + yr.end);
            let half = 0.5 * sx * ph;
            yr = c - half..c + half;
        } else {
            let c = 0.5 * (xr.start + xr.end);
            let half = 0.5 * sy * pw;
            xr = c - half..c + half;
        }
    }
    (xr, yr)
}

/// The range of `v` with a 3 % margin (none for heat maps, whose cells fill the frame).
fn span(v: &[f64], log: bool, tight: bool) -> Range<f64> {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() || !hi.is_finite() {
        return if log { 0.1..10.0 } else { 0.0..1.0 };
    }
    if log {
        // 5 % of the span in log space beyond the data (at least a tenth of a decade),
        // so the end points and their decade ticks are inside the frame.
        let (a, b) = (lo.log10(), hi.log10());
        let m = (0.05 * (b - a)).max(0.1);
        return 10f64.powf(a - m)..10f64.powf(b + m);
    }
    if hi == 0.0 && lo == 0.0 {
        return -1.0..1.0;
    }
    // A quantity that varies by less than 0.1 % of its size (a conserved energy, to
    // rounding) is drawn flat, not as magnified rounding noise.
    let least = 1e-3 * hi.abs().max(lo.abs());
    if hi - lo < least {
        let c = 0.5 * (lo + hi);
        return c - 0.5 * least..c + 0.5 * least;
    }
    let m = if tight { 0.0 } else { 0.03 * (hi - lo) };
    lo - m..hi + m
}

/// Cell edges around increasing centres: midpoints, extrapolated at the ends.
fn edges(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => Vec::new(),
        1 => vec![c[0] - 0.5, c[0] + 0.5],
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            for w in c.windows(2) {
                e.push(0.5 * (w[0] + w[1]));
            }
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

/// A tick label for an axis whose ticks are about `step` apart: enough decimals to tell
/// neighbours apart and no more; scientific notation for very small or large numbers
/// (and on log axes, `step` NaN).
fn tick(v: f64, step: f64) -> String {
    // A tick computed as a sum of steps lands a rounding error away from zero (2.78e-17).
    if v == 0.0 || (step.is_finite() && v.abs() < 1e-9 * step.abs()) {
        return "0".to_string();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) || !step.is_finite() {
        // `1.5e-3` reads well; `1.4999999e-3` does not: 3 significant digits, rounded
        // before the exponent is chosen (0.0099999 is `1e-2`, not `10e-3`).
        let s = format!("{v:.2e}");
        return match s.split_once('e') {
            Some((m, e)) => {
                let m = m.trim_end_matches('0').trim_end_matches('.');
                if e == "0" {
                    m.to_string()
                } else {
                    format!("{m}e{e}")
                }
            }
            None => s,
        };
    }
    let decimals = if step > 0.0 {
        (1.0 - step.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        4
    };
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The lines of a series between missing values: runs of drawable points.
fn pieces(x: &[f64], y: &[f64], xlog: bool, ylog: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&a, &b) in x.iter().zip(y) {
        if drawable(a, xlog) && drawable(b, ylog) {
            if let Some(last) = out.last_mut() {
                last.push((a, b));
            }
        } else if out.last().is_some_and(|l| !l.is_empty()) {
            out.push(Vec::new());
        }
    }
    out.retain(|p| !p.is_empty());
    out
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The axes, the heat map, the series and the legend, on one coordinate system (linear
/// or log on either axis).
fn chart<DB, X, Y>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    plot: &Plot,
    xr: X,
    yr: Y,
    steps: (f64, f64),
) -> Result<(), RenderError>
where
    DB: DrawingBackend,
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let label_px = 15;
    let mut chart = ChartBuilder::on(area)
        .margin(MARGIN)
        .x_label_area_size(X_AREA)
        .y_label_area_size(Y_AREA)
        .build_cartesian_2d(xr, yr)
        .map_err(draw_err)?;
    let x_format = |v: &f64| tick(*v, steps.0);
    let y_format = |v: &f64| tick(*v, steps.1);
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .axis_desc_style((FAMILY, label_px + 2))
        .label_style((FAMILY, label_px))
        .x_label_formatter(&x_format)
        .y_label_formatter(&y_format)
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(210, 210, 210))
        .x_labels(8)
        .y_labels(8)
        .draw()
        .map_err(draw_err)?;

    if let Some(h) = &plot.heatmap {
        let (lo, hi) = z_range(h);
        let (ex, ey) = (edges(&h.x), edges(&h.y));
        let mut cells = Vec::new();
        for (j, row) in h.z.iter().enumerate().take(h.y.len()) {
            for (i, &z) in row.iter().enumerate().take(h.x.len()) {
                // Each cell overlaps its neighbours by 1 % of its size: abutting
                // anti-aliased edges would otherwise leave faint seams between cells.
                let (gx, gy) = (0.01 * (ex[i + 1] - ex[i]), 0.01 * (ey[j + 1] - ey[j]));
                let corners = [ex[i] - gx, ex[i + 1] + gx, ey[j] - gy, ey[j + 1] + gy];
                if !z.is_finite()
                    || corners[..2].iter().any(|&v| !drawable(v, plot.x_log))
                    || corners[2..].iter().any(|&v| !drawable(v, plot.y_log))
                {
                    continue; // a missing value is a blank cell
                }
                let c = rgb(viridis((z - lo) / (hi - lo)));
                cells.push(Rectangle::new(
                    [(corners[0], corners[2]), (corners[1], corners[3])],
                    c.filled(),
                ));
            }
        }
        chart.draw_series(cells).map_err(draw_err)?;
    }

    let many = plot.series.len() > 1;
    for (k, s) in plot.series.iter().enumerate() {
        let c = rgb(colour(k));
        let line = c.stroke_width(2);
        for part in pieces(&s.x, &s.y, plot.x_log, plot.y_log) {
            match s.style {
                Style::Line => chart.draw_series(LineSeries::new(part, line)),
                Style::Dashed => {
                    chart.draw_series(DashedLineSeries::new(part, 9, 6, c.stroke_width(2)))
                }
                Style::Points => chart.draw_series(
                    part.into_iter()
                        .map(|p| Circle::new(p, 4, c.filled()))
                        .collect::<Vec<_>>(),
                ),
            }
            .map_err(draw_err)?;
        }
        if many {
            // The legend entry hangs on an empty series: a series broken by missing
            // values, or with none drawable, still gets exactly one entry.
            let style = s.style;
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(draw_err)?
                .label(s.label.as_str())
                .legend(move |(x, y)| match style {
                    Style::Line => {
                        PathElement::new(vec![(x, y), (x + 22, y)], c.stroke_width(2)).into_dyn()
                    }
                    // Two dashes, in coordinates relative to the entry's anchor.
                    Style::Dashed => plotters::element::DashedPathElement::new(
                        vec![(x, y), (x + 22, y)],
                        6,
                        4,
                        c.stroke_width(2),
                    )
                    .into_dyn(),
                    Style::Points => Circle::new((x + 11, y), 4, c.filled()).into_dyn(),
                });
        }
    }
    if many {
        chart
            .configure_series_labels()
            .label_font((FAMILY, label_px))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .position(legend_corner(plot))
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

/// The corner of the plot where the legend hides the fewest points: the one whose
/// quarter-width, third-height box holds the least data (upper right on a tie).
fn legend_corner(plot: &Plot) -> SeriesLabelPosition {
    let (mut xs, mut ys) = (Vec::new(), Vec::new());
    for s in &plot.series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if drawable(x, plot.x_log) && drawable(y, plot.y_log) {
                let f = |v: f64, log: bool| if log { v.log10() } else { v };
                xs.push(f(x, plot.x_log));
                ys.push(f(y, plot.y_log));
            }
        }
    }
    let lim = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (lo, (hi - lo).max(1e-300))
    };
    let ((x0, dx), (y0, dy)) = (lim(&xs), lim(&ys));
    let count = |right: bool, top: bool| {
        xs.iter()
            .zip(&ys)
            .filter(|&(&x, &y)| {
                let (u, v) = ((x - x0) / dx, (y - y0) / dy);
                (if right { u > 0.6 } else { u < 0.4 }) && (if top { v > 0.65 } else { v < 0.35 })
            })
            .count()
    };
    [
        (SeriesLabelPosition::UpperRight, count(true, true)),
        (SeriesLabelPosition::UpperLeft, count(false, true)),
        (SeriesLabelPosition::LowerRight, count(true, false)),
        (SeriesLabelPosition::LowerLeft, count(false, false)),
    ]
    .into_iter()
    .min_by_key(|&(_, n)| n)
    .map_or(SeriesLabelPosition::UpperRight, |(p, _)| p)
}

/// The smallest and largest finite z (a unit span when they coincide).
fn z_range(h: &Heatmap) -> (f64, f64) {
    let finite = h.z.iter().flatten().copied().filter(|v| v.is_finite());
    let lo = finite.clone().fold(f64::INFINITY, f64::min);
    let hi = finite.fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        (0.0, 1.0)
    } else if hi - lo <= f64::EPSILON * hi.abs().max(1e-300) {
        (lo - 0.5, lo + 0.5)
    } else {
        (lo, hi)
    }
}

/// The colour bar: the colour map against z, labelled with the heat map's quantity.
fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    h: &Heatmap,
) -> Result<(), RenderError> {
    let (lo, hi) = z_range(h);
    let mut chart = ChartBuilder::on(area)
        .margin_top(MARGIN)
        .margin_bottom(MARGIN + X_AREA)
        .margin_right(MARGIN)
        .margin_left(4)
        .y_label_area_size(0)
        .right_y_label_area_size(70)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(draw_err)?
        .set_secondary_coord(0.0..1.0, lo..hi);
    let n = 128;
    chart
        .draw_series((0..n).map(|k| {
            let (a, b) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            let (za, zb) = (lo + a * (hi - lo), lo + b * (hi - lo));
            Rectangle::new([(0.0, za), (1.0, zb)], rgb(viridis(0.5 * (a + b))).filled())
        }))
        .map_err(draw_err)?;
    let formatter = |v: &f64| tick(*v, (hi - lo) / 6.0);
    chart
        .configure_secondary_axes()
        .y_desc(h.z_label.as_str())
        .axis_desc_style((FAMILY, 17))
        .label_style((FAMILY, 14))
        .y_label_formatter(&formatter)
        .x_labels(0)
        .y_labels(6)
        .draw()
        .map_err(draw_err)?;
    Ok(())
}

/// The viridis colour map (perceptually uniform, readable in grey) at `t` in [0, 1],
/// interpolated between nine of its published control colours.
pub fn viridis(t: f64) -> [u8; 3] {
    const V: [[f64; 3]; 9] = [
        [68.0, 1.0, 84.0],
        [71.0, 44.0, 122.0],
        [59.0, 81.0, 139.0],
        [44.0, 113.0, 142.0],
        [33.0, 144.0, 141.0],
        [39.0, 173.0, 129.0],
        [92.0, 200.0, 99.0],
        [170.0, 220.0, 50.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (V.len() - 1) as f64;
    let i = (s.floor() as usize).min(V.len() - 2);
    let f = s - i as f64;
    let mix = |k: usize| (V[i][k] + f * (V[i + 1][k] - V[i][k])).round() as u8;
    [mix(0), mix(1), mix(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tick_a_rounding_error_from_zero_is_zero() {
        assert_eq!(tick(2.78e-17, 0.1), "0");
        assert_eq!(tick(-1e-18, 0.05), "0");
        assert_eq!(tick(1e-4, 1e-4), "1e-4");
    }

    #[test]
    fn ticks_are_short() {
        assert_eq!(tick(0.25, 0.05), "0.25");
        assert_eq!(tick(2.0, 0.5), "2");
        assert_eq!(tick(1e-6, f64::NAN), "1e-6");
        assert_eq!(tick(0.30000000000000004, 0.1), "0.3");
        assert_eq!(tick(0.31255, 0.00005), "0.31255");
        assert_eq!(tick(1000.0, f64::NAN), "1e3");
        assert_eq!(tick(0.009999999, f64::NAN), "1e-2");
        assert_eq!(tick(2.5e-7, 1e-7), "2.5e-7");
    }

    #[test]
    fn missing_values_split_lines() {
        let p = pieces(
            &[0.0, 1.0, 2.0, 3.0],
            &[1.0, f64::NAN, 2.0, 3.0],
            false,
            false,
        );
        assert_eq!(p, vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
        let p = pieces(&[1.0, 2.0], &[-1.0, 1.0], false, true);
        assert_eq!(p, vec![vec![(2.0, 1.0)]]);
    }

    #[test]
    fn log_ranges_hold_the_data_with_a_margin() {
        let r = span(&[1e-4, 1e-2], true, false);
        assert!((r.start - 1e-4 * 10f64.powf(-0.1)).abs() < 1e-16);
        assert!((r.end - 1e-2 * 10f64.powf(0.1)).abs() < 1e-14);
    }
}
