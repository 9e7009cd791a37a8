//! `GET /jobs`, `GET|DELETE /jobs/{id}`, `GET /jobs/{id}/result`, `GET /jobs/{id}/report`.

use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode, Uri};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};

use super::error::{ApiError, Problem};
use super::AppState;
use crate::generate::{GenerateOptions, OutputFormat};
use crate::jobs::db::{self, JobRow};
use crate::jobs::JobState;

pub const MAX_PAGE: i64 = 100;

/// The status document of a job.
pub fn status_json(row: &JobRow, live: Option<crate::jobs::LiveProgress>) -> Value {
    let (stage, progress) = match (row.state, live) {
        (JobState::Running, Some(l)) => (l.stage, l.progress),
        _ => (row.stage.clone(), row.progress),
    };
    let mut v = json!({
        "job_id": row.id,
        "state": row.state.as_str(),
        "progress": progress,
        "stage": stage,
        "created_at": row.created_at,
        "updated_at": row.updated_at,
        "options": options_json(&row.options_json),
    });
    let obj = v.as_object_mut().expect("json object");
    if let Some(t) = &row.started_at {
        obj.insert("started_at".into(), json!(t));
    }
    if let Some(t) = &row.finished_at {
        obj.insert("finished_at".into(), json!(t));
    }
    if row.state == JobState::Succeeded {
        obj.insert(
            "result_url".into(),
            json!(format!("/jobs/{}/result", row.id)),
        );
        obj.insert(
            "report_url".into(),
            json!(format!("/jobs/{}/report", row.id)),
        );
    }
    if let Some(code) = &row.error_code {
        let status = row
            .error_status
            .and_then(|s| StatusCode::from_u16(s).ok())
            .unwrap_or_else(|| super::error::status_for(code, true));
        let problem = Problem::new(code, status, row.error_message.clone().unwrap_or_default());
        obj.insert(
            "error".into(),
            serde_json::to_value(problem).unwrap_or(Value::Null),
        );
    }
    v
}

/// The job's options as submitted; a rig is shown by its id and name, not its skeleton.
fn options_json(stored: &str) -> Value {
    let mut v = serde_json::from_str::<Value>(stored).unwrap_or(Value::Null);
    if let Some(rig) = v.get_mut("rig").filter(|r| r.is_object()) {
        *rig = json!({ "id": rig["id"], "name": rig["name"] });
    }
    v
}

async fn find(state: &AppState, id: &str) -> Result<JobRow, ApiError> {
    db::get(&state.pool, id)
        .await?
        .ok_or_else(|| unknown_job(id))
}

fn unknown_job(id: &str) -> ApiError {
    let shown: String = id.chars().take(64).collect();
    ApiError::new(
        "unknown_job",
        format!("no job `{shown}` (finished jobs are pruned after a while)"),
    )
}

pub async fn get_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    let row = find(&state, &id).await?;
    Ok(Json(status_json(&row, state.jobs.live_progress(&id))))
}

pub async fn list_jobs(State(state): State<AppState>, uri: Uri) -> Result<Json<Value>, ApiError> {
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
                        ApiError::new("invalid_option", format!("`limit` must be 1 to {MAX_PAGE}"))
                    })?
            }
            "offset" => {
                offset = v.parse().ok().filter(|n: &i64| *n >= 0).ok_or_else(|| {
                    ApiError::new("invalid_option", "`offset` must be a non-negative integer")
                })?
            }
            "state" => {
                filter = Some(JobState::parse(&v).ok_or_else(|| {
                    ApiError::new(
                        "invalid_option",
                        "`state` must be queued, running, succeeded, failed or cancelled",
                    )
                })?)
            }
            other => {
                return Err(ApiError::new(
                    "unknown_option",
                    format!("unknown parameter `{other}`: use limit, offset, state"),
                ))
            }
        }
    }
    let (rows, total) = db::list(&state.pool, filter, limit, offset).await?;
    let jobs: Vec<Value> = rows
        .iter()
        .map(|r| status_json(r, state.jobs.live_progress(&r.id)))
        .collect();
    let mut body = json!({ "jobs": jobs, "total": total, "limit": limit, "offset": offset });
    if offset + (rows.len() as i64) < total {
        body["next_offset"] = json!(offset + rows.len() as i64);
    }
    Ok(Json(body))
}

