//! The pages in a real browser: headless Chromium driven over WebDriver (thirtyfour), the
//! server in-process on a free port. Every number the page shows is compared with the
//! library's own run (`report::human` of `Activity::run`), the canvas is read back pixel
//! by pixel, and a screenshot of every page lands in `target/screenshots/`.
//!
//! Needs Debian's `chromium` and `chromium-driver` (`.ci/run` installs them); without
//! them this test fails and says so, rather than passing without having looked.

use dynlab_activities::{Activity, Numerics, all, find, params_from_text, report};
use dynlab_core::Method;
use serde_json::json;
use std::time::{Duration, Instant};
use thirtyfour::prelude::*;

mod common;
use common::*;

/// The results table as the page shows it: key → text.
async fn shown_results(driver: &WebDriver) -> Vec<(String, String)> {
    let v = js(
        driver,
        "return [...document.querySelectorAll('#results tr[data-key]')].map(r => [r.dataset.key, r.querySelector('td.value').textContent]);",
        vec![],
    )
    .await;
    serde_json::from_value(v).expect("rows")
}

/// The results the library computes for these parameters, formatted as the CLI prints.
fn expected(act: &dyn Activity, set: &[&str], numerics: &Numerics) -> Vec<(String, String)> {
    let p = params_from_text(act, set.iter().copied()).expect("params");
    let outcome = act.run(&p, numerics).expect("run");
    act.results()
        .iter()
        .map(|r| {
            let v = outcome.get(r.key).expect("every result");
            (r.key.to_string(), report::human(v))
        })
        .collect()
}

fn sampled(act: &dyn Activity, method: Method, dt: Option<f64>) -> Numerics {
    Numerics {
        method,
        dt,
        samples: Some(dynlab_web::default_samples(act)),
        ..Numerics::default()
    }
}

