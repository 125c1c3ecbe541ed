//! The one writer of submissions. Requests score their submissions on their own and hand the
//! packed result to this task, which stores whatever has queued up meanwhile in one transaction
//! (a group): each submission inside a savepoint, checked there against the rules that must hold
//! across processes (the idempotency key, the quota, the changed-answers rule: `rules`, data
//! the service gives), then one commit,
//! so a burst of submissions costs one fsync per group (`synchronous=FULL` kept). Each one is
//! acknowledged only after the commit that stored it: a crash during a group loses only
//! submissions nobody was told were stored. The transaction begins IMMEDIATE, so another
//! process on the same file (a second server, `rescore`) cannot write between a check and its
//! insert.

use super::super::Dialect;
use super::rules::{IdempotencyKey, Refusal, Rules};
use super::{NewSubmission, RecordRow, SubmissionRecord};
use crate::store::error::{Error, Result};
use sqlx::AnyPool;
use tokio::sync::{mpsc, oneshot};

/// The most submissions one transaction stores.
const MAX_GROUP: usize = 64;

/// What the writer did with a submission.
#[derive(Debug)]
pub enum Stored {
    /// Stored now.
    Created(SubmissionRecord),
    /// Its idempotency key was used before by the same request: the submission stored then.
    Replayed(SubmissionRecord),
    /// Not stored: a rule did not hold.
    Refused(Refusal),
}

struct Pending {
    submission: NewSubmission,
    rules: Rules,
    reply: oneshot::Sender<Result<Stored>>,
}

/// The handle requests send their submissions through.
#[derive(Clone, Debug)]
pub struct Writer {
    queue: mpsc::Sender<Pending>,
}

impl std::fmt::Debug for Pending {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pending")
            .field("submission", &self.submission.id)
            .finish_non_exhaustive()
    }
}

impl Writer {
    /// Starts the writer task on `pool`; it ends when every handle is dropped.
    pub fn spawn(pool: AnyPool, dialect: Dialect) -> Writer {
        let (queue, rx) = mpsc::channel(1024);
        tokio::spawn(run(pool, dialect, rx));
        Writer { queue }
    }

    /// Whether the writer task is there to store submissions (readiness).
    pub fn is_running(&self) -> bool {
        !self.queue.is_closed()
    }

    /// Stores a submission once its rules hold; returns after the commit that stored it.
    pub async fn store(&self, submission: NewSubmission, rules: Rules) -> Result<Stored> {
        let (reply, answer) = oneshot::channel();
        self.queue
            .send(Pending {
                submission,
                rules,
                reply,
            })
            .await
            .map_err(|_| Error::internal("the submission writer has stopped"))?;
        answer
            .await
            .map_err(|_| Error::internal("the submission writer stopped before it replied"))?
    }
}

async fn run(pool: AnyPool, dialect: Dialect, mut rx: mpsc::Receiver<Pending>) {
    while let Some(first) = rx.recv().await {
        let mut group = vec![first];
        while group.len() < MAX_GROUP {
            match rx.try_recv() {
                Ok(p) => group.push(p),
                Err(_) => break,
            }
        }
        // Each group in a task of its own: a panic in one fails that group's requests (their
        // replies are dropped, so they hear that the writer stopped) and not the writer.
        if let Err(e) = tokio::spawn(store_group(pool.clone(), dialect, group)).await {
            tracing::error!(cause = %e, "a group of submissions failed");
        }
    }
}

/// Stores a group and replies to each member. A member whose failure breaks the whole
/// transaction (SQLite rolls it back on a full disk) gets its own error, and the others are
/// stored again without it: one client's submission never fails another's.
async fn store_group(pool: AnyPool, dialect: Dialect, mut group: Vec<Pending>) {
    // A requester that went away before its turn (its client disconnected or timed out) is not
    // stored, as a transaction of its own would have been rolled back: it spends no quota.
    group.retain(|p| !p.reply.is_closed());
    while !group.is_empty() {
        match write_group(&pool, dialect, &group).await {
            Written::All(outcomes) => {
                let size = group.len();
                for (p, outcome) in group.into_iter().zip(outcomes) {
                    // A requester that went away now finds the submission by its key.
                    let _ = p.reply.send(outcome);
                }
                tracing::debug!(size, "submission group committed");
                return;
            }
            Written::BrokenBy(i, e) => {
                let p = group.remove(i);
                let _ = p.reply.send(Err(e));
            }
            Written::Failed(e) => {
                for p in group {
                    let _ = p.reply.send(Err(again(&e)));
                }
                return;
            }
        }
    }
}

/// The same error for another member of a failed group.
fn again(e: &Error) -> Error {
    match e {
        Error::StorageFull(m) => Error::StorageFull(m.clone()),
        other => Error::internal(format!("the transaction storing this failed: {other}")),
    }
}

