//! A submission as stored since migration 0008: its predictions as submitted, compressed with
//! zstd, and its per-item scores as one columnar blob in the split's item order (missing items
//! included, so that every view reads every item), also compressed. A missing item's columns are
//! zeros and flags, which zstd reduces to almost nothing: an sft submission of 50 predictions
//! costs a few kilobytes instead of one row per item of the split. Numbers are kept as their
//! IEEE-754 bits, so a score reads back exactly as it was computed. Pure CPU, no I/O: the
//! service packs off the async threads and the store writes the bytes.

use super::StoredScore;
use crate::domain::{Components, ItemScore};
use crate::store::error::{Error, Result};

/// The zstd level. On the 5.5 MB body of a full eval submission (`zstd -b1 -e3`), level 1
/// packs at 600 MB/s to 532 KB, level 3 at 500 MB/s to 550 KB: 1 is both faster and smaller
/// for JSON traces.
const LEVEL: i32 = 1;

/// The first bytes of a score blob (before compression), naming its layout.
const MAGIC: &[u8; 4] = b"CGS1";

/// A submission's predictions and scores, packed for the store.
#[derive(Clone, Debug, PartialEq)]
pub struct Packed {
    /// zstd of the predictions as submitted (one JSON array).
    pub predictions: Vec<u8>,
    /// zstd of the score columns.
    pub scores: Vec<u8>,
}

impl Packed {
    /// Packs the predictions (one JSON array) and every item's score of the split, in item order.
    pub fn new(records: &str, scores: &[StoredScore]) -> Result<Packed> {
        Ok(Packed {
            predictions: compress(records.as_bytes())?,
            scores: pack_scores(scores)?,
        })
    }
}

fn compress(bytes: &[u8]) -> Result<Vec<u8>> {
    zstd::bulk::compress(bytes, LEVEL).map_err(|e| Error::internal_while("zstd", e))
}

/// The predictions of a packed submission, as submitted.
pub fn unpack_predictions(blob: &[u8]) -> Result<String> {
    let bytes = zstd::stream::decode_all(blob).map_err(|e| Error::internal_while("zstd", e))?;
    String::from_utf8(bytes).map_err(|e| Error::internal_while("stored predictions", e))
}

/// One optional number per item: a presence byte column, then the values (0 where absent).
fn push_optional(out: &mut Vec<u8>, values: impl Iterator<Item = Option<f64>> + Clone) {
    out.extend(values.clone().map(|v| u8::from(v.is_some())));
    for v in values {
        out.extend_from_slice(&v.unwrap_or(0.0).to_le_bytes());
    }
}

/// The score columns of a split's items, compressed: missing, parsed, answer, reward, format,
/// graph, whether there are components, then each component.
pub fn pack_scores(scores: &[StoredScore]) -> Result<Vec<u8>> {
    let n = scores.len();
    let mut out = Vec::with_capacity(16 + n * 64);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&(n as u32).to_le_bytes());
    out.extend(scores.iter().map(|s| u8::from(s.missing)));
    out.extend(scores.iter().map(|s| u8::from(s.score.parsed)));
    for s in scores {
        out.extend_from_slice(&s.score.answer.to_le_bytes());
    }
    for s in scores {
        out.extend_from_slice(&s.score.reward.to_le_bytes());
    }
    push_optional(&mut out, scores.iter().map(|s| s.score.format));
    push_optional(&mut out, scores.iter().map(|s| s.score.graph));
    out.extend(
        scores
            .iter()
            .map(|s| u8::from(s.score.components.is_some())),
    );
    let component =
        |s: &StoredScore, i: usize| s.score.components.as_ref().and_then(|c| c.values()[i]);
    for i in 0..COMPONENTS {
        push_optional(&mut out, scores.iter().map(move |s| component(s, i)));
    }
    compress(&out)
}

/// The components a score may have (`Components::values`).
const COMPONENTS: usize = crate::domain::COMPONENT_NAMES.len();

