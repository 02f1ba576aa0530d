//! Submit latency under a class's load, through the real HTTP server:
//!
//!     cargo run --release -p dynlab-classroom-web --example http_submit_load -- TARGET [STUDENTS] [ANSWERS] [CONNECTIONS] [SPREAD_S]
//!
//! TARGET is an empty data directory (SQLite) or a `postgres://` URL of an empty
//! database. The server is the one `dynlab serve` runs (`dynlab_web::server::serve` of
//! `dynlab_classroom_web::app`, `Options::default()`, a multi-threaded runtime with a
//! worker per core), in this process on 127.0.0.1:0. Over HTTP, an instructor sets up a
//! class and an assignment; STUDENTS (default 400) join, each from a loopback address of
//! their own (the join limit per address is the shipping one), in teams of 4; then each
//! submits ANSWERS (default 10) through `POST /api/my/assignments/{id}/submit`, from
//! CONNECTIONS (default 64) client threads, each on one kept-alive connection. With
//! SPREAD_S > 0 the submissions start evenly over that many seconds (open loop: 120 is
//! the issue's case, 400 × 10 in two minutes); with 0 all at once (a burst, as many in
//! flight as connections).
//!
//! Prints the latency of a submit as a client sees it (request written to answer read)
//! at p50, p99 and max, the errors (any answer but a 200, any failed connection), the
//! rate, the five slowest with when they started, and how many attempts the teams'
//! work then holds. The storage-only twin, without
//! HTTP, is `dynlab-classroom`'s `submit_load` example; the numbers are in
//! docs/classroom.md.

#[path = "../tests/support/http.rs"]
mod http;

use dynlab_classroom::{Classroom, Options, Target, now_ms};
use http::{Conn, Session};
use serde_json::{Value, json};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The storage benchmark's worksheet: two numeric questions of 20 attempts each, so
/// every one of a team's 40 answers counts.
const WORKSHEET: &str = r#"
[worksheet]
id = "load"
activity = "pendulum-g"
[variant.L]
range = [4, 6]
step = 0.1
unit = "m"
[[questions]]
id = "T"
text = "T?"
value = "period_small"
unit = "s"
attempts = 20
[[questions]]
id = "T2"
text = "2T?"
value = "2*period_small"
unit = "s"
attempts = 20
"#;

fn arg<T: std::str::FromStr>(args: &[String], i: usize, name: &str, default: T) -> T {
    args.get(i).map_or(default, |s| {
        s.parse()
            .unwrap_or_else(|_| panic!("{name}: not a number: {s}"))
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let target = Target::parse(
        args.get(1)
            .expect("TARGET: an empty data directory or a postgres:// URL"),
    );
    let n: usize = arg(&args, 2, "STUDENTS", 400);
    let answers: usize = arg(&args, 3, "ANSWERS", 10);
    let connections: usize = arg(&args, 4, "CONNECTIONS", 64);
    let spread: f64 = arg(&args, 5, "SPREAD_S", 0.0);

    // The server, as `dynlab serve` builds it (crates/cli/src/serve.rs).
    let runtime = tokio::runtime::Runtime::new().expect("a runtime");
    let (addr, token, classroom) = runtime.block_on(async {
        let classroom = Classroom::open(&target, Options::default())
            .await
            .expect("open the classroom");
        let token = classroom
            .setup_token()
            .expect("an empty database (no instructor yet)")
            .to_string();
        let state = dynlab_classroom_web::ClassState::new(classroom.clone(), false)
            .expect("the compiled-in worksheets");
        let app = dynlab_classroom_web::app(state, dynlab_web::Limits::default());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .expect("a port");
        let addr = listener.local_addr().expect("its address");
        tokio::spawn(dynlab_web::server::serve(listener, app));
        (addr, token, classroom)
    });

    let (staff, join_code, assignment) = set_up(addr, &token);
    let students = join(addr, &join_code, assignment, n);

    // The submissions: (round, student) in order, each with its start time.
    let start = Instant::now() + Duration::from_millis(100);
    let total = n * answers;
    let jobs: Arc<Vec<(usize, usize, Instant)>> = Arc::new(
        (0..answers)
            .flat_map(|round| (0..n).map(move |i| (round, i)))
            .enumerate()
            .map(|(k, (round, i))| {
                let at = start + Duration::from_secs_f64(spread * k as f64 / total as f64);
                (round, i, at)
            })
            .collect(),
    );
    let next = Arc::new(AtomicUsize::new(0));
    let path = Arc::new(format!("/api/my/assignments/{assignment}/submit"));
    let workers: Vec<_> = (0..connections)
        .map(|_| {
            let (jobs, next, students, path) =
                (jobs.clone(), next.clone(), students.clone(), path.clone());
            std::thread::spawn(move || {
                let mut conn = Conn::new(addr);
                let mut latencies = Vec::new();
                let mut errors = Vec::new();
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(round, i, at)) = jobs.get(k) else {
                        break;
                    };
                    std::thread::sleep(at.saturating_duration_since(Instant::now()));
                    let question = if round % 2 == 0 { "T" } else { "T2" };
                    let body = json!({"question": question, "answer": format!("{} s", 3 + round)});
                    let t0 = Instant::now();
                    let answer = conn.post(&path, Some(&students[i]), &body);
                    latencies.push((t0.elapsed(), t0.saturating_duration_since(start)));
                    match answer {
                        Ok(a) if a.status == 200 && a.body["id"].is_i64() => {}
                        Ok(a) => errors.push(format!("{} {}", a.status, a.body)),
                        Err(e) => errors.push(e.to_string()),
                    }
                }
                (latencies, errors)
            })
        })
        .collect();
    let mut latencies = Vec::with_capacity(total);
    let mut errors = Vec::new();
    for w in workers {
        let (l, e) = w.join().expect("a client thread");
        latencies.extend(l);
        errors.extend(e);
    }
    let elapsed = start.elapsed();

    // What is stored afterwards: every team's attempts, as the instructor sees them.
    let mut conn = Conn::new(addr);
    let book = conn
        .get(
            &format!("/api/assignments/{assignment}/gradebook"),
            Some(&staff),
        )
        .expect("the gradebook")
        .ok("GET /api/assignments/{id}/gradebook");
    let stored: usize = book["teams"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|t| t["team_id"].as_i64())
        .map(|team| {
            let path = format!("/api/teams/{team}/work");
            let work = conn
                .get(&path, Some(&staff))
                .expect("a team's work")
                .ok(&path);
            work["submissions"].as_array().map_or(0, Vec::len)
        })
        .sum();

    // (latency, when it started), slowest last.
    latencies.sort();
    let q = |p: f64| latencies[((latencies.len() as f64 - 1.0) * p) as usize].0;
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "{:?} over HTTP: {total} submissions ({n} students × {answers}, {connections} kept-alive connections, spread over {spread} s) \
         in {:.1} s = {:.0}/s; latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms; {} errors; {stored} stored",
        classroom.backend(),
        elapsed.as_secs_f64(),
        total as f64 / elapsed.as_secs_f64(),
        ms(q(0.5)),
        ms(q(0.99)),
        ms(latencies.last().expect("at least one submission").0),
        errors.len(),
    );
    let slowest: Vec<String> = latencies
        .iter()
        .rev()
        .take(5)
        .map(|(d, at)| format!("{:.0} ms at {:.1} s", ms(*d), at.as_secs_f64()))
        .collect();
    println!("  slowest: {}", slowest.join(", "));
    for e in errors.iter().take(5) {
        println!("  error: {e}");
    }
    runtime.block_on(classroom.close());
}

