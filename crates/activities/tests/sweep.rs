//! What-if sweeps: the grid, its optimum against a search of our own, determinism.

use dynlab_activities::sweep::{self, Axis, Goal, Plan};
use dynlab_activities::{Activity, Numerics, Params, find, params_from_text};

fn plan(a: &dyn Activity, vary: &[&str], result: &str) -> Plan {
    Plan {
        axes: vary.iter().map(|v| Axis::parse(a, v).unwrap()).collect(),
        result: result.into(),
        numerics: Numerics {
            rtol: 1e-10,
            atol: 1e-10,
            ..Numerics::default()
        },
    }
}

/// Our own search: the best value over a fine grid.
fn brute_force(
    a: &dyn Activity,
    base: &Params,
    vary: &[String],
    result: &str,
    goal: Goal,
) -> (Vec<f64>, f64) {
    let p = plan(
        a,
        &vary.iter().map(String::as_str).collect::<Vec<_>>(),
        result,
    );
    let grid = sweep::sweep(a, base, &p, &|| ()).unwrap();
    let i = grid.best(goal).unwrap();
    (grid.point(i), grid.values[i].unwrap())
}

/// The largest speed of the elastic pendulum over its first 2 s is least for an
/// undeformed length near 0.7 m: shorter rods start more stretched, longer ones start
/// compressed and fling the mass outwards.
#[test]
fn one_parameter_optimum_agrees_with_a_fine_grid() {
    let a = find("elastic-pendulum").unwrap();
    let base = params_from_text(a, ["t_end=2"]).unwrap();
    let p = plan(a, &["L0=0.2..1.2:21"], "max_speed");
    let grid = sweep::sweep(a, &base, &p, &|| ()).unwrap();
    assert_eq!(grid.values.len(), 21);
    let best = sweep::optimize(a, &base, &p, &grid, Goal::Minimize).unwrap();
    assert!(best.value <= best.start_value);
    assert!(
        best.point[0] > 0.6 && best.point[0] < 0.8,
        "{:?}",
        best.point
    );
    // A grid 1000 times finer over the bracket around the coarse optimum.
    let (lo, hi) = (best.start[0] - 0.05, best.start[0] + 0.05);
    let (x, v) = brute_force(
        a,
        &base,
        &[format!("L0={lo}..{hi}:5001")],
        "max_speed",
        Goal::Minimize,
    );
    assert!(
        best.value <= v + 1e-9 * v,
        "optimiser {} at {:?}, grid {v} at {x:?}",
        best.value,
        best.point
    );
    assert!(
        (best.point[0] - x[0]).abs() < 1e-4,
        "{:?} vs {x:?}",
        best.point
    );
}

/// On the edge of the box: the spring-throw apparatus goes farther the faster mass 2 is
/// thrown up, so the optimum is the top of the range.
#[test]
fn an_optimum_on_the_edge_of_the_range_stays_there() {
    let a = find("spring-throw").unwrap();
    let p = plan(a, &["vy2=5..25:11"], "distance");
    let grid = sweep::sweep(a, &a.defaults(), &p, &|| ()).unwrap();
    let best = sweep::optimize(a, &a.defaults(), &p, &grid, Goal::Maximize).unwrap();
    let (x, v) = brute_force(
        a,
        &a.defaults(),
        &["vy2=23..25:2001".into()],
        "distance",
        Goal::Maximize,
    );
    assert!(best.value >= v - 1e-9 * v, "{} vs {v} at {x:?}", best.value);
    assert!(best.point[0] <= 25.0);
}

