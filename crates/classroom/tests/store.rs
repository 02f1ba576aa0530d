//! The classroom against both backends: every test here is one async function run
//! twice, on SQLite and on PostgreSQL (the `both!` macro), except the cross-backend
//! export round trip.

#[macro_use]
mod common;

use common::{Backend, TestDb, WORKSHEET, fresh};
use dynlab_classroom::{
    Action, AttemptsPolicy, Caller, Class, ClassRole, Classroom, Error, NewAssignment, Operator,
    Options, Staff, StudentSession, now_ms,
};
use dynlab_worksheet::{History, KeyAnswer, Worksheet, check_answer};
use std::time::Duration;

both!(
    schema_matches_its_description,
    setup_token_makes_one_instructor_once,
    staff_accounts_and_login,
    rate_limits_count_in_the_database,
    sessions_csrf_expiry_and_revocation,
    students_join_and_rejoin,
    teams_codes_sizes_and_seeds,
    submissions_are_judged_by_check_answer,
    concurrent_submissions_never_exceed_the_attempts,
    other_classes_and_teams_are_not_found,
    gradebook_statistics_and_csv,
    roster_random_and_copied_teams,
    export_then_import_into_the_other_backend,
    reopening_keeps_everything,
    two_replicas_opening_at_once,
    the_shipped_worksheets_make_assignments,
    free_text_answers_are_marked,
    the_demo_class_shows_real_work,
);

fn many_tries() -> Options {
    Options {
        rate_max: 10_000,
        ..Options::default()
    }
}

struct World {
    c: Classroom,
    staff: Staff,
    class: Class,
    a: dynlab_classroom::Assignment,
}

fn open_assignment(team_size: u32) -> NewAssignment {
    NewAssignment {
        title: Some("Swing".into()),
        worksheet_toml: WORKSHEET.into(),
        opens_at: now_ms() - 3_600_000,
        closes_at: now_ms() + 3_600_000,
        team_size,
        attempts: AttemptsPolicy::Worksheet,
        roles: None,
    }
}

async fn world(db: &TestDb) -> World {
    let c = db.open_with(many_tries()).await;
    let token = c
        .setup_token()
        .expect("a setup token on first open")
        .to_string();
    let (staff, _) = c
        .redeem_setup(&token, "prof", "Prof. Gray", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&staff, "Dynamics 101").await.unwrap();
    let a = c
        .create_assignment(&staff, class.id, &open_assignment(3))
        .await
        .unwrap();
    World { c, staff, class, a }
}

async fn student(w: &World, name: &str) -> StudentSession {
    w.c.join("10.0.0.1", &w.class.join_code, name, None)
        .await
        .unwrap()
        .student
}

/// The key's SI value of question `q` for `seed`, computed by dynlab-worksheet.
fn key_si(seed: i64, q: &str) -> f64 {
    let ws = Worksheet::load(WORKSHEET).unwrap();
    let key = ws.key(seed as u64).unwrap();
    match &key.answer(q).unwrap().answer {
        KeyAnswer::Numeric { si, .. } => *si,
        other => panic!("not numeric: {other:?}"),
    }
}

fn is_not_found<T: std::fmt::Debug>(r: Result<T, Error>) -> bool {
    matches!(r, Err(Error::NotFound { .. }))
}

// ----------------------------------------------------------------------------------

/// The live schema equals schema.txt (tables, columns, types, nullability, keys,
/// unique constraints and indexes), on each backend: the two migration folders make
/// the same schema, and a change shows in review.
async fn schema_matches_its_description(b: Backend) {
    let db = fresh(b);
    let c = db.open().await;
    let live = describe_schema(&db).await;
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/schema.txt");
    if std::env::var_os("DYNLAB_WRITE_SCHEMA").is_some() && b == Backend::Sqlite {
        std::fs::write(path, &live).unwrap();
    }
    let want = std::fs::read_to_string(path).expect("schema.txt");
    assert_eq!(
        live, want,
        "{b:?}'s live schema differs from schema.txt (DYNLAB_WRITE_SCHEMA=1 rewrites it from SQLite)"
    );
    c.close().await;
}

async fn describe_schema(db: &TestDb) -> String {
    use sqlx::Row;
    let mut out = String::from(
        "# The classroom's schema, as both backends must have it (tests/store.rs compares).\n\
         # Types: int (SQLite INTEGER, PostgreSQL BIGINT), text, real (DOUBLE PRECISION), bool.\n",
    );
    let norm = |t: &str| match t.to_ascii_lowercase().as_str() {
        "integer" | "bigint" => "int".to_string(),
        "text" => "text".into(),
        "double precision" | "real" => "real".into(),
        "boolean" => "bool".into(),
        other => format!("?{other}"),
    };
    match &db.target {
        dynlab_classroom::Target::SqliteDir(dir) => {
            let url = format!(
                "sqlite://{}",
                dir.join(dynlab_classroom::SQLITE_FILE).display()
            );
            let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
            let tables: Vec<String> = sqlx::query(
                "SELECT name FROM sqlite_master WHERE type = 'table'
                 AND name NOT LIKE 'sqlite_%' AND name <> '_sqlx_migrations' ORDER BY name",
            )
            .fetch_all(&pool)
            .await
            .unwrap()
            .iter()
            .map(|r| r.get("name"))
            .collect();
            for t in tables {
                out += &format!("\ntable {t}\n");
                let cols = sqlx::query(
                    "SELECT name, type, \"notnull\" AS nn, pk FROM pragma_table_info($1) ORDER BY cid",
                )
                .bind(&t)
                .fetch_all(&pool)
                .await
                .unwrap();
                let mut pk: Vec<(i64, String)> = Vec::new();
                for r in &cols {
                    let name: String = r.get("name");
                    let p: i64 = r.get("pk");
                    let nn = r.get::<i64, _>("nn") == 1 || p > 0;
                    if p > 0 {
                        pk.push((p, name.clone()));
                    }
                    out += &format!(
                        "  {name} {}{}\n",
                        norm(&r.get::<String, _>("type")),
                        if nn { " not null" } else { "" }
                    );
                }
                pk.sort();
                out += &format!(
                    "  primary key ({})\n",
                    pk.into_iter().map(|p| p.1).collect::<Vec<_>>().join(", ")
                );
                let idx =
                    sqlx::query("SELECT name, \"unique\" AS u, origin FROM pragma_index_list($1)")
                        .bind(&t)
                        .fetch_all(&pool)
                        .await
                        .unwrap();
                let mut lines = Vec::new();
                for r in &idx {
                    let origin: String = r.get("origin");
                    if origin == "pk" {
                        continue;
                    }
                    let name: String = r.get("name");
                    let cols: Vec<String> =
                        sqlx::query("SELECT name FROM pragma_index_info($1) ORDER BY seqno")
                            .bind(&name)
                            .fetch_all(&pool)
                            .await
                            .unwrap()
                            .iter()
                            .map(|r| r.get("name"))
                            .collect();
                    lines.push(if origin == "u" {
                        format!("  unique ({})\n", cols.join(", "))
                    } else {
                        format!("  index {name} ({})\n", cols.join(", "))
                    });
                }
                let fks = sqlx::query(
                    "SELECT \"from\" AS c, \"table\" AS t, \"to\" AS r, on_delete FROM pragma_foreign_key_list($1)",
                )
                .bind(&t)
                .fetch_all(&pool)
                .await
                .unwrap();
                for r in &fks {
                    lines.push(format!(
                        "  foreign key ({}) references {} ({}) on delete {}\n",
                        r.get::<String, _>("c"),
                        r.get::<String, _>("t"),
                        r.get::<String, _>("r"),
                        r.get::<String, _>("on_delete").to_lowercase()
                    ));
                }
                lines.sort();
                out += &lines.concat();
            }
            pool.close().await;
        }
        dynlab_classroom::Target::Postgres(url) => {
            let pool = sqlx::PgPool::connect(url).await.unwrap();
            let tables: Vec<String> = sqlx::query(
                "SELECT table_name::text AS name FROM information_schema.tables
                 WHERE table_schema = 'public' AND table_name <> '_sqlx_migrations'
                 ORDER BY table_name",
            )
            .fetch_all(&pool)
            .await
            .unwrap()
            .iter()
            .map(|r| r.get("name"))
            .collect();
            for t in tables {
                out += &format!("\ntable {t}\n");
                let cols = sqlx::query(
                    "SELECT column_name::text AS name, data_type::text AS ty, is_nullable::text AS n
                     FROM information_schema.columns WHERE table_schema = 'public' AND table_name = $1
                     ORDER BY ordinal_position",
                )
                .bind(&t)
                .fetch_all(&pool)
                .await
                .unwrap();
                for r in &cols {
                    let name: String = r.get("name");
                    out += &format!(
                        "  {name} {}{}\n",
                        norm(&r.get::<String, _>("ty")),
                        if r.get::<String, _>("n") == "NO" {
                            " not null"
                        } else {
                            ""
                        }
                    );
                }
                // Keys and indexes from pg_index: columns in key order.
                let idx = sqlx::query(
                    "SELECT i.relname::text AS name, x.indisprimary AS pk, x.indisunique AS u,
                            (con.oid IS NOT NULL) AS constraint_backed,
                            array_to_string(ARRAY(
                                SELECT a.attname::text FROM unnest(x.indkey) WITH ORDINALITY k(attnum, n)
                                JOIN pg_attribute a ON a.attrelid = x.indrelid AND a.attnum = k.attnum
                                ORDER BY k.n), ', ') AS cols
                     FROM pg_index x
                     JOIN pg_class i ON i.oid = x.indexrelid
                     JOIN pg_class tb ON tb.oid = x.indrelid
                     LEFT JOIN pg_constraint con ON con.conindid = x.indexrelid AND con.contype IN ('p', 'u')
                     WHERE tb.relname = $1 AND tb.relnamespace = 'public'::regnamespace",
                )
                .bind(&t)
                .fetch_all(&pool)
                .await
                .unwrap();
                let mut lines = Vec::new();
                for r in &idx {
                    let cols: String = r.get("cols");
                    if r.get::<bool, _>("pk") {
                        out += &format!("  primary key ({cols})\n");
                    } else if r.get::<bool, _>("u") && r.get::<bool, _>("constraint_backed") {
                        lines.push(format!("  unique ({cols})\n"));
                    } else {
                        lines.push(format!("  index {} ({cols})\n", r.get::<String, _>("name")));
                    }
                }
                // Single-column foreign keys (all of ours): column, target, ON DELETE.
                let fks = sqlx::query(
                    "SELECT a.attname::text AS c, rt.relname::text AS t, ra.attname::text AS r,
                            CASE con.confdeltype WHEN 'c' THEN 'cascade' WHEN 'n' THEN 'set null'
                                 WHEN 'r' THEN 'restrict' ELSE 'no action' END AS on_delete
                     FROM pg_constraint con
                     JOIN pg_class tb ON tb.oid = con.conrelid
                     JOIN pg_class rt ON rt.oid = con.confrelid
                     JOIN pg_attribute a ON a.attrelid = con.conrelid AND a.attnum = con.conkey[1]
                     JOIN pg_attribute ra ON ra.attrelid = con.confrelid AND ra.attnum = con.confkey[1]
                     WHERE con.contype = 'f' AND tb.relname = $1 AND tb.relnamespace = 'public'::regnamespace",
                )
                .bind(&t)
                .fetch_all(&pool)
                .await
                .unwrap();
                for r in &fks {
                    lines.push(format!(
                        "  foreign key ({}) references {} ({}) on delete {}\n",
                        r.get::<String, _>("c"),
                        r.get::<String, _>("t"),
                        r.get::<String, _>("r"),
                        r.get::<String, _>("on_delete")
                    ));
                }
                lines.sort();
                out += &lines.concat();
            }
            pool.close().await;
        }
    }
    out
}

