//! Answer digests: what a submission answered, item by item, kept so that a new eval
//! submission must change enough answers to be scored (`quotas.eval_min_changed`).

use crate::domain::{CoordMode, PredictionBody};
use crate::metrics::{ScoringSet, explain};

/// The first bytes of a digest list in the form keyed by item id; lists without them were
/// stored before (keyed by the item's position in its version) and compare as all changed.
const KEYED_BY_ID: &[u8; 4] = b"cgd2";

/// A stable 64-bit hash of `bytes` (the first 8 bytes of SHA-256): digests are stored, so the
/// hash must not change with a crate's version.
fn stable_hash(bytes: &[u8]) -> u64 {
    use sha2::Digest as _;
    let digest = sha2::Sha256::digest(bytes);
    u64::from_le_bytes(digest[..8].try_into().unwrap_or_default())
}

/// The answer digests of a submission's records: `cgd2`, then `(item id hash u64, answer hash
/// u64)` little-endian, by item id hash. A record's hash is of its answer as the answer score
/// takes it (`metrics::explain::scored_answer`: the letter read, or the point scored to 1e-3),
/// so that changing an answer's case or white space, or a box for its centre, changes no
/// answer, and a trace or evidence alone is no answer either: what the rule counts is what
/// moves Table 1's cells. Items are keyed by id, not by position, so that two submissions to
/// two versions that share eval items compare on the items they share (docs/security.md,
/// "Rules across versions"). Digests stored before this form compare as all changed.
pub fn answer_digests(
    set: &ScoringSet,
    bodies: &[(usize, PredictionBody)],
    coord_mode: CoordMode,
) -> Vec<u8> {
    let mut pairs: Vec<(u64, u64)> = bodies
        .iter()
        .filter_map(|(pos, body)| {
            let item = set.items.get(*pos)?;
            let answer = explain::scored_answer(item, body, coord_mode);
            Some((
                stable_hash(item.id.as_bytes()),
                stable_hash(answer.as_bytes()),
            ))
        })
        .collect();
    pairs.sort_unstable();
    KEYED_BY_ID
        .iter()
        .copied()
        .chain(
            pairs
                .iter()
                .flat_map(|(id, hash)| id.to_le_bytes().into_iter().chain(hash.to_le_bytes())),
        )
        .collect()
}

/// A digest list read: `(item id hash, answer hash)` pairs by item id hash; None for one in the
/// older form (by position), which cannot be matched to items of another list.
fn read(d: &[u8]) -> Option<Vec<(u64, u64)>> {
    let body = d.strip_prefix(KEYED_BY_ID.as_slice())?;
    if body.len() % 16 != 0 {
        return None;
    }
    Some(
        body.chunks_exact(16)
            .map(|c| {
                let (id, hash) = c.split_at(8);
                (
                    u64::from_le_bytes(id.try_into().unwrap_or_default()),
                    u64::from_le_bytes(hash.try_into().unwrap_or_default()),
                )
            })
            .collect(),
    )
}

/// How many items two digest lists answer differently: answered in one only, or with other
/// answers. A list in the older form counts every item of the other as changed.
pub fn changed_answers(a: &[u8], b: &[u8]) -> usize {
    let (a, b) = match (read(a), read(b)) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => return a.len(),
        (None, Some(b)) => return b.len(),
        (None, None) => return usize::MAX,
    };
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

    pub(super) fn digests(pairs: &[(u64, u64)]) -> Vec<u8> {
        super::KEYED_BY_ID
            .iter()
            .copied()
            .chain(
                pairs
                    .iter()
                    .flat_map(|(p, h)| p.to_le_bytes().into_iter().chain(h.to_le_bytes())),
            )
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
        assert_eq!(changed_answers(&a, &digests(&[])), 3);
        // A list stored by position, before digests were keyed by item id: all changed.
        let legacy = [0u8; 12];
        assert_eq!(changed_answers(&a, &legacy), 3);
    }
}
