//! chronograph, the evaluation server of ChronoGraphBench: it holds the benchmark, hands out
//! items, takes answers and graph traces, scores them with the ChronoGraph metrics and ranks
//! them. Arrows run one way: the command line → bundles and submissions → metrics → domain.

/// Benchmark bundles: reading folders and archives, validating every record.
pub mod bundle;
/// The command line: clap arguments and the commands that need no server.
pub mod cli;
/// Configuration: `config.toml` and `CHRONOGRAPH__…` environment overrides.
pub mod config;
/// The built-in demo benchmark: generated ChronoGraphs, the template question engine, frames.
pub mod demo;
/// The benchmark's own types: vocabularies, traces, items, predictions, scores.
pub mod domain;
/// The one error type of the use cases, mapped by each transport.
pub mod error;
/// The gRPC transport: the same use cases over tonic.
pub mod grpc;
/// The HTTP transport: routes, extractors, error mapping.
pub mod http;
/// The metric suite `chronograph-v1`, pure functions, one module per section of the spec.
pub mod metrics;
/// The evaluation protocol: prompt templates in three styles and the media of each item.
pub mod protocol;
/// Leaderboard rows rendered for people, in the paper's Table 1 layout.
pub mod report;
/// Running the server: listeners and shutdown signal as arguments, logging.
pub mod server;
/// The use cases both transports and the command line call.
pub mod service;
/// The SQLite store: benchmarks, items, teams, submissions, scores.
pub mod store;
/// Predictions files read into records and checked against a split.
pub mod submission;
/// The server's Prometheus metrics.
pub mod telemetry;
