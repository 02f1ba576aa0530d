//! The instructor's pages in headless Chromium (the lab's browser harness): the class
//! page (the join code and a new one, a roster CSV imported, a student signed out, a TA
//! added, an assignment made from the catalogue) and the assignment page (students moved
//! between teams with the "move to…" list and by drag and drop, checked through the API
//! and the library; the over-size warning; the gradebook, the histogram and the
//! diagnosed wrong answers compared with `Classroom::gradebook`; a team's work; new
//! times), then both pages as the TA sees them. Students, teams and answers are made
//! through the library, the answers from each team's key (`Worksheet::key`), never
//! typed here. Screenshots at desktop and phone widths land in
//! `target/screenshots/staff-*.png`.

#[path = "../../web/tests/common/mod.rs"]
mod browser;

use browser::{
    click, js, no_errors, on_a_phone, screenshots, serve_app, set_field, start_driver, wait_for,
};
use dynlab_classroom::{Classroom, Gradebook, Joined, Staff};
use dynlab_classroom_web::{ClassState, app};
use dynlab_worksheet::{KeyAnswer, MistakeKind, Status, Worksheet};
use serde_json::{Value, json};
use std::f64::consts::PI;
use std::time::Duration;
use thirtyfour::prelude::*;

const PASSWORD: &str = "a long password";

/// `fetch` from the page (so the browser's session cookie goes with it, and a cookie
/// set lands in the browser), with the CSRF token of GET /api/session: (status, body).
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

/// A script's answer as text.
async fn text(driver: &WebDriver, script: &str, args: Vec<Value>) -> String {
    js(driver, script, args)
        .await
        .as_str()
        .unwrap_or("")
        .to_string()
}

/// The text of the first element matching `selector`, or "" when there is none.
async fn shown(driver: &WebDriver, selector: &str) -> String {
    text(
        driver,
        "const e = document.querySelector(arguments[0]); return e ? e.textContent : '';",
        vec![json!(selector)],
    )
    .await
}

/// A number as the page shows points: at most two decimals.
fn points(p: f64) -> String {
    let r = (p * 100.0).round() / 100.0;
    if r == r.trunc() {
        format!("{r:.0}")
    } else {
        format!("{r}")
    }
}

/// The whole page at `width`, from its top: the window made as tall as the page plus
/// the window's own frame (which the viewport does not have).
async fn whole_page(driver: &WebDriver, name: &str, width: u32) {
    js(driver, "window.scrollTo(0, 0);", vec![]).await;
    let h = js(
        driver,
        "return document.documentElement.scrollHeight + (window.outerHeight - window.innerHeight);",
        vec![],
    )
    .await
    .as_u64()
    .unwrap_or(800)
    .clamp(800, 6000);
    driver
        .set_window_rect(0, 0, width, h as u32)
        .await
        .expect("resize");
    tokio::time::sleep(Duration::from_millis(250)).await;
    driver
        .screenshot(&screenshots().join(format!("{name}.png")))
        .await
        .expect("screenshot");
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("resize");
    tokio::time::sleep(Duration::from_millis(150)).await;
}

/// At desktop width (1280 px).
async fn desktop_screenshot(driver: &WebDriver, name: &str) {
    whole_page(driver, name, 1280).await;
}

/// At a phone's width, once the harness's on_a_phone has checked that nothing on the
/// page is wider than the phone.
async fn phone_screenshot(driver: &WebDriver, name: &str) {
    on_a_phone(driver).await;
    whole_page(driver, name, 390).await;
}

async fn wait_ready(driver: &WebDriver, page: &str) {
    wait_for(driver, "document.body.dataset.state === 'ready'", page).await;
}

fn worksheet(id: &str) -> Worksheet {
    let toml = dynlab_web::worksheet_sources()
        .iter()
        .find(|(f, _)| *f == format!("{id}.toml"))
        .expect("the worksheet")
        .1;
    Worksheet::load(toml).expect("loads")
}

