//! The experiments' analyses on synthetic measurements made from known g and e.

use dynlab_activities::pendulum_g::elliptic_k;
use dynlab_analysis::measure::{Trial, pendulum, restitution, trials_from};
use dynlab_analysis::table::Table;
use std::f64::consts::PI;

mod common;
use common::Noise;

/// The exact period of an ideal pendulum, 4 √(L/g) K(sin(θ0/2)).
fn period(l: f64, g: f64, theta0: f64) -> f64 {
    4.0 * (l / g).sqrt() * elliptic_k((theta0 / 2.0).sin())
}

const G: f64 = 9.81;

fn trials(rng: &mut Noise, theta0: f64, sigma_l: f64, sigma_t: f64) -> Vec<Trial> {
    [2.0, 3.0, 4.0, 5.0, 6.0]
        .iter()
        .map(|&l| Trial {
            l: l + sigma_l * rng.normal(),
            sigma_l,
            t: period(l, G, theta0) + sigma_t * rng.normal(),
            sigma_t,
            theta0,
        })
        .collect()
}

#[test]
fn exact_periods_give_g_exactly_with_the_amplitude_correction() {
    let theta0 = 30f64.to_radians();
    let mut rng = Noise(1);
    let a = pendulum(&trials(&mut rng, theta0, 0.0, 0.0)).unwrap();
    for t in &a.trials {
        assert!((t.g_corrected - G).abs() < 1e-9, "{}", t.g_corrected);
        // Ignoring a 30° amplitude underestimates g by about 3.5 %: (2K/π)² − 1 ≈ 0.0349.
        let bias = 1.0 - t.g_small / G;
        assert!(
            (bias - (1.0 - (PI / (2.0 * elliptic_k((theta0 / 2.0).sin()))).powi(2))).abs() < 1e-9
        );
        assert!(bias > 0.03);
    }
    let r = a.regression.unwrap();
    assert!((r.g - G).abs() < 1e-9 && r.intercept.abs() < 1e-9);
}

#[test]
fn regression_g_is_within_one_percent_and_its_sigma_covers_the_truth() {
    let mut rng = Noise(42);
    let mut inside = 0;
    let reps = 400;
    for k in 0..reps {
        let a = pendulum(&trials(&mut rng, 10f64.to_radians(), 0.005, 0.01)).unwrap();
        let r = a.regression.unwrap();
        if k == 0 {
            assert!((r.g - G).abs() < 0.01 * G, "g = {} ± {}", r.g, r.sigma_g);
            let (mean, sigma) = a.weighted_mean.unwrap();
            assert!((mean - G).abs() < 4.0 * sigma);
        }
        if (r.g - G).abs() <= 2.0 * r.sigma_g {
            inside += 1;
        }
    }
    // Three degrees of freedom: ±2σ of a t-distribution covers about 86 %; the band
    // allows for that and for 400 repetitions' binomial scatter.
    let c = inside as f64 / reps as f64;
    assert!((0.80..=0.93).contains(&c), "coverage {c}");
}

#[test]
fn trials_read_from_a_table_in_feet_and_swing_counts() {
    let l = 15.0 * 0.3048;
    let t = period(l, G, 10f64.to_radians());
    let csv = format!(
        "# a 15 ft pendulum, 10 swings timed\nL [ft],sigma_L [in],N,total [s],sigma_total [s],theta0 [deg]\n15,0.5,10,{},0.1,10\n",
        10.0 * t
    );
    let table = Table::parse(&csv).unwrap();
    let trials = trials_from(&table).unwrap();
    assert!((trials[0].l - l).abs() < 1e-12);
    assert!((trials[0].sigma_l - 0.0127).abs() < 1e-12);
    assert!((trials[0].t - t).abs() < 1e-12 && (trials[0].sigma_t - 0.01).abs() < 1e-15);
    let a = pendulum(&trials).unwrap();
    assert!((a.trials[0].g_corrected - G).abs() < 1e-9);
    assert!(a.regression.is_none(), "one length gives no regression");
    // σ_g = g √((σ_L/L)² + (2σ_T/T)²), the pendulum-g activity's formula.
    let want = G * (0.0127 / l).hypot(2.0 * 0.01 / t);
    assert!((a.trials[0].sigma_g - want).abs() < 1e-9 * want);
}

#[test]
fn bad_tables_name_the_column_and_row() {
    let e = trials_from(&Table::parse("L [m],T [s]\n2,abc\n").unwrap()).unwrap_err();
    assert_eq!(e.field, "T");
    assert!(e.message.contains("row 1"), "{e}");
    let e = trials_from(&Table::parse("L [kg],T [s]\n2,3\n").unwrap()).unwrap_err();
    assert_eq!(e.field, "L");
    assert!(e.message.contains("kg"), "{e}");
    let e = trials_from(&Table::parse("length,T\n2,3\n").unwrap()).unwrap_err();
    assert!(e.message.contains("needs a column 'L'"), "{e}");
    let e = restitution(&Table::parse("h_drop,h_rebound\n1,1.2\n").unwrap()).unwrap_err();
    assert_eq!(e.field, "h_rebound");
}

