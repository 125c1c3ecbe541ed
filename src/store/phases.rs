//! Challenge phases in the store (migration 0010): the windows in which a version's eval split
//! takes submissions, with their quotas and what their figures are over, and the final
//! submissions teams select in them. The rules (windows that do not overlap, what a phase's
//! figures may depend on) are the service's; here are the rows.

use super::submissions::{RecordRow, SubmissionRecord};
use super::{Store, WriteTx};
use crate::store::error::{Error, Result};

/// Which part of the eval split a phase's figures are over while it runs.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "lowercase")]
pub enum Part {
    /// Every eval item: a standing board.
    All,
    /// The public part only; the private part is revealed at the phase's close.
    Public,
}

impl Part {
    pub fn as_str(self) -> &'static str {
        match self {
            Part::All => "all",
            Part::Public => "public",
        }
    }
}

impl std::str::FromStr for Part {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "all" => Ok(Part::All),
            "public" => Ok(Part::Public),
            other => Err(format!("unknown part `{other}` (all, public)")),
        }
    }
}

/// A phase as stored.
#[derive(Clone, Debug, PartialEq)]
pub struct Phase {
    pub pk: i64,
    pub version_pk: i64,
    pub name: String,
    /// A stored timestamp (`store::timestamp`).
    pub opens_at: String,
    /// None: never closes.
    pub closes_at: Option<String>,
    pub part: Part,
    /// The fraction of each Table 1 cell's eval items in the private part.
    pub private_fraction: f64,
    pub board_shown: bool,
    /// None: `quotas.eval_per_day` and `quotas.eval_total`.
    pub eval_per_day: Option<u32>,
    pub eval_total: Option<u32>,
    /// The Ladder's step in points (×100); none: every score is released.
    pub ladder_step: Option<f64>,
    /// How many final submissions a team may select.
    pub finals: u32,
}

/// A phase to store: a `Phase` without its key.
#[derive(Clone, Debug, PartialEq)]
pub struct NewPhase {
    pub version_pk: i64,
    pub name: String,
    pub opens_at: String,
    pub closes_at: Option<String>,
    pub part: Part,
    pub private_fraction: f64,
    pub board_shown: bool,
    pub eval_per_day: Option<u32>,
    pub eval_total: Option<u32>,
    pub ladder_step: Option<f64>,
    pub finals: u32,
}

/// A phase's row as stored, read by `try_get` (a missing column or a value of another type is
/// an error, not a panic).
#[derive(sqlx::FromRow)]
struct PhaseRow {
    pk: i64,
    version_pk: i64,
    name: String,
    opens_at: String,
    closes_at: Option<String>,
    part: String,
    private_fraction: f64,
    board_shown: i64,
    eval_per_day: Option<i64>,
    eval_total: Option<i64>,
    ladder_step: Option<f64>,
    finals: i64,
}

impl PhaseRow {
    fn parse(self) -> Result<Phase> {
        let count = |n: Option<i64>| -> Result<Option<u32>> {
            n.map(|n| u32::try_from(n).map_err(Error::internal))
                .transpose()
        };
        Ok(Phase {
            pk: self.pk,
            version_pk: self.version_pk,
            name: self.name,
            opens_at: self.opens_at,
            closes_at: self.closes_at,
            part: self.part.parse().map_err(Error::internal)?,
            private_fraction: self.private_fraction,
            board_shown: self.board_shown != 0,
            eval_per_day: count(self.eval_per_day)?,
            eval_total: count(self.eval_total)?,
            ladder_step: self.ladder_step,
            finals: u32::try_from(self.finals).map_err(Error::internal)?,
        })
    }
}

impl Store {
    /// The phases of a version, in the order they open.
    pub async fn phases(&self, version_pk: i64) -> Result<Vec<Phase>> {
        let rows: Vec<PhaseRow> =
            sqlx::query_as("SELECT * FROM phases WHERE version_pk = $1 ORDER BY opens_at, pk")
                .bind(version_pk)
                .fetch_all(&self.pool)
                .await?;
        rows.into_iter().map(PhaseRow::parse).collect()
    }

