//! The one table of error codes: every error the service answers with, its HTTP
//! status and title, sent as `application/problem+json` (RFC 9457)
//! `{"type", "title", "status", "detail", "code"}`.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

pub const PROBLEM_JSON: &str = "application/problem+json";

/// `(code, status, title)`. Pipeline codes (music, motion, store, generate) are
/// listed too, so a failed job reports the same status a synchronous check would.
pub const ERROR_TABLE: &[(&str, u16, &str)] = &[
    // Requests
    ("bad_request", 400, "Malformed request"),
    ("empty_upload", 400, "The upload is empty"),
    ("missing_file", 400, "No file in the upload"),
    ("invalid_option", 400, "Invalid option value"),
    ("unknown_option", 400, "Unknown option"),
    (
        "invalid_idempotency_key",
        400,
        "Invalid Idempotency-Key header",
    ),
    ("unauthorized", 401, "Missing or wrong bearer token"),
    (
        "library_admin_disabled",
        403,
        "Changing the library is disabled on this server",
    ),
    ("not_found", 404, "No such route"),
    ("unknown_job", 404, "No such job"),
    ("unknown_clip", 404, "No such clip"),
    ("unknown_rig", 404, "No such rig"),
    ("method_not_allowed", 405, "Method not allowed"),
    ("not_acceptable", 406, "No acceptable representation"),
    ("request_timeout", 408, "The request took too long"),
    ("job_not_finished", 409, "The job has not finished yet"),
    ("job_failed", 409, "The job failed"),
    ("job_cancelled", 409, "The job was cancelled"),
    ("job_already_finished", 409, "The job has already finished"),
    ("duplicate_clip", 409, "The clip is already in the library"),
    ("payload_too_large", 413, "The upload is too large"),
    ("unsupported_media_type", 415, "Unsupported content type"),
    // Music (detected by the worker unless noted)
    ("empty", 422, "The audio is empty"),
    ("too_large", 413, "The file is too large"),
    ("too_long", 422, "The music is too long"),
    ("too_many_channels", 422, "The audio has too many channels"),
    ("unsupported_format", 415, "Unsupported audio format"),
    ("not_audio", 422, "The upload is not audio"),
    ("truncated", 422, "The file is truncated"),
    ("decode_failed", 422, "The audio could not be decoded"),
    ("silence", 422, "The music is silent"),
    ("no_beat", 422, "No beat found in the music"),
    // Motion (BVH uploads)
    ("not_bvh", 422, "The upload is not BVH"),
    ("too_many_frames", 422, "The clip has too many frames"),
    (
        "frame_count_mismatch",
        422,
        "The BVH frame count does not match its data",
    ),
    (
        "channel_count_mismatch",
        422,
        "A BVH frame has the wrong number of values",
    ),
    (
        "bad_number",
        422,
        "The BVH holds a value that is not a number",
    ),
    ("parse_failed", 422, "The BVH could not be parsed"),
    (
        "topology_mismatch",
        422,
        "The clip's skeleton does not fit the library",
    ),
    (
        "too_short",
        422,
        "The clip is too short for a 16-beat segment",
    ),
    ("invalid_rig", 422, "The rig cannot be used"),
    // Generation and storage
    ("cancelled", 409, "The job was cancelled"),
    ("empty_library", 503, "The motion library is empty"),
    ("unknown_library", 503, "The motion library does not exist"),
    (
        "library_not_loaded",
        503,
        "The motion library is not loaded",
    ),
    (
        "library_admin_unavailable",
        503,
        "Library administration is not available in this build",
    ),
    ("queue_full", 503, "The job queue is full"),
    ("shutting_down", 503, "The server is shutting down"),
    ("not_implemented", 501, "Not implemented in this build"),
    ("database_error", 500, "Database error"),
    ("database_corrupt", 500, "Corrupt data in the database"),
    ("internal_error", 500, "Internal error"),
];

pub fn lookup(code: &str) -> Option<(StatusCode, &'static str)> {
    ERROR_TABLE
        .iter()
        .find(|(c, _, _)| *c == code)
        .and_then(|(_, s, t)| StatusCode::from_u16(*s).ok().map(|s| (s, *t)))
}

/// Status for a code; codes missing from the table fall back to 422 for input
/// errors and 500 for the rest.
pub fn status_for(code: &str, input: bool) -> StatusCode {
    lookup(code).map(|(s, _)| s).unwrap_or(if input {
        StatusCode::UNPROCESSABLE_ENTITY
    } else {
        StatusCode::INTERNAL_SERVER_ERROR
    })
}

