//! `chronograph serve`: builds the application from the configuration, says where it listens,
//! and runs it until SIGINT or SIGTERM (`crate::app` owns the parts; this is the terminal's
//! side of it).

use super::Failure;
use crate::app::{AppError, Application};
use crate::config::Config;
use std::io::Write;

impl From<AppError> for Failure {
    fn from(e: AppError) -> Self {
        match e {
            AppError::Service(e) => Failure::from(e),
            AppError::Failed(message) => Failure::Failed(message),
        }
    }
}

pub(super) async fn serve(config: Config) -> Result<(), Failure> {
    let app = Application::build(config).await?;
    let (addr, grpc_addr) = (app.http_addr(), app.grpc_addr());
    tracing::info!(%addr, %grpc_addr, database = %app.database().shown(), "listening");
    // Scripts read these two lines for the addresses (port 0 picks free ones); a closed
    // standard output must not stop the server.
    {
        let mut out = std::io::stdout().lock();
        let _ = writeln!(out, "listening on http://{addr}");
        let _ = writeln!(out, "grpc on http://{grpc_addr}");
        let _ = out.flush();
    }
    app.run_until_stopped(crate::server::shutdown_signal())
        .await?;
    Ok(())
}
