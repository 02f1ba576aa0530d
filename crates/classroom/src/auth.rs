//! People and sessions: the setup token, staff accounts, students joining, sessions with
//! CSRF tokens, rate limits, and the proof types that say who is calling.
//!
//! A session token is 256 random bits handed to the client once (the web layer's
//! HttpOnly cookie); the database keeps its SHA-256, so a leaked backup opens no
//! session. [`Classroom::authenticate`] looks the hash up, refuses expired sessions, and
//! returns a [`Caller`]: the only way to get a [`Staff`] or [`StudentSession`] value,
//! since their fields are private to this crate.

use crate::db::{with_pool, with_tx};
use crate::error::{Error, Result, conflict, invalid, is_unique_violation};
use crate::secret::{self, REJOIN_CODE_LEN};
use crate::{Classroom, MAX_NAME, MAX_STUDENT_NUMBER, check_text, now_ms};
use serde::Serialize;
use sqlx::Row;

/// An address may make this many times [`Options::rate_max`](crate::Options) students
/// (joins with a right code) per window, where it may make `rate_max` wrong guesses:
/// 1000 per 10 minutes by default, a lecture hall behind one NAT.
pub const JOINS_PER_GUESS: u32 = 50;

/// Passwords: at least this many bytes.
pub const MIN_PASSWORD: usize = 10;
/// Passwords: at most this many bytes (argon2 takes any length; this bounds the work).
pub const MAX_PASSWORD: usize = 256;

/// A signed-in instructor or TA: proof that a staff session was checked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Staff {
    id: i64,
    username: String,
    display_name: String,
    is_admin: bool,
    #[serde(skip)]
    token_hash: Option<String>,
    /// The session's CSRF token, when this proof came from [`Classroom::authenticate`]
    /// (read with the session, so checking it costs no second query).
    #[serde(skip)]
    csrf: Option<String>,
}

impl Staff {
    /// The account's id.
    pub fn id(&self) -> i64 {
        self.id
    }
    /// The login name.
    pub fn username(&self) -> &str {
        &self.username
    }
    /// The name shown.
    pub fn display_name(&self) -> &str {
        &self.display_name
    }
    /// May create other staff accounts.
    pub fn is_admin(&self) -> bool {
        self.is_admin
    }
}

/// A signed-in student of one class: proof that a student session was checked.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct StudentSession {
    student_id: i64,
    class_id: i64,
    name: String,
    #[serde(skip)]
    token_hash: String,
    /// The session's CSRF token (see [`Staff`]'s).
    #[serde(skip)]
    csrf: Option<String>,
}

impl StudentSession {
    /// The student's id.
    pub fn student_id(&self) -> i64 {
        self.student_id
    }
    /// The class the student belongs to (a student record is per class).
    pub fn class_id(&self) -> i64 {
        self.class_id
    }
    /// The student's name.
    pub fn name(&self) -> &str {
        &self.name
    }
}

/// The operator: whoever holds the database itself (the command line's `dynlab class
/// export`/`import`). Any code can make one, so no route should take it.
#[derive(Debug, Clone, Copy)]
pub struct Operator(());

impl Operator {
    /// Claims to be the operator (the caller has the database or its URL anyway).
    pub fn with_database_access() -> Operator {
        Operator(())
    }
}

/// Who a session belongs to.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Caller {
    /// An instructor or TA.
    Staff(Staff),
    /// A student.
    Student(StudentSession),
}

/// A new session: the token goes to the client (once), the CSRF token into the pages.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Session {
    /// The session token (the cookie's value). Not stored: only its hash is.
    pub token: String,
    /// The CSRF token to send back on every state-changing request.
    pub csrf: String,
    /// When the session expires, Unix ms.
    pub expires_at: i64,
}

/// A staff account, as listed.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct StaffAccount {
    /// Its id.
    pub id: i64,
    /// The login name.
    pub username: String,
    /// The name shown.
    pub display_name: String,
    /// May create staff accounts.
    pub is_admin: bool,
}

/// A student who joined: the session, and the personal rejoin code to show them once
/// (with it and their name they can sign in again on another device).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Joined {
    /// The student's proof.
    pub student: StudentSession,
    /// The new session.
    pub session: Session,
    /// The personal code; only its hash is stored, so it cannot be shown again.
    pub rejoin_code: String,
}

