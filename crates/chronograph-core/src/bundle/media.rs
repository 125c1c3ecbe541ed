//! A bundle's media: the paths its records name, and copying, hashing or walking the files a
//! version keeps.

use super::files::read_error;
use super::{Bundle, BundleError, validate};
use std::collections::BTreeSet;
use std::fs;
use std::io::Read;
use std::path::Path;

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
    pub(super) fn new(inner: W) -> Self {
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
