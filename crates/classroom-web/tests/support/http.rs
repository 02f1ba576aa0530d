//! A small blocking HTTP/1.1 client for the classroom's JSON API, shared by the tests
//! and the benchmark that drive a real server over real sockets
//! (`crates/cli/tests/classroom_server.rs`, `examples/http_submit_load.rs`, which
//! include this file with `#[path]`).
//!
//! One [`Conn`] is one kept-alive connection, reopened when the server has closed it
//! (its header timeout closes an idle connection after 10 s); bodies are JSON with a
//! `Content-Length`, which the server always sends for JSON. A signed-in caller is a
//! [`Session`]: the session cookie and the CSRF token, sent with every request.
//!
//! A connection may leave from another loopback address than 127.0.0.1 ([`Conn::from`]):
//! on Linux the whole of 127.0.0.0/8 is the loopback interface, so students can join from
//! addresses of their own, as from their own phones, and the join rate limit (per client
//! address, 20 per 10 minutes) is met as it ships rather than raised for the tests.

#![allow(dead_code)]

use serde_json::Value;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::net::{IpAddr, SocketAddr, TcpStream};
use std::time::Duration;

/// The session cookie's name (`dynlab_classroom_web::session::COOKIE`).
pub const COOKIE: &str = "dynlab_session";

/// How long a request may wait for its answer before it is an error: a guard against a
/// hung server, not a measure of speed.
pub const PATIENCE: Duration = Duration::from_secs(120);

/// A signed-in caller: what a browser holds after signing in.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Session {
    /// The session token (the cookie's value).
    pub cookie: String,
    /// The CSRF token, sent as `X-CSRF-Token` with every request but GET.
    pub csrf: String,
}

/// An answer: the status, the headers (names in lower case), the body as JSON (`Null`
/// when empty).
#[derive(Debug)]
pub struct Answer {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Value,
}

impl Answer {
    /// The first header of that name (lower case).
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    /// The session this answer signs in (its `Set-Cookie` and its body's `csrf`).
    pub fn session(&self) -> Option<Session> {
        let cookie = self.header("set-cookie")?;
        let token = cookie.strip_prefix(COOKIE)?.strip_prefix('=')?;
        let token = token.split(';').next()?.trim();
        Some(Session {
            cookie: token.to_string(),
            csrf: self.body["csrf"].as_str()?.to_string(),
        })
    }

    /// The body, after checking the status is 200 (panics with the answer otherwise:
    /// for the steps of a test that must succeed).
    pub fn ok(self, what: &str) -> Value {
        assert_eq!(self.status, 200, "{what}: {} {}", self.status, self.body);
        self.body
    }
}

/// One kept-alive connection to `addr`.
pub struct Conn {
    addr: SocketAddr,
    local: Option<IpAddr>,
    stream: Option<BufReader<TcpStream>>,
}

impl Conn {
    /// A connection to `addr` (opened at the first request).
    pub fn new(addr: SocketAddr) -> Conn {
        Conn {
            addr,
            local: None,
            stream: None,
        }
    }

    /// A connection leaving from the local address `local` (say 127.0.0.7).
    pub fn from(addr: SocketAddr, local: IpAddr) -> Conn {
        Conn {
            addr,
            local: Some(local),
            stream: None,
        }
    }

    fn connect(&self) -> io::Result<TcpStream> {
        let stream = match self.local {
            None => TcpStream::connect_timeout(&self.addr, PATIENCE)?,
            Some(ip) => {
                use socket2::{Domain, Socket, Type};
                let socket = Socket::new(Domain::for_address(self.addr), Type::STREAM, None)?;
                socket.bind(&SocketAddr::new(ip, 0).into())?;
                socket.connect_timeout(&self.addr.into(), PATIENCE)?;
                socket.into()
            }
        };
        stream.set_nodelay(true)?;
        stream.set_read_timeout(Some(PATIENCE))?;
        stream.set_write_timeout(Some(PATIENCE))?;
        Ok(stream)
    }

