//! Plots and scenes of every activity: they build from a default run, their axes carry
//! units, and what they draw obeys the physics (constraints, conservation, the results).

use dynlab_activities::view::{self, Row, Shape, Source, Style};
use dynlab_activities::{Activity, Numerics, Outcome, Params, all, find, params_from_text};

fn sampled(n: usize) -> Numerics {
    Numerics {
        samples: Some(n),
        ..Numerics::default()
    }
}

fn run<'a>(a: &'a dyn Activity, p: &Params, n: usize) -> Outcome<'a> {
    a.run(p, &sampled(n)).expect("default run")
}

fn column<'a>(o: &'a Outcome, name: &str) -> &'a [f64] {
    &o.motion().column(name).expect(name).values
}

#[test]
fn every_plot_of_every_activity_builds_with_units_on_its_axes() {
    for a in all() {
        let p = a.defaults();
        let o = run(*a, &p, 201);
        let plots = view::plots(*a, &p, &o);
        assert_eq!(plots.len(), a.plots().len(), "{}", a.id());
        assert!(!plots.is_empty(), "{} offers no plot", a.id());
        let mut ids: Vec<_> = plots.iter().map(|p| p.id.as_str()).collect();
        ids.dedup();
        assert_eq!(ids.len(), plots.len(), "{}: plot ids repeat", a.id());
        for plot in &plots {
            let what = format!("{} / {}", a.id(), plot.id);
            assert!(!plot.series.is_empty(), "{what}: no series");
            // Every axis of these activities is a dimensional quantity.
            assert!(
                plot.x_label.ends_with(']'),
                "{what}: x label {}",
                plot.x_label
            );
            assert!(
                plot.y_label.ends_with(']'),
                "{what}: y label {}",
                plot.y_label
            );
            for s in &plot.series {
                assert_eq!(s.x.len(), s.y.len(), "{what} / {}", s.label);
                assert!(s.x.len() >= 2, "{what} / {}: {} points", s.label, s.x.len());
                assert!(
                    s.x.iter().chain(&s.y).all(|v| v.is_finite()),
                    "{what} / {}: non-finite value",
                    s.label
                );
            }
        }
    }
}

#[test]
fn every_scene_builds_one_frame_per_sample_inside_its_bounds() {
    for a in all() {
        let p = a.defaults();
        let o = run(*a, &p, 61);
        let scene = view::animate(*a, &p, &o);
        assert_eq!(scene.frames.len(), 61, "{}", a.id());
        let [x0, x1, y0, y1] = scene.bounds;
        assert!(x0 < x1 && y0 < y1, "{}: bounds {:?}", a.id(), scene.bounds);
        assert!(scene.speed > 0.0);
        let times: Vec<f64> = scene.frames.iter().map(|f| f.t).collect();
        let dt = times[1] - times[0];
        for w in times.windows(2) {
            assert!(
                ((w[1] - w[0]) - dt).abs() < 1e-9 * dt.max(1.0),
                "{}",
                a.id()
            );
        }
        for f in &scene.frames {
            assert!(!f.shapes.is_empty());
            for s in &f.shapes {
                if let Shape::Mass { c, .. } = s {
                    assert!(
                        c[0] >= x0 && c[0] <= x1 && c[1] >= y0 && c[1] <= y1,
                        "{}: mass at {c:?} outside {:?}",
                        a.id(),
                        scene.bounds
                    );
                }
            }
        }
        for t in &scene.trails {
            assert_eq!(t.points.len(), 61);
        }
    }
}

#[test]
fn samples_put_the_time_series_on_an_even_grid_that_matches_the_step_points() {
    let a = find("elastic-pendulum").unwrap();
    let p = a.defaults();
    let steps = a.run(&p, &Numerics::default()).unwrap();
    let grid = run(a, &p, 11);
    let t = column(&grid, "t");
    assert_eq!(t.len(), 11);
    for (k, &tk) in t.iter().enumerate() {
        assert!((tk - k as f64).abs() < 1e-12, "t = {tk}");
    }
    // The last grid point is t_end, a step point too: the same state to the dense output's
    // accuracy, and the results do not depend on the sampling.
    let last = |o: &Outcome, c: &str| *column(o, c).last().unwrap();
    assert!((last(&steps, "R") - last(&grid, "R")).abs() < 1e-9);
    assert_eq!(steps.results, grid.results);
    assert!(a.run(&p, &sampled(1)).is_err());
}

#[test]
fn elastic_pendulum_energy_column_is_conserved() {
    let a = find("elastic-pendulum").unwrap();
    let o = run(a, &a.defaults(), 501);
    let e = column(&o, "E");
    // At rest with the rod stretched 0.25 m: E0 = ½ k (R − L0)² = 0.3125 J.
    assert!((e[0] - 0.3125).abs() < 1e-15);
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    assert!(drift < 1e-9, "energy drift {drift} J");
}

#[test]
fn whirling_mass_reference_circle_is_the_steady_radius() {
    let a = find("whirling-mass").unwrap();
    let p = a.defaults();
    let o = run(a, &p, 101);
    let plots = view::plots(a, &p, &o);
    let traj = plots.iter().find(|p| p.id == "trajectory").unwrap();
    assert!(traj.equal_aspect);
    let circle = traj
        .series
        .iter()
        .find(|s| s.style == Style::Dashed)
        .unwrap();
    let steady_r = o.number("steady_R").unwrap();
    for (x, y) in circle.x.iter().zip(&circle.y) {
        assert!((x.hypot(*y) - steady_r).abs() < 1e-12);
    }
}