async fn stored_session_hashes(db: &TestDb) -> Vec<String> {
    use sqlx::Row;
    let sql = "SELECT token_hash FROM sessions";
    match &db.target {
        dynlab_classroom::Target::SqliteDir(dir) => {
            let url = format!(
                "sqlite://{}",
                dir.join(dynlab_classroom::SQLITE_FILE).display()
            );
            let pool = sqlx::SqlitePool::connect(&url).await.unwrap();
            let rows = sqlx::query(sql).fetch_all(&pool).await.unwrap();
            rows.iter().map(|r| r.get("token_hash")).collect()
        }
        dynlab_classroom::Target::Postgres(url) => {
            let pool = sqlx::PgPool::connect(url).await.unwrap();
            let rows = sqlx::query(sql).fetch_all(&pool).await.unwrap();
            rows.iter().map(|r| r.get("token_hash")).collect()
        }
    }
}

async fn setup_token_makes_one_instructor_once(b: Backend) {
    let db = fresh(b);
    let c = db.open().await;
    let token = c
        .setup_token()
        .expect("first open makes a setup token")
        .to_string();
    assert!(token.len() >= 64);
    // A second replica opening at the same time gets its own working token.
    let c2 = db.open().await;
    assert!(c2.setup_token().is_some());
    let wrong = c
        .redeem_setup("not-the-token", "prof", "Prof", "a long password")
        .await;
    assert!(matches!(wrong, Err(Error::Unauthenticated(_))), "{wrong:?}");
    let short = c.redeem_setup(&token, "prof", "Prof", "short").await;
    assert!(
        matches!(&short, Err(Error::Invalid { field, .. }) if field == "password"),
        "{short:?}"
    );
    let (staff, session) = c
        .redeem_setup(&token, "Prof", "Prof. Gray", "a long password")
        .await
        .unwrap();
    assert!(staff.is_admin());
    assert_eq!(staff.username(), "prof");
    assert!(
        matches!(c.authenticate(&session.token).await, Ok(Caller::Staff(s)) if s.id() == staff.id())
    );
    // Usable once: neither it nor the other replica's token works any more.
    for t in [token.as_str(), c2.setup_token().unwrap()] {
        let again = c
            .redeem_setup(t, "prof2", "Someone", "a long password")
            .await;
        assert!(matches!(again, Err(Error::Unauthenticated(_))), "{again:?}");
    }
    c.close().await;
    c2.close().await;
    // Once an instructor exists, opening makes no token.
    let c3 = db.open().await;
    assert!(c3.setup_token().is_none());
    c3.close().await;
}

async fn staff_accounts_and_login(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let ta =
        w.c.create_staff(&w.staff, "ta1", "A TA", "another long one", false)
            .await
            .unwrap();
    let dup =
        w.c.create_staff(&w.staff, "TA1", "Again", "another long one", false)
            .await;
    assert!(
        matches!(&dup, Err(Error::Conflict { field, .. }) if field == "username"),
        "{dup:?}"
    );
    let (ta_staff, _) =
        w.c.login("1.2.3.4", "ta1", "another long one")
            .await
            .unwrap();
    assert_eq!(ta_staff.id(), ta.id);
    assert!(!ta_staff.is_admin());
    let bad = w.c.login("1.2.3.4", "ta1", "wrong password!").await;
    assert!(matches!(bad, Err(Error::Unauthenticated(_))));
    let nobody = w.c.login("1.2.3.4", "nobody", "wrong password!").await;
    assert!(matches!(nobody, Err(Error::Unauthenticated(_))));
    // A TA is not an admin: no accounts.
    let r =
        w.c.create_staff(&ta_staff, "ta2", "B", "another long one", false)
            .await;
    assert!(matches!(r, Err(Error::Forbidden(_))));
    // A TA of the class sees it, and may not create assignments.
    assert!(is_not_found(w.c.class(&ta_staff, w.class.id).await));
    w.c.add_class_staff(&w.staff, w.class.id, "ta1", ClassRole::Ta)
        .await
        .unwrap();
    assert_eq!(
        w.c.class(&ta_staff, w.class.id).await.unwrap().role,
        ClassRole::Ta
    );
    let r =
        w.c.create_assignment(&ta_staff, w.class.id, &open_assignment(3))
            .await;
    assert!(matches!(r, Err(Error::Forbidden(_))), "{r:?}");
    let r =
        w.c.add_class_staff(&ta_staff, w.class.id, "prof", ClassRole::Ta)
            .await;
    assert!(matches!(r, Err(Error::Forbidden(_))));
    let r =
        w.c.add_class_staff(&w.staff, w.class.id, "ta1", ClassRole::Ta)
            .await;
    assert!(matches!(r, Err(Error::Conflict { .. })));
    w.c.close().await;
}

async fn rate_limits_count_in_the_database(b: Backend) {
    let db = fresh(b);
    let opts = Options {
        rate_max: 3,
        ..Options::default()
    };
    let c = db.open_with(opts.clone()).await;
    let token = c.setup_token().unwrap().to_string();
    let (prof, _) = c
        .redeem_setup(&token, "prof", "Prof", "a long password")
        .await
        .unwrap();
    for _ in 0..3 {
        let r = c.login("9.9.9.9", "prof", "wrong password!").await;
        assert!(matches!(r, Err(Error::Unauthenticated(_))), "{r:?}");
    }
    // The fourth try from that address is refused before the password is looked at,
    // even a right one, and on another replica too (the count is in the database).
    let other = db.open_with(opts).await;
    let r = other.login("9.9.9.9", "prof", "a long password").await;
    assert!(
        matches!(r, Err(Error::RateLimited { retry_after_s }) if (1..=600).contains(&retry_after_s)),
        "{r:?}"
    );
    // The user name is a bucket too: another address cannot continue the guessing.
    let r = c.login("8.8.8.8", "prof", "a long password").await;
    assert!(matches!(r, Err(Error::RateLimited { .. })), "{r:?}");
    // Other buckets are free.
    c.throttle("join:7.7.7.7").await.unwrap();
    // Guessing one student's rejoin code from many addresses adds up per student.
    let class = c.create_class(&prof, "C").await.unwrap();
    c.join("5.5.5.0", &class.join_code, "Ada", None)
        .await
        .unwrap();
    for i in 1..=3 {
        let r = c
            .rejoin(&format!("5.5.5.{i}"), &class.join_code, "Ada", "23456789A")
            .await;
        assert!(matches!(r, Err(Error::Unauthenticated(_))), "{r:?}");
    }
    let r = c
        .rejoin("5.5.5.9", &class.join_code, "Ada", "23456789A")
        .await;
    assert!(matches!(r, Err(Error::RateLimited { .. })), "{r:?}");
    c.close().await;
    other.close().await;
}

