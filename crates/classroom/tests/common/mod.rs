//! Test databases: a fresh SQLite directory, or a fresh PostgreSQL database.
//!
//! PostgreSQL comes from `DYNLAB_TEST_POSTGRES` (a URL of a server where the tests may
//! `CREATE DATABASE`) when it is set; otherwise the test binary starts its own
//! throwaway cluster once (`initdb` and `pg_ctl` on a temporary directory, listening
//! only on a unix socket inside it, run as the unprivileged `postgres` user when the
//! tests run as root, since initdb refuses root) and stops and deletes it when the
//! binary exits. Each test gets its own database `t_<random>`. Without PostgreSQL's
//! programs the PostgreSQL tests fail, saying what to install: they never skip.

#![allow(dead_code, unused_macros)]

use dynlab_classroom::{Classroom, Options, Target};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// `both!(f, g)`: each `async fn f(Backend)` run as two tests, on SQLite and on
/// PostgreSQL.
macro_rules! both {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                super::$name(super::Backend::Sqlite).await
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn postgres() {
                super::$name(super::Backend::Postgres).await
            }
        }
    )*};
}

/// The two backends.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    Sqlite,
    Postgres,
}

/// A fresh, empty database; the SQLite directory is removed on drop, and so is a
/// database made on a `DYNLAB_TEST_POSTGRES` server (our own cluster goes whole).
pub struct TestDb {
    pub target: Target,
    _dir: Option<tempfile::TempDir>,
    external_db: Option<String>,
}

impl Drop for TestDb {
    fn drop(&mut self) {
        if let Some(name) = self.external_db.take() {
            // FORCE (PostgreSQL 13+): the test's pools may still hold connections.
            let _ = psql(
                server(),
                &format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)"),
            );
        }
    }
}

impl TestDb {
    pub async fn open(&self) -> Classroom {
        self.open_with(Options::default()).await
    }
    pub async fn open_with(&self, options: Options) -> Classroom {
        Classroom::open(&self.target, options)
            .await
            .unwrap_or_else(|e| panic!("opening {:?}: {e}", self.target))
    }
}

/// A fresh database of `backend`.
pub fn fresh(backend: Backend) -> TestDb {
    match backend {
        Backend::Sqlite => {
            let dir = tempfile::Builder::new()
                .prefix("dynlab-classroom-test")
                .tempdir()
                .expect("a temporary directory");
            TestDb {
                target: Target::SqliteDir(dir.path().join("data")),
                _dir: Some(dir),
                external_db: None,
            }
        }
        Backend::Postgres => {
            let (url, name) = fresh_postgres_database();
            TestDb {
                target: Target::Postgres(url),
                _dir: None,
                external_db: matches!(server(), Server::External(_)).then_some(name),
            }
        }
    }
}

/// The URL and name of a new, empty PostgreSQL database.
pub fn fresh_postgres_database() -> (String, String) {
    let server = server();
    let name = format!("t_{:016x}", rand_u64());
    let out = psql(server, &format!("CREATE DATABASE {name}"));
    assert!(out.is_ok(), "CREATE DATABASE {name}: {}", out.unwrap_err());
    (server.url_of(&name), name)
}

/// How to reach the server.
pub enum Server {
    /// `DYNLAB_TEST_POSTGRES`: a URL whose path names the database to connect to.
    External(String),
    /// Our own cluster.
    Own(Cluster),
}

impl Server {
    fn url_of(&self, db: &str) -> String {
        match self {
            Server::External(url) => {
                // Replace the path (the database) of the URL, keep the query.
                let (base, query) = url.split_once('?').unwrap_or((url.as_str(), ""));
                let scheme_end = base.find("://").map_or(0, |i| i + 3);
                let host_end = base[scheme_end..]
                    .find('/')
                    .map_or(base.len(), |i| scheme_end + i);
                let q = if query.is_empty() {
                    String::new()
                } else {
                    format!("?{query}")
                };
                format!("{}/{db}{q}", &base[..host_end])
            }
            Server::Own(c) => format!(
                "postgres://postgres@localhost/{db}?host={}&port={}",
                c.socket_dir.display(),
                PORT
            ),
        }
    }
}

const PORT: u16 = 5432;

/// A throwaway cluster, removed at exit.
pub struct Cluster {
    root: PathBuf,
    bin: PathBuf,
    socket_dir: PathBuf,
    run_as: Option<String>,
}

static SERVER: OnceLock<Server> = OnceLock::new();
static CLUSTER_ROOT: OnceLock<(PathBuf, PathBuf, Option<String>)> = OnceLock::new();

pub fn server() -> &'static Server {
    SERVER.get_or_init(|| match std::env::var("DYNLAB_TEST_POSTGRES") {
        Ok(url) if !url.is_empty() => Server::External(url),
        _ => Server::Own(start_cluster()),
    })
}

fn rand_u64() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u128(
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos()),
    );
    h.write_u32(std::process::id());
    h.finish()
}

/// Where PostgreSQL's server programs are: Debian's versioned directory (newest), else
/// `initdb` on the PATH.
fn find_bin() -> Option<PathBuf> {
    let mut versions: Vec<(u32, PathBuf)> = std::fs::read_dir("/usr/lib/postgresql")
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let v: u32 = e.file_name().to_str()?.parse().ok()?;
            let bin = e.path().join("bin");
            bin.join("initdb").exists().then_some((v, bin))
        })
        .collect();
    versions.sort();
    if let Some((_, bin)) = versions.pop() {
        return Some(bin);
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).find(|d| d.join("initdb").exists() && d.join("pg_ctl").exists())
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions and cannot fail.
    unsafe { libc::geteuid() == 0 }
}

