//! The classroom as it ships: the real `dynlab serve` binary, real sockets, on SQLite
//! and on PostgreSQL.
//!
//! - **Nothing acknowledged is lost** (`kill_9_mid_burst_*`): a class of 24 students in
//!   6 teams submits as fast as 8 connections allow; the server is killed with SIGKILL
//!   after 300 answers were acknowledged with a 200; a new server on the same database
//!   has every acknowledged attempt in its team's work, for the staff and for the team,
//!   and every old session cookie still signs its holder in.
//! - **Replicas share everything** (`two_replicas_on_one_postgres_share_sessions_and_work`):
//!   two servers on one PostgreSQL database; a student who joined on one submits on the
//!   other with the same cookie and CSRF token, and each sees what the other stored.
//! - **The join limit counts per address** (`joins_are_limited_per_client_address`): the
//!   shipping limit, which the other tests meet by joining from addresses of their own
//!   (the whole of 127.0.0.0/8 is loopback on Linux; see the client's notes).
//!
//! PostgreSQL is the classroom crate's throwaway test cluster (its `tests/common`, used
//! here as is), or `DYNLAB_TEST_POSTGRES`.

#![cfg(target_os = "linux")]

#[path = "../../classroom/tests/common/mod.rs"]
mod common;
#[path = "../../classroom-web/tests/support/http.rs"]
mod http;

use common::{Backend, fresh};
use dynlab_classroom::Target;
use http::{Conn, Session};
use serde_json::{Value, json};
use std::collections::{BTreeMap, BTreeSet};
use std::io::{BufRead, BufReader};
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, mpsc};

/// A running `dynlab serve`, killed (SIGKILL) when dropped.
struct Server {
    child: Child,
    addr: SocketAddr,
    /// The lines it prints after its first two.
    rest: mpsc::Receiver<String>,
}

