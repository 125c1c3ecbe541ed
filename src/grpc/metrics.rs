//! A tower layer that counts every gRPC call in the service's telemetry: by method and status
//! code (`chronograph_grpc_requests_total`) and its latency until the response headers
//! (`chronograph_grpc_request_duration_seconds`). A failed call's code is in its headers
//! (tonic answers errors trailers-only); a call whose headers carry none counts as `OK`.
//! It also turns tonic's answer to a request body that is not valid protobuf (or not UTF-8),
//! `INTERNAL "failed to decode Protobuf message"`, into `INVALID_ARGUMENT` (the client sent
//! it, and `INTERNAL` is what operators are told to alert on), and to a message over the size
//! limit, `OUT_OF_RANGE`, into `RESOURCE_EXHAUSTED`; and it holds the panic response of the
//! gRPC router's panic layer.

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

/// Every method this server serves, read from the descriptor sets of its services (its own,
/// health's and reflection's), so that the list cannot fall behind the services: a label takes
/// one of these or `other`, and clients cannot add series by calling made-up paths.
pub fn served_methods() -> &'static std::collections::BTreeSet<String> {
    use prost::Message;
    static METHODS: std::sync::LazyLock<std::collections::BTreeSet<String>> =
        std::sync::LazyLock::new(|| {
            let mut methods = std::collections::BTreeSet::new();
            for set in [
                super::DESCRIPTOR_SET,
                tonic_health::pb::FILE_DESCRIPTOR_SET,
                tonic_reflection::pb::v1::FILE_DESCRIPTOR_SET,
                tonic_reflection::pb::v1alpha::FILE_DESCRIPTOR_SET,
            ] {
                let files = prost_types::FileDescriptorSet::decode(set)
                    .expect("the descriptor sets are built with the binary");
                for file in files.file {
                    let package = file.package.unwrap_or_default();
                    for service in file.service {
                        let name = service.name.unwrap_or_default();
                        for method in service.method {
                            methods.insert(format!(
                                "/{package}.{name}/{}",
                                method.name.unwrap_or_default()
                            ));
                        }
                    }
                }
            }
            methods
        });
    &METHODS
}

fn known_method(path: &str) -> String {
    if served_methods().contains(path) {
        path.to_owned()
    } else {
        "other".to_owned()
    }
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
        let method = known_method(request.uri().path());
        let app = self.app.clone();
        let start = Instant::now();
        let response = self.inner.call(request);
        Box::pin(async move {
            let mut result = response.await;
            if let Ok(r) = &mut result {
                clients_fault(r.headers_mut());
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

/// The codes tonic's codec gives for a request the client got wrong, in gRPC's words: a body
/// that is not protobuf (`INTERNAL "failed to decode Protobuf message"`) is `INVALID_ARGUMENT`,
/// and a message over the size limit (`OUT_OF_RANGE "Error, decoded message length too
/// large"`) is `RESOURCE_EXHAUSTED`, the code gRPC clients know for it. Both are trailers-only
/// answers, so the code is in the headers.
pub fn clients_fault(headers: &mut axum::http::HeaderMap) {
    let message = headers
        .get("grpc-message")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    let starts = |m: &str| message.starts_with(m) || message.starts_with(&m.replace(' ', "%20"));
    let code = match headers.get("grpc-status").and_then(|v| v.to_str().ok()) {
        Some("13") if starts(DECODE_FAILED) => "3",
        Some("11") if starts(TOO_LARGE) => "8",
        _ => return,
    };
    headers.insert("grpc-status", axum::http::HeaderValue::from_static(code));
}

/// How prost's decode error starts, as tonic writes it into `grpc-message`.
const DECODE_FAILED: &str = "failed to decode Protobuf message";
/// How tonic's size-limit error starts.
const TOO_LARGE: &str = "Error, decoded message length too large";

/// The same for a status a handler got from its request stream (a streaming call).
pub fn undecodable_status(s: tonic::Status) -> tonic::Status {
    if s.code() == tonic::Code::Internal && s.message().starts_with(DECODE_FAILED) {
        tonic::Status::invalid_argument(s.message().to_string())
    } else if s.code() == tonic::Code::OutOfRange && s.message().starts_with(TOO_LARGE) {
        tonic::Status::resource_exhausted(s.message().to_string())
    } else {
        s
    }
}

/// A panic in a handler answers `INTERNAL` with a generic message (the cause goes to the log),
/// as HTTP's panic layer answers 500: the client is told nothing of the server's state, and the
/// call is counted.
pub fn panic_response(
    panic: Box<dyn std::any::Any + Send + 'static>,
) -> Response<tonic::body::Body> {
    let cause = panic
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| panic.downcast_ref::<&str>().copied())
        .unwrap_or("a panic without a message");
    tracing::error!(cause, "a gRPC handler panicked");
    tonic::Status::internal("internal error").into_http()
}