    /// Every submission of a phase (private ones too), oldest first: what its final ranking
    /// and its Ladder are computed from.
    pub async fn phase_submissions(&self, phase_pk: i64) -> Result<Vec<SubmissionRecord>> {
        let rows: Vec<RecordRow> = sqlx::query_as(
            "SELECT s.*, t.name AS team FROM submissions s JOIN teams t ON t.pk = s.team_pk \
             WHERE s.phase_pk = $1 ORDER BY s.pk",
        )
        .bind(phase_pk)
        .fetch_all(&self.pool)
        .await?;
        rows.into_iter().map(RecordRow::parse).collect()
    }
}

impl WriteTx {
    /// The phases of a version, inside the transaction that adds or changes one.
    pub async fn phases(&mut self, version_pk: i64) -> Result<Vec<Phase>> {
        let rows: Vec<PhaseRow> =
            sqlx::query_as("SELECT * FROM phases WHERE version_pk = $1 ORDER BY opens_at, pk")
                .bind(version_pk)
                .fetch_all(&mut *self.tx)
                .await?;
        rows.into_iter().map(PhaseRow::parse).collect()
    }

    /// Stores a new phase; a name the version has already is a conflict.
    pub async fn add_phase(&mut self, p: &NewPhase) -> Result<Phase> {
        let taken: Option<(i64,)> =
            sqlx::query_as("SELECT pk FROM phases WHERE version_pk = $1 AND name = $2")
                .bind(p.version_pk)
                .bind(&p.name)
                .fetch_optional(&mut *self.tx)
                .await?;
        if taken.is_some() {
            return Err(Error::Conflict(format!(
                "the version has a phase `{}` already",
                p.name
            )));
        }
        let row: PhaseRow = sqlx::query_as(
            "INSERT INTO phases (version_pk, name, opens_at, closes_at, part, private_fraction,
                 board_shown, eval_per_day, eval_total, ladder_step, finals)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11) RETURNING *",
        )
        .bind(p.version_pk)
        .bind(&p.name)
        .bind(&p.opens_at)
        .bind(&p.closes_at)
        .bind(p.part.as_str())
        .bind(p.private_fraction)
        .bind(i64::from(p.board_shown))
        .bind(p.eval_per_day.map(i64::from))
        .bind(p.eval_total.map(i64::from))
        .bind(p.ladder_step)
        .bind(i64::from(p.finals))
        .fetch_one(&mut *self.tx)
        .await?;
        row.parse()
    }

    /// Sets when a phase closes (an operator closing it early, or moving its deadline).
    pub async fn set_phase_closes(&mut self, phase_pk: i64, closes_at: Option<&str>) -> Result<()> {
        sqlx::query("UPDATE phases SET closes_at = $1 WHERE pk = $2")
            .bind(closes_at)
            .bind(phase_pk)
            .execute(&mut *self.tx)
            .await?;
        Ok(())
    }

    /// Removes a phase that holds no submission; one that does is a conflict.
    pub async fn remove_phase(&mut self, phase_pk: i64, name: &str) -> Result<()> {
        let (n,): (i64,) = sqlx::query_as("SELECT COUNT(*) FROM submissions WHERE phase_pk = $1")
            .bind(phase_pk)
            .fetch_one(&mut *self.tx)
            .await?;
        if n > 0 {
            return Err(Error::Conflict(format!(
                "phase `{name}` holds {n} submissions: close it instead of removing it"
            )));
        }
        sqlx::query("DELETE FROM phases WHERE pk = $1")
            .bind(phase_pk)
            .execute(&mut *self.tx)
            .await?;
        Ok(())
    }

    /// How many of a team's submissions of a phase are selected as finals.
    pub async fn finals_selected(&mut self, team_pk: i64, phase_pk: i64) -> Result<u64> {
        let (n,): (i64,) = sqlx::query_as(
            "SELECT COUNT(*) FROM submissions WHERE team_pk = $1 AND phase_pk = $2 AND final = 1",
        )
        .bind(team_pk)
        .bind(phase_pk)
        .fetch_one(&mut *self.tx)
        .await?;
        Ok(n as u64)
    }

    /// Selects a submission as one of its team's finals, or unselects it.
    pub async fn set_final(&mut self, submission_pk: i64, selected: bool) -> Result<()> {
        sqlx::query("UPDATE submissions SET final = $1 WHERE pk = $2")
            .bind(i64::from(selected))
            .bind(submission_pk)
            .execute(&mut *self.tx)
            .await?;
        Ok(())
    }
}
