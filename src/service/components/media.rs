//! Media: where imported bundles' media are kept (`[media]`) and the served names of each
//! version's files (`service::media::MediaNames`), built on first use.

use crate::error::Result;
use crate::service::MediaNames;
use moka::future::Cache;
use serde::{Deserialize, Serialize};
use std::future::Future;
use std::sync::Arc;

/// Versions whose media names are kept at once: every item page of a version reads them, and a
/// deployment serves a few versions; a version's names are one entry per file (tens of
/// thousands for a large one), so a few dozen.
const VERSIONS: u64 = 32;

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

pub(in crate::service) struct Media {
    pub(in crate::service) config: MediaConfig,
    /// The served names by version key: built once (they hash the files imported before
    /// digests were kept), however many item pages ask at once.
    names: Cache<i64, Arc<MediaNames>>,
}

impl Media {
    pub(in crate::service) fn new(config: MediaConfig) -> Media {
        Media {
            config,
            names: Cache::builder().max_capacity(VERSIONS).build(),
        }
    }

    /// The media names of `version_pk`: the cached ones, or the ones `build` makes.
    pub(in crate::service) async fn names(
        &self,
        version_pk: i64,
        build: impl Future<Output = Result<Arc<MediaNames>>>,
    ) -> Result<Arc<MediaNames>> {
        super::cached(&self.names, version_pk, build).await
    }
}
