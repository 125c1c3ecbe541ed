//! The `chronograph` binary: everything it does lives in the library, see `cli`.

fn main() -> std::process::ExitCode {
    chronograph::cli::run()
}