#[test]
fn two_parameter_optimum_agrees_with_a_fine_grid() {
    let a = find("elastic-pendulum").unwrap();
    let base = params_from_text(a, ["t_end=2"]).unwrap();
    let p = plan(a, &["L0=0.4..1.0:7", "m=0.15..0.35:5"], "max_speed");
    let grid = sweep::sweep(a, &base, &p, &|| ()).unwrap();
    assert_eq!(grid.values.len(), 35);
    let best = sweep::optimize(a, &base, &p, &grid, Goal::Minimize).unwrap();
    let (s0, s1) = (best.point[0], best.point[1]);
    let (x, v) = brute_force(
        a,
        &base,
        &[
            format!("L0={}..{}:81", (s0 - 0.05).max(0.4), (s0 + 0.05).min(1.0)),
            format!("m={}..{}:81", (s1 - 0.02).max(0.15), (s1 + 0.02).min(0.35)),
        ],
        "max_speed",
        Goal::Minimize,
    );
    // The optimiser's point is at least as good as every point of a fine grid around it,
    // to the grid's resolution.
    assert!(
        best.value <= v + 1e-4 * v,
        "{} at {:?} vs {v} at {x:?}",
        best.value,
        best.point
    );
    let plot = sweep::plot(&grid, Some(&best));
    let map = plot.heatmap.as_ref().unwrap();
    assert_eq!((map.x.len(), map.y.len(), map.z.len()), (7, 5, 5));
    assert_eq!(plot.x_label, "L0 [m]");
    assert_eq!(map.z_label, "max_speed [m/s]");
}

#[test]
fn the_grid_is_the_same_whatever_the_thread_count() {
    let a = find("elastic-pendulum").unwrap();
    let p = plan(a, &["k=5..20:8", "m=0.1..0.5:5"], "max_speed");
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| sweep::sweep(a, &a.defaults(), &p, &|| ()).unwrap())
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one, two);
    // Point (i, j) is k = values0[i], m = values1[j]; check one against a direct run.
    let mut params = a.defaults();
    params.set_number("k", one.axes[0].values[3]).unwrap();
    params.set_number("m", one.axes[1].values[2]).unwrap();
    let direct = a.run(&params, &p.numerics).unwrap().number("max_speed");
    assert_eq!(one.values[3 + 8 * 2], direct);
}

#[test]
fn progress_counts_every_point() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let a = find("pendulum-g").unwrap();
    let p = plan(a, &["theta0=5deg..85deg:17"], "period_ratio");
    let count = AtomicUsize::new(0);
    let grid = sweep::sweep(a, &a.defaults(), &p, &|| {
        count.fetch_add(1, Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(count.into_inner(), 17);
    // Units as typed: 5° is the first point.
    assert!((grid.axes[0].values[0] - 5f64.to_radians()).abs() < 1e-15);
    // The period grows with the amplitude.
    let v: Vec<f64> = grid.values.iter().map(|v| v.unwrap()).collect();
    assert!(v.windows(2).all(|w| w[1] > w[0]));
}

#[test]
fn points_that_break_a_rule_are_reported_and_left_blank() {
    let a = find("slider-crank").unwrap();
    // l must exceed r = 0.05 m: the first two points (0.03, 0.05 m) are refused.
    let p = plan(a, &["l=0.03..0.13:6"], "max_torque");
    let grid = sweep::sweep(a, &a.defaults(), &p, &|| ()).unwrap();
    assert_eq!(grid.values[0], None);
    assert_eq!(grid.values[1], None);
    assert!(grid.values[2..].iter().all(|v| v.is_some()));
    assert_eq!(grid.failures.len(), 2);
    assert!(
        grid.failures[0].1.contains("longer than the crank"),
        "{:?}",
        grid.failures
    );
}

#[test]
fn bad_sweeps_are_refused_naming_the_field() {
    let a = find("spring-throw").unwrap();
    for (text, field, says) in [
        ("vy2=5..25", "vary", "NAME=FROM..TO:N"),
        ("vy=5..25:3", "vary", "did you mean"),
        ("vy2=5..25:1", "vary", "from 2"),
        ("vy2=5 kg..25:3", "vy2", "kg"),
    ] {
        let e = Axis::parse(a, text).unwrap_err();
        assert_eq!(e.field, field, "{text}: {e}");
        assert!(e.to_string().contains(says), "{text}: {e}");
    }
    let balls = find("stacked-balls").unwrap();
    assert_eq!(Axis::parse(balls, "m=1..2:3").unwrap_err().field, "m");
    let p = plan(a, &["vy2=5..25:3"], "distanse");
    let e = sweep::sweep(a, &a.defaults(), &p, &|| ()).unwrap_err();
    assert_eq!(e.field(), Some("result"));
}
