//! The test helpers of chronograph, shared by its tests, benches and examples (a dev-only
//! crate, never a dependency of the server): a real server for tests (a temporary SQLite file,
//! or a new database on the PostgreSQL server that `CHRONOGRAPH_TEST_POSTGRES` names,
//! a bundle imported through the store, teams with tokens, the HTTP server on port 0, and a
//! reqwest client), the `chronograph` binary run on a temporary folder, the mixed load of
//! docs/benchmarks.md (`load`) and the scoring workload (`workload`).

pub mod load;
pub mod workload;

use chronograph::config::Config;
use chronograph::service::Service;
use chronograph::store::{Location, Store};
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

/// The root of the `chronograph` package: the workspace root, two folders above this crate.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A conformance case's folder in `tests/conformance/`.
pub fn conformance(case: &str) -> PathBuf {
    root().join("tests/conformance").join(case)
}

/// The `chronograph` binary that cargo built beside the running test, bench or example
/// (`target/<profile>/chronograph`; test executables run from `target/<profile>/deps`, examples
/// from `target/<profile>/examples`). `CHRONOGRAPH_BIN` overrides it.
pub fn binary() -> PathBuf {
    if let Some(path) = std::env::var_os("CHRONOGRAPH_BIN") {
        return PathBuf::from(path);
    }
    let exe = std::env::current_exe().expect("the running executable's path");
    let profile = exe
        .parent()
        .and_then(Path::parent)
        .expect("a test executable inside target/<profile>/deps");
    profile.join(format!("chronograph{}", std::env::consts::EXE_SUFFIX))
}

/// The records of a JSON Lines file.
pub fn read_jsonl(path: &Path) -> Vec<Value> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The PostgreSQL server the tests run on instead of SQLite files, when set:
/// `CHRONOGRAPH_TEST_POSTGRES=postgres://USER@HOST:PORT` (`.ci/test` starts one and sets it).
pub const POSTGRES_ENV: &str = "CHRONOGRAPH_TEST_POSTGRES";

/// The PostgreSQL server of `POSTGRES_ENV`, if the tests run on one.
pub fn test_postgres() -> Option<String> {
    std::env::var(POSTGRES_ENV)
        .ok()
        .filter(|s| !s.is_empty())
        .map(|s| s.trim_end_matches('/').to_string())
}

/// A new, empty database on the PostgreSQL server `server` (`postgres://USER@HOST:PORT`);
/// returns its URL.
pub async fn new_postgres_database(server: &str) -> String {
    use sqlx::Connection;
    let mut bytes = [0u8; 8];
    rand::fill(&mut bytes);
    let name = format!(
        "t_{}",
        bytes.iter().map(|b| format!("{b:02x}")).collect::<String>()
    );
    let mut admin = sqlx::PgConnection::connect(&format!("{server}/postgres"))
        .await
        .unwrap_or_else(|e| panic!("cannot reach the test PostgreSQL at {server}: {e}"));
    sqlx::raw_sql(sqlx::AssertSqlSafe(format!("CREATE DATABASE {name}")))
        .execute(&mut admin)
        .await
        .unwrap();
    admin.close().await.unwrap();
    format!("{server}/{name}")
}

/// Where a test's store is: a SQLite file in `dir`, or a new PostgreSQL database when the
/// tests run on one (`POSTGRES_ENV`).
pub async fn test_location(dir: &Path) -> Location {
    match test_postgres() {
        Some(server) => Location::Postgres(new_postgres_database(&server).await),
        None => Location::Sqlite(dir.join("chronograph.db")),
    }
}

/// A pool on a store's database beside the server's own (what an operator or a second
/// process would use).
pub async fn connect_pool(location: &Location) -> sqlx::AnyPool {
    sqlx::any::install_default_drivers();
    sqlx::AnyPool::connect(&location.url()).await.unwrap()
}

