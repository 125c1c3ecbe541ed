//! A mixed load on a live server, the deadline rush: many clients at once reading item pages,
//! single items and the leaderboard, submitting predictions as several teams, and calling the
//! reward service. Every request that is not a success counts as an error; every acknowledged
//! submission is kept so that the caller can check none was lost. Shared by
//! `tests/reliability.rs` (short run in CI) and `examples/mixed_load.rs` (the long runs of
//! docs/benchmarks.md). It needs nothing but the server's public API and team tokens: answers and
//! completions come from the `sft` and `rl` items, whose truth is public.

use chronograph::grpc::pb;
use pb::reward_service_client::RewardServiceClient;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tonic::metadata::{Ascii, MetadataValue};
use tonic::transport::Channel;

/// What to run.
#[derive(Clone, Debug)]
pub struct Load {
    pub http: String,
    pub grpc: String,
    pub tokens: Vec<String>,
    pub clients: usize,
    pub duration: Duration,
    /// Rollouts per reward call.
    pub batch: usize,
    /// Predictions per submission.
    pub predictions: usize,
}

/// Latencies and errors of one kind of request.
#[derive(Clone, Debug, Default)]
pub struct Kind {
    pub latencies: Vec<Duration>,
    pub errors: Vec<String>,
}

impl Kind {
    pub fn percentile(&self, q: f64) -> Duration {
        let mut v = self.latencies.clone();
        v.sort();
        if v.is_empty() {
            return Duration::ZERO;
        }
        v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
    }
}

/// An acknowledged submission: its team's token, id and row as the reply gave them.
#[derive(Clone, Debug)]
pub struct Acknowledged {
    pub token: String,
    pub id: String,
    pub row: Value,
}

#[derive(Debug, Default)]
pub struct Report {
    pub kinds: BTreeMap<&'static str, Kind>,
    pub acknowledged: Vec<Acknowledged>,
    pub elapsed: Duration,
}

impl Report {
    pub fn errors(&self) -> usize {
        self.kinds.values().map(|k| k.errors.len()).sum()
    }

    /// A Markdown table: requests, rate, p50, p99 and errors per kind.
    pub fn table(&self) -> String {
        let mut out = String::from(
            "| kind | requests | per second | p50 | p99 | errors |\n|---|---:|---:|---:|---:|---:|\n",
        );
        for (name, k) in &self.kinds {
            out.push_str(&format!(
                "| {name} | {} | {:.0} | {:.1} ms | {:.1} ms | {} |\n",
                k.latencies.len(),
                k.latencies.len() as f64 / self.elapsed.as_secs_f64(),
                k.percentile(0.5).as_secs_f64() * 1000.0,
                k.percentile(0.99).as_secs_f64() * 1000.0,
                k.errors.len()
            ));
        }
        out
    }
}

/// The public material the clients draw from.
struct Material {
    benchmark: String,
    eval_ids: Vec<String>,
    sft: Vec<Value>,
    rollouts: Vec<pb::Rollout>,
}

async fn all_items(http: &reqwest::Client, base: &str, benchmark: &str, split: &str) -> Vec<Value> {
    let mut out = Vec::new();
    let mut cursor: Option<String> = None;
    loop {
        let mut url = format!("{base}/api/v1/benchmarks/{benchmark}/items?split={split}&limit=500");
        if let Some(c) = &cursor {
            url.push_str(&format!("&cursor={c}"));
        }
        let page: Value = http.get(url).send().await.unwrap().json().await.unwrap();
        out.extend(page["items"].as_array().unwrap().iter().cloned());
        match page["next_cursor"].as_str() {
            Some(c) => cursor = Some(c.to_string()),
            None => return out,
        }
    }
}

/// A completion in the Graph-as-CoT format from an item's public truth.
fn completion(item: &Value) -> String {
    let trace = &item["reference"]["trace"];
    let answer = match &item["answer"] {
        Value::String(l) => l.clone(),
        _ => {
            // Grounding: the box centre.
            let t = &item["target"];
            let (min, max) = (t["min"].as_array().unwrap(), t["max"].as_array().unwrap());
            let c: Vec<f64> = min
                .iter()
                .zip(max)
                .map(|(a, b)| (a.as_f64().unwrap() + b.as_f64().unwrap()) / 2.0)
                .collect();
            serde_json::to_string(&c).unwrap()
        }
    };
    format!("<graph>{trace}</graph>\n<answer>{answer}</answer>")
}

