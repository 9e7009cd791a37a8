//! Error answers: `application/problem+json` (RFC 9457)
//! `{"type", "title", "status", "detail", "code"}`, with the status and title of
//! the code in [`ErrorCode`]'s table.

use axum::http::{header, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde::Serialize;

pub use crate::error_code::ErrorCode;

pub const PROBLEM_JSON: &str = "application/problem+json";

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
    pub fn new(code: ErrorCode, detail: impl Into<String>) -> Problem {
        Problem {
            kind: format!("urn:dancegraph:problem:{code}"),
            title: code.title().to_string(),
            status: code.status(),
            detail: detail.into(),
            code: code.to_string(),
        }
    }

    /// The problem of a failed job as stored: a code written by an older version
    /// that the table no longer knows keeps its stored status.
    pub fn stored(code: &str, status: Option<u16>, detail: impl Into<String>) -> Problem {
        match ErrorCode::parse(code) {
            Some(c) => Problem::new(c, detail),
            None => Problem {
                kind: format!("urn:dancegraph:problem:{code}"),
                title: "Error".into(),
                status: status.filter(|s| (400..600).contains(s)).unwrap_or(500),
                detail: detail.into(),
                code: code.to_string(),
            },
        }
    }
}

/// An error answer. Build it from a code in the table; the status comes from there.
#[derive(Debug, Clone)]
pub struct ApiError {
    pub code: ErrorCode,
    pub detail: String,
    pub retry_after: Option<u64>,
    pub www_authenticate: bool,
}

impl ApiError {
    /// The detail of a server-side failure (500) goes to the log, not to the client.
    pub fn new(code: ErrorCode, detail: impl Into<String>) -> ApiError {
        let mut detail = detail.into();
        if code.is_internal() {
            tracing::error!(code = %code, %detail, "internal error");
            detail = "the server failed to answer this request; see its log".into();
        }
        ApiError {
            code,
            detail,
            retry_after: None,
            www_authenticate: false,
        }
    }

    pub fn status(&self) -> StatusCode {
        StatusCode::from_u16(self.code.status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR)
    }

    pub fn retry_after(mut self, secs: u64) -> ApiError {
        self.retry_after = Some(secs);
        self
    }

    pub fn problem(&self) -> Problem {
        Problem::new(self.code, self.detail.clone())
    }

    pub fn internal(err: impl std::fmt::Display) -> ApiError {
        ApiError::new(ErrorCode::InternalError, err.to_string())
    }
}

impl From<sqlx::Error> for ApiError {
    fn from(err: sqlx::Error) -> ApiError {
        ApiError::new(ErrorCode::DatabaseError, err.to_string())
    }
}

impl From<crate::jobs::JobError> for ApiError {
    fn from(err: crate::jobs::JobError) -> ApiError {
        use crate::jobs::JobError;
        let e = ApiError::new(err.code(), err.to_string());
        match err {
            JobError::QueueFull(_) => e.retry_after(5),
            JobError::ShuttingDown => e.retry_after(10),
            JobError::Storage(_) => e.retry_after(30),
            JobError::KeyReused(_) | JobError::Sql(_) => e,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let body = serde_json::to_vec(&self.problem()).unwrap_or_default();
        let mut resp = (self.status(), body).into_response();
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

/// Code for an error answer produced outside the handlers (router, tower layers, hyper).
pub fn code_for_status(status: StatusCode) -> ErrorCode {
    match status.as_u16() {
        400 => ErrorCode::BadRequest,
        404 => ErrorCode::NotFound,
        405 => ErrorCode::MethodNotAllowed,
        406 => ErrorCode::NotAcceptable,
        408 => ErrorCode::RequestTimeout,
        413 => ErrorCode::PayloadTooLarge,
        414 => ErrorCode::UriTooLong,
        415 => ErrorCode::UnsupportedMediaType,
        431 => ErrorCode::HeadersTooLarge,
        503 => ErrorCode::ShuttingDown,
        _ => ErrorCode::InternalError,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn internal_details_stay_in_the_log() {
        let e = ApiError::new(
            ErrorCode::InternalError,
            "task 5 panicked with message \"capacity overflow\"",
        );
        assert!(
            !e.problem().detail.contains("capacity"),
            "{:?}",
            e.problem()
        );
        assert_eq!(e.status(), StatusCode::INTERNAL_SERVER_ERROR);
        let e = ApiError::new(ErrorCode::Silence, "the music is silent");
        assert_eq!(e.problem().detail, "the music is silent");
        assert_eq!(e.problem().status, 422);
    }

    #[test]
    fn stored_problems_keep_unknown_codes() {
        let p = Problem::stored("gone_code", Some(418), "old");
        assert_eq!((p.status, p.code.as_str()), (418, "gone_code"));
        let p = Problem::stored("silence", Some(500), "x");
        assert_eq!(p.status, 422, "the table wins for known codes");
    }

    #[test]
    fn every_bare_status_has_its_own_code() {
        for s in [400u16, 404, 405, 406, 408, 413, 414, 415, 431] {
            let code = code_for_status(StatusCode::from_u16(s).unwrap());
            assert_eq!(code.status(), s, "{code}");
        }
    }
}
