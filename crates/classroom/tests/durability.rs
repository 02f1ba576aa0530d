//! Nothing acknowledged is lost: a child process submits in a burst and prints the id of
//! each submission as soon as `submit` returns; the parent `kill -9`s it mid-burst,
//! reopens the database, and finds every printed id. On SQLite and on PostgreSQL.
//!
//! The child is this same test binary, re-executed with `DYNLAB_DURABILITY_CHILD` set
//! (so no extra binary target is needed); this file has a plain `main` for that reason.

mod common;

use common::{Backend, WORKSHEET, fresh};
use dynlab_classroom::{AttemptsPolicy, Caller, Classroom, NewAssignment, Options, Target, now_ms};
use std::io::{BufRead, BufReader, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn main() {
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("a runtime");
    if let Ok(spec) = std::env::var("DYNLAB_DURABILITY_CHILD") {
        rt.block_on(child(&spec));
        return;
    }
    let mut passed = 0;
    for b in [Backend::Sqlite, Backend::Postgres] {
        let (acked, found) = rt.block_on(parent(b));
        println!(
            "durability {b:?}: {acked} acknowledged before kill -9, all {found} found after reopening"
        );
        passed += 1;
    }
    println!("durability: {passed} passed, 0 failed");
}

fn target_string(t: &Target) -> String {
    match t {
        Target::SqliteDir(d) => d.display().to_string(),
        Target::Postgres(u) => u.clone(),
    }
}

async fn parent(b: Backend) -> (usize, usize) {
    let db = fresh(b);
    let c = db.open().await;
    let token = c.setup_token().unwrap().to_string();
    let (staff, _) = c
        .redeem_setup(&token, "prof", "P", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&staff, "C").await.unwrap();
    let a = c
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: None,
                worksheet_toml: WORKSHEET.into(),
                opens_at: now_ms() - 60_000,
                closes_at: now_ms() + 3_600_000,
                team_size: 4,
                attempts: AttemptsPolicy::Worksheet,
                roles: None,
            },
        )
        .await
        .unwrap();
    let j = c.join("x", &class.join_code, "S", None).await.unwrap();
    let team = c.create_team(&j.student, a.id, "T").await.unwrap();
    c.close().await;

    let spec = format!(
        "{}\n{}\n{}",
        target_string(&db.target),
        j.session.token,
        a.id
    );
    let mut child = Command::new(std::env::current_exe().unwrap())
        .env("DYNLAB_DURABILITY_CHILD", &spec)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("the child");
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel::<i64>();
    let reader = std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines() {
            let Ok(line) = line else { break };
            if let Some(id) = line.strip_prefix("ack ").and_then(|s| s.parse().ok()) {
                let _ = tx.send(id);
            }
        }
    });
    // Let the burst run until 150 acknowledgements (or 60 s), then kill -9 it mid-burst.
    let start = Instant::now();
    let mut acked = Vec::new();
    while acked.len() < 150 && start.elapsed() < Duration::from_secs(60) {
        if let Ok(id) = rx.recv_timeout(Duration::from_millis(100)) {
            acked.push(id);
        }
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "the child stopped before it was killed"
    );
    child.kill().expect("kill -9"); // SIGKILL on Unix
    let status = child.wait().unwrap();
    assert!(!status.success());
    reader.join().unwrap();
    acked.extend(rx.try_iter()); // lines printed before the kill
    assert!(
        acked.len() >= 150,
        "only {} acknowledged in 60 s",
        acked.len()
    );

    let c = db.open_with(Options::default()).await;
    let (staff, _) = c.login("x", "prof", "a long password").await.unwrap();
    let stored: std::collections::BTreeSet<i64> = c
        .team_work_staff(&staff, team.id)
        .await
        .unwrap()
        .submissions
        .iter()
        .map(|s| s.id)
        .collect();
    let missing: Vec<i64> = acked
        .iter()
        .copied()
        .filter(|id| !stored.contains(id))
        .collect();
    assert!(
        missing.is_empty(),
        "{b:?}: acknowledged but lost: {missing:?}"
    );
    // The session survived too.
    assert!(matches!(
        c.authenticate(&j.session.token).await,
        Ok(Caller::Student(_))
    ));
    c.close().await;
    (acked.len(), acked.len())
}

/// Submits forever from 4 concurrent tasks, printing each acknowledged id.
async fn child(spec: &str) {
    let mut parts = spec.splitn(3, '\n');
    let (target, token, assignment) = (
        parts.next().unwrap(),
        parts.next().unwrap().to_string(),
        parts.next().unwrap().parse::<i64>().unwrap(),
    );
    let c = Classroom::open(&Target::parse(target), Options::default())
        .await
        .unwrap();
    let Caller::Student(student) = c.authenticate(&token).await.unwrap() else {
        panic!("not a student session")
    };
    let mut tasks = Vec::new();
    for k in 0..4 {
        let c = c.clone();
        let student = student.clone();
        tasks.push(tokio::spawn(async move {
            for i in 0u64.. {
                let text = format!("{} s", 1 + (i * 4 + k) % 97);
                let sub = c.submit(&student, assignment, "T", &text).await.unwrap();
                let mut out = std::io::stdout().lock();
                writeln!(out, "ack {}", sub.id).unwrap();
                out.flush().unwrap();
            }
        }));
    }
    for t in tasks {
        t.await.unwrap();
    }
}
