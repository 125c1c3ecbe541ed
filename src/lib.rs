//! chronograph, the evaluation server of ChronoGraphBench: it holds the benchmark, hands out
//! items, takes answers and graph traces, scores them with the ChronoGraph metrics and ranks
//! them. This crate is the server and the binary: the store, the use cases, the two
//! transports, telemetry and the command line. What a benchmark is and how it is scored lives
//! in `chronograph-core`, the demo generator in `chronograph-demo` (docs/architecture.md).
//! Arrows run one way: cli and server → http and grpc → service → store → error → core.

// No function of the product over 80 lines (clippy.toml; issue 30): `-D warnings` in CI makes
// this an error. Tests are exempt: a test reads best as one story.
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

// The core and the demo, under the names the server's modules use for them.
pub use chronograph_core::{bundle, domain, json, metrics, protocol, submission};
pub use chronograph_demo as demo;

/// `eprintln!` that never panics: a command whose standard error is closed or full
/// (`2>/dev/full`) still finishes and exits with its own status, not 101 after the work.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($arg)*);
    }};
}

/// The application `serve` runs: built from the configuration, it owns the serve-lock, the
/// store, the listeners and the demo loader, and serves until stopped.
pub mod app;
/// The command line: clap arguments and every command (serving, importing, scoring, teams).
pub mod cli;
/// The HTTP client of a running server that `chronograph submit` uses.
pub mod client;
/// Configuration: `config.toml` and `CHRONOGRAPH__…` environment overrides.
pub mod config;
/// The one error type of the use cases, mapped by each transport.
pub mod error;
/// The gRPC transport: the same use cases over tonic.
pub mod grpc;
/// The HTTP transport: routes, extractors, error mapping.
pub mod http;
/// Leaderboard rows rendered for people, in the paper's Table 1 layout.
pub mod report;
/// Running the server: listeners and shutdown signal as arguments, logging.
pub mod server;
/// The use cases both transports and the command line call.
pub mod service;
/// The SQLite store: benchmarks, items, teams, submissions, scores.
pub mod store;
/// The server's Prometheus metrics.
pub mod telemetry;
