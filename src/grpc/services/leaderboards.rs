//! `LeaderboardService`: a version's leaderboard of a split, with its filters, and its
//! breakdowns.

use super::convert::{BoardAsked, BreakdownAsked, model_message, row_message};
use super::status::status;
use crate::grpc::pb;
use crate::metrics::breakdown::{LengthStats, OutputLengths};
use crate::service::Service;
use tonic::{Request, Response, Status};

/// `LeaderboardService`.
#[derive(Clone)]
pub struct Leaderboards(pub Service);

#[tonic::async_trait]
impl pb::leaderboard_service_server::LeaderboardService for Leaderboards {
    async fn get_leaderboard(
        &self,
        request: Request<pb::GetLeaderboardRequest>,
    ) -> Result<Response<pb::Leaderboard>, Status> {
        let BoardAsked { benchmark, board } = request.into_inner().try_into()?;
        let board = self.0.board(&benchmark, &board).await.map_err(status)?;
        let crate::service::Leaderboard {
            benchmark,
            version,
            split,
            fingerprint,
            rows,
        } = &*board;
        Ok(Response::new(pb::Leaderboard {
            benchmark: benchmark.clone(),
            version: version.clone(),
            split: split.to_string(),
            fingerprint: fingerprint.clone(),
            rows: rows
                .iter()
                .map(|r| {
                    let crate::service::BoardRow {
                        rank,
                        submission,
                        team,
                        model,
                        baseline,
                        row,
                        ci,
                    } = r;
                    pb::RankedRow {
                        rank: rank.unwrap_or(0),
                        submission: submission.clone(),
                        team: team.clone(),
                        model: Some(model_message(model)),
                        baseline: *baseline,
                        row: Some(row_message(row)),
                        ci: ci
                            .iter()
                            .map(|(k, [low, high])| {
                                (
                                    k.clone(),
                                    pb::Interval {
                                        low: *low,
                                        high: *high,
                                    },
                                )
                            })
                            .collect(),
                    }
                })
                .collect(),
        }))
    }

    async fn get_breakdown(
        &self,
        request: Request<pb::GetBreakdownRequest>,
    ) -> Result<Response<pb::Breakdown>, Status> {
        let BreakdownAsked {
            benchmark,
            breakdown,
        } = request.into_inner().try_into()?;
        let breakdown = self
            .0
            .breakdown(&benchmark, &breakdown)
            .await
            .map_err(status)?;
        let crate::service::Breakdown {
            benchmark,
            version,
            split,
            by,
            fingerprint,
            groups,
            rows,
        } = &*breakdown;
        Ok(Response::new(pb::Breakdown {
            benchmark: benchmark.clone(),
            version: version.clone(),
            split: split.to_string(),
            by: by.to_string(),
            fingerprint: fingerprint.clone(),
            groups: groups.clone().into_iter().collect(),
            rows: rows
                .iter()
                .map(|r| {
                    let crate::service::BreakdownRow {
                        rank,
                        submission,
                        team,
                        model,
                        baseline,
                        groups,
                        output,
                    } = r;
                    pb::BreakdownRow {
                        rank: rank.unwrap_or(0),
                        submission: submission.clone(),
                        team: team.clone(),
                        model: Some(model_message(model)),
                        baseline: *baseline,
                        groups: groups.as_ref().map(|g| pb::BreakdownGroups {
                            groups: g
                                .iter()
                                .map(|(k, row)| (k.clone(), row_message(row)))
                                .collect(),
                        }),
                        output: Some(lengths_message(output)),
                    }
                })
                .collect(),
        }))
    }
}

fn lengths_message(l: &OutputLengths) -> pb::OutputLengths {
    let OutputLengths {
        completions,
        structured,
        characters,
        words,
    } = l;
    let stats = |s: &LengthStats| {
        let LengthStats {
            mean,
            median,
            p90,
            max,
        } = s;
        pb::LengthStats {
            mean: *mean,
            median: *median,
            p90: *p90,
            max: *max,
        }
    };
    pb::OutputLengths {
        completions: *completions,
        structured: *structured,
        characters: characters.as_ref().map(stats),
        words: words.as_ref().map(stats),
    }
}
