//! Benchmark bundles (docs/data.md § A benchmark bundle): reading `benchmark.json`, `samples.jsonl`
//! and `items.jsonl` from a folder, a `.tar` or a `.tar.gz`, and validating every record
//! (`validate`). Every error names its file, line and field, and all of them are reported at once.

pub mod leaks;
pub mod partition;
pub mod validate;

use crate::domain::{BenchItem, BenchmarkInfo, Sample};
use std::collections::BTreeSet;
use std::fmt;
use std::fs;
use std::io::Read;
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

const FILES: [&str; 3] = ["benchmark.json", "samples.jsonl", "items.jsonl"];

fn read_error(path: &Path, message: impl fmt::Display) -> BundleError {
    BundleError::Read {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// Turns file bytes into text, or an error naming the line of the first bad byte.
fn utf8(name: &str, bytes: Vec<u8>) -> Result<String, BundleError> {
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        BundleError::Invalid(vec![FieldError::new(
            name,
            line,
            crate::json::RECORD,
            "not valid UTF-8",
        )])
    })
}

/// Reads a bundle from a folder, a `.tar`, or a `.tar.gz` / `.tgz`.
pub fn read(path: &Path) -> Result<RawBundle, BundleError> {
    if path.is_dir() {
        return read_dir(path);
    }
    let file = fs::File::open(path).map_err(|e| read_error(path, e))?;
    let name = path.to_string_lossy();
    if name.ends_with(".tar.gz") || name.ends_with(".tgz") {
        read_tar(path, flate2::read::GzDecoder::new(file))
    } else if name.ends_with(".tar") {
        read_tar(path, file)
    } else {
        Err(read_error(
            path,
            "a bundle is a folder, a .tar or a .tar.gz",
        ))
    }
}

fn read_dir(root: &Path) -> Result<RawBundle, BundleError> {
    let mut texts = Vec::new();
    for name in FILES {
        let p = root.join(name);
        let bytes = fs::read(&p).map_err(|e| read_error(&p, e))?;
        texts.push(utf8(name, bytes)?);
    }
    let media = list_media(root)?;
    let [benchmark, samples, items] = <[String; 3]>::try_from(texts).expect("three files");
    Ok(RawBundle {
        benchmark,
        samples,
        items,
        media,
        root: Some(root.to_path_buf()),
    })
}

/// The media files in a bundle folder's `media/`, as paths relative to the folder
/// (`media/x.jpg`). Links are never followed.
pub fn list_media(root: &Path) -> Result<BTreeSet<String>, BundleError> {
    let mut media = BTreeSet::new();
    // Links are never followed: a `media/` that is a link (to wherever) is refused, and a link
    // inside it is neither a file nor a folder below (`file_type` does not follow it), so
    // nothing outside the bundle is ever copied or served.
    let top = root.join("media");
    if fs::symlink_metadata(&top).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(read_error(
            &top,
            "is a symbolic link: a bundle's media must be in the bundle, links are never followed",
        ));
    }
    let mut stack = vec![top];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = fs::read_dir(&dir) else {
            continue;
        };
        for entry in entries.flatten() {
            let p = entry.path();
            let Ok(kind) = entry.file_type() else {
                continue;
            };
            if kind.is_dir() {
                stack.push(p);
            } else if kind.is_file()
                && let Ok(rel) = p.strip_prefix(root)
                && let Some(rel) = rel.to_str()
            {
                media.insert(rel.replace('\\', "/"));
            }
        }
    }
    Ok(media)
}

