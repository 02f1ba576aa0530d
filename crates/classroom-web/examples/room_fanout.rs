//! Team rooms under a lecture's load: the fan-out latency from one member's change to
//! the other members receiving it, through real `dynlab serve` processes.
//!
//!     cargo build --release -p dynlab
//!     cargo run --release -p dynlab-classroom-web --example room_fanout -- TARGET [REPLICAS] [ROOMS] [SECONDS]
//!
//! TARGET is an empty data directory (SQLite; REPLICAS must be 1) or a `postgres://`
//! URL of an empty database (REPLICAS 1 or 2: two servers over one database, the rooms'
//! events through LISTEN/NOTIFY). The class is set up through the library (an
//! instructor, ROOMS teams of 4 students, default 100, each with a session); then
//! REPLICAS `target/release/dynlab serve` processes start on loopback ports, every
//! student opens their team's room over a WebSocket (member k of a team on server
//! k mod REPLICAS, so on two replicas every change crosses between them), and for
//! SECONDS (default 30) each room changes once a second: a member (in turn) sends a
//! draft, and the other three record when the event arrives. Prints the fan-out
//! latency p50, p99 and max over every (change, receiver) pair, the receipts missing,
//! and each server's resident memory at rest, with every room open, and after the run
//! (VmRSS from /proc), per connection it holds. The numbers are in docs/classroom.md.

use dynlab_classroom::{AttemptsPolicy, Classroom, NewAssignment, Options, Target, now_ms};
use futures_util::{SinkExt, StreamExt};
use serde_json::{Value, json};
use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::{Message, client::IntoClientRequest};

const WORKSHEET: &str = r#"
[worksheet]
id = "fanout"
activity = "pendulum-g"
[[questions]]
id = "T"
text = "T?"
value = "period_small"
unit = "s"
"#;
const MEMBERS: usize = 4;

fn arg<T: std::str::FromStr>(args: &[String], i: usize, default: T) -> T {
    args.get(i).and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// A `dynlab serve` child and its address.
struct Server {
    child: Child,
    addr: String,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn start_server(target: &Target) -> Server {
    let bin = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../target/release/dynlab");
    assert!(
        bin.exists(),
        "{} is missing: cargo build --release -p dynlab first",
        bin.display()
    );
    let mut cmd = Command::new(bin);
    cmd.args(["serve", "--addr", "127.0.0.1:0"]);
    match target {
        Target::SqliteDir(d) => cmd.arg("--data").arg(d),
        Target::Postgres(url) => cmd.arg("--database").arg(url),
    };
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("dynlab serve starts");
    let out = child.stdout.take().unwrap();
    let mut lines = BufReader::new(out).lines();
    let addr = loop {
        let line = lines.next().expect("a line").expect("stdout");
        if let Some(rest) = line.strip_prefix("dynlab serving on http://") {
            break rest.split('/').next().unwrap().to_string();
        }
    };
    // Keep reading its stdout so the server never blocks on a full pipe.
    std::thread::spawn(move || for _ in lines {});
    Server { child, addr }
}

fn rss_kib(pid: u32) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse().ok())
        })
        .unwrap_or(0)
}

