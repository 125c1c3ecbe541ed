//! The one writer of submissions. Requests score their submissions on their own and hand the
//! packed result to this task, which stores whatever has queued up meanwhile in one transaction
//! (a group): each submission inside a savepoint, checked there against the rules that must hold
//! across processes (the idempotency key, the quota, the changed-answers rule), then one commit,
//! so a burst of submissions costs one fsync per group (`synchronous=FULL` kept). Each one is
//! acknowledged only after the commit that stored it: a crash during a group loses only
//! submissions nobody was told were stored. The transaction begins IMMEDIATE, so another
//! process on the same file (a second server, `rescore`) cannot write between a check and its
//! insert.

use super::{NewSubmission, SubmissionRecord, record_of};
use crate::error::{Error, Result};
use sqlx::Row as _;
use sqlx::SqlitePool;
use tokio::sync::{mpsc, oneshot};

/// The most submissions one transaction stores.
const MAX_GROUP: usize = 64;

/// The check of a team's eval submission counts (made today, made in all).
pub type QuotaCheck = Box<dyn FnOnce(u64, u64) -> Result<()> + Send>;
/// The check of a new eval submission's answer digests against one earlier submission's
/// (its id and digests).
pub type ChangedCheck = Box<dyn Fn(&str, &[u8]) -> Result<()> + Send>;

/// What a submission is checked against inside the transaction that stores it.
#[derive(Default)]
pub struct Rules {
    /// The start of the UTC day (a stored timestamp) and the check of the team's eval counts.
    pub quota: Option<(String, QuotaCheck)>,
    /// The check against each of the team's earlier eval submissions of the version.
    pub changed: Option<ChangedCheck>,
}

