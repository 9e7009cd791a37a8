//! The real `dancegraph serve` binary, as an operator runs it: two servers on one
//! database, a server killed with SIGKILL (twice), the request log.

mod common;

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;

const GEN: Duration = Duration::from_secs(300);

struct Server {
    child: Child,
    base: String,
    client: reqwest::Client,
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Start `dancegraph serve` on `db`; waits until it answers `/healthz`.
async fn start(db: &Path, workers: usize, extra: &[&str], env: &[(&str, &str)]) -> Server {
    let port = free_port();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dancegraph"));
    cmd.args(["serve", "--bind", &format!("127.0.0.1:{port}")])
        .args(["--database", &sqlite_url(db), "--no-bundled"])
        .args(["--workers", &workers.to_string(), "--housekeeping", "1s"])
        .args(["--lease", "3s"])
        .args(extra)
        .env_remove("RUST_LOG")
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let child = cmd.spawn().expect("start dancegraph serve");
    let srv = Server {
        child,
        base: format!("http://127.0.0.1:{port}"),
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(30))
            .build()
            .unwrap(),
    };
    let start = Instant::now();
    loop {
        if let Ok(r) = srv.client.get(format!("{}/healthz", srv.base)).send().await {
            if r.status() == 200 {
                return srv;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "server never answered"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

impl Server {
    async fn job(&self, id: &str) -> Value {
        self.client
            .get(format!("{}/jobs/{id}", self.base))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap()
    }

    async fn submit(&self, music: Vec<u8>) -> String {
        let r = self
            .client
            .post(format!("{}/generate", self.base))
            .header("content-type", "audio/wav")
            .body(music)
            .send()
            .await
            .unwrap();
        assert_eq!(r.status(), 202);
        r.json::<Value>().await.unwrap()["job_id"]
            .as_str()
            .unwrap()
            .to_string()
    }

    async fn wait(&self, id: &str, done: impl Fn(&Value) -> bool, timeout: Duration) -> Value {
        let start = Instant::now();
        loop {
            let job = self.job(id).await;
            if done(&job) {
                return job;
            }
            assert!(start.elapsed() < timeout, "gave up waiting: {job}");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    async fn runs_started(&self) -> u64 {
        let m = self
            .client
            .get(format!("{}/metrics", self.base))
            .send()
            .await
            .unwrap()
            .text()
            .await
            .unwrap();
        m.lines()
            .find_map(|l| l.strip_prefix("dancegraph_job_runs_started_total "))
            .and_then(|n| n.trim().parse().ok())
            .expect("runs metric")
    }

    fn kill(&mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

fn running(job: &Value) -> bool {
    job["state"] == "running"
}

fn finished(job: &Value) -> bool {
    matches!(
        job["state"].as_str(),
        Some("succeeded" | "failed" | "cancelled")
    )
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_servers_on_one_database_never_take_each_others_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let a = start(&db, 1, &[], &[]).await;
    // Fifteen minutes of music: the job outlasts B's start and its first lease checks.
    let id = a.submit(click_track(900.0, 118.0)).await;
    a.wait(&id, running, GEN).await;
    // B starts while A runs the job, and keeps checking for expired leases.
    let b = start(&db, 1, &[], &[]).await;
    assert_eq!(
        b.job(&id).await["state"],
        "running",
        "the job ended before B started"
    );
    let job = a.wait(&id, finished, GEN).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["attempts"], 1, "run once: {job}");
    assert_eq!(a.runs_started().await, 1);
    assert_eq!(b.runs_started().await, 0, "B took A's job");
    // Either server serves the result.
    let r = b
        .client
        .get(format!("{}/jobs/{id}/result", b.base))
        .send()
        .await
        .unwrap();
    assert_eq!(r.status(), 200);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_whose_server_dies_runs_once_more_then_fails() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let mut first = start(&db, 1, &[], &[]).await;
    let id = first.submit(click_track(240.0, 118.0)).await;
    first.wait(&id, running, GEN).await;
    first.kill();

    // The lease expires and the restarted server runs the job again...
    let mut second = start(&db, 1, &[], &[]).await;
    let job = second
        .wait(&id, |j| running(j) && j["attempts"] == 2, GEN)
        .await;
    assert_eq!(job["attempts"], 2);
    second.kill();

    // ...but not a third time: the job fails with a code that says why.
    let third = start(&db, 1, &[], &[]).await;
    let job = third.wait(&id, finished, GEN).await;
    assert_eq!(job["state"], "failed", "{job}");
    assert_eq!(job["error"]["code"], "interrupted", "{job}");
    assert_eq!(job["error"]["status"], 500);
    assert_eq!(third.runs_started().await, 0);
}

/// Reads the server's stderr until a line contains `want` (or 30 s pass).
fn read_until(child: &mut Child, want: &str) -> Vec<String> {
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let mut lines = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while let Ok(line) = rx.recv_timeout(deadline.saturating_duration_since(Instant::now())) {
        let hit = line.contains(want);
        lines.push(line);
        if hit {
            break;
        }
    }
    lines
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn request_logs_are_one_line_each_without_colours_and_json_on_request() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let env = [("RUST_LOG", "info")];
    let mut json = start(&db, 0, &["--log-format", "json"], &env).await;
    json.client
        .get(format!("{}/jobs?limit=3", json.base))
        .header("x-request-id", "req-42")
        .send()
        .await
        .unwrap();
    let lines = read_until(&mut json.child, "req-42");
    let line = lines.last().expect("a log line");
    let v: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
    assert_eq!(v["method"], "GET", "{v}");
    assert_eq!(v["route"], "/jobs", "{v}");
    assert_eq!(v["status"], 200, "{v}");
    assert_eq!(v["request_id"], "req-42", "{v}");
    assert!(v["latency_ms"].as_f64().is_some(), "{v}");

    let mut text = start(&db, 0, &[], &env).await;
    text.client
        .get(format!("{}/healthz", text.base))
        .header("x-request-id", "req-43")
        .send()
        .await
        .unwrap();
    let lines = read_until(&mut text.child, "req-43");
    let line = lines.last().unwrap();
    assert!(
        line.contains("route=/healthz") && line.contains("status=200"),
        "{line}"
    );
    assert!(
        lines.iter().all(|l| !l.contains('\u{1b}')),
        "ANSI escapes in a log that is not a terminal: {lines:?}"
    );
}
