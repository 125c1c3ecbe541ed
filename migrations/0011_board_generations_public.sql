-- A board's generation moves only when a row that is, or was, on a board changes: a public,
-- not hidden submission. A private eval submission used to bump it too, so the next public
-- reader of the board paid for its recomputation, and the board's latency told everyone that
-- some team had just made a private eval submission (issue 27, side channels).
DROP TRIGGER board_inserted;
CREATE TRIGGER board_inserted AFTER INSERT ON submissions
WHEN NEW.public = 1 AND NEW.hidden = 0
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (NEW.version_pk, NEW.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;

DROP TRIGGER board_updated;
CREATE TRIGGER board_updated AFTER UPDATE ON submissions
WHEN (NEW.public = 1 AND NEW.hidden = 0) OR (OLD.public = 1 AND OLD.hidden = 0)
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (NEW.version_pk, NEW.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;

DROP TRIGGER board_deleted;
CREATE TRIGGER board_deleted AFTER DELETE ON submissions
WHEN OLD.public = 1 AND OLD.hidden = 0
BEGIN
    INSERT INTO board_generations (version_pk, split, value) VALUES (OLD.version_pk, OLD.split, 1)
    ON CONFLICT (version_pk, split) DO UPDATE SET value = value + 1;
END;
