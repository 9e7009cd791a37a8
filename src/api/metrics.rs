//! `GET /metrics` in the Prometheus text format: requests by route and status with
//! a latency histogram, jobs by state, queue depth, pipeline stage timings.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::sync::Mutex;
use std::time::Instant;

use axum::extract::{MatchedPath, Request, State};
use axum::http::{header, HeaderValue};
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};

use super::error::ApiError;
use super::AppState;

const BUCKETS: [f64; 10] = [
    0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.5, 2.5,
];

#[derive(Debug, Default)]
struct Histogram {
    counts: [u64; BUCKETS.len()],
    sum: f64,
    count: u64,
}

#[derive(Debug, Default)]
pub struct Metrics {
    requests: Mutex<BTreeMap<(String, String, u16), u64>>,
    latency: Mutex<BTreeMap<String, Histogram>>,
}

impl Metrics {
    pub fn record(&self, method: &str, route: &str, status: u16, seconds: f64) {
        *self
            .requests
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .entry((method.to_string(), route.to_string(), status))
            .or_default() += 1;
        let mut lat = self.latency.lock().unwrap_or_else(|e| e.into_inner());
        let h = lat.entry(route.to_string()).or_default();
        for (i, b) in BUCKETS.iter().enumerate() {
            if seconds <= *b {
                h.counts[i] += 1;
            }
        }
        h.sum += seconds;
        h.count += 1;
    }
}

/// The route template of a matched request, carried out on its response so the
/// outer [`track`] layer can label it.
#[derive(Debug, Clone)]
pub struct RouteLabel(pub String);

/// Label for requests that matched no route: one series, whatever the path.
pub const UNMATCHED: &str = "unmatched";

/// Inner layer (inside the router): remember which route answered.
pub async fn tag_route(req: Request, next: Next) -> Response {
    let route = req
        .extensions()
        .get::<MatchedPath>()
        .map(|p| p.as_str().to_string());
    let mut resp = next.run(req).await;
    if let Some(route) = route {
        resp.extensions_mut().insert(RouteLabel(route));
    }
    resp
}

/// Methods get their own label; anything else (`ZZTOP1`) is `other`.
fn method_label(m: &axum::http::Method) -> &'static str {
    use axum::http::Method;
    match *m {
        Method::GET => "GET",
        Method::HEAD => "HEAD",
        Method::POST => "POST",
        Method::PUT => "PUT",
        Method::DELETE => "DELETE",
        Method::PATCH => "PATCH",
        Method::OPTIONS => "OPTIONS",
        _ => "other",
    }
}

/// Outer layer: count and log every request with its final status, including
/// those answered by the layers (413, 408) or by no route at all.
pub async fn track(
    State(metrics): State<std::sync::Arc<Metrics>>,
    req: Request,
    next: Next,
) -> Response {
    let method = method_label(req.method());
    let request_id = req
        .headers()
        .get("x-request-id")
        .and_then(|v| v.to_str().ok())
        .unwrap_or("-")
        .to_string();
    let start = Instant::now();
    let resp = next.run(req).await;
    let seconds = start.elapsed().as_secs_f64();
    let route = resp
        .extensions()
        .get::<RouteLabel>()
        .map_or(UNMATCHED, |r| r.0.as_str())
        .to_string();
    let status = resp.status().as_u16();
    metrics.record(method, &route, status, seconds);
    tracing::info!(
        target: "dancegraph::request",
        method,
        route = %route,
        status,
        latency_ms = seconds * 1e3,
        request_id = %request_id,
        "request"
    );
    resp
}

