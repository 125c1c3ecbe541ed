-- Leaderboards are kept fresh by board_generations (0004), per version and split; the global
-- counter of 0002 is read by nothing, so its triggers no longer run on every submission write.
DROP TRIGGER submissions_inserted;
DROP TRIGGER submissions_updated;
DROP TRIGGER submissions_deleted;
DROP TABLE meta;