/// What writing a group came to.
enum Written {
    /// Committed: each member's outcome (stored, replayed, or refused by a rule).
    All(Vec<Result<Stored>>),
    /// Member `i` failed in a way that broke the transaction (nothing was committed).
    BrokenBy(usize, Error),
    /// The transaction could not begin or commit (nothing was committed).
    Failed(Error),
}

async fn write_group(pool: &AnyPool, dialect: Dialect, group: &[Pending]) -> Written {
    let mut tx = match super::super::begin_immediate(pool, dialect).await {
        Ok(tx) => tx,
        Err(e) => return Written::Failed(e),
    };
    // On PostgreSQL, where servers write side by side, each member's team is locked for the
    // transaction before its rules are read: a quota, an idempotency key and the
    // changed-answers rule are checked and spent by one server at a time.
    let teams = group.iter().map(|p| p.submission.team_pk);
    if let Err(e) = super::super::advisory_locks(&mut tx, dialect, teams).await {
        return Written::Failed(e);
    }
    let mut outcomes = Vec::with_capacity(group.len());
    for (i, p) in group.iter().enumerate() {
        if let Err(e) = sqlx::query("SAVEPOINT submission").execute(&mut *tx).await {
            return Written::Failed(e.into());
        }
        let outcome = write_one(&mut tx, &p.submission, &p.rules).await;
        let end = if outcome.is_ok() {
            sqlx::query("RELEASE submission").execute(&mut *tx).await
        } else {
            match sqlx::query("ROLLBACK TO submission")
                .execute(&mut *tx)
                .await
            {
                Ok(_) => sqlx::query("RELEASE submission").execute(&mut *tx).await,
                Err(e) => Err(e),
            }
        };
        if let Err(e) = end {
            let _ = tx.rollback().await;
            return match outcome {
                // The member's own failure took the transaction with it.
                Err(own) => Written::BrokenBy(i, own),
                Ok(_) => Written::Failed(e.into()),
            };
        }
        outcomes.push(outcome);
    }
    match tx.commit().await {
        Ok(()) => Written::All(outcomes),
        Err(e) => Written::Failed(e.into()),
    }
}

/// Checks and stores one submission inside the group's transaction.
async fn write_one(
    tx: &mut sqlx::AnyConnection,
    s: &NewSubmission,
    rules: &Rules,
) -> Result<Stored> {
    if let Some(key) = &s.idempotency_key
        && let Some(first) = super::by_key(&mut *tx, s.team_pk, key).await?
    {
        return Ok(match first.request_hash == s.request_hash {
            true => Stored::Replayed(first),
            false => Stored::Refused(Refusal::KeyReused { first: first.id }),
        });
    }
    if let Some(quota) = &rules.quota {
        let (today, total) =
            super::eval_counts(&mut *tx, s.team_pk, &quota.day_start, s.phase_pk).await?;
        if let Some(refused) = quota.check(today, total) {
            return Ok(Stored::Refused(refused));
        }
    }
    if let Some(changed) = &rules.changed {
        for (id, digests) in super::eval_answer_digests(&mut *tx, s.team_pk, s.version_pk).await? {
            if let Some(refused) = changed.check(&id, &digests) {
                return Ok(Stored::Refused(refused));
            }
        }
    }
    let pk: i64 = sqlx::query_scalar(
        "INSERT INTO submissions (id, version_pk, team_pk, split, model, coord_mode, public, baseline,
             created_at, metrics, fingerprint, row, idempotency_key, request_hash, answer_digests,
             phase_pk)
         VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13, $14, $15, $16) RETURNING pk",
    )
    .bind(&s.id)
    .bind(s.version_pk)
    .bind(s.team_pk)
    .bind(s.split.as_str())
    .bind(serde_json::to_string(&s.model).map_err(Error::internal)?)
    .bind(s.coord_mode.as_str())
    .bind(i64::from(s.public))
    .bind(i64::from(s.baseline))
    .bind(super::super::now())
    .bind(&s.metrics)
    .bind(&s.fingerprint)
    .bind(serde_json::to_string(&s.row).map_err(Error::internal)?)
    .bind(s.idempotency_key.as_ref().map(IdempotencyKey::stored))
    .bind(&s.request_hash)
    .bind(&s.answer_digests)
    .bind(s.phase_pk)
    .fetch_one(&mut *tx)
    .await?;
    sqlx::query(
        "INSERT INTO submission_data (submission_pk, predictions, scores) VALUES ($1, $2, $3)",
    )
    .bind(pk)
    .bind(&s.packed.predictions)
    .bind(&s.packed.scores)
    .execute(&mut *tx)
    .await?;
    let row: RecordRow = sqlx::query_as(select!("WHERE s.pk = $1"))
        .bind(pk)
        .fetch_one(&mut *tx)
        .await?;
    Ok(Stored::Created(row.parse()?))
}
