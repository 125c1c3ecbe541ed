-- Media are served under the SHA-256 of their content (protocol::media_name), never under the
-- path the bundle gives: a name must say nothing of sample, order or time, so that the frame
-- after a planning item's last one is not one guessed name away. Files imported before this
-- get their digest the first time their version's media are served.
ALTER TABLE media ADD COLUMN digest TEXT;

-- A short digest of each prediction of an eval submission (item position, hash), so that a
-- submission that changes fewer than `quotas.eval_min_changed` answers of one of the team's
-- earlier ones is refused before scoring. Earlier submissions have none and are not compared.
ALTER TABLE submissions ADD COLUMN answer_digests BLOB;