async fn sessions_csrf_expiry_and_revocation(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let joined =
        w.c.join("1.1.1.1", &w.class.join_code, "Ada", None)
            .await
            .unwrap();
    let caller = w.c.authenticate(&joined.session.token).await.unwrap();
    assert!(matches!(&caller, Caller::Student(s) if s.student_id() == joined.student.student_id()));
    w.c.check_csrf(&caller, &joined.session.csrf).await.unwrap();
    let r = w.c.check_csrf(&caller, "forged").await;
    assert!(matches!(r, Err(Error::Forbidden(_))));
    // Only a hash is stored: the token itself is nowhere in the sessions table.
    let stored = stored_session_hashes(&db).await;
    assert!(stored.contains(&dynlab_classroom::secret::hash_token(&joined.session.token)));
    assert!(!stored.contains(&joined.session.token));
    // Revoked by the instructor (a lost phone): gone on every replica.
    let n =
        w.c.revoke_student_sessions(&w.staff, joined.student.student_id())
            .await
            .unwrap();
    assert_eq!(n, 1);
    assert!(matches!(
        w.c.authenticate(&joined.session.token).await,
        Err(Error::Unauthenticated(_))
    ));
    // Logout.
    let (_, s2) =
        w.c.rejoin("1.1.1.1", &w.class.join_code, "Ada", &joined.rejoin_code)
            .await
            .unwrap();
    let caller = w.c.authenticate(&s2.token).await.unwrap();
    w.c.logout(&caller).await.unwrap();
    assert!(w.c.authenticate(&s2.token).await.is_err());
    // Expiry: a classroom whose sessions last 50 ms.
    let short = db
        .open_with(Options {
            session_ttl: Duration::from_millis(50),
            ..many_tries()
        })
        .await;
    let (_, s3) = short
        .rejoin("1.1.1.1", &w.class.join_code, "Ada", &joined.rejoin_code)
        .await
        .unwrap();
    assert!(short.authenticate(&s3.token).await.is_ok());
    tokio::time::sleep(Duration::from_millis(120)).await;
    assert!(matches!(
        short.authenticate(&s3.token).await,
        Err(Error::Unauthenticated("the session has expired"))
    ));
    assert!(short.purge_expired().await.unwrap() >= 1);
    short.close().await;
    w.c.close().await;
}

async fn students_join_and_rejoin(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    // The code as a student might type it: lower case, with dashes and spaces.
    let code = &w.class.join_code;
    let typed = format!(
        " {}-{}-{} ",
        code[..3].to_lowercase(),
        &code[3..6],
        &code[6..]
    );
    let j =
        w.c.join("1.1.1.1", &typed, "Ada Lovelace", Some("900123"))
            .await
            .unwrap();
    assert_eq!(j.student.class_id(), w.class.id);
    assert_eq!(j.rejoin_code.len(), 9);
    let dup = w.c.join("1.1.1.2", code, " Ada Lovelace ", None).await;
    assert!(
        matches!(&dup, Err(Error::Conflict { field, .. }) if field == "name"),
        "{dup:?}"
    );
    let wrong_code = w.c.join("1.1.1.2", "ZZZZZZZZZ", "Bob", None).await;
    assert!(matches!(wrong_code, Err(Error::Unauthenticated(_))));
    let long = w.c.join("1.1.1.2", code, &"x".repeat(101), None).await;
    assert!(
        matches!(&long, Err(Error::Invalid { field, .. }) if field == "name"),
        "{long:?}"
    );
    let empty = w.c.join("1.1.1.2", code, "   ", None).await;
    assert!(matches!(&empty, Err(Error::Invalid { field, .. }) if field == "name"));
    let ctrl = w.c.join("1.1.1.2", code, "Bob\u{7}", None).await;
    assert!(matches!(&ctrl, Err(Error::Invalid { .. })));
    let long_id =
        w.c.join("1.1.1.2", code, "Bob", Some(&"9".repeat(65)))
            .await;
    assert!(matches!(&long_id, Err(Error::Invalid { field, .. }) if field == "student_id"));
    // Rejoin with the personal code; a wrong code or name is refused.
    let (again, _) =
        w.c.rejoin(
            "1.1.1.1",
            code,
            "Ada Lovelace",
            &j.rejoin_code.to_lowercase(),
        )
        .await
        .unwrap();
    assert_eq!(again.student_id(), j.student.student_id());
    assert!(
        w.c.rejoin("1.1.1.1", code, "Ada Lovelace", "23456789A")
            .await
            .is_err()
    );
    assert!(
        w.c.rejoin("1.1.1.1", code, "Bob", &j.rejoin_code)
            .await
            .is_err()
    );
    // A new join code: the old one stops working.
    let new = w.c.new_join_code(&w.staff, w.class.id).await.unwrap();
    assert_ne!(&new, code);
    assert!(w.c.join("1.1.1.3", code, "Cy", None).await.is_err());
    assert!(w.c.join("1.1.1.3", &new, "Cy", None).await.is_ok());
    let roster = w.c.roster(&w.staff, w.class.id).await.unwrap();
    let names: Vec<&str> = roster.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["Ada Lovelace", "Cy"]);
    assert_eq!(roster[0].student_number.as_deref(), Some("900123"));
    w.c.close().await;
}

async fn teams_codes_sizes_and_seeds(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let [s1, s2, s3, s4] = [
        student(&w, "A").await,
        student(&w, "B").await,
        student(&w, "C").await,
        student(&w, "D").await,
    ];
    let t = w.c.create_team(&s1, w.a.id, "Pendulums").await.unwrap();
    assert_eq!(t.members.len(), 1);
    assert_eq!(t.seed, dynlab_classroom::secret::team_seed(w.a.id, t.id));
    let dup = w.c.create_team(&s2, w.a.id, "Pendulums").await;
    assert!(
        matches!(&dup, Err(Error::Conflict { field, .. }) if field == "name"),
        "{dup:?}"
    );
    let again = w.c.create_team(&s1, w.a.id, "Other").await;
    assert!(
        matches!(&again, Err(Error::Conflict { field, .. }) if field == "team"),
        "{again:?}"
    );
    let bad = w.c.join_team(&s2, w.a.id, "NOPE22").await;
    assert!(matches!(&bad, Err(Error::Invalid { field, .. }) if field == "code"));
    w.c.join_team(&s2, w.a.id, &t.code.to_lowercase())
        .await
        .unwrap();
    let t3 = w.c.join_team(&s3, w.a.id, &t.code).await.unwrap();
    assert_eq!(t3.members.len(), 3);
    // Team size 3: the fourth is refused.
    let full = w.c.join_team(&s4, w.a.id, &t.code).await;
    assert!(
        matches!(&full, Err(Error::Conflict { field, .. }) if field == "team"),
        "{full:?}"
    );
    // The team page: its variant's parameters equal the worksheet's for the seed.
    let view = w.c.my_team_work(&s2, w.a.id).await.unwrap();
    let ws = Worksheet::load(WORKSHEET).unwrap();
    assert_eq!(view.given, ws.variant(t.seed as u64).given);
    assert_eq!(view.team.id, t.id);
    // Leaving frees the place.
    w.c.leave_team(&s3, w.a.id).await.unwrap();
    assert!(w.c.my_team(&s3, w.a.id).await.unwrap().is_none());
    w.c.join_team(&s4, w.a.id, &t.code).await.unwrap();
    // Staff move students regardless of size; the seed never changes.
    w.c.move_student(&w.staff, w.a.id, s3.student_id(), Some(t.id))
        .await
        .unwrap();
    let teams = w.c.teams(&w.staff, w.a.id).await.unwrap();
    assert_eq!(teams.len(), 1);
    assert_eq!(teams[0].members.len(), 4);
    assert_eq!(teams[0].seed, t.seed);
    w.c.close().await;
}

