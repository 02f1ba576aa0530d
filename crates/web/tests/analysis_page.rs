//! The data-analysis page in headless Chromium, driven as a student would: the example
//! loads, a pendulum table is typed into the text area, the drop tests are chosen, a CSV
//! file is opened through the file input for a fit, a bad table is refused. Every number
//! read from the page is compared with `dynlab-analysis` run here on the same text, and
//! the text shown (g ± σ) with the command line's way of writing it; the links into
//! pendulum-g and stacked-balls are followed and their parameters run by the library.
//! Screenshots go to target/screenshots/analysis-*.png.
//!
//! Needs chromium and chromium-driver like tests/browser.rs.

mod common;
use common::*;

use dynlab_activities::{Numerics, find, params_from_text};
use dynlab_analysis::fit::{Model, fit};
use dynlab_analysis::measure::{pendulum, restitution, trials_from};
use dynlab_analysis::table::Table;
use serde_json::{Value, json};
use std::time::Duration;
use thirtyfour::prelude::*;

fn data(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A value with its standard error the way `dynlab analyze` prints it (crates/cli
/// analyze.rs `pm`): σ to two significant digits, the value to the same decimal place.
fn pm(v: f64, s: f64) -> String {
    let decimals = (1 - s.log10().floor() as i32).max(0) as usize;
    format!("{v:.decimals$} ± {s:.decimals$}")
}

/// The query of a link, decoded into the `NAME=VALUE` texts the activities read.
fn query(href: &str) -> Vec<String> {
    let q = href.split_once('?').map_or("", |(_, q)| q);
    q.split('&')
        .map(|kv| {
            let bytes = kv.replace('+', " ").into_bytes();
            let mut out = Vec::new();
            let mut i = 0;
            while i < bytes.len() {
                if bytes[i] == b'%' && i + 2 < bytes.len() {
                    let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).expect("ascii");
                    out.push(u8::from_str_radix(hex, 16).expect("hex"));
                    i += 3;
                } else {
                    out.push(bytes[i]);
                    i += 1;
                }
            }
            String::from_utf8(out).expect("utf-8")
        })
        .collect()
}

async fn analyses(driver: &WebDriver) -> u64 {
    js(
        driver,
        "return Number(document.body.dataset.analyses || 0);",
        vec![],
    )
    .await
    .as_u64()
    .unwrap_or(0)
}

/// Waits for an answer newer than `before`.
async fn wait_analysis(driver: &WebDriver, before: u64) {
    wait_for(
        driver,
        &format!(
            "Number(document.body.dataset.analyses || 0) > {before} && document.body.dataset.state === 'ready'"
        ),
        "an analysis",
    )
    .await;
}

/// The summary row `key`: its shown text, value and σ (data attributes, the JSON numbers).
async fn summary(driver: &WebDriver, key: &str) -> (String, f64, Option<f64>) {
    let v = js(
        driver,
        "const c = document.querySelector(`#summary tr[data-key='${arguments[0]}'] td.value`);
         return c && [c.textContent, c.dataset.value, c.dataset.sigma];",
        vec![json!(key)],
    )
    .await;
    let a = v
        .as_array()
        .unwrap_or_else(|| panic!("no summary row {key}"));
    let num = |x: &Value| x.as_str().and_then(|s| s.parse::<f64>().ok());
    (
        a[0].as_str().expect("text").to_string(),
        num(&a[1]).expect("value"),
        num(&a[2]),
    )
}

/// Types `text` into the table's text area (cleared first), as a paste would put it.
async fn type_table(driver: &WebDriver, text: &str) {
    let area = driver.find(By::Id("in-csv")).await.expect("text area");
    area.clear().await.expect("clear");
    area.send_keys(text).await.expect("type");
    let typed = js(
        driver,
        "return document.getElementById('in-csv').value;",
        vec![],
    )
    .await;
    assert_eq!(typed, json!(text), "the text area holds what was typed");
}

async fn href(driver: &WebDriver, selector: &str) -> String {
    js(
        driver,
        "const a = document.querySelector(arguments[0]); return a && a.getAttribute('href');",
        vec![json!(selector)],
    )
    .await
    .as_str()
    .unwrap_or_else(|| panic!("no link {selector}"))
    .to_string()
}

/// Opens an activity link and waits for its run; the shown results by key.
async fn open_activity(driver: &WebDriver, base: &str, href: &str) -> Value {
    driver.goto(format!("{base}{href}")).await.expect("page");
    wait_for(
        driver,
        "document.body.dataset.state === 'ready' && Number(document.body.dataset.runs) > 0",
        "the activity's run",
    )
    .await;
    no_errors(driver, href).await;
    js(
        driver,
        "return Object.fromEntries([...document.querySelectorAll('#results tr[data-key]')].map(r => [r.dataset.key, r.querySelector('td.value').textContent]));",
        vec![],
    )
    .await
}

async fn check_pendulum_example(driver: &WebDriver, base: &str) {
    let text = data("pendulum-trials.csv");
    let shown = js(
        driver,
        "return [document.getElementById('in-csv').value, document.getElementById('csv-note').textContent];",
        vec![],
    )
    .await;
    assert_eq!(
        shown[0],
        json!(text),
        "the page starts from data/pendulum-trials.csv"
    );
    let note = shown[1].as_str().expect("note");
    assert!(
        note.contains("synthetic"),
        "the example is said to be synthetic: {note}"
    );
    let lib = pendulum(&trials_from(&Table::parse(&text).expect("table")).expect("trials"))
        .expect("analysis");
    let r = lib.regression.expect("regression");
    let (t, v, s) = summary(driver, "g_regression").await;
    println!("example: g = {t} m/s² (library {} ± {})", r.g, r.sigma_g);
    assert_eq!((v, s), (r.g, Some(r.sigma_g)));
    assert_eq!(t, pm(r.g, r.sigma_g));
    let (t, v, s) = summary(driver, "g_mean").await;
    let (wg, ws) = lib.weighted_mean.expect("mean");
    assert_eq!((v, s), (wg, Some(ws)));
    assert_eq!(t, pm(wg, ws));
    // Per trial: the amplitude-corrected g ± σ of each row.
    let rows = js(
        driver,
        "return [...document.querySelectorAll('#rows tbody tr')].map(r => { const c = r.querySelector('td.value'); return [c.textContent, Number(c.dataset.value), Number(c.dataset.sigma)]; });",
        vec![],
    )
    .await;
    let rows = rows.as_array().expect("rows");
    assert_eq!(rows.len(), lib.trials.len());
    for (row, tr) in rows.iter().zip(&lib.trials) {
        assert_eq!(row[1].as_f64(), Some(tr.g_corrected));
        assert_eq!(row[2].as_f64(), Some(tr.sigma_g));
        assert_eq!(row[0], json!(pm(tr.g_corrected, tr.sigma_g)));
    }
    // The T0² plot has ink (points, bars and the line), and so do the residuals.
    for plot in ["t0sq_l", "residuals"] {
        let ink = inked(driver, &format!("figure[data-plot={plot}] canvas")).await;
        assert!(ink > 0.002, "{plot} is drawn ({ink})");
    }
    full_screenshot(driver, "analysis-pendulum-example").await;

    // The first trial's link: pendulum-g with its L, θ0, T and σs gives the same g.
    let link = href(driver, "#rows tbody tr[data-row='1'] a.to-activity").await;
    let set = query(&link);
    let act = find("pendulum-g").expect("pendulum-g");
    let params = params_from_text(act, set.iter().map(String::as_str)).expect("the link's values");
    let o = act.run(&params, &Numerics::default()).expect("run");
    assert_eq!(
        o.number("g_corrected"),
        Some(lib.trials[0].g_corrected),
        "{set:?}"
    );
    assert_eq!(o.number("sigma_g"), Some(lib.trials[0].sigma_g), "{set:?}");
    let measured = href(driver, "#to-pendulum-g").await;
    let results = open_activity(driver, base, &link).await;
    let g: f64 = results["g_corrected"]
        .as_str()
        .and_then(|s| s.parse().ok())
        .expect("g_corrected shown");
    assert!((g / lib.trials[0].g_corrected - 1.0).abs() < 1e-6, "{g}");
    // The measured-g link sets the activity's g to the line's.
    let set = query(&measured);
    assert!(
        set.iter().any(|s| s == &format!("g={} m/s^2", r.g)),
        "{set:?}"
    );
    let params = params_from_text(act, set.iter().map(String::as_str)).expect("values");
    assert_eq!(params.num("g"), r.g);
}

async fn check_typed_pendulum(driver: &WebDriver) {
    // A class's table typed in: periods timed directly, lengths in cm, 8° releases.
    let text = "# our class, room 12\nL [cm],sigma_L [cm],T [s],sigma_T [s],theta0 [deg]\n\
                60,0.3,1.558,0.01,8\n90,0.3,1.907,0.01,8\n120,0.3,2.203,0.01,8\n150,0.3,2.461,0.01,8\n";
    let before = analyses(driver).await;
    type_table(driver, text).await;
    click(driver, "analyse").await;
    wait_analysis(driver, before).await;
    let lib = pendulum(&trials_from(&Table::parse(text).expect("table")).expect("trials"))
        .expect("analysis");
    let r = lib.regression.expect("four lengths");
    let (t, v, s) = summary(driver, "g_regression").await;
    println!("typed: g = {t} m/s² from the line");
    assert_eq!((v, s), (r.g, Some(r.sigma_g)));
    assert_eq!(t, pm(r.g, r.sigma_g));
    let (t, v, _) = summary(driver, "slope").await;
    assert_eq!(v, r.slope);
    assert_eq!(t, pm(r.slope, r.sigma_slope));
    let headers = js(
        driver,
        "return [...document.querySelectorAll('#rows thead th')].map(h => h.textContent);",
        vec![],
    )
    .await;
    assert!(
        !headers.as_array().expect("headers").contains(&json!("N")),
        "periods timed directly have no N column: {headers}"
    );
    full_screenshot(driver, "analysis-pendulum-typed").await;

    // A bad cell is refused naming its column and row; the text area is marked.
    let before = analyses(driver).await;
    type_table(
        driver,
        "L [cm],T [s],theta0 [deg]\n60,1.558,8\n9O,1.907,8\n",
    )
    .await;
    click(driver, "analyse").await;
    wait_for(
        driver,
        "document.body.dataset.state === 'error'",
        "the refusal",
    )
    .await;
    let shown = js(
        driver,
        "return [document.getElementById('error').textContent, document.getElementById('error').hidden, document.getElementById('in-csv').getAttribute('aria-invalid')];",
        vec![],
    )
    .await;
    assert_eq!(shown[1], json!(false));
    assert_eq!(shown[2], json!("true"));
    let message = shown[0].as_str().expect("message");
    assert!(
        message.starts_with("L: row 2: '9O' is not a number"),
        "{message}"
    );
    assert_eq!(
        analyses(driver).await,
        before,
        "a refusal is not an analysis"
    );
    full_screenshot(driver, "analysis-refused").await;
}

async fn check_drops(driver: &WebDriver, base: &str) {
    let before = analyses(driver).await;
    click(driver, "kind-drops").await;
    wait_analysis(driver, before).await;
    let text = data("drops.csv");
    let area = js(
        driver,
        "return document.getElementById('in-csv').value;",
        vec![],
    )
    .await;
    assert_eq!(
        area,
        json!(text),
        "the drop tests start from data/drops.csv"
    );
    let lib = restitution(&Table::parse(&text).expect("table")).expect("analysis");
    for (i, b) in lib.iter().enumerate() {
        let (t, v, s) = summary(driver, &format!("e_{}", i + 1)).await;
        let sigma = b.sigma.expect("five drops each");
        println!("{}: e = {t}", b.ball);
        assert_eq!((v, s), (b.e, Some(sigma)));
        assert_eq!(t, pm(b.e, sigma));
    }
    let set = js(
        driver,
        "return document.getElementById('set-text').textContent;",
        vec![],
    )
    .await;
    let list: Vec<String> = lib.iter().map(|b| format!("{:.3}", b.e)).collect();
    assert_eq!(set, json!(format!("--set e={}", list.join(","))));
    let ink = inked(driver, "figure[data-plot=e_balls] canvas").await;
    assert!(ink > 0.001, "the e plot is drawn ({ink})");
    full_screenshot(driver, "analysis-drops").await;
    // stacked-balls with the measured e: the library's run of the link's values.
    let link = href(driver, "#to-stacked-balls").await;
    let set = query(&link);
    let act = find("stacked-balls").expect("stacked-balls");
    let params = params_from_text(act, set.iter().map(String::as_str)).expect("values");
    let want: Vec<f64> = list.iter().map(|s| s.parse().expect("e")).collect();
    assert_eq!(params.list("e"), want.as_slice());
    let o = act.run(&params, &Numerics::default()).expect("run");
    let results = open_activity(driver, base, &link).await;
    let top: f64 = results["top_speed"]
        .as_str()
        .and_then(|s| s.parse().ok())
        .expect("top_speed shown");
    let lib_top = o.number("top_speed").expect("top_speed");
    println!("stacked-balls with the measured e: top speed {top} m/s (library {lib_top})");
    assert!((top / lib_top - 1.0).abs() < 1e-6);
}

async fn check_fit_file(driver: &WebDriver) {
    let before = analyses(driver).await;
    click(driver, "kind-fit").await;
    wait_analysis(driver, before).await;
    // The example: the swing, a damped sinusoid.
    let (t, v, s) = summary(driver, "omega").await;
    println!("swing example: ω = {t} rad/s");
    assert!((v - 2.8).abs() < 2.0 * s.expect("σ"), "ω {v}");
    // A falling ball read off a video: y = 2 m − 4.9 m/s² t² plus a fixed ±2 mm jitter.
    let mut text = String::from("t [s],y [m]\n");
    let (mut ts, mut ys) = (Vec::new(), Vec::new());
    for k in 0..20 {
        let t = k as f64 / 30.0;
        let jitter = 0.002 * ((k * 7919 % 13) as f64 / 6.0 - 1.0);
        let y = 2.0 - 4.9 * t * t + jitter;
        text.push_str(&format!("{t:.4},{y:.5}\n"));
        ts.push(format!("{t:.4}").parse::<f64>().expect("t"));
        ys.push(format!("{y:.5}").parse::<f64>().expect("y"));
    }
    let path = std::env::temp_dir().join(format!("dynlab-fall-{}.csv", std::process::id()));
    std::fs::write(&path, &text).expect("write the CSV");
    js(
        driver,
        "document.getElementById('fit-model').value = 'poly2';",
        vec![],
    )
    .await;
    let before = analyses(driver).await;
    driver
        .find(By::Id("in-file"))
        .await
        .expect("file input")
        .send_keys(path.to_str().expect("utf-8 path"))
        .await
        .expect("open the file");
    wait_analysis(driver, before).await;
    let _ = std::fs::remove_file(&path);
    let page = js(
        driver,
        "return [document.getElementById('in-csv').value, document.getElementById('csv-note').textContent, document.getElementById('fit-x').value, document.getElementById('fit-y').value];",
        vec![],
    )
    .await;
    assert_eq!(page[0], json!(text), "the file's text is in the text area");
    assert!(
        page[1].as_str().is_some_and(|n| n.contains("dynlab-fall")),
        "{page}"
    );
    assert_eq!((page[2].clone(), page[3].clone()), (json!("t"), json!("y")));
    let lib = fit(Model::Poly(2), &ts, &ys).expect("fit");
    for p in &lib.params {
        let (t, v, s) = summary(driver, &p.name).await;
        assert_eq!((v, s), (p.value, Some(p.sigma)), "{}", p.name);
        assert_eq!(t, pm(p.value, p.sigma), "{}", p.name);
    }
    let c2 = lib.value("c2").expect("c2");
    println!(
        "fall: c2 = {c2} m/s² (g/2 = 4.9), so g = {} m/s²",
        -2.0 * c2
    );
    assert!((c2 + 4.9).abs() < 3.0 * lib.sigma("c2").expect("σ"));
    let units = js(
        driver,
        "return document.querySelector(`#summary tr[data-key='c2'] .unit-cell`).textContent;",
        vec![],
    )
    .await;
    assert_eq!(units, json!("m/s^2"));
    for plot in ["fit", "residuals"] {
        let ink = inked(driver, &format!("figure[data-plot={plot}] canvas")).await;
        assert!(ink > 0.001, "{plot} is drawn ({ink})");
    }
    full_screenshot(driver, "analysis-fit-file").await;
}

/// An activity's model fitted to a measured swing: g estimated from θ(t) of a pendulum
/// of L = 1.5 m that swings with g = 9.70 m/s² (the activity's own motion, in degrees).
async fn check_activity_fit(driver: &WebDriver) {
    let a = dynlab_activities::find("pendulum-g").expect("pendulum-g");
    let truth = dynlab_activities::params_from_text(a, ["L=1.5", "g=9.70", "theta0=12deg"])
        .expect("params");
    let out = a
        .run(
            &truth,
            &dynlab_activities::Numerics {
                samples: Some(41),
                ..Default::default()
            },
        )
        .expect("run");
    let m = out.motion();
    let (t, theta) = (
        &m.column("t").expect("t").values,
        &m.column("theta").expect("θ").values,
    );
    let end = t[t.len() - 1] * 0.9;
    let mut text = String::from("t [s],theta [deg]\n");
    for (t, y) in t.iter().zip(theta).filter(|(t, _)| **t <= end) {
        text.push_str(&format!("{t},{}\n", y.to_degrees()));
    }
    type_table(driver, &text).await;
    js(
        driver,
        "document.getElementById('fit-model').value = 'activity';
         document.getElementById('fit-params').value = 'L = 150 cm, theta0 = 12 deg';
         document.getElementById('fit-estimate').value = 'g';",
        vec![],
    )
    .await;
    let before = analyses(driver).await;
    click(driver, "analyse").await;
    wait_analysis(driver, before).await;
    let (shown, g, sigma) = summary(driver, "g").await;
    println!("activity fit: g = {shown} m/s²");
    assert!((g - 9.70).abs() < 1e-6, "g = {g}");
    assert!(sigma.is_some());
    let hidden = js(
        driver,
        "return document.getElementById('fit-activity-set').hidden;",
        vec![],
    )
    .await;
    assert_eq!(hidden, json!(false));
    full_screenshot(driver, "analysis-activity-fit").await;
}

async fn check_phone_width(driver: &WebDriver) {
    driver
        .set_window_rect(0, 0, 390, 844)
        .await
        .expect("resize");
    tokio::time::sleep(Duration::from_millis(400)).await;
    let overflow = js(
        driver,
        "return document.documentElement.scrollWidth - document.documentElement.clientWidth;",
        vec![],
    )
    .await;
    driver
        .screenshot(&screenshots().join("analysis-phone.png"))
        .await
        .expect("screenshot");
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("resize");
    assert!(
        overflow.as_i64().unwrap_or(1) <= 0,
        "/analysis is wider than a phone by {overflow} px"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn analysis_page_matches_the_library() {
    let base = serve().await;
    let (_guard, driver) = start_driver().await;

    // The index and the video page link here.
    for page in ["/", "/video"] {
        driver.goto(format!("{base}{page}")).await.expect("page");
        assert_eq!(href(&driver, "#analysis-link").await, "/analysis", "{page}");
    }

    driver.goto(format!("{base}/analysis")).await.expect("page");
    wait_analysis(&driver, 0).await;
    check_pendulum_example(&driver, &base).await;

    driver.goto(format!("{base}/analysis")).await.expect("page");
    wait_analysis(&driver, 0).await;
    check_typed_pendulum(&driver).await;
    no_errors(&driver, "/analysis (pendulum)").await;

    driver.goto(format!("{base}/analysis")).await.expect("page");
    wait_analysis(&driver, 0).await;
    check_drops(&driver, &base).await;

    driver
        .goto(format!("{base}/analysis?kind=fit"))
        .await
        .expect("page");
    wait_analysis(&driver, 0).await;
    let kind = js(&driver, "return document.body.dataset.kind;", vec![]).await;
    assert_eq!(kind, json!("fit"), "?kind=fit opens the fit");
    // Back to pendulum then fit again through the radio buttons, as a student would.
    let before = analyses(&driver).await;
    click(&driver, "kind-pendulum").await;
    wait_analysis(&driver, before).await;
    check_fit_file(&driver).await;
    check_activity_fit(&driver).await;
    check_phone_width(&driver).await;
    no_errors(&driver, "/analysis (fit)").await;
}
