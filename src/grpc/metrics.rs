//! A tower layer that counts every gRPC call in the service's telemetry: by method and status
//! code (`chronograph_grpc_requests_total`) and its latency until the response headers
//! (`chronograph_grpc_request_duration_seconds`). A failed call's code is in its headers
//! (tonic answers errors trailers-only); a call whose headers carry none counts as `OK`.
//! It also turns tonic's answer to a request body that is not valid protobuf (or not UTF-8),
//! `INTERNAL "failed to decode Protobuf message"`, into `INVALID_ARGUMENT`: the client sent
//! it, and `INTERNAL` is what operators are told to alert on.

use crate::service::Service as AppService;
use crate::telemetry::{GrpcLabels, GrpcMethodLabels};
use axum::http::{Request, Response};
use std::future::Future;
use std::pin::Pin;
use std::task::{Context, Poll};
use std::time::Instant;

/// Wraps the gRPC services so that each call is counted.
#[derive(Clone)]
pub struct MetricsLayer(pub AppService);

impl<S> tower::Layer<S> for MetricsLayer {
    type Service = Metered<S>;
    fn layer(&self, inner: S) -> Metered<S> {
        Metered {
            inner,
            app: self.0.clone(),
        }
    }
}

#[derive(Clone)]
pub struct Metered<S> {
    inner: S,
    app: AppService,
}

/// Every method this server serves; a label takes one of these or `other`, so that clients
/// cannot add series by calling made-up paths.
const METHODS: [&str; 13] = [
    "/chronograph.v1.BenchmarkService/ListBenchmarks",
    "/chronograph.v1.BenchmarkService/ListItems",
    "/chronograph.v1.BenchmarkService/GetItem",
    "/chronograph.v1.SubmissionService/Submit",
    "/chronograph.v1.SubmissionService/GetSubmission",
    "/chronograph.v1.LeaderboardService/GetLeaderboard",
    "/chronograph.v1.RewardService/Score",
    "/chronograph.v1.RewardService/ScoreStream",
    "/grpc.health.v1.Health/Check",
    "/grpc.health.v1.Health/Watch",
    "/grpc.reflection.v1.ServerReflection/ServerReflectionInfo",
    "/grpc.reflection.v1alpha.ServerReflection/ServerReflectionInfo",
    "other",
];

fn known_method(path: &str) -> &'static str {
    METHODS
        .iter()
        .find(|m| **m == path)
        .copied()
        .unwrap_or("other")
}

/// The name of a gRPC status code, as `grpc-status` carries it.
fn code_name(code: &str) -> &'static str {
    match code.parse::<i32>().map(tonic::Code::from) {
        Ok(tonic::Code::Ok) => "OK",
        Ok(tonic::Code::Cancelled) => "CANCELLED",
        Ok(tonic::Code::Unknown) | Err(_) => "UNKNOWN",
        Ok(tonic::Code::InvalidArgument) => "INVALID_ARGUMENT",
        Ok(tonic::Code::DeadlineExceeded) => "DEADLINE_EXCEEDED",
        Ok(tonic::Code::NotFound) => "NOT_FOUND",
        Ok(tonic::Code::AlreadyExists) => "ALREADY_EXISTS",
        Ok(tonic::Code::PermissionDenied) => "PERMISSION_DENIED",
        Ok(tonic::Code::ResourceExhausted) => "RESOURCE_EXHAUSTED",
        Ok(tonic::Code::FailedPrecondition) => "FAILED_PRECONDITION",
        Ok(tonic::Code::Aborted) => "ABORTED",
        Ok(tonic::Code::OutOfRange) => "OUT_OF_RANGE",
        Ok(tonic::Code::Unimplemented) => "UNIMPLEMENTED",
        Ok(tonic::Code::Internal) => "INTERNAL",
        Ok(tonic::Code::Unavailable) => "UNAVAILABLE",
        Ok(tonic::Code::DataLoss) => "DATA_LOSS",
        Ok(tonic::Code::Unauthenticated) => "UNAUTHENTICATED",
    }
}

impl<S, ReqBody, ResBody> tower::Service<Request<ReqBody>> for Metered<S>
where
    S: tower::Service<Request<ReqBody>, Response = Response<ResBody>>,
    S::Future: Send + 'static,
    S::Error: 'static,
{
    type Response = S::Response;
    type Error = S::Error;
    type Future = Pin<Box<dyn Future<Output = Result<S::Response, S::Error>> + Send>>;

    fn poll_ready(&mut self, cx: &mut Context<'_>) -> Poll<Result<(), S::Error>> {
        self.inner.poll_ready(cx)
    }

    fn call(&mut self, request: Request<ReqBody>) -> Self::Future {
        let method = known_method(request.uri().path()).to_owned();
        let app = self.app.clone();
        let start = Instant::now();
        let response = self.inner.call(request);
        Box::pin(async move {
            let mut result = response.await;
            if let Ok(r) = &mut result {
                undecodable_is_invalid_argument(r.headers_mut());
            }
            let code = match &result {
                Ok(r) => r
                    .headers()
                    .get("grpc-status")
                    .and_then(|v| v.to_str().ok())
                    .map_or("OK", code_name),
                Err(_) => "UNKNOWN",
            };
            let t = app.telemetry();
            t.grpc_latency
                .get_or_create(&GrpcMethodLabels {
                    method: method.clone(),
                })
                .observe(start.elapsed().as_secs_f64());
            t.grpc_requests
                .get_or_create(&GrpcLabels {
                    method,
                    code: code.to_owned(),
                })
                .inc();
            result
        })
    }
}

/// A trailers-only `INTERNAL` that tonic's codec gave for a request it could not decode becomes
/// `INVALID_ARGUMENT`, with its message.
pub fn undecodable_is_invalid_argument(headers: &mut axum::http::HeaderMap) {
    let undecodable = headers.get("grpc-status").is_some_and(|v| v == "13")
        && headers
            .get("grpc-message")
            .and_then(|v| v.to_str().ok())
            .is_some_and(|m| m.starts_with(DECODE_FAILED) || m.starts_with(DECODE_FAILED_ENCODED));
    if undecodable {
        headers.insert("grpc-status", axum::http::HeaderValue::from_static("3"));
    }
}

/// How prost's decode error starts, as tonic writes it into `grpc-message` (percent-encoded).
const DECODE_FAILED: &str = "failed to decode Protobuf message";
const DECODE_FAILED_ENCODED: &str = "failed%20to%20decode%20Protobuf%20message";

/// The same for a status a handler got from its request stream (a streaming call).
pub fn undecodable_status(s: tonic::Status) -> tonic::Status {
    if s.code() == tonic::Code::Internal && s.message().starts_with(DECODE_FAILED) {
        tonic::Status::invalid_argument(s.message().to_string())
    } else {
        s
    }
}