fn read_tar(path: &Path, reader: impl Read) -> Result<RawBundle, BundleError> {
    let mut archive = tar::Archive::new(reader);
    let mut files: Vec<(String, Vec<u8>)> = Vec::new();
    let mut media_paths: Vec<String> = Vec::new();
    for entry in archive.entries().map_err(|e| read_error(path, e))? {
        let mut entry = entry.map_err(|e| read_error(path, e))?;
        if !entry.header().entry_type().is_file() {
            continue;
        }
        let name = entry
            .path()
            .map_err(|e| read_error(path, e))?
            .to_string_lossy()
            .trim_start_matches("./")
            .to_string();
        let base = name.rsplit('/').next().unwrap_or("");
        if FILES.contains(&base) {
            let mut bytes = Vec::new();
            entry
                .read_to_end(&mut bytes)
                .map_err(|e| read_error(path, e))?;
            files.push((name, bytes));
        } else {
            media_paths.push(name);
        }
    }
    // The bundle's root is where benchmark.json is: the archive's top, or one folder in it.
    let prefix = files
        .iter()
        .filter(|(n, _)| n.rsplit('/').next() == Some("benchmark.json"))
        .map(|(n, _)| n.trim_end_matches("benchmark.json").to_string())
        .min_by_key(|p| p.len())
        .ok_or_else(|| read_error(path, "no benchmark.json in the archive"))?;
    let mut texts = Vec::new();
    for name in FILES {
        let full = format!("{prefix}{name}");
        let bytes = files
            .iter()
            .find(|(n, _)| *n == full)
            .map(|(_, b)| b.clone())
            .ok_or_else(|| read_error(path, format!("no {full} in the archive")))?;
        texts.push(utf8(name, bytes)?);
    }
    let media = media_paths
        .into_iter()
        .filter_map(|p| p.strip_prefix(&prefix).map(str::to_string))
        .filter(|p| p.starts_with("media/"))
        .collect();
    let [benchmark, samples, items] = <[String; 3]>::try_from(texts).expect("three files");
    Ok(RawBundle {
        benchmark,
        samples,
        items,
        media,
        root: None,
    })
}

/// Reads and validates a bundle.
pub fn load(path: &Path) -> Result<Bundle, BundleError> {
    let raw = read(path)?;
    validate(raw).map_err(BundleError::Invalid)
}

/// The media paths the records of a bundle name: item frames and images, sample videos and frames.
pub fn referenced_media(bundle: &Bundle) -> BTreeSet<String> {
    let mut paths = BTreeSet::new();
    for b in &bundle.items {
        let input = &b.item.input;
        paths.extend(input.image.iter().filter(|p| !p.is_empty()).cloned());
        paths.extend(input.frames.iter().cloned());
    }
    for s in &bundle.samples {
        if let Some(m) = &s.media {
            paths.extend(m.video.iter().cloned());
            paths.extend(m.frames.iter().cloned());
        }
    }
    paths
}

/// A media file of a version: the path items give, where it is kept, its size, and the
/// SHA-256 (hex) of its content, which names it when it is served.
#[derive(Clone, Debug, PartialEq)]
pub struct MediaFile {
    pub path: String,
    pub stored_as: String,
    pub bytes: u64,
    pub digest: String,
}

/// Copies the media files of a bundle (those present) into `dest`, keeping their relative
/// paths, and hashes each as it goes; returns the path, where it is kept relative to the media
/// root, its size and the SHA-256 of its content for each. `prefix` is where `dest` lies
/// under the media root.
pub fn copy_media(
    source: &Path,
    bundle: &Bundle,
    dest: &Path,
    prefix: &str,
    mut progress: impl FnMut(u64),
) -> Result<Vec<MediaFile>, BundleError> {
    let mut copied = Vec::new();
    for_each_media(source, bundle, &bundle.media, |rel, reader| {
        let target = dest.join(rel);
        let write_error = |error| BundleError::write(&target, error);
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(write_error)?;
        }
        let out = fs::File::create(&target).map_err(write_error)?;
        let mut out = Hashing::new(out);
        let bytes = std::io::copy(reader, &mut out).map_err(|e| BundleError::copy(&target, e))?;
        let (out, digest) = out.finish();
        out.sync_all().map_err(write_error)?;
        copied.push(MediaFile {
            path: rel.to_string(),
            stored_as: format!("{prefix}/{rel}"),
            bytes,
            digest,
        });
        progress(bytes);
        Ok(())
    })?;
    Ok(copied)
}