/// The key's answer to a numeric question: (its text, its value in the shown unit).
fn key_answer(ws: &Worksheet, seed: i64, q: &str) -> (String, f64) {
    let key = ws.key(seed as u64).expect("a key");
    match &key.answer(q).expect("the question").answer {
        KeyAnswer::Numeric { text, shown, .. } => (text.clone(), *shown),
        other => panic!("{q}: {other:?}"),
    }
}

/// The shown gradebook against the library's: every team's points per question, total
/// and attempts, every student's team, total and own attempts.
async fn gradebook_matches(driver: &WebDriver, book: &Gradebook) {
    for t in &book.teams {
        let row = format!("#team-grades tr[data-team='{}']", t.team_id);
        for (q, g) in &t.questions {
            let cell = shown(driver, &format!("{row} td[data-q='{q}'] .points")).await;
            assert_eq!(cell, points(g.points), "{} {q}", t.name);
            let att = shown(driver, &format!("{row} td[data-q='{q}'] .att")).await;
            let want = if g.attempts > 0 {
                format!(" ({})", g.attempts)
            } else {
                String::new()
            };
            assert_eq!(att, want, "{} {q} attempts", t.name);
        }
        assert_eq!(
            shown(driver, &format!("{row} td.total")).await,
            points(t.total),
            "{}",
            t.name
        );
        let attempts: u32 = t.questions.values().map(|g| g.attempts).sum();
        assert_eq!(
            shown(driver, &format!("{row} td.attempts")).await,
            attempts.to_string(),
            "{}",
            t.name
        );
    }
    for s in &book.students {
        let row = format!("#student-grades tr[data-student='{}']", s.student_id);
        assert_eq!(
            shown(driver, &format!("{row} td.total")).await,
            points(s.total),
            "{}",
            s.name
        );
        assert_eq!(
            shown(driver, &format!("{row} td.attempts")).await,
            s.attempts.to_string(),
            "{}",
            s.name
        );
        assert_eq!(
            shown(driver, &format!("{row} td.team")).await,
            s.team.as_deref().unwrap_or("no team"),
            "{}",
            s.name
        );
    }
}

