//! Running the server: the listeners and the shutdown signal come in as arguments (so tests run
//! it on port 0 and stop it when they like); on shutdown it stops accepting and drains the
//! requests in flight.

use crate::config::LogConfig;
use crate::service::Service;
use std::future::Future;
use tokio::net::TcpListener;

/// Serves HTTP on `http` and gRPC on `grpc` until `shutdown` completes, then drains the
/// requests in flight on both.
pub async fn run(
    http: TcpListener,
    grpc: TcpListener,
    service: Service,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    let (stop, stopped) = tokio::sync::watch::channel(false);
    tokio::spawn(async move {
        shutdown.await;
        let _ = stop.send(true);
    });
    let signal = move || {
        let mut stopped = stopped.clone();
        async move {
            let _ = stopped.wait_for(|s| *s).await;
        }
    };
    let grpc_router = crate::grpc::router(service.clone())
        .await
        .map_err(std::io::Error::other)?;
    let grpc_signal = signal();
    // TCP_NODELAY on every connection: small replies (a 64-rollout reward) must not wait
    // for Nagle's algorithm and the peer's delayed ACK (~40 ms).
    let incoming = tokio_stream::StreamExt::map(
        tokio_stream::wrappers::TcpListenerStream::new(grpc),
        |stream| {
            stream.and_then(|s| {
                s.set_nodelay(true)?;
                Ok(s)
            })
        },
    );
    let grpc_task = tokio::spawn(async move {
        grpc_router
            .serve_with_incoming_shutdown(incoming, grpc_signal)
            .await
    });
    let app = crate::http::router(service);
    let http = axum::serve::ListenerExt::tap_io(http, |tcp| {
        let _ = tcp.set_nodelay(true);
    });
    axum::serve(http, app)
        .with_graceful_shutdown(signal())
        .await?;
    grpc_task
        .await
        .map_err(std::io::Error::other)?
        .map_err(std::io::Error::other)
}

/// Completes on SIGINT (Ctrl-C) or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {}
        () = terminate => {}
    }
    tracing::info!("shutting down: draining requests in flight");
}

/// Sets up logging as `[log]` says: `pretty` for people, `json` for machines.
pub fn init_tracing(log: &LogConfig) {
    use tracing_subscriber::EnvFilter;
    let filter = EnvFilter::try_new(&log.level).unwrap_or_else(|_| EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = if log.format == "json" {
        builder.json().try_init()
    } else {
        builder.try_init()
    };
}
