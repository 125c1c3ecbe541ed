//! The service's components: each owns the section of the configuration its use cases read and
//! the caches they keep, so that `Service` is a façade over them rather than one object that
//! holds everything. The catalog keeps the scoring sets and which benchmarks are sealed, media
//! the served names of each version's files, boards the leaderboards, breakdowns, output
//! lengths and the phases' private parts, submissions the quotas, rewards the reward limits.
//!
//! Every cache is a bounded moka cache, and a miss is loaded once however many requests wait
//! for it (single-flight: `try_get_with`, or a key-level lock for the boards' generations).

mod boards;
mod catalog;
mod media;
mod rewards;
mod submissions;

pub(super) use boards::Boards;
pub(super) use catalog::Catalog;
pub(super) use media::Media;
pub use media::MediaConfig;
pub(super) use rewards::Rewards;
pub use rewards::RewardsConfig;
pub use submissions::QuotaConfig;
pub(super) use submissions::Submissions;

use crate::error::Error;
use std::sync::Arc;

/// The value of `key` in `cache`: the cached one, or the one `load` makes, made once however
/// many callers miss at once (moka's `try_get_with`); a failed load is not kept, and each
/// waiter gets its error with its kind (`unshared`).
pub(super) async fn cached<K, V>(
    cache: &moka::future::Cache<K, V>,
    key: K,
    load: impl std::future::Future<Output = crate::error::Result<V>>,
) -> crate::error::Result<V>
where
    K: std::hash::Hash + Eq + Send + Sync + 'static,
    V: Clone + Send + Sync + 'static,
{
    cache.try_get_with(key, load).await.map_err(unshared)
}

/// A load's error as one of its waiters gets it: moka hands each waiter the same `Arc`, and the
/// transports map an `Error` by its kind, so the kind is kept (a `NotFound` stays a 404). The
/// last holder takes the error itself; the others get a copy, an internal error's cause shared.
pub(super) fn unshared(e: Arc<Error>) -> Error {
    let e = match Arc::try_unwrap(e) {
        Ok(e) => return e,
        Err(shared) => shared,
    };
    match &*e {
        Error::BadRequest(m) => Error::BadRequest(m.clone()),
        Error::Unauthenticated => Error::Unauthenticated,
        Error::Forbidden(m) => Error::Forbidden(m.clone()),
        Error::NotFound(m) => Error::NotFound(m.clone()),
        Error::Conflict(m) => Error::Conflict(m.clone()),
        Error::Invalid { message, details } => Error::invalid(message.clone(), details.clone()),
        Error::QuotaExceeded {
            message,
            retry_after,
        } => Error::QuotaExceeded {
            message: message.clone(),
            retry_after: *retry_after,
        },
        Error::LimitExceeded(m) => Error::LimitExceeded(m.clone()),
        Error::StorageFull(m) => Error::StorageFull(m.clone()),
        // An internal error: its text and chain of sources are kept for the log.
        Error::Internal(_) => Error::Internal(Box::new(SharedCause(e))),
    }
}

/// An error shared by the waiters of one load, as the cause of an internal error: it reads as
/// the error it holds, and an internal one's chain goes on with its cause's sources.
#[derive(Debug)]
struct SharedCause(Arc<Error>);

impl std::fmt::Display for SharedCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

impl std::error::Error for SharedCause {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match &*self.0 {
            // The error's own text is its cause's: the chain goes on from the cause's source.
            Error::Internal(cause) => cause.source(),
            other => other.source(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_shared_error_keeps_its_kind() {
        let e = Arc::new(Error::NotFound("no version `x`".into()));
        let _other_waiter = e.clone();
        match unshared(e) {
            Error::NotFound(m) => assert_eq!(m, "no version `x`"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_shared_internal_error_keeps_its_text_and_chain() {
        let e = Arc::new(Error::internal_while("database", "disk I/O error"));
        let _other_waiter = e.clone();
        let Error::Internal(cause) = unshared(e) else {
            panic!("not internal")
        };
        assert_eq!(cause.to_string(), "database");
        let source = std::error::Error::source(&*cause).map(ToString::to_string);
        assert_eq!(source.as_deref(), Some("disk I/O error"));
    }
}
