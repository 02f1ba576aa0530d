//! `dynlab class export|import|list`: the operator's commands on a classroom database,
//! a thin layer over [`dynlab_classroom`].
//!
//! Whoever runs the command line holds the database itself (its data directory, or the
//! PostgreSQL URL), so the commands act as the [`Operator`]: they export any class, list
//! every class, and import a class file into a database with no class yet. That is how
//! a class is backed up, and moved from the default SQLite file to PostgreSQL (export
//! from `--data`, import into `--database`). The file holds the staff's password hashes
//! (so they sign in after a move): `-o FILE` is written readable by its owner only.
//!
//! Every refusal names the flag or the file and what is wrong with it; bad input
//! (a missing file, not a class export, a database that already holds a class, a URL
//! that is not PostgreSQL's) exits with 2, a database that fails with 1.

use crate::Failure;
use dynlab_classroom::{Classroom, Error, Operator, Options, SQLITE_FILE, Target};
use std::path::{Path, PathBuf};

/// The classroom's default data directory, relative to where dynlab runs (the classroom
/// server's default too).
pub const DEFAULT_DATA_DIR: &str = "./dynlab-data";

/// The largest class file `import` reads: an attempt takes about 1 KB in the file (its
/// verdict included), so this holds some 250 000 of them, a whole department's term.
const MAX_EXPORT_BYTES: u64 = 256 << 20;

/// `dynlab class ...`
#[derive(clap::Args)]
pub struct ClassArgs {
    #[command(subcommand)]
    command: ClassCommand,
}

#[derive(clap::Subcommand)]
enum ClassCommand {
    /// Write a class as one JSON file (every student, team, attempt and mark, and its
    /// staff with their password hashes: keep the file private).
    Export {
        /// The class's id (`dynlab class list` shows them).
        #[arg(long = "class", value_name = "ID")]
        class: i64,
        #[command(flatten)]
        store: Store,
        /// Write to FILE (readable by its owner only) instead of standard output.
        #[arg(short = 'o', long = "output", value_name = "FILE")]
        output: Option<PathBuf>,
    },
    /// Load a class file written by `dynlab class export` into a database that holds no
    /// class yet (a new data directory is created); prints the class's id.
    Import {
        /// The class file.
        file: PathBuf,
        #[command(flatten)]
        store: Store,
    },
    /// List the classes of a database: id, join code, students, assignments,
    /// instructors, name.
    List {
        #[command(flatten)]
        store: Store,
        /// Print one JSON array instead of a table.
        #[arg(long)]
        json: bool,
    },
}

/// Which database: a SQLite data directory, or a PostgreSQL URL.
#[derive(clap::Args)]
pub struct Store {
    /// The data directory of the classroom's SQLite file (DIR/classroom.sqlite3); the
    /// default is the classroom server's too.
    #[arg(long, value_name = "DIR", default_value = DEFAULT_DATA_DIR)]
    data: PathBuf,
    /// A PostgreSQL database instead: postgres://user@host/db, or
    /// postgres://user@localhost/db?host=/socket/dir for a unix socket.
    #[arg(long, value_name = "URL", conflicts_with = "data", value_parser = postgres_url)]
    database: Option<String>,
}

/// `--database` takes PostgreSQL URLs only: a directory or a `sqlite:` URL goes with
/// `--data`.
fn postgres_url(text: &str) -> Result<String, String> {
    if matches!(Target::parse(text), Target::Postgres(_)) {
        Ok(text.to_string())
    } else {
        Err(format!(
            "'{text}' is not a PostgreSQL URL: give postgres://user@host/db (a SQLite \
             classroom is a data directory: --data DIR)"
        ))
    }
}

impl Store {
    /// Where the classroom is.
    pub fn target(&self) -> Target {
        match &self.database {
            Some(url) => Target::Postgres(url.clone()),
            None => Target::SqliteDir(self.data.clone()),
        }
    }

    /// The flag that names the database, for messages (never the URL: it may hold a
    /// password).
    fn flag(&self) -> String {
        match &self.database {
            Some(_) => "--database".into(),
            None => format!("--data {}", self.data.display()),
        }
    }

    /// Opens the classroom. `create`: a missing SQLite database is made (import);
    /// otherwise it is refused, so that a mistyped `--data` does not leave an empty
    /// classroom behind.
    async fn open(&self, create: bool) -> Result<Classroom, Failure> {
        if self.database.is_none() && !create {
            let file = self.data.join(SQLITE_FILE);
            if !file.is_file() {
                return Err(Failure::Input(format!(
                    "{}: no classroom here ({} does not exist)",
                    self.flag(),
                    file.display()
                )));
            }
        }
        Classroom::open(&self.target(), Options::default())
            .await
            .map_err(|e| Failure::Run(format!("{}: cannot open the classroom: {e}", self.flag())))
    }
}

/// Runs a `dynlab class` command.
pub fn class(args: &ClassArgs) -> Result<(), Failure> {
    let runtime = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| Failure::Run(format!("cannot start the runtime: {e}")))?;
    runtime.block_on(async {
        match &args.command {
            ClassCommand::Export {
                class,
                store,
                output,
            } => export(*class, store, output.as_deref()).await,
            ClassCommand::Import { file, store } => import(file, store).await,
            ClassCommand::List { store, json } => list(store, *json).await,
        }
    })
}