/// Reads the columns back off a byte slice, each checked against its end.
struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, len: usize) -> Result<&'a [u8]> {
        let end = self.at.checked_add(len).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or_else(|| Error::internal("a stored score blob is truncated"))?;
        let part = &self.bytes[self.at..end];
        self.at = end;
        Ok(part)
    }

    fn flags(&mut self, n: usize) -> Result<Vec<bool>> {
        Ok(self.take(n)?.iter().map(|&b| b != 0).collect())
    }

    fn numbers(&mut self, n: usize) -> Result<Vec<f64>> {
        Ok(self
            .take(n.saturating_mul(8))?
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
            .collect())
    }

    fn optional(&mut self, n: usize) -> Result<Vec<Option<f64>>> {
        let present = self.flags(n)?;
        let values = self.numbers(n)?;
        Ok(present
            .into_iter()
            .zip(values)
            .map(|(p, v)| p.then_some(v))
            .collect())
    }
}

/// Unpacks the score columns of a submission; `items` are the split's items as `(position,
/// id)` in order, as the blob was packed.
pub fn unpack_scores(blob: &[u8], items: &[(i64, String)]) -> Result<Vec<StoredScore>> {
    let bytes = zstd::stream::decode_all(blob).map_err(|e| Error::internal_while("zstd", e))?;
    let mut r = Reader {
        bytes: &bytes,
        at: 0,
    };
    if r.take(4)? != MAGIC {
        return Err(Error::internal("a stored score blob has an unknown layout"));
    }
    let n = u32::from_le_bytes(r.take(4)?.try_into().unwrap_or([0; 4])) as usize;
    if n != items.len() {
        return Err(Error::internal(format!(
            "a stored score blob has {n} items; its split has {}",
            items.len()
        )));
    }
    let missing = r.flags(n)?;
    let parsed = r.flags(n)?;
    let answer = r.numbers(n)?;
    let reward = r.numbers(n)?;
    let format = r.optional(n)?;
    let graph = r.optional(n)?;
    let has_components = r.flags(n)?;
    let mut components = Vec::with_capacity(COMPONENTS);
    for _ in 0..COMPONENTS {
        components.push(r.optional(n)?);
    }
    Ok(items
        .iter()
        .enumerate()
        .map(|(i, (pos, id))| StoredScore {
            pos: *pos,
            missing: missing[i],
            score: ItemScore {
                item: id.clone(),
                answer: answer[i],
                parsed: parsed[i],
                format: format[i],
                graph: graph[i],
                components: has_components[i]
                    .then(|| Components::from_values(std::array::from_fn(|c| components[c][i]))),
                reward: reward[i],
            },
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn score(i: usize, missing: bool) -> StoredScore {
        StoredScore {
            pos: i as i64 * 3,
            missing,
            score: ItemScore {
                item: format!("it{i}"),
                answer: if missing { 0.0 } else { 1.0 / (i as f64 + 3.0) },
                parsed: !missing,
                format: i.is_multiple_of(2).then_some(0.1 + i as f64),
                graph: i.is_multiple_of(3).then_some(f64::EPSILON * i as f64),
                components: (i % 4 != 1).then_some(Components {
                    node_f1: Some(0.3),
                    edge_f1: None,
                    center: Some(-0.0),
                    evidence: Some(1e-300),
                    ..Components::default()
                }),
                reward: 2.0_f64.sqrt() * i as f64,
            },
        }
    }

    #[test]
    fn scores_read_back_exactly() {
        let scores: Vec<StoredScore> = (0..500).map(|i| score(i, i % 7 != 0)).collect();
        let blob = pack_scores(&scores).unwrap();
        let items: Vec<(i64, String)> = scores
            .iter()
            .map(|s| (s.pos, s.score.item.clone()))
            .collect();
        let back = unpack_scores(&blob, &items).unwrap();
        assert_eq!(back, scores);
        for (a, b) in back.iter().zip(&scores) {
            assert_eq!(a.score.answer.to_bits(), b.score.answer.to_bits());
        }
        let fewer = &items[..499];
        assert!(unpack_scores(&blob, fewer).is_err());
        assert!(unpack_scores(&blob[..blob.len() / 2], &items).is_err());
    }

    #[test]
    fn predictions_read_back_as_submitted() {
        let records = r#"[{"item":"a","answer":"C"},{"item":"b","output":"é \u0000"}]"#;
        let packed = Packed::new(records, &[]).unwrap();
        assert_eq!(unpack_predictions(&packed.predictions).unwrap(), records);
    }
}
