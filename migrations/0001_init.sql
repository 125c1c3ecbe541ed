-- The chronograph store. Evaluation truth (answers, targets, reference traces, evidence, sample
-- graphs) lives only in the `truth` columns, which the queries that serve the public never select.

-- One imported version of a benchmark; a new version is added beside the old ones.
CREATE TABLE benchmark_versions (
    pk          INTEGER PRIMARY KEY,
    benchmark   TEXT NOT NULL,
    version     TEXT NOT NULL,
    name        TEXT NOT NULL,
    description TEXT NOT NULL,
    metrics     TEXT NOT NULL,
    imported_at TEXT NOT NULL,
    UNIQUE (benchmark, version)
);

CREATE TABLE samples (
    version_pk INTEGER NOT NULL REFERENCES benchmark_versions (pk) ON DELETE CASCADE,
    id         TEXT NOT NULL,
    split      TEXT NOT NULL CHECK (split IN ('sft', 'rl', 'eval')),
    domain     TEXT NOT NULL,
    horizon    TEXT NOT NULL,
    -- The sample without its graph.
    public     TEXT NOT NULL,
    -- {"graph": ...}: ground truth.
    truth      TEXT NOT NULL,
    PRIMARY KEY (version_pk, id)
);

CREATE TABLE items (
    version_pk INTEGER NOT NULL REFERENCES benchmark_versions (pk) ON DELETE CASCADE,
    -- Position in items.jsonl: the order of listings and per-item scores.
    pos        INTEGER NOT NULL,
    id         TEXT NOT NULL,
    sample     TEXT NOT NULL,
    split      TEXT NOT NULL CHECK (split IN ('sft', 'rl', 'eval')),
    setting    TEXT NOT NULL,
    category   TEXT NOT NULL,
    domain     TEXT NOT NULL,
    horizon    TEXT NOT NULL,
    -- The item without answer, target and reference.
    public     TEXT NOT NULL,
    -- {"answer": ..., "target": ..., "reference": ...}: ground truth.
    truth      TEXT NOT NULL,
    PRIMARY KEY (version_pk, id),
    UNIQUE (version_pk, pos),
    FOREIGN KEY (version_pk, sample) REFERENCES samples (version_pk, id)
);
CREATE INDEX items_listing ON items (version_pk, split, pos);

-- Media files of a version: the path the items give, and where the file is kept.
CREATE TABLE media (
    version_pk INTEGER NOT NULL REFERENCES benchmark_versions (pk) ON DELETE CASCADE,
    path       TEXT NOT NULL,
    stored_as  TEXT NOT NULL,
    bytes      INTEGER NOT NULL,
    PRIMARY KEY (version_pk, path)
);

CREATE TABLE teams (
    pk         INTEGER PRIMARY KEY,
    name       TEXT NOT NULL UNIQUE,
    -- SHA-256 of the token; the token itself is shown once and never stored.
    token_hash BLOB NOT NULL UNIQUE,
    created_at TEXT NOT NULL
);

CREATE TABLE submissions (
    pk              INTEGER PRIMARY KEY,
    id              TEXT NOT NULL UNIQUE,
    version_pk      INTEGER NOT NULL REFERENCES benchmark_versions (pk),
    team_pk         INTEGER NOT NULL REFERENCES teams (pk),
    split           TEXT NOT NULL CHECK (split IN ('sft', 'rl', 'eval')),
    -- {"name", "params", "kind", "url", "description"}
    model           TEXT NOT NULL,
    coord_mode      TEXT NOT NULL,
    public          INTEGER NOT NULL DEFAULT 0,
    baseline        INTEGER NOT NULL DEFAULT 0,
    hidden          INTEGER NOT NULL DEFAULT 0,
    created_at      TEXT NOT NULL,
    metrics         TEXT NOT NULL,
    fingerprint     TEXT NOT NULL,
    -- The leaderboard row (data.md §5), derived from item_scores and cached here.
    row             TEXT NOT NULL,
    idempotency_key TEXT,
    -- The hash of the request an idempotency key first came with.
    request_hash    TEXT,
    UNIQUE (team_pk, idempotency_key)
);
CREATE INDEX submissions_board ON submissions (version_pk, split, public, hidden);
CREATE INDEX submissions_quota ON submissions (team_pk, split, created_at);

-- The raw predictions, exactly as submitted (one JSON array), so that `rescore` can rerun them.
CREATE TABLE submission_predictions (
    submission_pk INTEGER PRIMARY KEY REFERENCES submissions (pk) ON DELETE CASCADE,
    records       TEXT NOT NULL
);

CREATE TABLE item_scores (
    submission_pk INTEGER NOT NULL REFERENCES submissions (pk) ON DELETE CASCADE,
    pos           INTEGER NOT NULL,
    item          TEXT NOT NULL,
    missing       INTEGER NOT NULL,
    -- The item's score record (data.md §5).
    score         TEXT NOT NULL,
    answer        REAL NOT NULL,
    PRIMARY KEY (submission_pk, pos)
);
