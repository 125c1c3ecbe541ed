//! Media as the API serves them. A file is served only when an item of its version lists it
//! (a frame or its image), and only under its name (`protocol::media_name`: a hash of its
//! content), never under the bundle's path: a bundle may hold frames no item shows (the outcome
//! a planning item asks about), and a path (`media/s0001/000013.png`) tells the sample, the order
//! and the time. Evaluation items list their media by those names too, so that neither an item
//! nor a URL says which sample or which moment a frame is; open splits keep their paths, which
//! are public with their truth.

use super::{BenchmarkRef, Service};
use crate::domain::Split;
use crate::error::{Error, Result};
use crate::store::{BenchmarkVersion, ItemRow};
use serde_json::Value;
use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::Arc;

/// The served names of a version's listed media files.
#[derive(Debug, Default)]
pub struct MediaNames {
    /// The bundle path of each listed file held, to its name.
    by_path: HashMap<String, String>,
    /// Each name, to where the file is kept under the media root.
    by_name: HashMap<String, String>,
    /// The frame rate of each sample that gives one (`media.fps`), which prompts state.
    frame_rates: HashMap<String, f64>,
}

impl MediaNames {
    /// The names of media files not stored by a server: each bundle path with its served name
    /// (`protocol::media_name`), and the samples' frame rates; what `prompt --bundle` renders
    /// with, so that it shows what the server would serve.
    pub fn of_bundle(names: HashMap<String, String>, frame_rates: HashMap<String, f64>) -> Self {
        MediaNames {
            by_name: names
                .iter()
                .map(|(path, name)| (name.clone(), path.clone()))
                .collect(),
            by_path: names,
            frame_rates,
        }
    }

    /// The name a listed file is served under.
    pub fn name(&self, path: &str) -> Option<&str> {
        self.by_path.get(path).map(String::as_str)
    }

    /// The frame rate of a sample's frames, when it gives one.
    pub fn frame_rate(&self, sample: &str) -> Option<f64> {
        self.frame_rates.get(sample).copied()
    }

    /// The name an item's media entry is served under: the name of a bundle path, or the entry
    /// itself when it is a name already (an evaluation item's).
    pub fn served(&self, entry: &str) -> Option<&str> {
        self.name(entry).or_else(|| {
            self.by_name
                .get_key_value(entry)
                .map(|(name, _)| name.as_str())
        })
    }
}

impl Service {
    /// The served names of a version's media, built on first use. Files imported before
    /// digests were kept are hashed here, once, and their digests stored.
    pub(crate) async fn media_names(&self, version: &BenchmarkVersion) -> Result<Arc<MediaNames>> {
        let build = self.build_media_names(version);
        self.inner.media.names(version.pk, build).await
    }

    /// `media_names`, built.
    async fn build_media_names(&self, version: &BenchmarkVersion) -> Result<Arc<MediaNames>> {
        let listed = self.inner.store.listed_media(version.pk).await?;
        let root = PathBuf::from(&self.inner.media.config.root);
        let mut names = MediaNames {
            frame_rates: (self.inner.store.sample_facts(version.pk).await?)
                .into_iter()
                .filter_map(|(id, facts)| Some((id, facts.fps?)))
                .collect(),
            ..MediaNames::default()
        };
        for file in listed {
            let digest = match file.digest {
                Some(d) => d,
                None => {
                    let path = root.join(&file.stored_as);
                    let hashed = tokio::task::spawn_blocking(move || digest_of(&path))
                        .await
                        .map_err(Error::internal)?;
                    match hashed {
                        Ok(d) => {
                            self.inner
                                .store
                                .set_media_digest(version.pk, &file.path, &d)
                                .await?;
                            d
                        }
                        // A file gone from the media root is not served (404), as before.
                        Err(e) => {
                            tracing::warn!(path = %file.stored_as, error = %e, "a media file cannot be read");
                            continue;
                        }
                    }
                }
            };
            let name = crate::protocol::media_name(&digest, &file.path);
            names.by_name.insert(name.clone(), file.stored_as);
            names.by_path.insert(file.path, name);
        }
        Ok(Arc::new(names))
    }

    /// Where a media file is kept on disk, by the name prompts give it; a name no item of the
    /// version lists is a 404, as is a bundle path.
    pub async fn media_file(&self, benchmark: &BenchmarkRef, name: &str) -> Result<PathBuf> {
        let version = self.resolve(benchmark).await?;
        let names = self.media_names(&version).await?;
        let stored_as = names.by_name.get(name).ok_or_else(|| {
            Error::NotFound(format!(
                "no media `{}`: media are served under the names prompts give \
                 (`media[].url`), and only those an item lists",
                name.chars().take(100).collect::<String>()
            ))
        })?;
        let file = PathBuf::from(&self.inner.media.config.root).join(stored_as);
        // The database lists the file and the disk lacks it: the media root is not the one
        // the import wrote to, or was moved or lost. The server's fault, logged for the
        // operator (and counted as a 5xx), never a silent 404.
        if !file.is_file() {
            return Err(Error::internal(format!(
                "media file {} of benchmark `{}` version `{}` is missing: media.root is {}",
                file.display(),
                version.benchmark,
                version.version,
                self.inner.media.config.root
            )));
        }
        Ok(file)
    }

    /// The versions whose media the database lists but the media root lacks (checked by one
    /// file each), for a warning at start.
    pub async fn versions_missing_media(&self) -> Result<Vec<String>> {
        let root = PathBuf::from(&self.inner.media.config.root);
        let mut missing = Vec::new();
        for (id, version, stored_as) in self.inner.store.one_media_file_per_version().await? {
            if !root.join(&stored_as).is_file() {
                missing.push(format!("{id}@{version}"));
            }
        }
        Ok(missing)
    }
}

/// The SHA-256 (hex) of a file's content.
fn digest_of(path: &std::path::Path) -> std::io::Result<String> {
    use sha2::Digest;
    use std::io::Read;
    let mut file = std::fs::File::open(path)?;
    let mut hasher = sha2::Sha256::new();
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        match file.read(&mut buf)? {
            0 => return Ok(hex::encode(hasher.finalize())),
            n => hasher.update(&buf[..n]),
        }
    }
}

/// An item as the API shows it: its public fields, its truth where the split shows it, and,
/// for an evaluation item, its media under their served names.
pub(crate) fn shown_item(row: ItemRow, names: &MediaNames) -> Result<super::ItemView> {
    let mut item = row.public;
    if let (Some(obj), Some(Value::Object(truth))) = (item.as_object_mut(), row.truth) {
        obj.extend(truth);
    }
    if row.split == Split::Eval {
        crate::protocol::hide_media_paths(&mut item, &|p| names.name(p).map(str::to_string));
    }
    Ok(super::ItemView::new(item, row.split))
}
