//! The `vlmevalkit` form (docs/research.md § VLMEvalKit): one TSV per split in the layout
//! VLMEvalKit's image datasets read (`index`, `image` as base64, `image_path`, `question`,
//! `A`–`D`, `answer`, `category`, `l2-category`, `split`), with the server's prompt in
//! `prompt` and the item's id in `item`, and `chronograph_vlmeval.py`, the dataset class whose
//! `evaluate` scores with chronograph (`score` for open splits, `submit` for eval).
//!
//! A row with several frames holds them as a list (`['…', '…']`, which VLMEvalKit's
//! `toliststr` reads) in `image`, with their names in `image_path`. Eval rows carry no
//! `answer`, and every image is named by its content. A split with media leaves out its items
//! without any (VLMEvalKit reads a short `image` as a reference to another row); a split without
//! media has no `image` column.

use crate::error;
use base64::Engine;
use chronograph_core::bundle::{self, Bundle, BundleError};
use chronograph_core::domain::{BenchItem, Split};
use chronograph_core::protocol::{self, Dims, Style, media_name};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

const HOOK: &str = include_str!("chronograph_vlmeval.py");

/// What an export wrote.
#[derive(Debug, Default)]
pub struct Summary {
    pub rows: BTreeMap<Split, usize>,
    /// Items left out because their split has media and they have none.
    pub without_media: usize,
}

