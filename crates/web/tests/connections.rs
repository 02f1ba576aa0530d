//! Issue 18, finding 6: a real socket, as a class's clients (and a hostile one) reach
//! `dynlab serve`. A client that sends its headers a byte at a time, or a body that never
//! ends, is cut off at the limit; a thousand connections that send nothing do not lock
//! anyone out.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

use dynlab_web::server::{BODY_TIMEOUT, HEADER_TIMEOUT};

/// Starts the server on a free port of loopback; its address.
fn start() -> String {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").expect("bind");
    let addr = listener.local_addr().expect("addr").to_string();
    listener.set_nonblocking(true).expect("nonblocking");
    std::thread::spawn(move || {
        let rt = tokio::runtime::Runtime::new().expect("runtime");
        rt.block_on(async move {
            let listener = tokio::net::TcpListener::from_std(listener).expect("listener");
            dynlab_web::serve_on(listener).await
        })
    });
    addr
}

/// Reads what the server sends until it closes the connection (or 30 s pass).
fn read_to_close(s: &mut TcpStream) -> String {
    s.set_read_timeout(Some(Duration::from_secs(30)))
        .expect("timeout");
    let mut out = Vec::new();
    let _ = s.read_to_end(&mut out);
    String::from_utf8_lossy(&out).into_owned()
}

fn get(addr: &str, path: &str) -> String {
    let mut s = TcpStream::connect(addr).expect("connect");
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n"
    )
    .expect("write");
    read_to_close(&mut s)
}

/// This process's soft limit on open files (which the server raised to the hard limit).
fn open_file_limit() -> Option<usize> {
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let line = limits.lines().find(|l| l.starts_with("Max open files"))?;
    line.split_whitespace().nth(3)?.parse().ok()
}

#[test]
fn slow_and_idle_clients_are_cut_off_and_do_not_lock_others_out() {
    let addr = start();
    assert!(get(&addr, "/api/activities").starts_with("HTTP/1.1 200"));

    // A request line and then a header byte every 300 ms: never a whole head.
    let slow_head = {
        let addr = addr.clone();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            let mut s = TcpStream::connect(&addr).expect("connect");
            s.write_all(b"GET / HTTP/1.1\r\nX-Slow: ").expect("write");
            while s.write_all(b"a").is_ok() && t0.elapsed() < Duration::from_secs(40) {
                std::thread::sleep(Duration::from_millis(300));
                let mut byte = [0u8; 1];
                s.set_nonblocking(true).expect("nonblocking");
                let closed = matches!(s.read(&mut byte), Ok(0));
                s.set_nonblocking(false).expect("blocking");
                if closed {
                    break;
                }
            }
            t0.elapsed()
        })
    };
    // A body announced as 100 bytes of which one arrives.
    let slow_body = {
        let addr = addr.clone();
        std::thread::spawn(move || {
            let t0 = Instant::now();
            let mut s = TcpStream::connect(&addr).expect("connect");
            s.write_all(
                b"POST /api/activities/pendulum-g/run HTTP/1.1\r\nHost: x\r\n\
                  Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{",
            )
            .expect("write");
            let answer = read_to_close(&mut s);
            (t0.elapsed(), answer)
        })
    };
    // 1100 connections that send nothing (more than a default limit of 1024 open files),
    // or as many as this process may open with the server's end of each.
    let n = open_file_limit().map_or(1100, |l| 1100.min(l.saturating_sub(200) / 2));
    let idle: Vec<TcpStream> = (0..n)
        .map(|_| TcpStream::connect(&addr).expect("connect"))
        .collect();
    let t0 = Instant::now();
    let answer = get(&addr, "/api/activities");
    assert!(answer.starts_with("HTTP/1.1 200"), "{answer}");
    assert!(t0.elapsed() < Duration::from_secs(2), "{:?}", t0.elapsed());

    let head_took = slow_head.join().expect("slow head");
    assert!(
        head_took >= HEADER_TIMEOUT - Duration::from_secs(1)
            && head_took < HEADER_TIMEOUT + Duration::from_secs(5),
        "a head sent a byte at a time was cut off after {head_took:?}"
    );
    let (body_took, answer) = slow_body.join().expect("slow body");
    assert!(
        body_took < BODY_TIMEOUT + Duration::from_secs(5),
        "a body that never ends was cut off after {body_took:?}"
    );
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(
        answer.contains("the body did not arrive within the limit of 10 s"),
        "{answer}"
    );
    // The idle connections were closed by the server at the header limit.
    for mut s in idle.into_iter().take(5) {
        s.set_read_timeout(Some(Duration::from_secs(5)))
            .expect("timeout");
        let mut buf = [0u8; 16];
        assert!(matches!(s.read(&mut buf), Ok(0) | Err(_)), "still open");
    }
}

/// Issue 18: a kept-alive connection on which nothing more is sent is closed once the
/// next request's head is `HEADER_TIMEOUT` (10 s) late (hyper's timer runs from the end
/// of the last answer), so a class's idle browsers do not hold the server's connections.
#[test]
fn an_idle_kept_alive_connection_is_closed_when_the_next_head_is_late() {
    let addr = start();
    let mut s = TcpStream::connect(&addr).expect("connect");
    write!(s, "GET /api/activities HTTP/1.1\r\nHost: x\r\n\r\n").expect("write");
    // The answer, read through its Content-Length: the connection stays open after it.
    s.set_read_timeout(Some(HEADER_TIMEOUT * 3))
        .expect("timeout");
    let mut got = Vec::new();
    let mut buf = [0u8; 65536];
    let answered = loop {
        let n = s.read(&mut buf).expect("read");
        assert!(n > 0, "closed before the answer");
        got.extend_from_slice(&buf[..n]);
        let text = String::from_utf8_lossy(&got);
        if let Some((head, body)) = text.split_once("\r\n\r\n") {
            let length: usize = head
                .lines()
                .find_map(|l| {
                    l.to_ascii_lowercase()
                        .strip_prefix("content-length:")
                        .map(|v| v.trim().to_string())
                })
                .expect("content-length")
                .parse()
                .expect("a number");
            if body.len() >= length {
                break Instant::now();
            }
        }
    };
    assert!(String::from_utf8_lossy(&got).starts_with("HTTP/1.1 200"));
    // Now silence: the next read ends when the server closes the connection.
    let n = s.read(&mut buf).unwrap_or(0);
    let idle = answered.elapsed();
    assert_eq!(
        n,
        0,
        "the server sent more: {:?}",
        String::from_utf8_lossy(&buf[..n])
    );
    assert!(
        idle >= HEADER_TIMEOUT - Duration::from_millis(500)
            && idle <= HEADER_TIMEOUT + Duration::from_secs(5),
        "closed after {idle:?} of silence (limit {HEADER_TIMEOUT:?})"
    );
}
