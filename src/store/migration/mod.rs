//! Migrations of stored data that SQL alone does not make: the schema changes by `migrations/`
//! (run when a store opens), and what an older schema left in a form the new code no longer
//! reads is converted here, once, reporting its progress to whoever opened the store (the
//! store itself writes nothing to a terminal).

mod packed;

/// How far a conversion has come: `done` of `total` stored submissions, and what it converts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    /// What is converted, for a person: "stored submissions to the packed form (migration 0008)".
    pub what: &'static str,
    pub done: usize,
    pub total: usize,
}

/// What a conversion's progress is told to; `Store::connect` logs it.
pub type OnProgress<'a> = &'a (dyn Fn(Progress) + Send + Sync);

/// Logs a conversion's progress (`Store::connect`'s default).
pub fn log_progress(p: Progress) {
    tracing::info!(done = p.done, total = p.total, "converting {}", p.what);
}
