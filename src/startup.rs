//! Server start-up: configuration, the router with its tower layers, and the
//! service lifecycle (open the database, load the library, recover and run jobs,
//! shut down gracefully).

use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use axum::extract::DefaultBodyLimit;
use axum::http::{header, HeaderName, HeaderValue, Method, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::{delete, get, post};
use axum::Router;
use clap::Parser;
use tokio::net::TcpListener;
use tower_http::catch_panic::CatchPanicLayer;
use tower_http::compression::predicate::{DefaultPredicate, Predicate};
use tower_http::compression::CompressionLayer;
use tower_http::cors::{AllowOrigin, CorsLayer};
use tower_http::limit::RequestBodyLimitLayer;
use tower_http::request_id::{MakeRequestUuid, PropagateRequestIdLayer, SetRequestIdLayer};
use tower_http::timeout::TimeoutLayer;

use crate::api::error::{code_for_status, ApiError, ErrorCode, PROBLEM_JSON};
pub use crate::api::AppState;
use crate::api::{self, ApiSettings};
use crate::jobs::{self, Engine, JobTiming, Jobs, LibraryHandle, Pipeline};
pub use crate::telemetry::LogFormat;

/// `dancegraph serve` options; each flag can also come from the environment.
#[derive(Debug, Clone, clap::Args)]
pub struct Config {
    /// Address to listen on.
    #[arg(long, env = "DANCEGRAPH_BIND", default_value = "127.0.0.1:8080")]
    pub bind: SocketAddr,
    /// SQLite database URL (created and migrated when missing).
    #[arg(long = "database", env = "DATABASE_URL", default_value = crate::config::DEFAULT_DATABASE_URL)]
    pub database_url: String,
    /// Motion library to serve.
    #[arg(long, env = "DANCEGRAPH_LIBRARY", default_value = crate::config::DEFAULT_LIBRARY)]
    pub library: String,
    /// Generation workers (0: accept jobs but run none).
    #[arg(long, env = "DANCEGRAPH_WORKERS", default_value_t = default_workers())]
    pub workers: usize,
    /// Jobs that may wait for a worker; past that, POST /generate answers 503 with Retry-After.
    #[arg(long, env = "DANCEGRAPH_QUEUE", default_value_t = 32)]
    pub queue: usize,
    /// Bearer token for POST/DELETE /motions; without one those routes are disabled.
    #[arg(long, env = "DANCEGRAPH_ADMIN_TOKEN", hide_env_values = true)]
    pub admin_token: Option<String>,
    /// Origins allowed by CORS, comma-separated (`*` for any).
    #[arg(long, env = "DANCEGRAPH_CORS_ORIGINS", value_delimiter = ',')]
    pub cors_origins: Vec<String>,
    /// Finished jobs (with upload and result) are deleted after this long: 90s, 30m, 12h, 7d.
    #[arg(long, env = "DANCEGRAPH_JOB_TTL", default_value = "7d", value_parser = parse_duration)]
    pub job_ttl: Duration,
    /// How often old jobs are pruned and the library's version is checked.
    #[arg(long = "housekeeping", env = "DANCEGRAPH_HOUSEKEEPING", default_value = "10s", value_parser = parse_duration)]
    pub housekeeping_interval: Duration,
    /// Largest upload, in MiB.
    #[arg(long, env = "DANCEGRAPH_MAX_UPLOAD_MB", default_value_t = 64)]
    pub max_upload_mb: usize,
    /// Requests taking longer are answered 408.
    #[arg(long, env = "DANCEGRAPH_REQUEST_TIMEOUT", default_value = "120s", value_parser = parse_duration)]
    pub request_timeout: Duration,
    /// Do not ingest the bundled library into an empty database.
    #[arg(long, env = "DANCEGRAPH_NO_BUNDLED")]
    pub no_bundled: bool,
    /// A running job's claim lasts this long unless its server renews it (every
    /// 0.5 s); a job whose server died is run again once its lease has expired.
    #[arg(long, env = "DANCEGRAPH_LEASE", default_value = "30s", value_parser = parse_duration)]
    pub lease: Duration,
    /// Jobs compute this many nice steps below the server's CPU priority, so
    /// that status polls stay fast while jobs fill every core (0: equal, max 19).
    #[arg(long, env = "DANCEGRAPH_JOB_NICE", default_value_t = 10,
          value_parser = clap::value_parser!(i32).range(0..=19))]
    pub job_nice: i32,
    /// Log lines as `text` (for people) or `json` (one object per line, for log shippers).
    #[arg(long, env = "DANCEGRAPH_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
}