async fn submissions_are_judged_by_check_answer(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let s1 = student(&w, "A").await;
    let s2 = student(&w, "B").await;
    let lone = student(&w, "Lone").await;
    let no_team = w.c.submit(&lone, w.a.id, "T", "4 s").await;
    assert!(matches!(&no_team, Err(Error::Conflict { field, .. }) if field == "team"));
    let t = w.c.create_team(&s1, w.a.id, "T1").await.unwrap();
    w.c.join_team(&s2, w.a.id, &t.code).await.unwrap();
    let k = key_si(t.seed, "T");

    let ws = Worksheet::load(WORKSHEET).unwrap();
    let key = ws.key(t.seed as u64).unwrap();
    // Before the question closes, nothing a student gets holds its key.
    let first = w.c.submit(&s2, w.a.id, "T", "1 s").await.unwrap();
    let key_text = key.answer("T").unwrap().answer.text();
    let seen =
        serde_json::to_string(&(&first, w.c.my_team_work(&s2, w.a.id).await.unwrap())).unwrap();
    assert!(!seen.contains(&key_text), "{key_text} in {seen}");
    assert!(!seen.contains(&format!("{k}")));
    assert!(!seen.contains(&format!("{:.3}", k)));
    let mut history = History::new();
    history.push("T", "1 s");
    let tries = [
        (&s1, "T", "four seconds".to_string()),  // invalid: no attempt
        (&s2, "T", format!("{} s", 2.0 * k)),    // wrong (twice)
        (&s1, "T2", format!("{} s", 2.0 * k)),   // right, other question
        (&s2, "T", format!("{} min", k / 60.0)), // right, other unit: attempt 3
        (&s1, "T", format!("{k}")),              // already correct
        (&s1, "why", "Because.".to_string()),    // recorded
    ];
    let mut ids = Vec::new();
    for (who, q, text) in &tries {
        let got = w.c.submit(who, w.a.id, q, text).await.unwrap();
        // The stored verdict is check_answer's, on the replayed history.
        let want = check_answer(&ws, &key, q, &history, text).unwrap();
        assert_eq!(got.verdict, want, "{q} {text}");
        history.push(q, text);
        ids.push(got.id);
    }
    assert!(ids.windows(2).all(|p| p[0] < p[1]));
    let view = w.c.my_team_work(&s1, w.a.id).await.unwrap();
    let statuses: Vec<&str> = view.submissions.iter().map(|s| s.status.as_str()).collect();
    assert_eq!(
        statuses,
        [
            "wrong",
            "invalid",
            "wrong",
            "correct",
            "correct",
            "already_correct",
            "recorded"
        ]
    );
    assert_eq!(view.submissions[2].diagnosis.as_deref(), Some("twice"));
    assert_eq!(view.submissions[2].student_name, "B");
    assert!((view.submissions[4].points - 2.0 / 3.0).abs() < 1e-12);
    assert_eq!(view.submissions[4].verdict["attempt"], 3);
    // Closed now: the key is in the verdict.
    assert!(view.submissions[4].verdict["key"].as_str().is_some());
    // Refusals that name the field, and a closed assignment.
    let long = w.c.submit(&s1, w.a.id, "T", &"1".repeat(201)).await;
    assert!(matches!(&long, Err(Error::Invalid { field, .. }) if field == "answer"));
    let unknown = w.c.submit(&s1, w.a.id, "nope", "1").await;
    assert!(matches!(&unknown, Err(Error::Invalid { field, .. }) if field == "question"));
    w.c.set_assignment_times(&w.staff, w.a.id, now_ms() - 7_200_000, now_ms() - 3_600_000)
        .await
        .unwrap();
    let closed = w.c.submit(&s1, w.a.id, "T2", "1 s").await;
    assert!(matches!(closed, Err(Error::Closed(_))), "{closed:?}");
    // An attempts policy overrides the worksheet's: 1 attempt each.
    let one =
        w.c.create_assignment(
            &w.staff,
            w.class.id,
            &NewAssignment {
                attempts: AttemptsPolicy::Limit(1),
                roles: None,
                ..open_assignment(3)
            },
        )
        .await
        .unwrap();
    w.c.create_team(&s1, one.id, "Solo").await.unwrap();
    let v = w.c.submit(&s1, one.id, "T", "1 s").await.unwrap().verdict;
    assert_eq!((v.attempts, v.attempts_left), (1, 0));
    let v = w.c.submit(&s1, one.id, "T", "2 s").await.unwrap().verdict;
    assert_eq!(v.status, dynlab_worksheet::Status::NoAttemptsLeft);
    w.c.close().await;
}

/// Six members' wrong answers at once on a question with 3 attempts: exactly 3 count,
/// numbered 1, 2, 3 (the team's lock serialises the read-judge-insert).
async fn concurrent_submissions_never_exceed_the_attempts(b: Backend) {
    let db = fresh(b);
    let c = db.open_with(many_tries()).await;
    let token = c.setup_token().unwrap().to_string();
    let (staff, _) = c
        .redeem_setup(&token, "prof", "P", "a long password")
        .await
        .unwrap();
    let class = c.create_class(&staff, "C").await.unwrap();
    let a = c
        .create_assignment(&staff, class.id, &open_assignment(6))
        .await
        .unwrap();
    let mut students = Vec::new();
    for i in 0..6 {
        students.push(
            c.join("x", &class.join_code, &format!("S{i}"), None)
                .await
                .unwrap()
                .student,
        );
    }
    let t = c.create_team(&students[0], a.id, "All").await.unwrap();
    for s in &students[1..] {
        c.join_team(s, a.id, &t.code).await.unwrap();
    }
    let mut handles = Vec::new();
    for s in students.clone() {
        let c = c.clone();
        handles.push(tokio::spawn(async move {
            c.submit(&s, a.id, "T", "1000 s").await.unwrap().verdict
        }));
    }
    let mut attempts: Vec<Option<u32>> = Vec::new();
    for h in handles {
        attempts.push(h.await.unwrap().attempt);
    }
    attempts.sort();
    assert_eq!(attempts, [None, None, None, Some(1), Some(2), Some(3)]);
    c.close().await;
}

/// Ids of another team, assignment, class or student: NotFound for students and for
/// staff who do not teach the class.
async fn other_classes_and_teams_are_not_found(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let s1 = student(&w, "A").await;
    let s2 = student(&w, "B").await;
    let t1 = w.c.create_team(&s1, w.a.id, "T1").await.unwrap();
    let t2 = w.c.create_team(&s2, w.a.id, "T2").await.unwrap();
    w.c.submit(&s2, w.a.id, "T", "3 s").await.unwrap();
    // s1 asks for team 2's work, by id.
    assert!(is_not_found(w.c.team_work(&s1, t2.id).await));
    assert_eq!(
        w.c.team_work(&s1, t1.id).await.unwrap().submissions.len(),
        0
    );
    assert_eq!(
        w.c.team_work(&s2, t2.id).await.unwrap().submissions.len(),
        1
    );
    // A second class with its own instructor and student.
    let other =
        w.c.create_staff(&w.staff, "other", "Other Prof", "a long password", false)
            .await
            .unwrap();
    let (other, _) =
        w.c.login("o", &other.username, "a long password")
            .await
            .unwrap();
    let class2 = w.c.create_class(&other, "Statics").await.unwrap();
    let a2 =
        w.c.create_assignment(&other, class2.id, &open_assignment(3))
            .await
            .unwrap();
    let outsider =
        w.c.join("o", &class2.join_code, "Zed", None)
            .await
            .unwrap()
            .student;
    // The outsider student: class 1's assignment, teams and work do not exist for them.
    assert!(is_not_found(
        w.c.assignment_for_student(&outsider, w.a.id).await
    ));
    assert!(is_not_found(w.c.team_work(&outsider, t1.id).await));
    assert!(is_not_found(w.c.create_team(&outsider, w.a.id, "X").await));
    assert!(is_not_found(
        w.c.join_team(&outsider, w.a.id, &t1.code).await
    ));
    assert!(is_not_found(
        w.c.submit(&outsider, w.a.id, "T", "3 s").await
    ));
    assert!(is_not_found(w.c.my_team_work(&outsider, w.a.id).await));
    // A class-1 student cannot reach class 2's assignment either.
    assert!(is_not_found(w.c.submit(&s1, a2.id, "T", "3 s").await));
    // The other instructor: class 1 does not exist for them.
    assert!(is_not_found(w.c.gradebook(&other, w.a.id).await));
    assert!(is_not_found(w.c.gradebook_csv(&other, w.a.id).await));
    assert!(is_not_found(w.c.teams(&other, w.a.id).await));
    assert!(is_not_found(w.c.team_work_staff(&other, t2.id).await));
    assert!(is_not_found(w.c.roster(&other, w.class.id).await));
    assert!(is_not_found(w.c.export_class(&other, w.class.id).await));
    assert!(is_not_found(
        w.c.revoke_student_sessions(&other, s1.student_id()).await
    ));
    assert!(is_not_found(
        w.c.move_student(&other, w.a.id, s1.student_id(), None)
            .await
    ));
    // Moving another class's student into my assignment, or into another assignment's team.
    assert!(is_not_found(
        w.c.move_student(&w.staff, w.a.id, outsider.student_id(), Some(t1.id))
            .await
    ));
    let a1b =
        w.c.create_assignment(&w.staff, w.class.id, &open_assignment(3))
            .await
            .unwrap();
    assert!(is_not_found(
        w.c.move_student(&w.staff, a1b.id, s1.student_id(), Some(t1.id))
            .await
    ));
    // The rightful instructor sees it all.
    assert_eq!(
        w.c.team_work_staff(&w.staff, t2.id)
            .await
            .unwrap()
            .submissions
            .len(),
        1
    );
    w.c.close().await;
}

