-- A counter that every change to submissions bumps, whichever process makes it (the server,
-- or `chronograph rescore` beside it). Cached leaderboards of an older generation are stale.
CREATE TABLE meta (
    key   TEXT PRIMARY KEY,
    value INTEGER NOT NULL
);
INSERT INTO meta (key, value) VALUES ('generation', 0);

CREATE TRIGGER submissions_inserted AFTER INSERT ON submissions
BEGIN
    UPDATE meta SET value = value + 1 WHERE key = 'generation';
END;

CREATE TRIGGER submissions_updated AFTER UPDATE ON submissions
BEGIN
    UPDATE meta SET value = value + 1 WHERE key = 'generation';
END;

CREATE TRIGGER submissions_deleted AFTER DELETE ON submissions
BEGIN
    UPDATE meta SET value = value + 1 WHERE key = 'generation';
END;
