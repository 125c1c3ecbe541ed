//! Benchmark bundles (docs/data.md § A benchmark bundle): reading `benchmark.json`, `samples.jsonl`
//! and `items.jsonl` from a folder, a `.tar` or a `.tar.gz`, and validating every record
//! (`validate`). Every error names its file, line and field, and all of them are reported at once.

pub mod leaks;
pub mod partition;
pub mod validate;

mod files;
mod media;
use crate::domain::{BenchItem, BenchmarkInfo, Sample};
use files::read_error;
pub use files::{list_media, load, read};
pub use media::{MediaFile, copy_media, for_each_media, media_digests, referenced_media};
use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};

pub use leaks::{OutcomeLeak, outcome_leaks};
pub use partition::{StoredScene, shared_scenes, shared_scenes_across};
pub use validate::{FieldError, validate};

/// The files of a bundle as text, and the media paths it holds.
#[derive(Clone, Debug, Default)]
pub struct RawBundle {
    pub benchmark: String,
    pub samples: String,
    pub items: String,
    /// Media files present in the bundle, as paths relative to its root (`media/x.jpg`).
    pub media: BTreeSet<String>,
    /// Where the bundle's root is on disk, when it is a folder (media are read from there).
    pub root: Option<PathBuf>,
}

/// A bundle that passed validation.
#[derive(Clone, Debug)]
pub struct Bundle {
    pub info: BenchmarkInfo,
    pub samples: Vec<Sample>,
    pub items: Vec<BenchItem>,
    pub media: BTreeSet<String>,
    pub root: Option<PathBuf>,
}

impl Bundle {
    /// The frame rate of each sample that gives one (`media.fps`), by sample id: the rate
    /// the prompt states for its items' frames.
    pub fn frame_rates(&self) -> std::collections::HashMap<&str, f64> {
        self.samples
            .iter()
            .filter_map(|s| Some((s.id.as_str(), s.media.as_ref()?.fps?)))
            .collect()
    }
}

/// Why a bundle could not be read or was refused.
#[derive(Debug)]
pub enum BundleError {
    /// The bundle could not be read at all.
    Read { path: PathBuf, message: String },
    /// The bundle was read and some records are invalid: every error, in file order.
    Invalid(Vec<FieldError>),
    /// A file could not be written where the bundle's media were being copied (a full disk,
    /// no permission): the fault is the destination's, not the bundle's.
    Write {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl fmt::Display for BundleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BundleError::Read { path, message } => {
                write!(f, "cannot read bundle {}: {message}", path.display())
            }
            BundleError::Write { path, error } => {
                write!(f, "cannot write {}: {error}", path.display())
            }
            BundleError::Invalid(errors) => {
                let n = errors.len();
                writeln!(
                    f,
                    "the bundle is invalid ({n} error{}):",
                    if n == 1 { "" } else { "s" }
                )?;
                for e in errors {
                    writeln!(f, "  {e}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for BundleError {}

impl BundleError {
    /// A file or folder that could not be written (a full disk, a read-only folder): the
    /// destination's fault, said as a write, not as the bundle's read.
    pub fn write(path: &Path, error: std::io::Error) -> BundleError {
        BundleError::Write {
            path: path.to_path_buf(),
            error,
        }
    }

    /// A media file's copy into `target` that failed: a full disk, a used-up quota or a
    /// read-only file system is the write's; anything else the bundle's read.
    pub fn copy(target: &Path, error: std::io::Error) -> BundleError {
        use std::io::ErrorKind::{QuotaExceeded, ReadOnlyFilesystem, StorageFull};
        match error.kind() {
            StorageFull | QuotaExceeded | ReadOnlyFilesystem => BundleError::write(target, error),
            _ => read_error(target, error),
        }
    }

    /// Whether this is a write that failed for want of room (a full disk, a used-up quota).
    pub fn is_out_of_space(&self) -> bool {
        matches!(self, BundleError::Write { error, .. }
            if matches!(error.kind(), std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded))
    }
}
