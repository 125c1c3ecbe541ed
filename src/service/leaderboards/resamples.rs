//! The eval split's resamples: the deployment's key that seeds them (kept in the database, so
//! that replicas draw the same), the bootstrap of one eval figure derived from it, and the
//! display precision of an eval figure finer than a cell.

use crate::domain::Figure;
use crate::error::Result;
use crate::metrics::bootstrap::Bootstrap;
use crate::service::Service;

/// The name of the eval resamples' key in `deployment_secrets`.
const EVAL_SECRET: &str = "eval_bootstrap";

impl Service {
    /// The deployment's key of eval resamples, kept in the database: made by a writing server
    /// at its start (`prepare`) or first need, read by a replica from its copy. `None` on a
    /// replica whose copy was taken before the writer made one: it never writes, and serves no
    /// eval intervals rather than resamples of its own.
    pub(in crate::service) async fn eval_secret(&self) -> Result<Option<String>> {
        if let Some(secret) = self.inner.boards.eval_secret.get() {
            return Ok(Some(secret.clone()));
        }
        let store = &self.inner.store;
        let secret = if self.inner.server.read_only {
            store.deployment_secret(EVAL_SECRET).await?
        } else {
            Some(store.make_deployment_secret(EVAL_SECRET).await?)
        };
        if let Some(secret) = &secret {
            let _ = self.inner.boards.eval_secret.set(secret.clone());
        }
        Ok(secret)
    }

    /// What a writing server makes before it serves: the eval resamples' key, so that a backup
    /// taken from then on carries it to the replicas.
    pub async fn prepare(&self) -> Result<()> {
        if !self.inner.server.read_only {
            self.eval_secret().await?;
        }
        Ok(())
    }
}

/// The bootstrap of an eval figure: `leaderboard.resamples` resamples whose seed is derived from
/// the deployment's secret, the version, `keys` (an interval's submission and board slice, or
/// a comparison's pair) and the figure, so that no client can replicate them (the configured seed, which
/// is public, would let a team solve an interval or a p-value for the items behind it) and no
/// two figures share them.
pub(super) fn eval_bootstrap(
    bootstrap: Bootstrap,
    secret: &str,
    version: i64,
    keys: &[&str],
    figure: Figure,
) -> Bootstrap {
    use sha2::Digest as _;
    let mut hash = sha2::Sha256::new();
    hash.update(b"chronograph eval bootstrap\0");
    hash.update(secret.as_bytes());
    hash.update(version.to_le_bytes());
    for key in keys {
        hash.update(b"\0");
        hash.update(key.as_bytes());
    }
    hash.update(b"\0");
    hash.update(figure.key().as_bytes());
    let digest = hash.finalize();
    let mut seed = [0u8; 8];
    seed.copy_from_slice(&digest[..8]);
    Bootstrap {
        resamples: bootstrap.resamples,
        seed: u64::from_le_bytes(seed),
    }
}

/// An eval figure beyond the cells (an interval's bound, a team's graph mean) as the page
/// shows it (one decimal): finer digits would be a figure of their own.
pub(in crate::service) fn at_display_precision(bound: f64) -> f64 {
    (bound * 10.0).round() / 10.0
}
