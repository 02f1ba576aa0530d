//! The self-study worksheet page in headless Chromium (the harness of browser.rs): the
//! team's numbers in the form and in the run, a wrong answer, a unit mistake diagnosed,
//! an unreadable answer that costs nothing, a right one with its key, the progress kept
//! over a reload, and "new numbers". Every expected verdict and number comes from the
//! library (`check_answer`, `Activity::run`), never typed here. Screenshots at desktop
//! and phone widths land in `target/screenshots/`.

use dynlab_activities::{Numerics, find, params_from_text, report};
use dynlab_worksheet::{History, KeyAnswer, Status, Worksheet, check_answer};
use serde_json::json;
use std::f64::consts::PI;
use std::time::Duration;
use thirtyfour::prelude::*;

mod common;
use common::*;

fn sheet(name: &str) -> Worksheet {
    let path = format!(
        "{}/../../worksheets/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    Worksheet::load(&std::fs::read_to_string(path).expect("file")).expect("loads")
}

/// Types `text` into the answer box of `q` and presses its button; waits for the verdict.
async fn answer(driver: &WebDriver, q: &str, text: &str) -> (String, String) {
    let before = verdict(driver, q).await.1;
    let input = driver
        .find(By::Id(format!("ans-{q}")))
        .await
        .expect("answer box");
    input.clear().await.expect("clear");
    input.send_keys(text).await.expect("type");
    click(driver, &format!("check-{q}")).await;
    wait_for(
        driver,
        &format!(
            "(() => {{ const v = document.getElementById('verdict-{q}');
                return v.dataset.status && !v.classList.contains('checking')
                  && v.textContent !== {}; }})()",
            json!(before)
        ),
        "the verdict",
    )
    .await;
    verdict(driver, q).await
}

/// The status and the words of `q`'s verdict as shown.
async fn verdict(driver: &WebDriver, q: &str) -> (String, String) {
    let v = js(
        driver,
        "const v = document.getElementById('verdict-' + arguments[0]);
         return [v.dataset.status || '', v.textContent];",
        vec![json!(q)],
    )
    .await;
    (
        v[0].as_str().unwrap_or("").to_string(),
        v[1].as_str().unwrap_or("").to_string(),
    )
}

async fn wait_sheet(driver: &WebDriver) {
    wait_for(
        driver,
        "document.body.dataset.sheet === 'ready' && document.body.dataset.state === 'ready'",
        "the worksheet and the run",
    )
    .await;
}