async fn gradebook_statistics_and_csv(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let a = student(&w, "=Ada").await; // a name a spreadsheet would run as a formula
    let bo = student(&w, "Bo").await;
    let cy = student(&w, "Cy").await;
    let _nobody = student(&w, "Dee").await; // in no team
    let ta = w.c.create_team(&a, w.a.id, "Alpha").await.unwrap();
    w.c.join_team(&bo, w.a.id, &ta.code).await.unwrap();
    let tb = w.c.create_team(&cy, w.a.id, "Beta").await.unwrap();
    let (ka, kb) = (key_si(ta.seed, "T"), key_si(tb.seed, "T"));
    // Alpha: twice (wrong), then right at attempt 2: 2·(2/3) points; Bo submitted twice.
    w.c.submit(&bo, w.a.id, "T", &format!("{} s", 2.0 * ka))
        .await
        .unwrap();
    w.c.submit(&bo, w.a.id, "T", &format!("{ka} s"))
        .await
        .unwrap();
    w.c.submit(&a, w.a.id, "T2", &format!("{} s", 2.0 * ka))
        .await
        .unwrap();
    // Beta: twice the key, three times: no points.
    for _ in 0..3 {
        w.c.submit(&cy, w.a.id, "T", &format!("{} s", 2.0 * kb))
            .await
            .unwrap();
    }
    let g = w.c.gradebook(&w.staff, w.a.id).await.unwrap();
    assert_eq!(g.questions, ["T", "T2", "why"]);
    assert_eq!(g.max_total, 4.0);
    let alpha = g.teams.iter().find(|t| t.name == "Alpha").unwrap();
    let beta = g.teams.iter().find(|t| t.name == "Beta").unwrap();
    assert!((alpha.questions["T"].points - 4.0 / 3.0).abs() < 1e-12);
    assert_eq!(alpha.questions["T"].attempts, 2);
    assert_eq!(alpha.questions["T2"].points, 1.0);
    assert!((alpha.total - 7.0 / 3.0).abs() < 1e-12);
    assert_eq!(beta.total, 0.0);
    assert_eq!(beta.questions["T"].attempts, 3);
    let bo_g = g.students.iter().find(|s| s.name == "Bo").unwrap();
    assert_eq!((bo_g.team.as_deref(), bo_g.attempts), (Some("Alpha"), 2));
    assert!((bo_g.total - 7.0 / 3.0).abs() < 1e-12);
    let dee = g.students.iter().find(|s| s.name == "Dee").unwrap();
    assert_eq!((dee.team.as_deref(), dee.total), (None, 0.0));
    let st = &g.stats[0];
    assert_eq!(st.question, "T");
    assert_eq!((st.teams_attempted, st.teams_correct), (2, 1));
    assert!((st.mean_score - (4.0 / 3.0) / (2.0 * 2.0)).abs() < 1e-12);
    assert_eq!(st.values.len(), 5);
    // The most common wrong answer: twice the key, Beta's 2·kb three times and Alpha's
    // 2·ka once, one mistake though the values differ, diagnosed "twice".
    let top = &st.common_wrong[0];
    assert_eq!((top.count, top.diagnosis.as_deref()), (4, Some("twice")));
    assert!(
        top.diagnosis_message
            .as_deref()
            .is_some_and(|m| !m.is_empty())
    );
    assert_eq!(st.common_wrong.len(), 1);
    // The CSV: one row per student, formula-looking cells neutralised.
    let csv = w.c.gradebook_csv(&w.staff, w.a.id).await.unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "student_id,name,team,total (of 4),T,T2,why");
    assert_eq!(lines.len(), 5);
    assert!(lines.contains(&",'=Ada,Alpha,2.3333,1.3333,1,0"), "{csv}");
    assert!(lines.contains(&",Cy,Beta,0,0,0,0"), "{csv}");
    assert!(lines.contains(&",Dee,,0,0,0,0"), "{csv}");

    // An undiagnosed mistake two teams share is one group too: the same distance from
    // each team's own key (+37 %), with two different values.
    let tc = w.c.create_team(&_nobody, w.a.id, "Gamma").await.unwrap();
    let kc = key_si(tc.seed, "T");
    w.c.submit(&cy, w.a.id, "T2", &format!("{} s", 1.37 * 2.0 * kb))
        .await
        .unwrap();
    w.c.submit(&_nobody, w.a.id, "T2", &format!("{} s", 1.37 * 2.0 * kc))
        .await
        .unwrap();
    let g = w.c.gradebook(&w.staff, w.a.id).await.unwrap();
    let t2 = g.stats.iter().find(|s| s.question == "T2").unwrap();
    let shared = &t2.common_wrong[0];
    assert_eq!(
        (
            shared.count,
            shared.diagnosis.as_deref(),
            shared.off_percent
        ),
        (2, None, Some(37.0)),
        "{:?}",
        t2.common_wrong
    );
    assert_ne!(kb, kc, "two teams' own numbers");
    w.c.close().await;
}

async fn roster_random_and_copied_teams(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let roster =
        "Name,Student ID,Team\nAda,1,Red\nBo,2,Red\nCy,3,Blue\nDee,4,\nEd,5,\nFay,6,\nGus,7,\n";
    let r =
        w.c.import_roster(&w.staff, w.class.id, Some(w.a.id), roster)
            .await
            .unwrap();
    assert_eq!(
        (
            r.students_created,
            r.students_found,
            r.teams_created,
            r.placed
        ),
        (7, 0, 2, 3)
    );
    // Importing again finds everyone and changes nothing.
    let r =
        w.c.import_roster(&w.staff, w.class.id, Some(w.a.id), roster)
            .await
            .unwrap();
    assert_eq!(
        (r.students_created, r.students_found, r.teams_created),
        (0, 7, 0)
    );
    let bad =
        w.c.import_roster(&w.staff, w.class.id, None, "Name\nok\n\u{7}bad\n")
            .await;
    assert!(
        matches!(&bad, Err(Error::Invalid { field, .. }) if field == "roster line 3: name"),
        "{bad:?}"
    );
    // A student joining with a roster name (and its student id) claims the entry and
    // lands in the roster's team; with another student id they cannot.
    let wrong_id = w.c.join("r", &w.class.join_code, "Ada", Some("999")).await;
    assert!(
        matches!(wrong_id, Err(Error::Conflict { .. })),
        "{wrong_id:?}"
    );
    let ada =
        w.c.join("r", &w.class.join_code, "Ada", Some("1"))
            .await
            .unwrap();
    let team = w.c.my_team(&ada.student, w.a.id).await.unwrap().unwrap();
    assert_eq!(team.name, "Red");
    assert!(
        w.c.join("r", &w.class.join_code, "Ada", Some("1"))
            .await
            .is_err()
    );
    // The 4 unplaced students at random into teams of at most 3: sizes 2 and 2.
    let new = w.c.random_teams(&w.staff, w.a.id).await.unwrap();
    let mut sizes: Vec<usize> = new.iter().map(|t| t.members.len()).collect();
    sizes.sort();
    assert_eq!(sizes, [2, 2]);
    assert!(new.iter().all(|t| t.name.starts_with("Team ")));
    let teams = w.c.teams(&w.staff, w.a.id).await.unwrap();
    assert_eq!(teams.iter().map(|t| t.members.len()).sum::<usize>(), 7);
    // Nobody is left for a second draw.
    assert!(w.c.random_teams(&w.staff, w.a.id).await.unwrap().is_empty());
    // Carried to the next assignment: same names and members, new codes and seeds.
    let next =
        w.c.create_assignment(&w.staff, w.class.id, &open_assignment(3))
            .await
            .unwrap();
    let copied = w.c.copy_teams(&w.staff, w.a.id, next.id).await.unwrap();
    assert_eq!(copied.len(), teams.len());
    for (old, new) in teams.iter().zip(&copied) {
        assert_eq!(old.name, new.name);
        assert_eq!(old.members, new.members);
        assert_ne!(old.seed, new.seed);
    }
    let twice = w.c.copy_teams(&w.staff, w.a.id, next.id).await;
    assert!(matches!(twice, Err(Error::Conflict { .. })));
    w.c.close().await;
}

