//! The server's memory through a flood of expensive requests: resident size (VmRSS) at
//! rest, at its peak, and 2 s after the last answer (issue 18; docs/reliability.md).
//!
//! ```text
//! cargo build --release -p dynlab-web --example flood_memory
//! target/release/examples/flood_memory [--rounds N] [--requests N] LABEL=BINARY[,NAME=VALUE…] …
//! ```
//!
//! Each round starts each variant's server (`BINARY serve`: this example built at some
//! commit, with the environment given, e.g. `MALLOC_ARENA_MAX=2`) in a process of its own,
//! lets it settle for a second, then sends it `--requests` (400) expensive model runs at
//! once, each on its own connection and with a session cookie of its own (a crowd of
//! clients, not one: one client would be held to its 8 places), and reads the server's
//! `/proc/PID/status` every 10 ms. The variants alternate within each round, so a busier
//! moment of the machine falls on all of them alike.
//!
//! The expensive request is `bench/budgets.sh`'s, without its units: a model run of
//! 1.9·10⁵ fixed steps with 300 sines in its force (about 3.5 s of computation on an idle
//! core). The server has
//! the default limits except one address's share (loopback is every client here), so the
//! flood fills all 256 places as a class of 256 browsers could.

use std::io::{BufRead, Write};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("serve") {
        serve();
        return;
    }
    let mut rounds = 3;
    let mut requests = 400;
    let mut variants = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--rounds" => rounds = number(it.next()),
            "--requests" => requests = number(it.next()),
            v => variants.push(Variant::parse(v)),
        }
    }
    if variants.is_empty() {
        eprintln!("usage: flood_memory [--rounds N] [--requests N] LABEL=BINARY[,NAME=VALUE…] …");
        std::process::exit(2);
    }
    let body = Arc::new(request_bytes());
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    println!("variant\tround\trest MB\tpeak MB\tafter 2 s MB\tflood s\tanswers");
    for round in 1..=rounds {
        for v in &variants {
            let m = runtime.block_on(measure(v, requests, body.clone()));
            println!(
                "{}\t{round}\t{:.1}\t{:.1}\t{:.1}\t{:.1}\t{}",
                v.label, m.rest, m.peak, m.after, m.seconds, m.answers
            );
        }
    }
}

fn number(a: Option<&String>) -> usize {
    a.and_then(|a| a.parse().ok()).unwrap_or_else(|| {
        eprintln!("flood_memory: a count expected");
        std::process::exit(2)
    })
}

/// The server: `dynlab_web::app()` on a port of loopback, printed on stdout.
fn serve() {
    let runtime = tokio::runtime::Runtime::new().expect("runtime");
    runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
            .await
            .expect("bind");
        let port = listener.local_addr().expect("address").port();
        println!("{port}");
        let _ = std::io::stdout().flush();
        let mut limits = dynlab_web::Limits::default();
        limits.per_address = usize::MAX;
        let _ = dynlab_web::server::serve(listener, dynlab_web::app_with(limits)).await;
    });
}

struct Variant {
    label: String,
    binary: String,
    env: Vec<(String, String)>,
}

impl Variant {
    fn parse(s: &str) -> Self {
        let (label, rest) = s.split_once('=').unwrap_or_else(|| {
            eprintln!("flood_memory: LABEL=BINARY expected, got {s}");
            std::process::exit(2)
        });
        let mut parts = rest.split(',');
        let binary = parts.next().unwrap_or_default().to_string();
        let env = parts
            .filter_map(|p| p.split_once('='))
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        Self {
            label: label.to_string(),
            binary,
            env,
        }
    }
}

/// The expensive run, as a request's JSON body.
fn request_bytes() -> String {
    let force: Vec<String> = (0..300).map(|k| format!("sin(x + {k})")).collect();
    let model = format!(
        "[model]\nid = \"slow\"\nt_end = \"190 s\"\n[params]\na = 0.001\n\
         [state]\nx = 1\nv = 0\n[equations]\n\"x'\" = \"v\"\n\
         \"v'\" = \"-a*({})\"\n",
        force.join(" + ")
    );
    serde_json::json!({"model": model, "method": "rk4", "dt": 1e-3, "samples": 50}).to_string()
}

struct Measured {
    rest: f64,
    peak: f64,
    after: f64,
    seconds: f64,
    answers: String,
}

/// The resident size of process `pid` in MB (VmRSS of /proc/PID/status).
fn rss_mb(pid: u32) -> f64 {
    std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("VmRSS:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

async fn measure(v: &Variant, requests: usize, body: Arc<String>) -> Measured {
    let mut child = Command::new(&v.binary)
        .arg("serve")
        .envs(v.env.iter().cloned())
        .stdout(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", v.binary));
    let pid = child.id();
    let mut line = String::new();
    std::io::BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("the server's port");
    let port: u16 = line.trim().parse().expect("a port");
    tokio::time::sleep(Duration::from_secs(1)).await;
    let rest = rss_mb(pid);

    let peak = Arc::new(AtomicU64::new(rest.to_bits()));
    let sampling = {
        let peak = peak.clone();
        tokio::spawn(async move {
            loop {
                let now = rss_mb(pid);
                if now > f64::from_bits(peak.load(Ordering::Relaxed)) {
                    peak.store(now.to_bits(), Ordering::Relaxed);
                }
                tokio::time::sleep(Duration::from_millis(10)).await;
            }
        })
    };
    let t0 = Instant::now();
    let flood: Vec<_> = (0..requests)
        .map(|k| tokio::spawn(post(port, k, body.clone())))
        .collect();
    let mut statuses = std::collections::BTreeMap::new();
    for task in flood {
        let status = task.await.unwrap_or(0);
        *statuses.entry(status).or_insert(0) += 1;
    }
    let seconds = t0.elapsed().as_secs_f64();
    tokio::time::sleep(Duration::from_secs(2)).await;
    let after = rss_mb(pid);
    sampling.abort();
    let peak = f64::from_bits(peak.load(Ordering::Relaxed)).max(after);
    let _ = child.kill();
    let _ = child.wait();
    let answers = statuses
        .iter()
        .map(|(s, n)| format!("{n}×{s}"))
        .collect::<Vec<_>>()
        .join(" ");
    Measured {
        rest,
        peak,
        after,
        seconds,
        answers,
    }
}

/// One expensive request from client `k` on a connection of its own; its status, or 0
/// when it could not connect, 1 when it could not send, 2 when no answer came back.
async fn post(port: u16, k: usize, body: Arc<String>) -> u16 {
    let Ok(mut stream) = tokio::net::TcpStream::connect(("127.0.0.1", port)).await else {
        return 0;
    };
    let head = format!(
        "POST /api/models/run HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/json\r\n\
         Cookie: dynlab_session=flood-{k}\r\nContent-Length: {}\r\nConnection: close\r\n\r\n",
        body.len()
    );
    if stream.write_all(head.as_bytes()).await.is_err()
        || stream.write_all(body.as_bytes()).await.is_err()
    {
        return 1;
    }
    let mut answer = Vec::new();
    let _ = stream.read_to_end(&mut answer).await;
    // "HTTP/1.1 200 OK"
    std::str::from_utf8(answer.get(9..12).unwrap_or_default())
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2)
}