/// The test PostgreSQL server, or `None` (with a note naming `test`) when the tests run
/// without one; with `CHRONOGRAPH_REQUIRE_POSTGRES` set (as `.ci/test` sets it) a missing
/// server fails the test instead of skipping it.
pub fn postgres_or_skip(test: &str) -> Option<String> {
    let server = test_postgres();
    if server.is_none() {
        assert!(
            std::env::var_os("CHRONOGRAPH_REQUIRE_POSTGRES").is_none(),
            "CHRONOGRAPH_REQUIRE_POSTGRES is set but CHRONOGRAPH_TEST_POSTGRES is not"
        );
        eprintln!("{test}: skipped, CHRONOGRAPH_TEST_POSTGRES is not set (bash .ci/test sets it)");
    }
    server
}

pub struct TestServer {
    pub base: String,
    /// Where its store is (SQLite file or PostgreSQL database).
    pub database: Location,
    /// The gRPC endpoint, `http://127.0.0.1:PORT`.
    pub grpc: String,
    pub client: reqwest::Client,
    pub service: Service,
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
        let service = Service::new(store, config);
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

/// A submission body for a conformance case's predictions of a split.
pub fn submission_body(case: &str, split: &str, public: bool, model: &str) -> Value {
    let dir = conformance(case);
    let file = match split {
        "eval" => "predictions.jsonl".to_string(),
        other => format!("predictions-{other}.jsonl"),
    };
    let coord_mode =
        std::fs::read_to_string(dir.join("coord_mode")).unwrap_or_else(|_| "norm01".into());
    json!({
        "split": split,
        "model": {"name": model, "params": "9B", "kind": "open"},
        "coord_mode": coord_mode.trim(),
        "public": public,
        "predictions": read_jsonl(&dir.join(file)),
    })
}

/// The score part of a per-item record (docs/data.md § Per-item records): the record without
/// the fields it adds to the shared contract's score, for comparing with the conformance vectors.
pub fn score_of(record: &Value) -> Value {
    let mut score = record.clone();
    if let Some(fields) = score.as_object_mut() {
        for k in [
            "setting",
            "category",
            "template",
            "domain",
            "horizon",
            "missing",
            "reference_answer",
            "extracted",
            "reason",
        ] {
            fields.remove(k);
        }
    }
    score
}

/// Compares numbers to 1e-9 and everything else exactly, key by key; returns the differences.
pub fn differences(path: &str, expected: &Value, actual: &Value) -> Vec<String> {
    let mut out = Vec::new();
    match (expected, actual) {
        (Value::Number(e), Value::Number(a)) => {
            if (e.as_f64().unwrap() - a.as_f64().unwrap()).abs() > 1e-9 {
                out.push(format!("{path}: {e} != {a}"));
            }
        }
        (Value::Object(e), Value::Object(a)) => {
            for (k, v) in e {
                match a.get(k) {
                    Some(av) => out.extend(differences(&format!("{path}.{k}"), v, av)),
                    None => out.push(format!("{path}.{k} missing")),
                }
            }
            for k in a.keys().filter(|k| !e.contains_key(*k)) {
                out.push(format!("{path}.{k} unexpected"));
            }
        }
        (e, a) if e == a => {}
        (e, a) => out.push(format!("{path}: {e} != {a}")),
    }
    out
}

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

/// The demo bundle (6,449 frames, thousands of items), written into `dir/demo` by the binary.
pub fn demo_bundle(dir: &Path) -> PathBuf {
    let out = dir.join("demo");
    let done = command(dir)
        .args(["demo", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    out
}

/// Imports a conformance case's bundle and creates teams with the binary; returns their tokens.
pub fn import_with_teams(dir: &Path, case: &str, teams: usize) -> Vec<String> {
    import_with_teams_using(|| command(dir), case, teams)
}

/// `import_with_teams` with the binary as `command` prepares it (`command_on`, …).
pub fn import_with_teams_using(
    command: impl Fn() -> Command,
    case: &str,
    teams: usize,
) -> Vec<String> {
    let out = command()
        .arg("import")
        .arg("--allow-shared-scenes")
        .arg(conformance(case).join("bundle"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (0..teams)
        .map(|t| {
            let out = command()
                .args(["team", "create", &format!("team-{t}")])
                .output()
                .unwrap();
            assert!(out.status.success());
            String::from_utf8(out.stdout).unwrap().trim().to_string()
        })
        .collect()
}