/// The SHA-256 (hex) of the content of each of the bundle's media files in `wanted` that the
/// bundle holds: what names a file when the server serves it (`protocol::media_name`), so an
/// offline prompt gives the URLs the server gives.
pub fn media_digests(
    source: &Path,
    bundle: &Bundle,
    wanted: &BTreeSet<String>,
) -> Result<std::collections::HashMap<String, String>, BundleError> {
    let mut digests = std::collections::HashMap::new();
    for_each_media(source, bundle, wanted, |rel, reader| {
        let mut sink = Hashing::new(std::io::sink());
        std::io::copy(reader, &mut sink).map_err(|e| read_error(source, e))?;
        digests.insert(rel.to_string(), sink.finish().1);
        Ok(())
    })?;
    Ok(digests)
}

/// A writer that hashes what goes through it.
struct Hashing<W> {
    inner: W,
    hasher: sha2::Sha256,
}

impl<W: std::io::Write> Hashing<W> {
    fn new(inner: W) -> Self {
        Hashing {
            inner,
            hasher: sha2::Digest::new(),
        }
    }

    fn finish(self) -> (W, String) {
        (self.inner, hex::encode(sha2::Digest::finalize(self.hasher)))
    }
}

impl<W: std::io::Write> std::io::Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        sha2::Digest::update(&mut self.hasher, &buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Calls `visit` with each media file of the bundle whose path is in `wanted` (and that the
/// bundle holds), read from the folder or the archive; links are never followed.
pub fn for_each_media(
    source: &Path,
    bundle: &Bundle,
    wanted: &BTreeSet<String>,
    mut visit: impl FnMut(&str, &mut dyn Read) -> Result<(), BundleError>,
) -> Result<(), BundleError> {
    let mut visit = |rel: &str, reader: &mut dyn Read| -> Result<(), BundleError> {
        validate::check_media_path(rel).map_err(|e| read_error(source, e))?;
        visit(rel, reader)
    };
    if let Some(root) = &bundle.root {
        for rel in wanted {
            if !bundle.media.contains(rel) {
                continue;
            }
            let path = root.join(rel);
            // Listed as a plain file by `read_dir`; a link put there since is still not followed.
            if fs::symlink_metadata(&path).is_ok_and(|m| m.file_type().is_symlink()) {
                return Err(read_error(
                    &path,
                    "is a symbolic link: links are never followed",
                ));
            }
            let mut f = fs::File::open(&path).map_err(|e| read_error(&path, e))?;
            visit(rel, &mut f)?;
        }
    } else {
        let file = fs::File::open(source).map_err(|e| read_error(source, e))?;
        let name = source.to_string_lossy();
        let reader: Box<dyn Read> = if name.ends_with(".tar.gz") || name.ends_with(".tgz") {
            Box::new(flate2::read::GzDecoder::new(file))
        } else {
            Box::new(file)
        };
        let mut archive = tar::Archive::new(reader);
        for entry in archive.entries().map_err(|e| read_error(source, e))? {
            let mut entry = entry.map_err(|e| read_error(source, e))?;
            if !entry.header().entry_type().is_file() {
                continue;
            }
            let path = entry
                .path()
                .map_err(|e| read_error(source, e))?
                .to_string_lossy()
                .into_owned();
            let path = path.trim_start_matches("./");
            let rel = match path.find("media/") {
                Some(at) if at == 0 || path[..at].ends_with('/') => path[at..].to_string(),
                _ => continue,
            };
            if wanted.contains(&rel) && bundle.media.contains(&rel) {
                visit(&rel, &mut entry)?;
            }
        }
    }
    Ok(())
}
