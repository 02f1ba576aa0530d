//! The HTTP server: the [`app`](crate::app) router on hyper's HTTP/1.1 connections, with
//! the budgets a server for a class needs against slow and hostile clients.
//!
//! `axum::serve` sets no timeouts, so a client that sends its headers a byte a second,
//! or opens connections and sends nothing, holds a connection (an open file) for as long
//! as it likes, and a thousand of them lock everyone else out. Here:
//!
//! - the request head must arrive within [`HEADER_TIMEOUT`] (hyper's own timer, which on
//!   a kept-alive connection runs from the end of the last answer: a keep-alive
//!   connection left idle is closed after it), the body within [`BODY_TIMEOUT`] (a layer
//!   of the router, [`crate::app_with`]);
//! - a connection on which nothing is read or written for [`IDLE_TIMEOUT`] is closed (a
//!   client that stopped reading its answer, so that its writes are stuck);
//! - at most [`MAX_CONNECTIONS`] connections are open at once; beyond that a new one is
//!   closed at once, so the server keeps its file descriptors and memory for the others;
//! - the process's soft limit on open files is raised to its hard limit at start, so the
//!   connection cap, not the default of 1024 files, is what limits connections.
//!
//! - memory freed after a burst (answers, a flood of connections, a large model) is given
//!   back to the system when the last request computing is answered (the compute gate
//!   goes idle, `gate::idle`) and every [`TRIM_EVERY`]; and allocations of
//!   [`MMAP_THRESHOLD`] or more (a run's dense output, a large answer) are mappings of
//!   their own, unmapped when freed. glibc keeps freed memory otherwise, and its
//!   threshold for that rises with the largest block freed (to 32 MiB), so a flood of
//!   expensive runs left the server at its peak size: measured in docs/reliability.md
//!   (`examples/flood_memory.rs`).
//!
//! Ctrl-C or SIGTERM stops accepting, lets every connection finish the request it is
//! answering (for at most [`SHUTDOWN_GRACE`]), then returns.

use std::pin::{Pin, pin};
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, watch};
use tokio::time::{Instant, Sleep};

/// The time a client has to send a request's line and headers.
pub const HEADER_TIMEOUT: Duration = Duration::from_secs(10);

/// The time a client has to send a request's body (at most [`crate::BODY_LIMIT`]).
pub const BODY_TIMEOUT: Duration = Duration::from_secs(10);

/// A connection with nothing read or written for this long is closed. Longer than the
/// longest a request may compute (its budget, 10 s, and a second to stop), so a client
/// waiting for its answer is never cut off.
pub const IDLE_TIMEOUT: Duration = Duration::from_secs(30);

/// The most connections open at once.
pub const MAX_CONNECTIONS: usize = 4096;

/// How often freed memory is handed back to the system.
pub const TRIM_EVERY: Duration = Duration::from_secs(10);

/// How long a stopping server waits for the answers in flight.
pub const SHUTDOWN_GRACE: Duration = Duration::from_secs(30);

/// Serves `app` on a bound listener until Ctrl-C or SIGTERM (see the module notes).
pub async fn serve(listener: TcpListener, app: axum::Router) -> std::io::Result<()> {
    raise_open_file_limit();
    map_large_allocations();
    let trimming = tokio::spawn(async {
        let mut every = tokio::time::interval(TRIM_EVERY);
        loop {
            every.tick().await;
            trim_memory();
        }
    });
    let connections = Arc::new(Semaphore::new(MAX_CONNECTIONS));
    // Closed (every receiver sees it) when the server is told to stop.
    let (stop_tx, stop_rx) = watch::channel(());
    let mut stopping = pin!(crate::shutdown_signal());
    loop {
        let (stream, peer) = tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok(accepted) => accepted,
                // Out of file descriptors, or a connection reset before it was taken:
                // wait a moment rather than spin, and go on.
                Err(_) => {
                    tokio::time::sleep(Duration::from_millis(20)).await;
                    continue;
                }
            },
            () = &mut stopping => break,
        };
        let Ok(permit) = connections.clone().try_acquire_owned() else {
            drop(stream);
            continue;
        };
        let _ = stream.set_nodelay(true);
        let io = hyper_util::rt::TokioIo::new(Idle::new(stream, IDLE_TIMEOUT));
        // The client's address, for handlers that need it (the classroom's rate limits).
        let app = tower::ServiceExt::map_request(
            app.clone(),
            move |mut r: hyper::Request<hyper::body::Incoming>| {
                r.extensions_mut().insert(axum::extract::ConnectInfo(peer));
                r
            },
        );
        let service = hyper_util::service::TowerToHyperService::new(app);
        let mut stop = stop_rx.clone();
        tokio::spawn(async move {
            let mut builder = hyper::server::conn::http1::Builder::new();
            builder
                .timer(hyper_util::rt::TokioTimer::new())
                .header_read_timeout(HEADER_TIMEOUT);
            let mut conn = pin!(builder.serve_connection(io, service).with_upgrades());
            tokio::select! {
                _ = conn.as_mut() => {}
                _ = stop.changed() => {
                    conn.as_mut().graceful_shutdown();
                    let _ = conn.as_mut().await;
                }
            }
            drop(permit);
        });
    }
    drop(listener);
    drop(stop_tx);
    trimming.abort();
    // Every connection holds a permit until it ends: wait for all of them to come back.
    let all = u32::try_from(MAX_CONNECTIONS).unwrap_or(u32::MAX);
    let _ = tokio::time::timeout(SHUTDOWN_GRACE, connections.acquire_many(all)).await;
    Ok(())
}

