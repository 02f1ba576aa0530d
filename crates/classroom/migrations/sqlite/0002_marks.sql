-- Marks of free-text answers, SQLite dialect (migrations/postgres/0002_marks.sql is the
-- same logical schema in PostgreSQL's; schema.txt describes both).
--
-- A free-text question (type = "text" in the worksheet) gets no automatic verdict: the
-- class's instructor or a TA marks the team's answer. A mark belongs to one submission.
-- Marking the same submission again adds a row rather than changing one: the latest row
-- (the largest id) is the mark, the earlier rows are its history (who gave which points,
-- when), kept like the submissions themselves, never updated, never deleted.
CREATE TABLE marks (
    id INTEGER PRIMARY KEY,
    submission_id BIGINT NOT NULL REFERENCES submissions (id),
    staff_id BIGINT NOT NULL REFERENCES staff (id),
    points DOUBLE PRECISION NOT NULL,
    comment TEXT,
    created_at BIGINT NOT NULL
);
-- The latest mark of a submission: MAX(id) over this index.
CREATE INDEX marks_submission ON marks (submission_id, id);
