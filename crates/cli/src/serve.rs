//! `dynlab serve`: the lab and the classroom on one HTTP server.

use crate::Failure;
use clap::Args;
use dynlab_classroom::{Classroom, Options, Target};

/// Serve the web app: every activity in the browser, and the classroom (loopback only
/// unless told).
#[derive(Args)]
pub struct ServeArgs {
    /// Address to listen on; `0.0.0.0:8080` opens it to the network (a class).
    #[arg(long, default_value = "127.0.0.1:8080")]
    pub addr: std::net::SocketAddr,
    /// Where the classroom is stored (created with its schema on first start).
    #[command(flatten)]
    pub store: crate::class::Store,
    /// Mark the session cookie Secure: for a server behind an HTTPS proxy.
    #[arg(long)]
    pub secure_cookies: bool,
    /// The server sits behind a reverse proxy that sets X-Forwarded-For: the rate limits
    /// of sign-in and join, and the runs one client may have in progress, count per client
    /// address from that header (without it, every client is the proxy, and a class shares
    /// one address's limit).
    #[arg(long)]
    pub behind_proxy: bool,
    /// On a classroom with no account yet: make a demo instructor (user `demo`, a random
    /// password printed here) and a demo class with teams and attempts, to try the
    /// classroom at once.
    #[arg(long)]
    pub demo: bool,
}

/// A line on the console that may be gone: a server whose output was piped into
/// `head`, or whose terminal closed, goes on serving (main restores the default SIGPIPE
/// for the other commands, which would kill it; `serve` ignores the signal, and a failed
/// write is dropped).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}

macro_rules! say_err {
    ($($arg:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// How often expired sessions and old rate-limit counts are deleted.
const PURGE_EVERY: std::time::Duration = std::time::Duration::from_secs(3600);

pub fn serve(args: &ServeArgs) -> Result<(), Failure> {
    #[cfg(unix)]
    // SAFETY: called before the server's threads start; SIG_IGN is a valid disposition.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    let target = args.store.target();
    let runtime = tokio::runtime::Runtime::new()
        .map_err(|e| Failure::Run(format!("cannot start the server: {e}")))?;
    runtime.block_on(async {
        let classroom = Classroom::open(&target, Options::default())
            .await
            .map_err(|e| Failure::Run(format!("cannot open the classroom at {}: {e}", where_(&target))))?;
        let mut state = dynlab_classroom_web::ClassState::new(classroom.clone(), args.secure_cookies)
            .map_err(|e| Failure::Run(format!("the compiled-in worksheets do not load (a defect, please report it): {e}")))?;
        state.trust_proxy = args.behind_proxy;
        // Behind a proxy every peer is the proxy: the runs' limit per client, like the
        // classroom's rate limits, then goes by the address the proxy forwards.
        let mut limits = dynlab_web::Limits::default();
        limits.trust_proxy = args.behind_proxy;
        let app = dynlab_classroom_web::app(state.clone(), limits);
        // Bind first, so the URL printed is one that answers (and shows the port of :0).
        let listener = tokio::net::TcpListener::bind(args.addr)
            .await
            .map_err(|e| Failure::Run(format!("cannot listen on {}: {e}", args.addr)))?;
        let local = listener.local_addr().unwrap_or(args.addr);
        say!("dynlab serving on http://{local}/ (Ctrl-C stops it)");
        say!("classroom stored in {}", where_(&target));
        let setup_token = match (args.demo, classroom.setup_token()) {
            (true, Some(token)) => {
                demo(&classroom, &state, token, local).await?;
                None
            }
            (true, None) => {
                say!(
                    "--demo: this classroom has accounts already; sign in and press \"Make a demo class\" on http://{local}/class (or start on a new --data DIR)"
                );
                None
            }
            (false, token) => token,
        };
        if let Some(token) = setup_token {
            say!(
                "first start: the instructor's account is made at\n  http://{local}/class/setup#{token}\n(a one-time link, valid for 24 h; on another machine use this server's address)"
            );
        }
        let purging = {
            let c = classroom.clone();
            tokio::spawn(async move {
                let mut every = tokio::time::interval(PURGE_EVERY);
                loop {
                    every.tick().await;
                    if let Err(e) = c.purge_expired().await {
                        say_err!("dynlab classroom: purging expired sessions: {e}");
                    }
                }
            })
        };
        let served = dynlab_web::server::serve(listener, app)
            .await
            .map_err(|e| Failure::Run(format!("serving on {local} failed: {e}")));
        purging.abort();
        classroom.close().await;
        served
    })
}

/// The demo instructor and class of `--demo`, made with the first start's setup token.
async fn demo(
    classroom: &Classroom,
    state: &dynlab_classroom_web::ClassState,
    token: &str,
    local: std::net::SocketAddr,
) -> Result<(), Failure> {
    let failed = |e: dynlab_classroom::Error| Failure::Run(format!("--demo: {e}"));
    let password = dynlab_classroom::secret::random_code(12).map_err(failed)?;
    let (staff, _) = classroom
        .redeem_setup(token, "demo", "Demo instructor", &password)
        .await
        .map_err(failed)?;
    let made = classroom
        .create_demo_class(&staff, &state.catalog)
        .await
        .map_err(failed)?;
    say!("demo class made: sign in at http://{local}/class as user demo, password {password}");
    if let Some(s) = made.students.first() {
        say!(
            "  or as a student: join code {}, name {}, rejoin code {} (\"Sign in again\")",
            made.join_code,
            s.name,
            s.rejoin_code
        );
    }
    Ok(())
}

fn where_(target: &Target) -> String {
    match target {
        Target::SqliteDir(dir) => dir
            .join(dynlab_classroom::SQLITE_FILE)
            .display()
            .to_string(),
        // The URL may carry a password: show only its scheme and host part.
        Target::Postgres(url) => {
            let rest = url.split_once("://").map_or(url.as_str(), |(_, r)| r);
            let host = rest.rsplit_once('@').map_or(rest, |(_, h)| h);
            format!("PostgreSQL at {}", host.split('?').next().unwrap_or(host))
        }
    }
}
