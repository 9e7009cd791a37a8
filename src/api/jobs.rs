//! `GET /jobs`, `GET|DELETE /jobs/{id}`, `GET /jobs/{id}/result`, `GET /jobs/{id}/report`.

use axum::body::{Body, Bytes};
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde::Serialize;
use serde_json::{json, Value};

use super::error::{ApiError, ErrorCode, Problem};
use super::AppState;
use crate::generate::{GenerateOptions, OutputFormat};
use crate::jobs::db::{self, JobRow, OutputMeta};
use crate::jobs::JobState;

pub const MAX_PAGE: i64 = 100;
/// Largest `offset` of `GET /jobs` (far past any real page, well inside SQLite's integers).
pub const MAX_OFFSET: i64 = 1_000_000_000;
/// Results never change once stored; they go away only when the job is pruned.
const CACHE_CONTROL: &str = "private, max-age=86400, immutable";

/// The status document of a job. A struct rather than a `json!` tree: a page of
/// them is what pollers ask for most, and building maps of boxed values was
/// most of its cost.
#[derive(Serialize)]
pub struct JobStatus<'a> {
    job_id: &'a str,
    state: &'static str,
    progress: f64,
    stage: std::borrow::Cow<'a, str>,
    created_at: &'a str,
    updated_at: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    started_at: Option<&'a str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    finished_at: Option<&'a str>,
    attempts: i64,
    warnings: &'a [String],
    options: Value,
    #[serde(skip_serializing_if = "Option::is_none")]
    result_url: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    report_url: Option<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    error: Option<Problem>,
}

pub fn job_status(row: &JobRow, live: Option<crate::jobs::LiveProgress>) -> JobStatus<'_> {
    let (stage, progress) = match (row.state, live) {
        (JobState::Running, Some(l)) => (l.stage.into(), l.progress),
        _ => (row.stage.as_str().into(), row.progress),
    };
    let succeeded = row.state == JobState::Succeeded;
    JobStatus {
        job_id: &row.id,
        state: row.state.as_str(),
        progress,
        stage,
        created_at: &row.created_at,
        updated_at: &row.updated_at,
        started_at: row.started_at.as_deref(),
        finished_at: row.finished_at.as_deref(),
        attempts: row.attempts,
        warnings: &row.warnings,
        options: options_json(&row.options_json),
        result_url: succeeded.then(|| format!("/jobs/{}/result", row.id)),
        report_url: succeeded.then(|| format!("/jobs/{}/report", row.id)),
        error: row.error_code.as_ref().map(|code| {
            let detail = row.error_message.clone().unwrap_or_default();
            Problem::stored(code, row.error_status, detail)
        }),
    }
}

#[derive(Serialize)]
struct JobPage<'a> {
    jobs: Vec<JobStatus<'a>>,
    total: i64,
    limit: i64,
    offset: i64,
    #[serde(skip_serializing_if = "Option::is_none")]
    next_offset: Option<i64>,
}

/// The stored options as shown: a rig by its id and name, not its whole skeleton.
fn options_json(stored: &str) -> Value {
    let mut v = serde_json::from_str::<Value>(stored).unwrap_or(Value::Null);
    if let Some(rig) = v.get_mut("rig").filter(|r| r.is_object()) {
        *rig = json!({ "id": rig["id"], "name": rig["name"] });
    }
    v
}

async fn find(state: &AppState, id: &str) -> Result<JobRow, ApiError> {
    let row = match state.reads.get(id) {
        Some(row) => row,
        None => db::get(&state.pool, id).await?,
    };
    row.ok_or_else(|| unknown_job(id))
}

pub(super) fn unknown_job(id: &str) -> ApiError {
    let shown: String = id.chars().take(64).collect();
    ApiError::new(
        ErrorCode::UnknownJob,
        format!("no job `{shown}` (finished jobs are pruned after a while)"),
    )
}

pub async fn get_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let row = find(&state, &id).await?;
    Ok(Json(job_status(&row, state.jobs.live_progress(&id))).into_response())
}

fn bad_param(name: &str, expected: &str) -> ApiError {
    ApiError::new(
        ErrorCode::InvalidOption,
        format!("`{name}` must be {expected}"),
    )
}

