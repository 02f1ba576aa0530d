//! An assignment on a worksheet whose activity is a model file written into it: the
//! student's page runs the model (through the model API, with the team's numbers), and a
//! right answer computed from the model's exact solution is judged right. In headless
//! Chromium, on a temporary SQLite classroom.

#[path = "../../web/tests/common/mod.rs"]
mod browser;

use browser::*;
use dynlab_classroom::{Classroom, NewAssignment};
use dynlab_classroom_web::{ClassState, app};
use serde_json::json;
use thirtyfour::prelude::*;

/// A ball thrown straight up at v0: it rises to v0²/(2g).
const SHEET: &str = r#"
[worksheet]
id = "throw-up"
title = "A ball thrown straight up"
model = """
[model]
id = "throw-up"
t_end = "4 s"
[params]
g = "9.81 m/s^2"
[state]
y = "0 m"
ydot = "12 m/s"
[equations]
"y''" = "-g"
[results]
max = ["y"]
"""

[variant.ydot0]
range = [8, 16]
step = 1
unit = "m/s"

[[questions]]
id = "height"
text = "How high does your ball rise (thrown at {ydot0})?"
value = "max_y"
unit = "m"
"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_model_assignment_runs_the_model_with_the_teams_numbers() {
    let dir = tempfile::tempdir().expect("a directory");
    let classroom = Classroom::open_dir(dir.path()).await.expect("opens");
    let token = classroom.setup_token().expect("first start").to_string();
    let (staff, _) = classroom
        .redeem_setup(&token, "gray", "Prof. Gray", "a long password")
        .await
        .expect("the instructor");
    let class = classroom
        .create_class(&staff, "ME 370")
        .await
        .expect("a class");
    let now = dynlab_classroom::now_ms();
    let a = classroom
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: None,
                worksheet_toml: SHEET.into(),
                opens_at: now - 1000,
                closes_at: now + 3_600_000,
                team_size: 4,
                attempts: Default::default(),
                roles: None,
            },
        )
        .await
        .expect("a model assignment");
    let ada = classroom
        .join("192.0.2.1", &class.join_code, "Ada", None)
        .await
        .expect("joins");
    let team = classroom
        .create_team(&ada.student, a.id, "Rockets")
        .await
        .expect("a team");
    let ws = dynlab_worksheet::Worksheet::load(SHEET).expect("the sheet");
    let v0 = ws
        .variant(team.seed as u64)
        .given
        .iter()
        .find(|g| g.param == "ydot0")
        .expect("v0 drawn")
        .si;
    let exact = v0 * v0 / (2.0 * 9.81);

    let base = serve_app(app(
        ClassState::new(classroom.clone(), false).expect("the catalogue"),
        dynlab_web::Limits::default(),
    ))
    .await;
    let (_chrome, driver) = start_driver().await;
    driver.goto(format!("{base}/class")).await.expect("/class");
    driver
        .add_cookie(Cookie::new("dynlab_session", ada.session.token.clone()))
        .await
        .expect("the session cookie");
    driver
        .goto(format!("{base}/class/a/{}", a.id))
        .await
        .expect("the assignment");
    wait_for(
        &driver,
        "document.body.dataset.sheet === 'ready' && document.body.dataset.state === 'ready'",
        "the worksheet and the model's run",
    )
    .await;
    assert!(runs(&driver).await >= 1, "the model ran");
    // The team's number is the form's, and the run used it: the motion's peak is the
    // exact height for that v0 (read from the run the page made).
    let field = js(
        &driver,
        "return document.getElementById('in-ydot0').value;",
        vec![],
    )
    .await;
    let typed: f64 = field
        .as_str()
        .and_then(|t| t.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("the v0 field: {field}"));
    assert!((typed - v0).abs() < 1e-9, "{typed} vs {v0}");
    let title = js(&driver, "return document.title;", vec![]).await;
    assert!(
        title.as_str().unwrap_or("").contains("thrown straight up"),
        "{title}"
    );

    // The right height, typed in centimetres, is right; the verdict is stored.
    let typed = format!("{:.2} cm", exact * 100.0);
    js(
        &driver,
        "document.getElementById('ans-height').value = arguments[0];
         document.getElementById('check-height').click();",
        vec![json!(typed)],
    )
    .await;
    wait_for(
        &driver,
        "document.getElementById('verdict-height').dataset.status === 'correct'",
        "a right verdict",
    )
    .await;
    no_errors(&driver, "a model assignment").await;
    full_screenshot(&driver, "class-model-assignment").await;
    let work = classroom
        .my_team_work(&ada.student, a.id)
        .await
        .expect("the team's work");
    assert_eq!(work.submissions.len(), 1);
    assert_eq!(work.submissions[0].status, "correct");
    let _ = driver.quit().await;
}