/// What the writer did with a submission.
#[derive(Debug)]
pub enum Stored {
    /// Stored now.
    Created(SubmissionRecord),
    /// Its idempotency key was used before by the same request: the submission stored then.
    Replayed(SubmissionRecord),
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
    pub fn spawn(pool: SqlitePool) -> Writer {
        let (queue, rx) = mpsc::channel(1024);
        tokio::spawn(run(pool, rx));
        Writer { queue }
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

async fn run(pool: SqlitePool, mut rx: mpsc::Receiver<Pending>) {
    while let Some(first) = rx.recv().await {
        let mut group = vec![first];
        while group.len() < MAX_GROUP {
            match rx.try_recv() {
                Ok(p) => group.push(p),
                Err(_) => break,
            }
        }
        let size = group.len();
        for (reply, outcome) in write_group(&pool, group).await {
            // A requester that went away (its client disconnected) finds the submission by its
            // idempotency key.
            let _ = reply.send(outcome);
        }
        tracing::debug!(size, "submission group committed");
    }
}

/// The same error for another member of a failed group.
fn again(e: &Error) -> Error {
    match e {
        Error::StorageFull(m) => Error::StorageFull(m.clone()),
        other => Error::internal(format!("the transaction storing this failed: {other}")),
    }
}

type Reply = oneshot::Sender<Result<Stored>>;

async fn write_group(pool: &SqlitePool, group: Vec<Pending>) -> Vec<(Reply, Result<Stored>)> {
    let mut tx = match pool.begin_with("BEGIN IMMEDIATE").await {
        Ok(tx) => tx,
        Err(e) => {
            let e = Error::from(e);
            return group
                .into_iter()
                .map(|p| (p.reply, Err(again(&e))))
                .collect();
        }
    };
    let mut out = Vec::with_capacity(group.len());
    let mut broken: Option<Error> = None;
    for p in group {
        if broken.is_some() {
            out.push((
                p.reply,
                Err(Error::internal("not written: the group failed")),
            ));
            continue;
        }
        if let Err(e) = sqlx::query("SAVEPOINT submission").execute(&mut *tx).await {
            broken = Some(e.into());
            out.push((
                p.reply,
                Err(Error::internal("not written: the group failed")),
            ));
            continue;
        }
        let outcome = write_one(&mut tx, p.submission, p.rules).await;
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
            broken = Some(e.into());
        }
        out.push((p.reply, outcome));
    }
    let failure = match broken {
        Some(e) => {
            let _ = tx.rollback().await;
            Some(e)
        }
        None => tx.commit().await.err().map(Error::from),
    };
    if let Some(e) = failure {
        // Nothing of the group is stored: a refusal stays what it was, every other outcome is
        // the group's failure.
        for (_, outcome) in &mut out {
            if matches!(outcome, Ok(_) | Err(Error::Internal(_))) {
                *outcome = Err(again(&e));
            }
        }
    }
    out
}

/// Checks and stores one submission inside the group's transaction.
async fn write_one(
    tx: &mut sqlx::SqliteConnection,
    s: NewSubmission,
    rules: Rules,
) -> Result<Stored> {
    if let Some(key) = &s.idempotency_key {
        let first = sqlx::query(select!("WHERE s.team_pk = ? AND s.idempotency_key = ?"))
            .bind(s.team_pk)
            .bind(key)
            .fetch_optional(&mut *tx)
            .await?;
        if let Some(first) = first {
            let first = record_of(&first)?;
            return if first.request_hash == s.request_hash {
                Ok(Stored::Replayed(first))
            } else {
                // The key as the client sent it: stored keys are scoped to their version.
                let sent = key.rsplit('\u{1f}').next().unwrap_or(key);
                Err(Error::Conflict(format!(
                    "Idempotency-Key `{sent}` was used for another request ({})",
                    first.id
                )))
            };
        }
    }
    if let Some((day_start, check)) = rules.quota {
        let (today, total): (i64, i64) = sqlx::query_as(
            "SELECT COALESCE(SUM(created_at >= ?), 0), COUNT(*) FROM submissions \
             WHERE team_pk = ? AND split = 'eval' AND baseline = 0",
        )
        .bind(&day_start)
        .bind(s.team_pk)
        .fetch_one(&mut *tx)
        .await?;
        check(today as u64, total as u64)?;
    }
    if let Some(check) = rules.changed {
        let earlier: Vec<(String, Vec<u8>)> = sqlx::query_as(
            "SELECT id, answer_digests FROM submissions WHERE team_pk = ? AND version_pk = ? \
             AND split = 'eval' AND answer_digests IS NOT NULL ORDER BY pk",
        )
        .bind(s.team_pk)
        .bind(s.version_pk)
        .fetch_all(&mut *tx)
        .await?;
        for (id, digests) in &earlier {
            check(id, digests)?;
        }
    }
    let pk: i64 = sqlx::query(
        "INSERT INTO submissions (id, version_pk, team_pk, split, model, coord_mode, public, baseline,
             created_at, metrics, fingerprint, row, idempotency_key, request_hash, answer_digests)
         VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?) RETURNING pk",
    )
    .bind(&s.id)
    .bind(s.version_pk)
    .bind(s.team_pk)
    .bind(s.split.as_str())
    .bind(serde_json::to_string(&s.model).map_err(Error::internal)?)
    .bind(s.coord_mode.as_str())
    .bind(s.public)
    .bind(s.baseline)
    .bind(super::now())
    .bind(&s.metrics)
    .bind(&s.fingerprint)
    .bind(serde_json::to_string(&s.row).map_err(Error::internal)?)
    .bind(&s.idempotency_key)
    .bind(&s.request_hash)
    .bind(&s.answer_digests)
    .fetch_one(&mut *tx)
    .await?
    .get(0);
    sqlx::query(
        "INSERT INTO submission_data (submission_pk, predictions, scores) VALUES (?, ?, ?)",
    )
    .bind(pk)
    .bind(&s.packed.predictions)
    .bind(&s.packed.scores)
    .execute(&mut *tx)
    .await?;
    let row = sqlx::query(select!("WHERE s.pk = ?"))
        .bind(pk)
        .fetch_one(&mut *tx)
        .await?;
    Ok(Stored::Created(record_of(&row)?))
}
