//! A team room in three headless Chromium sessions on one SQLite classroom: the three
//! members see each other arrive; a parameter one changes appears in the others' forms;
//! a draft one types appears in the others' answer boxes with who typed it; a member
//! whose connection is cut (a proxy in front of their browser drops every connection)
//! types a draft, comes back, and the others get it; only the recorder may hand in, and
//! the recorder's answer appears on the others' pages at once (the periodic refresh is
//! once a minute while the room is live); a note reaches the thread; the instructor's
//! live view follows the team's questions (working, then correct), gets a raised hand,
//! answers it and sends a hint that the team reads, and opens the team's room read-only,
//! where a member's draft appears as it is typed; every team's report prints (a PDF
//! through the browser) with the answers, roles, notes and hints; and a member of
//! another team sees none of it, nor the team's report. Screenshots at desktop and phone widths land in
//! `target/screenshots/`.

#[path = "../../web/tests/common/mod.rs"]
mod browser;

use browser::*;
use dynlab_classroom::{Classroom, NewAssignment, Options, Roles, Target};
use dynlab_classroom_web::{ClassState, app};
use dynlab_worksheet::{KeyAnswer, Worksheet};
use serde_json::json;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use thirtyfour::prelude::*;

/// A TCP forwarder to the server that the test can cut: while cut, every forwarded
/// connection is dropped and new ones are closed at once (a member's network gone).
struct Cuttable {
    addr: String,
    cut: Arc<AtomicBool>,
}

async fn cuttable(upstream: String) -> Cuttable {
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    let cut = Arc::new(AtomicBool::new(false));
    let flag = cut.clone();
    tokio::spawn(async move {
        loop {
            let Ok((mut inbound, _)) = listener.accept().await else {
                return;
            };
            if flag.load(Ordering::SeqCst) {
                continue; // dropped: closed
            }
            let upstream = upstream.clone();
            let flag = flag.clone();
            tokio::spawn(async move {
                let Ok(mut outbound) = tokio::net::TcpStream::connect(&upstream).await else {
                    return;
                };
                let copy = tokio::io::copy_bidirectional(&mut inbound, &mut outbound);
                let watch = async {
                    while !flag.load(Ordering::SeqCst) {
                        tokio::time::sleep(Duration::from_millis(50)).await;
                    }
                };
                tokio::select! {
                    _ = copy => {}
                    _ = watch => {} // both streams dropped: the connection is gone
                }
            });
        }
    });
    Cuttable { addr, cut }
}

/// Signs the browser in with a session token (the cookie the join would set) and
/// opens the assignment's page; waits for the sheet, the run and the live room.
async fn sign_in(driver: &WebDriver, base: &str, token: &str) {
    driver.goto(format!("{base}/class")).await.unwrap();
    driver.delete_all_cookies().await.unwrap();
    let mut c = thirtyfour::Cookie::new("dynlab_session", token.to_string());
    c.path = Some("/".into());
    c.http_only = Some(true);
    driver.add_cookie(c).await.unwrap();
}

async fn open_as(driver: &WebDriver, base: &str, token: &str, assignment: i64) {
    sign_in(driver, base, token).await;
    driver
        .goto(format!("{base}/class/a/{assignment}"))
        .await
        .unwrap();
    wait_for(
        driver,
        "document.body.dataset.class === 'team' && document.body.dataset.sheet === 'ready' && document.body.dataset.state === 'ready' && document.body.dataset.room === 'live'",
        "the team's sheet, its run and the live room",
    )
    .await;
}

