-- A team may mark one public submission as its entry for a model name: where it has, the
-- leaderboard shows that one alone for the team and model name.
ALTER TABLE submissions ADD COLUMN entry INTEGER NOT NULL DEFAULT 0;
