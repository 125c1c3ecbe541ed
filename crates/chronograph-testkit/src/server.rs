//! A real server for tests: a store with a bundle imported and teams with tokens, the HTTP
//! server on port 0, and a client for it.

use super::postgres::{connect_pool, test_location};
use chronograph::config::Config;
use chronograph::service::Service;
use chronograph::store::{Location, Store};
use serde_json::Value;
use std::path::{Path, PathBuf};

pub struct TestServer {
    pub base: String,
    /// Where its store is (SQLite file or PostgreSQL database).
    pub database: Location,
    /// The gRPC endpoint, `http://127.0.0.1:PORT`.
    pub grpc: String,
    pub client: reqwest::Client,
    pub service: Service,
    /// The configuration it was started with (after `tune`).
    pub config: Config,
    pub dir: tempfile::TempDir,
    pub tokens: Vec<String>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: Option<tokio::task::JoinHandle<std::io::Result<()>>>,
}

impl TestServer {
    /// A server over `bundles` (conformance case names or paths), with `teams` teams named
    /// `team-0`, `team-1`, …; `tune` adjusts the configuration first.
    pub async fn start(
        bundles: &[PathBuf],
        teams: usize,
        tune: impl FnOnce(&mut Config),
    ) -> TestServer {
        let dir = tempfile::tempdir().unwrap();
        let mut config = Config::default();
        config.database.path = dir
            .path()
            .join("chronograph.db")
            .to_string_lossy()
            .into_owned();
        if let Location::Postgres(url) = test_location(dir.path()).await {
            config.database.url = url;
        }
        config.media.root = dir.path().join("media").to_string_lossy().into_owned();
        config.server.http_addr = "127.0.0.1:0".into();
        // Tests submit one case's predictions many times; tests/security.rs checks the rule.
        config.quotas.eval_min_changed = 0;
        tune(&mut config);
        let database = config.database.location().unwrap();
        let store = Store::connect(&database).await.unwrap();
        for path in bundles {
            let bundle = chronograph::bundle::load(path).unwrap();
            let prefix = format!("{}/{}", bundle.info.id, bundle.info.version);
            let media = chronograph::bundle::copy_media(
                path,
                &bundle,
                &Path::new(&config.media.root).join(&prefix),
                &prefix,
                |_| {},
            )
            .unwrap();
            store.import(&bundle, &media).await.unwrap();
        }
        let mut tokens = Vec::new();
        for i in 0..teams {
            tokens.push(store.create_team(&format!("team-{i}")).await.unwrap().1);
        }
        let service = Service::new(store, config.clone());
        let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let grpc = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
        let base = format!("http://{}", listener.local_addr().unwrap());
        let grpc_base = format!("http://{}", grpc.local_addr().unwrap());
        let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
        let task = tokio::spawn(chronograph::server::run(
            listener,
            grpc,
            service.clone(),
            async {
                let _ = stopped.await;
            },
        ));
        TestServer {
            base,
            database,
            grpc: grpc_base,
            client: reqwest::Client::new(),
            service,
            config,
            dir,
            tokens,
            stop: Some(stop),
            task: Some(task),
        }
    }

    /// A pool of its own on the server's database.
    pub async fn pool(&self) -> sqlx::AnyPool {
        connect_pool(&self.database).await
    }

    /// Whether the server's store is PostgreSQL.
    pub fn on_postgres(&self) -> bool {
        matches!(self.database, Location::Postgres(_))
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    pub async fn get(&self, path: &str) -> (u16, Value) {
        let r = self.client.get(self.url(path)).send().await.unwrap();
        let status = r.status().as_u16();
        let text = r.text().await.unwrap();
        (
            status,
            serde_json::from_str(&text).unwrap_or(Value::String(text)),
        )
    }

    pub async fn get_as(&self, path: &str, token: &str) -> (u16, Value) {
        let r = self
            .client
            .get(self.url(path))
            .bearer_auth(token)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// POSTs JSON with a token; returns status, headers and body.
    pub async fn post(
        &self,
        path: &str,
        token: Option<&str>,
        body: &Value,
    ) -> (u16, reqwest::header::HeaderMap, Value) {
        let mut req = self.client.post(self.url(path)).json(body);
        if let Some(t) = token {
            req = req.bearer_auth(t);
        }
        let r = req.send().await.unwrap();
        let status = r.status().as_u16();
        let headers = r.headers().clone();
        (status, headers, r.json().await.unwrap_or(Value::Null))
    }

    /// PATCHes JSON with a token; returns status and body.
    pub async fn patch(&self, path: &str, token: &str, body: &Value) -> (u16, Value) {
        let r = self
            .client
            .patch(self.url(path))
            .bearer_auth(token)
            .json(body)
            .send()
            .await
            .unwrap();
        let status = r.status().as_u16();
        (status, r.json().await.unwrap_or(Value::Null))
    }

    /// The `/metrics` page as text.
    pub async fn metrics_text(&self) -> String {
        self.client
            .get(self.url("/metrics"))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap()
    }

    /// Stops the server, draining requests in flight.
    pub async fn stop(mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.task.take() {
            t.await.unwrap().unwrap();
        }
    }
}