#[test]
fn ballistic_pendulum_swing_rises_to_the_measured_angle() {
    let a = find("ballistic-pendulum").unwrap();
    for set in [vec![], vec!["phi_max=40deg", "r_b=1.0"]] {
        let p = params_from_text(a, set.iter().copied()).unwrap();
        let o = run(a, &p, 2001);
        let phi = column(&o, "phi");
        let top = phi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let phi_max = p.num("phi_max");
        // The swing starts at ω just after the impact; energy conservation brings it to
        // φ_max. On a grid of 2001 points over one period the top is within (Δθ)² of it.
        assert!((top - phi_max).abs() < 1e-5 * phi_max, "{top} vs {phi_max}");
        let phidot = column(&o, "phidot");
        let omega = o.number("omega_after").unwrap();
        assert!((phidot[0] - omega).abs() < 1e-15);
        // One whole period: back at φ = 0 moving forward.
        assert!(phi.last().unwrap().abs() < 1e-8, "{}", phi.last().unwrap());
    }
}

#[test]
fn stacked_balls_motion_reaches_the_rebound_heights() {
    let a = find("stacked-balls").unwrap();
    let p = a.defaults();
    let o = run(a, &p, 4001);
    assert!(o.motion.is_some());
    let t = column(&o, "t");
    let (h, g) = (p.num("h"), p.num("g"));
    let t_fall = (2.0 * h / g).sqrt();
    // Every ball falls with the stack: free fall from h.
    for (name, k) in [("y1", 10), ("y3", 20)] {
        let y = column(&o, name);
        assert!((y[k] - (h - 0.5 * g * t[k] * t[k])).abs() < 1e-12);
    }
    let speeds: Vec<f64> = o.table.column("v_final").unwrap().values.clone();
    for (i, v) in speeds.iter().enumerate() {
        let y = column(&o, &format!("y{}", i + 1));
        let after: f64 = y
            .iter()
            .zip(t)
            .filter(|&(_, &tt)| tt > t_fall)
            .map(|(y, _)| *y)
            .fold(0.0, f64::max);
        let rise = if *v > 0.0 { v * v / (2.0 * g) } else { 0.0 };
        assert!(
            (after - rise).abs() < 1e-5 * rise.max(1e-3),
            "ball {}: {after} vs {rise}",
            i + 1
        );
    }
    let top = o.number("rebound_height").unwrap();
    let y3 = column(&o, "y3");
    assert!(y3.iter().copied().fold(0.0, f64::max) <= top + 1e-12);
}

#[test]
fn slider_crank_scene_keeps_the_rod_length_and_the_piston_on_its_axis() {
    let a = find("slider-crank").unwrap();
    let p = a.defaults();
    let o = run(a, &p, 301);
    let (r, l) = (p.num("r"), p.num("l"));
    for i in 0..o.table.rows() {
        let shapes = a.scene(&p, Row::new(&o.table, i));
        let rods: Vec<_> = shapes
            .iter()
            .filter_map(|s| match s {
                Shape::Rod { a, b, .. } => Some((*a, *b)),
                _ => None,
            })
            .collect();
        let len = |(a, b): ([f64; 2], [f64; 2])| (b[0] - a[0]).hypot(b[1] - a[1]);
        assert_eq!(rods.len(), 2);
        assert!((len(rods[0]) - r).abs() < 1e-12, "crank length");
        assert!((len(rods[1]) - l).abs() < 1e-12, "rod length");
        assert_eq!(rods[1].1[1], 0.0, "piston pin on the x axis");
    }
}

#[test]
fn spring_throw_scene_joins_the_two_masses_by_the_spring() {
    let a = find("spring-throw").unwrap();
    let p = a.defaults();
    let o = run(a, &p, 51);
    for i in 0..o.table.rows() {
        let row = Row::new(&o.table, i);
        let shapes = a.scene(&p, row);
        let spring = shapes
            .iter()
            .find_map(|s| match s {
                Shape::Spring { a, b, .. } => Some((*a, *b)),
                _ => None,
            })
            .unwrap();
        assert_eq!(spring.0, [row.get("x1"), row.get("y1")]);
        assert_eq!(spring.1, [row.get("x2"), row.get("y2")]);
    }
    // The trajectory plot reads the step table; the heights plot of stacked-balls reads the
    // motion table; both kinds resolve.
    assert!(a.plots().iter().all(|s| s.source == Source::Table));
}

#[test]
fn overlay_keeps_every_run_and_names_it() {
    let a = find("whirling-mass").unwrap();
    let runs: Vec<(String, view::Plot)> = ["R0=0.1", "R0=0.8"]
        .iter()
        .map(|ic| {
            let p = params_from_text(a, [*ic]).unwrap();
            let o = run(a, &p, 51);
            (ic.to_string(), view::plots(a, &p, &o).remove(1))
        })
        .collect();
    let merged = view::Plot::overlay(&runs).unwrap();
    assert_eq!(merged.series.len(), 2 * runs[0].1.series.len());
    assert!(merged.series.iter().any(|s| s.label.ends_with("(R0=0.8)")));
}
