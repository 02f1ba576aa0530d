//! Marking in headless Chromium (the lab's browser harness), on a demo class made from
//! the page: the instructor presses "Make a demo class" on /class and lands on the new
//! class's page (four teams in its first assignment, checked through the library); on
//! the assignment's page marks the oldest free-text answer of the "To mark" list, which
//! leaves the list while the gradebook's total for that team grows by those points
//! (compared with `Classroom::gradebook`); the team's work shows the mark; and a
//! student of that team sees the points, the comment and who marked it on the
//! worksheet page. Screenshots of the list at desktop and phone widths land in
//! `target/screenshots/marking-*.png`.

#[path = "../../web/tests/common/mod.rs"]
mod browser;

use browser::{click, js, no_errors, on_a_phone, screenshots, serve_app, start_driver, wait_for};
use dynlab_classroom::{Classroom, Staff};
use dynlab_classroom_web::{ClassState, app};
use serde_json::{Value, json};
use std::time::Duration;
use thirtyfour::prelude::*;

const PASSWORD: &str = "a long password";

/// `fetch` from the page (the browser's session cookie goes with it, and one set lands
/// in the browser), with the CSRF token of GET /api/session: (status, body).
async fn fetch(driver: &WebDriver, method: &str, path: &str, body: Option<Value>) -> (u64, Value) {
    js(
        driver,
        "window.__fetched = null;
         const [method, path, body] = arguments;
         (async () => {
           const s = await (await fetch('/api/session')).json();
           const headers = {'Content-Type': 'application/json'};
           if (s.csrf) headers['X-CSRF-Token'] = s.csrf;
           const r = await fetch(path, {method, headers, body: body === null ? undefined : JSON.stringify(body)});
           window.__fetched = {status: r.status, body: await r.json().catch(() => null)};
         })().catch((e) => { window.__fetched = {status: 0, body: String(e)}; });",
        vec![json!(method), json!(path), body.unwrap_or(Value::Null)],
    )
    .await;
    wait_for(driver, "window.__fetched !== null", "the fetch").await;
    let got = js(driver, "return window.__fetched;", vec![]).await;
    (got["status"].as_u64().unwrap_or(0), got["body"].clone())
}

/// The text of the first element matching `selector`, or "" when there is none.
async fn shown(driver: &WebDriver, selector: &str) -> String {
    js(
        driver,
        "const e = document.querySelector(arguments[0]); return e ? e.textContent : '';",
        vec![json!(selector)],
    )
    .await
    .as_str()
    .unwrap_or("")
    .to_string()
}

/// A number as the pages show points: at most two decimals.
fn points(p: f64) -> String {
    let r = (p * 100.0).round() / 100.0;
    if r == r.trunc() {
        format!("{r:.0}")
    } else {
        format!("{r}")
    }
}