/// The instructor's setup over HTTP: their account, a class, an assignment open for an
/// hour with teams of 4. Returns the staff session, the join code and the assignment's id.
fn set_up(addr: SocketAddr, token: &str) -> (Session, String, i64) {
    let mut conn = Conn::new(addr);
    let setup = conn
        .post(
            "/api/session/setup",
            None,
            &json!({"token": token, "username": "prof", "display_name": "P", "password": "a long password"}),
        )
        .expect("setup");
    let staff = setup.session().expect("a staff session");
    let class = conn
        .post("/api/classes", Some(&staff), &json!({"name": "Load"}))
        .expect("a class")
        .ok("POST /api/classes");
    let now = now_ms();
    let a = conn
        .post(
            &format!("/api/classes/{}/assignments", class["id"]),
            Some(&staff),
            &json!({"worksheet_toml": WORKSHEET, "opens_at": now - 1000,
                    "closes_at": now + 3_600_000, "team_size": 4, "roles": null}),
        )
        .expect("an assignment")
        .ok("POST /api/classes/{id}/assignments");
    let join_code = class["join_code"]
        .as_str()
        .expect("a join code")
        .to_string();
    (
        staff,
        join_code,
        a["id"].as_i64().expect("an assignment id"),
    )
}

/// `n` students join, each from a loopback address of their own, and form teams of 4
/// (the first makes it, the others join with its code); 8 teams at a time.
fn join(addr: SocketAddr, code: &str, assignment: i64, n: usize) -> Arc<Vec<Session>> {
    let teams = n.div_ceil(4);
    let parallel = 8;
    let threads: Vec<_> = (0..parallel)
        .map(|p| {
            let code = code.to_string();
            std::thread::spawn(move || {
                let mut joined = Vec::new();
                for team in (p..teams).step_by(parallel) {
                    let mut team_code = Value::Null;
                    for i in team * 4..(team * 4 + 4).min(n) {
                        let mut conn = Conn::from(addr, phone(i));
                        let answer = conn
                            .post(
                                "/api/session/join",
                                None,
                                &json!({"join_code": code, "name": format!("Student {i}")}),
                            )
                            .expect("join");
                        let session = answer.session().expect("a student session");
                        let body = if team_code.is_null() {
                            json!({"name": format!("Team {team}")})
                        } else {
                            json!({"code": team_code})
                        };
                        let t = conn
                            .post(
                                &format!("/api/my/assignments/{assignment}/team"),
                                Some(&session),
                                &body,
                            )
                            .expect("a team")
                            .ok("POST /api/my/assignments/{id}/team");
                        team_code = t["team"]["code"].clone();
                        joined.push((i, session));
                    }
                }
                joined
            })
        })
        .collect();
    let mut all: Vec<(usize, Session)> = threads
        .into_iter()
        .flat_map(|t| t.join().expect("a joining thread"))
        .collect();
    all.sort_by_key(|(i, _)| *i);
    Arc::new(all.into_iter().map(|(_, s)| s).collect())
}

/// Student `i`'s own loopback address (127.0.1.1 onwards).
fn phone(i: usize) -> IpAddr {
    IpAddr::V4(Ipv4Addr::new(
        127,
        0,
        1 + (i / 250) as u8,
        (i % 250) as u8 + 1,
    ))
}
