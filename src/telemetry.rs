//! The server's Prometheus metrics: HTTP requests by route and status, gRPC calls by method and
//! code, latency histograms for both, submissions stored and items scored. One registry per
//! service (no global state), rendered in the text exposition format at `/metrics`.

use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RequestLabels {
    pub method: String,
    /// The route template (`/api/v1/submissions/{id}`), never the concrete path.
    pub route: String,
    pub status: u16,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct RouteLabels {
    pub method: String,
    pub route: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct GrpcLabels {
    /// The full method path (`/chronograph.v1.RewardService/Score`).
    pub method: String,
    /// The gRPC status code name (`OK`, `INVALID_ARGUMENT`, …).
    pub code: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct GrpcMethodLabels {
    pub method: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct SplitLabels {
    pub split: String,
}

/// Everything `/metrics` shows.
pub struct Telemetry {
    registry: Registry,
    pub requests: Family<RequestLabels, Counter>,
    pub latency: Family<RouteLabels, Histogram>,
    pub grpc_requests: Family<GrpcLabels, Counter>,
    pub grpc_latency: Family<GrpcMethodLabels, Histogram>,
    pub submissions: Family<SplitLabels, Counter>,
    pub items_scored: Counter,
    /// Scoring stopped because the request that wanted it was gone (its client disconnected).
    pub work_cancelled: Family<WorkLabels, Counter>,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
pub struct WorkLabels {
    /// `score`, `submission` or `reward`.
    pub kind: String,
}

impl Default for Telemetry {
    fn default() -> Self {
        let mut registry = Registry::with_prefix("chronograph");
        let requests = Family::<RequestLabels, Counter>::default();
        let latency = Family::<RouteLabels, Histogram>::new_with_constructor(|| {
            // 0.5 ms to ~16 s.
            Histogram::new(exponential_buckets(0.0005, 2.0, 16))
        });
        let grpc_requests = Family::<GrpcLabels, Counter>::default();
        let grpc_latency = Family::<GrpcMethodLabels, Histogram>::new_with_constructor(|| {
            // 0.1 ms to ~3 s: a reward group is scored in milliseconds.
            Histogram::new(exponential_buckets(0.0001, 2.0, 16))
        });
        let submissions = Family::<SplitLabels, Counter>::default();
        let items_scored = Counter::default();
        let work_cancelled = Family::<WorkLabels, Counter>::default();
        registry.register(
            "http_requests",
            "HTTP requests by route, method and status",
            requests.clone(),
        );
        registry.register(
            "http_request_duration_seconds",
            "HTTP request latency by route and method",
            latency.clone(),
        );
        registry.register(
            "grpc_requests",
            "gRPC calls by method and status code",
            grpc_requests.clone(),
        );
        registry.register(
            "grpc_request_duration_seconds",
            "gRPC latency by method, until the response headers (a stream's first message)",
            grpc_latency.clone(),
        );
        registry.register(
            "submissions",
            "Submissions stored, by split",
            submissions.clone(),
        );
        registry.register(
            "items_scored",
            "Items scored (submissions, score requests, rescoring)",
            items_scored.clone(),
        );
        registry.register(
            "work_cancelled",
            "Scoring stopped early because its client went away, by kind",
            work_cancelled.clone(),
        );
        Telemetry {
            registry,
            requests,
            latency,
            grpc_requests,
            grpc_latency,
            submissions,
            items_scored,
            work_cancelled,
        }
    }
}

impl Telemetry {
    /// The metrics in the OpenMetrics text format (`application/openmetrics-text`), as
    /// prometheus-client writes them.
    pub fn render(&self) -> String {
        let mut out = String::new();
        if prometheus_client::encoding::text::encode(&mut out, &self.registry).is_err() {
            out.clear();
        }
        out
    }

    /// The metrics in the Prometheus text format 0.0.4 (`text/plain`), for scrapers and tools
    /// that do not ask for OpenMetrics (`promtool check metrics`, older Prometheus servers).
    pub fn render_prometheus(&self) -> String {
        prometheus_text(&self.render())
    }
}

/// Rewrites OpenMetrics text as the Prometheus text format 0.0.4. The two differ where a
/// family's name is not its samples' name: an OpenMetrics counter `x` has samples `x_total`,
/// and the older format names the family `x_total` in its `HELP` and `TYPE` lines (promtool
/// reports "no help text" otherwise). `UNIT` lines, `_created` samples, exemplars and the
/// closing `# EOF` have no place in the older format; `info` families become gauges and
/// `unknown` ones `untyped`.
pub fn prometheus_text(openmetrics: &str) -> String {
    let mut counters = std::collections::HashSet::new();
    let mut infos = std::collections::HashSet::new();
    for line in openmetrics.lines() {
        if let Some(rest) = line.strip_prefix("# TYPE ") {
            match rest.split_once(' ') {
                Some((name, "counter")) => {
                    counters.insert(name.to_string());
                }
                Some((name, "info")) => {
                    infos.insert(name.to_string());
                }
                _ => {}
            }
        }
    }
    let mut out = String::with_capacity(openmetrics.len());
    for line in openmetrics.lines() {
        if line == "# EOF" || line.starts_with("# UNIT ") {
            continue;
        }
        if let Some((kind, rest)) = line
            .strip_prefix("# HELP ")
            .map(|r| ("HELP", r))
            .or_else(|| line.strip_prefix("# TYPE ").map(|r| ("TYPE", r)))
        {
            let (name, text) = rest.split_once(' ').unwrap_or((rest, ""));
            let (name, text) = if counters.contains(name) {
                (format!("{name}_total"), text)
            } else if infos.contains(name) {
                (
                    format!("{name}_info"),
                    if kind == "TYPE" { "gauge" } else { text },
                )
            } else if kind == "TYPE" && text == "unknown" {
                (name.to_string(), "untyped")
            } else {
                (name.to_string(), text)
            };
            out.push_str(&format!("# {kind} {name} {text}\n"));
            continue;
        }
        if line.starts_with('#') {
            out.push_str(line);
            out.push('\n');
            continue;
        }
        let sample = line.split(" # ").next().unwrap_or(line);
        let metric = sample.split(['{', ' ']).next().unwrap_or("");
        if metric.ends_with("_created") {
            continue;
        }
        out.push_str(sample);
        out.push('\n');
    }
    out
}