async fn material(http: &reqwest::Client, base: &str) -> Material {
    let list: Value = http
        .get(format!("{base}/api/v1/benchmarks"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let benchmark = list["benchmarks"][0]["id"].as_str().unwrap().to_string();
    let eval_ids = all_items(http, base, &benchmark, "eval")
        .await
        .iter()
        .map(|i| i["id"].as_str().unwrap().to_string())
        .collect();
    let sft = all_items(http, base, &benchmark, "sft")
        .await
        .iter()
        .map(|i| json!({"item": i["id"], "output": completion(i)}))
        .collect();
    let rollouts = all_items(http, base, &benchmark, "rl")
        .await
        .iter()
        .map(|i| pb::Rollout {
            item: i["id"].as_str().unwrap().to_string(),
            completion: completion(i),
        })
        .collect();
    Material {
        benchmark,
        eval_ids,
        sft,
        rollouts,
    }
}

/// Runs the load and returns what it measured.
pub async fn run(load: Load) -> Report {
    let http = reqwest::Client::builder()
        .pool_max_idle_per_host(load.clients)
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    let m = Arc::new(material(&http, &load.http).await);
    let channel = Channel::from_shared(load.grpc.clone())
        .unwrap()
        .connect()
        .await
        .unwrap();
    let start = Instant::now();
    let deadline = start + load.duration;
    let mut tasks = Vec::new();
    for c in 0..load.clients {
        let client = Client::new(c, http.clone(), m.clone(), channel.clone(), load.clone());
        tasks.push(tokio::spawn(client.run(deadline)));
    }
    let mut report = Report::default();
    for t in tasks {
        let (kinds, acknowledged) = t.await.unwrap();
        for (name, k) in kinds {
            let into = report.kinds.entry(name).or_default();
            into.latencies.extend(k.latencies);
            into.errors.extend(k.errors);
        }
        report.acknowledged.extend(acknowledged);
    }
    report.elapsed = start.elapsed();
    report
}

/// One client of the load: its own generator, its team's token, and what it measured.
struct Client {
    /// Which client it is: its generator's seed and its model's name.
    index: usize,
    rng: ChaCha8Rng,
    http: reqwest::Client,
    m: Arc<Material>,
    load: Load,
    token: String,
    bearer: MetadataValue<Ascii>,
    rewards: RewardServiceClient<Channel>,
    kinds: BTreeMap<&'static str, Kind>,
    acknowledged: Vec<Acknowledged>,
}

impl Client {
    fn new(
        c: usize,
        http: reqwest::Client,
        m: Arc<Material>,
        channel: Channel,
        load: Load,
    ) -> Self {
        let token = load.tokens[c % load.tokens.len()].clone();
        let bearer: MetadataValue<Ascii> = format!("Bearer {token}").parse().unwrap();
        Client {
            index: c,
            rng: ChaCha8Rng::seed_from_u64(c as u64),
            http,
            m,
            load,
            token,
            bearer,
            rewards: RewardServiceClient::new(channel).max_decoding_message_size(64 << 20),
            kinds: BTreeMap::new(),
            acknowledged: Vec::new(),
        }
    }

    /// Sends requests of a random mix of kinds until the deadline; returns the latencies and
    /// errors per kind and the acknowledged submissions.
    async fn run(mut self, deadline: Instant) -> (BTreeMap<&'static str, Kind>, Vec<Acknowledged>) {
        while Instant::now() < deadline {
            let pick: f64 = self.rng.random();
            let began = Instant::now();
            let (kind, outcome): (&'static str, Result<(), String>) = if pick < 0.25 {
                ("items page", self.items_page().await)
            } else if pick < 0.40 {
                ("item", self.item().await)
            } else if pick < 0.65 {
                ("leaderboard", self.leaderboard().await)
            } else if pick < 0.92 {
                ("reward", self.reward().await)
            } else {
                ("submission", self.submission().await)
            };
            let k = self.kinds.entry(kind).or_default();
            match outcome {
                Ok(()) => k.latencies.push(began.elapsed()),
                Err(e) => k.errors.push(e),
            }
        }
        (self.kinds, self.acknowledged)
    }

    async fn items_page(&mut self) -> Result<(), String> {
        let split = ["sft", "rl", "eval"][self.rng.random_range(0..3)];
        let (base, b) = (&self.load.http, &self.m.benchmark);
        let url = format!("{base}/api/v1/benchmarks/{b}/items?split={split}&limit=50");
        get(&self.http, &url).await
    }

    async fn item(&mut self) -> Result<(), String> {
        let id = &self.m.eval_ids[self.rng.random_range(0..self.m.eval_ids.len())];
        let (base, b) = (&self.load.http, &self.m.benchmark);
        get(
            &self.http,
            &format!("{base}/api/v1/benchmarks/{b}/items/{id}"),
        )
        .await
    }

    async fn leaderboard(&mut self) -> Result<(), String> {
        let q = ["", "?domain=human", "?horizon=short"][self.rng.random_range(0..3)];
        let (base, b) = (&self.load.http, &self.m.benchmark);
        get(
            &self.http,
            &format!("{base}/api/v1/benchmarks/{b}/leaderboard{q}"),
        )
        .await
    }

    /// A reward call on `batch` consecutive rl rollouts.
    async fn reward(&mut self) -> Result<(), String> {
        let m = &self.m;
        let at = self.rng.random_range(0..m.rollouts.len());
        let request = pb::ScoreRequest {
            benchmark: m.benchmark.clone(),
            rollouts: (0..self.load.batch)
                .map(|k| m.rollouts[(at + k) % m.rollouts.len()].clone())
                .collect(),
            weights: None,
            coord_mode: "norm01".into(),
            version: Default::default(),
        };
        let mut req = tonic::Request::new(request);
        req.metadata_mut()
            .insert("authorization", self.bearer.clone());
        match self.rewards.score(req).await {
            Ok(reply) if reply.get_ref().rewards.len() == self.load.batch => Ok(()),
            Ok(_) => Err("a reward is missing".into()),
            Err(s) => Err(format!("{:?}: {}", s.code(), s.message())),
        }
    }

    /// A submission of consecutive sft predictions; an acknowledged one is kept.
    async fn submission(&mut self) -> Result<(), String> {
        let m = &self.m;
        let at = self.rng.random_range(0..m.sft.len());
        let predictions: Vec<Value> = (0..self.load.predictions.min(m.sft.len()))
            .map(|k| m.sft[(at + k) % m.sft.len()].clone())
            .collect();
        let body = json!({
            "split": "sft", "model": {"name": format!("load client {}", self.index)},
            "coord_mode": "norm01", "public": self.rng.random_bool(0.5), "predictions": predictions,
        });
        let (base, b) = (&self.load.http, &m.benchmark);
        let r = self
            .http
            .post(format!("{base}/api/v1/benchmarks/{b}/submissions"))
            .bearer_auth(&self.token)
            .json(&body)
            .send()
            .await;
        match r {
            Ok(r) if r.status() == 201 => {
                let v: Value = r.json().await.unwrap_or(Value::Null);
                self.acknowledged.push(Acknowledged {
                    token: self.token.clone(),
                    id: v["id"].as_str().unwrap_or_default().to_string(),
                    row: v["row"].clone(),
                });
                Ok(())
            }
            Ok(r) => Err(format!(
                "{} {}",
                r.status(),
                r.text().await.unwrap_or_default()
            )),
            Err(e) => Err(e.to_string()),
        }
    }
}

async fn get(http: &reqwest::Client, url: &str) -> Result<(), String> {
    match http.get(url).send().await {
        Ok(r) if r.status().is_success() => r.bytes().await.map(|_| ()).map_err(|e| e.to_string()),
        Ok(r) => Err(format!("{} {url}", r.status())),
        Err(e) => Err(format!("{e} {url}")),
    }
}

/// Checks that every acknowledged submission is stored with the row its reply gave; returns
/// the ones that are not.
pub async fn lost(http_base: &str, acknowledged: &[Acknowledged]) -> Vec<String> {
    let http = reqwest::Client::new();
    let mut lost = Vec::new();
    for a in acknowledged {
        let r = http
            .get(format!("{http_base}/api/v1/submissions/{}", a.id))
            .bearer_auth(&a.token)
            .send()
            .await;
        match r {
            Ok(r) if r.status() == 200 => {
                let v: Value = r.json().await.unwrap_or(Value::Null);
                if v["row"] != a.row {
                    lost.push(format!("{}: another row", a.id));
                }
            }
            Ok(r) => lost.push(format!("{}: {}", a.id, r.status())),
            Err(e) => lost.push(format!("{}: {e}", a.id)),
        }
    }
    lost
}