pub async fn list_jobs(State(state): State<AppState>, uri: Uri) -> Result<Response, ApiError> {
    let mut limit = 20i64;
    let mut offset = 0i64;
    let mut filter = None;
    for (k, v) in super::query_pairs(&uri)? {
        match k.as_str() {
            "limit" => {
                limit = v
                    .parse()
                    .ok()
                    .filter(|n| (1..=MAX_PAGE).contains(n))
                    .ok_or_else(|| {
                        bad_param("limit", &format!("an integer from 1 to {MAX_PAGE}"))
                    })?
            }
            "offset" => {
                offset = v
                    .parse()
                    .ok()
                    .filter(|n| (0..=MAX_OFFSET).contains(n))
                    .ok_or_else(|| {
                        bad_param("offset", &format!("an integer from 0 to {MAX_OFFSET}"))
                    })?
            }
            "state" => {
                filter = Some(JobState::parse(&v).ok_or_else(|| {
                    bad_param("state", "queued, running, succeeded, failed or cancelled")
                })?)
            }
            other => {
                return Err(ApiError::new(
                    ErrorCode::UnknownOption,
                    format!("unknown parameter `{other}`: use limit, offset, state"),
                ))
            }
        }
    }
    let (rows, total) = match state.reads.list(filter, limit, offset) {
        Some(page) => page,
        None => db::list(&state.pool, filter, limit, offset).await?,
    };
    let shown = offset + rows.len() as i64;
    let page = JobPage {
        jobs: rows
            .iter()
            .map(|r| job_status(r, state.jobs.live_progress(&r.id)))
            .collect(),
        total,
        limit,
        offset,
        next_offset: (shown < total).then_some(shown),
    };
    Ok(Json(page).into_response())
}

pub async fn cancel_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    match state.jobs.cancel(&id).await? {
        None => Err(unknown_job(&id)),
        Some(JobState::Cancelled) => {
            let row = find(&state, &id).await?;
            Ok(Json(job_status(&row, None)).into_response())
        }
        Some(other) => Err(ApiError::new(
            ErrorCode::JobAlreadyFinished,
            format!("the job has already {}", other.as_str()),
        )),
    }
}

/// A finished job, or the 409 that says why there is nothing to download.
async fn finished(state: &AppState, id: &str) -> Result<JobRow, ApiError> {
    let row = find(state, id).await?;
    match row.state {
        JobState::Succeeded => Ok(row),
        JobState::Queued | JobState::Running => Err(ApiError::new(
            ErrorCode::JobNotFinished,
            format!(
                "the job is {} ({:.0} %): poll /jobs/{id}",
                row.state.as_str(),
                row.progress * 100.0
            ),
        )
        .retry_after(2)),
        JobState::Failed => Err(ApiError::new(
            ErrorCode::JobFailed,
            format!(
                "the job failed ({}): {}",
                row.error_code.as_deref().unwrap_or("unknown"),
                row.error_message.as_deref().unwrap_or("")
            ),
        )),
        JobState::Cancelled => Err(ApiError::new(
            ErrorCode::JobCancelled,
            "the job was cancelled",
        )),
    }
}

