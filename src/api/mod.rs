//! The REST API: one module per group of routes, one table of errors ([`error`]).

pub mod error;
pub mod generate;
pub mod graph;
pub mod health;
pub mod jobs;
pub mod metrics;
pub mod motions;
pub mod openapi;
pub mod rigs;

use std::sync::Arc;

use axum::http::HeaderMap;
use sqlx::SqlitePool;

use crate::jobs::{Jobs, LibraryHandle};
use error::ApiError;

/// Everything a handler needs; cheap to clone.
#[derive(Clone)]
pub struct AppState {
    pub pool: SqlitePool,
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
            "library_admin_disabled",
            "no admin token is configured (DANCEGRAPH_ADMIN_TOKEN), so the library cannot be changed",
        ));
    };
    let given = headers
        .get(axum::http::header::AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::trim);
    match given {
        Some(token) if constant_time_eq(token.as_bytes(), expected.as_bytes()) => Ok(()),
        _ => {
            let mut err =
                ApiError::new("unauthorized", "send `Authorization: Bearer <admin token>`");
            err.www_authenticate = true;
            Err(err)
        }
    }
}

fn constant_time_eq(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |acc, (x, y)| acc | (x ^ y)) == 0
}

/// `name=value` pairs of the query string.
pub fn query_pairs(uri: &axum::http::Uri) -> Result<Vec<(String, String)>, ApiError> {
    axum::extract::Query::<Vec<(String, String)>>::try_from_uri(uri)
        .map(|q| q.0)
        .map_err(|e| ApiError::new("bad_request", format!("malformed query string: {e}")))
}
