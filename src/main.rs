//! The `chronograph` binary: everything it does lives in the library, see `cli`.

// jemalloc: scoring allocates many small short-lived buffers, where it is as fast as mimalloc
// (benches/scoring.rs), and a server keeps far less resident memory after a load than with
// mimalloc or the system allocator (docs/benchmarks.md § Memory).
#[global_allocator]
static ALLOCATOR: tikv_jemallocator::Jemalloc = tikv_jemallocator::Jemalloc;

/// jemalloc's options, read when it starts (before `main`): a background thread returns
/// freed pages to the system a second after they were last used, so that a server's resident
/// memory comes back down after a burst. `MALLOC_CONF` in the environment overrides them.
#[unsafe(export_name = "malloc_conf")]
pub static MALLOC_CONF: &u8 = &b"background_thread:true,dirty_decay_ms:1000,muzzy_decay_ms:0\0"[0];

fn main() -> std::process::ExitCode {
    chronograph::cli::run()
}