/// Raises the soft limit on open files to the hard limit (Unix), so that connections
/// are limited by [`MAX_CONNECTIONS`] rather than by a default of 1024 files.
fn raise_open_file_limit() {
    #[cfg(unix)]
    {
        let mut limit = libc::rlimit {
            rlim_cur: 0,
            rlim_max: 0,
        };
        // SAFETY: getrlimit and setrlimit read and write the struct given, nothing else.
        unsafe {
            if libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) == 0
                && limit.rlim_cur < limit.rlim_max
            {
                limit.rlim_cur = limit.rlim_max;
                libc::setrlimit(libc::RLIMIT_NOFILE, &limit);
            }
        }
    }
}

/// Allocations of at least this many bytes get a mapping of their own (glibc's
/// `M_MMAP_THRESHOLD`), handed back to the system when freed.
pub const MMAP_THRESHOLD: usize = 1 << 20;

/// Sets glibc's mapping threshold to [`MMAP_THRESHOLD`], unless the operator set it
/// (`MALLOC_MMAP_THRESHOLD_`). A fixed threshold also stops glibc from raising its trim
/// threshold with every large block freed, which kept tens of MB per arena after a flood.
fn map_large_allocations() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_MMAP_THRESHOLD_").is_none() {
        let threshold = i32::try_from(MMAP_THRESHOLD).unwrap_or(i32::MAX);
        // SAFETY: mallopt only changes a parameter of the allocator; it is thread-safe.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, threshold);
        }
    }
}

/// Hands the memory the allocator holds free back to the system (glibc's
/// `malloc_trim`, which walks every arena; a few milliseconds). Elsewhere, nothing.
pub(crate) fn trim_memory() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only releases free memory of the allocator's own arenas.
    unsafe {
        libc::malloc_trim(0);
    }
}

/// A TCP stream closed with an error once nothing has been read or written on it for its
/// timeout: a reader or writer waiting longer than that gets `TimedOut`.
struct Idle {
    stream: TcpStream,
    timeout: Duration,
    timer: Pin<Box<Sleep>>,
}

impl Idle {
    fn new(stream: TcpStream, timeout: Duration) -> Self {
        Self {
            stream,
            timeout,
            timer: Box::pin(tokio::time::sleep(timeout)),
        }
    }

    /// What the stream answered, with the clock restarted after progress (`Ready`) and
    /// an error once the connection has been idle too long (`Pending` past the timeout).
    fn watched<T>(
        &mut self,
        cx: &mut Context<'_>,
        polled: Poll<std::io::Result<T>>,
        progress: bool,
    ) -> Poll<std::io::Result<T>> {
        match polled {
            Poll::Ready(r) => {
                if progress {
                    self.timer.as_mut().reset(Instant::now() + self.timeout);
                }
                Poll::Ready(r)
            }
            Poll::Pending => match self.timer.as_mut().poll(cx) {
                Poll::Ready(()) => Poll::Ready(Err(std::io::Error::new(
                    std::io::ErrorKind::TimedOut,
                    "the connection was idle too long",
                ))),
                Poll::Pending => Poll::Pending,
            },
        }
    }
}

impl AsyncRead for Idle {
    fn poll_read(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let this = &mut *self;
        let polled = Pin::new(&mut this.stream).poll_read(cx, buf);
        this.watched(cx, polled, true)
    }
}

impl AsyncWrite for Idle {
    fn poll_write(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        let this = &mut *self;
        let polled = Pin::new(&mut this.stream).poll_write(cx, buf);
        this.watched(cx, polled, true)
    }

    fn poll_flush(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        let this = &mut *self;
        let polled = Pin::new(&mut this.stream).poll_flush(cx);
        this.watched(cx, polled, false)
    }

    fn poll_shutdown(mut self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.stream).poll_shutdown(cx)
    }

    fn poll_write_vectored(
        mut self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        let this = &mut *self;
        let polled = Pin::new(&mut this.stream).poll_write_vectored(cx, bufs);
        this.watched(cx, polled, true)
    }

    fn is_write_vectored(&self) -> bool {
        self.stream.is_write_vectored()
    }
}
