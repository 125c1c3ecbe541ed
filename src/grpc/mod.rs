//! The gRPC transport (tonic), package `chronograph.v1`: the same use cases as HTTP, through
//! the same `Service`. Errors map to status codes by an exhaustive match; conversions
//! destructure messages without `..`, so a new field breaks the build until it is handled.

pub mod pb {
    //! The generated messages and services.
    #![allow(clippy::all, clippy::pedantic, missing_docs)]
    tonic::include_proto!("chronograph.v1");
}

/// The encoded descriptor set, for server reflection.
pub const DESCRIPTOR_SET: &[u8] =
    include_bytes!(concat!(env!("OUT_DIR"), "/chronograph_descriptor.bin"));

pub mod metrics;
pub mod services;

use crate::service::Service;
use tonic::transport::server::Router;
use tower::layer::util::{Identity, Stack};

/// What the panic layer answers with.
pub type PanicResponse =
    fn(Box<dyn std::any::Any + Send + 'static>) -> axum::http::Response<tonic::body::Body>;

/// The layers every gRPC service sits behind: the metrics layer outside (so a panic's
/// `INTERNAL` is counted), the panic layer inside it.
pub type GrpcLayers = Stack<
    tower_http::catch_panic::CatchPanicLayer<PanicResponse>,
    Stack<metrics::MetricsLayer, Identity>,
>;

/// The gRPC router: every service behind [`GrpcLayers`].
pub type GrpcRouter = Router<GrpcLayers>;

/// A server builder with the connection settings and the layers every gRPC service gets.
pub fn server(service: &Service) -> tonic::transport::Server<GrpcLayers> {
    tonic::transport::Server::builder()
        // A ping every 30 s, and a connection whose peer does not answer within 10 s is
        // closed: a trainer node that vanished frees its slot (docs/grpc.md § Connections).
        .http2_keepalive_interval(Some(std::time::Duration::from_secs(30)))
        .http2_keepalive_timeout(Some(std::time::Duration::from_secs(10)))
        .layer(metrics::MetricsLayer(service.clone()))
        .layer(tower_http::catch_panic::CatchPanicLayer::custom(
            metrics::panic_response as PanicResponse,
        ))
}

/// Every gRPC service over one shared `Service`, with `grpc.health.v1` and server reflection.
pub async fn router(
    service: Service,
) -> Result<GrpcRouter, Box<dyn std::error::Error + Send + Sync>> {
    let (health, health_service) = tonic_health::server::health_reporter();
    health
        .set_serving::<pb::reward_service_server::RewardServiceServer<services::Rewards>>()
        .await;
    health
        .set_serving::<pb::benchmark_service_server::BenchmarkServiceServer<services::Benchmarks>>()
        .await;
    health
        .set_serving::<pb::submission_service_server::SubmissionServiceServer<services::Submissions>>()
        .await;
    health
        .set_serving::<pb::leaderboard_service_server::LeaderboardServiceServer<services::Leaderboards>>()
        .await;
    // Both reflection versions: grpcurl speaks v1, many clients (grpcio-reflection) v1alpha.
    let reflection = || {
        tonic_reflection::server::Builder::configure()
            .register_encoded_file_descriptor_set(DESCRIPTOR_SET)
            .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
    };
    let reflection_v1 = reflection().build_v1()?;
    let reflection_v1alpha = reflection().build_v1alpha()?;
    let limit = (service.server().body_limit_mb as usize).saturating_mul(1 << 20);
    Ok(server(&service)
        .add_service(health_service)
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(
            pb::benchmark_service_server::BenchmarkServiceServer::new(services::Benchmarks(
                service.clone(),
            ))
            .max_decoding_message_size(limit),
        )
        .add_service(
            pb::submission_service_server::SubmissionServiceServer::new(services::Submissions(
                service.clone(),
            ))
            .max_decoding_message_size(limit),
        )
        .add_service(
            pb::leaderboard_service_server::LeaderboardServiceServer::new(services::Leaderboards(
                service.clone(),
            )),
        )
        .add_service(
            pb::reward_service_server::RewardServiceServer::new(services::Rewards(service))
                .max_decoding_message_size(limit),
        ))
}

#[cfg(test)]
mod tests {
    //! The panic layer of [`server`], over a real socket with a real tonic client.

    use super::*;

    /// A service whose every call panics, as a bug in a handler would.
    #[derive(Clone)]
    struct Panics;

    impl tonic::server::NamedService for Panics {
        const NAME: &'static str = "test.Panics";
    }

    impl tower::Service<axum::http::Request<tonic::body::Body>> for Panics {
        type Response = axum::http::Response<tonic::body::Body>;
        type Error = std::convert::Infallible;
        type Future = std::future::Ready<Result<Self::Response, Self::Error>>;

        fn poll_ready(
            &mut self,
            _: &mut std::task::Context<'_>,
        ) -> std::task::Poll<Result<(), Self::Error>> {
            std::task::Poll::Ready(Ok(()))
        }

        fn call(&mut self, _: axum::http::Request<tonic::body::Body>) -> Self::Future {
            panic!("a bug in a handler");
        }
    }

    #[tokio::test]
    async fn a_panicking_handler_answers_internal_and_the_server_lives_on() {
        let dir = tempfile::tempdir().unwrap();
        let location = crate::store::Location::Sqlite(dir.path().join("t.db"));
        let store = crate::store::Store::connect(&location).await.unwrap();
        let service = Service::new(store, crate::config::Config::default());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let addr = listener.local_addr().unwrap();
        let router = server(&service).add_service(Panics);
        tokio::spawn(
            router.serve_with_incoming(tokio_stream::wrappers::TcpListenerStream::new(listener)),
        );
        let channel = tonic::transport::Channel::from_shared(format!("http://{addr}"))
            .unwrap()
            .connect()
            .await
            .unwrap();
        for _ in 0..2 {
            let mut grpc = tonic::client::Grpc::new(channel.clone());
            grpc.ready().await.unwrap();
            let codec = tonic_prost::ProstCodec::<pb::Interval, pb::Interval>::default();
            let status = grpc
                .unary(
                    tonic::Request::new(pb::Interval {
                        low: 0.0,
                        high: 1.0,
                    }),
                    "/test.Panics/Boom".parse().unwrap(),
                    codec,
                )
                .await
                .unwrap_err();
            assert_eq!(status.code(), tonic::Code::Internal, "{status:?}");
            assert_eq!(status.message(), "internal error");
        }
        let counted = service.telemetry().render();
        assert!(
            counted.contains("code=\"INTERNAL\""),
            "the panic was not counted: {counted}"
        );
    }
}