fn pct(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[tokio::main(flavor = "multi_thread")]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let target = Target::parse(
        args.get(1)
            .expect("TARGET: a data directory or a postgres:// URL"),
    );
    let replicas: usize = arg(&args, 2, 1);
    let rooms: usize = arg(&args, 3, 100);
    let seconds: u64 = arg(&args, 4, 30);
    assert!(
        replicas == 1 || matches!(target, Target::Postgres(_)),
        "two replicas need PostgreSQL (SQLite's events are in-process)"
    );

    // ---- the class, through the library ----------------------------------------------------
    let c = Classroom::open(
        &target,
        Options {
            rate_max: 1_000_000,
            ..Options::default()
        },
    )
    .await
    .expect("the classroom opens");
    let token = c.setup_token().expect("an empty database").to_string();
    let (staff, _) = c
        .redeem_setup(&token, "bench", "Bench", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&staff, "Fan-out").await.unwrap();
    let a = c
        .create_assignment(
            &staff,
            class.id,
            &NewAssignment {
                title: None,
                worksheet_toml: WORKSHEET.into(),
                opens_at: now_ms() - 1000,
                closes_at: now_ms() + 3_600_000,
                team_size: MEMBERS as u32,
                attempts: AttemptsPolicy::Worksheet,
                roles: None,
            },
        )
        .await
        .unwrap();
    let mut teams = Vec::new(); // (team id, member tokens)
    for r in 0..rooms {
        let mut tokens = Vec::new();
        let mut team = None;
        for m in 0..MEMBERS {
            let j = c
                .join("10.9.0.1", &class.join_code, &format!("s{r}-{m}"), None)
                .await
                .unwrap();
            match &team {
                None => {
                    team = Some(
                        c.create_team(&j.student, a.id, &format!("t{r}"))
                            .await
                            .unwrap(),
                    )
                }
                Some(t) => {
                    c.join_team(&j.student, a.id, &t.code).await.unwrap();
                }
            }
            tokens.push(j.session.token);
        }
        teams.push((team.unwrap().id, tokens));
    }
    c.close().await;

    // ---- the servers -------------------------------------------------------------------------
    let servers: Vec<Server> = (0..replicas).map(|_| start_server(&target)).collect();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let rest: Vec<u64> = servers.iter().map(|s| rss_kib(s.child.id())).collect();

    // ---- every member in their room --------------------------------------------------------------
    type Sent = Arc<Mutex<HashMap<(usize, u64), Instant>>>;
    let sent: Sent = Arc::default();
    let latencies: Arc<Mutex<Vec<f64>>> = Arc::default();
    let mut writers = Vec::new(); // per room, per member: a sender of text frames
    let mut readers = Vec::new();
    for (r, (team, tokens)) in teams.iter().enumerate() {
        let mut room_writers = Vec::new();
        for (m, token) in tokens.iter().enumerate() {
            let addr = &servers[m % replicas].addr;
            let mut req = format!("ws://{addr}/api/teams/{team}/room")
                .into_client_request()
                .unwrap();
            req.headers_mut()
                .insert("cookie", format!("dynlab_session={token}").parse().unwrap());
            let (socket, _) = tokio_tungstenite::connect_async(req)
                .await
                .expect("the room opens");
            let (mut tx, mut rx) = socket.split();
            let (out, mut queue) = tokio::sync::mpsc::unbounded_channel::<String>();
            tokio::spawn(async move {
                while let Some(t) = queue.recv().await {
                    if tx.send(Message::Text(t.into())).await.is_err() {
                        return;
                    }
                }
            });
            room_writers.push(out);
            let sent = sent.clone();
            let latencies = latencies.clone();
            let me = format!("s{r}-{m}");
            readers.push(tokio::spawn(async move {
                let mut got = 0u64;
                while let Some(Ok(msg)) = rx.next().await {
                    let Message::Text(t) = msg else { continue };
                    let v: Value = match serde_json::from_str(t.as_str()) {
                        Ok(v) => v,
                        Err(_) => continue,
                    };
                    if v["type"] != "event"
                        || v["kind"] != "draft"
                        || v["by"]["name"] == me.as_str()
                    {
                        continue;
                    }
                    let seq: u64 = v["draft"]["text"]
                        .as_str()
                        .and_then(|s| s.parse().ok())
                        .unwrap_or(0);
                    let at = Instant::now();
                    if let Some(t0) = sent.lock().unwrap().get(&(r, seq)) {
                        latencies
                            .lock()
                            .unwrap()
                            .push(at.duration_since(*t0).as_secs_f64() * 1e3);
                        got += 1;
                    }
                }
                got
            }));
        }
        writers.push(room_writers);
    }
    tokio::time::sleep(Duration::from_secs(1)).await;
    let connected: Vec<u64> = servers.iter().map(|s| rss_kib(s.child.id())).collect();
    println!(
        "{} rooms × {MEMBERS} members open on {replicas} server(s) ({})",
        rooms,
        match target {
            Target::SqliteDir(_) => "SQLite",
            Target::Postgres(_) => "PostgreSQL",
        }
    );

    // ---- each room changes once a second ---------------------------------------------------------
    let writers = Arc::new(writers);
    let mut changes = Vec::new();
    let t_end = Instant::now() + Duration::from_secs(seconds);
    for r in 0..rooms {
        let writers = writers.clone();
        let sent = sent.clone();
        changes.push(tokio::spawn(async move {
            // Rooms out of step: each starts at its own point of the second.
            tokio::time::sleep(Duration::from_millis((r as u64 * 1000) / rooms as u64)).await;
            let mut tick = tokio::time::interval(Duration::from_secs(1));
            let mut seq = 0u64;
            while Instant::now() < t_end {
                tick.tick().await;
                seq += 1;
                let m = (seq as usize) % MEMBERS;
                sent.lock().unwrap().insert((r, seq), Instant::now());
                let _ = writers[r][m].send(
                    json!({"type": "draft", "question": "T", "text": seq.to_string()}).to_string(),
                );
            }
            seq
        }));
    }
    let mut sends = 0u64;
    for c in changes {
        sends += c.await.unwrap();
    }
    tokio::time::sleep(Duration::from_secs(3)).await;
    let after: Vec<u64> = servers.iter().map(|s| rss_kib(s.child.id())).collect();
    drop(servers); // closes every connection: the readers end
    let mut received = 0u64;
    for r in readers {
        received += r.await.unwrap_or(0);
    }
    let mut l = latencies.lock().unwrap().clone();
    l.sort_by(f64::total_cmp);
    let expected = sends * (MEMBERS as u64 - 1);
    println!(
        "{sends} changes in {seconds} s, {expected} receipts expected, {received} received, {} missing",
        expected.saturating_sub(received)
    );
    println!(
        "fan-out latency: p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        pct(&l, 0.5),
        pct(&l, 0.99),
        l.last().copied().unwrap_or(f64::NAN)
    );
    for (i, ((r0, c1), a1)) in rest.iter().zip(&connected).zip(&after).enumerate() {
        let connections = (rooms * MEMBERS).div_ceil(replicas) as f64;
        let per_connection = (*a1 as f64 - *r0 as f64) / connections;
        println!(
            "server {i}: RSS at rest {:.1} MiB, rooms open {:.1} MiB, after the run {:.1} MiB: {per_connection:.0} KiB per connection ({:.0} KiB per room of {MEMBERS})",
            *r0 as f64 / 1024.0,
            *c1 as f64 / 1024.0,
            *a1 as f64 / 1024.0,
            per_connection * MEMBERS as f64
        );
    }
}
