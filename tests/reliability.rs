//! The deadline rush, bounded for CI: 200 concurrent clients read item pages, single items and
//! the leaderboard, submit as four teams and call the reward service against one real server,
//! over loopback. No request may fail and no acknowledged submission may be lost. The long
//! version is `examples/mixed_load.rs` (docs/benchmarks.md).

use chronograph_testkit as common;

use common::load::{self, Load};
use std::time::Duration;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_hundred_clients_mixing_every_kind_of_request_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let tokens = common::import_with_teams(dir.path(), "case-101", 4);
    let (mut server, http, grpc) = common::start_server_with_grpc(dir.path());
    let report = load::run(Load {
        http: http.clone(),
        grpc,
        tokens,
        clients: 200,
        duration: Duration::from_secs(8),
        batch: 16,
        predictions: 20,
    })
    .await;
    println!("{}", report.table());
    for (kind, k) in &report.kinds {
        assert!(
            k.errors.is_empty(),
            "{kind}: {:?}",
            &k.errors[..k.errors.len().min(5)]
        );
        assert!(!k.latencies.is_empty(), "no {kind} request ran");
    }
    assert_eq!(report.kinds.len(), 5, "{:?}", report.kinds.keys());
    assert!(!report.acknowledged.is_empty());
    let lost = load::lost(&http, &report.acknowledged).await;
    assert!(lost.is_empty(), "lost: {lost:?}");
    let ready = reqwest::get(format!("{http}/readyz")).await.unwrap();
    assert_eq!(ready.status(), 200, "the server is still up");
    server.kill().unwrap();
    server.wait().unwrap();
}
