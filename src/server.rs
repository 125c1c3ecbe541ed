//! Running the server: the listeners and the shutdown signal come in as arguments (so tests run
//! it on port 0 and stop it when they like); on shutdown it stops accepting and drains the
//! requests in flight, for at most `server.shutdown_grace_s`. Each listener holds at most
//! `server.max_connections` connections; an HTTP client has `server.header_timeout_s` to send
//! each request's headers (the HTTP port speaks HTTP/1.1 only, so that timeout covers every
//! connection on it), and a gRPC client as long to send the HTTP/2 preface, after which
//! HTTP/2 pings every 30 s close a connection whose peer has gone. TCP keep-alive is on for
//! both. Slow, idle and half-open clients cost a bounded number of file descriptors and
//! cannot keep the process from exiting (docs/security.md § Slow, idle and hostile
//! connections).

use crate::config::LogConfig;
use crate::service::Service;
use std::future::Future;
use std::pin::Pin;
use std::sync::Arc;
use std::task::{Context, Poll};
use std::time::Duration;
use tokio::io::{AsyncRead, AsyncWrite, ReadBuf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{OwnedSemaphorePermit, Semaphore};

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
    let limits = Limits::of(service.server());
    let grpc_router = crate::grpc::router(service.clone())
        .await
        .map_err(std::io::Error::other)?;
    let grpc_signal = signal();
    let incoming = limited_incoming(grpc, limits, signal());
    let mut grpc_task = tokio::spawn(async move {
        grpc_router
            .serve_with_incoming_shutdown(incoming, grpc_signal)
            .await
    });
    let app = crate::http::router(service);
    serve_http(http, app, limits, signal()).await;
    // gRPC drains beside HTTP, from the same signal and within the same grace.
    match tokio::time::timeout(limits.shutdown_grace, &mut grpc_task).await {
        Ok(joined) => joined
            .map_err(std::io::Error::other)?
            .map_err(std::io::Error::other),
        Err(_) => {
            grpc_task.abort();
            tracing::warn!(
                "shutdown: gRPC connections still open after the grace period are closed"
            );
            Ok(())
        }
    }
}

/// What `[server]` bounds a connection by.
#[derive(Clone, Copy)]
struct Limits {
    header_timeout: Duration,
    max_connections: usize,
    shutdown_grace: Duration,
}

impl Limits {
    fn of(server: &crate::service::ServerConfig) -> Limits {
        Limits {
            header_timeout: Duration::from_secs(server.header_timeout_s),
            max_connections: server.max_connections,
            shutdown_grace: Duration::from_secs(server.shutdown_grace_s),
        }
    }
}

/// The HTTP accept loop: a connection waits for a permit (at most `max_connections` are
/// open), has `header_timeout` to send each request's headers (which closes idle kept-alive
/// connections too), and on shutdown is asked to finish; what has not finished after
/// `shutdown_grace` is dropped, so a client that never completes its request cannot hold the
/// process. (The body deadline and minimum rate are the router's: `http::body_deadline`.)
///
/// HTTP/1.1 only: the header timeout is an HTTP/1 setting, and an HTTP/2 connection (prior
/// knowledge, cleartext) that answers pings held its slot for as long as it liked. Browsers
/// speak HTTP/2 only over TLS, which a proxy in front terminates; gRPC has its own port.
async fn serve_http(
    listener: TcpListener,
    app: axum::Router,
    limits: Limits,
    shutdown: impl Future<Output = ()>,
) {
    use hyper_util::rt::{TokioExecutor, TokioIo, TokioTimer};
    let permits = Arc::new(Semaphore::new(limits.max_connections));
    let graceful = hyper_util::server::graceful::GracefulShutdown::new();
    let mut builder =
        hyper_util::server::conn::auto::Builder::new(TokioExecutor::new()).http1_only();
    builder
        .http1()
        .timer(TokioTimer::new())
        .header_read_timeout(limits.header_timeout);
    tokio::pin!(shutdown);
    while let Some((tcp, permit)) = accept_within(&listener, &permits, &mut shutdown, "HTTP").await
    {
        // Small replies must not wait for Nagle's algorithm and the peer's delayed ACK.
        let _ = tcp.set_nodelay(true);
        keep_alive(&tcp);
        let service = hyper_util::service::TowerToHyperService::new(app.clone());
        let connection = builder
            .serve_connection(TokioIo::new(tcp), service)
            .into_owned();
        let connection = graceful.watch(connection);
        tokio::spawn(async move {
            let _ = connection.await;
            drop(permit);
        });
    }
    drop(listener);
    tokio::select! {
        () = graceful.shutdown() => {}
        () = tokio::time::sleep(limits.shutdown_grace) => {
            tracing::warn!(
                seconds = limits.shutdown_grace.as_secs(),
                "shutdown: connections still open after the grace period are closed"
            );
        }
    }
}

