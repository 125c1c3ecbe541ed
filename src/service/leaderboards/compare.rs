//! Comparing two submissions: the public submissions of one benchmark and split, figure by
//! figure, with a paired bootstrap test of each difference (keyed on eval, where only whether
//! it is significant is published), refused while a phase releases its figures otherwise.

use super::BoardFilter;
use super::resamples::eval_bootstrap;
use crate::domain::{Cell, Figure, Split};
use crate::error::{Error, Result};
use crate::metrics::bootstrap::Bootstrap;
use crate::service::phases::EvalView;
use crate::service::{BenchmarkRef, Service};
use crate::store::{BenchmarkVersion, StoredScore, SubmissionRecord};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One figure compared between two submissions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct FigureDelta {
    pub a: f64,
    pub b: f64,
    /// `a - b`, ×100.
    pub delta: f64,
    /// Paired-bootstrap two-sided p-value; absent on eval, where only `significant` is
    /// published (docs/security.md, "Intervals and p-values on eval").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p_value: Option<f64>,
    /// p < 0.05.
    pub significant: bool,
}

/// Two submissions side by side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Comparison {
    pub a: String,
    pub b: String,
    pub split: Split,
    pub figures: BTreeMap<String, FigureDelta>,
}

impl Service {
    /// Two public submissions of one benchmark and split, figure by figure.
    pub async fn compare(&self, benchmark: &BenchmarkRef, a: &str, b: &str) -> Result<Comparison> {
        let version = self.resolve(benchmark).await?;
        let set = self.scoring_set(&version).await?;
        let mut sides = Vec::new();
        for id in [a, b] {
            sides.push(self.compared_side(&version, benchmark, id).await?);
        }
        if sides[0].split != sides[1].split {
            return Err(Error::BadRequest(format!(
                "`{a}` is of split `{}` and `{b}` of `{}`: only one split compares",
                sides[0].split, sides[1].split
            )));
        }
        let split = sides[0].split;
        let view = match split {
            Split::Eval => self.eval_view(&version).await?,
            Split::Sft | Split::Rl => EvalView::default(),
        };
        comparisons_allowed(&view)?;
        let xa = self
            .board_items(&set, &sides[0], BoardFilter::default(), &view)
            .await?;
        let xb = self
            .board_items(&set, &sides[1], BoardFilter::default(), &view)
            .await?;
        let bootstrap = self.inner.boards.bootstrap;
        let secret = match split {
            Split::Eval => Some(self.eval_secret().await?.ok_or_else(|| {
                Error::Forbidden(
                    "this read-only replica's copy of the database has no key for eval \
                     comparisons (it was taken before the writer made one): ask the writer, \
                     or refresh the replica from a newer backup"
                        .into(),
                )
            })?),
            Split::Sft | Split::Rl => None,
        };
        let (version_key, mut pair) = (version.pk, [sides[0].id.clone(), sides[1].id.clone()]);
        pair.sort();
        let figures = tokio::task::spawn_blocking(move || {
            figure_deltas(&xa, &xb, bootstrap, secret.as_deref(), version_key, &pair)
        })
        .await
        .map_err(Error::internal)?;
        Ok(Comparison {
            a: a.into(),
            b: b.into(),
            split,
            figures,
        })
    }

    /// One side of a comparison: a public, visible submission of `version`.
    async fn compared_side(
        &self,
        version: &BenchmarkVersion,
        benchmark: &BenchmarkRef,
        id: &str,
    ) -> Result<SubmissionRecord> {
        // A private, hidden or other version's submission answers exactly as one that does
        // not exist, so that compare tells nothing of what is not on the board.
        let absent = || {
            Error::NotFound(format!(
                "no public submission `{}` of `{benchmark}`",
                id.chars().take(64).collect::<String>()
            ))
        };
        let r = match self.inner.store.submission(id).await {
            Ok(r) => r,
            Err(crate::store::StoreError::NotFound(_)) => return Err(absent()),
            Err(e) => return Err(e.into()),
        };
        if !r.public || r.hidden || r.version_pk != version.pk {
            return Err(absent());
        }
        Ok(r)
    }
}

/// Refuses eval comparisons while a phase releases its figures to each team alone or through
/// the Ladder.
fn comparisons_allowed(view: &EvalView) -> Result<()> {
    if let Some(phase) = &view.phase
        && (view.board_hidden() || view.ladder().is_some())
    {
        return Err(Error::Forbidden(format!(
            "eval comparisons are off while phase `{}` runs{}: its figures are released \
             {}",
            phase.name,
            phase
                .closes_at
                .as_deref()
                .map(|c| format!(" (it closes at {c})"))
                .unwrap_or_default(),
            if view.board_hidden() {
                "to each team alone"
            } else {
                "through the Ladder, which a comparison would get round"
            }
        )));
    }
    Ok(())
}

/// Each figure of two submissions' items side by side, with its paired-bootstrap test: the
/// configured resamples on the open splits, and on eval (`secret` given) resamples keyed by the
/// deployment's secret and the sorted `pair`, whose p-value is kept back.
fn figure_deltas(
    xa: &[(Cell, StoredScore)],
    xb: &[(Cell, StoredScore)],
    bootstrap: Bootstrap,
    secret: Option<&str>,
    version_key: i64,
    pair: &[String; 2],
) -> BTreeMap<String, FigureDelta> {
    let mut out = BTreeMap::new();
    for figure in Figure::all() {
        let pick = |xs: &[(Cell, StoredScore)]| -> Vec<f64> {
            xs.iter()
                .filter(|(c, _)| figure.includes(*c))
                .map(|(_, s)| s.score.answer)
                .collect()
        };
        let (va, vb) = (pick(xa), pick(xb));
        if va.is_empty() || va.len() != vb.len() {
            continue;
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64 * 100.0;
        // On eval the resamples are keyed by the deployment's secret and the pair (the
        // same for a, b as for b, a), and only the mark is published.
        let (p_value, published) = match secret {
            None => {
                let p = bootstrap.paired_p_value(&va, &vb).unwrap_or(1.0);
                (p, Some(p))
            }
            Some(secret) => {
                let ids = [pair[0].as_str(), pair[1].as_str()];
                let keyed = eval_bootstrap(bootstrap, secret, version_key, &ids, figure);
                (keyed.paired_p_value(&va, &vb).unwrap_or(1.0), None)
            }
        };
        out.insert(
            figure.key(),
            FigureDelta {
                a: mean(&va),
                b: mean(&vb),
                delta: mean(&va) - mean(&vb),
                p_value: published,
                significant: p_value < 0.05,
            },
        );
    }
    out
}
