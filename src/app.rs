//! The application `chronograph serve` runs, built from the configuration: it owns what a
//! running server holds (the lock that keeps a second writer off a SQLite database, the store
//! behind the service, the HTTP and gRPC listeners) and the demo loader it starts beside them.
//! `Application::build` does everything that can fail before a request is answered (so a
//! command reports it and exits); `run_until_stopped` serves until the shutdown future
//! completes, then cancels or joins the demo loader and closes the store. `server::run` is
//! the part that serves, which tests call with their own listeners.

use crate::config::Config;
use crate::error::Error;
use crate::service::Service;
use crate::store::{Location, Store};
use std::future::Future;
use std::io::Write;
use std::net::SocketAddr;
use std::path::Path;
use tokio::net::TcpListener;

/// Why the application did not start or stopped with an error.
#[derive(Debug)]
pub enum AppError {
    /// A use case or the store failed (opening the database, preparing it).
    Service(Error),
    /// Anything else, said in full: a lock, a listener, the server itself.
    Failed(String),
}

impl From<Error> for AppError {
    fn from(e: Error) -> Self {
        AppError::Service(e)
    }
}

impl From<crate::store::StoreError> for AppError {
    fn from(e: crate::store::StoreError) -> Self {
        AppError::Service(e.into())
    }
}

/// A server ready to serve: its database locked (SQLite, unless read-only), its store prepared
/// and its two listeners bound.
pub struct Application {
    service: Service,
    database: Location,
    http: TcpListener,
    grpc: TcpListener,
    http_addr: SocketAddr,
    grpc_addr: SocketAddr,
    /// Held until the application is dropped: the operating system releases it however the
    /// process ends.
    _serve_lock: Option<std::fs::File>,
}

impl Application {
    /// Locks the database, opens and prepares the store and binds both listeners, in that
    /// order: a second server on the same file is refused before it touches anything.
    pub async fn build(config: Config) -> Result<Application, AppError> {
        // One writing server per database file, held until this process ends (however it
        // ends). On PostgreSQL any number of servers write: the rules live in its transactions.
        let database = config.database.location().map_err(AppError::Failed)?;
        let serve_lock = match &database {
            Location::Sqlite(path) if !config.server.read_only => Some(serve_lock(path)?),
            Location::Sqlite(_) | Location::Postgres(_) => None,
        };
        let store = Store::connect_with_progress(&database, &tell_progress).await?;
        let service = Service::new(store, config.clone());
        service.prepare().await?;
        let (http, http_addr) = bind(&config.server.http_addr).await?;
        let (grpc, grpc_addr) = bind(&config.server.grpc_addr).await?;
        Ok(Application {
            service,
            database,
            http,
            grpc,
            http_addr,
            grpc_addr,
            _serve_lock: serve_lock,
        })
    }

    /// Where HTTP is served (port 0 in the configuration picks a free one).
    pub fn http_addr(&self) -> SocketAddr {
        self.http_addr
    }

    /// Where gRPC is served.
    pub fn grpc_addr(&self) -> SocketAddr {
        self.grpc_addr
    }

    /// The database the application serves, as it is shown (a PostgreSQL URL without its
    /// password).
    pub fn database(&self) -> &Location {
        &self.database
    }

