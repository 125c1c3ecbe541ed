-- Importing a version no longer makes it the one served: a benchmark's current version is named
-- here, set by the first import of an id and by `benchmark promote`, so that rewards and
-- leaderboards do not move under a running trainer when a new version is imported.
CREATE TABLE current_versions (
    benchmark  TEXT PRIMARY KEY,
    version_pk INTEGER NOT NULL REFERENCES benchmark_versions (pk),
    since      TEXT NOT NULL
);

-- Until now the newest import was served: it stays current.
INSERT INTO current_versions (benchmark, version_pk, since)
SELECT benchmark, max(pk), strftime('%Y-%m-%dT%H:%M:%SZ', 'now')
FROM benchmark_versions GROUP BY benchmark;

-- Tokens beside a team's own (teams.token_hash, which can do everything a team may): each with
-- a scope. `reward` tokens reach RewardService and /get_reward only, so the token a trainer puts
-- in a URL cannot submit or spend quota.
CREATE TABLE team_tokens (
    pk         INTEGER PRIMARY KEY,
    team_pk    INTEGER NOT NULL REFERENCES teams (pk) ON DELETE CASCADE,
    scope      TEXT NOT NULL CHECK (scope IN ('reward')),
    -- SHA-256 of the token; the token itself is shown once and never stored.
    token_hash BLOB NOT NULL UNIQUE,
    created_at TEXT NOT NULL
);
CREATE INDEX team_tokens_team ON team_tokens (team_pk);
