//! The mixed load of docs/benchmarks.md against a running server: CLIENTS concurrent clients
//! for SECONDS, reading item pages, items and the leaderboard, submitting (one team per token)
//! and calling the reward service; then it checks that every acknowledged submission is stored
//! with its row. Prints p50/p99 per kind as a Markdown table; exits 1 on any error or loss.
//!
//!     cargo run --release --example mixed_load -- HTTP GRPC CLIENTS SECONDS TOKEN [TOKEN...]

use chronograph_testkit::load;

use std::time::Duration;

#[tokio::main]
async fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 5 {
        eprintln!("usage: mixed_load HTTP GRPC CLIENTS SECONDS TOKEN [TOKEN...]");
        std::process::exit(2);
    }
    let report = load::run(load::Load {
        http: args[0].clone(),
        grpc: args[1].clone(),
        clients: args[2].parse().expect("CLIENTS"),
        duration: Duration::from_secs(args[3].parse().expect("SECONDS")),
        tokens: args[4..].to_vec(),
        batch: 16,
        predictions: 50,
    })
    .await;
    print!("{}", report.table());
    let lost = load::lost(&args[0], &report.acknowledged).await;
    println!(
        "{} submissions acknowledged, {} lost; {} errors in {:.1} s",
        report.acknowledged.len(),
        lost.len(),
        report.errors(),
        report.elapsed.as_secs_f64()
    );
    for (kind, k) in &report.kinds {
        for e in k.errors.iter().take(3) {
            eprintln!("{kind}: {e}");
        }
    }
    if report.errors() > 0 || !lost.is_empty() {
        std::process::exit(1);
    }
}
