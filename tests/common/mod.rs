//! Start the real server in-process on an ephemeral loopback port with a
//! temporary SQLite file, and talk to it over HTTP.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use dancegraph::generate::{GenerateError, GenerateOptions, Generated, OutputFormat, Progress};
use dancegraph::jobs::{Engine, LibraryHandle, Pipeline};
use dancegraph::startup::{AppState, Config, Service};
use dancegraph::store::Library;
use serde_json::Value;

pub const ADMIN_TOKEN: &str = "test-admin-token";

pub fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

pub fn music_fixture() -> Vec<u8> {
    std::fs::read(fixture("race1-jt_0-30s.ogg")).expect("music fixture")
}

pub fn sqlite_url(path: &Path) -> String {
    format!("sqlite://{}", path.display())
}

/// A database with the bundled library ingested, made once per test binary and
/// copied for each test (ingesting is the slow part).
pub fn seeded_database(dir: &Path) -> PathBuf {
    static TEMPLATE: OnceLock<PathBuf> = OnceLock::new();
    let template = TEMPLATE.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir").keep();
        let path = dir.join("template.db");
        let url = sqlite_url(&path);
        std::thread::spawn(move || {
            let rt = tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .expect("runtime");
            rt.block_on(async {
                let pool = dancegraph::store::open(&url)
                    .await
                    .expect("open template db");
                dancegraph::store::ensure_bundled_library(&pool, "default")
                    .await
                    .expect("bundled library");
                pool.close().await;
            });
        })
        .join()
        .expect("template thread");
        path
    });
    let path = dir.join("dancegraph.db");
    std::fs::copy(template, &path).expect("copy template db");
    path
}

/// Config for a test server on `db`: loopback, ephemeral port, admin token set.
pub fn config(db: &Path, workers: usize, queue: usize) -> Config {
    let url = sqlite_url(db);
    let workers = workers.to_string();
    let queue = queue.to_string();
    Config::from_args([
        "--bind",
        "127.0.0.1:0",
        "--database",
        url.as_str(),
        "--workers",
        workers.as_str(),
        "--queue",
        queue.as_str(),
        "--admin-token",
        ADMIN_TOKEN,
        "--no-bundled",
        "--housekeeping",
        "1s",
    ])
    .expect("test config")
}

pub struct TestServer {
    pub base: String,
    pub client: reqwest::Client,
    pub state: AppState,
    shutdown: Option<tokio::sync::oneshot::Sender<()>>,
    handle: tokio::task::JoinHandle<anyhow::Result<()>>,
}

pub async fn spawn(config: Config, engine: Arc<dyn Engine>) -> TestServer {
    spawn_with(config, engine, |_| {}).await
}

/// `prepare` runs on the started service before it takes requests.
pub async fn spawn_with(
    config: Config,
    engine: Arc<dyn Engine>,
    prepare: impl FnOnce(&LibraryHandle),
) -> TestServer {
    // The library is prepared before the workers start, so that jobs recovered at start
    // (a restart test) run with it rather than fail for want of one.
    let service = Service::start_prepared(&config, engine, prepare)
        .await
        .expect("service starts");
    let state = service.state.clone();
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let addr = listener.local_addr().expect("addr");
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let handle = tokio::spawn(service.run(listener, async move {
        let _ = rx.await;
    }));
    TestServer {
        base: format!("http://{addr}"),
        client: reqwest::Client::builder()
            .timeout(Duration::from_secs(60))
            .build()
            .expect("client"),
        state,
        shutdown: Some(tx),
        handle,
    }
}

pub async fn spawn_real(config: Config) -> TestServer {
    spawn(config, Arc::new(Pipeline)).await
}

impl TestServer {
    pub fn url(&self, path: &str) -> String {
        format!("{}{}", self.base, path)
    }

    /// Graceful shutdown, as on SIGTERM; waits until the service has stopped.
    pub async fn stop(mut self) {
        if let Some(tx) = self.shutdown.take() {
            let _ = tx.send(());
        }
        self.handle.await.expect("server task").expect("server ran");
    }

    pub async fn post_music(&self, music: Vec<u8>, fields: &[(&str, &str)]) -> reqwest::Response {
        self.post_file(music, "song.ogg", "audio/ogg", fields).await
    }

    /// `POST /generate` with `bytes` as the multipart `file` part, named and typed.
    pub async fn post_file(
        &self,
        bytes: Vec<u8>,
        name: &str,
        mime: &str,
        fields: &[(&str, &str)],
    ) -> reqwest::Response {
        let mut form = reqwest::multipart::Form::new().part(
            "file",
            reqwest::multipart::Part::bytes(bytes)
                .file_name(name.to_string())
                .mime_str(mime)
                .expect("mime"),
        );
        for (k, v) in fields {
            form = form.text(k.to_string(), v.to_string());
        }
        self.client
            .post(self.url("/generate"))
            .multipart(form)
            .send()
            .await
            .expect("POST /generate")
    }

