//! ChronoGraphBench where the tools that VLM researchers use already read it
//! (docs/research.md): a bundle written as a Hugging Face `datasets` folder and read back
//! (`hf`), and the sft split as chat-format SFT targets whose completions are the graph,
//! evidence and answer the `graph` prompt asks for (`sft`), and VLMEvalKit's TSV layout with
//! a dataset class that scores with chronograph (`vlmevalkit`), and lmms-eval tasks over the
//! `hf` folder (`lmms-eval`). Each export is written into a
//! staging folder beside its destination and renamed into place when complete, so a failed or
//! killed export never leaves a half-written folder under the name asked for. Eval rows never
//! carry their truth unless asked (`--eval-truth`, the publisher's own copy), and eval media
//! are named by their content, as the server serves them.

// No function of the product over 80 lines (clippy.toml; issue 30): `-D warnings` in CI makes
// this an error. Tests are exempt: a test reads best as one story.
#![cfg_attr(not(test), warn(clippy::too_many_lines))]

pub mod hf;
pub mod lmms;
pub mod sft;
mod table;
pub mod vlmevalkit;

use chronograph_core::bundle::{self, Bundle, BundleError};
use chronograph_core::domain::{BenchItem, CoordMode, Split};
use chronograph_core::protocol::{self, Style, media_name};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// The server's prompt for an item in `style`, asking for 2D points in norm01, as every
/// export shows it; `fps` is its sample's frame rate (`Bundle::frame_rates`).
pub(crate) fn prompt(b: &BenchItem, fps: Option<f64>, style: Style) -> protocol::Prompt {
    protocol::render(
        &b.item,
        style,
        CoordMode::Norm01,
        protocol::Context {
            domain: b.domain,
            dims: b.item.target.as_ref().map(protocol::Dims::of),
            fps,
            media_url: &|_| String::new(),
        },
    )
}

/// Starts an export into the new folder `out` of a bundle read from `source`.
pub(crate) fn begin(source: &Path, out: &Path) -> Result<Staged, BundleError> {
    check_out(source, out)?;
    Staged::new(out)
}

