//! `RewardService`: rewards for RL trainers, one request or a stream of them.

use super::convert::{benchmark_ref, coord_mode, reward_message};
use super::status::{bearer, status};
use crate::grpc::pb;
use crate::service::Service;
use std::pin::Pin;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status, Streaming};

/// `RewardService`: what a GRPO trainer calls for each group of rollouts.
#[derive(Clone)]
pub struct Rewards(pub Service);

impl Rewards {
    async fn score(
        &self,
        token: Option<&str>,
        request: pb::ScoreRequest,
    ) -> Result<pb::ScoreResponse, Status> {
        let team = self.0.authenticate_reward(token).await.map_err(status)?;
        let pb::ScoreRequest {
            benchmark,
            rollouts,
            weights,
            coord_mode: mode,
            version,
        } = request;
        let benchmark = benchmark_ref(&benchmark, Some(&version))?;
        let weights = weights.map(|w| {
            let pb::RewardWeights {
                format,
                graph,
                mc,
                grounding,
            } = w;
            crate::metrics::params::RewardWeights {
                format,
                graph,
                mc,
                grounding,
            }
        });
        let rollouts = rollouts
            .into_iter()
            .map(|r| {
                let pb::Rollout { item, completion } = r;
                (item, completion)
            })
            .collect();
        let reply = self
            .0
            .rewards(&team, &benchmark, rollouts, weights, coord_mode(&mode)?)
            .await
            .map_err(status)?;
        let crate::service::VersionUsed {
            benchmark,
            version,
            fingerprint,
        } = reply.used;
        Ok(pb::ScoreResponse {
            rewards: reply.scores.iter().map(reward_message).collect(),
            benchmark,
            version,
            fingerprint,
        })
    }
}

type ScoreStream = Pin<Box<dyn Stream<Item = Result<pb::ScoreResponse, Status>> + Send>>;

#[tonic::async_trait]
impl pb::reward_service_server::RewardService for Rewards {
    async fn score(
        &self,
        request: Request<pb::ScoreRequest>,
    ) -> Result<Response<pb::ScoreResponse>, Status> {
        let token = bearer(&request)?;
        Ok(Response::new(
            Rewards::score(self, token.as_deref(), request.into_inner()).await?,
        ))
    }

    type ScoreStreamStream = ScoreStream;

    async fn score_stream(
        &self,
        request: Request<Streaming<pb::ScoreRequest>>,
    ) -> Result<Response<ScoreStream>, Status> {
        let token = bearer(&request)?;
        let this = self.clone();
        let mut input = request.into_inner();
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        tokio::spawn(async move {
            while let Some(message) = input.next().await {
                let reply = match message {
                    Ok(req) => this.score(token.as_deref(), req).await,
                    Err(e) => Err(crate::grpc::metrics::undecodable_status(e)),
                };
                let failed = reply.is_err();
                if tx.send(reply).await.is_err() || failed {
                    break;
                }
            }
        });
        Ok(Response::new(Box::pin(
            tokio_stream::wrappers::ReceiverStream::new(rx),
        )))
    }
}
