//! Every activity's default run drawn, and every file read back with an independent
//! decoder: SVG parsed as XML (roxmltree), PNG decoded (png), GIF decoded (gif), the
//! workbook opened (calamine) and its cells compared with the outcome's numbers.

use calamine::{Data, Reader, Xlsx};
use dynlab_activities::view::{self, Heatmap, Plot, Series, Style};
use dynlab_activities::{Activity, Numerics, Outcome, ResultValue, all};
use dynlab_render::anim::{self, GifOptions, MAX_FRAMES};
use dynlab_render::{plot, xlsx};
use std::io::Cursor;

fn default_run(a: &dyn Activity) -> Outcome<'_> {
    a.run(&a.defaults(), &Numerics::default())
        .unwrap_or_else(|e| panic!("{}: {e}", a.id()))
}

/// Every text node of an SVG document, joined.
fn svg_text(svg: &str) -> String {
    let doc = roxmltree::Document::parse(svg).expect("the SVG is well-formed XML");
    assert_eq!(doc.root_element().tag_name().name(), "svg");
    doc.descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text())
        .collect::<Vec<_>>()
        .join("\n")
}

/// Decodes a PNG: (width, height, RGBA or RGB bytes, bytes per pixel).
fn decode_png(bytes: &[u8]) -> (u32, u32, Vec<u8>, usize) {
    let mut reader = png::Decoder::new(Cursor::new(bytes))
        .read_info()
        .expect("PNG header");
    let mut buf = vec![0; reader.output_buffer_size().expect("size")];
    let info = reader.next_frame(&mut buf).expect("PNG data");
    buf.truncate(info.buffer_size());
    let bpp = info.color_type.samples();
    (info.width, info.height, buf, bpp)
}

/// Pixels that are neither white nor transparent.
fn inked(buf: &[u8], bpp: usize) -> usize {
    buf.chunks_exact(bpp)
        .filter(|p| p[..3].iter().any(|&c| c < 200))
        .count()
}

#[test]
fn every_plot_is_valid_svg_with_its_labels_and_a_nonblank_png() {
    for a in all() {
        let outcome = default_run(*a);
        let plots = view::plots(*a, &a.defaults(), &outcome);
        assert!(!plots.is_empty(), "{}", a.id());
        for p in &plots {
            let svg = plot::svg(p, 640, 420).unwrap();
            let text = svg_text(&svg);
            for label in [&p.x_label, &p.y_label, &p.title] {
                assert!(
                    text.contains(label.as_str()),
                    "{} {}: no '{label}'",
                    a.id(),
                    p.id
                );
            }
            if p.series.len() > 1 {
                for s in &p.series {
                    assert!(
                        text.contains(&s.label),
                        "{} {}: no legend '{}'",
                        a.id(),
                        p.id,
                        s.label
                    );
                }
            }
            let (w, h, buf, bpp) = decode_png(&plot::png(p, 640, 420).unwrap());
            assert_eq!((w, h), (640, 420), "{} {}", a.id(), p.id);
            // Axes, text and curves: well over 1 % of the picture is ink.
            assert!(
                inked(&buf, bpp) > 640 * 420 / 100,
                "{} {} looks blank",
                a.id(),
                p.id
            );
        }
    }
}

fn demo(style: Style, y: Vec<f64>) -> Plot {
    Plot {
        id: "demo".to_string(),
        title: "demo".into(),
        x_label: "dt [s]".into(),
        y_label: "error [m]".into(),
        equal_aspect: false,
        x_log: true,
        y_log: true,
        series: vec![Series {
            label: "euler".into(),
            x: vec![1e-4, 1e-3, 1e-2, 1e-1],
            y,
            style,
        }],
        heatmap: None,
    }
}