pub(crate) fn error(path: &Path, message: impl std::fmt::Display) -> BundleError {
    BundleError::Read {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// An `--out` the export refuses: the destination's fault, said as one.
pub(crate) fn bad_out(out: &Path, why: &str) -> BundleError {
    BundleError::write(out, std::io::Error::other(why.to_string()))
}

/// A new folder being written: `.{name}.partial-{pid}` beside the destination, renamed to it
/// by `finish` and removed if dropped before.
pub(crate) struct Staged {
    tmp: PathBuf,
    out: PathBuf,
    done: bool,
}

impl Staged {
    pub(crate) fn new(out: &Path) -> Result<Staged, BundleError> {
        // A dangling link is a name taken too: `symlink_metadata` does not follow it.
        if out.symlink_metadata().is_ok() {
            return Err(bad_out(
                out,
                "already exists: an export writes a new folder (remove it or name another)",
            ));
        }
        let name = out
            .file_name()
            .ok_or_else(|| bad_out(out, "names no folder"))?
            .to_string_lossy()
            .into_owned();
        let parent = match out.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| BundleError::write(&parent, e))?;
        let tmp = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if tmp.exists() {
            std::fs::remove_dir_all(&tmp).map_err(|e| BundleError::write(&tmp, e))?;
        }
        std::fs::create_dir(&tmp).map_err(|e| BundleError::write(&tmp, e))?;
        Ok(Staged {
            tmp,
            out: out.to_path_buf(),
            done: false,
        })
    }

    pub(crate) fn path(&self) -> &Path {
        &self.tmp
    }

    pub(crate) fn finish(mut self) -> Result<(), BundleError> {
        if self.out.exists() {
            return Err(error(&self.out, "appeared while the export was written"));
        }
        std::fs::rename(&self.tmp, &self.out).map_err(|e| BundleError::write(&self.out, e))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
    }
}

/// Where each media file a bundle's records name goes in an export: an open split's file
/// keeps its bundle path; an eval file goes to `media/eval/{name}`, `name` the one the server
/// serves it under (its content's digest). An eval path whose file the bundle lacks becomes
/// `""` in a public export (as the server shows it) and stays as it is in the publisher's
/// copy.
pub(crate) struct MediaPlan {
    eval: HashMap<String, String>,
    eval_truth: bool,
    /// Bundle path → the export paths it is written to.
    targets: BTreeMap<String, BTreeSet<String>>,
}

impl MediaPlan {
    pub(crate) fn path_of(&self, split: Split, path: &str) -> String {
        if split != Split::Eval {
            return path.to_string();
        }
        match self.eval.get(path) {
            Some(p) => p.clone(),
            None if self.eval_truth => path.to_string(),
            None => String::new(),
        }
    }

    /// Copies the planned files into `dir`; returns how many distinct files were written.
    ///
    /// Eval files are created first, empty, in the order of their names (content digests),
    /// then filled, and all given one fixed modification time: neither the file system's
    /// inode order nor the times tell the order of the bundle paths they came from.
    pub(crate) fn copy(
        &self,
        source: &Path,
        bundle: &Bundle,
        dir: &Path,
    ) -> Result<usize, BundleError> {
        let eval_outs: BTreeSet<&String> = self.eval.values().collect();
        for out in &eval_outs {
            let target = dir.join(out);
            if let Some(parent) = target.parent() {
                std::fs::create_dir_all(parent).map_err(|e| BundleError::write(parent, e))?;
            }
            std::fs::File::create(&target).map_err(|e| BundleError::write(&target, e))?;
        }
        let wanted: BTreeSet<String> = self.targets.keys().cloned().collect();
        let mut written: BTreeSet<String> = BTreeSet::new();
        bundle::for_each_media(source, bundle, &wanted, |rel, reader| {
            let Some(outs) = self.targets.get(rel) else {
                return Ok(());
            };
            let mut first: Option<PathBuf> = None;
            for out in outs {
                // Two bundle paths of one content are one eval file.
                if !written.insert(out.clone()) {
                    continue;
                }
                let target = dir.join(out);
                if let Some(parent) = target.parent() {
                    std::fs::create_dir_all(parent).map_err(|e| BundleError::write(parent, e))?;
                }
                match &first {
                    None => {
                        let mut file = std::fs::File::create(&target)
                            .map_err(|e| BundleError::write(&target, e))?;
                        std::io::copy(reader, &mut file)
                            .map_err(|e| BundleError::copy(&target, e))?;
                        first = Some(target);
                    }
                    Some(from) => {
                        std::fs::copy(from, &target).map_err(|e| BundleError::write(&target, e))?;
                    }
                }
            }
            Ok(())
        })?;
        let fixed = std::time::UNIX_EPOCH + std::time::Duration::from_secs(946_684_800);
        for out in &eval_outs {
            let target = dir.join(out);
            let file = std::fs::File::options()
                .write(true)
                .open(&target)
                .map_err(|e| BundleError::write(&target, e))?;
            file.set_modified(fixed)
                .map_err(|e| BundleError::write(&target, e))?;
        }
        Ok(written.len())
    }

    /// Bundle files that both an eval row and an open row name: an open row shows the
    /// file's bundle path, and so its sample and time, beside the eval row's content name.
    pub(crate) fn shared_with_eval(&self) -> usize {
        self.targets
            .values()
            .filter(|outs| outs.len() > 1 && outs.iter().any(|o| o.starts_with("media/eval/")))
            .count()
    }
}

/// Refuses an `out` inside a bundle folder: the next import of the bundle would copy the
/// export (and, for `--eval-truth`, its truth) into the server's media.
pub(crate) fn check_out(source: &Path, out: &Path) -> Result<(), BundleError> {
    if !source.is_dir() {
        return Ok(());
    }
    let Ok(bundle) = source.canonicalize() else {
        return Ok(());
    };
    let mut probe = out.to_path_buf();
    if probe.is_relative() {
        probe = std::env::current_dir()
            .map_err(|e| BundleError::write(out, e))?
            .join(probe);
    }
    // The nearest ancestor that exists, as the file system resolves it.
    let mut ancestor = probe.as_path();
    while !ancestor.exists() {
        match ancestor.parent() {
            Some(p) => ancestor = p,
            None => return Ok(()),
        }
    }
    let resolved = ancestor
        .canonicalize()
        .map_err(|e| BundleError::write(ancestor, e))?;
    if resolved.starts_with(&bundle) {
        return Err(bad_out(
            out,
            "is inside the bundle: the next import of the bundle would copy the export with it",
        ));
    }
    Ok(())
}

/// Plans the media of an export (`MediaPlan`): the files the items name, and those the
/// samples name except an eval sample's in a public export.
pub(crate) fn media_plan(
    source: &Path,
    bundle: &Bundle,
    eval_truth: bool,
) -> Result<MediaPlan, BundleError> {
    let mut named: Vec<(Split, &str)> = Vec::new();
    for b in &bundle.items {
        let input = &b.item.input;
        for p in input.frames.iter().chain(input.image.iter()) {
            named.push((b.split, p));
        }
    }
    for s in &bundle.samples {
        if s.split == Split::Eval && !eval_truth {
            continue;
        }
        if let Some(m) = &s.media {
            for p in m.frames.iter().chain(m.video.iter()) {
                named.push((s.split, p));
            }
        }
    }
    named.retain(|(_, p)| !p.is_empty() && bundle.media.contains(*p));
    let eval_wanted: BTreeSet<String> = named
        .iter()
        .filter(|(split, _)| *split == Split::Eval)
        .map(|(_, p)| p.to_string())
        .collect();
    let digests = bundle::media_digests(source, bundle, &eval_wanted)?;
    let eval: HashMap<String, String> = digests
        .iter()
        .map(|(p, d)| (p.clone(), format!("media/eval/{}", media_name(d, p))))
        .collect();
    let mut targets: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (split, p) in named {
        let out = if split == Split::Eval {
            match eval.get(p) {
                Some(out) => out.clone(),
                None => continue,
            }
        } else {
            p.to_string()
        };
        targets.entry(p.to_string()).or_default().insert(out);
    }
    Ok(MediaPlan {
        eval,
        eval_truth,
        targets,
    })
}
