//! The model editor in a real browser: the numbers it shows for a typed model are the
//! library's for the same text, a mistake is shown at its line and column, the link
//! reopens the model, a Lagrangian model shows its derived equations, and the check
//! gives the library's verdict.

mod common;

use common::*;
use dynlab_activities::{Activity, Numerics, report};
use dynlab_model::ModelActivity;
use serde_json::json;
use thirtyfour::prelude::*;

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../models/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The results the library computes for this model text, as the page formats them.
fn expected(text: &str) -> Vec<(String, String)> {
    let a = ModelActivity::load(text).unwrap();
    let n = Numerics {
        samples: Some(dynlab_web::default_samples(a)),
        max_steps: Some(dynlab_web::MAX_STEPS),
        ..Numerics::default()
    };
    let out = a.run(&a.defaults(), &n).unwrap();
    a.results()
        .iter()
        .map(|r| (r.key.to_string(), report::human(out.get(r.key).unwrap())))
        .collect()
}

async fn shown(driver: &WebDriver) -> Vec<(String, String)> {
    let v = js(
        driver,
        "return [...document.querySelectorAll('#results tr[data-key]')].map(r => [r.dataset.key, r.querySelector('td.value').textContent]);",
        vec![],
    )
    .await;
    serde_json::from_value(v).unwrap()
}

