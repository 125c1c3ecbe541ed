//! Reading a bundle's three record files from a folder or a tar archive (plain or gzipped), and
//! the media a bundle folder holds.

use super::{Bundle, BundleError, RawBundle};
use crate::bundle::validate::{FieldError, validate};
use std::collections::BTreeSet;
use std::io::Read;
use std::path::Path;
use std::{fmt, fs};

const FILES: [&str; 3] = ["benchmark.json", "samples.jsonl", "items.jsonl"];

pub(super) fn read_error(path: &Path, message: impl fmt::Display) -> BundleError {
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
