//! Submit latency under a class's burst, at the storage layer (no HTTP):
//!
//!     cargo run --release -p dynlab-classroom --example submit_load -- TARGET [STUDENTS] [ANSWERS] [CONCURRENCY] [SPREAD_S]
//!
//! TARGET is an empty data directory (SQLite) or a `postgres://` URL of an empty
//! database. STUDENTS (default 400) join in teams of 4 and each submits ANSWERS (default
//! 10), CONCURRENCY (default 64) submissions in flight at once (far harsher than the
//! issue's 400 × 10 spread over 2 minutes); with SPREAD_S > 0 the submissions instead
//! start evenly over that many seconds (open loop: 120 is the issue's case). Prints
//! p50/p99/max latency, errors and the rate.

use dynlab_classroom::{AttemptsPolicy, Classroom, NewAssignment, Options, Target, now_ms};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().collect();
    let target = Target::parse(
        args.get(1)
            .expect("TARGET: a data directory or postgres:// URL"),
    );
    let n: usize = args.get(2).map_or(400, |s| s.parse().expect("STUDENTS"));
    let answers: usize = args.get(3).map_or(10, |s| s.parse().expect("ANSWERS"));
    let conc: usize = args.get(4).map_or(64, |s| s.parse().expect("CONCURRENCY"));
    let spread: f64 = args.get(5).map_or(0.0, |s| s.parse().expect("SPREAD_S"));
    let options = Options {
        rate_max: 1_000_000,
        max_connections: 16,
        ..Options::default()
    };
    let c = Classroom::open(&target, options).await.expect("open");
    let token = c.setup_token().expect("an empty database").to_string();
    let (prof, _) = c
        .redeem_setup(&token, "prof", "P", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&prof, "Load").await.unwrap();
    let a = c
        .create_assignment(
            &prof,
            class.id,
            &NewAssignment {
                title: None,
                worksheet_toml: WORKSHEET.into(),
                opens_at: now_ms() - 1000,
                closes_at: now_ms() + 3_600_000,
                team_size: 4,
                attempts: AttemptsPolicy::Worksheet,
                roles: None,
            },
        )
        .await
        .unwrap();
    let mut students = Vec::new();
    let mut code = String::new();
    for i in 0..n {
        let s = c
            .join(
                &format!("c{i}"),
                &class.join_code,
                &format!("Student {i}"),
                None,
            )
            .await
            .unwrap()
            .student;
        if i % 4 == 0 {
            code = c
                .create_team(&s, a.id, &format!("Team {}", i / 4))
                .await
                .unwrap()
                .code;
        } else {
            c.join_team(&s, a.id, &code).await.unwrap();
        }
        students.push(s);
    }
    let sem = Arc::new(tokio::sync::Semaphore::new(conc));
    let start = Instant::now();
    let mut handles = Vec::new();
    let total_n = (n * answers) as f64;
    for round in 0..answers {
        for (i, s) in students.iter().enumerate() {
            let (c, s, sem) = (c.clone(), s.clone(), sem.clone());
            let at = start + Duration::from_secs_f64(spread * (round * n + i) as f64 / total_n);
            handles.push(tokio::spawn(async move {
                tokio::time::sleep_until(at.into()).await;
                let _permit = sem.acquire().await.unwrap();
                let q = if round % 2 == 0 { "T" } else { "T2" };
                let t0 = Instant::now();
                let r = c.submit(&s, a.id, q, &format!("{} s", 3 + round)).await;
                (t0.elapsed(), r.is_ok())
            }));
        }
    }
    let mut lat = Vec::new();
    let mut errors = 0;
    for h in handles {
        let (d, ok) = h.await.unwrap();
        lat.push(d);
        if !ok {
            errors += 1;
        }
    }
    let total = start.elapsed();
    lat.sort();
    let q = |p: f64| lat[((lat.len() as f64 - 1.0) * p) as usize];
    let ms = |d: Duration| d.as_secs_f64() * 1e3;
    println!(
        "{:?}: {} submissions ({n} students × {answers}, at most {conc} in flight, spread over {spread} s) in {:.1} s = {:.0}/s; \
         latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms; {errors} errors",
        c.backend(),
        lat.len(),
        total.as_secs_f64(),
        lat.len() as f64 / total.as_secs_f64(),
        ms(q(0.5)),
        ms(q(0.99)),
        ms(*lat.last().unwrap())
    );
    c.close().await;
}