#[test]
fn log_axes_heat_maps_and_missing_values_draw_without_panicking() {
    // Log–log with a NaN and a non-positive value (both skipped), markers and dashes.
    for style in [Style::Line, Style::Dashed, Style::Points] {
        let p = demo(style, vec![1e-8, f64::NAN, -1.0, 1e-2]);
        let text = svg_text(&plot::svg(&p, 500, 400).unwrap());
        assert!(text.contains("dt [s]") && text.contains("error [m]"));
    }
    // All missing: axes only.
    let p = demo(Style::Line, vec![f64::NAN; 4]);
    assert!(plot::png(&p, 300, 200).is_ok());
    // A heat map with a blank cell and a labelled colour bar.
    let hm = Plot {
        x_log: false,
        y_log: false,
        series: Vec::new(),
        heatmap: Some(Heatmap {
            x: vec![1.0, 2.0, 3.0],
            y: vec![10.0, 20.0],
            z: vec![vec![0.0, 1.0, 2.0], vec![3.0, f64::NAN, 5.0]],
            z_label: "range [m]".into(),
        }),
        ..demo(Style::Line, Vec::new())
    };
    let svg = plot::svg(&hm, 640, 480).unwrap();
    assert!(svg_text(&svg).contains("range [m]"));
    let (_, _, buf, bpp) = decode_png(&plot::png(&hm, 640, 480).unwrap());
    // viridis' dark end (68, 1, 84) fills the z = 0 cell.
    assert!(
        buf.chunks_exact(bpp)
            .any(|p| p[0] == 68 && p[1] == 1 && p[2] == 84)
    );
    assert!(matches!(
        plot::svg(&hm, 0, 480),
        Err(dynlab_render::RenderError::Size { field: "width", .. })
    ));
}

#[test]
fn overlaying_two_runs_doubles_the_series() {
    let a = dynlab_activities::find("whirling-mass").unwrap();
    let mut p2 = a.defaults();
    p2.set_text("R0", "0.3").unwrap();
    let runs = [("a".to_string(), a.defaults()), ("R0=0.3".to_string(), p2)];
    let outcomes: Vec<Outcome> = runs
        .iter()
        .map(|(_, p)| a.run(p, &Numerics::default()).unwrap())
        .collect();
    let single = view::plots(a, &runs[0].1, &outcomes[0]);
    for (k, one) in single.iter().enumerate() {
        let both: Vec<(String, Plot)> = runs
            .iter()
            .zip(&outcomes)
            .map(|((n, p), o)| (n.clone(), view::plots(a, p, o)[k].clone()))
            .collect();
        let merged = Plot::overlay(&both).unwrap();
        assert_eq!(merged.series.len(), 2 * one.series.len());
        let text = svg_text(&plot::svg(&merged, 640, 480).unwrap());
        assert!(text.contains("(R0=0.3)"), "{text}");
    }
}

/// Frames a GIF of these scenes must have: fps × duration / speed, plus the first,
/// capped, computed here from the scenes' times, not by the library.
fn expected_frames(scenes: &[view::Scene], opts: &GifOptions) -> usize {
    let t0 = scenes
        .iter()
        .map(|s| s.frames[0].t)
        .fold(f64::INFINITY, f64::min);
    let t1 = scenes
        .iter()
        .map(|s| s.frames.last().unwrap().t)
        .fold(f64::NEG_INFINITY, f64::max);
    (((t1 - t0) / opts.speed * opts.fps).floor() as usize + 1).min(MAX_FRAMES)
}

#[test]
fn every_animation_decodes_with_its_frame_count_size_and_duration() {
    for a in all() {
        let p = a.defaults();
        let numerics = Numerics {
            samples: Some(120),
            ..Numerics::default()
        };
        let scene = view::animate(*a, &p, &a.run(&p, &numerics).unwrap());
        // Small and at 10 frames per second, to keep the test quick.
        let opts = GifOptions {
            width: 320,
            height: 240,
            fps: 10.0,
            speed: scene.speed,
        };
        let scenes = [scene];
        let mut bytes = Vec::new();
        let written = anim::gif(&scenes, &opts, &mut bytes).unwrap();
        let expected = expected_frames(&scenes, &opts);
        assert_eq!(written, expected, "{}", a.id());

        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = options.read_info(Cursor::new(&bytes)).unwrap();
        assert_eq!((dec.width(), dec.height()), (320, 240), "{}", a.id());
        let (mut frames, mut centis) = (0usize, 0u64);
        let mut first_ink = 0;
        while let Some(f) = dec.read_next_frame().unwrap() {
            if frames == 0 {
                first_ink = inked(&f.buffer, 4);
            }
            frames += 1;
            centis += f.delay as u64;
        }
        assert_eq!(frames, expected, "{}", a.id());
        assert!(first_ink > 200, "{}: the first frame is blank", a.id());
        // It plays at `speed` × real time: the delays (less the 1 s hold at the end) add
        // up to the motion's duration divided by the speed, to a hundredth of a second.
        let t = &scenes[0].frames;
        let playing = (t.last().unwrap().t - t[0].t) / opts.speed;
        if expected < MAX_FRAMES {
            let shown = (centis - 100) as f64 / 100.0;
            let exact = (expected - 1) as f64 / opts.fps;
            assert!(
                (shown - exact).abs() <= 0.011,
                "{}: {shown} s vs {exact} s",
                a.id()
            );
            assert!(playing - shown < 1.0 / opts.fps + 0.011, "{}", a.id());
        }
    }
}