/// A student of the class, joined through the library.
async fn join(classroom: &Classroom, code: &str, name: &str, number: &str) -> Joined {
    classroom
        .join(&format!("test-{name}"), code, name, Some(number))
        .await
        .expect("joins")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_staff_pages_in_headless_chromium() {
    let dir = tempfile::tempdir().expect("a temp dir");
    let classroom = Classroom::open_dir(dir.path()).await.expect("opens");
    let token = classroom.setup_token().expect("a first start").to_string();
    let state = ClassState::new(classroom.clone(), false).expect("the catalogue loads");
    let base = serve_app(app(state, dynlab_web::Limits::default())).await;
    let (_guard, driver) = start_driver().await;

    // The first instructor, from a page of the site: the session cookie lands in the
    // browser. The library signs the same account in for its own calls.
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
    classroom
        .create_staff(&staff, "lee", "Dr. Lee", "another long password", false)
        .await
        .expect("a TA's account");
    let class = classroom
        .create_class(&staff, "ME 370 — Dynamics")
        .await
        .expect("a class");
    let names = ["Ada", "Bob", "Cyd", "Dee", "Eve", "Fay"];
    let mut students = Vec::new();
    for (i, name) in names.iter().enumerate() {
        students.push(join(&classroom, &class.join_code, name, &format!("10000{i}")).await);
    }
    let id_of = |name: &str| {
        students
            .iter()
            .find(|j| j.student.name() == name)
            .expect("a student")
            .student
            .student_id()
    };

    // ---- The class page --------------------------------------------------------------
    driver
        .goto(format!("{base}/class/classes/{}", class.id))
        .await
        .expect("page");
    wait_ready(&driver, "the class page").await;
    let code = |c: &str| {
        c.as_bytes()
            .chunks(3)
            .map(|b| String::from_utf8_lossy(b).into_owned())
            .collect::<Vec<_>>()
            .join("-")
    };
    assert_eq!(shown(&driver, "#join-code").await, code(&class.join_code));
    assert_eq!(shown(&driver, "#title").await, class.name);
    let roster = js(
        &driver,
        "return [...document.querySelectorAll('#roster tbody tr')].map(r => r.querySelector('th').textContent);",
        vec![],
    )
    .await;
    assert_eq!(roster, json!(names));

    // A new join code, after the confirmation: the one the library now has.
    js(&driver, "window.confirm = () => true;", vec![]).await;
    click(&driver, "new-code").await;
    wait_for(
        &driver,
        &format!(
            "document.getElementById('join-code').textContent !== {}",
            json!(code(&class.join_code))
        ),
        "the new join code",
    )
    .await;
    let now_code = classroom
        .class(&staff, class.id)
        .await
        .expect("the class")
        .join_code;
    assert_ne!(now_code, class.join_code);
    assert_eq!(shown(&driver, "#join-code").await, code(&now_code));

    // A roster CSV pasted: one new student (not joined yet, so nothing to sign out).
    set_field(
        &driver,
        "roster-csv",
        "name,student_id\nGus,100009\nAda,100000\n",
    )
    .await;
    click(&driver, "roster-import").await;
    wait_for(
        &driver,
        "document.getElementById('import-msg').classList.contains('ok') && document.querySelectorAll('#roster tbody tr').length === 7",
        "the roster's import",
    )
    .await;
    let report = shown(&driver, "#import-msg").await;
    assert!(
        report.contains("1 added") && report.contains("1 already in the class"),
        "{report}"
    );
    let gus = classroom
        .roster(&staff, class.id)
        .await
        .expect("roster")
        .into_iter()
        .find(|s| s.name == "Gus")
        .expect("Gus");
    assert!(!gus.joined);
    assert_eq!(gus.student_number.as_deref(), Some("100009"));
    assert_eq!(
        js(
            &driver,
            "return document.getElementById('sign-out-' + arguments[0]).hidden;",
            vec![json!(gus.id)]
        )
        .await,
        json!(true)
    );

    // Fay lost her phone: every session of hers ends.
    click(&driver, &format!("sign-out-{}", id_of("Fay"))).await;
    wait_for(
        &driver,
        "document.getElementById('roster-msg').classList.contains('ok')",
        "the sign-out",
    )
    .await;
    assert!(
        shown(&driver, "#roster-msg")
            .await
            .starts_with("Fay: 1 session ended"),
        "{}",
        shown(&driver, "#roster-msg").await
    );

    // A TA added by user name.
    set_field(&driver, "staff-username", "Lee").await;
    click(&driver, "staff-add").await;
    wait_for(
        &driver,
        "document.getElementById('staff-msg').textContent !== ''",
        "the colleague added",
    )
    .await;
    assert_eq!(
        shown(&driver, "#staff-msg").await,
        "lee now teaches this class as a TA."
    );
    assert_eq!(
        js(
            &driver,
            "return document.getElementById('export').getAttribute('href');",
            vec![]
        )
        .await,
        json!(format!("/api/classes/{}/export", class.id))
    );

    // A new assignment from the catalogue: the ballistic pendulum, teams of 2, open now
    // (the form's default opening is this minute) for a week.
    js(
        &driver,
        "document.getElementById('new-assignment').open = true;",
        vec![],
    )
    .await;
    let options = js(
        &driver,
        "return [...document.getElementById('na-worksheet').options].map(o => o.value);",
        vec![],
    )
    .await;
    let catalog: Vec<String> = dynlab_classroom_web::catalog()
        .expect("catalogue")
        .into_iter()
        .map(|e| e.id)
        .collect();
    assert_eq!(options, json!(catalog));
    set_field(&driver, "na-worksheet", "ballistic-pendulum").await;
    set_field(&driver, "na-title", "Lab 4: the ballistic pendulum").await;
    set_field(&driver, "na-team-size", "2").await;
    // Roles, but anyone hands in: the work below is handed in by every member.
    click(&driver, "na-roles-open").await;
    desktop_screenshot(&driver, "staff-class-form").await;
    click(&driver, "na-create").await;
    wait_for(
        &driver,
        "document.getElementById('na-created') && document.querySelectorAll('#assignments tbody tr').length === 1",
        "the assignment made",
    )
    .await;
    let href = text(
        &driver,
        "return document.getElementById('na-created').getAttribute('href');",
        vec![],
    )
    .await;
    let a: i64 = href
        .strip_prefix("/class/assignments/")
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("{href}"));
    let made = classroom
        .assignment_for_staff(&staff, a)
        .await
        .expect("the assignment");
    assert_eq!(made.worksheet_id, "ballistic-pendulum");
    assert_eq!(made.title, "Lab 4: the ballistic pendulum");
    assert_eq!(made.team_size, 2);
    assert_eq!(made.attempts, dynlab_classroom::AttemptsPolicy::Worksheet);
    let roles = made.roles.clone().expect("roles");
    assert_eq!(roles.names, dynlab_classroom::POGIL_ROLES);
    assert!(roles.submit.is_empty(), "{roles:?}");
    assert!(made.is_open(dynlab_classroom::now_ms()));
    no_errors(&driver, "the class page").await;
    desktop_screenshot(&driver, "staff-class").await;
    phone_screenshot(&driver, "staff-class-phone").await;

    // ---- Teams and answers, through the library ----------------------------------------
    // Rigid (Ada, Bob): a wrong speed, then both right. Slip (Cyd, Dee) and Solo (Eve):
    // ω in deg/s where rad/s are asked (diagnosed), then right. Fay: no team.
    let ws = worksheet("ballistic-pendulum");
    let s = |name: &str| {
        &students
            .iter()
            .find(|j| j.student.name() == name)
            .expect("a student")
            .student
    };
    let rigid = classroom
        .create_team(s("Ada"), a, "Rigid")
        .await
        .expect("a team");
    classroom
        .join_team(s("Bob"), a, &rigid.code)
        .await
        .expect("joins");
    let slip = classroom
        .create_team(s("Cyd"), a, "Slip")
        .await
        .expect("a team");
    classroom
        .join_team(s("Dee"), a, &slip.code)
        .await
        .expect("joins");
    let solo = classroom
        .create_team(s("Eve"), a, "Solo")
        .await
        .expect("a team");
    let submit = |who: &'static str, q: &'static str, answer: String| {
        let classroom = classroom.clone();
        let student = s(who).clone();
        async move {
            classroom
                .submit(&student, a, q, &answer)
                .await
                .expect("submitted")
                .verdict
        }
    };
    let (omega, _) = key_answer(&ws, rigid.seed, "omega_after");
    let (v, _) = key_answer(&ws, rigid.seed, "v_bullet");
    assert_eq!(
        submit("Ada", "v_bullet", "1 m/s".into()).await.status,
        Status::Wrong
    );
    assert_eq!(submit("Bob", "v_bullet", v).await.status, Status::Correct);
    assert_eq!(
        submit("Ada", "omega_after", omega).await.status,
        Status::Correct
    );
    let mut diagnosis = String::new();
    for (who, team) in [("Cyd", &slip), ("Eve", &solo)] {
        let (_, shown_value) = key_answer(&ws, team.seed, "omega_after");
        let degrees = format!("{:.4}", shown_value * 180.0 / PI);
        let verdict = submit(who, "omega_after", degrees).await;
        assert_eq!(verdict.status, Status::Wrong);
        let d = verdict.diagnosis.expect("diagnosed");
        assert_eq!(d.kind, MistakeKind::DegPerSAsRadPerS);
        diagnosis = d.message;
    }
    for (who, team) in [("Dee", &slip), ("Eve", &solo)] {
        let (omega, _) = key_answer(&ws, team.seed, "omega_after");
        assert_eq!(
            submit(who, "omega_after", omega).await.status,
            Status::Correct
        );
    }
    submit(
        "Cyd",
        "properties",
        "The masses and the swing angle.".into(),
    )
    .await;

    // ---- The assignment page ------------------------------------------------------------
    driver
        .goto(format!("{base}/class/assignments/{a}"))
        .await
        .expect("page");
    wait_ready(&driver, "the assignment page").await;
    assert_eq!(shown(&driver, "#title").await, made.title);
    let in_team = |team: String, student: i64| {
        format!("document.querySelector(\"#team-{team} li[data-student='{student}']\") !== null")
    };
    assert_eq!(
        js(
            &driver,
            &format!("return {};", in_team("none".into(), id_of("Fay"))),
            vec![]
        )
        .await,
        json!(true),
        "Fay is without a team"
    );
    assert_eq!(
        js(
            &driver,
            &format!("return {};", in_team("none".into(), gus.id)),
            vec![]
        )
        .await,
        json!(true),
        "Gus is without a team"
    );
    let book = classroom.gradebook(&staff, a).await.expect("gradebook");
    gradebook_matches(&driver, &book).await;

    // Bob moves from Rigid to Solo with the "move to…" list (the keyboard's way); the
    // API's teams say so.
    set_field(
        &driver,
        &format!("move-{}", id_of("Bob")),
        &solo.id.to_string(),
    )
    .await;
    wait_for(
        &driver,
        &in_team(solo.id.to_string(), id_of("Bob")),
        "Bob in Solo",
    )
    .await;
    assert_eq!(shown(&driver, "#teams-msg").await, "Bob moved to Solo.");
    let (status, body) = fetch(&driver, "GET", &format!("/api/assignments/{a}"), None).await;
    assert_eq!(status, 200, "{body}");
    let members = |team: i64| -> Vec<String> {
        body["teams"]
            .as_array()
            .expect("teams")
            .iter()
            .find(|t| t["id"] == team)
            .expect("the team")["members"]
            .as_array()
            .expect("members")
            .iter()
            .map(|m| m["name"].as_str().unwrap_or("").to_string())
            .collect()
    };
    assert_eq!(members(rigid.id), ["Ada"]);
    assert_eq!(members(solo.id), ["Bob", "Eve"]);

    // Fay into Slip: three in a team of at most two, which the page warns about.
    set_field(
        &driver,
        &format!("move-{}", id_of("Fay")),
        &slip.id.to_string(),
    )
    .await;
    wait_for(
        &driver,
        &format!(
            "document.getElementById('team-{}').classList.contains('over')",
            slip.id
        ),
        "Slip over its size",
    )
    .await;
    assert_eq!(
        shown(&driver, "#teams-warn").await,
        "Over the largest team (2): Slip."
    );
    // Gus dragged onto Rigid (HTML5 drag and drop, the events a mouse makes).
    js(
        &driver,
        "const [student, team] = arguments;
         const li = document.querySelector(`#team-none li[data-student='${student}']`);
         const card = document.getElementById(`team-${team}`);
         const dt = new DataTransfer();
         li.dispatchEvent(new DragEvent('dragstart', {bubbles: true, dataTransfer: dt}));
         card.dispatchEvent(new DragEvent('dragover', {bubbles: true, cancelable: true, dataTransfer: dt}));
         card.dispatchEvent(new DragEvent('drop', {bubbles: true, cancelable: true, dataTransfer: dt}));
         li.dispatchEvent(new DragEvent('dragend', {bubbles: true, dataTransfer: dt}));",
        vec![json!(gus.id), json!(rigid.id)],
    )
    .await;
    wait_for(
        &driver,
        &in_team(rigid.id.to_string(), gus.id),
        "Gus in Rigid",
    )
    .await;
    let teams = classroom.teams(&staff, a).await.expect("teams");
    let rigid_now: Vec<&str> = teams
        .iter()
        .find(|t| t.id == rigid.id)
        .expect("Rigid")
        .members
        .iter()
        .map(|m| m.name.as_str())
        .collect();
    assert_eq!(rigid_now, ["Ada", "Gus"]);

    // A new, empty team.
    set_field(&driver, "team-name", "Pulleys").await;
    click(&driver, "team-add").await;
    wait_for(
        &driver,
        "[...document.querySelectorAll('#teams h3')].some(h => h.textContent === 'Pulleys')",
        "the new team",
    )
    .await;
    let pulleys = classroom
        .teams(&staff, a)
        .await
        .expect("teams")
        .into_iter()
        .find(|t| t.name == "Pulleys")
        .expect("Pulleys");
    assert!(pulleys.members.is_empty());
    assert_eq!(
        shown(&driver, "#teams-msg").await,
        "Team Pulleys made: move students into it."
    );

    // The gradebook follows the teams.
    wait_for(
        &driver,
        &format!(
            "(document.querySelector(\"#student-grades tr[data-student='{}'] td.team\") || {{}}).textContent === 'Rigid'
             && document.querySelector(\"#team-grades tr[data-team='{}']\") !== null",
            gus.id, pulleys.id
        ),
        "the gradebook after the moves",
    )
    .await;
    let book = classroom.gradebook(&staff, a).await.expect("gradebook");
    gradebook_matches(&driver, &book).await;
    let fay = book.students.iter().find(|s| s.name == "Fay").expect("Fay");
    assert_eq!(fay.team.as_deref(), Some("Slip"));
    assert!(fay.total > 0.0, "Fay gets Slip's points");

    // Per question: ω's mean score, the histogram of every counted value (the two deg/s
    // answers, 57 times too large, in the bar at the end), the diagnosed wrong answers.
    let stats = book
        .stats
        .iter()
        .find(|s| s.question == "omega_after")
        .expect("ω's statistics");
    let card = "#stat-omega_after";
    assert_eq!(
        shown(&driver, &format!("{card} dd.mean")).await,
        format!("{} %", (100.0 * stats.mean_score).round())
    );
    assert_eq!(
        shown(&driver, &format!("{card} dd.attempted")).await,
        format!("{} of {}", stats.teams_attempted, book.teams.len())
    );
    let bars = js(
        &driver,
        "return [...document.querySelectorAll(arguments[0] + ' .hist .bar')].map(b => [b.classList.contains('out'), Number(b.dataset.count)]);",
        vec![json!(card)],
    )
    .await;
    let bars = bars.as_array().expect("bars");
    let counted: u64 = bars.iter().map(|b| b[1].as_u64().unwrap_or(0)).sum();
    assert_eq!(counted as usize, stats.values.len(), "{bars:?}");
    let outside: u64 = bars
        .iter()
        .filter(|b| b[0] == json!(true))
        .map(|b| b[1].as_u64().unwrap_or(0))
        .sum();
    assert_eq!(outside, 2, "the deg/s answers outside the bulk: {bars:?}");
    // The wrong answers as the library groups them: both teams' deg/s slips are one
    // mistake (grouped by the diagnosis, though each team has its own numbers).
    let listed = js(
        &driver,
        "return [...document.querySelectorAll(arguments[0] + ' ol.wrong li')].map(l => [
           l.querySelector('.answer').textContent, l.querySelector('.count').textContent,
           (l.querySelector('.diagnosis') || {dataset: {}}).dataset.kind || null,
           (l.querySelector('.diagnosis') || {}).textContent || null]);",
        vec![json!(card)],
    )
    .await;
    let want: Vec<Value> = stats
        .common_wrong
        .iter()
        .map(|w| {
            json!([
                w.answer,
                format!(" × {}", w.count),
                w.diagnosis,
                w.diagnosis_message.as_ref().map(|m| format!("This is {m}"))
            ])
        })
        .collect();
    assert_eq!(listed, json!(want));
    assert_eq!(stats.common_wrong.len(), 1);
    assert_eq!(stats.common_wrong[0].count, 2);
    assert!(
        stats
            .common_wrong
            .iter()
            .all(|w| w.diagnosis.as_deref() == Some("deg_per_s_as_rad_per_s")
                && w.diagnosis_message.as_deref() == Some(diagnosis.as_str())),
        "{:?}",
        stats.common_wrong
    );

    // Slip's work: its numbers and every attempt, the key of the question it got right.
    click(&driver, &format!("open-work-{}", slip.id)).await;
    wait_for(
        &driver,
        "document.getElementById('work').dataset.state === 'ready'",
        "Slip's work",
    )
    .await;
    let work = classroom
        .team_work_staff(&staff, slip.id)
        .await
        .expect("Slip's work");
    let given = js(
        &driver,
        "return [...document.querySelectorAll('#work ul.given li')].map(l => l.textContent);",
        vec![],
    )
    .await;
    let want: Vec<String> = work
        .given
        .iter()
        .map(|g| format!("{} = {}", g.param, g.text))
        .collect();
    assert_eq!(given, json!(want));
    let rows = js(
        &driver,
        "return [...document.querySelectorAll('#work-attempts tbody tr')].map(r => [...r.cells].slice(1, 4).map(c => c.textContent));",
        vec![],
    )
    .await;
    let want: Vec<Vec<String>> = work
        .submissions
        .iter()
        .map(|s| vec![s.student_name.clone(), s.question.clone(), s.answer.clone()])
        .collect();
    assert_eq!(rows, json!(want));
    let verdicts = shown(&driver, "#work-attempts tbody").await;
    assert!(verdicts.contains(&diagnosis), "{verdicts}");
    let key = work
        .submissions
        .iter()
        .find_map(|s| s.verdict["key"].as_str())
        .expect("the key of the question Slip got right");
    assert_eq!(
        shown(&driver, "#work-attempts .key strong").await,
        key,
        "staff see the key once the question is closed"
    );
    no_errors(&driver, "the assignment page").await;
    desktop_screenshot(&driver, "staff-assignment").await;
    phone_screenshot(&driver, "staff-assignment-phone").await;

    // New times: a week later closing, saved and read back by the library.
    js(
        &driver,
        "document.getElementById('times').open = true;",
        vec![],
    )
    .await;
    let expected = js(
        &driver,
        "const d = new Date(Date.now() + 14 * 86400e3); d.setSeconds(0, 0);
         const p = (n) => String(n).padStart(2, '0');
         const v = `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())}T${p(d.getHours())}:${p(d.getMinutes())}`;
         document.getElementById('t-closes').value = v;
         return d.getTime();",
        vec![],
    )
    .await
    .as_i64()
    .expect("ms");
    click(&driver, "t-save").await;
    wait_for(
        &driver,
        "document.getElementById('times-msg').classList.contains('ok')",
        "the new times",
    )
    .await;
    let after = classroom
        .assignment_for_staff(&staff, a)
        .await
        .expect("the assignment");
    assert_eq!(after.closes_at, expected);
    assert_eq!(after.opens_at, made.opens_at);
    no_errors(&driver, "the assignment page").await;

    // The TA, signed in in the same browser: the instructors' parts are hidden (the
    // server refuses them to a TA anyway), the rest is there.
    let (status, body) = fetch(
        &driver,
        "POST",
        "/api/session/login",
        Some(json!({"username": "lee", "password": "another long password"})),
    )
    .await;
    assert_eq!(status, 200, "{body}");
    let hidden = "return [...arguments[0]].map(id => document.getElementById(id).closest('[hidden]') !== null);";
    driver
        .goto(format!("{base}/class/classes/{}", class.id))
        .await
        .expect("page");
    wait_ready(&driver, "the class page, for the TA").await;
    assert_eq!(shown(&driver, "#my-role").await, "a TA");
    assert_eq!(
        js(
            &driver,
            hidden,
            vec![json!([
                "new-code",
                "na-create",
                "staff-add",
                "export",
                "roster-import"
            ])]
        )
        .await,
        json!([true, true, true, true, false])
    );
    driver
        .goto(format!("{base}/class/assignments/{a}"))
        .await
        .expect("page");
    wait_ready(&driver, "the assignment page, for the TA").await;
    assert_eq!(
        js(&driver, hidden, vec![json!(["t-save", "random", "csv"])]).await,
        json!([true, false, false])
    );
    no_errors(&driver, "the TA's pages").await;
    driver.quit().await.expect("quit");
}
