//! A load client for RewardService: rollouts per second through `Score` at a batch size, or
//! through `ScoreStream`, with latency percentiles per call. Rollouts are the raw completions
//! (full graph traces) of the workload's predictions (examples/workload.rs with split `rl`).
//!
//!     cargo run --release --example reward_load -- ADDR TOKEN PREDICTIONS.jsonl BATCH CONCURRENCY SECONDS [stream]

use chronograph::grpc::pb;
use pb::reward_service_client::RewardServiceClient;
use std::time::{Duration, Instant};
use tonic::metadata::MetadataValue;

fn request(rollouts: &[pb::Rollout], batch: usize, at: usize) -> pb::ScoreRequest {
    pb::ScoreRequest {
        benchmark: "workload".into(),
        rollouts: (0..batch)
            .map(|k| rollouts[(at + k) % rollouts.len()].clone())
            .collect(),
        weights: None,
        coord_mode: "norm01".into(),
        version: Default::default(),
    }
}

fn percentile(sorted: &[Duration], q: f64) -> Duration {
    sorted[((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

#[tokio::main]
async fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (addr, token, path) = (args[1].clone(), args[2].clone(), &args[3]);
    let batch: usize = args[4].parse()?;
    let concurrency: usize = args[5].parse()?;
    let seconds: u64 = args[6].parse()?;
    let stream = args.get(7).is_some_and(|a| a == "stream");
    let rollouts: Vec<pb::Rollout> = std::fs::read_to_string(path)?
        .lines()
        .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .filter_map(|v| {
            Some(pb::Rollout {
                item: v["item"].as_str()?.to_string(),
                completion: v.get("output")?.as_str()?.to_string(),
            })
        })
        .collect();
    let channel = tonic::transport::Channel::from_shared(addr)?
        .connect()
        .await?;
    let bearer: MetadataValue<_> = format!("Bearer {token}").parse()?;
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let mut tasks = Vec::new();
    for t in 0..concurrency {
        let (channel, bearer, rollouts) = (channel.clone(), bearer.clone(), rollouts.clone());
        tasks.push(tokio::spawn(async move {
            let mut client = RewardServiceClient::new(channel).max_decoding_message_size(64 << 20);
            let mut latencies = Vec::new();
            let mut at = t * 997;
            if stream {
                let (tx, rx) = tokio::sync::mpsc::channel(1);
                let mut req = tonic::Request::new(tokio_stream::wrappers::ReceiverStream::new(rx));
                req.metadata_mut().insert("authorization", bearer.clone());
                tx.send(request(&rollouts, batch, at)).await.unwrap();
                let mut replies = client.score_stream(req).await.unwrap().into_inner();
                let mut sent = Instant::now();
                while let Some(reply) = replies.message().await.unwrap() {
                    assert_eq!(reply.rewards.len(), batch);
                    latencies.push(sent.elapsed());
                    if Instant::now() >= deadline {
                        break;
                    }
                    at += batch;
                    sent = Instant::now();
                    tx.send(request(&rollouts, batch, at)).await.unwrap();
                }
            } else {
                while Instant::now() < deadline {
                    let mut req = tonic::Request::new(request(&rollouts, batch, at));
                    req.metadata_mut().insert("authorization", bearer.clone());
                    let sent = Instant::now();
                    let reply = client.score(req).await.unwrap().into_inner();
                    assert_eq!(reply.rewards.len(), batch);
                    latencies.push(sent.elapsed());
                    at += batch;
                }
            }
            latencies
        }));
    }
    let started = Instant::now();
    let mut latencies = Vec::new();
    for t in tasks {
        latencies.extend(t.await?);
    }
    let elapsed = started.elapsed().as_secs_f64();
    latencies.sort();
    let scored = latencies.len() * batch;
    println!(
        "{} batch {batch} x{concurrency}: {} calls, {:.0} rollouts/s, p50 {:.2} ms, p99 {:.2} ms",
        if stream { "ScoreStream" } else { "Score" },
        latencies.len(),
        scored as f64 / elapsed,
        percentile(&latencies, 0.5).as_secs_f64() * 1e3,
        percentile(&latencies, 0.99).as_secs_f64() * 1e3,
    );
    Ok(())
}
