//! `SubmissionService`: a client-streamed submission, and reading one.

use super::convert::{
    benchmark_ref, coord_mode, item_score_message, model_info, model_message, parse, prediction,
    row_message,
};
use super::status::{bearer, status};
use crate::grpc::pb;
use crate::service::{Service, SubmitRequest, Submitted};
use tokio_stream::StreamExt;
use tonic::{Request, Response, Status, Streaming};

/// `SubmissionService`.
#[derive(Clone)]
pub struct Submissions(pub Service);

/// The header of a Submit stream: its first message.
async fn first_header(
    stream: &mut Streaming<pb::SubmitRequest>,
) -> Result<pb::SubmissionHeader, Status> {
    match stream.next().await {
        Some(Ok(pb::SubmitRequest {
            kind: Some(pb::submit_request::Kind::Header(h)),
        })) => Ok(h),
        Some(Err(e)) => Err(crate::grpc::metrics::undecodable_status(e)),
        _ => Err(Status::invalid_argument(
            "the first message of Submit is the header",
        )),
    }
}

/// The predictions of a Submit stream after its header. The body limit holds for the
/// stream's total, as for an HTTP body: refused as soon as it is passed, never buffered whole.
async fn read_predictions(
    stream: &mut Streaming<pb::SubmitRequest>,
    limit: usize,
) -> Result<Vec<crate::domain::Prediction>, Status> {
    let mut predictions = Vec::new();
    let mut received = 0usize;
    while let Some(message) = stream.next().await {
        match message.map_err(crate::grpc::metrics::undecodable_status)? {
            pb::SubmitRequest {
                kind: Some(pb::submit_request::Kind::Prediction(p)),
            } => {
                received = received.saturating_add(prost::Message::encoded_len(&p));
                if received > limit {
                    return Err(Status::resource_exhausted(format!(
                        "the submission's stream is over {} MiB (server.body_limit_mb)",
                        limit >> 20
                    )));
                }
                predictions.push(prediction(p)?)
            }
            pb::SubmitRequest {
                kind: Some(pb::submit_request::Kind::Header(_)),
            } => return Err(Status::invalid_argument("Submit takes one header, first")),
            pb::SubmitRequest { kind: None } => {}
        }
    }
    Ok(predictions)
}

/// A stored submission's reply as a message.
fn submit_response(reply: crate::service::SubmitReply) -> pb::SubmitResponse {
    let crate::service::SubmitReply {
        id,
        row,
        fingerprint,
        rank,
        page,
        quota,
    } = reply;
    pb::SubmitResponse {
        row: Some(row_message(&row)),
        id,
        fingerprint,
        rank,
        page,
        quota: Some(quota_message(quota)),
    }
}

#[tonic::async_trait]
impl pb::submission_service_server::SubmissionService for Submissions {
    async fn submit(
        &self,
        request: Request<Streaming<pb::SubmitRequest>>,
    ) -> Result<Response<pb::SubmitResponse>, Status> {
        let team = self
            .0
            .authenticate(bearer(&request)?.as_deref())
            .await
            .map_err(status)?;
        let mut stream = request.into_inner();
        let pb::SubmissionHeader {
            benchmark,
            split,
            model,
            coord_mode: mode,
            public,
            idempotency_key,
            version,
        } = first_header(&mut stream).await?;
        // The benchmark is checked before any prediction is read, as it always was.
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let limit = (self.0.server().body_limit_mb as usize).saturating_mul(1 << 20);
        let predictions = read_predictions(&mut stream, limit).await?;
        let request = SubmitRequest {
            split: parse("split", &split)?,
            model: model.map(model_info).unwrap_or_default(),
            coord_mode: coord_mode(&mode)?,
            public,
            predictions: crate::submission::Records::from_predictions(predictions, "predictions"),
        };
        let submitted = self
            .0
            .submit(&team, &benchmark, request, idempotency_key.as_deref())
            .await
            .map_err(status)?;
        // A retried key is told as over HTTP (`idempotent-replayed: true`), in the metadata.
        let (reply, replayed) = match submitted {
            Submitted::Created(r) => (r, false),
            Submitted::Replayed(r) => (r, true),
        };
        let mut response = Response::new(submit_response(reply));
        if replayed {
            response.metadata_mut().insert(
                "idempotent-replayed",
                tonic::metadata::MetadataValue::from_static("true"),
            );
        }
        Ok(response)
    }

    async fn get_team(
        &self,
        request: Request<pb::GetTeamRequest>,
    ) -> Result<Response<pb::Team>, Status> {
        let team = self
            .0
            .authenticate(bearer(&request)?.as_deref())
            .await
            .map_err(status)?;
        let pb::GetTeamRequest {} = request.into_inner();
        let crate::service::TeamView {
            team,
            created_at,
            quotas,
            phases,
        } = self.0.team_view(&team).await.map_err(status)?;
        Ok(Response::new(pb::Team {
            team,
            created_at,
            quotas: quotas.into_iter().map(quota_message).collect(),
            phases: phases.into_iter().map(team_phase_message).collect(),
        }))
    }

