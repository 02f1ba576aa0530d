//! `dynlab class export|import|list` end to end, running the real binary: a class made
//! with the library in one data directory, exported by the command line, imported into
//! an empty one (and into PostgreSQL) by the command line, is the same class; every
//! refusal names its flag or file and exits with 2.

// The classroom's test databases: a fresh SQLite directory or a fresh PostgreSQL
// database on a throwaway cluster (started by this test binary, removed at exit).
#[path = "../../classroom/tests/common/mod.rs"]
mod common;

use common::{Backend, WORKSHEET, fresh};
use dynlab_classroom::{
    AttemptsPolicy, Classroom, NewAssignment, Operator, Options, Target, now_ms,
};
use std::path::Path;
use std::process::{Command, Output};

fn dynlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

fn stdout(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout.clone()).unwrap()
}

/// The refusal's message, after checking the exit code 2 (bad input).
fn refused(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    err
}

fn block_on<F: std::future::Future>(f: F) -> F::Output {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .unwrap()
        .block_on(f)
}

/// A class with a team's work in it, made with the library at `target`: a right
/// answer, a wrong one, a free-text answer and its mark. Returns the class's id.
async fn make_class(target: &Target) -> i64 {
    let c = Classroom::open(target, Options::default()).await.unwrap();
    let token = c.setup_token().unwrap().to_string();
    let (prof, _) = c
        .redeem_setup(&token, "prof", "Prof. Gray", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&prof, "Dynamics 101").await.unwrap();
    let a = c
        .create_assignment(
            &prof,
            class.id,
            &NewAssignment {
                title: None,
                worksheet_toml: WORKSHEET.into(),
                opens_at: now_ms() - 1000,
                closes_at: now_ms() + 3_600_000,
                team_size: 3,
                attempts: AttemptsPolicy::Worksheet,
                roles: None,
            },
        )
        .await
        .unwrap();
    let ada = c
        .join("127.0.0.1", &class.join_code, "Ada", Some("900123"))
        .await
        .unwrap()
        .student;
    let bo = c
        .join("127.0.0.1", &class.join_code, "Bo", None)
        .await
        .unwrap()
        .student;
    let team = c.create_team(&ada, a.id, "Pendulums").await.unwrap();
    c.join_team(&bo, a.id, &team.code).await.unwrap();
    c.submit(&ada, a.id, "T", "1 s").await.unwrap();
    let why = c
        .submit(&bo, a.id, "why", "The period depends on L and g.")
        .await
        .unwrap();
    c.mark(&prof, why.id, 1.0, Some("Right.")).await.unwrap();
    c.close().await;
    class.id
}

/// The library's export of class `id` at `target`, as JSON.
async fn library_export(target: &Target, id: i64) -> serde_json::Value {
    let c = Classroom::open(target, Options::default()).await.unwrap();
    let json = c
        .export_json(Operator::with_database_access(), id)
        .await
        .unwrap();
    c.close().await;
    serde_json::from_str(&json).unwrap()
}

fn data_dir(target: &Target) -> &str {
    match target {
        Target::SqliteDir(d) => d.to_str().unwrap(),
        Target::Postgres(_) => panic!("not a data directory"),
    }
}

#[test]
fn export_then_import_into_an_empty_data_directory() {
    let (from, to) = (fresh(Backend::Sqlite), fresh(Backend::Sqlite));
    let id = block_on(make_class(&from.target));
    let dir = data_dir(&from.target);

    // list: the class, its join code and its size.
    let list = stdout(&dynlab(&["class", "list", "--data", dir]));
    let want = block_on(library_export(&from.target, id));
    let join_code = want["class"]["join_code"].as_str().unwrap();
    let row = list
        .lines()
        .find(|l| l.contains("Dynamics 101"))
        .unwrap_or_else(|| panic!("{list}"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(
        &cells[..5],
        [&id.to_string(), join_code, "2", "1", "prof"],
        "{list}"
    );
    let listed: serde_json::Value = serde_json::from_str(&stdout(&dynlab(&[
        "class", "list", "--data", dir, "--json",
    ])))
    .unwrap();
    assert_eq!(listed[0]["id"], id);
    assert_eq!(listed[0]["students"], 2);

    // export: to standard output, and to a file only its owner reads; both the library's.
    let id_text = id.to_string();
    let printed: serde_json::Value = serde_json::from_str(&stdout(&dynlab(&[
        "class", "export", "--class", &id_text, "--data", dir,
    ])))
    .unwrap();
    assert_eq!(printed, want);
    assert_eq!(want["marks"].as_array().unwrap().len(), 1);
    let file = from.target_dir_file("class.json");
    let o = dynlab(&[
        "class", "export", "--class", &id_text, "--data", dir, "-o", &file,
    ]);
    stdout(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("2 students, 1 assignments, 2 submissions, 1 marks")
    );
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert_eq!(written, want);
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&file).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o600);
    }

    // import into an empty (not yet existing) data directory: it prints the class's id,
    // and the library's export there is the same file.
    let to_dir = data_dir(&to.target);
    assert!(!Path::new(to_dir).exists());
    let printed_id = stdout(&dynlab(&["class", "import", &file, "--data", to_dir]));
    assert_eq!(printed_id.trim(), id_text);
    assert_eq!(block_on(library_export(&to.target, id)), want);
    // And the class works there: the instructor signs in, the mark counts.
    block_on(async {
        let c = Classroom::open(&to.target, Options::default())
            .await
            .unwrap();
        let (prof, _) = c.login("x", "prof", "a long password").await.unwrap();
        let a = want["assignments"][0]["id"].as_i64().unwrap();
        let g = c.gradebook(&prof, a).await.unwrap();
        assert_eq!(g.teams[0].questions["why"].points, 1.0);
        c.close().await;
    });
    let list2 = stdout(&dynlab(&["class", "list", "--data", to_dir]));
    assert!(
        list2.contains(join_code) && list2.contains("Dynamics 101"),
        "{list2}"
    );
}