fn default_workers() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .clamp(1, 4)
}

#[derive(Parser)]
struct ConfigOnly {
    #[command(flatten)]
    config: Config,
}

impl Config {
    /// Parse flags as `serve` would (environment variables apply too).
    pub fn from_args<I: IntoIterator<Item = S>, S: Into<std::ffi::OsString> + Clone>(
        args: I,
    ) -> Result<Config, clap::Error> {
        let argv = std::iter::once(std::ffi::OsString::from("serve"))
            .chain(args.into_iter().map(Into::into));
        ConfigOnly::try_parse_from(argv).map(|c| c.config)
    }

    pub fn max_upload_bytes(&self) -> usize {
        self.max_upload_mb.saturating_mul(1024 * 1024)
    }
}

/// `90`, `90s`, `30m`, `12h`, `7d`.
pub fn parse_duration(s: &str) -> Result<Duration, String> {
    let s = s.trim();
    let (num, unit) = s.split_at(s.find(|c: char| !c.is_ascii_digit()).unwrap_or(s.len()));
    let n: u64 = num
        .parse()
        .map_err(|_| format!("`{s}` is not a duration like 90s, 30m, 12h or 7d"))?;
    let mult = match unit {
        "" | "s" => 1,
        "m" => 60,
        "h" => 3600,
        "d" => 86_400,
        _ => return Err(format!("unknown unit in `{s}`: use s, m, h or d")),
    };
    Ok(Duration::from_secs(n.saturating_mul(mult)))
}

/// The router with every route and layer.
pub fn app(state: AppState) -> Router {
    let upload_limit = state.settings.max_upload_bytes;
    let cors = cors_layer(&state.settings_cors());
    let timeout = state.request_timeout();
    let metrics = Arc::clone(&state.metrics);
    let routes = Router::new()
        .route("/generate", post(api::generate::post_generate))
        .route("/jobs", get(api::jobs::list_jobs))
        .route(
            "/jobs/{id}",
            get(api::jobs::get_job).delete(api::jobs::cancel_job),
        )
        .route("/jobs/{id}/result", get(api::jobs::get_result))
        .route("/jobs/{id}/report", get(api::jobs::get_report))
        .route(
            "/motions",
            get(api::motions::list_motions).post(api::motions::upload_motion),
        )
        .route("/motions/{id}", delete(api::motions::delete_motion))
        .route(
            "/rigs",
            get(api::rigs::list_rigs).post(api::rigs::upload_rig),
        )
        .route("/graph", get(api::graph::get_graph))
        .route("/healthz", get(api::health::healthz))
        .route("/readyz", get(api::health::readyz))
        .route("/metrics", get(api::metrics::get_metrics))
        .route("/openapi.yaml", get(api::openapi::openapi_yaml))
        .merge(api::viewer::routes())
        .fallback(|| async {
            ApiError::new(ErrorCode::NotFound, "no such route: see /openapi.yaml")
        })
        .layer(axum::middleware::from_fn(api::metrics::tag_route))
        .with_state(state);

    let request_id = HeaderName::from_static("x-request-id");
    // Multipart bookkeeping rides on top of the file itself.
    let body_limit = upload_limit.saturating_add(1024 * 1024);
    let mut router = routes
        .layer(DefaultBodyLimit::max(body_limit))
        .layer(RequestBodyLimitLayer::new(body_limit))
        .layer(TimeoutLayer::with_status_code(
            StatusCode::REQUEST_TIMEOUT,
            timeout,
        ))
        // A body served in byte ranges (the job's audio) goes out as stored.
        .layer(
            CompressionLayer::new().compress_when(DefaultPredicate::new().and(
                |_: StatusCode,
                 _: axum::http::Version,
                 h: &axum::http::HeaderMap,
                 _: &axum::http::Extensions| {
                    !h.contains_key(header::ACCEPT_RANGES)
                },
            )),
        );
    if let Some(cors) = cors {
        router = router.layer(cors);
    }
    router
        .layer(CatchPanicLayer::custom(
            |_: Box<dyn std::any::Any + Send>| {
                ApiError::new(ErrorCode::InternalError, "the request handler panicked")
                    .into_response()
            },
        ))
        .layer(axum::middleware::map_response(problem_for_bare_errors))
        .layer(axum::middleware::from_fn_with_state(
            metrics,
            api::metrics::track,
        ))
        .layer(PropagateRequestIdLayer::new(request_id.clone()))
        .layer(SetRequestIdLayer::new(request_id, MakeRequestUuid))
}

