//! Configuration: `config.toml` (every setting, with its default) overridden by environment
//! variables `CHRONOGRAPH__SECTION__KEY`. Every command reads the same file.

use crate::metrics::bootstrap::Bootstrap;
use crate::metrics::params::MetricParams;
use figment::Figment;
use figment::providers::{Env, Format, Serialized, Toml};
use serde::{Deserialize, Serialize};
use std::path::Path;

// The sections the service reads are its own (`service::settings` and its components); the
// file's shape is unchanged, and `Config` converts into what the service is given.
pub use crate::service::{
    AdminConfig, DemoConfig, MediaConfig, QuotaConfig, RewardsConfig, ServerConfig, ServiceConfig,
};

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

impl From<Config> for ServiceConfig {
    /// The sections the service reads; the database's location and logging stay here.
    fn from(config: Config) -> ServiceConfig {
        let Config {
            server,
            database: _,
            media,
            admin,
            quotas,
            log: _,
            rewards,
            metrics,
            leaderboard,
            demo,
        } = config;
        ServiceConfig {
            server,
            media,
            admin,
            quotas,
            rewards,
            metrics,
            leaderboard,
            demo,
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
        // How long a token revoked by another process may still get rewards here: stated, and
        // held to a minute.
        if self.rewards.refresh_ms > 60_000 {
            return Err(format!(
                "configuration: rewards.refresh_ms must be at most 60000 (one minute), not {}",
                self.rewards.refresh_ms
            ));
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
