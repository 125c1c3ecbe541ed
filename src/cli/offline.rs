//! The offline commands that need no database and no server: `demo` writes the demo bundle,
//! `prompt --bundle` prints an item's prompt as the server would serve it, and `export` writes
//! a bundle in the forms other tools read. `score` (its own module) is offline too, and reads
//! its bundle here.

use super::{ExportArgs, ExportFormat, Failure, print_out};
use crate::bundle::{self, Bundle};
use crate::domain::CoordMode;
use std::io::Write;
use std::path::Path;

/// Reads and validates a bundle in the plain form or the `hf` form.
pub(super) fn load_bundle(path: &Path) -> Result<bundle::Bundle, bundle::BundleError> {
    if chronograph_export::hf::is_hf(path) {
        // Errors name the parquet file and row a record came from.
        let (raw, origins) = chronograph_export::hf::read_mapped(path)?;
        bundle::validate(raw).map_err(|errors| {
            bundle::BundleError::Invalid(errors.into_iter().map(|e| origins.locate(e)).collect())
        })
    } else {
        bundle::load(path)
    }
}

pub(super) fn export(args: &ExportArgs) -> Result<(), Failure> {
    let bundle = load_bundle(&args.bundle)?;
    if args.eval_truth && args.format != ExportFormat::Hf {
        return Err(Failure::Failed(
            "--eval-truth is for --format hf alone: the other forms never carry the eval truth"
                .into(),
        ));
    }
    match args.format {
        ExportFormat::Hf => export_hf(args, &bundle),
        ExportFormat::Vlmevalkit => export_vlmevalkit(args, &bundle),
        ExportFormat::LmmsEval => export_lmms(args, &bundle),
        ExportFormat::Sft => export_sft(args, &bundle),
    }
}

