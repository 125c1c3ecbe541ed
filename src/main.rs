//! The `chronograph` binary: everything it does lives in the library, see `cli`.

// mimalloc: scoring allocates many small short-lived buffers; it is ~15% faster than the
// system allocator there (docs/benchmarks.md).
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> std::process::ExitCode {
    chronograph::cli::run()
}
