//! Events are located exactly (adaptive) or the spreadsheet way (fixed step).

mod common;
use common::*;
use dynlab_core::{Direction, Event, FnSystem, Method, Options, Status, solve};

const G: f64 = 9.81;

fn falling_ball() -> impl dynlab_core::System {
    FnSystem::new(2, |_t, y: &[f64], dy: &mut [f64]| {
        dy[0] = y[1];
        dy[1] = -G;
    })
    .second_order(false)
}

#[test]
fn a_dropped_ball_hits_the_ground_at_sqrt_2h_over_g() {
    for m in [Method::Bs23, Method::Dopri5, Method::Dop853] {
        for h in [1.0, 2.0, 20.0] {
            let ground = Event::stop("ground", Direction::Falling, |_t, y: &[f64]| y[0]);
            let opts = Options::method(m).with_tol(1e-8, 1e-8);
            let s = solve(&falling_ball(), (0.0, 100.0), [h, 0.0], &opts, &[ground]).unwrap();
            let exact = (2.0 * h / G).sqrt();
            assert_eq!(s.status, Status::Stopped(0));
            assert!(
                (s.t_end() - exact).abs() <= 1e-10 * exact,
                "{m} H = {h}: {} vs {exact}",
                s.t_end()
            );
            assert_eq!(s.events.len(), 1);
            assert!(
                s.final_state()[0].abs() < 1e-9,
                "{m}: height at impact {}",
                s.final_state()[0]
            );
            assert!((s.final_state()[1] + G * exact).abs() < 1e-9);
        }
    }
}

#[test]
fn events_are_located_to_near_machine_precision_on_the_interpolant() {
    // y = exp(sin t) crosses 2 at t = asin(ln 2) and π − asin(ln 2).
    let level = Event::record("two", Direction::Either, |_t, y: &[f64]| y[0] - 2.0);
    let up = Event::record("up", Direction::Rising, |_t, y: &[f64]| y[0] - 2.0);
    let opts = Options::method(Method::Dop853).with_tol(1e-13, 1e-13);
    let s = solve(&exp_sin(), (0.0, 3.0), [1.0], &opts, &[level, up]).unwrap();
    let t1 = 2f64.ln().asin();
    let t2 = std::f64::consts::PI - t1;
    let both: Vec<f64> = s.events_of(0).map(|e| e.t).collect();
    let rising: Vec<f64> = s.events_of(1).map(|e| e.t).collect();
    assert_eq!(both.len(), 2);
    assert!(
        (both[0] - t1).abs() < 1e-12 && (both[1] - t2).abs() < 1e-12,
        "{both:?}"
    );
    assert_eq!(rising.len(), 1);
    assert!((rising[0] - t1).abs() < 1e-12);
    assert_eq!(s.status, Status::Finished);
}

#[test]
fn every_zero_of_a_sine_is_recorded() {
    // q = cos t: q' = −sin t has zeros at kπ; the falling ones of q at π/2 + 2kπ.
    let falling = Event::record("q falls through 0", Direction::Falling, |_t, y: &[f64]| {
        y[0]
    });
    let opts = Options::method(Method::Dopri5).with_tol(1e-10, 1e-10);
    let s = solve(&oscillator(), (0.0, 30.0), [1.0, 0.0], &opts, &[falling]).unwrap();
    let ts: Vec<f64> = s.events.iter().map(|e| e.t).collect();
    let want: Vec<f64> = (0..5)
        .map(|k| std::f64::consts::FRAC_PI_2 + 2.0 * std::f64::consts::PI * k as f64)
        .collect();
    assert_eq!(ts.len(), want.len(), "{ts:?}");
    for (a, b) in ts.iter().zip(&want) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
}

/// The spreadsheet recurrence, written as a student writes it in Excel: one row per step.
fn spreadsheet_euler(h0: f64, dt: f64) -> Vec<(f64, f64, f64)> {
    let mut rows = vec![(0.0, h0, 0.0)];
    for k in 1..=2000 {
        let (_, y, v) = rows[k - 1];
        rows.push((k as f64 * dt, y + dt * v, v + dt * -G));
    }
    rows
}

#[test]
fn fixed_step_events_interpolate_linearly_between_step_points() {
    let (h0, dt) = (2.0, 0.01);
    let rows = spreadsheet_euler(h0, dt);
    let k = rows.iter().position(|r| r.1 <= 0.0).unwrap();
    let (a, b) = (rows[k - 1], rows[k]);
    let t_sheet = a.0 + dt * a.1 / (a.1 - b.1);
    let ground = Event::stop("ground", Direction::Falling, |_t, y: &[f64]| y[0]);
    let opts = Options::method(Method::Euler).with_dt(dt);
    let s = solve(&falling_ball(), (0.0, 10.0), [h0, 0.0], &opts, &[ground]).unwrap();
    assert!(
        (s.t_end() - t_sheet).abs() < 1e-12,
        "{} vs {t_sheet}",
        s.t_end()
    );
    // Every step point is the spreadsheet's row.
    for (i, (t, y)) in s.steps().take(k).enumerate() {
        let r = rows[i];
        assert!(
            (t - r.0).abs() < 1e-12 && (y[0] - r.1).abs() < 1e-12 && (y[1] - r.2).abs() < 1e-12
        );
    }
    // The speed at impact is interpolated linearly too.
    let s_frac = (t_sheet - a.0) / dt;
    assert!((s.final_state()[1] - (a.2 + s_frac * (b.2 - a.2))).abs() < 1e-12);
}

#[test]
fn an_event_at_the_start_is_not_a_crossing() {
    // y starts at 0 going up: the falling event must not fire at t = 0.
    let ev = Event::record("zero", Direction::Either, |_t, y: &[f64]| y[0]);
    let sys = FnSystem::new(1, |_t, _y: &[f64], dy: &mut [f64]| dy[0] = 1.0);
    let s = solve(&sys, (0.0, 1.0), [0.0], &Options::default(), &[ev]).unwrap();
    assert!(s.events.is_empty());
}