fn run(cmd: &mut Command) -> Result<String, String> {
    let out = cmd.output().map_err(|e| format!("{cmd:?}: {e}"))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        Err(format!(
            "{cmd:?} failed ({}): {}{}",
            out.status,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        ))
    }
}

fn as_user(run_as: &Option<String>, program: &Path) -> Command {
    match run_as {
        Some(user) => {
            let mut c = Command::new("runuser");
            c.args(["-u", user, "--"]).arg(program);
            c
        }
        None => Command::new(program),
    }
}

fn start_cluster() -> Cluster {
    let Some(bin) = find_bin() else {
        panic!(
            "PostgreSQL's server programs (initdb, pg_ctl) were not found in \
             /usr/lib/postgresql/*/bin or on the PATH: install them (Debian: \
             `apt-get install postgresql`), or set DYNLAB_TEST_POSTGRES to the URL of a \
             server where the tests may create databases"
        );
    };
    remove_stale_clusters(&bin);
    let run_as = if is_root() {
        if run(Command::new("id").args(["-u", "postgres"])).is_err() {
            run(Command::new("useradd").args([
                "--system",
                "--no-create-home",
                "--shell",
                "/usr/sbin/nologin",
                "postgres",
            ]))
            .unwrap_or_else(|e| panic!("initdb refuses root and no 'postgres' user: {e}"));
        }
        Some("postgres".to_string())
    } else {
        None
    };
    let root = std::env::temp_dir().join(format!(
        "dynlab-pg-{}-{:08x}",
        std::process::id(),
        rand_u64() as u32
    ));
    std::fs::create_dir_all(&root).expect("cluster directory");
    if let Some(user) = &run_as {
        run(Command::new("chown").arg(format!("{user}:")).arg(&root))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let data = root.join("data");
    let started = (|| {
        run(as_user(&run_as, &bin.join("initdb"))
            .arg("-D")
            .arg(&data)
            .args(["-U", "postgres", "--auth=trust", "-E", "UTF8", "--no-sync"]))?;
        // Unix socket only (listen_addresses ''), inside the cluster's own directory.
        let opts = format!(
            "-k {} -c listen_addresses='' -p {PORT} -c max_connections=300",
            root.display()
        );
        run(as_user(&run_as, &bin.join("pg_ctl"))
            .arg("-D")
            .arg(&data)
            .args(["-o", &opts, "-l"])
            .arg(root.join("log"))
            .args(["-w", "-t", "60", "start"]))
    })();
    if let Err(e) = started {
        let log = std::fs::read_to_string(root.join("log")).unwrap_or_default();
        let _ = std::fs::remove_dir_all(&root);
        panic!("could not start a throwaway PostgreSQL cluster: {e}\n{log}");
    }
    let _ = CLUSTER_ROOT.set((root.clone(), bin.clone(), run_as.clone()));
    // SAFETY: registering a plain extern "C" function with no arguments.
    unsafe { libc::atexit(stop_cluster_at_exit) };
    Cluster {
        socket_dir: root.clone(),
        root,
        bin,
        run_as,
    }
}

fn stop(root: &Path, bin: &Path, run_as: &Option<String>) {
    let _ = as_user(run_as, &bin.join("pg_ctl"))
        .arg("-D")
        .arg(root.join("data"))
        .args(["-m", "immediate", "-w", "stop"])
        .output();
    let _ = std::fs::remove_dir_all(root);
}

/// The test harness ends the process with `exit`, which runs atexit handlers but not
/// the destructors of statics: so the cluster is stopped here.
extern "C" fn stop_cluster_at_exit() {
    if let Some((root, bin, run_as)) = CLUSTER_ROOT.get() {
        stop(root, bin, run_as);
    }
}

/// Clusters left by test binaries that died (kill -9) before their atexit.
fn remove_stale_clusters(bin: &Path) {
    let Ok(entries) = std::fs::read_dir(std::env::temp_dir()) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix("dynlab-pg-") else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        if !Path::new(&format!("/proc/{pid}")).exists() {
            let run_as = is_root().then(|| "postgres".to_string());
            stop(&e.path(), bin, &run_as);
        }
    }
}

/// Runs one SQL statement on the server's maintenance database.
fn psql(server: &Server, sql: &str) -> Result<(), String> {
    let url = match server {
        Server::External(url) => url.clone(),
        Server::Own(_) => server.url_of("postgres"),
    };
    let sql = sql.to_string();
    // A runtime of its own: this is called from inside tests' runtimes, synchronously.
    std::thread::spawn(move || {
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .map_err(|e| e.to_string())?;
        rt.block_on(async {
            use sqlx::Connection;
            let mut c = sqlx::PgConnection::connect(&url)
                .await
                .map_err(|e| format!("connecting to {url}: {e}"))?;
            sqlx::raw_sql(sqlx::AssertSqlSafe(sql))
                .execute(&mut c)
                .await
                .map_err(|e| e.to_string())?;
            c.close().await.map_err(|e| e.to_string())
        })
    })
    .join()
    .map_err(|_| "the SQL thread panicked".to_string())?
}

impl Drop for Cluster {
    fn drop(&mut self) {
        stop(&self.root, &self.bin, &self.run_as);
    }
}

/// The test worksheet: a pendulum-g variant with a numeric question (2 points, 3
/// attempts), a second numeric one, and a free-text one.
pub const WORKSHEET: &str = r#"
[worksheet]
id = "swing"
activity = "pendulum-g"
[variant.L]
range = [4, 6]
step = 0.1
unit = "m"
[[questions]]
id = "T"
text = "The small-angle period of the {L} pendulum?"
value = "period_small"
unit = "s"
points = 2
[[questions]]
id = "T2"
text = "Twice the period?"
value = "2*period_small"
unit = "s"
[[questions]]
id = "why"
type = "text"
text = "Why?"
"#;
