-- The classroom's schema, SQLite dialect. migrations/postgres/0001_classroom.sql is the
-- same logical schema in PostgreSQL's; schema.txt describes both and tests/store.rs
-- compares each live database with it. Times are Unix milliseconds (BIGINT).

-- Instructor and TA accounts. is_admin: may create other staff accounts (the first
-- instructor, made with the setup token, is one).
CREATE TABLE staff (
    id INTEGER PRIMARY KEY,
    username TEXT NOT NULL UNIQUE,
    display_name TEXT NOT NULL,
    password_hash TEXT NOT NULL,
    is_admin BOOLEAN NOT NULL,
    created_at BIGINT NOT NULL
);

-- One-time setup tokens for the first instructor (SHA-256 of the token; deleted when used).
CREATE TABLE setup_tokens (
    token_hash TEXT PRIMARY KEY,
    created_at BIGINT NOT NULL,
    expires_at BIGINT NOT NULL
);

CREATE TABLE classes (
    id INTEGER PRIMARY KEY,
    name TEXT NOT NULL,
    join_code TEXT NOT NULL UNIQUE,
    created_at BIGINT NOT NULL
);

-- Who teaches a class: role 'instructor' or 'ta'.
CREATE TABLE class_staff (
    class_id BIGINT NOT NULL REFERENCES classes (id) ON DELETE CASCADE,
    staff_id BIGINT NOT NULL REFERENCES staff (id) ON DELETE CASCADE,
    role TEXT NOT NULL CHECK (role IN ('instructor', 'ta')),
    PRIMARY KEY (class_id, staff_id)
);

-- Students: a name unique in the class, an optional student id (the LMS's), and the
-- SHA-256 of their personal rejoin code.
CREATE TABLE students (
    id INTEGER PRIMARY KEY,
    class_id BIGINT NOT NULL REFERENCES classes (id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    student_number TEXT,
    rejoin_hash TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    UNIQUE (class_id, name)
);

-- An assignment: a snapshot of the worksheet's TOML (so editing worksheets/ later does
-- not change a running assignment's keys), when it is open, the team size, and the
-- attempts policy (max_attempts NULL: the worksheet's attempts and credit).
CREATE TABLE assignments (
    id INTEGER PRIMARY KEY,
    class_id BIGINT NOT NULL REFERENCES classes (id) ON DELETE CASCADE,
    title TEXT NOT NULL,
    worksheet_id TEXT NOT NULL,
    worksheet_toml TEXT NOT NULL,
    opens_at BIGINT NOT NULL,
    closes_at BIGINT NOT NULL,
    team_size BIGINT NOT NULL,
    max_attempts BIGINT,
    created_at BIGINT NOT NULL
);
CREATE INDEX assignments_class ON assignments (class_id);

-- Teams belong to one assignment (teams change between assignments; copy_teams keeps
-- them). seed: the team's variant, deterministic per (assignment, team).
-- last_submit_at is written first in every submission's transaction: that write takes
-- the team's row lock (PostgreSQL) or the write lock (SQLite), so two members
-- submitting at once are counted one after the other.
CREATE TABLE teams (
    id INTEGER PRIMARY KEY,
    assignment_id BIGINT NOT NULL REFERENCES assignments (id) ON DELETE CASCADE,
    name TEXT NOT NULL,
    code TEXT NOT NULL,
    seed BIGINT NOT NULL,
    last_submit_at BIGINT,
    created_at BIGINT NOT NULL,
    UNIQUE (assignment_id, name),
    UNIQUE (assignment_id, code)
);

-- A student is in at most one team per assignment.
CREATE TABLE team_members (
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    student_id BIGINT NOT NULL REFERENCES students (id) ON DELETE CASCADE,
    assignment_id BIGINT NOT NULL REFERENCES assignments (id) ON DELETE CASCADE,
    PRIMARY KEY (team_id, student_id),
    UNIQUE (assignment_id, student_id)
);

-- Every attempt, with the verdict dynlab-worksheet's check_answer gave (as JSON, and
-- its main fields as columns for the gradebook). Never updated, never deleted.
CREATE TABLE submissions (
    id INTEGER PRIMARY KEY,
    assignment_id BIGINT NOT NULL REFERENCES assignments (id),
    team_id BIGINT NOT NULL REFERENCES teams (id),
    student_id BIGINT NOT NULL REFERENCES students (id),
    question TEXT NOT NULL,
    answer TEXT NOT NULL,
    status TEXT NOT NULL,
    counted BOOLEAN NOT NULL,
    points DOUBLE PRECISION NOT NULL,
    value_si DOUBLE PRECISION,
    diagnosis TEXT,
    verdict TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
CREATE INDEX submissions_team ON submissions (team_id, id);
CREATE INDEX submissions_assignment ON submissions (assignment_id, question);

-- Sessions of staff or students: the SHA-256 of the token (the cookie), never the token.
CREATE TABLE sessions (
    token_hash TEXT PRIMARY KEY,
    staff_id BIGINT REFERENCES staff (id) ON DELETE CASCADE,
    student_id BIGINT REFERENCES students (id) ON DELETE CASCADE,
    csrf_token TEXT NOT NULL,
    created_at BIGINT NOT NULL,
    expires_at BIGINT NOT NULL,
    CHECK ((staff_id IS NULL) <> (student_id IS NULL))
);
CREATE INDEX sessions_expiry ON sessions (expires_at);

-- Login and join attempts per bucket ("login:IP", "join:IP"), for rate limits.
CREATE TABLE rate_attempts (
    id INTEGER PRIMARY KEY,
    bucket TEXT NOT NULL,
    at BIGINT NOT NULL
);
CREATE INDEX rate_attempts_bucket ON rate_attempts (bucket, at);
