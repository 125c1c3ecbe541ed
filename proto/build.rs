//! Compiles proto/chronograph/v1/*.proto with protox (no system protoc), generates the tonic
//! services, and writes the encoded descriptor set for server reflection. It also reruns when a
//! migration is added, so that `sqlx::migrate!` (src/store/mod.rs), which embeds migrations/ at
//! compile time, sees it: without this an incremental build kept serving the old schema.

use prost::Message;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let files = ["benchmark", "leaderboard", "submission", "reward"]
        .map(|f| format!("proto/chronograph/v1/{f}.proto"));
    println!("cargo:rerun-if-changed=proto");
    println!("cargo:rerun-if-changed=migrations");
    for f in &files {
        println!("cargo:rerun-if-changed={f}");
    }
    let fds = protox::compile(&files, ["proto"])?;
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    std::fs::write(out.join("chronograph_descriptor.bin"), fds.encode_to_vec())?;
    tonic_prost_build::configure()
        .build_client(true)
        .build_server(true)
        .compile_fds(fds)?;
    Ok(())
}