    async fn list_submissions(
        &self,
        request: Request<pb::ListSubmissionsRequest>,
    ) -> Result<Response<pb::ListSubmissionsResponse>, Status> {
        let team = self
            .0
            .authenticate(bearer(&request)?.as_deref())
            .await
            .map_err(status)?;
        let pb::ListSubmissionsRequest { cursor, limit } = request.into_inner();
        let crate::service::SubmissionsPage {
            submissions,
            next_cursor,
        } = self
            .0
            .team_submissions(&team, cursor.as_deref(), limit)
            .await
            .map_err(status)?;
        Ok(Response::new(pb::ListSubmissionsResponse {
            submissions: submissions.into_iter().map(submission_message).collect(),
            next_cursor,
        }))
    }

    async fn get_submission(
        &self,
        request: Request<pb::GetSubmissionRequest>,
    ) -> Result<Response<pb::Submission>, Status> {
        let caller = match bearer(&request)? {
            Some(t) => Some(self.0.authenticate(Some(&t)).await.map_err(status)?),
            None => None,
        };
        let pb::GetSubmissionRequest { id } = request.into_inner();
        let view = self
            .0
            .submission(&id, caller.as_ref())
            .await
            .map_err(status)?;
        Ok(Response::new(submission_message(view)))
    }
}

/// A submission as gRPC carries it.
fn submission_message(view: crate::service::SubmissionView) -> pb::Submission {
    let crate::service::SubmissionView {
        id,
        benchmark,
        version,
        team,
        split,
        model,
        coord_mode,
        public,
        baseline,
        created_at,
        metrics,
        fingerprint,
        row,
        phase,
        selected_final,
        items,
    } = view;
    let records = items.unwrap_or_default();
    pb::Submission {
        id,
        benchmark,
        version,
        team,
        split: split.to_string(),
        model: Some(model_message(&model)),
        coord_mode: coord_mode.to_string(),
        public,
        baseline,
        created_at,
        metrics,
        fingerprint,
        row: Some(row_message(&row)),
        items: records
            .iter()
            .map(|r| item_score_message(&r.score))
            .collect(),
        contexts: records.into_iter().map(item_context_message).collect(),
        phase,
        r#final: selected_final,
    }
}

fn team_phase_message(p: crate::service::TeamPhase) -> pb::TeamPhase {
    let crate::service::TeamPhase {
        phase,
        quota,
        finals_selected,
    } = p;
    pb::TeamPhase {
        phase: Some(phase_message(phase)),
        quota: Some(quota_message(quota)),
        finals_selected,
    }
}

/// A phase as gRPC carries it.
pub(crate) fn phase_message(p: crate::service::PhaseView) -> pb::Phase {
    let crate::service::PhaseView {
        benchmark,
        version,
        name,
        opens_at,
        closes_at,
        state,
        part,
        private_fraction,
        board_shown,
        eval_per_day,
        eval_total,
        ladder_step,
        finals,
        revealed,
    } = p;
    let state = match state {
        crate::service::PhaseState::Upcoming => "upcoming",
        crate::service::PhaseState::Open => "open",
        crate::service::PhaseState::Closed => "closed",
    };
    pb::Phase {
        benchmark,
        version,
        name,
        opens_at,
        closes_at,
        state: state.into(),
        part: part.as_str().into(),
        private_fraction,
        board_shown,
        eval_per_day,
        eval_total,
        ladder_step,
        finals,
        revealed,
    }
}

fn quota_message(q: crate::service::SplitQuota) -> pb::SplitQuota {
    let crate::service::SplitQuota {
        split,
        used_today,
        used_total,
        per_day,
        total,
        left_today,
        left_total,
        resets_at,
    } = q;
    pb::SplitQuota {
        split: split.to_string(),
        used_today,
        used_total,
        per_day,
        total,
        left_today,
        left_total,
        resets_at,
    }
}

fn item_context_message(r: crate::domain::ItemRecord) -> pb::ItemContext {
    let crate::domain::ItemRecord {
        score,
        setting,
        category,
        template,
        domain,
        horizon,
        missing,
        extracted,
        reference_answer,
        reason,
    } = r;
    pb::ItemContext {
        item: score.item,
        setting: setting.to_string(),
        category: category.to_string(),
        template,
        domain: domain.to_string(),
        horizon: horizon.to_string(),
        missing,
        extracted_json: extracted.map(|v| v.to_string()),
        reference_answer_json: reference_answer.to_string(),
        reason,
    }
}
