//! `LeaderboardService`: a version's leaderboard of a split, with its filters.

use super::convert::{benchmark_ref, model_message, optional, row_message};
use super::status::status;
use crate::domain::Split;
use crate::grpc::pb;
use crate::service::{BoardFilter, Service};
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
        let pb::GetLeaderboardRequest {
            benchmark,
            split,
            domain,
            horizon,
            version,
        } = request.into_inner();
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let split: Split = optional("split", split)?.unwrap_or(Split::Eval);
        let filter = BoardFilter {
            domain: optional("domain", domain)?,
            horizon: optional("horizon", horizon)?,
        };
        let board = self
            .0
            .leaderboard(&benchmark, split, filter)
            .await
            .map_err(status)?;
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
}