pub async fn cancel_job(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Json<Value>, ApiError> {
    match state.jobs.cancel(&id).await? {
        None => Err(unknown_job(&id)),
        Some(JobState::Cancelled) => {
            let row = find(&state, &id).await?;
            Ok(Json(status_json(&row, None)))
        }
        Some(other) => Err(ApiError::new(
            "job_already_finished",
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
            "job_not_finished",
            format!(
                "the job is {} ({:.0} %): poll /jobs/{id}",
                row.state.as_str(),
                row.progress * 100.0
            ),
        )
        .retry_after(2)),
        JobState::Failed => Err(ApiError::new(
            "job_failed",
            format!(
                "the job failed ({}): {}",
                row.error_code.as_deref().unwrap_or("unknown"),
                row.error_message.as_deref().unwrap_or("")
            ),
        )),
        JobState::Cancelled => Err(ApiError::new("job_cancelled", "the job was cancelled")),
    }
}

/// The format asked for, and whether BVH goes out as `application/octet-stream`.
fn wanted(
    uri: &Uri,
    headers: &HeaderMap,
    default: OutputFormat,
) -> Result<(OutputFormat, bool), ApiError> {
    // One parameter at most: the first decides.
    if let Some((k, v)) = super::query_pairs(uri)?.into_iter().next() {
        return match k.as_str() {
            "format" => OutputFormat::parse(&v).map(|f| (f, false)).ok_or_else(|| {
                ApiError::new(
                    "invalid_option",
                    format!("`format` must be {}", super::generate::FORMATS),
                )
            }),
            other => Err(ApiError::new(
                "unknown_option",
                format!("unknown parameter `{other}`: use format"),
            )),
        };
    }
    let accept = headers
        .get(header::ACCEPT)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("*/*");
    let mut any = false;
    for item in accept.split(',') {
        let media = item
            .split(';')
            .next()
            .unwrap_or("")
            .trim()
            .to_ascii_lowercase();
        match media.as_str() {
            "application/json" if default == OutputFormat::BvhJson => {
                return Ok((OutputFormat::BvhJson, false))
            }
            "application/json" => return Ok((OutputFormat::Json, false)),
            "model/gltf-binary" => return Ok((OutputFormat::Glb, false)),
            "text/plain" | "text/*" => return Ok((OutputFormat::Bvh, false)),
            "application/octet-stream" if default == OutputFormat::Glb => {
                return Ok((OutputFormat::Glb, false))
            }
            "application/octet-stream" => return Ok((OutputFormat::Bvh, true)),
            "*/*" | "application/*" | "model/*" | "" => any = true,
            _ => {}
        }
    }
    if !any {
        return Err(ApiError::new(
            "not_acceptable",
            "the result is text/plain or application/octet-stream (BVH), application/json or model/gltf-binary",
        ));
    }
    Ok((default, false))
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
    let (format, octets) = wanted(&uri, &headers, default)?;
    let body = db::output(&state.pool, &id, format).await?.ok_or_else(|| {
        ApiError::new(
            "internal_error",
            format!("the finished job has no stored {} result", format.name()),
        )
    })?;
    let ct = if octets {
        "application/octet-stream"
    } else {
        format.media_type()
    };
    let mut resp = ([(header::CONTENT_TYPE, HeaderValue::from_static(ct))], body).into_response();
    if matches!(format, OutputFormat::Bvh | OutputFormat::Glb) {
        let disposition = format!("attachment; filename=\"dance-{id}.{}\"", format.extension());
        if let Ok(v) = HeaderValue::from_str(&disposition) {
            resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
        }
    }
    Ok(resp)
}

pub async fn get_report(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    finished(&state, &id).await?;
    let result = db::result(&state.pool, &id)
        .await?
        .ok_or_else(|| unknown_job(&id))?;
    let body = result
        .report
        .ok_or_else(|| ApiError::new("internal_error", "the finished job has no stored report"))?;
    Ok((
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("application/json"),
        )],
        body,
    )
        .into_response())
}