async fn export(class_id: i64, store: &Store, output: Option<&Path>) -> Result<(), Failure> {
    let c = store.open(false).await?;
    let op = Operator::with_database_access();
    let exported = c.export_class_operator(op, class_id).await;
    c.close().await;
    let e = exported.map_err(|e| match e {
        Error::NotFound { .. } => Failure::Input(format!(
            "--class {class_id}: {} has no class with this id (`dynlab class list` shows them)",
            store.flag()
        )),
        e => Failure::Run(format!("{}: {e}", store.flag())),
    })?;
    let json = serde_json::to_string_pretty(&e)
        .map_err(|e| Failure::Run(format!("the class as JSON: {e}")))?;
    match output {
        None => println!("{json}"),
        Some(path) => {
            write_private(path, &format!("{json}\n"))
                .map_err(|e| Failure::Input(format!("-o {}: {e}", path.display())))?;
            eprintln!(
                "wrote {} (class {} '{}': {} students, {} assignments, {} submissions, {} marks)",
                path.display(),
                e.class.id,
                e.class.name,
                e.students.len(),
                e.assignments.len(),
                e.submissions.len(),
                e.marks.len()
            );
        }
    }
    Ok(())
}

/// Writes `text` to a new or truncated file only its owner may read (unix mode 0600):
/// the export holds password hashes.
fn write_private(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::mode(&mut options, 0o600);
    let mut f = options.open(path)?;
    f.write_all(text.as_bytes())?;
    f.sync_all()
}

async fn import(file: &Path, store: &Store) -> Result<(), Failure> {
    let text = crate::limits::read_text(file, MAX_EXPORT_BYTES, "the class file")?;
    let name = file.display();
    // A look before the database is touched (or a data directory made): JSON, a class
    // export, a version this dynlab reads.
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Failure::Input(format!("{name} is not a dynlab class export: {e}")))?;
    if value.get("format").and_then(|f| f.as_str()) != Some(dynlab_classroom::EXPORT_FORMAT) {
        return Err(Failure::Input(format!(
            "{name} is not a dynlab class export (no \"format\": \"{}\" in it; \
             `dynlab class export` writes one)",
            dynlab_classroom::EXPORT_FORMAT
        )));
    }
    let version = value.get("version").and_then(|v| v.as_u64()).unwrap_or(0);
    if !(1..=u64::from(dynlab_classroom::EXPORT_VERSION)).contains(&version) {
        return Err(Failure::Input(format!(
            "{name} is a dynlab class export of version {version}; this dynlab reads \
             versions 1 to {} (a newer dynlab wrote it?)",
            dynlab_classroom::EXPORT_VERSION
        )));
    }
    let c = store.open(true).await?;
    let op = Operator::with_database_access();
    let imported = c.import_class(op, &text).await;
    let result = match imported {
        Ok(id) => {
            println!("{id}");
            eprintln!("imported class {id} into {}", store.flag());
            Ok(())
        }
        Err(Error::Invalid { field, message }) if field == "database" => {
            let classes = c.list_classes(op).await.unwrap_or_default();
            let file_class = value.pointer("/class/id").and_then(|v| v.as_i64());
            let what = match classes.iter().find(|k| Some(k.id) == file_class) {
                Some(k) => format!("already holds this class (id {}, '{}')", k.id, k.name),
                None => format!("already holds {} class(es)", classes.len()),
            };
            Err(Failure::Input(format!(
                "{}: {what}; {message}: give a new --data directory or an empty --database",
                store.flag()
            )))
        }
        Err(Error::Invalid { field, message }) => Err(Failure::Input(format!(
            "{name} is not a class file this dynlab imports ({field}: {message})"
        ))),
        Err(e) => Err(Failure::Run(format!(
            "importing {name} into {}: {e}",
            store.flag()
        ))),
    };
    c.close().await;
    result
}

async fn list(store: &Store, json: bool) -> Result<(), Failure> {
    let c = store.open(false).await?;
    let classes = c.list_classes(Operator::with_database_access()).await;
    c.close().await;
    let classes = classes.map_err(|e| Failure::Run(format!("{}: {e}", store.flag())))?;
    if json {
        let text = serde_json::to_string_pretty(&classes)
            .map_err(|e| Failure::Run(format!("the list as JSON: {e}")))?;
        println!("{text}");
        return Ok(());
    }
    if classes.is_empty() {
        eprintln!("{}: no classes yet", store.flag());
        return Ok(());
    }
    println!(
        "{:>6}  {:<9}  {:>8}  {:>11}  {:<20}  name",
        "id", "join code", "students", "assignments", "instructors"
    );
    for k in &classes {
        println!(
            "{:>6}  {:<9}  {:>8}  {:>11}  {:<20}  {}",
            k.id,
            k.join_code,
            k.students,
            k.assignments,
            k.instructors.join(","),
            k.name
        );
    }
    Ok(())
}