    /// The open connection, or a new one when there is none or the server closed it
    /// while it was idle (a read that would block: still open; end of file: closed).
    fn stream(&mut self) -> io::Result<&mut BufReader<TcpStream>> {
        if let Some(s) = &self.stream {
            let tcp = s.get_ref();
            tcp.set_nonblocking(true)?;
            let alive =
                matches!(tcp.peek(&mut [0u8; 1]), Err(e) if e.kind() == io::ErrorKind::WouldBlock);
            tcp.set_nonblocking(false)?;
            if !alive || !s.buffer().is_empty() {
                self.stream = None;
            }
        }
        if self.stream.is_none() {
            self.stream = Some(BufReader::new(self.connect()?));
        }
        Ok(self.stream.as_mut().expect("just opened"))
    }

    /// Sends one request and reads its answer. A transport failure (refused, reset,
    /// closed mid-answer) is an `Err`; any status is an `Ok`.
    pub fn request(
        &mut self,
        method: &str,
        path: &str,
        session: Option<&Session>,
        body: Option<&Value>,
    ) -> io::Result<Answer> {
        let result = self.exchange(method, path, session, body);
        if result.is_err() {
            self.stream = None;
        }
        result
    }

    fn exchange(
        &mut self,
        method: &str,
        path: &str,
        session: Option<&Session>,
        body: Option<&Value>,
    ) -> io::Result<Answer> {
        let host = self.addr;
        let body = body.map(Value::to_string).unwrap_or_default();
        let mut head = format!("{method} {path} HTTP/1.1\r\nHost: {host}\r\n");
        if !body.is_empty() {
            head.push_str(&format!(
                "Content-Type: application/json\r\nContent-Length: {}\r\n",
                body.len()
            ));
        }
        if let Some(s) = session {
            head.push_str(&format!("Cookie: {COOKIE}={}\r\n", s.cookie));
            if method != "GET" {
                head.push_str(&format!("X-CSRF-Token: {}\r\n", s.csrf));
            }
        }
        head.push_str("\r\n");
        head.push_str(&body);
        let stream = self.stream()?;
        stream.get_mut().write_all(head.as_bytes())?;

        let broken = |what: &str| io::Error::new(io::ErrorKind::InvalidData, what.to_string());
        let mut line = String::new();
        if stream.read_line(&mut line)? == 0 {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the server closed the connection before answering",
            ));
        }
        let status: u16 = line
            .split(' ')
            .nth(1)
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| broken(&format!("not an HTTP status line: {line:?}")))?;
        let mut headers = Vec::new();
        loop {
            line.clear();
            if stream.read_line(&mut line)? == 0 {
                return Err(broken("the connection ended inside the headers"));
            }
            let l = line.trim_end();
            if l.is_empty() {
                break;
            }
            let (name, value) = l
                .split_once(':')
                .ok_or_else(|| broken(&format!("not a header: {l:?}")))?;
            headers.push((name.trim().to_ascii_lowercase(), value.trim().to_string()));
        }
        let length: usize = headers
            .iter()
            .find(|(n, _)| n == "content-length")
            .and_then(|(_, v)| v.parse().ok())
            .ok_or_else(|| broken("an answer without Content-Length"))?;
        let mut bytes = vec![0; length];
        stream.read_exact(&mut bytes)?;
        let closes = headers
            .iter()
            .any(|(n, v)| n == "connection" && v.eq_ignore_ascii_case("close"));
        if closes {
            self.stream = None;
        }
        let body = if bytes.is_empty() {
            Value::Null
        } else {
            serde_json::from_slice(&bytes)
                .map_err(|e| broken(&format!("a body that is not JSON ({e})")))?
        };
        Ok(Answer {
            status,
            headers,
            body,
        })
    }

    /// `GET path`.
    pub fn get(&mut self, path: &str, session: Option<&Session>) -> io::Result<Answer> {
        self.request("GET", path, session, None)
    }

    /// `POST path` with a JSON body.
    pub fn post(
        &mut self,
        path: &str,
        session: Option<&Session>,
        body: &Value,
    ) -> io::Result<Answer> {
        self.request("POST", path, session, Some(body))
    }
}