/// gRPC connections, at most `max_connections` open at once: each holds a permit until it
/// closes, and the stream ends at shutdown. A connection is handed to tonic only once it has
/// sent the HTTP/2 preface, within `header_timeout`: sockets that never send a byte held their
/// permits for good, and a few of them locked every trainer out. TCP_NODELAY is set on each (a
/// 64-rollout reward reply must not wait ~40 ms for a delayed ACK), and TCP keep-alive.
fn limited_incoming(
    listener: TcpListener,
    limits: Limits,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> tokio_stream::wrappers::ReceiverStream<std::io::Result<Limited>> {
    let (tx, rx) = tokio::sync::mpsc::channel(16);
    let permits = Arc::new(Semaphore::new(limits.max_connections));
    tokio::spawn(async move {
        tokio::pin!(shutdown);
        while let Some((mut tcp, permit)) =
            accept_within(&listener, &permits, &mut shutdown, "gRPC").await
        {
            let _ = tcp.set_nodelay(true);
            keep_alive(&tcp);
            let tx = tx.clone();
            tokio::spawn(async move {
                use tokio::io::AsyncReadExt;
                let mut preface = [0u8; HTTP2_PREFACE.len()];
                let read =
                    tokio::time::timeout(limits.header_timeout, tcp.read_exact(&mut preface));
                match read.await {
                    Ok(Ok(_)) if preface == *HTTP2_PREFACE => {}
                    Ok(Ok(_)) => {
                        tracing::debug!("gRPC: a connection that is not HTTP/2 is closed");
                        return;
                    }
                    Ok(Err(_)) => return,
                    Err(_) => {
                        tracing::debug!(
                            seconds = limits.header_timeout.as_secs(),
                            "gRPC: a connection that sent no HTTP/2 preface in time is closed"
                        );
                        return;
                    }
                }
                let limited = Limited {
                    tcp,
                    pending: bytes::Bytes::copy_from_slice(&preface),
                    _permit: permit,
                };
                let _ = tx.send(Ok(limited)).await;
            });
        }
    });
    tokio_stream::wrappers::ReceiverStream::new(rx)
}

/// What every HTTP/2 connection opens with (RFC 9113 § 3.4).
const HTTP2_PREFACE: &[u8; 24] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";

/// TCP keep-alive on an accepted connection: a peer that vanished without a FIN (a trainer
/// node that lost power, a NAT that dropped the mapping) is found within about two minutes
/// (60 s idle, then 4 probes 15 s apart) instead of the kernel's two hours.
fn keep_alive(tcp: &TcpStream) {
    let probe = socket2::TcpKeepalive::new()
        .with_time(Duration::from_secs(60))
        .with_interval(Duration::from_secs(15))
        .with_retries(4);
    if let Err(e) = socket2::SockRef::from(tcp).set_tcp_keepalive(&probe) {
        tracing::debug!(error = %e, "TCP keep-alive could not be set");
    }
}

/// The next connection on `listener` once a permit is free, with its permit; `None` at
/// shutdown. A failed accept (out of file descriptors, mostly) is logged and retried after a
/// pause instead of spinning.
async fn accept_within<F: Future<Output = ()>>(
    listener: &TcpListener,
    permits: &Arc<Semaphore>,
    shutdown: &mut Pin<&mut F>,
    what: &str,
) -> Option<(TcpStream, OwnedSemaphorePermit)> {
    let permit = tokio::select! {
        permit = permits.clone().acquire_owned() => permit.ok()?,
        () = shutdown.as_mut() => return None,
    };
    loop {
        tokio::select! {
            accepted = listener.accept() => match accepted {
                Ok((tcp, _)) => return Some((tcp, permit)),
                Err(e) => {
                    tracing::warn!(error = %e, listener = what, "accepting a connection failed");
                    tokio::time::sleep(Duration::from_millis(50)).await;
                }
            },
            () = shutdown.as_mut() => return None,
        }
    }
}

/// A gRPC connection and the permit it holds while open; the preface it was checked for is
/// read back first.
struct Limited {
    tcp: TcpStream,
    pending: bytes::Bytes,
    _permit: OwnedSemaphorePermit,
}

impl AsyncRead for Limited {
    fn poll_read(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &mut ReadBuf<'_>,
    ) -> Poll<std::io::Result<()>> {
        let this = self.get_mut();
        if !this.pending.is_empty() {
            let n = buf.remaining().min(this.pending.len());
            buf.put_slice(&this.pending.split_to(n));
            return Poll::Ready(Ok(()));
        }
        Pin::new(&mut this.tcp).poll_read(cx, buf)
    }
}

impl AsyncWrite for Limited {
    fn poll_write(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        buf: &[u8],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.get_mut().tcp).poll_write(cx, buf)
    }

    fn poll_write_vectored(
        self: Pin<&mut Self>,
        cx: &mut Context<'_>,
        bufs: &[std::io::IoSlice<'_>],
    ) -> Poll<std::io::Result<usize>> {
        Pin::new(&mut self.get_mut().tcp).poll_write_vectored(cx, bufs)
    }

    fn is_write_vectored(&self) -> bool {
        self.tcp.is_write_vectored()
    }

    fn poll_flush(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.get_mut().tcp).poll_flush(cx)
    }

    fn poll_shutdown(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<std::io::Result<()>> {
        Pin::new(&mut self.get_mut().tcp).poll_shutdown(cx)
    }
}

impl tonic::transport::server::Connected for Limited {
    type ConnectInfo = tonic::transport::server::TcpConnectInfo;

    fn connect_info(&self) -> Self::ConnectInfo {
        self.tcp.connect_info()
    }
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
