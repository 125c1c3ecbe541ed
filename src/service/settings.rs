//! The configuration the service is given: the sections of `config.toml` that its use cases
//! and the transports it serves read, and nothing of the entry point's (the database's
//! location, logging). `crate::config::Config` embeds these sections under the same names and
//! converts into `ServiceConfig`, so the service never imports the entry point's config. The
//! façade's own sections are here; each component's section is in its module
//! (`components::{MediaConfig, QuotaConfig, RewardsConfig}`).

use super::components::{MediaConfig, QuotaConfig, RewardsConfig};
use crate::metrics::bootstrap::Bootstrap;
use crate::metrics::params::MetricParams;
use serde::{Deserialize, Serialize};

/// What `Service::new` splits among its components.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ServiceConfig {
    pub server: ServerConfig,
    pub media: MediaConfig,
    pub admin: AdminConfig,
    pub quotas: QuotaConfig,
    pub rewards: RewardsConfig,
    pub metrics: MetricParams,
    /// The leaderboard's confidence intervals (docs/metrics.md § Aggregation).
    pub leaderboard: Bootstrap,
    pub demo: DemoConfig,
}

/// The built-in demo benchmark that `serve` loads on an empty database.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DemoConfig {
    /// Load the demo benchmark and its baselines when the database holds no benchmark.
    pub load: bool,
    /// The generator's seed.
    pub seed: u64,
}

impl Default for DemoConfig {
    fn default() -> Self {
        DemoConfig {
            load: true,
            seed: crate::demo::DEFAULT_SEED,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServerConfig {
    /// HTTP listener: API, page, media, metrics.
    pub http_addr: String,
    /// gRPC listener.
    pub grpc_addr: String,
    /// Largest request body, in MiB.
    pub body_limit_mb: u64,
    /// A read-only replica (docs/operations.md): serves items, leaderboards, scores and rewards
    /// from its copy of the database, refuses every change (submissions, teams, imports) with
    /// 403 / PERMISSION_DENIED, and never loads the demo.
    pub read_only: bool,
    /// Seconds a client has to send a request's headers, on a new connection and between the
    /// requests of a kept-alive one (so it is the idle timeout too); then the connection closes.
    pub header_timeout_s: u64,
    /// Seconds a client has to send a whole request body, from its first byte (408 after).
    pub body_timeout_s: u64,
    /// The least rate a body must keep, in bytes per second, once its first
    /// `body_rate_grace_s` seconds are over (each `body_min_rate_bytes_s` bytes received earn
    /// one more second, as Apache's mod_reqtimeout `MinRate`); slower is a 408. 0: no minimum.
    pub body_min_rate_bytes_s: u64,
    pub body_rate_grace_s: u64,
    /// Open connections per listener (HTTP and gRPC each); past it, new ones wait in the
    /// kernel's backlog until one closes.
    pub max_connections: usize,
    /// Seconds shutdown waits for requests in flight before it closes what is left.
    pub shutdown_grace_s: u64,
}

impl Default for ServerConfig {
    fn default() -> Self {
        ServerConfig {
            http_addr: "127.0.0.1:8080".into(),
            grpc_addr: "127.0.0.1:50051".into(),
            body_limit_mb: 64,
            read_only: false,
            header_timeout_s: 15,
            body_timeout_s: 300,
            body_min_rate_bytes_s: 1024,
            body_rate_grace_s: 10,
            max_connections: 512,
            shutdown_grace_s: 30,
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdminConfig {
    /// Bearer token for `/api/v1/admin`; empty disables admin over HTTP.
    pub token: String,
}