/// The results table: key → text.
async fn shown_results(driver: &WebDriver) -> Vec<(String, String)> {
    let v = js(
        driver,
        "return [...document.querySelectorAll('#results tr[data-key]')].map(r => [r.dataset.key, r.querySelector('td.value').textContent]);",
        vec![],
    )
    .await;
    serde_json::from_value(v).expect("rows")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn worksheet_page_in_headless_chromium() {
    let base = serve().await;
    let (_guard, driver) = start_driver().await;
    let ws = sheet("ballistic-pendulum");
    let seed = 3;
    let key = ws.key(seed).expect("key");
    let variant = ws.variant(seed);

    driver
        .goto(format!(
            "{base}/activities/ballistic-pendulum/worksheet?seed={seed}"
        ))
        .await
        .expect("page");
    wait_sheet(&driver).await;
    // Nothing of a previous test run.
    js(&driver, "localStorage.clear();", vec![]).await;

    // The team's numbers, in their shown units, in the form and in the run.
    for g in &variant.given {
        let v = js(
            &driver,
            "return document.getElementById('in-' + arguments[0]).value;",
            vec![json!(g.param)],
        )
        .await;
        assert_eq!(v, json!(g.text), "{}", g.param);
    }
    let act = find("ballistic-pendulum").expect("activity");
    let set: Vec<String> = variant
        .given
        .iter()
        .map(|g| format!("{}={}", g.param, g.text))
        .collect();
    let p = params_from_text(act, set.iter().map(String::as_str)).expect("params");
    let numerics = Numerics {
        samples: Some(dynlab_web::default_samples(act)),
        ..Numerics::default()
    };
    let outcome = act.run(&p, &numerics).expect("run");
    let expected: Vec<(String, String)> = act
        .results()
        .iter()
        .map(|r| {
            (
                r.key.to_string(),
                report::human(outcome.get(r.key).expect("result")),
            )
        })
        .collect();
    assert_eq!(
        shown_results(&driver).await,
        expected,
        "the run of the team's numbers"
    );
    // Computed, but not listed beside the questions that ask for those numbers.
    let card = driver
        .find(By::Id("results-card"))
        .await
        .expect("results card");
    assert!(
        !card.is_displayed().await.expect("displayed"),
        "results shown"
    );
    let url = driver.current_url().await.expect("url");
    assert_eq!(url.query(), Some("seed=3"), "the link keeps the seed only");
    let intro = driver.find(By::Id("ws-intro")).await.expect("intro");
    assert_eq!(
        intro.text().await.expect("text"),
        ws.fill(&variant, &ws.intro)
    );
    let count = js(
        &driver,
        "return document.querySelectorAll('#questions > li').length;",
        vec![],
    )
    .await;
    assert_eq!(count, json!(ws.questions.len()));

    let q = "omega_after";
    let (omega, key_text) = match &key.answer(q).expect("q").answer {
        KeyAnswer::Numeric { si, text, .. } => (*si, text.clone()),
        _ => panic!("numeric"),
    };
    let library = |tried: &[&str], text: &str| {
        let mut h = History::new();
        for t in tried {
            h.push(q, t);
        }
        check_answer(&ws, &key, q, &h, text).expect("check")
    };
    let key_shown = |driver: &WebDriver| {
        let driver = driver.clone();
        async move {
            js(
                &driver,
                "const k = document.getElementById('key-' + arguments[0]); return k.hidden ? null : k.textContent;",
                vec![json!(q)],
            )
            .await
        }
    };

    // A wrong answer.
    let wrong = format!("{:.4}", 1.5 * omega);
    let (status, words) = answer(&driver, q, &wrong).await;
    let lib = library(&[], &wrong);
    assert_eq!((status.as_str(), lib.status), ("wrong", Status::Wrong));
    assert!(words.starts_with(&lib.message), "{words}");
    assert!(words.contains("Wrong"), "{words}");
    assert!(words.contains("2 attempts left"), "{words}");
    assert!(words.contains("Attempts used: 1 of 3"), "{words}");
    assert_eq!(key_shown(&driver).await, json!(null), "no key yet");

    // The answer in deg/s where rad/s are asked: diagnosed.
    let degrees = format!("{:.4}", omega * 180.0 / PI);
    let (status, words) = answer(&driver, q, &degrees).await;
    let lib = library(&[&wrong], &degrees);
    assert_eq!(
        lib.diagnosis.as_ref().map(|d| d.kind),
        Some(dynlab_worksheet::MistakeKind::DegPerSAsRadPerS)
    );
    assert_eq!(status, "wrong");
    assert!(words.starts_with(&lib.message), "{words}");
    assert!(words.contains("deg/s"), "{words}");
    assert!(words.contains("1 attempt left"), "{words}");
    driver
        .find(By::Id(format!("q-{q}")))
        .await
        .expect("question")
        .screenshot(&screenshots().join("worksheet-diagnosis.png"))
        .await
        .expect("screenshot");

    // Unreadable: explained, no attempt used.
    let (status, words) = answer(&driver, q, "fast").await;
    assert_eq!(status, "invalid");
    assert!(words.contains("no attempt used"), "{words}");
    assert!(words.contains("1 attempt left"), "{words}");

    // Right, in rpm: correct, the third attempt's credit, the key shown, the box closed.
    let rpm = format!("{:.5} rpm", omega * 60.0 / (2.0 * PI));
    let (status, words) = answer(&driver, q, &rpm).await;
    let lib = library(&[&wrong, &degrees], &rpm);
    assert_eq!((status.as_str(), lib.status), ("correct", Status::Correct));
    assert!(words.starts_with(&lib.message), "{words}");
    assert!(words.contains("Correct"), "{words}");
    assert_eq!(key_shown(&driver).await, json!(format!("Key: {key_text}")));
    let disabled = js(
        &driver,
        "return document.getElementById('ans-omega_after').disabled;",
        vec![],
    )
    .await;
    assert_eq!(disabled, json!(true));
    // The score: the points the library gives, to two decimals.
    let score = driver.find(By::Id("ws-score")).await.expect("score");
    let score = score.text().await.expect("text");
    let shown: f64 = score
        .strip_prefix("Score: ")
        .and_then(|s| s.split_whitespace().next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{score}"));
    assert!(
        (shown - lib.points).abs() <= 0.005,
        "{score} for {} points",
        lib.points
    );
    no_errors(&driver, "the worksheet").await;
    full_screenshot(&driver, "worksheet").await;

    // Reload: the progress is kept.
    driver.refresh().await.expect("reload");
    wait_sheet(&driver).await;
    wait_for(
        &driver,
        "document.getElementById('verdict-omega_after').dataset.status === 'correct'",
        "the restored verdict",
    )
    .await;
    let (status, words) = verdict(&driver, q).await;
    assert_eq!(status, "correct");
    assert!(words.starts_with(&lib.message), "{words}");
    assert_eq!(key_shown(&driver).await, json!(format!("Key: {key_text}")));
    let typed = js(
        &driver,
        "return document.getElementById('ans-omega_after').value;",
        vec![],
    )
    .await;
    assert_eq!(typed, json!(rpm));
    let stored = js(
        &driver,
        "return JSON.parse(localStorage.getItem('dynlab.worksheet.ballistic-pendulum.3'));",
        vec![],
    )
    .await;
    assert_eq!(
        stored,
        json!({"answers": {q: [wrong, degrees, rpm]}}),
        "the unreadable answer is not kept"
    );
    // Another question is still open, with no key.
    assert_eq!(verdict(&driver, "v_bullet").await.0, "");
    no_errors(&driver, "after the reload").await;

    // The phone: one column, the questions below the activity, nothing wider than it.
    on_a_phone(&driver).await;
    let below = js(
        &driver,
        "return document.getElementById('worksheet').getBoundingClientRect().top >= document.querySelector('.output').getBoundingClientRect().bottom;",
        vec![],
    )
    .await;
    assert_eq!(
        below,
        json!(true),
        "the questions below the activity on a phone"
    );
    for (element, name) in [
        ("worksheet", "worksheet-phone"),
        ("q-omega_after", "worksheet-phone-answered"),
    ] {
        js(
            &driver,
            "document.getElementById(arguments[0]).scrollIntoView();",
            vec![json!(element)],
        )
        .await;
        tokio::time::sleep(Duration::from_millis(150)).await;
        driver
            .screenshot(&screenshots().join(format!("{name}.png")))
            .await
            .expect("screenshot");
    }
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("desktop");
    // Beside the activity on a desktop.
    let beside = js(
        &driver,
        "return document.getElementById('worksheet').getBoundingClientRect().left >= document.querySelector('.output').getBoundingClientRect().right;",
        vec![],
    )
    .await;
    assert_eq!(
        beside,
        json!(true),
        "the questions beside the activity at 1280 px"
    );

    // New numbers: another seed in the URL, its own numbers, no verdicts yet.
    click(&driver, "new-numbers").await;
    wait_for(&driver, "location.search !== '?seed=3'", "a new seed").await;
    wait_sheet(&driver).await;
    let url = driver.current_url().await.expect("url");
    let new_seed: u64 = url
        .query_pairs()
        .find(|(k, _)| k == "seed")
        .and_then(|(_, v)| v.parse().ok())
        .expect("a seed in the URL");
    assert_ne!(new_seed, seed);
    let shown_seed = driver.find(By::Id("ws-seed")).await.expect("seed");
    assert_eq!(shown_seed.text().await.expect("text"), new_seed.to_string());
    let other = ws.variant(new_seed);
    for g in &other.given {
        let v = js(
            &driver,
            "return document.getElementById('in-' + arguments[0]).value;",
            vec![json!(g.param)],
        )
        .await;
        assert_eq!(v, json!(g.text), "{} for seed {new_seed}", g.param);
    }
    assert_eq!(verdict(&driver, q).await.0, "", "a new seed starts afresh");
    no_errors(&driver, "new numbers").await;

    // The activity page and the index link to the worksheet.
    driver
        .goto(format!("{base}/activities/ballistic-pendulum"))
        .await
        .expect("activity");
    wait_for(
        &driver,
        "document.getElementById('worksheet-link') !== null",
        "the worksheet link",
    )
    .await;
    let href = js(
        &driver,
        "return document.getElementById('worksheet-link').getAttribute('href');",
        vec![],
    )
    .await;
    assert_eq!(href, json!("/activities/ballistic-pendulum/worksheet"));
    driver.goto(format!("{base}/")).await.expect("index");
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready'",
        "the index",
    )
    .await;
    let links = js(
        &driver,
        "return document.querySelectorAll('.activity-card .worksheet-link').length;",
        vec![],
    )
    .await;
    assert_eq!(links, json!(7));
    full_screenshot(&driver, "index-worksheets").await;
    no_errors(&driver, "the index").await;
    driver.quit().await.expect("quit");
}
