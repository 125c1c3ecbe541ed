-- One entry per team, version, split and model name, enforced by the database (issue 29):
-- two servers marking two submissions of one model name at once left both marked. `entry_key`
-- is the model name of a marked entry and NULL otherwise (NULLs never collide in a unique
-- index). Where earlier races left several marked, the latest submission keeps the mark.
-- (`json`, not `jsonb`: only the name is unescaped, and a `\u0000` elsewhere in a model's
-- text cannot fail the migration.)
ALTER TABLE submissions ADD COLUMN entry_key TEXT;
UPDATE submissions SET entry_key = model::json ->> 'name' WHERE entry = 1;
UPDATE submissions SET entry = 0, entry_key = NULL
WHERE entry = 1 AND EXISTS (
    SELECT 1 FROM submissions later
    WHERE later.entry = 1 AND later.team_pk = submissions.team_pk
      AND later.version_pk = submissions.version_pk AND later.split = submissions.split
      AND later.entry_key = submissions.entry_key AND later.pk > submissions.pk
);
CREATE UNIQUE INDEX submissions_one_entry ON submissions (team_pk, version_pk, split, entry_key);
