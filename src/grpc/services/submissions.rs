//! `SubmissionService`: a client-streamed submission, and reading one.

use super::convert::{
    benchmark_ref, coord_mode, item_score_message, model_info, model_message, parse,
    prediction_record, row_message,
};
use super::status::{bearer, status};
use crate::grpc::pb;
use crate::service::{Service, SubmitRequest, Submitted};
use tokio_stream::StreamExt;
use tonic::{Request, Response, Status, Streaming};

/// `SubmissionService`.
#[derive(Clone)]
pub struct Submissions(pub Service);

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
        let header = match stream.next().await {
            Some(Ok(pb::SubmitRequest {
                kind: Some(pb::submit_request::Kind::Header(h)),
            })) => h,
            Some(Err(e)) => return Err(crate::grpc::metrics::undecodable_status(e)),
            _ => {
                return Err(Status::invalid_argument(
                    "the first message of Submit is the header",
                ));
            }
        };
        let pb::SubmissionHeader {
            benchmark,
            split,
            model,
            coord_mode: mode,
            public,
            idempotency_key,
            version,
        } = header;
        let benchmark = benchmark_ref(&benchmark, version.as_deref())?;
        let mut predictions = Vec::new();
        // The body limit holds for the stream's total, as for an HTTP body: refused as soon as
        // it is passed, never buffered whole.
        let limit = (self.0.config().server.body_limit_mb as usize).saturating_mul(1 << 20);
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
                    predictions.push(prediction_record(p)?)
                }
                pb::SubmitRequest {
                    kind: Some(pb::submit_request::Kind::Header(_)),
                } => return Err(Status::invalid_argument("Submit takes one header, first")),
                pb::SubmitRequest { kind: None } => {}
            }
        }
        let request = SubmitRequest {
            split: parse("split", &split)?,
            model: model.map(model_info).unwrap_or_default(),
            coord_mode: coord_mode(&mode)?,
            public,
            predictions,
        };
        let reply = match self
            .0
            .submit(&team, &benchmark, request, idempotency_key.as_deref())
            .await
            .map_err(status)?
        {
            Submitted::Created(r) | Submitted::Replayed(r) => r,
        };
        Ok(Response::new(pb::SubmitResponse {
            row: Some(row_message(&reply.row)),
            id: reply.id,
            fingerprint: reply.fingerprint,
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
            items,
        } = view;
        Ok(Response::new(pb::Submission {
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
            items: items
                .unwrap_or_default()
                .iter()
                .map(item_score_message)
                .collect(),
        }))
    }
}