async fn set_model(driver: &WebDriver, text: &str) {
    js(
        driver,
        "document.getElementById('model-text').value = arguments[0];",
        vec![json!(text)],
    )
    .await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_model_editor_in_headless_chromium() {
    let base = serve().await;
    let (_guard, driver) = start_driver().await;

    // The default example: a Lagrangian double pendulum.
    driver.goto(format!("{base}/models")).await.unwrap();
    wait_run(&driver, 0).await;
    let lagrange = example("double-pendulum-lagrange.toml");
    assert_eq!(shown(&driver).await, expected(&lagrange));
    let eqs = js(
        &driver,
        "return document.getElementById('equations').textContent;",
        vec![],
    )
    .await;
    assert!(
        eqs.as_str()
            .unwrap()
            .contains("derived by Lagrange's equations"),
        "{eqs}"
    );
    let tex = js(
        &driver,
        "const d = document.getElementById('derived'); return [d.hidden, document.getElementById('derived-latex').textContent];",
        vec![],
    )
    .await;
    assert_eq!(tex[0], json!(false));
    assert!(
        tex[1].as_str().unwrap().contains(r"\ddot{\theta}_{1}"),
        "{tex}"
    );
    let pretty = js(
        &driver,
        "return document.getElementById('derived-pretty').textContent;",
        vec![],
    )
    .await;
    assert!(pretty.as_str().unwrap().contains("·θ̈₁ + "), "{pretty}");
    assert!(inked(&driver, "#scene").await > 5e-4, "the animation draws");
    full_screenshot(&driver, "model-editor").await;

    // A mistake: shown at its line and column, and "Show me" selects it.
    let typo = lagrange.replace("V = \"PE\"", "V = \"PEE\"");
    assert_ne!(typo, lagrange);
    set_model(&driver, &typo).await;
    click(&driver, "run-model").await;
    wait_for(
        &driver,
        "!document.getElementById('model-error').hidden",
        "the model error",
    )
    .await;
    let err = js(
        &driver,
        "return [document.getElementById('model-error-text').textContent, document.getElementById('model-error-line').textContent];",
        vec![],
    )
    .await;
    let line = typo.lines().position(|l| l.contains("\"PEE\"")).unwrap() + 1;
    let col = typo.lines().nth(line - 1).unwrap().find("PEE").unwrap() + 1;
    assert!(
        err[0]
            .as_str()
            .unwrap()
            .starts_with(&format!("line {line}, column {col}:")),
        "{err}"
    );
    assert!(
        err[0].as_str().unwrap().contains("did you mean PE?"),
        "{err}"
    );
    assert!(err[1].as_str().unwrap().contains("^^^"), "{err}");
    full_screenshot(&driver, "model-editor-error").await;
    click(&driver, "goto-error").await;
    let sel = js(
        &driver,
        "const t = document.getElementById('model-text'); return [t.selectionStart, t.selectionEnd];",
        vec![],
    )
    .await;
    // In the text area's units (UTF-16): the file's comments have dashes and θs.
    let offset: usize = typo
        .lines()
        .take(line - 1)
        .map(|l| l.encode_utf16().count() + 1)
        .sum::<usize>()
        + col
        - 1;
    assert_eq!(sel, json!([offset, offset + 3]));

    // An edit that runs: the page's numbers are the library's for the new text.
    let heavier = lagrange.replace("m2 = \"1 kg\"", "m2 = \"2 kg\"");
    assert_ne!(heavier, lagrange);
    set_model(&driver, &heavier).await;
    let before = runs(&driver).await;
    click(&driver, "run-model").await;
    wait_run(&driver, before).await;
    assert_eq!(shown(&driver).await, expected(&heavier));
    let hidden = js(
        &driver,
        "return document.getElementById('model-error').hidden;",
        vec![],
    )
    .await;
    assert_eq!(hidden, json!(true));

    // The link carries the model: opening it shows the same model and numbers.
    wait_for(
        &driver,
        "location.hash.startsWith('#m=')",
        "the model in the URL",
    )
    .await;
    let url = js(&driver, "return location.href;", vec![]).await;
    driver.goto("about:blank").await.unwrap();
    driver.goto(url.as_str().unwrap()).await.unwrap();
    wait_run(&driver, 0).await;
    let text = js(
        &driver,
        "return document.getElementById('model-text').value;",
        vec![],
    )
    .await;
    assert_eq!(text, json!(heavier));
    assert_eq!(shown(&driver).await, expected(&heavier));

    // Check my equations: the typed textbook equations against the Lagrangian.
    let typed = example("double-pendulum.toml");
    set_model(&driver, &typed).await;
    click(&driver, "check-box").await;
    js(
        &driver,
        "document.getElementById('check-box').open = true;",
        vec![],
    )
    .await;
    click(&driver, "check-run").await;
    wait_for(
        &driver,
        "document.getElementById('check-report').dataset.agree !== undefined",
        "the check",
    )
    .await;
    let report = js(&driver, "return [document.getElementById('check-report').dataset.agree, document.getElementById('check-report').textContent];", vec![]).await;
    assert_eq!(report[0], json!("true"), "{report}");
    let wrong = typed.replace("den = \"2*m1 + m2", "den = \"m1 + m2");
    set_model(&driver, &wrong).await;
    js(
        &driver,
        "delete document.getElementById('check-report').dataset.agree;",
        vec![],
    )
    .await;
    click(&driver, "check-run").await;
    wait_for(
        &driver,
        "document.getElementById('check-report').dataset.agree !== undefined",
        "the second check",
    )
    .await;
    let report = js(&driver, "return [document.getElementById('check-report').dataset.agree, document.getElementById('check-report').textContent];", vec![]).await;
    assert_eq!(report[0], json!("false"), "{report}");
    assert!(
        report[1].as_str().unwrap().contains("disagree: theta"),
        "{report}"
    );
    full_screenshot(&driver, "model-editor-check").await;
    no_errors(&driver, "/models").await;

    // An activity page opens its equations as a model, which runs with the same answers
    // as the model file does in the library.
    driver
        .goto(format!("{base}/activities/spring-throw"))
        .await
        .unwrap();
    wait_run(&driver, 0).await;
    click(&driver, "model-link").await;
    wait_for(
        &driver,
        "location.pathname === '/models' && document.body.dataset.state === 'ready' && Number(document.body.dataset.runs) > 0",
        "the activity as a model",
    )
    .await;
    let text = js(
        &driver,
        "return document.getElementById('model-text').value;",
        vec![],
    )
    .await;
    let file = std::fs::read_to_string(format!(
        "{}/../../models/activities/spring-throw.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    assert_eq!(text, json!(file));
    assert_eq!(shown(&driver).await, expected(&file));
    no_errors(&driver, "/models?example=activities/spring-throw.toml").await;
}