/// Errors made by layers or the router (413, 408, 405, ...) get a problem body too.
async fn problem_for_bare_errors(resp: Response) -> Response {
    let status = resp.status();
    // A JSON body (a problem, or /readyz's report) is an answer of its own.
    let has_json = resp
        .headers()
        .get(header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| {
            let media = v.split(';').next().unwrap_or("").trim();
            media == "application/json" || media == PROBLEM_JSON
        });
    if !(status.is_client_error() || status.is_server_error()) || has_json {
        return resp;
    }
    let code = code_for_status(status);
    let detail = match status {
        StatusCode::PAYLOAD_TOO_LARGE => {
            "the upload is larger than the configured limit".to_string()
        }
        StatusCode::REQUEST_TIMEOUT => {
            "the request took longer than the configured timeout".to_string()
        }
        StatusCode::METHOD_NOT_ALLOWED => {
            "this route does not take that method: see /openapi.yaml".to_string()
        }
        _ => status.canonical_reason().unwrap_or("error").to_string(),
    };
    let mut out = ApiError::new(code, detail).into_response();
    *out.status_mut() = status;
    for (name, value) in resp.headers() {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH {
            out.headers_mut().insert(name.clone(), value.clone());
        }
    }
    out
}

fn cors_layer(origins: &[String]) -> Option<CorsLayer> {
    let origins: Vec<&str> = origins
        .iter()
        .map(|s| s.trim())
        .filter(|s| !s.is_empty())
        .collect();
    if origins.is_empty() {
        return None;
    }
    let allow = if origins.contains(&"*") {
        AllowOrigin::any()
    } else {
        AllowOrigin::list(origins.iter().filter_map(|o| HeaderValue::from_str(o).ok()))
    };
    Some(
        CorsLayer::new()
            .allow_origin(allow)
            .allow_methods([Method::GET, Method::POST, Method::DELETE])
            .allow_headers([
                header::CONTENT_TYPE,
                header::AUTHORIZATION,
                header::ACCEPT,
                HeaderName::from_static("idempotency-key"),
            ])
            .expose_headers([
                header::LOCATION,
                header::RETRY_AFTER,
                HeaderName::from_static("x-request-id"),
            ]),
    )
}

impl AppState {
    fn settings_cors(&self) -> Vec<String> {
        self.cors.as_ref().clone()
    }
    fn request_timeout(&self) -> Duration {
        self.timeout
    }
}

/// A started service: database open, library loaded, workers running.
pub struct Service {
    pub state: AppState,
    workers: Vec<tokio::task::JoinHandle<()>>,
    housekeeping: tokio::task::JoinHandle<()>,
    /// Jobs waiting at start-up (queued before, or recovered from a dead server).
    pub recovered: usize,
}

impl Service {
    pub async fn start(config: &Config, engine: Arc<dyn Engine>) -> anyhow::Result<Service> {
        Self::start_prepared(config, engine, |_| {}).await
    }