impl Server {
    /// Starts `dynlab serve --addr 127.0.0.1:0` on `target` and reads the address from
    /// its first line; the second says where the classroom is stored.
    fn start(target: &Target) -> Server {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_dynlab"));
        cmd.args(["serve", "--addr", "127.0.0.1:0"]);
        match target {
            Target::SqliteDir(dir) => cmd.arg("--data").arg(dir),
            Target::Postgres(url) => cmd.args(["--database", url]),
        };
        let mut child = cmd
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("dynlab serve starts");
        let mut out = BufReader::new(child.stdout.take().expect("its stdout"));
        let mut line = String::new();
        let mut next = |line: &mut String| {
            line.clear();
            if out.read_line(line).unwrap_or(0) == 0 {
                panic!("dynlab serve stopped before it printed its address and storage");
            }
        };
        next(&mut line);
        let addr: SocketAddr = line
            .strip_prefix("dynlab serving on http://")
            .and_then(|r| r.split('/').next())
            .and_then(|a| a.parse().ok())
            .unwrap_or_else(|| panic!("not the serving line: {line:?}"));
        next(&mut line);
        assert!(line.starts_with("classroom stored in "), "{line:?}");
        // The rest is read as it comes, so the server never blocks on a full pipe.
        let (tx, rest) = mpsc::channel();
        std::thread::spawn(move || {
            for line in out.lines().map_while(Result::ok) {
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        Server { child, addr, rest }
    }

    /// The one-time setup token of the link a first start prints.
    fn setup_token(&self) -> String {
        for line in self.rest.iter() {
            if let Some(token) = line.split("/class/setup#").nth(1) {
                return token.trim().to_string();
            }
        }
        panic!("the server printed no setup link");
    }

    /// `kill -9` (std's `Child::kill` is SIGKILL on Unix), and waits for it to die.
    fn kill(&mut self) {
        let _ = self.child.kill();
        let status = self.child.wait().expect("the server is reaped");
        assert!(!status.success(), "{status:?}");
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A student as the tests keep them: the browser's session, and the team.
struct Student {
    id: i64,
    name: String,
    session: Session,
    team: i64,
}

/// A class set up over HTTP: the first instructor, a class, a pendulum-g assignment
/// open for an hour with teams of 4.
struct Class {
    staff: Session,
    join_code: String,
    assignment: i64,
}

const PASSWORD: &str = "a long password";

fn set_up_class(conn: &mut Conn, token: &str) -> Class {
    let staff = conn
        .post(
            "/api/session/setup",
            None,
            &json!({"token": token, "username": "prof", "display_name": "Prof. P", "password": PASSWORD}),
        )
        .expect("setup");
    assert_eq!(staff.status, 200, "{}", staff.body);
    let cookie = staff.header("set-cookie").unwrap_or_default().to_string();
    assert!(cookie.contains("HttpOnly"), "{cookie}");
    let staff = staff.session().expect("a session cookie and a CSRF token");
    let class = conn
        .post("/api/classes", Some(&staff), &json!({"name": "Dynamics"}))
        .expect("a class")
        .ok("POST /api/classes");
    let now = dynlab_classroom::now_ms();
    let assignment = conn
        .post(
            &format!("/api/classes/{}/assignments", class["id"]),
            Some(&staff),
            &json!({"worksheet": "pendulum-g", "opens_at": now - 60_000,
                    "closes_at": now + 3_600_000, "team_size": 4, "roles": null}),
        )
        .expect("an assignment")
        .ok("POST /api/classes/{id}/assignments");
    Class {
        staff,
        join_code: class["join_code"]
            .as_str()
            .expect("a join code")
            .to_string(),
        assignment: assignment["id"].as_i64().expect("an assignment id"),
    }
}

/// A loopback address of student `i`'s own (127.0.1.0 onwards), as if from a phone.
fn phone(i: usize) -> IpAddr {
    IpAddr::V4(Ipv4Addr::new(
        127,
        0,
        1 + (i / 250) as u8,
        (i % 250) as u8 + 1,
    ))
}

/// `n` students join over HTTP, each from an address of their own, and form teams of 4:
/// the first of every four makes the team, the others join it with its code.
fn join_in_teams(addr: SocketAddr, class: &Class, n: usize) -> Vec<Student> {
    let mut students: Vec<Student> = Vec::new();
    let mut code = String::new();
    for i in 0..n {
        let mut conn = Conn::from(addr, phone(i));
        let name = format!("Student {i}");
        let joined = conn
            .post(
                "/api/session/join",
                None,
                &json!({"join_code": class.join_code, "name": name}),
            )
            .expect("join");
        let session = joined.session().expect("a student session");
        let joined = joined.ok("POST /api/session/join");
        assert!(joined["rejoin_code"].is_string(), "{joined}");
        let body = if i % 4 == 0 {
            json!({"name": format!("Team {}", i / 4)})
        } else {
            json!({"code": code})
        };
        let team = conn
            .post(
                &format!("/api/my/assignments/{}/team", class.assignment),
                Some(&session),
                &body,
            )
            .expect("a team")
            .ok("POST /api/my/assignments/{id}/team");
        code = team["team"]["code"]
            .as_str()
            .expect("a team code")
            .to_string();
        students.push(Student {
            id: joined["id"].as_i64().expect("a student id"),
            name,
            session,
            team: team["team"]["id"].as_i64().expect("a team id"),
        });
    }
    students
}

/// The ids of the submissions of a team's work.
fn submission_ids(work: &Value) -> BTreeSet<i64> {
    work["submissions"]
        .as_array()
        .unwrap_or_else(|| panic!("no submissions in {work}"))
        .iter()
        .map(|s| s["id"].as_i64().expect("a submission id"))
        .collect()
}

/// An answer of submission `k`: the two numeric questions of pendulum-g in turn, each
/// with a spread of values (most of them wrong, so attempts run out and later answers
/// are stored as not counted: every one is still stored and acknowledged).
fn answer(k: usize) -> Value {
    if k.is_multiple_of(2) {
        json!({"question": "period_small", "answer": format!("{:.2} s", 4.0 + (k % 80) as f64 * 0.01)})
    } else {
        json!({"question": "g_small", "answer": format!("{:.2} m/s^2", 9.0 + (k % 80) as f64 * 0.02)})
    }
}

const STUDENTS: usize = 24;
const THREADS: usize = 8;
const ACKS_BEFORE_KILL: usize = 300;

fn kill_9_mid_burst(backend: Backend) {
    let db = fresh(backend);
    let mut server = Server::start(&db.target);
    let token = server.setup_token();
    let mut conn = Conn::new(server.addr);
    let class = set_up_class(&mut conn, &token);
    let students = Arc::new(join_in_teams(server.addr, &class, STUDENTS));
    let teams: BTreeSet<i64> = students.iter().map(|s| s.team).collect();
    assert_eq!(teams.len(), STUDENTS / 4);

    // The burst: each thread submits for its students in turn, on one kept-alive
    // connection, and sends (team, id) of every answer acknowledged with a 200.
    let killed = Arc::new(AtomicBool::new(false));
    let (tx, acks) = mpsc::channel::<(i64, i64)>();
    let submitters: Vec<_> = (0..THREADS)
        .map(|t| {
            let (students, killed, tx, addr) =
                (students.clone(), killed.clone(), tx.clone(), server.addr);
            let path = format!("/api/my/assignments/{}/submit", class.assignment);
            std::thread::spawn(move || -> Result<(), String> {
                let mut conn = Conn::new(addr);
                let mine: Vec<&Student> = students.iter().skip(t).step_by(THREADS).collect();
                for k in 0.. {
                    let s = mine[k % mine.len()];
                    match conn.post(&path, Some(&s.session), &answer(k * THREADS + t)) {
                        Ok(a) if a.status == 200 => {
                            let id = a.body["id"]
                                .as_i64()
                                .ok_or(format!("no id in {}", a.body))?;
                            if tx.send((s.team, id)).is_err() {
                                return Ok(());
                            }
                        }
                        // After the kill, the requests in flight fail: that is expected.
                        _ if killed.load(Ordering::SeqCst) => return Ok(()),
                        Ok(a) => return Err(format!("a submit answered {} {}", a.status, a.body)),
                        Err(e) => return Err(format!("a submit failed before the kill: {e}")),
                    }
                }
                Ok(())
            })
        })
        .collect();
    drop(tx);
    let mut acked: Vec<(i64, i64)> = Vec::new();
    while acked.len() < ACKS_BEFORE_KILL {
        match acks.recv() {
            Ok(ack) => acked.push(ack),
            Err(_) => break, // every submitter stopped: their errors are reported below
        }
    }
    killed.store(true, Ordering::SeqCst);
    server.kill();
    for s in submitters {
        if let Err(e) = s.join().expect("a submitter panicked") {
            panic!("{backend:?}: {e}");
        }
    }
    acked.extend(acks.try_iter()); // answers that arrived before the kill
    assert!(
        acked.len() >= ACKS_BEFORE_KILL,
        "{backend:?}: {}",
        acked.len()
    );

    // A new server on the same database, the old cookies.
    let server = Server::start(&db.target);
    let mut conn = Conn::new(server.addr);
    let me = conn
        .get("/api/session", Some(&class.staff))
        .expect("session");
    let me = me.ok("GET /api/session (staff)");
    assert_eq!(
        (me["signed_in"].as_bool(), me["kind"].as_str()),
        (Some(true), Some("staff"))
    );
    for s in students.iter() {
        let me = conn
            .get("/api/session", Some(&s.session))
            .expect("session")
            .ok("GET /api/session (student)");
        assert_eq!(
            me["signed_in"],
            json!(true),
            "{backend:?}: {} signed out",
            s.name
        );
        assert_eq!(
            (me["id"].as_i64(), me["name"].as_str()),
            (Some(s.id), Some(s.name.as_str()))
        );
    }
    let mut acked_by_team: BTreeMap<i64, BTreeSet<i64>> = BTreeMap::new();
    for (team, id) in &acked {
        acked_by_team.entry(*team).or_default().insert(*id);
    }
    let mut stored_total = 0;
    for &team in &teams {
        let path = format!("/api/teams/{team}/work");
        let as_staff =
            submission_ids(&conn.get(&path, Some(&class.staff)).expect("work").ok(&path));
        let member = students.iter().find(|s| s.team == team).expect("a member");
        let as_member = submission_ids(
            &conn
                .get(&path, Some(&member.session))
                .expect("work")
                .ok(&path),
        );
        assert_eq!(as_staff, as_member, "{backend:?}: team {team}");
        let acked = acked_by_team.get(&team).cloned().unwrap_or_default();
        let lost: Vec<_> = acked.difference(&as_staff).collect();
        assert!(
            lost.is_empty(),
            "{backend:?}: team {team} lost acknowledged {lost:?}"
        );
        stored_total += as_staff.len();
    }
    // Beyond the acknowledged ones, at most the one request of each thread that was in
    // flight at the kill was stored.
    assert!(
        stored_total <= acked.len() + THREADS,
        "{backend:?}: {stored_total} stored, {} acknowledged",
        acked.len()
    );
    // The old CSRF tokens still hold: a student hands in one more answer.
    let s = &students[0];
    let more = conn
        .post(
            &format!("/api/my/assignments/{}/submit", class.assignment),
            Some(&s.session),
            &answer(0),
        )
        .expect("submit")
        .ok("a submit after the restart");
    assert!(more["id"].as_i64() > acked.iter().map(|a| a.1).max());
    println!(
        "{backend:?}: {} acknowledged before kill -9, {stored_total} stored, none lost",
        acked.len()
    );
}

#[test]
fn kill_9_mid_burst_loses_nothing_acknowledged_sqlite() {
    kill_9_mid_burst(Backend::Sqlite);
}

#[test]
fn kill_9_mid_burst_loses_nothing_acknowledged_postgres() {
    kill_9_mid_burst(Backend::Postgres);
}

#[test]
fn two_replicas_on_one_postgres_share_sessions_and_work() {
    let db = fresh(Backend::Postgres);
    let a = Server::start(&db.target);
    let b = Server::start(&db.target);
    let token = a.setup_token();
    let (mut on_a, mut on_b) = (Conn::new(a.addr), Conn::new(b.addr));
    let class = set_up_class(&mut on_a, &token);
    let path = |p: &str| format!("/api/my/assignments/{}{p}", class.assignment);

    // A student joins on A, and makes a team and submits on B with A's cookie and token.
    let joined = on_a
        .post(
            "/api/session/join",
            None,
            &json!({"join_code": class.join_code, "name": "Ada"}),
        )
        .expect("join");
    let ada = joined.session().expect("a session");
    let team = on_b
        .post(&path("/team"), Some(&ada), &json!({"name": "Replicas"}))
        .expect("team")
        .ok("a team made on B");
    let team_id = team["team"]["id"].as_i64().expect("a team id");
    let submitted = on_b
        .post(&path("/submit"), Some(&ada), &answer(0))
        .expect("submit")
        .ok("a submit on B");
    let id = submitted["id"].as_i64().expect("a submission id");

    // A sees the team and the attempt.
    let mine = on_a
        .get(&path(""), Some(&ada))
        .expect("my assignment")
        .ok("GET /api/my/assignments/{id} on A");
    assert_eq!(mine["team"]["id"].as_i64(), Some(team_id), "{mine}");
    assert_eq!(submission_ids(&mine["work"]), BTreeSet::from([id]));
    let work = on_a
        .get(&format!("/api/teams/{team_id}/work"), Some(&ada))
        .expect("work")
        .ok("GET /api/teams/{id}/work on A");
    assert_eq!(submission_ids(&work), BTreeSet::from([id]));

    // The instructor signs in on B and finds the attempt in the gradebook.
    let login = on_b
        .post(
            "/api/session/login",
            None,
            &json!({"username": "prof", "password": PASSWORD}),
        )
        .expect("login");
    let prof_b = login.session().expect("a staff session on B");
    let book = on_b
        .get(
            &format!("/api/assignments/{}/gradebook", class.assignment),
            Some(&prof_b),
        )
        .expect("gradebook")
        .ok("GET /api/assignments/{id}/gradebook on B");
    let row = book["teams"]
        .as_array()
        .and_then(|t| t.iter().find(|t| t["team_id"].as_i64() == Some(team_id)))
        .unwrap_or_else(|| panic!("team {team_id} not in {book}"));
    assert_eq!(
        row["questions"]["period_small"]["attempts"],
        json!(1),
        "{row}"
    );

    // A team the instructor makes on B is on A's list.
    on_b.post(
        &format!("/api/assignments/{}/teams", class.assignment),
        Some(&prof_b),
        &json!({"name": "Made on B"}),
    )
    .expect("a staff team")
    .ok("POST /api/assignments/{id}/teams on B");
    let listed = on_a
        .get(
            &format!("/api/assignments/{}", class.assignment),
            Some(&class.staff),
        )
        .expect("assignment")
        .ok("GET /api/assignments/{id} on A");
    let names: BTreeSet<&str> = listed["teams"]
        .as_array()
        .expect("teams")
        .iter()
        .filter_map(|t| t["name"].as_str())
        .collect();
    assert_eq!(names, BTreeSet::from(["Made on B", "Replicas"]));

    // Signing out on B ends the session on A too.
    on_b.post("/api/session/logout", Some(&ada), &json!({}))
        .expect("logout")
        .ok("logout on B");
    let me = on_a.get("/api/session", Some(&ada)).expect("session");
    assert_eq!(me.ok("GET /api/session on A")["signed_in"], json!(false));
}

/// The join limit per client address: 20 wrong codes per 10 minutes
/// (`dynlab_classroom::Options::rate_max`, `rate_window`), then a 429 with Retry-After
/// even for the right code, while a student on another address still joins; joins with
/// the right code are not guesses (a lecture hall behind one NAT joins at once).
#[test]
fn joins_are_limited_per_client_address() {
    let db = fresh(Backend::Sqlite);
    let server = Server::start(&db.target);
    let token = server.setup_token();
    let class = set_up_class(&mut Conn::new(server.addr), &token);
    let join = |conn: &mut Conn, name: &str| {
        conn.post(
            "/api/session/join",
            None,
            &json!({"join_code": class.join_code, "name": name}),
        )
        .expect("join")
    };
    let mut shared = Conn::from(server.addr, phone(0));
    for i in 0..25 {
        let joined = join(&mut shared, &format!("Student {i}"));
        assert_eq!(joined.status, 200, "join {i}: {}", joined.body);
    }
    for i in 0..20 {
        let guess = shared
            .post(
                "/api/session/join",
                None,
                &json!({"join_code": "WRONGCODE", "name": format!("Guess {i}")}),
            )
            .expect("join");
        assert_eq!(guess.status, 401, "guess {i}: {}", guess.body);
    }
    let refused = join(&mut shared, "Student 25");
    assert_eq!(refused.status, 429, "{}", refused.body);
    let retry: u64 = refused
        .header("retry-after")
        .and_then(|s| s.parse().ok())
        .expect("a Retry-After in seconds");
    assert!((1..=600).contains(&retry), "{retry}");
    let elsewhere = join(&mut Conn::from(server.addr, phone(1)), "Student 25");
    assert_eq!(elsewhere.status, 200, "{}", elsewhere.body);
}
