//! A phase as an operator asks for it (`chronograph phase add`, `POST
//! /admin/benchmarks/{b}/phases`): the spec, its checks field by field with the defaults it
//! falls back to, and adding it to a version whose other phases its window must not overlap.

use super::{DEFAULT_FINALS, DEFAULT_PRIVATE_FRACTION, PhaseView};
use crate::error::{Error, Result};
use crate::service::{BenchmarkRef, Service};
use crate::store::{BenchmarkVersion, NewPhase, Part, Phase};
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use time::format_description::well_known::Rfc3339;

/// A phase to add (`chronograph phase add`, `POST /admin/benchmarks/{b}/phases`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct PhaseSpec {
    pub name: String,
    /// RFC 3339; absent: now.
    #[serde(default)]
    pub opens_at: Option<String>,
    /// RFC 3339; absent: the phase never closes (a standing phase).
    #[serde(default)]
    pub closes_at: Option<String>,
    /// Which part of the eval split its figures are over while it runs; absent: `public` for a
    /// phase that closes, `all` for one that never does.
    #[serde(default)]
    pub part: Option<Part>,
    /// The private part's share of each Table 1 cell, above 0 and below 1 (default 0.5).
    #[serde(default)]
    pub private_fraction: Option<f64>,
    /// Whether its board is shown while it runs (default true); a hidden board lists the
    /// baselines only, and each team sees its own figures.
    #[serde(default)]
    pub board_shown: Option<bool>,
    /// Eval submissions per team per UTC day in the phase; absent: `quotas.eval_per_day`.
    #[serde(default)]
    pub eval_per_day: Option<u32>,
    /// Eval submissions per team in the phase; absent: `quotas.eval_total`.
    #[serde(default)]
    pub eval_total: Option<u32>,
    /// The Ladder's step in points (×100): a team's new score is released only when it beats
    /// the team's best by more than the step, rounded to it. Absent: no Ladder.
    #[serde(default)]
    pub ladder_step: Option<f64>,
    /// How many final submissions a team may select (default 2).
    #[serde(default)]
    pub finals: Option<u32>,
}

fn parse_time(field: &str, text: &str) -> Result<OffsetDateTime> {
    OffsetDateTime::parse(text.trim(), &Rfc3339).map_err(|e| {
        Error::invalid(
            "invalid phase",
            vec![crate::error::Detail {
                record: "phase".into(),
                field: field.into(),
                message: format!("`{text}` is not an RFC 3339 time ({e})"),
            }],
        )
    })
}

fn bad(field: &str, message: impl Into<String>) -> Error {
    Error::invalid(
        "invalid phase",
        vec![crate::error::Detail {
            record: "phase".into(),
            field: field.into(),
            message: message.into(),
        }],
    )
}

impl Service {
    /// Adds a phase to a version. Windows of one version may not overlap, so that a submission
    /// belongs to one phase.
    pub async fn add_phase(&self, benchmark: &BenchmarkRef, spec: PhaseSpec) -> Result<PhaseView> {
        self.writable()?;
        let version = self.resolve(benchmark).await?;
        let new = new_phase(&version, &spec)?;
        let mut tx = self.inner.store.begin_write().await?;
        for other in tx.phases(version.pk).await? {
            check_no_overlap(&new, &other)?;
        }
        let phase = tx.add_phase(&new).await?;
        tx.commit().await?;
        tracing::info!(benchmark = %version.benchmark, version = %version.version, phase = %phase.name, "phase added");
        Ok(self.phase_view(&version, &phase, &crate::store::now()))
    }
}