/// A class with some work, exported from `b`, imported into the other backend, and
/// exported again: the two files are equal; the imported class keeps working (new ids
/// after the imported ones).
async fn export_then_import_into_the_other_backend(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let s1 = student(&w, "A").await;
    let s2 = student(&w, "B").await;
    let t = w.c.create_team(&s1, w.a.id, "T1").await.unwrap();
    w.c.join_team(&s2, w.a.id, &t.code).await.unwrap();
    let k = key_si(t.seed, "T");
    w.c.submit(&s1, w.a.id, "T", "1.5 s").await.unwrap();
    w.c.submit(&s2, w.a.id, "T", &format!("{k}")).await.unwrap();
    let why =
        w.c.submit(&s2, w.a.id, "why", "Newton, mostly.")
            .await
            .unwrap();
    w.c.mark(&w.staff, why.id, 0.5, Some("And Galileo?"))
        .await
        .unwrap();
    w.c.mark(&w.staff, why.id, 0.75, Some("And Galileo."))
        .await
        .unwrap();
    w.c.import_roster(&w.staff, w.class.id, None, "name,student_id\nRostered,77\n")
        .await
        .unwrap();
    // The team's room: a draft, notes (a member's and a hint), a hand raised and
    // answered, messages, roles the instructor gave on an assignment with roles.
    let (room, _, _) =
        w.c.enter_room(&Caller::Student(s1.clone()), t.id)
            .await
            .unwrap();
    for act in [
        Action::Draft {
            question: "T2".into(),
            text: "9 s".into(),
        },
        Action::Note {
            question: "T".into(),
            text: "units!".into(),
        },
        Action::Hand {
            question: None,
            raised: true,
        },
    ] {
        w.c.act(&room, act).await.unwrap();
    }
    let (hint, _, _) =
        w.c.enter_room(&Caller::Staff(w.staff.clone()), t.id)
            .await
            .unwrap();
    w.c.act(
        &hint,
        Action::Note {
            question: "T".into(),
            text: "see §3".into(),
        },
    )
    .await
    .unwrap();
    w.c.lower_hand(&w.staff, t.id).await.unwrap();
    w.c.send_message(&w.staff, w.a.id, None, "Ten minutes")
        .await
        .unwrap();
    w.c.send_message(&w.staff, w.a.id, Some(t.id), "Nice")
        .await
        .unwrap();
    let mut with_roles = open_assignment(3);
    with_roles.roles = Some(dynlab_classroom::Roles::pogil());
    let a2 =
        w.c.create_assignment(&w.staff, w.class.id, &with_roles)
            .await
            .unwrap();
    let t2 = w.c.copy_teams(&w.staff, w.a.id, a2.id).await.unwrap()[0].clone();
    let given = std::collections::BTreeMap::from([
        (s1.student_id(), vec!["recorder".to_string()]),
        (
            s2.student_id(),
            vec!["manager".to_string(), "skeptic".to_string()],
        ),
    ]);
    w.c.set_roles(&w.staff, t2.id, &given).await.unwrap();
    let op = Operator::with_database_access();
    let json = w.c.export_json(op, w.class.id).await.unwrap();
    w.c.close().await;

    let other = fresh(match b {
        Backend::Sqlite => Backend::Postgres,
        Backend::Postgres => Backend::Sqlite,
    });
    let c2 = other.open_with(many_tries()).await;
    let id = c2.import_class(op, &json).await.unwrap();
    assert_eq!(id, w.class.id);
    let json2 = c2.export_json(op, id).await.unwrap();
    assert_eq!(json, json2);
    let e: dynlab_classroom::ClassExport = serde_json::from_str(&json).unwrap();
    assert_eq!(
        (e.students.len(), e.submissions.len(), e.teams.len()),
        (3, 3, 2)
    );
    let r = &e.rooms;
    assert_eq!(
        (
            r.drafts.len(),
            r.notes.len(),
            r.hands.len(),
            r.messages.len(),
            r.team_roles.len()
        ),
        (1, 2, 1, 2, 1)
    );
    assert_eq!(r.notes[1].staff_username.as_deref(), Some("prof"));
    assert_eq!(r.hands[0].lowered_by_username.as_deref(), Some("prof"));
    assert!(
        e.assignments[1]
            .roles
            .as_deref()
            .unwrap()
            .contains("recorder")
    );
    // Both marks (the history) travel, the marker by user name.
    assert_eq!(e.version, dynlab_classroom::EXPORT_VERSION);
    let marks: Vec<(f64, &str)> = e
        .marks
        .iter()
        .map(|m| (m.points, m.staff_username.as_str()))
        .collect();
    assert_eq!(marks, [(0.5, "prof"), (0.75, "prof")]);
    // Only into a database with no class.
    let again = c2.import_class(op, &json).await;
    assert!(matches!(&again, Err(Error::Invalid { field, .. }) if field == "database"));
    let garbage = c2.import_class(op, "{\"format\": 1}").await;
    assert!(matches!(&garbage, Err(Error::Invalid { field, .. }) if field == "json"));
    // The instructor signs in with the same password; the students rejoin; work goes on.
    let (prof, _) = c2.login("x", "prof", "a long password").await.unwrap();
    let g = c2.gradebook(&prof, w.a.id).await.unwrap();
    assert_eq!(g.teams[0].questions["T"].attempts, 2);
    // The imported mark counts and is the one the team sees.
    assert_eq!(g.teams[0].questions["why"].points, 0.75);
    let view = c2.team_work_staff(&prof, t.id).await.unwrap();
    let seen = view.submissions.iter().find(|x| x.id == why.id).unwrap();
    let mark = seen.mark.as_ref().expect("the imported mark");
    assert_eq!(
        (
            mark.points,
            mark.comment.as_deref(),
            mark.marked_by.as_str()
        ),
        (0.75, Some("And Galileo."), "Prof. Gray")
    );
    let remark = c2.mark(&prof, why.id, 1.0, None).await.unwrap();
    assert!(remark.id > e.marks.iter().map(|m| m.id).max().unwrap());
    let s3 = c2
        .join("x", &w.class.join_code, "C", None)
        .await
        .unwrap()
        .student;
    assert!(s3.student_id() > s2.student_id());
    let t2 = c2.create_team(&s3, w.a.id, "T2").await.unwrap();
    assert!(t2.id > t.id);
    let sub = c2.submit(&s3, w.a.id, "T", "2 s").await.unwrap();
    assert!(sub.id > e.submissions.iter().map(|s| s.id).max().unwrap());
    let c3 = c2.create_class(&prof, "Another").await.unwrap();
    assert!(c3.id > id);
    c2.close().await;

    // A version 1 file (before marks) still imports; a later version does not.
    let mut v1: serde_json::Value = serde_json::from_str(&json).unwrap();
    v1["version"] = 1.into();
    v1.as_object_mut().unwrap().remove("marks");
    let old = fresh(b);
    let c4 = old.open_with(many_tries()).await;
    let mut future = v1.clone();
    future["version"] = (dynlab_classroom::EXPORT_VERSION + 1).into();
    let r = c4.import_class(op, &future.to_string()).await;
    assert!(
        matches!(&r, Err(Error::Invalid { field, .. }) if field == "format"),
        "{r:?}"
    );
    assert_eq!(c4.import_class(op, &v1.to_string()).await.unwrap(), id);
    let e4 = c4.export_class_operator(op, id).await.unwrap();
    assert_eq!((e4.submissions.len(), e4.marks.len()), (3, 0));
    c4.close().await;
}

/// Closing and reopening (a restart) keeps sessions, teams and work.
async fn reopening_keeps_everything(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let j = w.c.join("x", &w.class.join_code, "A", None).await.unwrap();
    w.c.create_team(&j.student, w.a.id, "T").await.unwrap();
    let sub = w.c.submit(&j.student, w.a.id, "T", "3 s").await.unwrap();
    w.c.close().await;
    let c = db.open_with(many_tries()).await;
    let Caller::Student(s) = c.authenticate(&j.session.token).await.unwrap() else {
        panic!("not a student")
    };
    let view = c.my_team_work(&s, w.a.id).await.unwrap();
    assert_eq!(view.submissions.len(), 1);
    assert_eq!(view.submissions[0].id, sub.id);
    c.close().await;
}

/// Two servers starting at once on a new database both open it (the migration runs
/// once) and both print a setup token that works until the first is used.
async fn two_replicas_opening_at_once(b: Backend) {
    let db = fresh(b);
    let (c1, c2) = tokio::join!(db.open(), db.open());
    let (t1, t2) = (c1.setup_token().unwrap(), c2.setup_token().unwrap());
    assert_ne!(t1, t2);
    let (staff, _) = c2
        .redeem_setup(t1, "prof", "Prof", "a long password")
        .await
        .unwrap();
    let class = c1.create_class(&staff, "Seen by both").await.unwrap();
    assert_eq!(
        c2.class(&staff, class.id).await.unwrap().name,
        "Seen by both"
    );
    assert!(
        c1.redeem_setup(t2, "p2", "P", "a long password")
            .await
            .is_err()
    );
    c1.close().await;
    c2.close().await;
}