/// For each canvas matching arguments[0]: [labels written, labels that cover another label
/// or a mass, or have their centre nearer another mass's centre than their own's], from what `dyn.scene.render`
/// left on the canvas (masses as circles [cx, cy, r], labels as [x, y, w, h, their mass]).
const LABELS: &str = "return [...document.querySelectorAll(arguments[0])].map(c => {
    const { masses, labels } = c.dynDrawn;
    const hit = (a, b) => a[0] < b[0] + b[2] && b[0] < a[0] + a[2]
                       && a[1] < b[1] + b[3] && b[1] < a[1] + a[3];
    const gap = (b, m) => Math.hypot(Math.max(b[0] - m[0], 0, m[0] - b[0] - b[2]),
                                     Math.max(b[1] - m[1], 0, m[1] - b[1] - b[3])) - m[2];
    const far = (b, m) => Math.hypot(b[0] + b[2] / 2 - m[0], b[1] + b[3] / 2 - m[1]);
    const bad = labels.filter((l, i) =>
        labels.some((o, j) => j !== i && hit(l, o))
        || masses.some((m, k) => gap(l, m) < 0 || (k !== l[4] && far(l, m) < far(l, masses[l[4]]))));
    return [labels.length, bad.length]; });";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pages_in_headless_chromium() {
    let t0 = Instant::now();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    tokio::spawn(dynlab_web::serve_on(listener));
    let (_guard, driver) = start_driver().await;

    // The index: seven cards, each with a drawn diagram.
    driver.goto(format!("{base}/")).await.expect("index");
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready'",
        "the index",
    )
    .await;
    let cards = driver
        .find_all(By::Css(".activity-card"))
        .await
        .expect("cards");
    assert_eq!(cards.len(), 7);
    let ids = js(
        &driver,
        "return [...document.querySelectorAll('.activity-card')].map(c => c.dataset.id);",
        vec![],
    )
    .await;
    let want: Vec<&str> = all().iter().map(|a| a.id()).collect();
    assert_eq!(ids, json!(want));
    for id in &want {
        let f = inked(&driver, &format!(".activity-card[data-id='{id}'] canvas")).await;
        assert!(f > 0.002, "{id}'s diagram is blank ({f})");
    }
    full_screenshot(&driver, "index").await;
    // Each labelled mass has its label, each label is read as its mass's.
    let labels = js(&driver, LABELS, vec![json!(".activity-card canvas")]).await;
    assert_eq!(
        labels,
        json!([[1, 0], [1, 0], [2, 0], [0, 0], [3, 0], [1, 0], [1, 0]]),
        "[labels, misplaced labels] per card"
    );
    no_errors(&driver, "/").await;

    // Every activity: the default run's numbers, every chart, the animation.
    for act in all() {
        let id = act.id();
        driver
            .goto(format!("{base}/activities/{id}"))
            .await
            .expect("page");
        wait_run(&driver, 0).await;
        // First the picture, so a failure below can be looked at.
        full_screenshot(&driver, id).await;
        assert_eq!(
            shown_results(&driver).await,
            expected(*act, &[], &sampled(*act, Method::Dop853, None)),
            "{id}: the page's numbers"
        );
        let charts = driver
            .find_all(By::Css("#charts .uplot"))
            .await
            .expect("charts");
        assert_eq!(charts.len(), act.plots().len(), "{id}: one chart per plot");
        // A method and tolerances to set where the library integrates, a note where not.
        let defaults = params_from_text(*act, std::iter::empty()).expect("defaults");
        let integrates = act
            .run(&defaults, &Numerics::default())
            .expect("run")
            .solution
            .is_some();
        let shown = js(
            &driver,
            "return ['in-method', 'in-atol', 'closed-form-note', 'in-samples']
               .map(id => document.getElementById(id).offsetParent !== null);",
            vec![],
        )
        .await;
        assert_eq!(
            shown,
            json!([integrates, integrates, !integrates, true]),
            "{id}: method, atol, the closed-form note, samples shown"
        );
        let f = inked(&driver, "#scene").await;
        // A few hundred pixels at least: small balls on a tall scene ink little.
        assert!(
            f > 5e-4 && f < 0.9,
            "{id}: the animation canvas draws ({f})"
        );
        // Every chart's canvas has ink too (axes and curves).
        let chart_ink = js(
            &driver,
            "return [...document.querySelectorAll('#charts .uplot canvas')].map(c => {
               const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
               let n = 0; for (let i = 3; i < d.length; i += 4) if (d[i] > 0) n++;
               return n; });",
            vec![],
        )
        .await;
        for n in chart_ink.as_array().expect("array") {
            assert!(
                n.as_u64().unwrap_or(0) > 500,
                "{id}: a blank chart {chart_ink}"
            );
        }
        // Every control has a label a screen reader can read.
        let unlabelled = js(
            &driver,
            "return [...document.querySelectorAll('input, select, button')].filter(e => !e.hidden && e.offsetParent !== null)
               .filter(e => !(e.labels && e.labels.length) && !e.getAttribute('aria-label') && !e.textContent.trim())
               .map(e => e.id || e.outerHTML.slice(0, 60));",
            vec![],
        )
        .await;
        assert_eq!(unlabelled, json!([]), "{id}: unlabelled controls");
        no_errors(&driver, id).await;
    }

    // Changing a parameter changes the results, to the library's numbers, and the URL.
    let pendulum = find("elastic-pendulum").expect("activity");
    driver
        .goto(format!("{base}/activities/elastic-pendulum"))
        .await
        .expect("page");
    wait_run(&driver, 0).await;
    let before = shown_results(&driver).await;
    // Typed with the keyboard, as a student would: select the field, type, press Enter.
    let n = runs(&driver).await;
    let k = driver.find(By::Id("in-k")).await.expect("in-k");
    k.clear().await.expect("clear");
    k.send_keys("12" + Key::Enter).await.expect("type");
    wait_run(&driver, n).await;
    let after = shown_results(&driver).await;
    assert_ne!(before, after);
    assert_eq!(
        after,
        expected(
            pendulum,
            &["k=12"],
            &sampled(pendulum, Method::Dop853, None)
        )
    );
    let url = driver.current_url().await.expect("url");
    assert_eq!(url.query(), Some("k=12"));

    // A bad value: the server's message next to the field, the field marked invalid.
    set_field(&driver, "in-k", "12 kg").await;
    wait_for(
        &driver,
        "document.body.dataset.state === 'error'",
        "the refusal",
    )
    .await;
    let err = driver.find(By::Id("err-k")).await.expect("err-k");
    let message = err.text().await.expect("text");
    assert!(message.contains("k") || !message.is_empty(), "{message}");
    assert!(!message.is_empty(), "an error next to k");
    let invalid = driver.find(By::Id("in-k")).await.expect("in-k");
    assert_eq!(
        invalid.attr("aria-invalid").await.expect("attr").as_deref(),
        Some("true")
    );
    no_errors(&driver, "a refused value").await;
    driver
        .screenshot(&screenshots().join("error.png"))
        .await
        .expect("screenshot");

    // A slider re-runs; the overlay keeps the previous run as a ghost column and series.
    set_field(&driver, "in-k", "10").await;
    let n = runs(&driver).await;
    wait_run(&driver, n.saturating_sub(1)).await;
    let n = runs(&driver).await;
    driver
        .find(By::Id("overlay"))
        .await
        .expect("overlay")
        .click()
        .await
        .expect("click");
    wait_run(&driver, n.saturating_sub(1)).await;
    let n = runs(&driver).await;
    js(
        &driver,
        "const s = document.getElementById('sl-m'); s.value = 0.5; s.dispatchEvent(new Event('input', {bubbles: true}));",
        vec![],
    )
    .await;
    wait_run(&driver, n).await;
    let timing = js(&driver, "return window.__timing;", vec![]).await;
    println!("slider change to redrawn page (after the debounce): {timing}");
    assert!(
        timing["total_ms"].as_f64().is_some_and(|t| t > 0.0),
        "{timing}"
    );
    let ghosts = js(
        &driver,
        "return document.querySelectorAll('#results thead th.ghost').length;",
        vec![],
    )
    .await;
    assert_eq!(ghosts, json!(1));
    // The slider writes its value into the field (the text the request and URL carry).
    let m = js(
        &driver,
        "return document.getElementById('in-m').value;",
        vec![],
    )
    .await;
    let m = m.as_str().expect("text").to_string();
    let mv: f64 = m.parse().expect("a number");
    assert!((mv - 0.5).abs() < 0.01, "slider gave m = {m}");
    assert_eq!(
        shown_results(&driver).await,
        expected(
            pendulum,
            &[&format!("m={m}")],
            &sampled(pendulum, Method::Dop853, None)
        )
    );
    let url = driver.current_url().await.expect("url");
    assert_eq!(url.query(), Some(format!("m={m}").as_str()));
    let series = js(&driver, "return document.querySelectorAll('#charts .plot[data-plot=R_t] .u-legend .u-series').length;", vec![]).await;
    assert!(
        series.as_u64().unwrap_or(0) >= 3,
        "R_t: the run's curve and the ghost's ({series})"
    );
    no_errors(&driver, "overlay").await;
    full_screenshot(&driver, "overlay").await;

    // Downloads: CSV (the server's table), JSON (the answer), a plot's PNG. The page's
    // download function is replaced by one that records what it was given.
    js(
        &driver,
        "window.__downloads = [];
         dyn.download = (blob, name) => blob.arrayBuffer().then(b => {
           const head = Array.from(new Uint8Array(b.slice(0, 8)));
           window.__downloads.push([name, b.byteLength, blob.type, head]); });",
        vec![],
    )
    .await;
    for sel in [
        "#dl-csv",
        "#dl-json",
        "#dl-xlsx",
        "figure[data-plot=R_t] button",
    ] {
        driver
            .find(By::Css(sel))
            .await
            .expect(sel)
            .click()
            .await
            .expect("click");
    }
    wait_for(&driver, "window.__downloads.length === 4", "four downloads").await;
    let downloads = js(
        &driver,
        "return window.__downloads.sort((a, b) => a[0] < b[0] ? -1 : 1);",
        vec![],
    )
    .await;
    let d = downloads.as_array().expect("array");
    assert_eq!(d[0][0], "elastic-pendulum-R_t.png");
    assert_eq!(
        d[0][3],
        json!([137, 80, 78, 71, 13, 10, 26, 10]),
        "a PNG signature"
    );
    assert_eq!(d[1][0], "elastic-pendulum.csv");
    assert_eq!(d[2][0], "elastic-pendulum.json");
    assert_eq!(d[3][0], "elastic-pendulum.xlsx");
    assert_eq!(
        d[3][3].as_array().map(|h| h[..4].to_vec()),
        Some(vec![json!(80), json!(75), json!(3), json!(4)]),
        "a zip (xlsx) signature"
    );
    for item in d {
        assert!(item[1].as_u64().unwrap_or(0) > 1000, "{item}");
    }

    // The player: pause, scrub to the first and the last frame (different pictures).
    let play = driver.find(By::Id("play")).await.expect("play");
    if play.attr("aria-pressed").await.expect("attr").as_deref() == Some("true") {
        play.click().await.expect("pause");
    }
    assert_eq!(
        play.attr("aria-pressed").await.expect("attr").as_deref(),
        Some("false")
    );
    let picture = "const c = document.getElementById('scene'); return c.toDataURL();";
    js(&driver, "const s = document.getElementById('scrub'); s.value = 0; s.dispatchEvent(new Event('input'));", vec![]).await;
    let first = js(&driver, picture, vec![]).await;
    js(&driver, "const s = document.getElementById('scrub'); s.value = s.max; s.dispatchEvent(new Event('input'));", vec![]).await;
    let last = js(&driver, picture, vec![]).await;
    assert_ne!(first, last, "scrubbing moves the apparatus");
    driver
        .find(By::Id("trail"))
        .await
        .expect("trail")
        .click()
        .await
        .expect("toggle");
    assert_ne!(
        js(&driver, picture, vec![]).await,
        last,
        "the trail toggles"
    );
    no_errors(&driver, "downloads and player").await;

    // A shared link with units and numerics reproduces its run exactly.
    driver
        .goto(format!(
            "{base}/activities/elastic-pendulum?k=12.5&m=300%20g&theta0=5%20deg&method=rk4&dt=2e-3"
        ))
        .await
        .expect("page");
    wait_run(&driver, 0).await;
    assert_eq!(
        shown_results(&driver).await,
        expected(
            pendulum,
            &["k=12.5", "m=300 g", "theta0=5 deg"],
            &sampled(pendulum, Method::Rk4, Some(2e-3))
        ),
        "the link's run"
    );
    let method = driver.find(By::Id("in-method")).await.expect("method");
    assert_eq!(method.value().await.expect("value").as_deref(), Some("rk4"));
    let url = driver.current_url().await.expect("url");
    assert_eq!(
        url.query(),
        Some("m=300+g&k=12.5&theta0=5+deg&method=rk4&dt=2e-3"),
        "the URL keeps the link's settings (in the table's order)"
    );
    no_errors(&driver, "a shared link").await;

    // The same link on a phone: one column, nothing wider than the screen.
    on_a_phone(&driver).await;
    driver
        .screenshot(&screenshots().join("phone.png"))
        .await
        .expect("screenshot");
    no_errors(&driver, "phone").await;

    driver.quit().await.expect("quit");
    assert!(
        t0.elapsed() < Duration::from_secs(120),
        "took {:?}",
        t0.elapsed()
    );
}
