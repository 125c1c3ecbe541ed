//! Answer digests: what a submission answered, item by item, kept so that a new eval
//! submission must change enough answers to be scored (`quotas.eval_min_changed`).

use crate::domain::{CoordMode, PredictionBody};
use crate::metrics::{ScoringSet, explain};

/// The answer digests of a submission's records: `(item position u32, hash u64)` little-endian,
/// by position. A record's hash is of its answer as the answer score takes it
/// (`metrics::explain::scored_answer`: the letter read, or the point scored to 1e-3), so that
/// changing an answer's case or white space, or a box for its centre, changes no answer, and a
/// trace or evidence alone is no answer either: what the rule counts is what moves Table 1's
/// cells. Digests stored before this rule compare as all changed.
pub(super) fn answer_digests(
    set: &ScoringSet,
    bodies: &[(usize, PredictionBody)],
    coord_mode: CoordMode,
) -> Vec<u8> {
    use std::hash::Hasher;
    let mut pairs: Vec<(u32, u64)> = bodies
        .iter()
        .filter_map(|(pos, body)| {
            let item = set.items.get(*pos)?;
            // A fast hash: a collision can only refuse the team's own submission.
            let mut hasher = rustc_hash::FxHasher::default();
            hasher.write(explain::scored_answer(item, body, coord_mode).as_bytes());
            Some((*pos as u32, hasher.finish()))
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