#[test]
fn runs_of_different_lengths_hold_their_last_frame() {
    let a = dynlab_activities::find("spring-throw").unwrap();
    let p = a.defaults();
    let mut short = a.defaults();
    short.set_text("t_end", "0.5").unwrap();
    let numerics = Numerics {
        samples: Some(50),
        ..Numerics::default()
    };
    let long_scene = view::animate(a, &p, &a.run(&p, &numerics).unwrap());
    let short_scene = view::animate(a, &short, &a.run(&short, &numerics).unwrap());
    let opts = GifOptions {
        width: 200,
        height: 150,
        fps: 5.0,
        speed: 1.0,
    };
    let scenes = [short_scene, long_scene];
    let mut bytes = Vec::new();
    let n = anim::gif(&scenes, &opts, &mut bytes).unwrap();
    assert_eq!(n, expected_frames(&scenes, &opts));
    assert!(n > 3);
    // The speed text and the time stamp are in the frame.
    let svg = anim::frame_svg(&scenes, &["short".into(), "long".into()], &opts, 0.25).unwrap();
    let text = svg_text(&svg);
    assert!(
        text.contains("t = 0.25 s") && text.contains("real time") && text.contains("long"),
        "{text}"
    );
    let slow = GifOptions {
        speed: 0.05,
        ..opts
    };
    assert!(svg_text(&anim::frame_svg(&scenes, &[], &slow, 0.0).unwrap()).contains("×0.05"));
    for bad in [
        GifOptions { fps: 0.0, ..opts },
        GifOptions {
            speed: -1.0,
            ..opts
        },
    ] {
        assert!(anim::gif(&scenes, &bad, Vec::new()).is_err());
    }
}

fn number(cell: Option<&Data>) -> Option<f64> {
    match cell {
        Some(Data::Float(v)) => Some(*v),
        Some(Data::Int(v)) => Some(*v as f64),
        _ => None,
    }
}

fn text(cell: Option<&Data>) -> String {
    cell.map(|c| c.to_string()).unwrap_or_default()
}

#[test]
fn every_workbook_opens_and_holds_the_outcome_numbers() {
    for a in all() {
        let p = a.defaults();
        let numerics = Numerics {
            samples: Some(40),
            ..Numerics::default()
        };
        let outcome = a.run(&p, &numerics).unwrap();
        let run = xlsx::Run {
            name: "",
            params: &p,
            outcome: &outcome,
        };
        let bytes = xlsx::workbook(*a, &numerics, &[run]).unwrap();
        let mut book: Xlsx<_> = calamine::open_workbook_from_rs(Cursor::new(bytes)).unwrap();
        let names = book.sheet_names();
        assert_eq!(names[0], "Results");
        assert_eq!(names[1], "Parameters");
        assert!(names.contains(&"Table".to_string()));
        assert_eq!(
            names.contains(&"Motion".to_string()),
            outcome.motion.is_some()
        );

        // Results: each key's row holds its value (lists one element per row).
        let results = book.worksheet_range("Results").unwrap();
        let rows: Vec<&[Data]> = results.rows().collect();
        assert_eq!(text(rows[0].first()), "key");
        for (key, v) in &outcome.results {
            let find = |k: &str| {
                rows.iter()
                    .find(|r| text(r.first()) == k)
                    .unwrap_or_else(|| panic!("{} {k}", a.id()))
            };
            match v {
                ResultValue::Number(x) if x.is_finite() => {
                    assert_eq!(number(find(key).get(1)), Some(*x), "{} {key}", a.id())
                }
                ResultValue::List(xs) => {
                    for (k, x) in xs.iter().enumerate() {
                        let row = find(&format!("{key}[{}]", k + 1));
                        assert_eq!(number(row.get(1)), Some(*x), "{} {key}", a.id());
                    }
                }
                _ => assert_eq!(number(find(key).get(1)), None, "{} {key}", a.id()),
            }
        }
        // Parameters: every numeric parameter in SI.
        let params = book.worksheet_range("Parameters").unwrap();
        for (spec, v) in p.iter() {
            if let dynlab_activities::param::Value::Number(x) = v {
                let row = params
                    .rows()
                    .find(|r| text(r.first()) == spec.name)
                    .unwrap();
                assert_eq!(number(row.get(2)), Some(*x), "{} {}", a.id(), spec.name);
                assert_eq!(text(row.get(1)), spec.symbol);
            }
        }
        // The table: headers with units, every cell equal to the outcome's.
        let table = book.worksheet_range("Table").unwrap();
        let mut rows = table.rows();
        let head = rows.next().unwrap();
        for (c, col) in outcome.table.columns.iter().enumerate() {
            assert_eq!(text(head.get(c)), view::axis_label(col.name, col.unit));
        }
        let mut count = 0;
        for (r, row) in rows.enumerate() {
            for (c, col) in outcome.table.columns.iter().enumerate() {
                let want = col.values[r];
                assert_eq!(
                    number(row.get(c)),
                    want.is_finite().then_some(want),
                    "{} {} row {r}",
                    a.id(),
                    col.name
                );
            }
            count += 1;
        }
        assert_eq!(count, outcome.table.rows(), "{}", a.id());
    }
}