    /// [`Service::start`], with `prepare` called on the library handle after the
    /// library is loaded and before any worker runs: a library set there is the one
    /// recovered jobs see (tests serve a library that is not in the database).
    pub async fn start_prepared(
        config: &Config,
        engine: Arc<dyn Engine>,
        prepare: impl FnOnce(&LibraryHandle),
    ) -> anyhow::Result<Service> {
        use anyhow::Context as _;
        let pool = crate::store::open(&config.database_url)
            .await
            .context("opening the database")?;
        if !config.no_bundled {
            crate::store::ensure_bundled_library(&pool, &config.library)
                .await
                .context("ingesting the bundled motion library")?;
        }
        let library = Arc::new(LibraryHandle::new(&config.library));
        if let Err(err) = library.reload(&pool).await {
            tracing::warn!(%err, "no motion library loaded: jobs will fail until one is ingested");
        }
        prepare(&library);
        let timing = JobTiming {
            lease: config.lease.max(Duration::from_secs(1)),
            nice: config.job_nice,
            ..JobTiming::default()
        };
        let jobs = Jobs::new(
            pool.clone(),
            Arc::clone(&library),
            engine,
            config.queue,
            timing,
        )
        .context("starting the job threads")?;
        jobs.recover().await.context("recovering jobs")?;
        let recovered = jobs.queue_depth().await.context("counting queued jobs")? as usize;
        let workers = jobs::worker::spawn_workers(&jobs, config.workers);
        let every = config.housekeeping_interval.max(Duration::from_secs(1));
        let housekeeping = jobs::prune::spawn(Arc::clone(&jobs), config.job_ttl, every);
        let reads = Arc::new(jobs::reader::StatusReader::for_pool(&pool).await);
        let state = AppState {
            pool,
            reads,
            jobs,
            library,
            metrics: Arc::default(),
            admin: Arc::new(api::motions::StoreAdmin),
            settings: Arc::new(ApiSettings {
                max_upload_bytes: config.max_upload_bytes(),
                admin_token: config.admin_token.clone().filter(|t| !t.is_empty()),
            }),
            cors: Arc::new(config.cors_origins.clone()),
            timeout: config.request_timeout,
        };
        Ok(Service {
            state,
            workers,
            housekeeping,
            recovered,
        })
    }

    /// Serve on `listener` until `shutdown` resolves, then stop taking work,
    /// interrupt running jobs inside their stage (they run again after a
    /// restart), let open requests finish and close the database.
    pub async fn run(
        self,
        listener: TcpListener,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let jobs = Arc::clone(&self.state.jobs);
        let pool = self.state.pool.clone();
        let app = app(self.state);
        axum::serve(api::conn::ProblemListener(listener), app)
            .with_graceful_shutdown(async move {
                shutdown.await;
                jobs.shutdown();
            })
            .await?;
        let stop = async {
            for w in self.workers {
                let _ = w.await;
            }
            let _ = self.housekeeping.await;
        };
        if tokio::time::timeout(Duration::from_secs(30), stop)
            .await
            .is_err()
        {
            tracing::warn!("workers did not stop within 30 s");
        }
        pool.close().await;
        Ok(())
    }
}

/// `dancegraph serve`: bind, start, serve until SIGINT or SIGTERM.
pub async fn serve(config: Config) -> anyhow::Result<()> {
    crate::telemetry::init(crate::telemetry::DEFAULT_FILTER, config.log_format);
    let listener = TcpListener::bind(config.bind)
        .await
        .map_err(|e| anyhow::anyhow!("binding {}: {e}", config.bind))?;
    let service = Service::start(&config, Arc::new(Pipeline)).await?;
    eprintln!(
        "dancegraph listening on http://{} ({} workers, queue {}, {} jobs waiting)",
        listener.local_addr()?,
        config.workers,
        config.queue,
        service.recovered
    );
    service.run(listener, shutdown_signal()).await
}

async fn shutdown_signal() {
    let ctrl_c = async {
        let _ = tokio::signal::ctrl_c().await;
    };
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {},
        _ = term => {},
    }
    eprintln!("dancegraph: shutting down");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn durations_parse() {
        assert_eq!(parse_duration("90").unwrap(), Duration::from_secs(90));
        assert_eq!(parse_duration("30m").unwrap(), Duration::from_secs(1800));
        assert_eq!(
            parse_duration("7d").unwrap(),
            Duration::from_secs(7 * 86_400)
        );
        assert!(parse_duration("soon").is_err());
        assert!(parse_duration("5w").is_err());
    }
}