/// Waits at most `seconds` for the expression (tighter than `wait_for`'s 15 s).
async fn within(driver: &WebDriver, seconds: f64, expr: &str, what: &str) {
    let t0 = Instant::now();
    while js(driver, &format!("return Boolean({expr});"), vec![]).await != json!(true) {
        assert!(
            t0.elapsed().as_secs_f64() < seconds,
            "not within {seconds} s: {what} ({expr})"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

async fn text_of(driver: &WebDriver, id: &str) -> String {
    js(
        driver,
        "const e = document.getElementById(arguments[0]); return e ? e.textContent : '';",
        vec![json!(id)],
    )
    .await
    .as_str()
    .unwrap_or_default()
    .to_string()
}

/// Types into an answer box key by key, as a student does.
async fn type_into(driver: &WebDriver, id: &str, text: &str) {
    let input = driver.find(By::Id(id)).await.unwrap();
    input.clear().await.unwrap();
    input.send_keys(text).await.unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn three_members_share_one_room() {
    let dir = tempfile::tempdir().unwrap();
    let classroom = Classroom::open(
        &Target::SqliteDir(dir.path().into()),
        Options {
            rate_max: 10_000,
            ..Options::default()
        },
    )
    .await
    .unwrap();
    let token = classroom.setup_token().unwrap().to_string();
    let (staff, _) = classroom
        .redeem_setup(&token, "gray", "Prof. Gray", "a long password")
        .await
        .unwrap();
    let class = classroom.create_class(&staff, "ME 370").await.unwrap();
    let toml = dynlab_classroom_web::catalog()
        .unwrap()
        .into_iter()
        .find(|e| e.id == "pendulum-g")
        .unwrap()
        .toml;
    let now = dynlab_classroom::now_ms();
    let a = classroom
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: Some("Lab 3: g from a long pendulum".into()),
                worksheet_toml: toml.clone(),
                opens_at: now - 60_000,
                closes_at: now + 3_600_000,
                team_size: 4,
                attempts: Default::default(),
                roles: Some(Roles::pogil()),
            },
        )
        .await
        .unwrap();
    let mut joined = Vec::new();
    for name in ["Ada", "Ben", "Cyd", "Dee"] {
        joined.push(
            classroom
                .join("10.1.0.1", &class.join_code, name, None)
                .await
                .unwrap(),
        );
    }
    let team = classroom
        .create_team(&joined[0].student, a.id, "Pendulums")
        .await
        .unwrap();
    for j in &joined[1..3] {
        classroom
            .join_team(&j.student, a.id, &team.code)
            .await
            .unwrap();
    }
    classroom
        .create_team(&joined[3].student, a.id, "Springs")
        .await
        .unwrap();
    let base = serve_app(app(
        ClassState::new(classroom.clone(), false).unwrap(),
        dynlab_web::Limits::default(),
    ))
    .await;
    let proxy = cuttable(base.trim_start_matches("http://").to_string()).await;
    let cyd_base = format!("http://{}", proxy.addr);

    let (_g1, ada) = start_driver().await;
    let (_g2, ben) = start_driver().await;
    let (_g3, cyd) = start_driver().await;
    let (_g4, prof) = start_driver().await;
    // The instructor's live view, open before the team arrives.
    let (_, staff_session) = classroom
        .login("10.1.0.9", "gray", "a long password")
        .await
        .unwrap();
    sign_in(&prof, &base, &staff_session.token).await;
    prof.goto(format!("{base}/class/assignments/{}/live", a.id))
        .await
        .unwrap();
    wait_for(
        &prof,
        "document.body.dataset.live === 'live' && document.querySelectorAll('#grid tbody tr').length === 2",
        "the live view with both teams",
    )
    .await;
    let cell = |q: &str| {
        format!(
            "(document.querySelector(`#grid tr[data-team='Pendulums'] td[data-q='{q}']`) || {{}}).dataset?.state"
        )
    };
    open_as(&ada, &base, &joined[0].session.token, a.id).await;
    open_as(&ben, &base, &joined[1].session.token, a.id).await;
    open_as(&cyd, &cyd_base, &joined[2].session.token, a.id).await;

    // ---- presence and roles: Ada manager + spokesperson, Ben recorder, Cyd skeptic ----
    for d in [&ada, &ben, &cyd] {
        within(
            d,
            5.0,
            "['Ada', 'Ben', 'Cyd'].every((n) => document.querySelector(`#room-line .here[data-who='${n}']`))",
            "all three here",
        )
        .await;
    }
    let roles = text_of(&ada, "room-roles").await;
    assert!(
        roles.contains("you — manager, spokesperson")
            && roles.contains("Ben — recorder")
            && roles.contains("Cyd — skeptic"),
        "{roles}"
    );
    assert!(
        text_of(&ada, "room-submit-note")
            .await
            .contains("Only the recorder (Ben) hands in answers")
    );
    assert_eq!(text_of(&ben, "room-submit-note").await, "");

    // ---- a parameter Ada changes appears in the others' forms, and they run it ----------
    let before = [runs(&ben).await, runs(&cyd).await];
    set_field(&ada, "in-theta0", "12 deg").await;
    for (d, n) in [(&ben, before[0]), (&cyd, before[1])] {
        within(
            d,
            5.0,
            &format!(
                "document.getElementById('in-theta0').value === '12 deg' && Number(document.body.dataset.runs) > {n}"
            ),
            "Ada's θ0 in the form, run",
        )
        .await;
    }

    // ---- Ada overlays the run and stops the animation at 3 s: the others follow ----------
    click(&ada, "overlay").await;
    js(
        &ada,
        "const s = document.getElementById('scrub'); s.value = String(Math.floor(Number(s.max) / 3)); s.dispatchEvent(new Event('input', {bubbles: true}));",
        vec![],
    )
    .await;
    let ada_t = js(
        &ada,
        "return document.getElementById('scrub').getAttribute('aria-valuetext');",
        vec![],
    )
    .await;
    for d in [&ben, &cyd] {
        within(
            d,
            5.0,
            &format!(
                "!document.getElementById('clear-overlay').disabled && document.getElementById('play').textContent === 'Play' && document.getElementById('scrub').getAttribute('aria-valuetext') === {ada_t}"
            ),
            "Ada's overlay and the animation stopped at her time",
        )
        .await;
    }

    // ---- a draft Ben types appears in the others' answer boxes, with his name -----------
    type_into(&ben, "ans-period_small", "4.7 s").await;
    for d in [&ada, &cyd] {
        within(
            d,
            5.0,
            "document.getElementById('ans-period_small').value === '4.7 s' && document.getElementById('draft-by-period_small').textContent.includes('Ben')",
            "Ben's draft",
        )
        .await;
    }
    within(
        &prof,
        5.0,
        &format!("{} === 'working'", cell("period_small")),
        "the live view: Pendulums working on period_small",
    )
    .await;
    assert!(
        text_of(&prof, "grid")
            .await
            .contains("Ada — manager, spokesperson")
    );

    // ---- Cyd's network goes; she types; it comes back; the others get her draft ----------
    proxy.cut.store(true, Ordering::SeqCst);
    within(
        &cyd,
        10.0,
        "document.body.dataset.room === 'offline'",
        "Cyd offline",
    )
    .await;
    within(
        &cyd,
        2.0,
        "document.getElementById('room-status').textContent === 'Reconnecting…'",
        "the page says so",
    )
    .await;
    type_into(&cyd, "ans-period_numeric", "4.71 s").await;
    tokio::time::sleep(Duration::from_millis(800)).await;
    // Not arrived: she is offline.
    assert_eq!(
        js(
            &ada,
            "return document.getElementById('ans-period_numeric').value;",
            vec![]
        )
        .await,
        json!("")
    );
    // Kept in her browser while offline.
    let pending = js(
        &cyd,
        "return localStorage.getItem(Object.keys(localStorage).find((k) => k.endsWith('-pending')));",
        vec![],
    )
    .await;
    assert!(
        pending.as_str().unwrap_or("").contains("4.71 s"),
        "{pending}"
    );
    proxy.cut.store(false, Ordering::SeqCst);
    within(
        &cyd,
        20.0,
        "document.body.dataset.room === 'live'",
        "Cyd back",
    )
    .await;
    for d in [&ada, &ben] {
        within(
            d,
            5.0,
            "document.getElementById('ans-period_numeric').value === '4.71 s'",
            "Cyd's offline draft",
        )
        .await;
    }

    // ---- only the recorder hands in; the others see the answer at once ------------------
    js(
        &ada,
        "document.getElementById('check-period_small').click();",
        vec![],
    )
    .await;
    within(
        &ada,
        5.0,
        "document.getElementById('verdict-period_small').textContent.includes('only the recorder (Ben)')",
        "Ada refused: not the recorder",
    )
    .await;
    let ws = Worksheet::load(&toml).unwrap();
    let key = ws.key(team.seed as u64).unwrap();
    let Some(KeyAnswer::Numeric { text: right, .. }) =
        key.answer("period_small").map(|k| k.answer.clone())
    else {
        panic!("period_small is numeric");
    };
    type_into(&ben, "ans-period_small", &right).await;
    js(
        &ben,
        "document.getElementById('check-period_small').click();",
        vec![],
    )
    .await;
    within(
        &ben,
        5.0,
        "document.getElementById('verdict-period_small').dataset.status === 'correct'",
        "Ben's answer right",
    )
    .await;
    for d in [&ada, &cyd] {
        within(
            d,
            3.0,
            "document.querySelector('#attempts-period_small .attempt.correct') && document.getElementById('verdict-period_small').dataset.status === 'correct'",
            "Ben's answer on a teammate's page at once",
        )
        .await;
    }
    within(
        &prof,
        5.0,
        &format!("{} === 'correct'", cell("period_small")),
        "the live view: period_small correct",
    )
    .await;

    // ---- a raised hand reaches the instructor, who answers it and sends a hint ------------
    click(&ada, "room-hand").await;
    within(
        &prof,
        5.0,
        "document.querySelector(\"#hands li[data-team='Pendulums']\")",
        "Ada's hand in the queue",
    )
    .await;
    within(
        &ben,
        5.0,
        "document.getElementById('room-hand-note').textContent.includes('Hand raised by Ada')",
        "the team sees its hand up",
    )
    .await;
    full_screenshot(&prof, "room-live-view").await;
    click(&prof, &format!("answer-hand-{}", team.id)).await;
    within(
        &ada,
        5.0,
        "document.getElementById('room-hand-note').textContent === ''",
        "the hand lowered",
    )
    .await;
    let hint_box = format!("msg-{}", team.id);
    set_field(&prof, &hint_box, "Look at θ0 in radians").await;
    js(
        &prof,
        "document.getElementById(arguments[0]).form.requestSubmit();",
        vec![json!(hint_box)],
    )
    .await;
    for d in [&ada, &ben, &cyd] {
        within(
            d,
            5.0,
            "document.getElementById('room-messages').textContent.includes('Prof. Gray: Look at θ0 in radians')",
            "the instructor's hint",
        )
        .await;
    }

    // ---- a note reaches the thread ----------------------------------------------------------
    js(
        &cyd,
        "document.getElementById('notes-g_small').open = true;",
        vec![],
    )
    .await;
    set_field(&cyd, "note-in-g_small", "g = 4π²L/T², with L in metres").await;
    click(&cyd, "note-add-g_small").await;
    for d in [&ada, &ben] {
        within(
            d,
            5.0,
            "document.querySelector('#notes-g_small .note-item') && document.querySelector('#notes-g_small .n-text').textContent === 'g = 4π²L/T², with L in metres'",
            "Cyd's note",
        )
        .await;
    }
    full_screenshot(&ada, "room-desktop").await;
    on_a_phone(&ada).await;
    full_screenshot(&ada, "room-phone").await;

    // ---- the instructor makes Cyd the recorder from the live view: the team sees it --------
    click(&prof, &format!("roles-{}", team.id)).await;
    wait_for(
        &prof,
        "!document.getElementById('roles-panel').hidden",
        "the roles editor",
    )
    .await;
    for (sid, role, on) in [
        (joined[1].student.student_id(), "recorder", false),
        (joined[1].student.student_id(), "skeptic", true),
        (joined[2].student.student_id(), "skeptic", false),
        (joined[2].student.student_id(), "recorder", true),
    ] {
        js(
            &prof,
            "document.getElementById(arguments[0]).checked = arguments[1];",
            vec![json!(format!("role-{sid}-{role}")), json!(on)],
        )
        .await;
    }
    click(&prof, "roles-give").await;
    within(
        &prof,
        5.0,
        "document.getElementById('roles-msg').textContent.startsWith('Given')",
        "the roles given",
    )
    .await;
    for d in [&ada, &ben, &cyd] {
        within(
            d,
            5.0,
            "document.getElementById('room-roles').textContent.includes('recorder') && /Cyd|you/.test(document.getElementById('room-roles').textContent.split('recorder')[0].split(';').pop())",
            "Cyd the recorder on every page",
        )
        .await;
    }
    assert!(
        text_of(&ben, "room-submit-note")
            .await
            .contains("Only the recorder (Cyd)")
    );
    assert_eq!(text_of(&cyd, "room-submit-note").await, "");

    // ---- the instructor opens the team's room from the live view, read-only ----------------
    let room_href = js(
        &prof,
        "return document.getElementById(arguments[0]).getAttribute('href');",
        vec![json!(format!("room-link-{}", team.id))],
    )
    .await;
    prof.goto(format!("{base}{}", room_href.as_str().unwrap()))
        .await
        .unwrap();
    wait_for(
        &prof,
        "document.body.dataset.class === 'team' && document.body.dataset.sheet === 'ready' && document.body.dataset.room === 'live'",
        "the team's room, watched",
    )
    .await;
    within(
        &prof,
        5.0,
        "document.getElementById('ans-period_numeric').value === '4.71 s' && document.getElementById('in-theta0').value === '12 deg'",
        "the team's draft and parameters in the watched room",
    )
    .await;
    let open_inputs = js(
        &prof,
        "return [...document.querySelectorAll('#questions .answer-line input, #questions .answer-line textarea, #questions button.check')].filter(e => !e.disabled).length;",
        vec![],
    )
    .await;
    assert_eq!(
        open_inputs,
        json!(0),
        "the staff's view of the room is read-only"
    );
    assert!(
        text_of(&prof, "ws-closed")
            .await
            .contains("watching team Pendulums")
    );
    type_into(&ada, "ans-g_small", "9.79 m/s^2").await;
    within(
        &prof,
        5.0,
        "document.getElementById('ans-g_small').value === '9.79 m/s^2'",
        "Ada's new draft on the watching instructor's page",
    )
    .await;
    full_screenshot(&prof, "room-watched").await;

    // ---- the team's report, and every team's for the instructor, printable -------------------
    prof.goto(format!("{base}/class/assignments/{}/reports", a.id))
        .await
        .unwrap();
    wait_for(
        &prof,
        "document.body.dataset.state === 'ready'",
        "the reports",
    )
    .await;
    let reports = js(
        &prof,
        "return [...document.querySelectorAll('article.report')].map((r) => [r.dataset.team, r.innerText]);",
        vec![],
    )
    .await;
    let reports = reports.as_array().unwrap();
    assert_eq!(reports.len(), 2);
    assert_eq!(reports[0][0], json!("Pendulums"));
    let ours = reports[0][1].as_str().unwrap();
    for expected in [
        "Ben",
        "recorder",
        right.as_str(),
        "correct",
        "Cyd: g = 4π²L/T², with L in metres",
        "Prof. Gray: Look at θ0 in radians",
    ] {
        assert!(
            ours.contains(expected),
            "the report lacks {expected:?}:\n{ours}"
        );
    }
    let pdf = prof
        .print_page(thirtyfour::common::print::PrintParameters::default())
        .await
        .expect("printed");
    assert!(
        pdf.starts_with(b"%PDF") && pdf.len() > 10_000,
        "{} bytes",
        pdf.len()
    );
    std::fs::write(screenshots().join("room-reports.pdf"), &pdf).unwrap();
    full_screenshot(&prof, "room-reports").await;
    // A member reads the team's own from the page's link.
    let href = js(
        &ada,
        "return document.getElementById('team-report').getAttribute('href');",
        vec![],
    )
    .await;
    assert_eq!(href, json!(format!("/class/teams/{}/report", team.id)));

    // ---- a member of another team sees none of it ------------------------------------------
    open_as(&cyd, &base, &joined[3].session.token, a.id).await;
    let seen = js(
        &cyd,
        "return [document.getElementById('team-name').textContent, document.getElementById('room-line').textContent, document.getElementById('ans-period_small').value, document.body.innerText.includes('4.71 s'), document.body.innerText.includes('4π²L'), document.body.innerText.includes('Look at θ0')];",
        vec![],
    )
    .await;
    assert_eq!(seen[0], json!("Springs"));
    let line = seen[1].as_str().unwrap();
    assert!(
        line.contains("Dee") && !line.contains("Ada") && !line.contains("Ben"),
        "{line}"
    );
    assert_eq!(seen[2], json!(""));
    assert_eq!(
        (seen[3].clone(), seen[4].clone(), seen[5].clone()),
        (json!(false), json!(false), json!(false))
    );
    // …nor its report.
    cyd.goto(format!("{base}/class/teams/{}/report", team.id))
        .await
        .unwrap();
    wait_for(&cyd, "document.body.dataset.state === 'error'", "refused").await;
    assert_eq!(
        text_of(&cyd, "status").await,
        "No such team or assignment among yours."
    );
    assert_eq!(
        js(
            &cyd,
            "return document.querySelectorAll('article.report').length;",
            vec![]
        )
        .await,
        json!(0)
    );
    for d in [&ada, &ben, &prof] {
        no_errors(d, "the room").await;
    }
}