/// A TSV field as pandas' `read_csv(sep="\t")` reads it back: quoted (inner quotes doubled)
/// when it holds a tab, a line break or a quote.
fn field(s: &str) -> String {
    if s.contains(['\t', '\n', '\r', '"']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn list(values: &[String]) -> String {
    if values.len() == 1 {
        values[0].clone()
    } else {
        let quoted: Vec<String> = values.iter().map(|v| format!("'{v}'")).collect();
        format!("[{}]", quoted.join(", "))
    }
}

/// The dataset name of a split's TSV: `ChronoGraphBench_{split}`.
pub fn dataset_name(split: Split) -> String {
    format!("ChronoGraphBench_{split}")
}

/// Writes `bundle` (read from `source`) in the `vlmevalkit` form into the new folder `out`,
/// with prompts in `style`.
pub fn write(
    source: &Path,
    bundle: &Bundle,
    out: &Path,
    style: Style,
) -> Result<Summary, BundleError> {
    let staged = crate::begin(source, out)?;
    let dir = staged.path();
    let mut summary = Summary::default();
    let files = read_media(source, bundle)?;
    let fps = bundle.frame_rates();
    for split in Split::ALL {
        let items: Vec<_> = bundle.items.iter().filter(|b| b.split == *split).collect();
        if items.is_empty() {
            continue;
        }
        let tsv = SplitTsv {
            files: &files,
            fps: &fps,
            style,
        }
        .write(&items, &mut summary);
        let path = dir.join(format!("{}.tsv", dataset_name(*split)));
        std::fs::write(&path, tsv.text).map_err(|e| BundleError::write(&path, e))?;
        summary.rows.insert(*split, tsv.rows);
    }
    let datasets: Vec<String> = summary
        .rows
        .keys()
        .map(|s| format!("\"{}\": \"\"", dataset_name(*s)))
        .collect();
    let hook = HOOK
        .replace("@STYLE@", style.as_str())
        .replace("@DATASETS@", &datasets.join(", "));
    let path = dir.join("chronograph_vlmeval.py");
    std::fs::write(&path, hook).map_err(|e| BundleError::write(&path, e))?;
    staged.finish()?;
    Ok(summary)
}

/// Every file the protocol shows, read once: by bundle path, its base64 and the name it is
/// served under.
fn read_media(
    source: &Path,
    bundle: &Bundle,
) -> Result<HashMap<String, (String, String)>, BundleError> {
    let wanted: BTreeSet<String> = bundle
        .items
        .iter()
        .flat_map(|b| b.item.input.frames.iter().chain(b.item.input.image.iter()))
        .filter(|p| !p.is_empty() && bundle.media.contains(*p))
        .cloned()
        .collect();
    let mut files: HashMap<String, (String, String)> = HashMap::new();
    bundle::for_each_media(source, bundle, &wanted, |rel, reader| {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(reader, &mut bytes).map_err(|e| error(source, e))?;
        let digest = {
            use sha2::Digest;
            hex::encode(sha2::Sha256::digest(&bytes))
        };
        let encoded = base64::engine::general_purpose::STANDARD.encode(&bytes);
        files.insert(rel.to_string(), (encoded, media_name(&digest, rel)));
        Ok(())
    })?;
    Ok(files)
}

/// What one split's TSV is written from: the media read, the samples' frame rates and the
/// prompt style.
struct SplitTsv<'a> {
    files: &'a HashMap<String, (String, String)>,
    fps: &'a HashMap<&'a str, f64>,
    style: Style,
}

/// One split's TSV and how many rows it has.
struct Written {
    text: String,
    rows: usize,
}

impl SplitTsv<'_> {
    /// The protocol's media of an item, or nothing for `blind`.
    fn listed(&self, b: &BenchItem) -> Vec<protocol::MediaInput> {
        match self.style {
            Style::Blind => Vec::new(),
            Style::Direct | Style::Think | Style::Graph => {
                protocol::media(&b.item, &|_| String::new())
            }
        }
    }

    /// The held files an item shows: their base64 and their names.
    fn shown(&self, b: &BenchItem) -> Vec<(String, String)> {
        self.listed(b)
            .into_iter()
            .filter_map(|m| self.files.get(&m.path).cloned())
            .collect()
    }

    /// The TSV of a split's items; items without media in a split with media are left out
    /// and counted in `summary`.
    fn write(&self, items: &[&BenchItem], summary: &mut Summary) -> Written {
        // Whether any item shows a held file, without copying its base64 to find out.
        let with_media = items.iter().any(|b| {
            self.listed(b)
                .iter()
                .any(|m| self.files.contains_key(&m.path))
        });
        let mut tsv = header(with_media).join("\t");
        tsv.push('\n');
        let mut rows = 0;
        for (index, b) in items.iter().enumerate() {
            let media = self.shown(b);
            if with_media && media.is_empty() {
                summary.without_media += 1;
                continue;
            }
            let mut cells = vec![index.to_string(), b.item.id.clone()];
            if with_media {
                let (images, names): (Vec<String>, Vec<String>) = media.into_iter().unzip();
                cells.push(list(&images));
                cells.push(list(&names));
            }
            cells.extend(self.text_cells(b));
            let line: Vec<String> = cells.iter().map(|c| field(c)).collect();
            tsv.push_str(&line.join("\t"));
            tsv.push('\n');
            rows += 1;
        }
        Written { text: tsv, rows }
    }

    /// An item's cells after its media, `question` to `prompt`.
    fn text_cells(&self, b: &BenchItem) -> [String; 11] {
        let item = &b.item;
        let dims = item.target.as_ref().map(Dims::of);
        let prompt = crate::prompt(b, self.fps.get(b.item.sample.as_str()).copied(), self.style);
        let choice = |i: usize| {
            item.choices
                .as_ref()
                .map_or(String::new(), |c| c[i].clone())
        };
        [
            item.question.clone(),
            choice(0),
            choice(1),
            choice(2),
            choice(3),
            match (b.split, item.answer) {
                (Split::Eval, _) | (_, None) => String::new(),
                (_, Some(letter)) => letter.as_char().to_string(),
            },
            format!("{}.{}", item.setting, item.category),
            item.template.clone(),
            b.split.to_string(),
            match dims {
                None => String::new(),
                Some(Dims::Two) => "2".into(),
                Some(Dims::Three) => "3".into(),
            },
            prompt.text,
        ]
    }
}

/// The TSV's columns; `image` and `image_path` only in a split with media.
fn header(with_media: bool) -> Vec<&'static str> {
    let mut header = vec!["index", "item"];
    if with_media {
        header.extend(["image", "image_path"]);
    }
    header.extend([
        "question",
        "A",
        "B",
        "C",
        "D",
        "answer",
        "category",
        "l2-category",
        "split",
        "dims",
        "prompt",
    ]);
    header
}