#[test]
fn broken_csv_files_say_which_line_of_the_file() {
    let refusal = |text: &str| Table::parse(text).unwrap_err().to_string();
    // Line numbers are the file's, comments and blank lines counted.
    let e = refusal("# trials of 12 May\nL [m],T [s]\n\n1,2\n3\n");
    assert!(
        e.contains("line 5: 1 value, but the header names 2 columns (L [m], T [s])"),
        "{e}"
    );
    let e = refusal("L [m],T [s]\n1,2,3\n");
    assert!(e.contains("line 2: 3 values"), "{e}");
    assert!(refusal("").contains("the file is empty"));
    assert!(refusal("# only a comment\n\n").contains("the file is empty"));
    assert!(refusal("L [m],T [s]\n").contains("header but no rows"));
    // A quoted cell may hold a comma: it is one value.
    let t = Table::parse("name,T [s]\n\"ball, red\",2\n").unwrap();
    assert_eq!(t.column("name").unwrap().cells, ["ball, red"]);
}

#[test]
fn restitution_from_repeated_and_single_drops() {
    let mut rng = Noise(9);
    let mut csv = String::from("ball,h_drop [cm],h_rebound [cm],sigma_h [cm]\n");
    for _ in 0..20 {
        // e = 0.8: the rebound is 64 % of the drop, read to ±1 cm.
        csv += &format!("basketball,100,{},1\n", 64.0 + rng.normal());
    }
    csv += "tennis,100,49,1\n";
    let balls = restitution(&Table::parse(&csv).unwrap()).unwrap();
    assert_eq!(balls.len(), 2);
    let b = &balls[0];
    assert_eq!(b.drops.len(), 20);
    assert!(
        (b.e - 0.8).abs() < 3.0 * b.sigma.unwrap(),
        "{} ± {:?}",
        b.e,
        b.sigma
    );
    // A single drop: σ_e = (e/2) √((σ/h_r)² + (σ/h_d)²).
    let t = &balls[1];
    assert!((t.e - 0.7).abs() < 1e-12);
    let want = 0.35 * (1.0f64 / 49.0).hypot(1.0 / 100.0);
    assert!((t.sigma.unwrap() - want).abs() < 1e-12);
}

#[test]
fn a_table_without_amplitudes_is_analysed_in_the_small_angle_limit() {
    // No theta0 column: g = 4π² L / T² for each trial, exactly (the limit θ0 → 0).
    let text = "L [m],T [s],sigma_T [s]\n2.0,2.84,0.01\n4.0,4.02,0.01\n";
    let table = Table::parse(text).unwrap();
    let trials = trials_from(&table).unwrap();
    let a = pendulum(&trials).unwrap();
    for (t, (l, period)) in a.trials.iter().zip([(2.0, 2.84), (4.0, 4.02)]) {
        let g = 4.0 * PI * PI * l / (period * period);
        assert!(
            (t.g_corrected - g).abs() < 1e-9 * g,
            "{} vs {g}",
            t.g_corrected
        );
        assert!((t.g_small - g).abs() < 1e-9 * g);
        assert!(t.sigma_g > 0.0);
    }
}

/// Issue 18, item 5: uncertainties far from 1 made the weighted mean 0/0 (printed as
/// `g: null` with `sigma_g: 0`); periods so short that T² underflows gave g = inf from
/// the regression; a tiny rebound gave σ_e = inf.
#[test]
fn extreme_but_finite_inputs_give_finite_answers_or_a_refusal() {
    for sigma in ["1e-160", "1e300"] {
        let text = format!("L [m],T [s],sigma_L [m]\n1,2,{sigma}\n2,2.84,{sigma}\n");
        let a = pendulum(&trials_from(&Table::parse(&text).unwrap()).unwrap());
        match a {
            Ok(a) => {
                let (g, s) = a.weighted_mean.unwrap();
                assert!(
                    g.is_finite() && s.is_finite() && s > 0.0,
                    "{sigma}: {g} ± {s}"
                );
                assert!((9.8..10.1).contains(&g), "{sigma}: {g}");
            }
            Err(e) => assert_eq!(e.field, "sigma", "{sigma}: {e}"),
        }
    }
    let text = "L [m],T [s]\n1,1e-150\n2,1e-150\n3,1e-150\n";
    let e = pendulum(&trials_from(&Table::parse(text).unwrap()).unwrap()).unwrap_err();
    assert_eq!(e.field, "T");
    assert!(e.message.contains("slope"), "{e}");

    let text = "h_drop [m],h_rebound [m],sigma_h [m]\n1,1e-320,1\n";
    let b = restitution(&Table::parse(text).unwrap()).unwrap();
    assert!(b[0].sigma.is_some_and(f64::is_finite), "{b:?}");
    let text = "h_drop [m],h_rebound [m],sigma_h [m]\n1,1e-320,1e300\n";
    let e = restitution(&Table::parse(text).unwrap()).unwrap_err();
    assert_eq!(e.field, "sigma_h");
}

#[test]
fn the_weighted_mean_is_the_inverse_variance_mean() {
    let text = "L [m],T [s],sigma_T [s]\n2.0,2.84,0.01\n4.0,4.02,0.02\n";
    let a = pendulum(&trials_from(&Table::parse(text).unwrap()).unwrap()).unwrap();
    let w: Vec<f64> = a.trials.iter().map(|t| 1.0 / t.sigma_g.powi(2)).collect();
    let mean = a
        .trials
        .iter()
        .zip(&w)
        .map(|(t, w)| t.g_corrected * w)
        .sum::<f64>()
        / w.iter().sum::<f64>();
    let (g, s) = a.weighted_mean.unwrap();
    assert!((g - mean).abs() < 1e-12 * mean);
    assert!((s - 1.0 / w.iter().sum::<f64>().sqrt()).abs() < 1e-12 * s);
}
