//! The commands that bring data into a store: `import` validates a bundle and imports it in
//! one transaction with its media; `migrate-store` copies a whole deployment into a new,
//! empty store (SQLite to PostgreSQL or back).

use super::Failure;
use super::manage::{location, open_service};
use super::offline::load_bundle;
use crate::bundle::{self, Bundle, BundleError};
use crate::config::Config;
use crate::service::SceneRule;
use crate::store::{Location, Store};
use std::path::Path;

pub(super) async fn import(
    config: &Config,
    path: &Path,
    allow_shared_scenes: bool,
) -> Result<(), Failure> {
    let spinner = indicatif::ProgressBar::new_spinner();
    spinner.set_message(format!("validating {}", path.display()));
    spinner.enable_steady_tick(std::time::Duration::from_millis(120));
    // The split rule is checked before the database is opened, so a refused bundle leaves no
    // database file behind.
    let file = if chronograph_export::hf::is_hf(path) {
        "data/samples/"
    } else {
        "samples.jsonl"
    };
    let scenes = if allow_shared_scenes {
        SceneRule::Allowed
    } else {
        SceneRule::Checked { file }
    };
    let (bundle, shared) = match load_checked(path, file, allow_shared_scenes) {
        Ok(loaded) => loaded,
        Err(e) => {
            spinner.finish_and_clear();
            return Err(e.into());
        }
    };
    let service = open_service(config).await?;
    spinner.finish_and_clear();
    if shared > 0 {
        let (n, have) = if shared == 1 {
            ("scene", "has")
        } else {
            ("scenes", "have")
        };
        say!("note: {shared} {n} {have} samples in more than one split (--allow-shared-scenes)");
    }
    let bar = indicatif::ProgressBar::new(bundle.media.len() as u64).with_style(
        indicatif::ProgressStyle::with_template("copying media {bar:30} {pos}/{len} files")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let missing = bundle::referenced_media(&bundle)
        .into_iter()
        .filter(|p| !bundle.media.contains(p))
        .count();
    let version = service
        .import_bundle(path, &bundle, scenes, |_| bar.inc(1))
        .await
        .map_err(Failure::from)?;
    bar.finish_and_clear();
    if missing > 0 {
        say!("note: {missing} media paths the records name are not in the bundle");
    }
    warn_of_leaks(&bundle);
    say!(
        "{} samples, {} items, {} media files",
        bundle.samples.len(),
        bundle.items.len(),
        bundle.media.len()
    );
    if !version.current {
        say!(
            "note: `{id}` version `{v}` is not current: requests that name no version are still \
             served the current one; `chronograph benchmark promote {id} {v}` makes it current",
            id = version.benchmark,
            v = version.version
        );
    }
    println!("imported {} {}", version.benchmark, version.version);
    Ok(())
}

/// The bundle, validated, with how many scenes have samples in more than one split; such a
/// bundle is refused unless `allow_shared_scenes`. `file` names the samples in the errors.
fn load_checked(
    path: &Path,
    file: &str,
    allow_shared_scenes: bool,
) -> Result<(Bundle, usize), BundleError> {
    let b = load_bundle(path)?;
    let shared = bundle::shared_scenes(&b.samples, file);
    if shared.is_empty() || allow_shared_scenes {
        Ok((b, shared.len()))
    } else {
        Err(BundleError::Invalid(shared))
    }
}

/// Says which eval planning items have their outcome frame listed by another eval item (the
/// first three of them): the server serves that frame, so the outcome can be seen.
fn warn_of_leaks(bundle: &Bundle) {
    let leaks = bundle::outcome_leaks(bundle);
    if leaks.is_empty() {
        return;
    }
    let named: Vec<String> = leaks
        .iter()
        .take(3)
        .map(|l| {
            format!(
                "{} (its next frame {}, listed by {})",
                l.item, l.frame, l.shown_by
            )
        })
        .collect();
    let more = match leaks.len() {
        n if n > 3 => format!(", and {} more", n - 3),
        _ => String::new(),
    };
    say!(
        "warning: {} eval planning item{} outcome frame listed by another eval item, \
         which the server serves: {}{more}; see docs/data.md § Outcome frames",
        leaks.len(),
        if leaks.len() == 1 {
            " has its"
        } else {
            "s have their"
        },
        named.join(", ")
    );
}

pub(super) async fn migrate_store(
    config: &Config,
    from: Option<String>,
    to: Option<String>,
) -> Result<(), Failure> {
    let named = |url: Option<String>| match url {
        Some(url) => Ok(Location::parse(&url)?),
        None => location(config),
    };
    if from.is_none() && to.is_none() {
        return Err(Failure::Failed(
            "name --from or --to (or both); the one left out is the configured database".into(),
        ));
    }
    let (from, to) = (named(from)?, named(to)?);
    if from == to {
        return Err(Failure::Failed(
            "--from and --to name the same store; name a new, empty one as --to".into(),
        ));
    }
    if let Location::Sqlite(path) = &from
        && !path.exists()
    {
        return Err(Failure::Failed(format!(
            "--from {}: there is no such database file",
            path.display()
        )));
    }
    // A server writing to the source would add what the copy misses: refuse while one runs.
    if let Location::Sqlite(path) = &from
        && crate::app::is_served(path)
    {
        return Err(Failure::Failed(format!(
            "a `chronograph serve` is running on {}: stop it first, so that nothing it stores \
             after the copy is lost",
            path.display()
        )));
    }
    let source = Store::connect_with_progress(&from, &crate::app::tell_progress).await?;
    let target = Store::connect_with_progress(&to, &crate::app::tell_progress).await?;
    let bar = indicatif::ProgressBar::new_spinner();
    let copied = source
        .copy_into(&target, |table, rows| {
            bar.set_message(format!("copying {table}: {rows} rows"));
            bar.tick();
        })
        .await;
    bar.finish_and_clear();
    source.close().await;
    target.close().await;
    let copied = copied?;
    for (table, rows) in &copied {
        say!("{table:<20} {rows:>8} rows");
    }
    say!(
        "copied {} into {}; point database.url at it",
        from.shown(),
        to.shown()
    );
    Ok(())
}
