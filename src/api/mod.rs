//! The REST API: one module per group of routes, one table of errors ([`error`]).

pub mod conn;
pub mod error;
pub mod generate;
pub mod graph;
pub mod health;
pub mod jobs;
pub mod metrics;
pub mod motions;
pub mod negotiate;
pub mod openapi;
pub mod rigs;
pub mod viewer;

use std::sync::Arc;

use axum::http::HeaderMap;
use sqlx::SqlitePool;

use crate::jobs::{Jobs, LibraryHandle};
use error::{ApiError, ErrorCode};

/// Everything a handler needs; cheap to clone.
#[derive(Clone)]
pub struct AppState {
    pub pool: SqlitePool,
    /// Job status reads that bypass the pool ([`crate::jobs::reader`]).
    pub reads: Arc<crate::jobs::reader::StatusReader>,
    pub jobs: Arc<Jobs>,
    pub library: Arc<LibraryHandle>,
    pub metrics: Arc<metrics::Metrics>,
    pub admin: Arc<dyn motions::LibraryAdmin>,
    pub settings: Arc<ApiSettings>,
    /// CORS origins and request timeout, read when the router is built.
    pub cors: Arc<Vec<String>>,
    pub timeout: std::time::Duration,
}

/// The parts of the configuration the handlers read.
#[derive(Debug, Clone)]
pub struct ApiSettings {
    /// Largest upload accepted, in bytes.
    pub max_upload_bytes: usize,
    /// Bearer token for changing the library; `None` disables those routes.
    pub admin_token: Option<String>,
}

/// Gate for the routes that change the library.
pub fn require_admin(settings: &ApiSettings, headers: &HeaderMap) -> Result<(), ApiError> {
    let Some(expected) = settings.admin_token.as_deref().filter(|t| !t.is_empty()) else {
        return Err(ApiError::new(
            ErrorCode::LibraryAdminDisabled,
            "no admin token is configured (DANCEGRAPH_ADMIN_TOKEN), so the library cannot be changed",
        ));
    };
    let given = headers
        .get(axum::http::header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(bearer_token);
    match given {
        Some(token) if constant_time_eq(token.as_bytes(), expected.as_bytes()) => Ok(()),
        _ => {
            let mut err = ApiError::new(
                ErrorCode::Unauthorized,
                "send `Authorization: Bearer <admin token>`",
            );
            err.www_authenticate = true;
            Err(err)
        }
    }
}

/// The token of `Bearer <token>`; the scheme name is case-insensitive (RFC 9110 §11.1).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme
        .eq_ignore_ascii_case("bearer")
        .then(|| token.trim())
        .filter(|t| !t.is_empty())
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// `name=value` pairs of the query string.
/// The request's media type without parameters, lower-cased (`""` when absent):
/// `Multipart/Form-Data; boundary=x` → `multipart/form-data`.
pub fn media_type(headers: &HeaderMap) -> String {
    headers
        .get(axum::http::header::CONTENT_TYPE)
        .and_then(|v| v.to_str().ok())
        .and_then(|s| s.split(';').next())
        .map(|s| s.trim().to_ascii_lowercase())
        .unwrap_or_default()
}

pub fn query_pairs(uri: &axum::http::Uri) -> Result<Vec<(String, String)>, ApiError> {
    axum::extract::Query::<Vec<(String, String)>>::try_from_uri(uri)
        .map(|q| q.0)
        .map_err(|e| {
            ApiError::new(
                ErrorCode::BadRequest,
                format!("malformed query string: {e}"),
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearer_scheme_is_case_insensitive() {
        for v in ["Bearer abc", "bearer abc", "BEARER  abc ", "  bEaReR abc"] {
            assert_eq!(bearer_token(v), Some("abc"), "{v}");
        }
        for v in ["Basic abc", "Bearer", "Bearer  ", "Bearerabc", ""] {
            assert_eq!(bearer_token(v), None, "{v}");
        }
    }
}