/// The element `selector` alone, at the window's width now.
async fn element_screenshot(driver: &WebDriver, selector: &str, name: &str) {
    let e = driver.find(By::Css(selector)).await.expect("the element");
    e.scroll_into_view().await.expect("scrolls");
    tokio::time::sleep(Duration::from_millis(200)).await;
    e.screenshot(&screenshots().join(format!("{name}.png")))
        .await
        .expect("screenshot");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn marking_on_a_demo_class_in_headless_chromium() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let classroom = Classroom::open_dir(dir.path()).await.expect("opens");
    let token = classroom.setup_token().expect("a first start").to_string();
    let state = ClassState::new(classroom.clone(), false).expect("the catalogue loads");
    let base = serve_app(app(state, dynlab_web::Limits::default())).await;
    let (_guard, driver) = start_driver().await;

    driver.goto(format!("{base}/class")).await.expect("page");
    let (status, body) = fetch(
        &driver,
        "POST",
        "/api/session/setup",
        Some(
            json!({"token": token, "username": "gray", "display_name": "Prof. Gray",
                    "password": PASSWORD}),
        ),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let staff: Staff = classroom
        .login("test", "gray", PASSWORD)
        .await
        .expect("signs in")
        .0;

    // ---- "Make a demo class" on /class ----------------------------------------------
    driver.goto(format!("{base}/class")).await.expect("page");
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready' && !document.getElementById('staff').hidden",
        "the staff's classes",
    )
    .await;
    assert!(
        shown(&driver, "#demo .note").await.contains("four teams"),
        "the button says what it makes"
    );
    click(&driver, "demo-make").await;
    wait_for(
        &driver,
        "location.pathname.startsWith('/class/classes/') && document.body.dataset.state === 'ready'",
        "the demo class's page",
    )
    .await;
    let path = js(&driver, "return location.pathname;", vec![]).await;
    let class_id: i64 = path
        .as_str()
        .and_then(|p| p.rsplit('/').next())
        .and_then(|id| id.parse().ok())
        .expect("a class id in the URL");
    let class = classroom.class(&staff, class_id).await.expect("the class");
    assert_eq!(class.name, dynlab_classroom::DEMO_CLASS_NAME);
    let assignments = classroom
        .assignments(&staff, class_id)
        .await
        .expect("its assignments");
    let first = assignments.first().expect("an assignment");
    let teams = classroom.teams(&staff, first.id).await.expect("its teams");
    assert_eq!(teams.len(), 4, "{teams:?}");
    no_errors(&driver, "the demo class's page").await;

    // ---- The "To mark" list ---------------------------------------------------------
    driver
        .goto(format!("{base}/class/assignments/{}", first.id))
        .await
        .expect("page");
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready'",
        "the assignment page",
    )
    .await;
    let queue = classroom
        .unmarked(&staff, first.id)
        .await
        .expect("the queue");
    assert!(!queue.is_empty(), "the demo leaves answers to mark");
    let shown_ids = js(
        &driver,
        "return [...document.querySelectorAll('#mark-list li.mark-item')].map(li => Number(li.dataset.submission));",
        vec![],
    )
    .await;
    assert_eq!(
        shown_ids,
        json!(queue.iter().map(|s| s.id).collect::<Vec<_>>()),
        "the list is the library's queue, oldest first"
    );
    desktop_and_phone(&driver).await;

    let sub = &queue[0];
    let before = classroom
        .gradebook(&staff, first.id)
        .await
        .expect("a gradebook");
    let max = before
        .stats
        .iter()
        .find(|s| s.question == sub.question)
        .expect("the question's stats")
        .max_points;
    let total_before = before
        .teams
        .iter()
        .find(|t| t.team_id == sub.team_id)
        .expect("the team")
        .total;
    let item = format!("#tomark-{}", sub.id);
    assert_eq!(
        shown(&driver, &format!("{item} .mark-answer")).await,
        sub.answer
    );
    assert_eq!(
        shown(&driver, &format!("{item} .of")).await,
        format!(" of {}", points(max))
    );

    // Too many points: refused in the page, beside the field, nothing stored.
    let set = |id: String, value: String| {
        let driver = driver.clone();
        async move {
            js(
                &driver,
                "const e = document.getElementById(arguments[0]); e.value = arguments[1]; e.dispatchEvent(new Event('input', {bubbles: true}));",
                vec![json!(id), json!(value)],
            )
            .await;
        }
    };
    set(
        format!("tomark-{}-points", sub.id),
        format!("{}", max + 1.0),
    )
    .await;
    click(&driver, &format!("tomark-{}-submit", sub.id)).await;
    wait_for(
        &driver,
        &format!(
            "document.getElementById('err-tomark-{}-points').textContent !== ''",
            sub.id
        ),
        "the refusal of too many points",
    )
    .await;
    assert_eq!(
        classroom
            .unmarked(&staff, first.id)
            .await
            .expect("queue")
            .len(),
        queue.len()
    );

    // A mark: half the points and a comment.
    let given = max / 2.0;
    let comment = "Right about the masses; say why the dowel's inertia matters.";
    set(format!("tomark-{}-points", sub.id), format!("{given}")).await;
    set(format!("tomark-{}-comment", sub.id), comment.to_string()).await;
    click(&driver, &format!("tomark-{}-submit", sub.id)).await;
    wait_for(
        &driver,
        &format!(
            "!document.getElementById('tomark-{}') && document.getElementById('mark-msg').classList.contains('ok')",
            sub.id
        ),
        "the answer marked and out of the list",
    )
    .await;
    let after = classroom
        .gradebook(&staff, first.id)
        .await
        .expect("a gradebook");
    let total_after = after
        .teams
        .iter()
        .find(|t| t.team_id == sub.team_id)
        .expect("the team")
        .total;
    assert!(
        (total_after - total_before - given).abs() < 1e-9,
        "{total_before} + {given} = {total_after}"
    );
    wait_for(
        &driver,
        &format!(
            "document.querySelector(\"#team-grades tr[data-team='{}'] td.total\").textContent === {}",
            sub.team_id,
            json!(points(total_after))
        ),
        "the gradebook reloaded with the mark",
    )
    .await;
    assert_eq!(
        shown(
            &driver,
            &format!(
                "#team-grades tr[data-team='{}'] td[data-q='{}'] .points",
                sub.team_id, sub.question
            )
        )
        .await,
        points(given)
    );
    let left = classroom
        .unmarked(&staff, first.id)
        .await
        .expect("the queue");
    assert_eq!(left.len(), queue.len() - 1);
    assert_eq!(
        js(
            &driver,
            "return document.querySelectorAll('#mark-list li.mark-item').length;",
            vec![]
        )
        .await,
        json!(left.len())
    );

    // The team's work shows the mark, with the form to mark it again.
    click(&driver, &format!("open-work-{}", sub.team_id)).await;
    wait_for(
        &driver,
        "document.getElementById('work').dataset.state === 'ready'",
        "the team's work",
    )
    .await;
    let row = format!("#work-attempts tr[data-submission='{}']", sub.id);
    let words = shown(&driver, &format!("{row} .mark-points")).await;
    assert_eq!(
        words,
        format!(
            "{} of {} points, marked by Prof. Gray",
            points(given),
            points(max)
        )
    );
    assert_eq!(
        shown(&driver, &format!("{row} .mark-comment-text")).await,
        comment
    );
    assert!(
        js(
            &driver,
            "return Boolean(document.getElementById(arguments[0]));",
            vec![json!(format!("remark-{}-form", sub.id))]
        )
        .await
            == json!(true),
        "the form to mark it again"
    );
    no_errors(&driver, "the assignment page").await;

    // ---- The student sees the mark ------------------------------------------------
    let joined = classroom
        .join("test-zoe", &class.join_code, "Zoe Adams", None)
        .await
        .expect("joins");
    classroom
        .move_student(
            &staff,
            first.id,
            joined.student.student_id(),
            Some(sub.team_id),
        )
        .await
        .expect("into the marked team");
    let (status, body) = fetch(&driver, "POST", "/api/session/logout", None).await;
    assert_eq!(status, 200, "{body}");
    driver.goto(format!("{base}/class")).await.expect("page");
    let (status, body) = fetch(
        &driver,
        "POST",
        "/api/session/rejoin",
        Some(json!({"join_code": class.join_code, "name": "Zoe Adams",
                    "rejoin_code": joined.rejoin_code})),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    driver
        .goto(format!("{base}/class/a/{}", first.id))
        .await
        .expect("page");
    let marks = format!("#attempts-{} .a-mark", sub.question);
    wait_for(
        &driver,
        &format!("document.querySelector({}) !== null", json!(marks)),
        "the mark on the student's page",
    )
    .await;
    let mark_words = js(
        &driver,
        "return [...document.querySelectorAll(arguments[0])].map(e => e.textContent);",
        vec![json!(marks)],
    )
    .await;
    let want = format!(
        "Mark: {} of {} point{} — marked by Prof. Gray",
        points(given),
        points(max),
        if max == 1.0 { "" } else { "s" }
    );
    assert!(
        mark_words
            .as_array()
            .is_some_and(|a| a.iter().any(|w| w == &json!(want))),
        "{mark_words} has {want}"
    );
    assert!(
        shown(&driver, &format!("#attempts-{} .a-comment", sub.question))
            .await
            .contains("dowel's inertia"),
        "the comment"
    );
    driver
        .set_window_rect(0, 0, 1280, 900)
        .await
        .expect("resize");
    element_screenshot(
        &driver,
        &format!("#q-{}", sub.question),
        "marking-student-mark",
    )
    .await;
    no_errors(&driver, "the student's page").await;
}

/// The "To mark" list at desktop width and, once nothing on the page is wider than a
/// phone, at a phone's.
async fn desktop_and_phone(driver: &WebDriver) {
    driver
        .set_window_rect(0, 0, 1280, 900)
        .await
        .expect("resize");
    element_screenshot(driver, "#to-mark", "marking-to-mark").await;
    on_a_phone(driver).await;
    // Tall enough for the whole list: an element's screenshot stops at the viewport.
    driver
        .set_window_rect(0, 0, 390, 2400)
        .await
        .expect("resize");
    element_screenshot(driver, "#to-mark", "marking-to-mark-phone").await;
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("resize");
}