fn esc(s: &str) -> String {
    s.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// A metric family's `# HELP` and `# TYPE` lines.
fn family(out: &mut String, name: &str, kind: &str, help: &str) {
    let _ = writeln!(out, "# HELP {name} {help}");
    let _ = writeln!(out, "# TYPE {name} {kind}");
}

/// Requests by method, route and status, and their latency by route.
fn http_metrics(out: &mut String, metrics: &Metrics) {
    family(
        out,
        "dancegraph_http_requests_total",
        "counter",
        "HTTP requests by method, route and status.",
    );
    for ((m, r, s), n) in metrics
        .requests
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
    {
        let _ = writeln!(
            out,
            "dancegraph_http_requests_total{{method=\"{m}\",route=\"{}\",status=\"{s}\"}} {n}",
            esc(r)
        );
    }
    family(
        out,
        "dancegraph_http_request_duration_seconds",
        "histogram",
        "Request latency by route.",
    );
    for (r, h) in metrics
        .latency
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .iter()
    {
        let r = esc(r);
        for (b, c) in BUCKETS.iter().zip(h.counts) {
            let _ = writeln!(
                out,
                "dancegraph_http_request_duration_seconds_bucket{{route=\"{r}\",le=\"{b}\"}} {c}"
            );
        }
        let _ = writeln!(
            out,
            "dancegraph_http_request_duration_seconds_bucket{{route=\"{r}\",le=\"+Inf\"}} {}",
            h.count
        );
        let _ = writeln!(
            out,
            "dancegraph_http_request_duration_seconds_sum{{route=\"{r}\"}} {}",
            h.sum
        );
        let _ = writeln!(
            out,
            "dancegraph_http_request_duration_seconds_count{{route=\"{r}\"}} {}",
            h.count
        );
    }
}

/// Jobs, the queue, the pipeline's stages, storage and the library in service.
async fn job_metrics(out: &mut String, state: &AppState) -> Result<(), ApiError> {
    family(
        out,
        "dancegraph_job_runs_started_total",
        "counter",
        "Job runs this process started.",
    );
    let _ = writeln!(
        out,
        "dancegraph_job_runs_started_total {}",
        state
            .jobs
            .runs_started
            .load(std::sync::atomic::Ordering::Relaxed)
    );
    family(
        out,
        "dancegraph_storage_writable",
        "gauge",
        "1 while the database can be written.",
    );
    let _ = writeln!(
        out,
        "dancegraph_storage_writable {}",
        u8::from(state.jobs.storage.is_writable())
    );
    family(
        out,
        "dancegraph_jobs",
        "gauge",
        "Jobs in the database by state.",
    );
    for (st, n) in crate::jobs::db::counts_by_state(&state.pool).await? {
        let _ = writeln!(out, "dancegraph_jobs{{state=\"{}\"}} {n}", st.as_str());
    }
    family(
        out,
        "dancegraph_queue_depth",
        "gauge",
        "Jobs waiting for a worker.",
    );
    let _ = writeln!(
        out,
        "dancegraph_queue_depth {}",
        state.jobs.queue_depth().await?
    );
    family(
        out,
        "dancegraph_queue_capacity",
        "gauge",
        "Jobs that may wait before submissions are refused.",
    );
    let _ = writeln!(out, "dancegraph_queue_capacity {}", state.jobs.capacity());
    family(
        out,
        "dancegraph_stage_seconds",
        "summary",
        "Wall time spent in each pipeline stage.",
    );
    for (stage, sum, n) in state.jobs.stages.snapshot() {
        let s = esc(&stage);
        let _ = writeln!(out, "dancegraph_stage_seconds_sum{{stage=\"{s}\"}} {sum}");
        let _ = writeln!(out, "dancegraph_stage_seconds_count{{stage=\"{s}\"}} {n}");
    }
    family(
        out,
        "dancegraph_library_version",
        "gauge",
        "Version of the motion library in service (-1: none).",
    );
    let _ = writeln!(
        out,
        "dancegraph_library_version {}",
        state.library.loaded_version().unwrap_or(-1)
    );
    Ok(())
}

pub async fn get_metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    let mut out = String::new();
    http_metrics(&mut out, &state.metrics);
    job_metrics(&mut out, &state).await?;
    Ok((
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; version=0.0.4; charset=utf-8"),
        )],
        out,
    )
        .into_response())
}