fn check_username(username: &str) -> Result<String> {
    let u = username.trim().to_ascii_lowercase();
    if !(3..=64).contains(&u.len())
        || !u
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-' | b'@'))
    {
        return Err(invalid(
            "username",
            "3 to 64 characters: letters, digits, '.', '_', '-', '@'",
        ));
    }
    Ok(u)
}

fn check_password(password: &str) -> Result<()> {
    if password.len() < MIN_PASSWORD {
        return Err(invalid(
            "password",
            format!("at least {MIN_PASSWORD} characters"),
        ));
    }
    if password.len() > MAX_PASSWORD {
        return Err(invalid("password", format!("at most {MAX_PASSWORD} bytes")));
    }
    Ok(())
}

impl Classroom {
    /// Makes a setup token when no staff account exists (called at open).
    pub(crate) async fn make_setup_token(&self) -> Result<Option<String>> {
        let staff: i64 = with_pool!(&self.pool, p => sqlx::query("SELECT COUNT(*) AS n FROM staff")
            .fetch_one(p).await?.try_get("n")?);
        if staff > 0 {
            return Ok(None);
        }
        let token = secret::random_token()?;
        let now = now_ms();
        let expires = now + self.options.setup_ttl.as_millis() as i64;
        with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO setup_tokens (token_hash, created_at, expires_at) VALUES ($1, $2, $3)")
            .bind(secret::hash_token(&token)).bind(now).bind(expires).execute(p).await?.rows_affected());
        Ok(Some(token))
    }

    /// Redeems the one-time setup token: creates the first instructor (an admin, who may
    /// create other staff accounts) and signs them in. Every setup token is void after
    /// this; a used, expired or wrong token is [`Error::Unauthenticated`].
    pub async fn redeem_setup(
        &self,
        token: &str,
        username: &str,
        display_name: &str,
        password: &str,
    ) -> Result<(Staff, Session)> {
        let username = check_username(username)?;
        let display_name = check_text("display_name", display_name, MAX_NAME)?;
        check_password(password)?;
        let hash = secret::hash_password(password.to_string()).await?;
        let now = now_ms();
        let mut tx = self.pool.begin().await?;
        let deleted = with_tx!(&mut tx, c => sqlx::query(
            "DELETE FROM setup_tokens WHERE token_hash = $1 AND expires_at > $2")
            .bind(secret::hash_token(token)).bind(now).execute(c).await?.rows_affected());
        let staff: i64 = with_tx!(&mut tx, c => sqlx::query("SELECT COUNT(*) AS n FROM staff")
            .fetch_one(c).await?.try_get("n")?);
        if deleted != 1 || staff > 0 {
            return Err(Error::Unauthenticated(
                "the setup link is used, expired or wrong",
            ));
        }
        let id: i64 = with_tx!(&mut tx, c => sqlx::query(
            "INSERT INTO staff (username, display_name, password_hash, is_admin, created_at)
             VALUES ($1, $2, $3, $4, $5) RETURNING id")
            .bind(&username).bind(&display_name).bind(&hash).bind(true).bind(now)
            .fetch_one(c).await?.try_get("id")?);
        with_tx!(&mut tx, c => sqlx::query("DELETE FROM setup_tokens").execute(c).await?.rows_affected());
        tx.commit().await?;
        let staff = Staff {
            id,
            username,
            display_name,
            is_admin: true,
            token_hash: None,
            csrf: None,
        };
        self.new_staff_session(staff).await
    }

    /// Creates a staff account (an admin's act); `is_admin` lets it create accounts too.
    pub async fn create_staff(
        &self,
        admin: &Staff,
        username: &str,
        display_name: &str,
        password: &str,
        is_admin: bool,
    ) -> Result<StaffAccount> {
        if !admin.is_admin {
            return Err(Error::Forbidden("only an admin creates staff accounts"));
        }
        let username = check_username(username)?;
        let display_name = check_text("display_name", display_name, MAX_NAME)?;
        check_password(password)?;
        let hash = secret::hash_password(password.to_string()).await?;
        let r = with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO staff (username, display_name, password_hash, is_admin, created_at)
             VALUES ($1, $2, $3, $4, $5) RETURNING id")
            .bind(&username).bind(&display_name).bind(&hash).bind(is_admin).bind(now_ms())
            .fetch_one(p).await.and_then(|r| r.try_get::<i64, _>("id")));
        let id = r.map_err(|e| {
            if is_unique_violation(&e) {
                conflict("username", format!("'{username}' is taken"))
            } else {
                e.into()
            }
        })?;
        Ok(StaffAccount {
            id,
            username,
            display_name,
            is_admin,
        })
    }

    /// Signs a staff member in. `client` names the caller for the rate limit (its
    /// address): both it and the user name are throttled ([`Classroom::throttle`]).
    /// A wrong user name and a wrong password give the same error, after the same work.
    pub async fn login(
        &self,
        client: &str,
        username: &str,
        password: &str,
    ) -> Result<(Staff, Session)> {
        let username = username.trim().to_ascii_lowercase();
        self.throttle(&format!("login:{client}")).await?;
        self.throttle(&format!("login-user:{}", truncate(&username, 64)))
            .await?;
        if password.len() > MAX_PASSWORD {
            return Err(Error::Unauthenticated("wrong user name or password"));
        }
        let row = with_pool!(&self.pool, p => sqlx::query(
            "SELECT id, display_name, password_hash, is_admin FROM staff WHERE username = $1")
            .bind(&username).fetch_optional(p).await?
            .map(|r| -> Result<(i64, String, String, bool), sqlx::Error> {
                Ok((r.try_get("id")?, r.try_get("display_name")?, r.try_get("password_hash")?,
                    r.try_get("is_admin")?))
            }).transpose()?);
        // An unknown user costs one argon2 hash too, so the time taken does not tell
        // which user names exist.
        let ok = match &row {
            Some(r) => secret::verify_password(password.to_string(), r.2.clone())
                .await
                .unwrap_or(false),
            None => {
                secret::hash_password(password.to_string()).await?;
                false
            }
        };
        match row {
            Some((id, display_name, _, is_admin)) if ok => {
                let staff = Staff {
                    id,
                    username,
                    display_name,
                    is_admin,
                    token_hash: None,
                    csrf: None,
                };
                self.new_staff_session(staff).await
            }
            _ => Err(Error::Unauthenticated("wrong user name or password")),
        }
    }

    async fn new_staff_session(&self, mut staff: Staff) -> Result<(Staff, Session)> {
        let session = self.insert_session(Some(staff.id), None).await?;
        staff.token_hash = Some(secret::hash_token(&session.token));
        Ok((staff, session))
    }

    async fn insert_session(&self, staff: Option<i64>, student: Option<i64>) -> Result<Session> {
        let token = secret::random_token()?;
        let csrf = secret::random_token()?;
        let now = now_ms();
        let expires_at = now + self.options.session_ttl.as_millis() as i64;
        with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO sessions (token_hash, staff_id, student_id, csrf_token, created_at, expires_at)
             VALUES ($1, $2, $3, $4, $5, $6)")
            .bind(secret::hash_token(&token)).bind(staff).bind(student).bind(&csrf)
            .bind(now).bind(expires_at).execute(p).await?.rows_affected());
        Ok(Session {
            token,
            csrf,
            expires_at,
        })
    }

    /// A student joins the class whose join code is `join_code`, as `name` (unique in
    /// the class) with an optional student id. Throttled per `client`. A name already
    /// in the class is a [`Error::Conflict`]: that student signs in again with
    /// [`Classroom::rejoin`] and their personal code.
    pub async fn join(
        &self,
        client: &str,
        join_code: &str,
        name: &str,
        student_number: Option<&str>,
    ) -> Result<Joined> {
        // Students made from one address: many, since a lecture hall behind one NAT
        // joins at once, but not without end.
        self.throttle_max(
            &format!("joined:{client}"),
            self.options.rate_max.saturating_mul(JOINS_PER_GUESS),
        )
        .await?;
        let guesses = format!("join:{client}");
        self.throttle(&guesses).await?;
        let joined = self.join_unthrottled(join_code, name, student_number).await;
        self.refund_unless_guess(&guesses, &joined).await?;
        joined
    }

    /// A join or rejoin counts against its address's guesses only when it was one: a
    /// wrong code. Counted before the attempt (so that guesses sent in parallel are all
    /// counted) and given back after any other outcome.
    async fn refund_unless_guess<T>(&self, bucket: &str, outcome: &Result<T>) -> Result<()> {
        if matches!(outcome, Err(Error::Unauthenticated(_))) {
            return Ok(());
        }
        let bucket = truncate(bucket, 200);
        with_pool!(&self.pool, p => sqlx::query(
            "DELETE FROM rate_attempts WHERE id =
                 (SELECT id FROM rate_attempts WHERE bucket = $1 ORDER BY id DESC LIMIT 1)")
            .bind(&bucket).execute(p).await?.rows_affected());
        Ok(())
    }

    /// [`Classroom::join`] without the rate limit: the crate's own students (the demo
    /// class), who are not guessing codes.
    pub(crate) async fn join_unthrottled(
        &self,
        join_code: &str,
        name: &str,
        student_number: Option<&str>,
    ) -> Result<Joined> {
        let name = check_text("name", name, MAX_NAME)?;
        let student_number = student_number
            .filter(|s| !s.trim().is_empty())
            .map(|s| check_text("student_id", s, MAX_STUDENT_NUMBER))
            .transpose()?;
        let class_id = self.class_by_code(join_code).await?;
        let rejoin_code = secret::random_code(REJOIN_CODE_LEN)?;
        let rejoin_hash = secret::hash_token(&rejoin_code);
        // A roster entry no one has claimed yet (rejoin_hash ''), with this name and, when
        // the roster gave one, this student id: the student takes it over.
        let claimed: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "UPDATE students SET rejoin_hash = $1, student_number = COALESCE(student_number, $2)
             WHERE class_id = $3 AND name = $4 AND rejoin_hash = ''
               AND (student_number IS NULL OR student_number = $2)
             RETURNING id")
            .bind(&rejoin_hash).bind(&student_number).bind(class_id).bind(&name)
            .fetch_optional(p).await?.map(|r| r.try_get("id")).transpose()?);
        let r = match claimed {
            Some(id) => Ok(id),
            None => with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO students (class_id, name, student_number, rejoin_hash, created_at)
             VALUES ($1, $2, $3, $4, $5) RETURNING id")
            .bind(class_id).bind(&name).bind(&student_number)
            .bind(&rejoin_hash).bind(now_ms())
            .fetch_one(p).await.and_then(|r| r.try_get::<i64, _>("id"))),
        };
        let student_id = r.map_err(|e| {
            if is_unique_violation(&e) {
                conflict(
                    "name",
                    format!("'{name}' is already in this class: sign in with your personal code"),
                )
            } else {
                e.into()
            }
        })?;
        let session = self.insert_session(None, Some(student_id)).await?;
        Ok(Joined {
            student: StudentSession {
                student_id,
                class_id,
                name,
                token_hash: secret::hash_token(&session.token),
                csrf: Some(session.csrf.clone()),
            },
            session,
            rejoin_code,
        })
    }

    /// A student signs in again (another device, an expired session) with the class's
    /// join code, their name and their personal rejoin code. Throttled per `client`.
    pub async fn rejoin(
        &self,
        client: &str,
        join_code: &str,
        name: &str,
        rejoin_code: &str,
    ) -> Result<(StudentSession, Session)> {
        let guesses = format!("join:{client}");
        self.throttle(&guesses).await?;
        let signed_in = self.rejoin_counted(join_code, name, rejoin_code).await;
        self.refund_unless_guess(&guesses, &signed_in).await?;
        signed_in
    }

    async fn rejoin_counted(
        &self,
        join_code: &str,
        name: &str,
        rejoin_code: &str,
    ) -> Result<(StudentSession, Session)> {
        let name = check_text("name", name, MAX_NAME)?;
        let class_id = self.class_by_code(join_code).await?;
        // Per student too, so guesses of one student's code from many addresses add up.
        self.throttle(&format!("rejoin:{class_id}:{name}")).await?;
        let hash = secret::hash_token(&secret::normalise_code(rejoin_code));
        let id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT id FROM students WHERE class_id = $1 AND name = $2 AND rejoin_hash = $3")
            .bind(class_id).bind(&name).bind(&hash).fetch_optional(p).await?
            .map(|r| r.try_get("id")).transpose()?);
        let student_id = id.ok_or(Error::Unauthenticated(
            "no student of that name with that code",
        ))?;
        let session = self.insert_session(None, Some(student_id)).await?;
        Ok((
            StudentSession {
                student_id,
                class_id,
                name,
                token_hash: secret::hash_token(&session.token),
                csrf: Some(session.csrf.clone()),
            },
            session,
        ))
    }

    async fn class_by_code(&self, join_code: &str) -> Result<i64> {
        let code = secret::normalise_code(join_code);
        let id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT id FROM classes WHERE join_code = $1")
            .bind(&code).fetch_optional(p).await?.map(|r| r.try_get("id")).transpose()?);
        id.ok_or(Error::Unauthenticated("no class has this join code"))
    }

    /// Who the session `token` belongs to; an unknown, revoked or expired session is
    /// [`Error::Unauthenticated`].
    pub async fn authenticate(&self, token: &str) -> Result<Caller> {
        let hash = secret::hash_token(token);
        let row = with_pool!(&self.pool, p => sqlx::query(
            "SELECT s.staff_id, s.student_id, s.expires_at, s.csrf_token,
                    st.username, st.display_name, st.is_admin,
                    su.class_id, su.name
             FROM sessions s
             LEFT JOIN staff st ON st.id = s.staff_id
             LEFT JOIN students su ON su.id = s.student_id
             WHERE s.token_hash = $1")
            .bind(&hash).fetch_optional(p).await?
            .map(|r| -> Result<_, sqlx::Error> {
                Ok((r.try_get::<Option<i64>, _>("staff_id")?, r.try_get::<Option<i64>, _>("student_id")?,
                    (r.try_get::<i64, _>("expires_at")?, r.try_get::<String, _>("csrf_token")?),
                    r.try_get::<Option<String>, _>("username")?, r.try_get::<Option<String>, _>("display_name")?,
                    r.try_get::<Option<bool>, _>("is_admin")?,
                    r.try_get::<Option<i64>, _>("class_id")?, r.try_get::<Option<String>, _>("name")?))
            }).transpose()?);
        let Some((
            staff_id,
            student_id,
            (expires_at, csrf),
            username,
            display,
            admin,
            class_id,
            name,
        )) = row
        else {
            return Err(Error::Unauthenticated("no such session"));
        };
        if expires_at <= now_ms() {
            return Err(Error::Unauthenticated("the session has expired"));
        }
        match (staff_id, student_id) {
            (Some(id), _) => Ok(Caller::Staff(Staff {
                id,
                username: username.unwrap_or_default(),
                display_name: display.unwrap_or_default(),
                is_admin: admin.unwrap_or(false),
                token_hash: Some(hash),
                csrf: Some(csrf),
            })),
            (_, Some(student_id)) => Ok(Caller::Student(StudentSession {
                student_id,
                class_id: class_id.unwrap_or_default(),
                name: name.unwrap_or_default(),
                token_hash: hash,
                csrf: Some(csrf),
            })),
            _ => Err(Error::Internal("a session with no owner".into())),
        }
    }

    /// Checks the CSRF token sent with a state-changing request against the session's.
    pub async fn check_csrf(&self, caller: &Caller, presented: &str) -> Result<()> {
        if let Some(known) = caller_csrf(caller) {
            return if secret::constant_time_eq(known, presented) {
                Ok(())
            } else {
                Err(Error::Forbidden("missing or wrong CSRF token"))
            };
        }
        let hash = caller_hash(caller).ok_or(Error::Forbidden("no session"))?;
        let csrf: Option<String> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT csrf_token FROM sessions WHERE token_hash = $1")
            .bind(hash).fetch_optional(p).await?.map(|r| r.try_get("csrf_token")).transpose()?);
        match csrf {
            Some(c) if secret::constant_time_eq(&c, presented) => Ok(()),
            _ => Err(Error::Forbidden("missing or wrong CSRF token")),
        }
    }

    /// The CSRF token of the caller's session, for a page that was loaded after the
    /// session began (the web layer's "who am I").
    pub async fn csrf_of(&self, caller: &Caller) -> Result<String> {
        if let Some(known) = caller_csrf(caller) {
            return Ok(known.to_string());
        }
        let hash = caller_hash(caller).ok_or(Error::Forbidden("no session"))?;
        let csrf: Option<String> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT csrf_token FROM sessions WHERE token_hash = $1")
            .bind(hash).fetch_optional(p).await?.map(|r| r.try_get("csrf_token")).transpose()?);
        csrf.ok_or(Error::Unauthenticated("no such session"))
    }

    /// Ends the caller's session (sign out).
    pub async fn logout(&self, caller: &Caller) -> Result<()> {
        if let Some(hash) = caller_hash(caller) {
            with_pool!(&self.pool, p => sqlx::query("DELETE FROM sessions WHERE token_hash = $1")
                .bind(hash).execute(p).await?.rows_affected());
        }
        Ok(())
    }

    /// Ends every session of a student of one of the staff member's classes (a lost
    /// device); returns how many.
    pub async fn revoke_student_sessions(&self, staff: &Staff, student_id: i64) -> Result<u64> {
        let student = self.student_for_staff(staff, student_id).await?;
        Ok(
            with_pool!(&self.pool, p => sqlx::query("DELETE FROM sessions WHERE student_id = $1")
            .bind(student.id).execute(p).await?.rows_affected()),
        )
    }

    /// Deletes expired sessions, setup tokens and old rate-limit entries (call now and
    /// then; lookups refuse expired sessions anyway).
    pub async fn purge_expired(&self) -> Result<u64> {
        let now = now_ms();
        let window = self.options.rate_window.as_millis() as i64;
        let mut n = 0;
        n += with_pool!(&self.pool, p => sqlx::query("DELETE FROM sessions WHERE expires_at <= $1")
            .bind(now).execute(p).await?.rows_affected());
        n += with_pool!(&self.pool, p => sqlx::query("DELETE FROM setup_tokens WHERE expires_at <= $1")
            .bind(now).execute(p).await?.rows_affected());
        n += with_pool!(&self.pool, p => sqlx::query("DELETE FROM rate_attempts WHERE at <= $1")
            .bind(now - window).execute(p).await?.rows_affected());
        Ok(n)
    }

    /// "May this bucket try now?" Counts an attempt for `bucket` (say `login:10.0.0.7`
    /// or `login-user:smith`) and refuses with [`Error::RateLimited`] when the bucket
    /// already made [`Options::rate_max`](crate::Options) attempts in the last
    /// [`Options::rate_window`](crate::Options). Stored in the database, so every
    /// replica sees the same counts; a refused attempt is not counted.
    pub async fn throttle(&self, bucket: &str) -> Result<()> {
        self.throttle_max(bucket, self.options.rate_max).await
    }

    /// [`Classroom::throttle`] with its own most attempts per window.
    pub(crate) async fn throttle_max(&self, bucket: &str, max: u32) -> Result<()> {
        let bucket = truncate(bucket, 200);
        let now = now_ms();
        let window = self.options.rate_window.as_millis() as i64;
        let since = now - window;
        let mut tx = self.pool.begin().await?;
        let rows: Vec<i64> = with_tx!(&mut tx, c => sqlx::query(
            "SELECT at FROM rate_attempts WHERE bucket = $1 AND at > $2 ORDER BY at")
            .bind(&bucket).bind(since).fetch_all(c).await?
            .iter().map(|r| r.try_get("at")).collect::<Result<_, _>>()?);
        if rows.len() >= max as usize {
            // The oldest attempt in the window leaves it first.
            let oldest = rows[rows.len() - max as usize];
            let retry_ms = (oldest + window - now).max(1);
            return Err(Error::RateLimited {
                retry_after_s: (retry_ms as u64).div_ceil(1000),
            });
        }
        with_tx!(&mut tx, c => sqlx::query("INSERT INTO rate_attempts (bucket, at) VALUES ($1, $2)")
            .bind(&bucket).bind(now).execute(c).await?.rows_affected());
        tx.commit().await?;
        Ok(())
    }
}

fn caller_csrf(caller: &Caller) -> Option<&str> {
    match caller {
        Caller::Staff(s) => s.csrf.as_deref(),
        Caller::Student(s) => s.csrf.as_deref(),
    }
}

pub(crate) fn caller_hash(caller: &Caller) -> Option<&str> {
    match caller {
        Caller::Staff(s) => s.token_hash.as_deref(),
        Caller::Student(s) => Some(&s.token_hash),
    }
}

fn truncate(s: &str, max: usize) -> String {
    s.chars().take(max).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn usernames_and_passwords() {
        assert_eq!(check_username(" Smith ").unwrap(), "smith");
        assert!(check_username("a").is_err());
        assert!(check_username("white space").is_err());
        assert!(check_password("short").is_err());
        assert!(check_password(&"x".repeat(300)).is_err());
        assert!(check_password("long enough pass").is_ok());
    }
}