#[test]
fn a_class_moves_from_sqlite_to_postgresql() {
    let (from, to) = (fresh(Backend::Sqlite), fresh(Backend::Postgres));
    let id = block_on(make_class(&from.target));
    let file = from.target_dir_file("class.json");
    stdout(&dynlab(&[
        "class",
        "export",
        "--class",
        &id.to_string(),
        "--data",
        data_dir(&from.target),
        "-o",
        &file,
    ]));
    let Target::Postgres(url) = &to.target else {
        unreachable!()
    };
    let printed = stdout(&dynlab(&["class", "import", &file, "--database", url]));
    assert_eq!(printed.trim(), id.to_string());
    let list = stdout(&dynlab(&["class", "list", "--database", url]));
    assert!(list.contains("Dynamics 101"), "{list}");
    let back: serde_json::Value = serde_json::from_str(&stdout(&dynlab(&[
        "class",
        "export",
        "--class",
        &id.to_string(),
        "--database",
        url,
    ])))
    .unwrap();
    assert_eq!(back, block_on(library_export(&from.target, id)));
}

#[test]
fn the_refusals_name_the_flag_and_the_problem() {
    let (from, to) = (fresh(Backend::Sqlite), fresh(Backend::Sqlite));
    let id = block_on(make_class(&from.target));
    let dir = data_dir(&from.target);
    let to_dir = data_dir(&to.target);
    let file = from.target_dir_file("class.json");
    stdout(&dynlab(&[
        "class",
        "export",
        "--class",
        &id.to_string(),
        "--data",
        dir,
        "-o",
        &file,
    ]));

    // A file that is missing, not JSON, JSON but not a class export, a later version.
    let missing = from.target_dir_file("nowhere.json");
    let e = refused(&dynlab(&["class", "import", &missing, "--data", to_dir]));
    assert!(
        e.contains("cannot read the class file") && e.contains("nowhere.json"),
        "{e}"
    );
    let not_json = from.target_dir_file("notes.txt");
    std::fs::write(&not_json, "id,name\n1,Ada\n").unwrap();
    let e = refused(&dynlab(&["class", "import", &not_json, "--data", to_dir]));
    assert!(e.contains("notes.txt is not a dynlab class export"), "{e}");
    let other = from.target_dir_file("other.json");
    std::fs::write(&other, r#"{"format": "something-else", "version": 1}"#).unwrap();
    let e = refused(&dynlab(&["class", "import", &other, "--data", to_dir]));
    assert!(e.contains("other.json is not a dynlab class export"), "{e}");
    let mut future: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    future["version"] = 99.into();
    let future_file = from.target_dir_file("future.json");
    std::fs::write(&future_file, future.to_string()).unwrap();
    let e = refused(&dynlab(&[
        "class",
        "import",
        &future_file,
        "--data",
        to_dir,
    ]));
    let reads = format!(
        "version 99; this dynlab reads versions 1 to {}",
        dynlab_classroom::EXPORT_VERSION
    );
    assert!(e.contains("future.json") && e.contains(&reads), "{e}");
    // None of these touched the data directory.
    assert!(!Path::new(to_dir).exists());

    // A database that already holds the class.
    let e = refused(&dynlab(&["class", "import", &file, "--data", dir]));
    assert!(
        e.contains(&format!("--data {dir}"))
            && e.contains(&format!("already holds this class (id {id}")),
        "{e}"
    );

    // Export: a class id that is not there; a data directory with no classroom, which
    // stays uncreated.
    let e = refused(&dynlab(&[
        "class", "export", "--class", "999", "--data", dir,
    ]));
    assert!(
        e.contains("--class 999") && e.contains("no class with this id"),
        "{e}"
    );
    let e = refused(&dynlab(&[
        "class", "export", "--class", "1", "--data", to_dir,
    ]));
    assert!(
        e.contains(&format!("--data {to_dir}")) && e.contains("no classroom here"),
        "{e}"
    );
    let e = refused(&dynlab(&["class", "list", "--data", to_dir]));
    assert!(e.contains("no classroom here"), "{e}");
    assert!(!Path::new(to_dir).exists());

    // --database takes a PostgreSQL URL only, and not together with --data.
    for url in ["./dynlab-data", "sqlite://x.db", "mysql://h/db"] {
        let e = refused(&dynlab(&["class", "list", "--database", url]));
        assert!(
            e.contains("--database") && e.contains("is not a PostgreSQL URL"),
            "{url}: {e}"
        );
    }
    let e = refused(&dynlab(&[
        "class",
        "list",
        "--database",
        "postgres://u@h/db",
        "--data",
        dir,
    ]));
    assert!(e.contains("cannot be used with"), "{e}");
    // A missing --class.
    let e = refused(&dynlab(&["class", "export", "--data", dir]));
    assert!(e.contains("--class <ID>"), "{e}");
}

trait TempFile {
    /// A path in the test database's temporary directory (beside its data directory).
    fn target_dir_file(&self, name: &str) -> String;
}

impl TempFile for common::TestDb {
    fn target_dir_file(&self, name: &str) -> String {
        let Target::SqliteDir(d) = &self.target else {
            panic!("not a SQLite test database")
        };
        d.parent().unwrap().join(name).to_str().unwrap().to_string()
    }
}