/// `hf`: a Hugging Face datasets folder, which `import` reads back.
fn export_hf(args: &ExportArgs, bundle: &Bundle) -> Result<(), Failure> {
    let summary = chronograph_export::hf::write(&args.bundle, bundle, &args.out, args.eval_truth)?;
    let counts = |m: &std::collections::BTreeMap<crate::domain::Split, usize>| {
        m.iter()
            .map(|(s, n)| format!("{s} {n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if summary.shared_with_eval > 0 && !args.eval_truth {
        say!(
            "warning: {} media files are named by both an eval row and an sft or rl row: \
             the open row shows the file's bundle path, which tells its sample and time, \
             beside the eval row's content name (the server shows the same)",
            summary.shared_with_eval
        );
    }
    say!(
        "wrote {}: items ({}), samples ({}), {} media files{}",
        args.out.display(),
        counts(&summary.items),
        counts(&summary.samples),
        summary.media,
        if args.eval_truth {
            "; it holds the eval truth: do not publish it"
        } else {
            "; eval rows without their truth"
        }
    );
    Ok(())
}

/// `vlmevalkit`: one TSV per split and a dataset class that scores with chronograph.
fn export_vlmevalkit(args: &ExportArgs, bundle: &Bundle) -> Result<(), Failure> {
    let summary =
        chronograph_export::vlmevalkit::write(&args.bundle, bundle, &args.out, args.style)?;
    let rows: Vec<String> = summary
        .rows
        .iter()
        .map(|(s, n)| {
            format!(
                "{} ({n} rows)",
                chronograph_export::vlmevalkit::dataset_name(*s)
            )
        })
        .collect();
    say!(
        "wrote {}: {}; chronograph_vlmeval.py",
        args.out.display(),
        rows.join(", ")
    );
    if summary.without_media > 0 {
        say!(
            "note: {} items without media were left out (VLMEvalKit needs an image in every row of a split that has images)",
            summary.without_media
        );
    }
    Ok(())
}

/// `lmms-eval`: the `hf` form with lmms-eval tasks inside it, and how to run them.
fn export_lmms(args: &ExportArgs, bundle: &Bundle) -> Result<(), Failure> {
    let summary = chronograph_export::lmms::write(&args.bundle, bundle, &args.out, args.style)?;
    let tasks: Vec<String> = summary
        .items
        .keys()
        .map(|s| format!("chronograph_{s}"))
        .collect();
    let tasks_dir = format!("{}/{}", args.out.display(), chronograph_export::lmms::TASKS);
    say!(
        "wrote {}: the hf form (eval rows without their truth) and the tasks {} in {tasks_dir}\n\
         run one split per lmms-eval run (docs/research.md § lmms-eval), sft or rl scored \
         against the benchmark's bundle:\n  \
         CHRONOGRAPH_BUNDLE=BUNDLE lmms-eval --model MODEL --include_path {tasks_dir} \
         --tasks chronograph_rl --batch_size 1 --output_path DIR --verbosity DEBUG\n\
         eval, submitted to the server (one eval submission):\n  \
         CHRONOGRAPH_SERVER=URL CHRONOGRAPH_TOKEN=TOKEN CHRONOGRAPH_MODEL=NAME lmms-eval \
         --model MODEL --include_path {tasks_dir} --tasks chronograph_eval --batch_size 1 \
         --output_path DIR --verbosity DEBUG",
        args.out.display(),
        tasks.join(", "),
    );
    Ok(())
}

/// `sft`: the sft split as chat-format SFT targets.
fn export_sft(args: &ExportArgs, bundle: &Bundle) -> Result<(), Failure> {
    let summary = chronograph_export::sft::write(&args.bundle, bundle, &args.out)?;
    say!(
        "wrote {}: {} conversations, {} media files",
        args.out.display(),
        summary.conversations,
        summary.media
    );
    if summary.without_trace > 0 {
        say!(
            "note: {} sft items have no reference trace and were left out",
            summary.without_trace
        );
    }
    Ok(())
}
pub(super) fn prompt(
    path: &Path,
    id: &str,
    style: crate::protocol::Style,
    coord_mode: CoordMode,
    json: bool,
) -> Result<(), Failure> {
    let bundle = load_bundle(path)?;
    let found = bundle
        .items
        .iter()
        .find(|b| b.item.id == id)
        .ok_or_else(|| Failure::Failed(format!("the bundle has no item `{id}`")))?;
    // The names the server would serve the item's media under, from their content.
    let input = &found.item.input;
    let wanted: std::collections::BTreeSet<String> = input
        .frames
        .iter()
        .chain(input.image.iter())
        .filter(|p| !p.is_empty())
        .cloned()
        .collect();
    let digests = crate::bundle::media_digests(path, &bundle, &wanted)?;
    let names: std::collections::HashMap<String, String> = digests
        .iter()
        .map(|(p, d)| (p.clone(), crate::protocol::media_name(d, p)))
        .collect();
    let item = if found.split == crate::domain::Split::Eval {
        // As the server shows it: an evaluation item's paths are its media's names.
        let mut public = crate::store::split_item(found)
            .map_err(|e| Failure::Failed(e.to_string()))?
            .0;
        crate::protocol::hide_media_paths(&mut public, &|p| names.get(p).cloned());
        serde_json::from_value(public).map_err(|e| Failure::Failed(e.to_string()))?
    } else {
        found.item.clone()
    };
    let frame_rates = bundle
        .samples
        .iter()
        .filter_map(|s| Some((s.id.clone(), s.media.as_ref()?.fps?)))
        .collect();
    let prompt = crate::service::render_item(
        &item,
        found.domain,
        found.item.target.as_ref().map(crate::protocol::Dims::of),
        &crate::service::MediaNames::of_bundle(names, frame_rates),
        &crate::service::BenchmarkRef {
            id: bundle.info.id.clone(),
            version: None,
        },
        (style, coord_mode),
    );
    let text = if json {
        serde_json::to_string_pretty(&prompt).map_err(|e| Failure::Failed(e.to_string()))?
    } else {
        prompt.text
    };
    print_out(|out| writeln!(out, "{text}"))
}

pub(super) fn demo(out: &Path, seed: u64) -> Result<(), Failure> {
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("generating the demo benchmark (seed {seed})"));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    let bundle = crate::demo::generate(seed);
    spinner.set_message(format!("writing {}", out.display()));
    let written = crate::demo::write(&bundle, out);
    spinner.finish_and_clear();
    written.map_err(|e| Failure::Failed(format!("cannot write {}: {e}", out.display())))?;
    say!(
        "{} samples, {} items, {} frames, {} baselines",
        bundle.samples.len(),
        bundle.items.len(),
        bundle.media.len(),
        bundle.baselines.len()
    );
    println!(
        "wrote {} {} to {}",
        bundle.info.id,
        bundle.info.version,
        out.display()
    );
    Ok(())
}