    /// Submit and return the job id (asserting 202).
    pub async fn submit(&self, music: Vec<u8>, fields: &[(&str, &str)]) -> String {
        let resp = self.post_music(music, fields).await;
        assert_eq!(resp.status(), 202, "{:?}", resp.text().await);
        let body: Value = resp.json().await.expect("json");
        body["job_id"].as_str().expect("job_id").to_string()
    }

    /// `GET path`, asserting 200, as JSON.
    pub async fn get_json(&self, path: &str) -> Value {
        let resp = self.client.get(self.url(path)).send().await.expect("GET");
        assert_eq!(resp.status(), 200, "GET {path}");
        resp.json().await.expect("json body")
    }

    pub async fn job(&self, id: &str) -> Value {
        let resp = self
            .client
            .get(self.url(&format!("/jobs/{id}")))
            .send()
            .await
            .expect("GET job");
        assert_eq!(resp.status(), 200);
        resp.json().await.expect("job json")
    }

    /// Poll until the job's progress is strictly between 0 and 1 or it finished;
    /// returns every progress value seen. Panics after `timeout`.
    pub async fn progress_until_finished(&self, id: &str, timeout: Duration) -> (Value, Vec<f64>) {
        let start = Instant::now();
        let mut seen = Vec::new();
        loop {
            let job = self.job(id).await;
            seen.push(job["progress"].as_f64().unwrap_or(-1.0));
            if matches!(
                job["state"].as_str(),
                Some("succeeded" | "failed" | "cancelled")
            ) {
                return (job, seen);
            }
            assert!(
                start.elapsed() < timeout,
                "job {id} unfinished after {timeout:?}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(30)).await;
        }
    }

    /// Poll until the job has finished; panics after `timeout`.
    pub async fn wait_finished(&self, id: &str, timeout: Duration) -> Value {
        let start = Instant::now();
        loop {
            let job = self.job(id).await;
            let state = job["state"].as_str().unwrap_or_default().to_string();
            if matches!(state.as_str(), "succeeded" | "failed" | "cancelled") {
                return job;
            }
            assert!(
                start.elapsed() < timeout,
                "job {id} still {state} after {timeout:?}"
            );
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    pub async fn wait_state(&self, id: &str, want: &str, timeout: Duration) -> Value {
        let start = Instant::now();
        loop {
            let job = self.job(id).await;
            if job["state"] == want {
                return job;
            }
            assert!(
                start.elapsed() < timeout,
                "job {id} never became {want}: {job}"
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }
}

/// Assert a problem+json answer with `status` and `code`; returns the body.
pub async fn assert_problem(resp: reqwest::Response, status: u16, code: &str) -> Value {
    let got = resp.status().as_u16();
    let ct = resp
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
        .to_string();
    let body: Value =
        serde_json::from_str(&resp.text().await.expect("body")).expect("problem body is JSON");
    assert_eq!(
        (got, body["code"].as_str().unwrap_or("")),
        (status, code),
        "{body}"
    );
    assert!(
        ct.starts_with("application/problem+json"),
        "content type {ct}"
    );
    for key in ["type", "title", "status", "detail", "code"] {
        assert!(body.get(key).is_some(), "problem without {key}: {body}");
    }
    assert_eq!(body["status"], status);
    body
}

/// A test engine: walks `steps` stages of `step` each, honouring cancellation,
/// and returns a small dance derived from the input. Music containing `FAIL`
/// fails with an invalid option; `PANIC` panics; `BIG` makes a JSON output of
/// [`BIG_OUTPUT`] bytes.
pub struct StepEngine {
    pub steps: usize,
    pub step: Duration,
    pub running: std::sync::atomic::AtomicUsize,
    pub max_running: std::sync::atomic::AtomicUsize,
}

impl StepEngine {
    pub fn new(steps: usize, step: Duration) -> Arc<StepEngine> {
        Arc::new(StepEngine {
            steps,
            step,
            running: Default::default(),
            max_running: Default::default(),
        })
    }
}

impl Engine for StepEngine {
    fn generate(
        &self,
        _library: &Library,
        music: &[u8],
        opts: &GenerateOptions,
        progress: Progress<'_>,
    ) -> Result<Generated, GenerateError> {
        use std::sync::atomic::Ordering::SeqCst;
        let now = self.running.fetch_add(1, SeqCst) + 1;
        self.max_running.fetch_max(now, SeqCst);
        let out = (|| {
            if music.windows(4).any(|w| w == b"FAIL") {
                return Err(GenerateError::InvalidOption(
                    "the test engine was told to fail".into(),
                ));
            }
            if music.windows(5).any(|w| w == b"PANIC") {
                panic!("the test engine was told to panic");
            }
            for i in 0..self.steps {
                let stage = if i < self.steps / 2 {
                    "music"
                } else {
                    "matching"
                };
                if !progress(stage, i as f64 / self.steps as f64) {
                    return Err(GenerateError::Cancelled);
                }
                std::thread::sleep(self.step);
            }
            let bvh = format!(
                "HIERARCHY\nROOT hip\n{{\n}}\nMOTION\nFrames: {}\nFrame Time: {}\n",
                music.len(),
                1.0 / opts.fps
            );
            let mut json =
                serde_json::json!({ "frames": music.len(), "seed": opts.seed }).to_string();
            if music.windows(3).any(|w| w == b"BIG") {
                json = big_output();
            }
            let outputs = OutputFormat::ALL
                .into_iter()
                .map(|f| {
                    let body = match f {
                        OutputFormat::Bvh => bvh.clone().into_bytes(),
                        OutputFormat::Glb => b"glTF".to_vec(),
                        _ => json.clone().into_bytes(),
                    };
                    (f, body)
                })
                .collect();
            Ok(Generated {
                outputs,
                report: serde_json::json!({ "steps": self.steps }).to_string(),
                warnings: Vec::new(),
            })
        })();
        self.running.fetch_sub(1, SeqCst);
        out
    }
}

/// Size of the JSON output the test engine makes for music containing `BIG`.
pub const BIG_OUTPUT: usize = 3 * 1024 * 1024 + 17;

/// That output: a JSON string of digits, the same every time.
pub fn big_output() -> String {
    let mut s = String::with_capacity(BIG_OUTPUT);
    s.push('"');
    while s.len() < BIG_OUTPUT - 1 {
        s.push(char::from(b'0' + (s.len() % 10) as u8));
    }
    s.push('"');
    s
}

/// A stand-in library for the test engine (which ignores it).
pub fn test_library() -> Library {
    Library {
        id: 1,
        name: "default".into(),
        version: 1,
        skeleton: dancegraph::motion::Skeleton { joints: vec![] },
        unit_m: 1.0,
        height_m: 1.7,
        clips: vec![],
        graph: dancegraph::graph::MotionGraph::default(),
        model: dancegraph::matching::default_model::default_model(
            &dancegraph::music::feature_names(),
            &dancegraph::motion::feature_names(),
        ),
    }
}

pub async fn spawn_engine(config: Config, engine: Arc<dyn Engine>) -> TestServer {
    spawn_with(config, engine, |library| library.set(test_library())).await
}

/// Music for the real pipeline: a click on every beat at `bpm` over a quiet tone,
/// 22 050 Hz mono WAV.
pub fn click_track(seconds: f64, bpm: f64) -> Vec<u8> {
    let rate = 22_050u32;
    let period = (rate as f64 * 60.0 / bpm) as usize;
    wav(rate, seconds, move |i| {
        let tone =
            ((i as f64 * 2.0 * std::f64::consts::PI * 220.0 / rate as f64).sin() * 1500.0) as i16;
        let phase = i % period;
        let click = if phase < 400 {
            (((phase as f64) * 0.9).sin() * 20000.0 * (1.0 - phase as f64 / 400.0)) as i16
        } else {
            0
        };
        tone.saturating_add(click)
    })
}

/// Send `request` on a fresh TCP connection; returns the whole answer as text.
pub async fn raw_http(base: &str, request: &[u8]) -> String {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let addr = base.trim_start_matches("http://");
    let mut s = tokio::net::TcpStream::connect(addr).await.expect("connect");
    // The server may answer and close before it has read everything.
    let _ = s.write_all(request).await;
    let mut out = Vec::new();
    let read = tokio::time::timeout(Duration::from_secs(20), s.read_to_end(&mut out)).await;
    assert!(read.is_ok(), "no answer within 20 s");
    String::from_utf8_lossy(&out).into_owned()
}

/// Set SQLite's page limit on every connection of the pool (all of them are held
/// at once, so each gets it): 1 makes the database unable to grow, as on a full
/// disk; a large value lifts the limit.
pub async fn set_page_limit(pool: &sqlx::SqlitePool, pages: i64) {
    let mut held = Vec::new();
    for _ in 0..pool.options().get_max_connections() {
        let mut conn = pool.acquire().await.expect("connection");
        sqlx::query(&format!("PRAGMA max_page_count = {pages}"))
            .execute(&mut *conn)
            .await
            .expect("pragma");
        held.push(conn);
    }
}

/// A mono 16-bit PCM WAV of `seconds` at `rate` Hz from `sample(i)`.
pub fn wav(rate: u32, seconds: f64, sample: impl Fn(usize) -> i16) -> Vec<u8> {
    let n = (rate as f64 * seconds) as usize;
    let data_len = (n * 2) as u32;
    let mut out = Vec::with_capacity(44 + n * 2);
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&(36 + data_len).to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&rate.to_le_bytes());
    out.extend_from_slice(&(rate * 2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    for i in 0..n {
        out.extend_from_slice(&sample(i).to_le_bytes());
    }
    out
}

/// The bundled library, ingested once per test binary.
pub fn bundled_library() -> &'static Library {
    static LIB: OnceLock<Library> = OnceLock::new();
    LIB.get_or_init(|| {
        let dir = tempfile::tempdir().expect("tempdir").keep();
        let db = seeded_database(&dir);
        let rt = tokio::runtime::Builder::new_current_thread()
            .enable_all()
            .build()
            .expect("runtime");
        rt.block_on(async {
            let pool = dancegraph::store::open(&sqlite_url(&db))
                .await
                .expect("open db");
            dancegraph::store::load_library(&pool, "default")
                .await
                .expect("load library")
        })
    })
}