/// Elements named `tag` in an SVG document.
fn count_tag(svg: &str, tag: &str) -> usize {
    roxmltree::Document::parse(svg)
        .unwrap()
        .descendants()
        .filter(|n| n.tag_name().name() == tag)
        .count()
}

#[test]
fn styles_differ_as_asked_markers_dashes_lines() {
    let x: Vec<f64> = (0..20).map(|k| 1e-4 * 1.5f64.powi(k)).collect();
    let y: Vec<f64> = x.iter().map(|v| v * v).collect();
    let with = |style| {
        let mut p = demo(style, y.clone());
        p.series[0].x = x.clone();
        plot::svg(&p, 500, 400).unwrap()
    };
    // Markers: one circle per point; a line: none.
    assert_eq!(count_tag(&with(Style::Points), "circle"), 20);
    assert_eq!(count_tag(&with(Style::Line), "circle"), 0);
    // Dashes: many separate strokes where a line is one.
    let lines =
        |svg: &str| count_tag(svg, "polyline") + count_tag(svg, "line") + count_tag(svg, "path");
    assert!(lines(&with(Style::Dashed)) > lines(&with(Style::Line)) + 10);
}

#[test]
fn equal_aspect_draws_a_circle_round() {
    let n = 200;
    let t: Vec<f64> = (0..=n)
        .map(|k| std::f64::consts::TAU * k as f64 / n as f64)
        .collect();
    let p = Plot {
        id: "circle".to_string(),
        title: "circle".into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        equal_aspect: true,
        x_log: false,
        y_log: false,
        series: vec![Series {
            label: "path".into(),
            x: t.iter().map(|a| 3.0 + 2.0 * a.cos()).collect(),
            y: t.iter().map(|a| 2.0 * a.sin()).collect(),
            style: Style::Line,
        }],
        heatmap: None,
    };
    // Wide and tall pictures alike: the curve's pixels span as many columns as rows.
    for (w, h) in [(800, 400), (400, 700)] {
        let (_, _, buf, bpp) = decode_png(&plot::png(&p, w, h).unwrap());
        let blue = dynlab_render::colour(0);
        let (mut x0, mut x1, mut y0, mut y1) = (u32::MAX, 0, u32::MAX, 0);
        for (i, px) in buf.chunks_exact(bpp).enumerate() {
            let d: i32 = (0..3).map(|k| (px[k] as i32 - blue[k] as i32).abs()).sum();
            if d < 30 {
                let (x, y) = (i as u32 % w, i as u32 / w);
                (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
            }
        }
        let (dx, dy) = ((x1 - x0) as f64, (y1 - y0) as f64);
        assert!(
            dx > 100.0 && (dx / dy - 1.0).abs() < 0.03,
            "{w}×{h}: {dx} × {dy} px"
        );
    }
}

#[test]
fn a_default_gif_stays_small_and_long_motions_are_capped() {
    // The longest default animation (the slider-crank at ×0.05, 20 s on screen) at the
    // default size and rate.
    let a = dynlab_activities::find("slider-crank").unwrap();
    let p = a.defaults();
    let first = view::animate(a, &p, &default_run(a));
    let opts = GifOptions {
        speed: first.speed,
        ..GifOptions::default()
    };
    let n = anim::timeline(std::slice::from_ref(&first), &opts)
        .unwrap()
        .len();
    let numerics = Numerics {
        samples: Some(n),
        ..Numerics::default()
    };
    let scene = view::animate(a, &p, &a.run(&p, &numerics).unwrap());
    let mut bytes = Vec::new();
    assert_eq!(anim::gif(&[scene], &opts, &mut bytes).unwrap(), n);
    assert!(n <= MAX_FRAMES);
    assert!(bytes.len() < 2_000_000, "{} bytes", bytes.len());

    // A minute of whirling at 25 frames per second wants 1501 frames: it gets 600,
    // still playing for a minute.
    let w = dynlab_activities::find("whirling-mass").unwrap();
    let mut p = w.defaults();
    p.set_text("t_end", "60 s").unwrap();
    let numerics = Numerics {
        samples: Some(200),
        ..Numerics::default()
    };
    let scene = view::animate(w, &p, &w.run(&p, &numerics).unwrap());
    let opts = GifOptions {
        width: 64,
        height: 48,
        ..GifOptions::default()
    };
    let timeline = anim::timeline(&[scene], &opts).unwrap();
    assert_eq!(timeline.len(), MAX_FRAMES);
    let centis: u64 = timeline.iter().map(|&(_, d)| d as u64).sum();
    assert_eq!(centis - 100, 6000);
    assert_eq!(timeline.last().unwrap().0, 60.0);
}

/// A frame SVG's dashed paths (their points) and filled discs (their centres), in drawing
/// order: ("path", points) or ("circle", [centre]).
fn dashed_paths_and_discs(svg: &str) -> Vec<(&'static str, Vec<(f64, f64)>)> {
    let doc = roxmltree::Document::parse(svg).expect("the SVG is well-formed XML");
    let num = |n: &roxmltree::Node, a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
    doc.descendants()
        .filter_map(|n| match n.tag_name().name() {
            "path" if n.attribute("stroke-dasharray").is_some() => {
                let pts = n
                    .attribute("d")
                    .unwrap()
                    .split_whitespace()
                    .map(|p| {
                        let (x, y) = p[1..].split_once(',').unwrap();
                        (x.parse().unwrap(), y.parse().unwrap())
                    })
                    .collect();
                Some(("path", pts))
            }
            "circle" if n.attribute("fill") != Some("none") => {
                Some(("circle", vec![(num(&n, "cx"), num(&n, "cy"))]))
            }
            _ => None,
        })
        .collect()
}

#[test]
fn the_whirling_mass_settles_on_the_steady_circle_drawn_behind_it() {
    // Long enough to settle within 1 % of the analytic steady radius (settle_t ≈ 5.6 s).
    let w = dynlab_activities::find("whirling-mass").unwrap();
    let mut p = w.defaults();
    p.set_text("t_end", "20 s").unwrap();
    let numerics = Numerics {
        samples: Some(201),
        ..Numerics::default()
    };
    let scene = view::animate(w, &p, &w.run(&p, &numerics).unwrap());
    let opts = GifOptions::default();
    for t in [0.0, 20.0] {
        let svg = anim::frame_svg(std::slice::from_ref(&scene), &[], &opts, t).unwrap();
        let drawn = dashed_paths_and_discs(&svg);
        // One dashed path, the steady circle, drawn before the mass.
        let orbit = drawn.iter().position(|(k, _)| *k == "path");
        let mass = drawn.iter().rposition(|(k, _)| *k == "circle");
        let (Some(orbit), Some(mass)) = (orbit, mass) else {
            panic!("t = {t}: orbit {orbit:?}, mass {mass:?} in {drawn:?}");
        };
        assert!(orbit < mass, "t = {t}: the orbit is drawn over the mass");
        assert_eq!(drawn.iter().filter(|(k, _)| *k == "path").count(), 1);
        // A closed circle: its distinct points all at one distance from their mean.
        let pts = &drawn[orbit].1[1..];
        let n = pts.len() as f64;
        let c = (
            pts.iter().map(|q| q.0).sum::<f64>() / n,
            pts.iter().map(|q| q.1).sum::<f64>() / n,
        );
        let dist = |q: &(f64, f64)| (q.0 - c.0).hypot(q.1 - c.1);
        let r = dist(&pts[0]);
        assert!(r > 50.0, "t = {t}: radius {r} px");
        for q in pts {
            assert!(
                (dist(q) - r).abs() < 0.2,
                "t = {t}: {q:?} is {} px out",
                dist(q) - r
            );
        }
        if t > 0.0 {
            // Settled: the mass (the last disc) sits on the circle, within 1 %.
            let m = drawn[mass].1[0];
            assert!(
                (dist(&m) / r - 1.0).abs() < 0.01,
                "mass {} px from the centre, circle {r} px",
                dist(&m)
            );
        }
    }
}
