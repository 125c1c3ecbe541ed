//! Answer digests: what a submission answered, item by item, kept so that a new eval
//! submission must change enough answers to be scored (`quotas.eval_min_changed`).

use crate::metrics::ScoringSet;
use serde_json::Value;

/// An item as the API shows it: its public part, with its truth for the open splits.
/// The answer digests of a submission's records: `(item position u32, hash u64)` little-endian,
/// by position; a record's hash covers everything but `item` and `meta` (which scoring
/// ignores), so an answer changes exactly when what is scored changes. Records of unknown
/// items are left out (the submission is refused for them anyway).
pub(super) fn answer_digests(set: &ScoringSet, records: &[Value]) -> Vec<u8> {
    use std::hash::Hasher;
    /// Feeds what serde_json writes straight into the hasher, with no string in between.
    struct Feed(rustc_hash::FxHasher);
    impl std::io::Write for Feed {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.0.write(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    let mut pairs: Vec<(u32, u64)> = records
        .iter()
        .filter_map(|v| {
            let obj = v.as_object()?;
            let pos = set.position(obj.get("item")?.as_str()?)? as u32;
            // Keys in order (serde_json's map is sorted), each with its value, but `item` and
            // `meta`: a fast hash, since a collision can only refuse the team's own submission.
            let mut feed = Feed(rustc_hash::FxHasher::default());
            for (key, value) in obj.iter().filter(|(k, _)| *k != "item" && *k != "meta") {
                feed.0.write(key.as_bytes());
                feed.0.write_u8(0);
                serde_json::to_writer(&mut feed, value).ok()?;
                feed.0.write_u8(0);
            }
            Some((pos, feed.0.finish()))
        })
        .collect();
    pairs.sort_unstable();
    pairs
        .iter()
        .flat_map(|(pos, hash)| pos.to_le_bytes().into_iter().chain(hash.to_le_bytes()))
        .collect()
}

/// How many items two digest lists answer differently: answered in one only, or with other
/// answers (a digest list that cannot be read counts every item of the other as changed).
pub(super) fn changed_answers(a: &[u8], b: &[u8]) -> usize {
    let read = |d: &[u8]| -> Vec<(u32, u64)> {
        d.chunks_exact(12)
            .map(|c| {
                let (pos, hash) = c.split_at(4);
                (
                    u32::from_le_bytes(pos.try_into().unwrap_or_default()),
                    u64::from_le_bytes(hash.try_into().unwrap_or_default()),
                )
            })
            .collect()
    };
    let (a, b) = (read(a), read(b));
    let (mut i, mut j, mut changed) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].0.cmp(&b[j].0) {
            std::cmp::Ordering::Less => {
                changed += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                changed += 1;
                j += 1;
            }
            std::cmp::Ordering::Equal => {
                changed += usize::from(a[i].1 != b[j].1);
                i += 1;
                j += 1;
            }
        }
    }
    changed + (a.len() - i) + (b.len() - j)
}

#[cfg(test)]
mod tests {
    use super::changed_answers;

    pub(super) fn digests(pairs: &[(u32, u64)]) -> Vec<u8> {
        pairs
            .iter()
            .flat_map(|(p, h)| p.to_le_bytes().into_iter().chain(h.to_le_bytes()))
            .collect()
    }

    #[test]
    pub(super) fn changed_answers_count_other_answers_and_items_answered_in_one_only() {
        let a = digests(&[(0, 1), (1, 2), (3, 4)]);
        assert_eq!(changed_answers(&a, &a), 0);
        assert_eq!(changed_answers(&a, &digests(&[(0, 1), (1, 9), (3, 4)])), 1);
        assert_eq!(
            changed_answers(&a, &digests(&[(0, 1), (2, 2), (3, 4), (7, 0)])),
            3
        );
        assert_eq!(changed_answers(&a, &[]), 3);
    }
}
