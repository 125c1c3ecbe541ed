-- A counter per benchmark version and split that every change to that split's submissions
-- bumps (whichever process makes it). Leaderboards are cached per version and split, so a
-- training team's sft submissions no longer make the eval leaderboard stale.
CREATE TABLE board_generations (
    version_pk INTEGER NOT NULL,
    split      TEXT NOT NULL,
    value      INTEGER NOT NULL,
    PRIMARY KEY (version_pk, split)
);

INSERT INTO board_generations (version_pk, split, value)
SELECT version_pk, split, count(*) FROM submissions GROUP BY version_pk, split;

CREATE TRIGGER board_inserted AFTER INSERT ON submissions
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (NEW.version_pk, NEW.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;

CREATE TRIGGER board_updated AFTER UPDATE ON submissions
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (NEW.version_pk, NEW.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;

CREATE TRIGGER board_deleted AFTER DELETE ON submissions
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (OLD.version_pk, OLD.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;
