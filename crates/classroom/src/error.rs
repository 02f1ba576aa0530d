//! One error type for the whole classroom: what the web layer maps to a status code.

/// Why a classroom call was refused or failed.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A value the caller gave is refused: which field, and why (HTTP 422).
    #[error("{field}: {message}")]
    Invalid {
        /// The field (`name`, `roster line 3: team`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// A value clashes with a stored one: a name taken, a team full (HTTP 409).
    #[error("{field}: {message}")]
    Conflict {
        /// The field.
        field: String,
        /// The clash.
        message: String,
    },
    /// No such thing *for this caller*: also what another team's or class's ids give, so
    /// an id's existence is not revealed (HTTP 404).
    #[error("no such {what}")]
    NotFound {
        /// What was looked for (`team`, `assignment`).
        what: &'static str,
    },
    /// The caller is known but may not do this (a TA creating staff) (HTTP 403).
    #[error("forbidden: {0}")]
    Forbidden(&'static str),
    /// Wrong credentials, an unknown/expired session, a used setup token (HTTP 401).
    #[error("not authenticated: {0}")]
    Unauthenticated(&'static str),
    /// Too many attempts from this bucket: try again after this many seconds (HTTP 429).
    #[error("too many attempts; try again in {retry_after_s} s")]
    RateLimited {
        /// Seconds until the next attempt may be made.
        retry_after_s: u64,
    },
    /// The assignment is not open now (HTTP 409).
    #[error("{0}")]
    Closed(String),
    /// A worksheet could not be loaded or its key computed (HTTP 422 when it is the
    /// instructor's file, 500 otherwise).
    #[error("worksheet: {0}")]
    Worksheet(String),
    /// The database failed: log it, never show it to a client (HTTP 500).
    #[error("database: {0}")]
    Database(#[from] sqlx::Error),
    /// The schema could not be applied.
    #[error("migration: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    /// Something else internal (a hashing task that panicked, a bad stored value).
    #[error("internal: {0}")]
    Internal(String),
}

impl Error {
    /// The HTTP status the web layer should answer with (this crate has no HTTP; the
    /// number keeps every route's mapping the same).
    pub fn status(&self) -> u16 {
        match self {
            Error::Invalid { .. } => 422,
            Error::Conflict { .. } | Error::Closed(_) => 409,
            Error::NotFound { .. } => 404,
            Error::Forbidden(_) => 403,
            Error::Unauthenticated(_) => 401,
            Error::RateLimited { .. } => 429,
            Error::Worksheet(_) => 422,
            Error::Database(_) | Error::Migrate(_) | Error::Internal(_) => 500,
        }
    }

    /// The field a refusal names, if any (for `{"error": ..., "field": ...}`).
    pub fn field(&self) -> Option<&str> {
        match self {
            Error::Invalid { field, .. } | Error::Conflict { field, .. } => Some(field),
            _ => None,
        }
    }

    /// True for failures that are the server's, not the caller's: log them, and show the
    /// client only "internal error" (database messages can name tables and values).
    pub fn is_internal(&self) -> bool {
        self.status() >= 500
    }
}

/// A shorthand.
pub type Result<T, E = Error> = std::result::Result<T, E>;

pub(crate) fn invalid(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Invalid {
        field: field.into(),
        message: message.into(),
    }
}

pub(crate) fn conflict(field: impl Into<String>, message: impl Into<String>) -> Error {
    Error::Conflict {
        field: field.into(),
        message: message.into(),
    }
}

/// True when `e` is a unique-constraint violation (either backend).
pub(crate) fn is_unique_violation(e: &sqlx::Error) -> bool {
    matches!(e, sqlx::Error::Database(d) if d.is_unique_violation())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statuses_and_fields() {
        let e = invalid("name", "must not be empty");
        assert_eq!((e.status(), e.field()), (422, Some("name")));
        assert_eq!(e.to_string(), "name: must not be empty");
        assert_eq!(Error::NotFound { what: "team" }.status(), 404);
        assert_eq!(Error::RateLimited { retry_after_s: 3 }.status(), 429);
        assert!(Error::Internal("x".into()).is_internal());
        assert!(!conflict("team", "full").is_internal());
    }
}
