//! `GET /healthz` (the process answers) and `GET /readyz` (it can do work).

use axum::extract::State;
use axum::http::StatusCode;
use axum::Json;
use serde_json::{json, Value};

use super::AppState;

pub async fn healthz() -> Json<Value> {
    Json(json!({ "status": "ok" }))
}

/// Ready when the database answers and can be written, a library is loaded and
/// the server is not stopping.
pub async fn readyz(State(state): State<AppState>) -> (StatusCode, Json<Value>) {
    let depth = state.jobs.queue_depth().await;
    let database = depth.is_ok();
    let writable = state.jobs.storage.probe(&state.pool).await;
    let library = state.library.get();
    let stopping = state.jobs.is_shutting_down();
    let ready = database && writable && library.is_ok() && !stopping;
    let mut body = json!({
        "ready": ready,
        "database": database,
        "writable": writable,
        "library": match &library {
            Ok(lib) => json!({ "name": lib.name, "version": lib.version, "nodes": lib.graph.nodes.len() }),
            Err(why) => json!({ "error": why.code, "detail": why.message }),
        },
        "shutting_down": stopping,
        "queue_depth": depth.unwrap_or(0),
    });
    if let Some(err) = state.jobs.storage.last_error() {
        body["storage_error"] = json!(err);
    }
    let status = if ready {
        StatusCode::OK
    } else {
        StatusCode::SERVICE_UNAVAILABLE
    };
    (status, Json(body))
}
