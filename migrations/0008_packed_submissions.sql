-- Submissions stored compactly (store/packed.rs): the predictions as submitted, zstd-compressed,
-- and every item's score of the split as one columnar blob in item order, zstd-compressed,
-- instead of one item_scores row per item of the split (3,018 rows for an sft submission of 50
-- predictions). The leaderboard row stays in submissions.row. Submissions stored before this
-- are converted by the server when it opens the database (Store::open, one transaction per
-- submission), which then empties submission_predictions and item_scores; the two tables are
-- kept, empty, so that this file needs no data conversion SQL cannot do.
CREATE TABLE submission_data (
    submission_pk INTEGER PRIMARY KEY REFERENCES submissions (pk) ON DELETE CASCADE,
    predictions   BLOB NOT NULL,
    scores        BLOB NOT NULL
);