/// Every worksheet in worksheets/ loads into the catalogue and makes an assignment; on
/// pendulum-g, a team's right answer (its key, computed by dynlab) is correct.
async fn the_shipped_worksheets_make_assignments(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worksheets");
    let catalog = dynlab_classroom::load_worksheets(std::path::Path::new(dir)).unwrap();
    assert_eq!(catalog.len(), 7, "{catalog:?}");
    let mut made = Vec::new();
    for entry in &catalog {
        let a =
            w.c.create_assignment(
                &w.staff,
                w.class.id,
                &NewAssignment {
                    title: None,
                    worksheet_toml: entry.toml.clone(),
                    ..open_assignment(4)
                },
            )
            .await
            .unwrap();
        assert_eq!(a.worksheet_id, entry.id);
        assert_eq!(a.title, entry.title.chars().take(100).collect::<String>());
        made.push(a);
    }
    let a = made
        .iter()
        .find(|a| a.worksheet_id == "pendulum-g")
        .unwrap();
    let s = student(&w, "A").await;
    let t = w.c.create_team(&s, a.id, "T").await.unwrap();
    let ws = Worksheet::load(&catalog.iter().find(|e| e.id == "pendulum-g").unwrap().toml).unwrap();
    let key = ws.key(t.seed as u64).unwrap();
    let answer = key.answer("g_small").unwrap().answer.text();
    let v =
        w.c.submit(&s, a.id, "g_small", &answer)
            .await
            .unwrap()
            .verdict;
    assert_eq!(
        v.status,
        dynlab_worksheet::Status::Correct,
        "{answer}: {}",
        v.message
    );
    // A bad file is refused naming the field.
    let bad =
        w.c.create_assignment(
            &w.staff,
            w.class.id,
            &NewAssignment {
                worksheet_toml: "[worksheet]\nid = 3\n".into(),
                ..open_assignment(4)
            },
        )
        .await;
    assert!(
        matches!(&bad, Err(Error::Invalid { field, .. }) if field == "worksheet"),
        "{bad:?}"
    );
    w.c.close().await;
}

/// Free-text answers: the class's staff mark them (points within the question's, a
/// comment), a later mark replaces the earlier and the earlier is kept, the gradebook
/// counts the mark of each team's latest answer, and the team sees it.
async fn free_text_answers_are_marked(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let (ada, bo, cy) = (
        student(&w, "Ada").await,
        student(&w, "Bo").await,
        student(&w, "Cy").await,
    );
    let alpha = w.c.create_team(&ada, w.a.id, "Alpha").await.unwrap();
    w.c.join_team(&bo, w.a.id, &alpha.code).await.unwrap();
    w.c.create_team(&cy, w.a.id, "Beta").await.unwrap();
    let k = key_si(alpha.seed, "T");
    let right =
        w.c.submit(&ada, w.a.id, "T", &format!("{k} s"))
            .await
            .unwrap();
    assert_eq!(right.verdict.points, 2.0);
    let empty = w.c.submit(&bo, w.a.id, "why", "   ").await.unwrap();
    assert_eq!(empty.verdict.status, dynlab_worksheet::Status::Invalid);
    let first =
        w.c.submit(&bo, w.a.id, "why", "The period depends on L and g only.")
            .await
            .unwrap();
    let beta_why = w.c.submit(&cy, w.a.id, "why", "Gravity.").await.unwrap();
    let queue = |c: &Classroom, s: &Staff| {
        let (c, s, a) = (c.clone(), s.clone(), w.a.id);
        async move {
            let q = c.unmarked(&s, a).await.unwrap();
            q.iter().map(|x| x.id).collect::<Vec<_>>()
        }
    };
    // Both teams' recorded answers wait, oldest first; the empty one is not among them.
    assert_eq!(queue(&w.c, &w.staff).await, [first.id, beta_why.id]);

    // Refusals: points outside 0..=1 (the question's), a numeric question's submission,
    // an answer that was not recorded, a long comment, an id that does not exist.
    for p in [1.5, -0.1, f64::NAN, f64::INFINITY] {
        let r = w.c.mark(&w.staff, first.id, p, None).await;
        assert!(
            matches!(&r, Err(Error::Invalid { field, .. }) if field == "points"),
            "{p}: {r:?}"
        );
    }
    for id in [right.id, empty.id] {
        let r = w.c.mark(&w.staff, id, 0.0, None).await;
        assert!(
            matches!(&r, Err(Error::Invalid { field, .. }) if field == "submission"),
            "{r:?}"
        );
    }
    let long = "x".repeat(dynlab_classroom::MAX_COMMENT + 1);
    let r = w.c.mark(&w.staff, first.id, 1.0, Some(&long)).await;
    assert!(matches!(&r, Err(Error::Invalid { field, .. }) if field == "comment"));
    assert!(is_not_found(
        w.c.mark(&w.staff, beta_why.id + 1000, 1.0, None).await
    ));
    // Another class's instructor: the submission and the queue do not exist for them.
    let other =
        w.c.create_staff(&w.staff, "other", "Other Prof", "a long password", false)
            .await
            .unwrap();
    let (other, _) =
        w.c.login("o", &other.username, "a long password")
            .await
            .unwrap();
    w.c.create_class(&other, "Statics").await.unwrap();
    assert!(is_not_found(w.c.mark(&other, first.id, 1.0, None).await));
    assert!(is_not_found(w.c.unmarked(&other, w.a.id).await));
    assert_eq!(queue(&w.c, &w.staff).await, [first.id, beta_why.id]);

    // A TA of the class marks; the instructor marks again: the later mark is the mark.
    w.c.create_staff(&w.staff, "ta1", "A TA", "another long one", false)
        .await
        .unwrap();
    w.c.add_class_staff(&w.staff, w.class.id, "ta1", ClassRole::Ta)
        .await
        .unwrap();
    let (ta, _) = w.c.login("t", "ta1", "another long one").await.unwrap();
    let m1 =
        w.c.mark(&ta, first.id, 0.5, Some(" Half: and the amplitude? "))
            .await
            .unwrap();
    assert_eq!(
        (m1.points, m1.comment.as_deref(), m1.marked_by.as_str()),
        (0.5, Some("Half: and the amplitude?"), "A TA")
    );
    let m2 =
        w.c.mark(&w.staff, first.id, 1.0, Some("On reflection: complete."))
            .await
            .unwrap();
    assert!(m2.id > m1.id);
    assert_eq!(queue(&w.c, &w.staff).await, [beta_why.id]);

    // The gradebook: Alpha 2 (T) + 1 (why); Beta's answer awaits its mark, 0 until then.
    let g = w.c.gradebook(&w.staff, w.a.id).await.unwrap();
    let team = |name: &str| g.teams.iter().find(|t| t.name == name).unwrap().clone();
    let (ta_g, tb_g) = (team("Alpha"), team("Beta"));
    assert_eq!(ta_g.total, 3.0);
    assert_eq!(
        (
            ta_g.questions["why"].points,
            ta_g.questions["why"].awaiting_mark
        ),
        (1.0, false)
    );
    assert_eq!(
        (
            tb_g.questions["why"].points,
            tb_g.questions["why"].awaiting_mark
        ),
        (0.0, true)
    );
    assert_eq!(tb_g.total, 0.0);
    let why = g.stats.iter().find(|s| s.question == "why").unwrap();
    assert_eq!(
        (why.teams_attempted, why.teams_correct, why.awaiting_mark),
        (2, 1, 1)
    );
    assert_eq!(why.mean_score, 0.5);
    let ada_g = g.students.iter().find(|s| s.name == "Ada").unwrap();
    assert_eq!((ada_g.total, ada_g.points["why"]), (3.0, 1.0));
    let csv = w.c.gradebook_csv(&w.staff, w.a.id).await.unwrap();
    assert!(csv.lines().any(|l| l == ",Ada,Alpha,3,2,0,1"), "{csv}");
    assert!(csv.lines().any(|l| l == ",Cy,Beta,0,0,0,0"), "{csv}");

    // The team sees the mark (the latest), its comment and who gave it; nothing else of
    // theirs is marked.
    let view = w.c.my_team_work(&ada, w.a.id).await.unwrap();
    for s in &view.submissions {
        if s.id == first.id {
            assert_eq!(s.mark.as_ref(), Some(&m2));
        } else {
            assert_eq!(s.mark, None, "{s:?}");
        }
    }
    let seen = serde_json::to_value(&view).unwrap();
    assert!(
        seen.to_string().contains("On reflection: complete."),
        "{seen}"
    );
    assert_eq!(
        w.c.team_work(&bo, alpha.id).await.unwrap().submissions,
        view.submissions
    );

    // A new answer replaces the marked one: it waits, and counts 0 until it is marked;
    // the earlier answer keeps its mark.
    let again =
        w.c.submit(&ada, w.a.id, "why", "Because T = 2π√(L/g).")
            .await
            .unwrap();
    assert_eq!(queue(&w.c, &w.staff).await, [beta_why.id, again.id]);
    let g = w.c.gradebook(&w.staff, w.a.id).await.unwrap();
    let alpha_g = g.teams.iter().find(|t| t.name == "Alpha").unwrap();
    assert_eq!(
        (alpha_g.total, alpha_g.questions["why"].awaiting_mark),
        (2.0, true)
    );
    let view = w.c.team_work_staff(&w.staff, alpha.id).await.unwrap();
    let old = view.submissions.iter().find(|s| s.id == first.id).unwrap();
    assert_eq!(old.mark.as_ref().map(|m| m.points), Some(1.0));
    // The history: both marks of the first answer, in order, by user name.
    let e = w.c.export_class(&w.staff, w.class.id).await.unwrap();
    let history: Vec<(i64, f64, &str)> = e
        .marks
        .iter()
        .map(|m| (m.submission_id, m.points, m.staff_username.as_str()))
        .collect();
    assert_eq!(history, [(first.id, 0.5, "ta1"), (first.id, 1.0, "prof")]);
    w.c.close().await;
}

