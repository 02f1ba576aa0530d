-- Team rooms, SQLite dialect (migrations/postgres/0003_rooms.sql is the same logical
-- schema in PostgreSQL's; schema.txt describes both).
--
-- What a team's room must keep across restarts and replicas: its shared state (the
-- parameters the team is looking at, the overlays and the animation's time), each
-- question's draft answer, the note thread per question, who is in the room now, the
-- roles (and their history), raised hands and the staff's messages. Live changes travel
-- as events (in-process on SQLite, LISTEN/NOTIFY on PostgreSQL); every event carries the
-- room's version, the counter of this table, so a client that missed one asks for the
-- whole state again.

-- Roles of an assignment: NULL (no roles, anyone hands in answers) or JSON
-- {"names": ["manager", …], "submit": ["recorder"]}.
ALTER TABLE assignments ADD COLUMN roles TEXT;

-- One row per team that has a room: its version and shared view.
CREATE TABLE rooms (
    team_id BIGINT PRIMARY KEY REFERENCES teams (id) ON DELETE CASCADE,
    version BIGINT NOT NULL,
    -- The activity form's query string (what differs from the team's numbers).
    params TEXT NOT NULL,
    -- JSON: {"overlays": [query, …], "t": seconds, "playing": bool}.
    view TEXT NOT NULL,
    updated_at BIGINT NOT NULL
);

-- The draft answer of each question: the last text a member typed (not an attempt).
CREATE TABLE room_drafts (
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    question TEXT NOT NULL,
    text TEXT NOT NULL,
    student_id BIGINT NOT NULL REFERENCES students (id),
    updated_at BIGINT NOT NULL,
    PRIMARY KEY (team_id, question)
);

-- The note thread of each question: never updated, never deleted. A note is a member's
-- or (a hint) the staff's.
CREATE TABLE room_notes (
    id INTEGER PRIMARY KEY,
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    question TEXT NOT NULL,
    student_id BIGINT REFERENCES students (id),
    staff_id BIGINT REFERENCES staff (id),
    text TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
CREATE INDEX room_notes_team ON room_notes (team_id, id);

-- Who is in a room now: one row per open connection, refreshed by its heartbeat; a row
-- older than the presence timeout is a connection that went away without a word.
CREATE TABLE room_presence (
    conn TEXT PRIMARY KEY,
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    student_id BIGINT REFERENCES students (id) ON DELETE CASCADE,
    staff_id BIGINT REFERENCES staff (id) ON DELETE CASCADE,
    question TEXT,
    seen_at BIGINT NOT NULL
);
CREATE INDEX room_presence_team ON room_presence (team_id);

-- Roles the staff gave a team (the rotation gives them otherwise): JSON
-- {"student id": ["recorder", …]}. Never updated: the latest row is the team's roles,
-- the earlier ones their history.
CREATE TABLE team_roles (
    id INTEGER PRIMARY KEY,
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    roles TEXT NOT NULL,
    staff_id BIGINT NOT NULL REFERENCES staff (id),
    created_at BIGINT NOT NULL
);
CREATE INDEX team_roles_team ON team_roles (team_id, id);

-- What each member did in the room, counted: runs (a parameter change the others
-- followed), drafts, notes. Submissions are counted from their own table.
CREATE TABLE room_activity (
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    student_id BIGINT NOT NULL REFERENCES students (id) ON DELETE CASCADE,
    kind TEXT NOT NULL,
    count BIGINT NOT NULL,
    PRIMARY KEY (team_id, student_id, kind)
);

-- Raised hands: a team asks for help (on a question or in general); a staff member
-- lowers it when they answered.
CREATE TABLE room_hands (
    id INTEGER PRIMARY KEY,
    team_id BIGINT NOT NULL REFERENCES teams (id) ON DELETE CASCADE,
    student_id BIGINT NOT NULL REFERENCES students (id),
    question TEXT,
    raised_at BIGINT NOT NULL,
    lowered_at BIGINT,
    lowered_by BIGINT REFERENCES staff (id)
);
CREATE INDEX room_hands_team ON room_hands (team_id, id);

-- The staff's messages: to one team (team_id) or the whole class of an assignment.
CREATE TABLE room_messages (
    id INTEGER PRIMARY KEY,
    assignment_id BIGINT NOT NULL REFERENCES assignments (id) ON DELETE CASCADE,
    team_id BIGINT REFERENCES teams (id) ON DELETE CASCADE,
    staff_id BIGINT NOT NULL REFERENCES staff (id),
    text TEXT NOT NULL,
    created_at BIGINT NOT NULL
);
CREATE INDEX room_messages_assignment ON room_messages (assignment_id, id);
