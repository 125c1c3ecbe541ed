//! The `chronograph` binary as a child process: its command on a temporary folder, a server
//! started from it with the addresses it prints, and the helpers of its gRPC and streaming
//! tests.

use super::binary;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};

/// The `chronograph` binary working on a database and media root in `dir`, listening on port 0.
pub fn command(dir: &Path) -> Command {
    let mut c = Command::new(binary());
    c.current_dir(dir)
        .env("CHRONOGRAPH__DATABASE__PATH", dir.join("cg.db"))
        .env("CHRONOGRAPH__MEDIA__ROOT", dir.join("media"))
        .env("CHRONOGRAPH__SERVER__HTTP_ADDR", "127.0.0.1:0")
        .env("CHRONOGRAPH__SERVER__GRPC_ADDR", "127.0.0.1:0")
        .env("CHRONOGRAPH__QUOTAS__EVAL_PER_DAY", "100000")
        .env("CHRONOGRAPH__QUOTAS__EVAL_TOTAL", "100000")
        // Tests submit one case's predictions many times; tests/security.rs checks the rule.
        .env("CHRONOGRAPH__QUOTAS__EVAL_MIN_CHANGED", "0")
        .env("CHRONOGRAPH__LOG__LEVEL", "warn")
        .env("CHRONOGRAPH__DEMO__LOAD", "false");
    // The built-in defaults: `dir` holds no config.toml, and a `--config` naming a file that
    // is not there is refused.
    c
}

/// The `chronograph` binary working in `dir` (as `command`) on the database at `url`
/// (`postgres://…` or `sqlite://…`) instead of the file in `dir`.
pub fn command_on(dir: &Path, url: &str) -> Command {
    let mut c = command(dir);
    c.env("CHRONOGRAPH__DATABASE__URL", url);
    c
}

/// Runs `chronograph serve` in `dir`; returns the process and its HTTP base URL.
pub fn start_server(dir: &Path) -> (Child, String) {
    let (child, http, _) = start_server_with_grpc(dir);
    (child, http)
}

/// Runs `chronograph serve` in `dir`; returns the process and its HTTP and gRPC base URLs
/// (from the two lines it prints first).
pub fn start_server_with_grpc(dir: &Path) -> (Child, String, String) {
    spawn_server(command(dir))
}

/// Runs `serve` with a prepared command; returns the process and its HTTP and gRPC base URLs.
pub fn spawn_server(mut command: Command) -> (Child, String, String) {
    let mut child = command
        .arg("serve")
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    let mut read = |prefix: &str| {
        let mut line = String::new();
        out.read_line(&mut line).unwrap();
        line.trim()
            .strip_prefix(prefix)
            .expect("an address line")
            .to_string()
    };
    let http = read("listening on ");
    let grpc = read("grpc on ");
    (child, http, grpc)
}

/// A gRPC request carrying `token` as its bearer token.
pub fn authorized<T>(message: T, token: &str) -> tonic::Request<T> {
    let mut r = tonic::Request::new(message);
    r.metadata_mut()
        .insert("authorization", format!("Bearer {token}").parse().unwrap());
    r
}

/// Reads from `tcp` until it closes or `within` passes; the bytes read, and whether it closed.
pub async fn read_until_closed(
    tcp: &mut tokio::net::TcpStream,
    within: std::time::Duration,
) -> (Vec<u8>, bool) {
    use tokio::io::AsyncReadExt;
    let mut got = Vec::new();
    let deadline = tokio::time::Instant::now() + within;
    loop {
        let mut buf = [0u8; 4096];
        match tokio::time::timeout_at(deadline, tcp.read(&mut buf)).await {
            Ok(Ok(0)) | Ok(Err(_)) => return (got, true),
            Ok(Ok(n)) => got.extend_from_slice(&buf[..n]),
            Err(_) => return (got, false),
        }
    }
}