    /// Serves until `shutdown` completes, with the demo loading beside it; then drains the
    /// requests in flight, stops the demo load (the next start finishes one cut short) and
    /// closes the store.
    pub async fn run_until_stopped(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> Result<(), AppError> {
        let Application {
            service,
            database,
            http,
            grpc,
            http_addr,
            grpc_addr,
            _serve_lock,
        } = self;
        // The demo loads while the server already answers (/healthz live, /readyz not yet).
        let loading = tokio::spawn(load_beside(service.clone(), database, http_addr, grpc_addr));
        let served = crate::server::run(http, grpc, service.clone(), shutdown).await;
        // Cancelled and awaited: nothing of the load runs past the process's last log line.
        if !loading.is_finished() {
            loading.abort();
            tracing::warn!("shutdown: the demo load was cut short; the next start finishes it");
        }
        let _ = loading.await;
        served.map_err(|e| AppError::Failed(format!("the server stopped: {e}")))?;
        service.close().await;
        Ok(())
    }
}

/// A listener on `addr`, with the address it took.
async fn bind(addr: &str) -> Result<(TcpListener, SocketAddr), AppError> {
    let listener = TcpListener::bind(addr)
        .await
        .map_err(|e| AppError::Failed(format!("cannot listen on {addr}: {e}")))?;
    let local = listener
        .local_addr()
        .map_err(|e| AppError::Failed(e.to_string()))?;
    Ok((listener, local))
}

/// The demo loader: what runs beside a server that has just started. It sweeps the media of
/// imports that were killed, says once when the media root lacks imported media, and loads the
/// built-in demo on an empty database, telling the person at the terminal what it does.
async fn load_beside(loader: Service, database: Location, addr: SocketAddr, grpc_addr: SocketAddr) {
    // Media copied by an import that was killed, which nothing refers to.
    if !loader.server().read_only
        && let Err(e) = loader.sweep_abandoned_media().await
    {
        tracing::error!(error = %e, "abandoned import media could not be swept");
    }
    // A media root that is not the one the imports wrote to serves every frame as an
    // error: said once at start, on the terminal and in the log.
    if let Ok(missing) = loader.versions_missing_media().await
        && !missing.is_empty()
    {
        let root = loader.media_root();
        tracing::error!(media_root = %root, versions = ?missing, "the media root lacks the media of imported benchmarks");
        say!(
            "warning: the media root `{root}` lacks the media of {}: their frames and \
             images will fail; set media.root to the folder the imports copied them to",
            missing.join(", ")
        );
    }
    // What a person starting the server sees on the terminal (standard error: scripts
    // read the listening lines on standard output): what it is doing, then where to go and
    // what to do next.
    if loader.demo_pending().await.unwrap_or(false) {
        say!(
            "loading the built-in demo benchmark into {} (about 10 s the first time)...",
            database.shown()
        );
    }
    match loader.load_demo_if_empty().await {
        Ok(_) => {
            if loader.ready().await {
                say!(
                    "ready: the leaderboard is at http://{addr}/ (API under /api/v1, gRPC on \
                     {grpc_addr}); next, `chronograph team create NAME` prints a token to \
                     submit with"
                );
            } else {
                say!(
                    "serving, but not ready: no benchmark is loaded; `chronograph import \
                     BUNDLE` loads one"
                );
            }
        }
        Err(e) => tracing::error!(error = %e, "the demo benchmark could not be loaded"),
    }
}

/// The file beside a SQLite database that a writing server locks.
fn lock_path(database: &Path) -> String {
    format!("{}.serve-lock", database.display())
}

/// Whether a `chronograph serve` holds the lock of `database` now (a command that must not run
/// beside a writer, `migrate-store`, asks).
pub fn is_served(database: &Path) -> bool {
    std::fs::File::open(lock_path(database))
        .is_ok_and(|file| matches!(file.try_lock(), Err(std::fs::TryLockError::WouldBlock)))
}

/// The lock that makes a second `serve` on the same database refuse to start: two writers
/// would each hold their own caches and per-team locks. The operating system drops it when the
/// process dies, so a server killed with -9 never blocks the next start. Commands (`import`,
/// `team`, `backup`, ...) do not take it: they work beside the running server.
fn serve_lock(database: &Path) -> Result<std::fs::File, AppError> {
    use std::io::{Read, Seek};
    let path = lock_path(database);
    let mut file = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| AppError::Failed(format!("cannot open {path}: {e}")))?;
    match file.try_lock() {
        Ok(()) => {
            let _ = file.set_len(0);
            let _ = file.rewind();
            let _ = writeln!(file, "pid {}", std::process::id());
            let _ = file.flush();
            Ok(file)
        }
        Err(std::fs::TryLockError::WouldBlock) => {
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            Err(AppError::Failed(format!(
                "another `chronograph serve` ({}) is running on the database {}: one server writes \
                 to a database; start read-only replicas on a backup (server.read_only, \
                 docs/operations.md)",
                holder.trim(),
                database.display()
            )))
        }
        Err(std::fs::TryLockError::Error(e)) => {
            Err(AppError::Failed(format!("cannot lock {path}: {e}")))
        }
    }
}

/// Tells the terminal how a conversion of older stored data goes, as the commands that open a
/// store show it: a line before it starts (a large database takes a while, and nothing listens
/// meanwhile), then a line every 1,024 submissions and at the end.
pub fn tell_progress(p: crate::store::migration::Progress) {
    match p.done {
        0 => say!("converting {} {} ...", p.total, p.what),
        done => say!("  {done} of {} converted", p.total),
    }
}
