-- A board's generation moves only when a row that is, or was, on a board changes: a public,
-- not hidden submission. A private eval submission used to bump it too, so the next public
-- reader of the board paid for its recomputation, and the board's latency told everyone that
-- some team had just made a private eval submission (issue 27, side channels).
CREATE OR REPLACE FUNCTION bump_board_generation() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    IF TG_OP = 'DELETE' THEN
        IF OLD.public = 1 AND OLD.hidden = 0 THEN
            INSERT INTO board_generations (version_pk, split, value) VALUES (OLD.version_pk, OLD.split, 1)
            ON CONFLICT (version_pk, split) DO UPDATE SET value = board_generations.value + 1;
        END IF;
        RETURN OLD;
    END IF;
    IF (NEW.public = 1 AND NEW.hidden = 0)
        OR (TG_OP = 'UPDATE' AND OLD.public = 1 AND OLD.hidden = 0) THEN
        INSERT INTO board_generations (version_pk, split, value) VALUES (NEW.version_pk, NEW.split, 1)
        ON CONFLICT (version_pk, split) DO UPDATE SET value = board_generations.value + 1;
    END IF;
    RETURN NEW;
END
$$;
