//! The classroom's pages for students (and the door for everyone) in headless Chromium,
//! on a SQLite classroom in a temporary directory: the first instructor's setup link,
//! staff sign-in and a new class; a student joining with the class's code and seeing the
//! personal code once; a team made, its numbers in the form, a wrong answer then a right
//! one with who handed each in; a teammate's answer appearing by itself; a second
//! student joining the team with its code, seeing the team's answers, leaving; signing in
//! again with the personal code; a closed assignment read-only; refusals beside their
//! fields and a 429's wait. Every expected number comes from the library (the
//! worksheet's key for the team's seed), never typed here, and no text the page shows or
//! receives holds a question's key before the question is closed. Screenshots at
//! desktop and phone widths land in `target/screenshots/`.

#[path = "../../web/tests/common/mod.rs"]
mod browser;

use browser::*;
use dynlab_classroom::{Classroom, NewAssignment, Options, Target};
use dynlab_classroom_web::{ClassState, app};
use dynlab_worksheet::{KeyAnswer, Worksheet};
use serde_json::{Value, json};
use std::time::{Duration, Instant};
use thirtyfour::prelude::*;

const PASSWORD: &str = "a long password";

/// The text of the element with this id.
async fn text(driver: &WebDriver, id: &str) -> String {
    js(
        driver,
        "const e = document.getElementById(arguments[0]); return e ? e.textContent : null;",
        vec![json!(id)],
    )
    .await
    .as_str()
    .unwrap_or_else(|| panic!("no #{id}"))
    .to_string()
}

/// True when the element with this id is displayed.
async fn shown(driver: &WebDriver, id: &str) -> bool {
    js(
        driver,
        "const e = document.getElementById(arguments[0]); return Boolean(e && e.getClientRects().length);",
        vec![json!(id)],
    )
    .await
        == json!(true)
}

/// Waits longer than `wait_for` (a refresh that comes every 10 s).
async fn wait_long(driver: &WebDriver, expr: &str, what: &str, seconds: u64) {
    let t0 = Instant::now();
    while js(driver, &format!("return Boolean({expr});"), vec![]).await != json!(true) {
        assert!(
            t0.elapsed() < Duration::from_secs(seconds),
            "timed out after {seconds} s waiting for {what} ({expr})"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
}

/// Opens `/class` and waits for it to know who is signed in.
async fn door(driver: &WebDriver, base: &str) {
    driver.goto(format!("{base}/class")).await.expect("/class");
    wait_for(
        driver,
        "document.body.dataset.state === 'ready'",
        "the classroom page",
    )
    .await;
}

/// Fills the form's fields and submits it with its button; waits for the button to
/// be enabled again (the request answered) or the page to change.
async fn submit(driver: &WebDriver, fields: &[(&str, &str)], button: &str) {
    for (id, value) in fields {
        set_field(driver, id, value).await;
    }
    js(driver, "window.__submitted = true;", vec![]).await;
    click(driver, button).await;
    wait_for(
        driver,
        &format!(
            "!window.__submitted || (document.getElementById('{button}') && !document.getElementById('{button}').disabled)"
        ),
        "the form's answer",
    )
    .await;
    tokio::time::sleep(Duration::from_millis(100)).await;
}

/// Types `text` into the answer box of `q` and presses its button; the verdict shown.
async fn answer(driver: &WebDriver, q: &str, text: &str) -> (String, String) {
    let input = driver
        .find(By::Id(format!("ans-{q}")))
        .await
        .expect("answer box");
    input.clear().await.expect("clear");
    input.send_keys(text).await.expect("type");
    js(
        driver,
        "document.getElementById('verdict-' + arguments[0]).dataset.status = '';",
        vec![json!(q)],
    )
    .await;
    click(driver, &format!("check-{q}")).await;
    wait_for(
        driver,
        &format!(
            "(() => {{ const v = document.getElementById('verdict-{q}');
                return v.dataset.status && !v.classList.contains('checking'); }})()"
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

/// The team's answers shown under `q`: (answer, who line, message) each.
async fn attempts(driver: &WebDriver, q: &str) -> Vec<(String, String, String)> {
    let v = js(
        driver,
        "return [...document.querySelectorAll('#attempts-' + arguments[0] + ' li')].map(li =>
           [li.querySelector('.a-answer').textContent, li.querySelector('.a-who').textContent,
            li.querySelector('.a-message').textContent]);",
        vec![json!(q)],
    )
    .await;
    serde_json::from_value(v).expect("rows")
}

/// Waits for the assignment page to hold the worksheet and a run of the activity.
async fn wait_sheet(driver: &WebDriver) {
    wait_for(
        driver,
        "document.body.dataset.class === 'team' && document.body.dataset.sheet === 'ready' && document.body.dataset.state === 'ready'",
        "the team's worksheet and the run",
    )
    .await;
}

/// The texts a key's value is written as on a page: the key's own text and the value
/// in the shown unit to 4 and 5 significant digits (3 would meet the "g = 9.81" of a question).
fn key_texts(ws: &Worksheet, key: &dynlab_worksheet::Key) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for q in &ws.questions {
        if let Some(KeyAnswer::Numeric { shown, text, .. }) =
            key.answer(&q.id).map(|a| a.answer.clone())
        {
            out.push((q.id.clone(), text.clone()));
            for sig in [4, 5] {
                out.push((q.id.clone(), dynlab_worksheet::fmt_sig(shown, sig)));
            }
        }
    }
    out
}

