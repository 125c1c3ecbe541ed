-- Challenge phases (docs/server.md § Phases): windows in which a version's eval split takes
-- submissions, each with its quotas, the part of the eval split its figures are over while it
-- runs ('public': the private part is revealed at its close; 'all': a standing board), whether
-- its board is shown while it runs, the Ladder's step, and how many final submissions a team
-- may select. A version without phases is a standing benchmark, as before.
CREATE TABLE phases (
    pk               INTEGER PRIMARY KEY,
    version_pk       INTEGER NOT NULL REFERENCES benchmark_versions (pk) ON DELETE CASCADE,
    name             TEXT NOT NULL,
    opens_at         TEXT NOT NULL,
    -- NULL: never closes.
    closes_at        TEXT,
    part             TEXT NOT NULL CHECK (part IN ('all', 'public')),
    private_fraction REAL NOT NULL,
    board_shown      INTEGER NOT NULL DEFAULT 1,
    -- NULL: quotas.eval_per_day, quotas.eval_total.
    eval_per_day     INTEGER,
    eval_total       INTEGER,
    -- NULL: no Ladder; else its step, in points (x100).
    ladder_step      REAL,
    finals           INTEGER NOT NULL DEFAULT 2,
    UNIQUE (version_pk, name)
);
-- The phase an eval submission was made in (NULL: a standing benchmark's), and whether its team
-- selected it as one of its final submissions.
ALTER TABLE submissions ADD COLUMN phase_pk INTEGER REFERENCES phases (pk);
ALTER TABLE submissions ADD COLUMN final INTEGER NOT NULL DEFAULT 0;
CREATE INDEX submissions_phase ON submissions (phase_pk, team_pk);
