//! The rules a submission is checked against inside the transaction that stores it, given to
//! the store as data (the quota's limits, the new answers' digests) and evaluated here by pure
//! functions of what the transaction reads. A rule that does not hold comes back as a
//! `Refusal` with the figures that broke it; the service puts it into words. The store never
//! calls back into the service.

use crate::submission::changed_answers;

/// What a submission is checked against inside the transaction that stores it.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Rules {
    /// The eval quota of a counted submission.
    pub quota: Option<QuotaRule>,
    /// The rule on changed answers of an eval submission.
    pub changed: Option<ChangedRule>,
}

/// A team's eval quota: how many counted submissions it may make in a UTC day and in all (in
/// the submission's phase, when it has one).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QuotaRule {
    /// The start of today (UTC), as a stored timestamp.
    pub day_start: String,
    pub per_day: u64,
    pub total: u64,
}

impl QuotaRule {
    /// The refusal of a submission by a team that has made `today` counted submissions today
    /// and `total` in all, if the quota is used up.
    pub fn check(&self, today: u64, total: u64) -> Option<Refusal> {
        (today >= self.per_day || total >= self.total).then_some(Refusal::Quota { today, total })
    }
}

/// A new eval submission's answer digests and the fewest answers it must change of each of
/// the team's earlier eval submissions (compared on the items they share).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChangedRule {
    pub digests: Vec<u8>,
    pub min: usize,
}

impl ChangedRule {
    /// The refusal of the new submission against the earlier submission `id` (its digests
    /// `earlier`), if it changes fewer than `min` of its answers.
    pub fn check(&self, id: &str, earlier: &[u8]) -> Option<Refusal> {
        let changed = changed_answers(&self.digests, earlier);
        (changed < self.min).then(|| Refusal::Unchanged {
            submission: id.to_string(),
            changed,
        })
    }
}

/// Why the store did not store a submission: a rule that did not hold, with its figures.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Its idempotency key was used before for another request: the submission stored then.
    KeyReused { first: String },
    /// The team's counts when the quota was found used up.
    Quota { today: u64, total: u64 },
    /// It changes only `changed` answers of the team's earlier submission `submission`.
    Unchanged { submission: String, changed: usize },
}

/// An idempotency key as the store keeps it: the key a client sent, scoped to what it was
/// sent to (the benchmark version), so that the same key sent to another version is a new
/// request. The stored form joins the two with U+001F, which a sent key never holds (keys
/// with control characters are refused before they reach the store).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IdempotencyKey {
    scope: String,
    sent: String,
}

impl IdempotencyKey {
    pub fn new(scope: impl Into<String>, sent: impl Into<String>) -> IdempotencyKey {
        IdempotencyKey {
            scope: scope.into(),
            sent: sent.into(),
        }
    }

    /// The key as the client sent it.
    pub fn sent(&self) -> &str {
        &self.sent
    }

    /// The key as stored in `submissions.idempotency_key`.
    pub fn stored(&self) -> String {
        format!("{}\u{1f}{}", self.scope, self.sent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_quota_refuses_at_either_limit() {
        let rule = QuotaRule {
            day_start: String::new(),
            per_day: 2,
            total: 5,
        };
        assert_eq!(rule.check(1, 4), None);
        assert_eq!(
            rule.check(2, 4),
            Some(Refusal::Quota { today: 2, total: 4 })
        );
        assert_eq!(
            rule.check(0, 5),
            Some(Refusal::Quota { today: 0, total: 5 })
        );
    }

    #[test]
    fn the_stored_key_is_the_scope_and_the_sent_key() {
        let key = IdempotencyKey::new("demo@1", "k-1");
        assert_eq!(key.stored(), "demo@1\u{1f}k-1");
        assert_eq!(key.sent(), "k-1");
    }
}