/// Asserts that no text the page shows, its HTML as served, and the assignment as the
/// API answers the page hold the key of a question in `open`.
async fn holds_no_key(
    driver: &WebDriver,
    path: &str,
    keys: &[(String, String)],
    open: &[&str],
    when: &str,
) {
    let seen = js(
        driver,
        "return Promise.all([
           document.body.innerText,
           fetch(location.href).then(r => r.text()),
           fetch(arguments[0], {credentials: 'same-origin'}).then(r => r.text()),
         ]);",
        vec![json!(path)],
    )
    .await;
    let seen: Vec<String> = serde_json::from_value(seen).expect("texts");
    for (q, k) in keys.iter().filter(|(q, _)| open.contains(&q.as_str())) {
        for (what, t) in ["the page's text", "the page's HTML", "the API's answer"]
            .iter()
            .zip(&seen)
        {
            assert!(
                !t.contains(k.as_str()),
                "{when}: {what} holds the key of {q} ({k}):\n{t}"
            );
        }
    }
}

/// The page at the desktop width, whole, and at a phone's (nothing wider than it) from
/// the element `phone_at` down.
async fn screenshots_of(driver: &WebDriver, name: &str, phone_at: &str) {
    full_screenshot(driver, name).await;
    on_a_phone(driver).await;
    js(
        driver,
        "const e = document.getElementById(arguments[0]); (e || document.body).scrollIntoView();",
        vec![json!(phone_at)],
    )
    .await;
    tokio::time::sleep(Duration::from_millis(200)).await;
    driver
        .screenshot(&screenshots().join(format!("{name}-phone.png")))
        .await
        .expect("screenshot");
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("desktop");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn student_pages_in_headless_chromium() {
    let dir = tempfile::tempdir().expect("a temporary directory");
    // A low rate limit, so that the test meets it (the flow below makes 6 sign-ins).
    let options = Options {
        rate_max: 9,
        ..Options::default()
    };
    let classroom = Classroom::open(&Target::SqliteDir(dir.path().join("data")), options)
        .await
        .expect("a classroom");
    let token = classroom.setup_token().expect("a first start").to_string();
    let state = ClassState::new(classroom.clone(), false).expect("the catalogue");
    let base = serve_app(app(state, dynlab_web::Limits::default())).await;
    let (_guard, driver) = start_driver().await;

    // ---- the setup link -----------------------------------------------------------------
    driver
        .goto(format!("{base}/class/setup"))
        .await
        .expect("setup");
    wait_for(&driver, "document.body.dataset.state === 'ready'", "setup").await;
    assert!(shown(&driver, "setup-refused").await, "no token: refused");
    assert!(
        text(&driver, "refused-why").await.contains("no token"),
        "{}",
        text(&driver, "refused-why").await
    );
    driver
        .goto(format!("{base}/class/setup#{token}"))
        .await
        .expect("setup");
    driver.refresh().await.expect("reload with the fragment");
    wait_for(&driver, "document.body.dataset.state === 'ready'", "setup").await;
    assert!(shown(&driver, "setup-form").await);
    // Two passwords that differ: said beside the second, nothing sent.
    submit(
        &driver,
        &[
            ("setup-username", "gray"),
            ("setup-display", "Prof. Gray"),
            ("setup-password", PASSWORD),
            ("setup-password2", "a long passwore"),
        ],
        "setup-submit",
    )
    .await;
    assert_eq!(
        text(&driver, "err-setup-password2").await,
        "the two passwords differ"
    );
    // A user name the server refuses: beside its field.
    submit(
        &driver,
        &[("setup-username", "g"), ("setup-password2", PASSWORD)],
        "setup-submit",
    )
    .await;
    assert!(
        text(&driver, "err-setup-username")
            .await
            .contains("3 to 64 characters"),
        "{}",
        text(&driver, "err-setup-username").await
    );
    full_screenshot(&driver, "class-setup").await;
    set_field(&driver, "setup-username", "gray").await;
    click(&driver, "setup-submit").await;
    wait_for(
        &driver,
        "location.pathname === '/class' && document.body.dataset.state === 'ready'",
        "the classroom, signed in",
    )
    .await;
    assert!(shown(&driver, "staff").await, "signed in as staff");
    assert!(text(&driver, "staff-hello").await.contains("Prof. Gray"));
    assert!(shown(&driver, "no-classes").await);
    no_errors(&driver, "/class as staff").await;
    // The link works once.
    driver
        .goto(format!("{base}/class/setup#{token}"))
        .await
        .expect("setup");
    driver.refresh().await.expect("reload with the fragment");
    wait_for(&driver, "document.body.dataset.state === 'ready'", "setup").await;
    submit(
        &driver,
        &[
            ("setup-username", "mallory"),
            ("setup-display", "M"),
            ("setup-password", PASSWORD),
            ("setup-password2", PASSWORD),
        ],
        "setup-submit",
    )
    .await;
    wait_for(
        &driver,
        "!document.getElementById('setup-refused').hidden",
        "the refusal",
    )
    .await;
    assert!(text(&driver, "refused-why").await.contains("used already"));

    // ---- the instructor's class, through the library ------------------------------------
    let (staff, _) = classroom
        .login("test", "gray", PASSWORD)
        .await
        .expect("login");
    let class = classroom
        .create_class(&staff, "ME 370")
        .await
        .expect("class");
    let catalog = dynlab_classroom_web::catalog().expect("catalogue");
    let toml = catalog
        .iter()
        .find(|e| e.id == "pendulum-g")
        .expect("pendulum-g")
        .toml
        .clone();
    let now = dynlab_classroom::now_ms();
    let hour = 3_600_000;
    let lab = classroom
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: Some("Lab 3: g from a long pendulum".into()),
                worksheet_toml: toml.clone(),
                opens_at: now - 60_000,
                closes_at: now + 2 * hour,
                team_size: 3,
                attempts: Default::default(),
                roles: None,
            },
        )
        .await
        .expect("assignment");
    let closed = classroom
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: Some("Lab 2: the same, last week".into()),
                // Locked: the team's numbers cannot be changed on its page.
                worksheet_toml: toml.replacen("[worksheet]", "[worksheet]\nlock = true", 1),
                opens_at: now - 3 * hour,
                closes_at: now - hour,
                team_size: 3,
                attempts: Default::default(),
                roles: None,
            },
        )
        .await
        .expect("assignment");
    let ws = Worksheet::load(&toml).expect("the worksheet");

    // ---- staff: sign out, a wrong password, sign in, my classes, a new class ----------------
    door(&driver, &base).await;
    let listed = js(
        &driver,
        "return [...document.querySelectorAll('#my-classes li h3 a')].map(a => [a.textContent, a.getAttribute('href')]);",
        vec![],
    )
    .await;
    assert_eq!(
        listed,
        json!([["ME 370", format!("/class/classes/{}", class.id)]])
    );
    click(&driver, "staff-sign-out").await;
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready' && !document.getElementById('signed-out').hidden",
        "signed out",
    )
    .await;
    submit(
        &driver,
        &[
            ("login-username", "gray"),
            ("login-password", "not it at all"),
        ],
        "login-submit",
    )
    .await;
    let refused = js(
        &driver,
        "return document.querySelector('#login-form .form-error').textContent;",
        vec![],
    )
    .await;
    assert!(
        refused.as_str().unwrap_or("").contains("not authenticated"),
        "{refused}"
    );
    submit(
        &driver,
        &[("login-username", "gray"), ("login-password", PASSWORD)],
        "login-submit",
    )
    .await;
    wait_for(
        &driver,
        "!document.getElementById('staff').hidden",
        "my classes",
    )
    .await;
    assert!(text(&driver, "my-classes").await.contains("ME 370"));
    full_screenshot(&driver, "class-staff-home").await;
    // An empty name: refused beside the field.
    submit(&driver, &[("class-name", "")], "class-submit").await;
    assert!(!text(&driver, "err-class-name").await.is_empty());
    set_field(&driver, "class-name", "ME 371").await;
    click(&driver, "class-submit").await;
    wait_for(
        &driver,
        "location.pathname.startsWith('/class/classes/')",
        "the new class's page",
    )
    .await;
    no_errors(&driver, "a new class").await;
    let classes = classroom.my_classes(&staff).await.expect("classes");
    assert_eq!(classes.len(), 2);
    driver.delete_all_cookies().await.expect("sign out");

    // ---- a student joins ------------------------------------------------------------------------
    door(&driver, &base).await;
    assert!(shown(&driver, "join-form").await);
    assert!(shown(&driver, "rejoin-form").await);
    assert!(shown(&driver, "login-form").await);
    screenshots_of(&driver, "class-signed-out", "join-form").await;
    // A wrong code: said beside the join code.
    submit(
        &driver,
        &[("join-code", "ABC-DEF-GHJ"), ("join-name", "Ada")],
        "join-submit",
    )
    .await;
    assert!(
        text(&driver, "err-join-code")
            .await
            .contains("no class has this join code"),
        "{}",
        text(&driver, "err-join-code").await
    );
    // The code as a student types it: lower case, with dashes.
    let typed = format!("{}-{}", &class.join_code[..3], &class.join_code[3..]).to_lowercase();
    submit(
        &driver,
        &[("join-code", &typed), ("join-name", "Ada")],
        "join-submit",
    )
    .await;
    wait_for(
        &driver,
        "!document.getElementById('student').hidden",
        "my assignments",
    )
    .await;
    assert!(shown(&driver, "rejoin-shown").await, "the personal code");
    let rejoin_code = text(&driver, "rejoin-code").await;
    assert_eq!(rejoin_code.len(), 11, "ABC-DEF-GHJ: {rejoin_code}");
    assert!(
        text(&driver, "rejoin-shown")
            .await
            .contains("Write it down: with it and your name you sign in on another device")
    );
    let listed = js(
        &driver,
        "return [...document.querySelectorAll('#my-assignments li')].map(li =>
           [li.querySelector('h3 a').getAttribute('href'), li.querySelector('.badge').textContent,
            li.querySelector('.team').textContent]);",
        vec![],
    )
    .await;
    assert_eq!(
        listed,
        json!([
            [
                format!("/class/a/{}", lab.id),
                "open",
                "No team yet: make one or join one on the assignment’s page."
            ],
            [
                format!("/class/a/{}", closed.id),
                "closed",
                "No team yet: make one or join one on the assignment’s page."
            ],
        ])
    );
    // The close time in the browser's local time.
    let local = js(
        &driver,
        "return dynClass.when(arguments[0]);",
        vec![json!(lab.closes_at)],
    )
    .await;
    let first = text(&driver, "my-assignments").await;
    assert!(
        first.contains(&format!("Open until {}", local.as_str().expect("a time"))),
        "{first}"
    );
    no_errors(&driver, "joined").await;
    screenshots_of(&driver, "class-joined", "rejoin-shown").await;
    // Shown once: a reload has the assignments, not the code.
    driver.refresh().await.expect("reload");
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready' && !document.getElementById('student').hidden",
        "my assignments",
    )
    .await;
    assert!(!shown(&driver, "rejoin-shown").await, "the code once");

    // ---- the team -----------------------------------------------------------------------------------
    let path = format!("/api/my/assignments/{}", lab.id);
    driver
        .goto(format!("{base}/class/a/{}", lab.id))
        .await
        .expect("assignment");
    wait_for(
        &driver,
        "document.body.dataset.class === 'no-team'",
        "the team panel",
    )
    .await;
    assert!(shown(&driver, "team-panel").await);
    assert!(!shown(&driver, "controls").await, "no form without a team");
    assert!(
        !shown(&driver, "worksheet").await,
        "no questions without a team"
    );
    assert_eq!(
        text(&driver, "title").await,
        "Lab 3: g from a long pendulum"
    );
    screenshots_of(&driver, "class-team-panel", "team-panel").await;
    // A code of no team: beside the code.
    submit(&driver, &[("team-code-in", "ZZZ-ZZZ")], "join-team-submit").await;
    assert!(
        text(&driver, "err-team-code-in")
            .await
            .contains("no team of this assignment has this code")
    );
    submit(
        &driver,
        &[("team-name-in", "Pendulums")],
        "make-team-submit",
    )
    .await;
    wait_sheet(&driver).await;
    no_errors(&driver, "a team made").await;
    let mine: Value = serde_json::from_value(
        js(
            &driver,
            "return fetch(arguments[0]).then(r => r.json());",
            vec![json!(path)],
        )
        .await,
    )
    .expect("json");
    let seed = mine["team"]["seed"].as_u64().expect("a seed");
    let team_code = mine["team"]["code"].as_str().expect("a code").to_string();
    assert_eq!(text(&driver, "team-name").await, "Pendulums");
    assert_eq!(text(&driver, "team-members").await, "Ada (you)");
    assert_eq!(text(&driver, "team-code").await.replace('-', ""), team_code);
    // The team's numbers in the form, each said to be the team's.
    let key = ws.key(seed).expect("the key");
    let sheet = dynlab_web::sheet_json(&ws, seed).expect("the sheet");
    let params = sheet["params"].as_object().expect("params");
    assert!(!params.is_empty());
    let drawn: Vec<String> = ws
        .variant(seed)
        .given
        .iter()
        .map(|g| g.param.clone())
        .collect();
    for (name, value) in params {
        let v = js(
            &driver,
            "return document.getElementById('in-' + arguments[0]).value;",
            vec![json!(name)],
        )
        .await;
        assert_eq!(&v, value, "{name}");
        let note = text(&driver, &format!("team-{name}")).await;
        let whose = if drawn.contains(name) {
            "Your team's number: "
        } else {
            "The worksheet's value: "
        };
        assert_eq!(
            note,
            format!("{whose}{}", value.as_str().expect("text")),
            "{name}"
        );
    }
    // No seed in the URL, nothing kept in this browser, no self-study controls.
    let url = driver.current_url().await.expect("url");
    assert_eq!(url.query(), None, "{url}");
    let kept = js(
        &driver,
        "return Object.keys(localStorage).filter(k => k.startsWith('dynlab.worksheet'));",
        vec![],
    )
    .await;
    assert_eq!(kept, json!([]));
    for absent in ["new-numbers", "ws-seed", "ws-forget"] {
        let there = js(
            &driver,
            "return document.getElementById(arguments[0]) !== null;",
            vec![json!(absent)],
        )
        .await;
        assert_eq!(there, json!(false), "#{absent} on the classroom's page");
    }
    // What if: another amplitude is run, the field says so, Reset returns to the team's.
    let (theta, team_theta) = params
        .iter()
        .find(|(k, _)| drawn.contains(k))
        .map(|(k, v)| (k.clone(), v.as_str().unwrap_or("").to_string()))
        .expect("a drawn parameter");
    let before = runs(&driver).await;
    set_field(&driver, &format!("in-{theta}"), "40 deg").await;
    wait_run(&driver, before).await;
    assert!(
        text(&driver, &format!("team-{theta}"))
            .await
            .starts_with("What if?"),
    );
    assert_eq!(
        js(
            &driver,
            "return document.querySelector('.field[data-param=\"' + arguments[0] + '\"]').classList.contains('what-if');",
            vec![json!(theta)],
        )
        .await,
        json!(true)
    );
    let before = runs(&driver).await;
    click(&driver, "reset").await;
    wait_run(&driver, before).await;
    assert_eq!(text(&driver, "reset").await, "Reset to your team’s numbers");
    let v = js(
        &driver,
        "return document.getElementById('in-' + arguments[0]).value;",
        vec![json!(theta)],
    )
    .await;
    assert_eq!(v, json!(team_theta));
    assert!(
        text(&driver, &format!("team-{theta}"))
            .await
            .starts_with("Your team's number")
    );

    // ---- answers: wrong, then right ------------------------------------------------------------
    let keys = key_texts(&ws, &key);
    let numeric: Vec<&str> = keys.iter().map(|(q, _)| q.as_str()).collect();
    holds_no_key(&driver, &path, &keys, &numeric, "a new team").await;
    let q = "g_small";
    let (si, key_text) = match &key.answer(q).expect("q").answer {
        KeyAnswer::Numeric { si, text, .. } => (*si, text.clone()),
        _ => panic!("numeric"),
    };
    let wrong = format!("{:.3}", 1.5 * si);
    let (status, words) = answer(&driver, q, &wrong).await;
    assert_eq!(status, "wrong", "{words}");
    assert!(words.contains("Attempts used: 1 of"), "{words}");
    wait_for(
        &driver,
        &format!("document.querySelectorAll('#attempts-{q} li').length === 1"),
        "the team's answer listed",
    )
    .await;
    let listed = attempts(&driver, q).await;
    assert_eq!(listed[0].0, wrong);
    assert!(
        listed[0].1.starts_with(" — submitted by Ada (you) at "),
        "{:?}",
        listed[0]
    );
    assert!(words.starts_with(&listed[0].2), "{words} / {:?}", listed[0]);
    let key_shown = js(
        &driver,
        "return document.getElementById('key-' + arguments[0]).hidden;",
        vec![json!(q)],
    )
    .await;
    assert_eq!(key_shown, json!(true), "no key after a wrong answer");
    holds_no_key(&driver, &path, &keys, &numeric, "after a wrong answer").await;
    let right = format!("{si:.4}");
    let (status, words) = answer(&driver, q, &right).await;
    assert_eq!(status, "correct", "{words}");
    assert_eq!(
        text(&driver, &format!("key-{q}")).await,
        format!("Key: {key_text}")
    );
    wait_for(
        &driver,
        &format!("document.querySelectorAll('#attempts-{q} li').length === 2"),
        "both answers listed",
    )
    .await;
    let listed = attempts(&driver, q).await;
    assert_eq!(listed[1].0, right);
    assert!(listed[1].1.contains("submitted by Ada (you)"));
    let open: Vec<&str> = numeric.iter().copied().filter(|x| *x != q).collect();
    holds_no_key(&driver, &path, &keys, &open, "one question closed").await;
    no_errors(&driver, "answers").await;

    // ---- a teammate's answer appears by itself -----------------------------------------------------
    let bob = classroom
        .join("10.0.0.2", &class.join_code, "Bob", None)
        .await
        .expect("Bob joins");
    classroom
        .join_team(&bob.student, lab.id, &team_code)
        .await
        .expect("Bob joins the team");
    let q2 = "period_small";
    let bobs = "3 s";
    let done = classroom
        .submit(&bob.student, lab.id, q2, bobs)
        .await
        .expect("Bob's answer");
    wait_long(
        &driver,
        &format!("document.querySelectorAll('#attempts-{q2} li').length === 1"),
        "Bob's answer on Ada's page",
        25,
    )
    .await;
    let listed = attempts(&driver, q2).await;
    assert_eq!(listed[0].0, bobs);
    assert!(
        listed[0].1.starts_with(" — submitted by Bob at "),
        "{listed:?}"
    );
    assert_eq!(listed[0].2, done.verdict.message);
    assert_eq!(text(&driver, "team-members").await, "Ada (you), Bob");
    let shown_answer = js(
        &driver,
        "return document.getElementById('ans-' + arguments[0]).value;",
        vec![json!(q2)],
    )
    .await;
    assert_eq!(
        shown_answer,
        json!(bobs),
        "the team's last answer in the box"
    );
    assert_eq!(verdict(&driver, q2).await.0, "wrong");
    no_errors(&driver, "a teammate's answer").await;
    js(
        &driver,
        "window.scrollTo(0, 0); document.querySelector('#worksheet .card').scrollTop = 0;",
        vec![],
    )
    .await;
    full_screenshot(&driver, "class-assignment").await;
    on_a_phone(&driver).await;
    for (element, name) in [
        ("team-line", "class-assignment-phone"),
        ("q-g_small", "class-assignment-phone-answers"),
    ] {
        js(
            &driver,
            "document.getElementById(arguments[0]).scrollIntoView();",
            vec![json!(element)],
        )
        .await;
        tokio::time::sleep(Duration::from_millis(200)).await;
        driver
            .screenshot(&screenshots().join(format!("{name}.png")))
            .await
            .expect("screenshot");
    }
    driver
        .set_window_rect(0, 0, 1280, 800)
        .await
        .expect("desktop");

    // ---- a second student on another device joins the team with its code ----------------------------
    driver.delete_all_cookies().await.expect("another device");
    door(&driver, &base).await;
    submit(
        &driver,
        &[("join-code", &class.join_code), ("join-name", "Cyd")],
        "join-submit",
    )
    .await;
    wait_for(
        &driver,
        "!document.getElementById('student').hidden",
        "Cyd's assignments",
    )
    .await;
    driver
        .goto(format!("{base}/class/a/{}", lab.id))
        .await
        .expect("assignment");
    wait_for(
        &driver,
        "document.body.dataset.class === 'no-team'",
        "the team panel",
    )
    .await;
    let typed_team = format!("{}-{}", &team_code[..3], &team_code[3..]).to_lowercase();
    submit(
        &driver,
        &[("team-code-in", &typed_team)],
        "join-team-submit",
    )
    .await;
    wait_sheet(&driver).await;
    wait_for(
        &driver,
        &format!("document.querySelectorAll('#attempts-{q} li').length === 2"),
        "the team's answers",
    )
    .await;
    assert_eq!(text(&driver, "team-members").await, "Ada, Bob, Cyd (you)");
    let listed = attempts(&driver, q).await;
    assert_eq!(
        listed.iter().map(|a| a.0.clone()).collect::<Vec<_>>(),
        vec![wrong.clone(), right.clone()]
    );
    assert!(listed.iter().all(|a| a.1.contains("submitted by Ada at")));
    assert_eq!(verdict(&driver, q).await.0, "correct");
    assert_eq!(
        text(&driver, &format!("key-{q}")).await,
        format!("Key: {key_text}")
    );
    let disabled = js(
        &driver,
        "return document.getElementById('ans-' + arguments[0]).disabled;",
        vec![json!(q)],
    )
    .await;
    assert_eq!(disabled, json!(true), "a closed question");
    assert_eq!(attempts(&driver, q2).await.len(), 1);
    holds_no_key(&driver, &path, &keys, &open, "a second student").await;
    // The same numbers in the form.
    for (name, value) in params {
        let v = js(
            &driver,
            "return document.getElementById('in-' + arguments[0]).value;",
            vec![json!(name)],
        )
        .await;
        assert_eq!(&v, value, "{name} for Cyd");
    }
    no_errors(&driver, "the second student").await;
    // Cyd leaves: the team panel again; the team's answers stay the team's.
    js(&driver, "window.confirm = () => true;", vec![]).await;
    click(&driver, "leave-team").await;
    wait_for(
        &driver,
        "document.body.dataset.class === 'no-team'",
        "the team panel after leaving",
    )
    .await;
    let team = classroom
        .my_team(&bob.student, lab.id)
        .await
        .expect("Bob's team")
        .expect("a team");
    let names: Vec<&str> = team.members.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["Ada", "Bob"]);

    // ---- Ada signs in again with her personal code -------------------------------------------------
    door(&driver, &base).await;
    click(&driver, "student-sign-out").await;
    wait_for(
        &driver,
        "document.body.dataset.state === 'ready' && !document.getElementById('signed-out').hidden",
        "signed out",
    )
    .await;
    submit(
        &driver,
        &[
            ("rejoin-join-code", &class.join_code),
            ("rejoin-name", "Ada"),
            ("rejoin-code-in", "222-222-222"),
        ],
        "rejoin-submit",
    )
    .await;
    let refused = js(
        &driver,
        "return document.querySelector('#rejoin-form .form-error').textContent;",
        vec![],
    )
    .await;
    assert!(
        refused
            .as_str()
            .unwrap_or("")
            .contains("no student of that name with that code"),
        "{refused}"
    );
    submit(
        &driver,
        &[("rejoin-code-in", &rejoin_code.to_lowercase())],
        "rejoin-submit",
    )
    .await;
    wait_for(
        &driver,
        "!document.getElementById('student').hidden",
        "Ada's assignments",
    )
    .await;
    assert!(!shown(&driver, "rejoin-shown").await);
    assert!(
        text(&driver, "my-assignments")
            .await
            .contains("Team Pendulums: Ada, Bob")
    );
    full_screenshot(&driver, "class-my-assignments").await;

    // ---- a closed assignment: read-only ---------------------------------------------------------
    driver
        .goto(format!("{base}/class/a/{}", closed.id))
        .await
        .expect("closed assignment");
    wait_for(
        &driver,
        "document.body.dataset.class === 'no-team'",
        "the team panel",
    )
    .await;
    submit(&driver, &[("team-name-in", "Late")], "make-team-submit").await;
    wait_sheet(&driver).await;
    assert!(shown(&driver, "ws-closed").await);
    assert!(
        text(&driver, "ws-closed")
            .await
            .contains("the questions are read-only")
    );
    let enabled = js(
        &driver,
        "return [...document.querySelectorAll('#questions input, #questions textarea, #questions select, #questions button')].filter(e => !e.disabled).length;",
        vec![],
    )
    .await;
    assert_eq!(enabled, json!(0), "nothing to answer with");
    assert!(text(&driver, "a-when").await.contains("Closed since"));
    // The worksheet locks the team's numbers: their fields are read-only, their sliders off.
    let locked = js(
        &driver,
        "return [...document.querySelectorAll('#params .field.locked')].map(f => { \
           const name = f.dataset.param; \
           const slider = document.getElementById('sl-' + name); \
           return [name, document.getElementById('in-' + name).readOnly, !slider || slider.disabled, \
                   document.getElementById('team-' + name).textContent]; });",
        vec![],
    )
    .await;
    let locked = locked.as_array().expect("a list").clone();
    assert!(locked.len() >= 2, "{locked:?}");
    for f in &locked {
        assert_eq!((&f[1], &f[2]), (&json!(true), &json!(true)), "{f}");
        assert!(
            f[3].as_str()
                .unwrap_or("")
                .contains("fixed by the worksheet"),
            "{f}"
        );
    }
    no_errors(&driver, "a closed assignment").await;
    js(
        &driver,
        "document.getElementById('worksheet').scrollIntoView();",
        vec![],
    )
    .await;
    full_screenshot(&driver, "class-assignment-closed").await;

    // ---- too many sign-ins: the wait is said -------------------------------------------------------------
    driver.delete_all_cookies().await.expect("signed out");
    door(&driver, &base).await;
    let mut said = String::new();
    for _ in 0..12 {
        submit(
            &driver,
            &[
                ("rejoin-join-code", &class.join_code),
                ("rejoin-name", "Ada"),
                ("rejoin-code-in", "222-222-222"),
            ],
            "rejoin-submit",
        )
        .await;
        said = js(
            &driver,
            "return document.querySelector('#rejoin-form .form-error').textContent;",
            vec![],
        )
        .await
        .as_str()
        .unwrap_or("")
        .to_string();
        if said.starts_with("Too many attempts") {
            break;
        }
    }
    assert!(
        said.starts_with("Too many attempts: try again in "),
        "{said}"
    );
    assert!(said.ends_with(" min.") || said.ends_with(" s."), "{said}");
    no_errors(&driver, "rate limited").await;
    driver.quit().await.expect("quit");
}