/// The demo class: four teams with their own variants, right, wrong and diagnosed
/// attempts on each assignment (a unit slip among them), free-text answers marked and
/// awaiting a mark, students who can sign in with their codes, no sessions left over,
/// and no rate limit in the way of a second demo.
async fn the_demo_class_shows_real_work(b: Backend) {
    let db = fresh(b);
    let w = world(&db).await;
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../worksheets");
    let catalog = dynlab_classroom::load_worksheets(std::path::Path::new(dir)).unwrap();
    let sessions_before = stored_session_hashes(&db).await.len();
    let demo = w.c.create_demo_class(&w.staff, &catalog).await.unwrap();
    assert_eq!(
        w.c.class(&w.staff, demo.class_id).await.unwrap().name,
        dynlab_classroom::DEMO_CLASS_NAME
    );
    assert_eq!(demo.students.len(), 15);
    assert_eq!(demo.assignment_ids.len(), 2);
    // Its first assignment's rooms: roles, a note per team, a raised hand, a draft.
    let (live, _) =
        w.c.live_view(&w.staff, demo.assignment_ids[0])
            .await
            .unwrap();
    assert_eq!(live.teams.len(), 4);
    assert!(live.roles.is_some());
    assert_eq!(live.teams.iter().map(|t| t.hands.len()).sum::<usize>(), 1);
    for t in &live.teams {
        assert_eq!(t.roles.source, "rotation");
        assert_eq!(t.work.iter().map(|m| m.notes).sum::<i64>(), 1, "{}", t.name);
        assert!(t.present.is_empty(), "the demo students left their rooms");
    }
    assert_eq!(w.c.roster(&w.staff, demo.class_id).await.unwrap().len(), 15);
    // The sessions made while building it are gone.
    assert_eq!(stored_session_hashes(&db).await.len(), sessions_before);
    let unit_slips = [
        "degrees_as_radians",
        "radians_as_degrees",
        "rpm_as_rad_per_s",
        "rad_per_s_as_rpm",
        "grams_as_kilograms",
        "kilograms_as_grams",
    ];
    let now = now_ms();
    for &id in &demo.assignment_ids {
        let a = w.c.assignment_for_staff(&w.staff, id).await.unwrap();
        assert!(a.is_open(now) && a.closes_at - a.opens_at == 14 * 24 * 3_600_000);
        let g = w.c.gradebook(&w.staff, id).await.unwrap();
        assert_eq!(g.teams.len(), 4, "{}", a.worksheet_id);
        let mut sizes: Vec<usize> = g.teams.iter().map(|t| t.members.len()).collect();
        sizes.sort();
        assert_eq!(sizes, [3, 4, 4, 4]);
        let mut seeds: Vec<i64> = g.teams.iter().map(|t| t.seed).collect();
        seeds.dedup();
        assert_eq!(seeds.len(), 4, "each team its own variant");
        assert!(g.teams.iter().all(|t| t.total > 0.0), "{:?}", g.teams);
        let mut subs = Vec::new();
        for t in &g.teams {
            subs.extend(
                w.c.team_work_staff(&w.staff, t.team_id)
                    .await
                    .unwrap()
                    .submissions,
            );
        }
        let count = |f: &dyn Fn(&dynlab_classroom::Submission) -> bool| {
            subs.iter().filter(|s| f(s)).count()
        };
        let correct = count(&|s| s.status == "correct");
        let wrong = count(&|s| s.status == "wrong" && s.diagnosis.is_none());
        let diagnosed = count(&|s| s.diagnosis.is_some());
        let slips = count(&|s| {
            s.diagnosis
                .as_deref()
                .is_some_and(|d| unit_slips.contains(&d))
        });
        let recorded = count(&|s| s.status == "recorded");
        assert!(
            correct >= 4 && wrong >= 1 && diagnosed >= 1 && slips >= 1 && recorded >= 1,
            "{}: {correct} correct, {wrong} wrong, {diagnosed} diagnosed ({slips} unit slips), {recorded} recorded",
            a.worksheet_id
        );
        // Every answer was read as meant: none unreadable, none merely close.
        assert_eq!(
            count(&|s| s.status == "invalid" || s.status == "close"),
            0,
            "{:?}",
            subs.iter()
                .filter(|s| s.status == "invalid" || s.status == "close")
                .map(|s| (&s.question, &s.answer, &s.verdict["message"]))
                .collect::<Vec<_>>()
        );
        // Each stored verdict is check_answer's on the team's own key and history.
        let entry = catalog.iter().find(|e| e.id == a.worksheet_id).unwrap();
        let ws = Worksheet::load(&entry.toml).unwrap();
        for t in &g.teams {
            let key = ws.key(t.seed as u64).unwrap();
            let mut history = History::new();
            for s in subs.iter().filter(|s| s.team_id == t.team_id) {
                let want = check_answer(&ws, &key, &s.question, &history, &s.answer).unwrap();
                assert_eq!(s.verdict, serde_json::to_value(&want).unwrap());
                history.push(&s.question, &s.answer);
            }
        }
        assert!(!w.c.unmarked(&w.staff, id).await.unwrap().is_empty());
    }
    // Two free-text answers of the first assignment are marked, and count.
    let first = demo.assignment_ids[0];
    let g = w.c.gradebook(&w.staff, first).await.unwrap();
    let text_points: f64 = g
        .teams
        .iter()
        .flat_map(|t| t.questions.values())
        .filter(|q| q.attempts == 0 && !q.awaiting_mark && q.points > 0.0)
        .map(|q| q.points)
        .sum();
    assert_eq!(text_points, 1.5);
    // A student signs in with their rejoin code and sees their team's mark.
    let s = &demo.students[0];
    let (session, _) =
        w.c.rejoin("10.0.0.9", &demo.join_code, &s.name, &s.rejoin_code)
            .await
            .unwrap();
    let view = w.c.my_team_work(&session, first).await.unwrap();
    assert_eq!(view.team.name, s.team);
    let marked = view
        .submissions
        .iter()
        .find_map(|x| x.mark.as_ref())
        .unwrap();
    assert_eq!(
        (marked.points, marked.marked_by.as_str()),
        (1.0, "Prof. Gray")
    );
    // The operator lists it; a second demo, under the default rate limit, works too.
    let c = db.open().await;
    let again = c.create_demo_class(&w.staff, &catalog).await.unwrap();
    assert_ne!(again.class_id, demo.class_id);
    let list = c
        .list_classes(Operator::with_database_access())
        .await
        .unwrap();
    let ids: Vec<i64> = list.iter().map(|c| c.id).collect();
    assert_eq!(ids, [w.class.id, demo.class_id, again.class_id]);
    // A demo class costs seconds of computing: three per staff member per window (a
    // call refused for its empty catalogue counts too), then 429.
    for _ in 2..dynlab_classroom::DEMO_CLASSES_PER_WINDOW {
        assert!(matches!(
            c.create_demo_class(&w.staff, &[]).await,
            Err(Error::Invalid { .. })
        ));
    }
    assert!(matches!(
        c.create_demo_class(&w.staff, &catalog).await,
        Err(Error::RateLimited { .. })
    ));
    let d = &list[1];
    assert_eq!(
        (d.students, d.assignments, d.instructors.clone()),
        (15, 2, vec!["prof".to_string()])
    );
    assert_eq!(d.join_code, demo.join_code);
    c.close().await;
    w.c.close().await;
}