/// The phase `spec` asks for in `version`, its defaults filled in, or the first field that is
/// refused (checked in the order of the spec's fields).
fn new_phase(version: &BenchmarkVersion, spec: &PhaseSpec) -> Result<NewPhase> {
    check_name(&spec.name)?;
    let (opens_at, closes_at) = window(spec)?;
    for (field, value) in [
        ("eval_per_day", spec.eval_per_day),
        ("eval_total", spec.eval_total),
    ] {
        if value == Some(0) {
            return Err(bad(
                field,
                "must be at least 1 (a phase that takes no submission is none)",
            ));
        }
    }
    let part = spec.part.unwrap_or(if closes_at.is_some() {
        Part::Public
    } else {
        Part::All
    });
    if part == Part::Public && closes_at.is_none() {
        return Err(bad(
            "part",
            "a phase over the public part must close: its private part is revealed then",
        ));
    }
    let private_fraction = spec.private_fraction.unwrap_or(DEFAULT_PRIVATE_FRACTION);
    if !(0.05..=0.95).contains(&private_fraction) {
        return Err(bad(
            "private_fraction",
            "must be from 0.05 to 0.95 (each part of a cell holds at least one item)",
        ));
    }
    if let Some(step) = spec.ladder_step
        && !(step.is_finite() && step > 0.0 && step <= 100.0)
    {
        return Err(bad(
            "ladder_step",
            "must be above 0 and at most 100 (points)",
        ));
    }
    let finals = spec.finals.unwrap_or(DEFAULT_FINALS);
    if finals == 0 {
        return Err(bad("finals", "must be at least 1"));
    }
    Ok(NewPhase {
        version_pk: version.pk,
        name: spec.name.clone(),
        opens_at,
        closes_at,
        part,
        private_fraction,
        board_shown: spec.board_shown.unwrap_or(true),
        eval_per_day: spec.eval_per_day,
        eval_total: spec.eval_total,
        ladder_step: spec.ladder_step,
        finals,
    })
}

/// Refuses a name that cannot be a path segment of the phase's routes
/// (`…/phases/{name}/final`).
fn check_name(name: &str) -> Result<()> {
    let name_ok = (1..=64).contains(&name.len())
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || matches!(b, b'.' | b'_' | b'-'))
        && name != "."
        && name != "..";
    if name_ok {
        Ok(())
    } else {
        Err(bad(
            "name",
            "must be 1 to 64 of A-Z, a-z, 0-9, `.`, `_` and `-` (it is part of URLs), not `.` or `..`",
        ))
    }
}

/// The phase's window as stored timestamps: it opens now when the spec names no time, and it
/// must close at least a second after it opens, and not in the past.
fn window(spec: &PhaseSpec) -> Result<(String, Option<String>)> {
    let opens = match &spec.opens_at {
        Some(t) => parse_time("opens_at", t)?,
        None => OffsetDateTime::now_utc(),
    };
    let closes = spec
        .closes_at
        .as_deref()
        .map(|t| parse_time("closes_at", t))
        .transpose()?;
    let (opens_at, closes_at) = (
        crate::store::timestamp(opens),
        closes.map(crate::store::timestamp),
    );
    if closes_at.as_deref().is_some_and(|c| c <= opens_at.as_str()) {
        return Err(bad(
            "closes_at",
            "must be at least a second after opens_at (phase times are kept to the second)",
        ));
    }
    // A window that has closed already would take no submission, and its reveal would
    // publish its private part at once.
    if closes_at
        .as_deref()
        .is_some_and(|c| c <= crate::store::now().as_str())
    {
        return Err(bad(
            "closes_at",
            "is in the past: a phase that has closed takes no submission",
        ));
    }
    Ok((opens_at, closes_at))
}

/// Refuses a new phase whose window overlaps a stored phase's of the same version.
fn check_no_overlap(new: &NewPhase, other: &Phase) -> Result<()> {
    let ends_after_start = other
        .closes_at
        .as_deref()
        .is_none_or(|c| c > new.opens_at.as_str());
    let starts_before_end = new
        .closes_at
        .as_deref()
        .is_none_or(|c| other.opens_at.as_str() < c);
    if ends_after_start && starts_before_end {
        return Err(Error::Conflict(format!(
            "phase `{}` ({} to {}) overlaps phase `{}`: a version's phases follow one another",
            new.name,
            new.opens_at,
            new.closes_at.as_deref().unwrap_or("never"),
            other.name
        )));
    }
    Ok(())
}
