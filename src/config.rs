//! Configuration: `config.toml` (every setting, with its default) overridden by environment
//! variables `CHRONOGRAPH__SECTION__KEY`. Every command reads the same file.

use crate::metrics::bootstrap::Bootstrap;
use crate::metrics::params::MetricParams;
use figment::Figment;
use figment::providers::{Env, Format, Serialized, Toml};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole configuration.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub server: ServerConfig,
    pub database: DatabaseConfig,
    pub media: MediaConfig,
    pub admin: AdminConfig,
    pub quotas: QuotaConfig,
    pub log: LogConfig,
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatabaseConfig {
    /// The SQLite file, when `url` is empty.
    pub path: String,
    /// `sqlite://PATH` or `postgres://USER@HOST/DB`; empty: the SQLite file `path`.
    pub url: String,
}

impl Default for DatabaseConfig {
    fn default() -> Self {
        DatabaseConfig {
            path: "chronograph.db".into(),
            url: String::new(),
        }
    }
}

impl DatabaseConfig {
    /// The database this configuration names: `url` when set, else the file `path`.
    pub fn location(&self) -> Result<crate::store::Location, String> {
        if self.url.is_empty() {
            Ok(crate::store::Location::Sqlite(self.path.clone().into()))
        } else {
            crate::store::Location::parse(&self.url)
                .map_err(|e| format!("configuration: database.url: {e}"))
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MediaConfig {
    /// Where imported bundles' media are kept.
    pub root: String,
}

impl Default for MediaConfig {
    fn default() -> Self {
        MediaConfig {
            root: "media".into(),
        }
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AdminConfig {
    /// Bearer token for `/api/v1/admin`; empty disables admin over HTTP.
    pub token: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QuotaConfig {
    pub eval_per_day: u32,
    pub eval_total: u32,
    /// The fewest answers an eval submission must change from each of the team's earlier ones
    /// (0: no check). Fewer is a 422 before scoring, at no quota: a pair of submissions that
    /// differ in one answer is the cheapest way to read one item's score (docs/security.md).
    pub eval_min_changed: u32,
    /// On the eval split, the fewest items a breakdown figure is shown over (baselines alone
    /// have eval breakdowns): a predictable baseline's figure over a few items tells their
    /// answers (docs/security.md).
    pub eval_min_breakdown_items: u64,
}

impl Default for QuotaConfig {
    fn default() -> Self {
        QuotaConfig {
            eval_per_day: 5,
            eval_total: 100,
            eval_min_changed: 20,
            eval_min_breakdown_items: 20,
        }
    }
}

/// How `/get_reward` reads labels and queries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardsConfig {
    /// The benchmark (an id, or `id@version` to pin it) that a bare item id on `/get_reward`
    /// belongs to. Empty: the one benchmark whose current version holds an item of that id.
    pub default_benchmark: String,
    /// The largest query or prompt on `/get_reward`, and the largest completion of a gRPC
    /// `Score` rollout, in KiB.
    pub max_text_kb: usize,
    /// The most rollouts one reward request (a `/get_reward`, a `Score` call, one message of a
    /// `ScoreStream`) may hold.
    pub max_rollouts: usize,
}

impl Default for RewardsConfig {
    fn default() -> Self {
        RewardsConfig {
            default_benchmark: String::new(),
            max_text_kb: 1024,
            max_rollouts: 4096,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogConfig {
    /// `pretty` or `json`.
    pub format: String,
    pub level: String,
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            format: "pretty".into(),
            level: "info".into(),
        }
    }
}

impl Config {
    /// Defaults, then `path` (absent is fine), then `CHRONOGRAPH__SECTION__KEY` variables.
    /// `path` is read where it is, never looked for in parent folders (`Toml::file` would):
    /// a parent's `config.toml` names its paths relative to itself, not to where the
    /// command runs, and a command run in a subfolder would open another database.
    pub fn load(path: &Path) -> Result<Config, String> {
        let mut figment = Figment::from(Serialized::defaults(Config::default()));
        if path.exists() {
            figment = figment.merge(Toml::file_exact(path));
        }
        let config: Config = figment
            .merge(Env::prefixed("CHRONOGRAPH__").split("__"))
            .extract()
            .map_err(|e| format!("configuration ({}): {e}", path.display()))?;
        config.validate()?;
        Ok(config)
    }

    pub fn validate(&self) -> Result<(), String> {
        self.metrics
            .validate()
            .map_err(|e| format!("configuration: {e}"))?;
        if !matches!(self.log.format.as_str(), "pretty" | "json") {
            return Err(format!(
                "configuration: log.format must be `pretty` or `json`, not `{}`",
                self.log.format
            ));
        }
        self.database.location()?;
        let s = &self.server;
        for (name, value) in [
            ("server.header_timeout_s", s.header_timeout_s),
            ("server.body_timeout_s", s.body_timeout_s),
            ("server.max_connections", s.max_connections as u64),
            ("rewards.max_rollouts", self.rewards.max_rollouts as u64),
        ] {
            if value == 0 {
                return Err(format!("configuration: {name} must be at least 1"));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_shipped_config_toml_holds_the_defaults() {
        let shipped =
            Config::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("config.toml")).unwrap();
        assert_eq!(shipped, Config::default());
    }

    #[test]
    fn metrics_parameters_are_validated() {
        let mut c = Config::default();
        c.metrics.gap = 0.5;
        assert!(c.validate().unwrap_err().contains("gap"));
    }
}