/// The format and content type to send: `?format=`, else `Accept`, else the job's own.
/// Only formats stored for the job are offered: a job finished before a format
/// existed does not have it.
fn wanted(
    uri: &Uri,
    headers: &HeaderMap,
    default: OutputFormat,
    stored: &[String],
) -> Result<(OutputFormat, &'static str), ApiError> {
    let has = |f: OutputFormat| stored.iter().any(|s| s == f.name());
    let mut asked = None;
    for (k, v) in super::query_pairs(uri)? {
        if k != "format" {
            return Err(ApiError::new(
                ErrorCode::UnknownOption,
                format!("unknown parameter `{k}`: use format"),
            ));
        }
        asked = Some(OutputFormat::parse(&v).ok_or_else(|| bad_param("format", &format_names()))?);
    }
    if let Some(f) = asked {
        if !has(f) {
            return Err(ApiError::new(
                ErrorCode::NotAcceptable,
                format!("this job has no `{}` output", f.name()),
            ));
        }
        return Ok((f, f.media_type()));
    }
    // The job's own format first, then the others, then its bytes as a download.
    let mut offers: Vec<(OutputFormat, &'static str)> = Vec::new();
    if has(default) {
        offers.push((default, default.media_type()));
    }
    offers.extend(
        OutputFormat::all()
            .iter()
            .filter(|f| **f != default && has(**f))
            .map(|f| (*f, f.media_type())),
    );
    if let Some(&(first, _)) = offers.first() {
        offers.push((first, "application/octet-stream"));
    }
    let media: Vec<&str> = offers.iter().map(|(_, m)| *m).collect();
    let accept = headers.get(header::ACCEPT).and_then(|v| v.to_str().ok());
    match super::negotiate::choose(accept, &media) {
        Some(i) => Ok(offers[i]),
        None => Err(ApiError::new(
            ErrorCode::NotAcceptable,
            format!("the result is available as {}", media.join(", ")),
        )),
    }
}

pub fn format_names() -> String {
    let names: Vec<String> = OutputFormat::all()
        .iter()
        .map(|f| format!("`{}`", f.name()))
        .collect();
    format!("one of {}", names.join(", "))
}

pub async fn get_result(
    State(state): State<AppState>,
    Path(id): Path<String>,
    uri: Uri,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let row = finished(&state, &id).await?;
    let default = serde_json::from_str::<GenerateOptions>(&row.options_json)
        .map(|o| o.format)
        .unwrap_or(OutputFormat::Bvh);
    let stored = db::output_names(&state.pool, &id).await?;
    let (format, content_type) = wanted(&uri, &headers, default, &stored)?;
    let filename = format!("dance-{id}.{}", format.extension());
    stored_output(
        &state,
        &id,
        format.name(),
        content_type,
        Some(&filename),
        &headers,
    )
    .await
}

pub async fn get_report(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    finished(&state, &id).await?;
    stored_output(&state, &id, "report", "application/json", None, &headers).await
}

/// A stored output, streamed chunk by chunk, with its validator: a result never
/// changes, so its identity (job, output, size) is a strong ETag.
async fn stored_output(
    state: &AppState,
    id: &str,
    name: &str,
    content_type: &'static str,
    filename: Option<&str>,
    headers: &HeaderMap,
) -> Result<Response, ApiError> {
    let meta = db::output_meta(&state.pool, id, name)
        .await?
        .ok_or_else(|| {
            ApiError::new(
                ErrorCode::InternalError,
                format!("succeeded job {id} has no stored `{name}` output"),
            )
        })?;
    let etag = format!("\"{id}.{name}.{}\"", meta.size);
    let mut resp = if if_none_match(headers, &etag) {
        StatusCode::NOT_MODIFIED.into_response()
    } else {
        let mut r = Response::new(stream_chunks(
            state.pool.clone(),
            id.to_string(),
            name,
            &meta,
        ));
        r.headers_mut()
            .insert(header::CONTENT_TYPE, HeaderValue::from_static(content_type));
        r.headers_mut()
            .insert(header::CONTENT_LENGTH, HeaderValue::from(meta.size));
        if let Some(v) = filename
            .and_then(|f| HeaderValue::from_str(&format!("attachment; filename=\"{f}\"")).ok())
        {
            r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
        }
        r
    };
    let h = resp.headers_mut();
    if let Ok(v) = HeaderValue::from_str(&etag) {
        h.insert(header::ETAG, v);
    }
    h.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static(CACHE_CONTROL),
    );
    h.insert(header::VARY, HeaderValue::from_static("accept"));
    Ok(resp)
}

/// `If-None-Match` lists this entity tag (weak comparison, RFC 9110 §13.1.2) or is `*`.
fn if_none_match(headers: &HeaderMap, etag: &str) -> bool {
    headers
        .get_all(header::IF_NONE_MATCH)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(|t| t.trim().trim_start_matches("W/"))
        .any(|t| t == "*" || t == etag)
}

/// The chunks of one output as a body: one small query per chunk, so a large
/// result is never held whole in memory.
fn stream_chunks(pool: sqlx::SqlitePool, id: String, name: &str, meta: &OutputMeta) -> Body {
    let name = name.to_string();
    let chunks = meta.chunks;
    let stream = futures_util::stream::unfold(0i64, move |seq| {
        let (pool, id, name) = (pool.clone(), id.clone(), name.clone());
        async move {
            if seq >= chunks {
                return None;
            }
            let item = match db::output_chunk(&pool, &id, &name, seq).await {
                Ok(Some(bytes)) => Ok(Bytes::from(bytes)),
                Ok(None) => Err(std::io::Error::other(format!(
                    "chunk {seq} of `{name}` of job {id} is missing"
                ))),
                Err(e) => Err(std::io::Error::other(e)),
            };
            if let Err(e) = &item {
                tracing::error!(job = %id, %e, "streaming a result failed");
            }
            let next = if item.is_ok() { seq + 1 } else { chunks };
            Some((item, next))
        }
    });
    // Fused: a layer on top (compression) may poll once more after the end, and an
    // unfused `unfold` panics then.
    Body::from_stream(futures_util::StreamExt::fuse(stream))
}