/// The problem document, also embedded as `error` in a failed job's status.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Problem {
    #[serde(rename = "type")]
    pub kind: String,
    pub title: String,
    pub status: u16,
    pub detail: String,
    pub code: String,
}

impl Problem {
    pub fn new(code: &str, status: StatusCode, detail: impl Into<String>) -> Problem {
        let title = lookup(code)
            .map(|(_, t)| t.to_string())
            .unwrap_or_else(|| status.canonical_reason().unwrap_or("Error").to_string());
        Problem {
            kind: format!("urn:dancegraph:problem:{code}"),
            title,
            status: status.as_u16(),
            detail: detail.into(),
            code: code.to_string(),
        }
    }
}

/// An error answer. Build it from a code in the table; the status comes from there.
#[derive(Debug, Clone)]
pub struct ApiError {
    pub status: StatusCode,
    pub code: String,
    pub detail: String,
    pub retry_after: Option<u64>,
    pub www_authenticate: bool,
}

impl ApiError {
    pub fn new(code: &str, detail: impl Into<String>) -> ApiError {
        ApiError::with_status(code, status_for(code, false), detail)
    }

    /// A code from the pipeline: codes missing from the table become 422 when `input`.
    pub fn pipeline(code: &str, input: bool, detail: impl Into<String>) -> ApiError {
        ApiError::with_status(code, status_for(code, input), detail)
    }

    pub fn with_status(code: &str, status: StatusCode, detail: impl Into<String>) -> ApiError {
        ApiError {
            status,
            code: code.to_string(),
            detail: detail.into(),
            retry_after: None,
            www_authenticate: false,
        }
    }

    pub fn retry_after(mut self, secs: u64) -> ApiError {
        self.retry_after = Some(secs);
        self
    }

    pub fn problem(&self) -> Problem {
        Problem::new(&self.code, self.status, self.detail.clone())
    }

    pub fn internal(err: impl std::fmt::Display) -> ApiError {
        tracing::error!(%err, "internal error");
        ApiError::new("internal_error", err.to_string())
    }
}

impl From<sqlx::Error> for ApiError {
    fn from(err: sqlx::Error) -> ApiError {
        tracing::error!(%err, "database error");
        ApiError::new("database_error", "the database could not answer")
    }
}

impl From<crate::jobs::JobError> for ApiError {
    fn from(err: crate::jobs::JobError) -> ApiError {
        match err {
            crate::jobs::JobError::Sql(e) => e.into(),
            crate::jobs::JobError::QueueFull(_) => {
                ApiError::new("queue_full", err.to_string()).retry_after(5)
            }
            crate::jobs::JobError::ShuttingDown => {
                ApiError::new("shutting_down", err.to_string()).retry_after(10)
            }
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut resp = (self.status, body).into_response();
        let headers = resp.headers_mut();
        headers.insert(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON));
        if let Some(secs) = self.retry_after {
            headers.insert(header::RETRY_AFTER, HeaderValue::from(secs));
        }
        if self.www_authenticate {
            headers.insert(header::WWW_AUTHENTICATE, HeaderValue::from_static("Bearer"));
        }
        resp
    }
}

/// Code for an error answer produced outside the handlers (router, tower layers).
pub fn code_for_status(status: StatusCode) -> &'static str {
    match status.as_u16() {
        400 => "bad_request",
        404 => "not_found",
        405 => "method_not_allowed",
        406 => "not_acceptable",
        408 => "request_timeout",
        413 => "payload_too_large",
        415 => "unsupported_media_type",
        503 => "shutting_down",
        _ => "internal_error",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_has_unique_codes_and_error_statuses() {
        for (i, (code, status, _)) in ERROR_TABLE.iter().enumerate() {
            assert!((400..600).contains(status), "{code}");
            assert!(
                ERROR_TABLE[i + 1..].iter().all(|(c, _, _)| c != code),
                "duplicate {code}"
            );
        }
    }

    #[test]
    fn unknown_codes_fall_back_by_kind() {
        assert_eq!(
            status_for("never_heard_of_it", true),
            StatusCode::UNPROCESSABLE_ENTITY
        );
        assert_eq!(
            status_for("never_heard_of_it", false),
            StatusCode::INTERNAL_SERVER_ERROR
        );
        assert_eq!(
            status_for("silence", false),
            StatusCode::UNPROCESSABLE_ENTITY
        );
    }
}
