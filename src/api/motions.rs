//! The motion library over HTTP: `GET /motions`, `POST /motions`, `DELETE /motions/{id}`.
//!
//! Listing, ingesting and deleting go through [`LibraryAdmin`], so the handlers do
//! not depend on how the store spells those operations. Changing the library needs
//! the admin bearer token; after a change the shared library is reloaded.

use std::future::Future;
use std::pin::Pin;

use axum::extract::{FromRequest, Multipart, Path, Request, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use sqlx::SqlitePool;

use super::error::{ApiError, ErrorCode};
use super::AppState;

pub type BoxFuture<'a, T> = Pin<Box<dyn Future<Output = T> + Send + 'a>>;

#[derive(Debug, Clone, thiserror::Error)]
pub enum AdminError {
    #[error("no clip {0}")]
    UnknownClip(i64),
    /// A bad upload or a store failure, with its code (`not_bvh`, `database_error`, ...).
    #[error("{message}")]
    Failed { code: ErrorCode, message: String },
}

impl From<AdminError> for ApiError {
    fn from(e: AdminError) -> ApiError {
        match e {
            AdminError::UnknownClip(_) => ApiError::new(ErrorCode::UnknownClip, e.to_string()),
            AdminError::Failed { code, message } => ApiError::new(code, message),
        }
    }
}

/// The four library operations the API needs; results are passed through as JSON.
pub trait LibraryAdmin: Send + Sync + 'static {
    fn list_clips<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
    ) -> BoxFuture<'a, Result<Value, AdminError>>;
    fn ingest_bvh_bytes<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
        name: &'a str,
        bytes: &'a [u8],
    ) -> BoxFuture<'a, Result<Value, AdminError>>;
    fn delete_clip<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
        id: i64,
    ) -> BoxFuture<'a, Result<(), AdminError>>;
    fn graph_stats<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
    ) -> BoxFuture<'a, Result<Value, AdminError>>;
}

/// The store-backed implementation.
pub struct StoreAdmin;

fn store_error(e: crate::store::StoreError) -> AdminError {
    AdminError::Failed {
        code: e.code(),
        message: e.to_string(),
    }
}

impl LibraryAdmin for StoreAdmin {
    fn list_clips<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
    ) -> BoxFuture<'a, Result<Value, AdminError>> {
        Box::pin(async move {
            let clips = crate::store::list_clips(pool, library)
                .await
                .map_err(store_error)?;
            Ok(serde_json::to_value(clips).expect("clips serialise"))
        })
    }
    fn ingest_bvh_bytes<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
        name: &'a str,
        bytes: &'a [u8],
    ) -> BoxFuture<'a, Result<Value, AdminError>> {
        Box::pin(async move {
            let source = crate::store::ClipSource {
                name: name.to_string(),
                bytes: bytes.to_vec(),
                meta: Default::default(),
                reference: false,
            };
            let params = crate::graph::GraphParams::default();
            match crate::store::ingest(pool, library, vec![source], &params).await {
                Ok(report) => Ok(serde_json::to_value(report).expect("report serialises")),
                Err(e) => Err(AdminError::Failed {
                    code: e.code(),
                    message: e.to_string(),
                }),
            }
        })
    }
    fn delete_clip<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
        id: i64,
    ) -> BoxFuture<'a, Result<(), AdminError>> {
        Box::pin(async move {
            let params = crate::graph::GraphParams::default();
            match crate::store::delete_clip(pool, library, id, &params)
                .await
                .map_err(store_error)?
            {
                true => Ok(()),
                false => Err(AdminError::UnknownClip(id)),
            }
        })
    }
    fn graph_stats<'a>(
        &'a self,
        pool: &'a SqlitePool,
        library: &'a str,
    ) -> BoxFuture<'a, Result<Value, AdminError>> {
        Box::pin(async move {
            let t = crate::store::library_totals(pool, library)
                .await
                .map_err(store_error)?;
            Ok(serde_json::to_value(t).expect("totals serialise"))
        })
    }
}

pub async fn list_motions(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let library = state.library.name();
    let clips = state.admin.list_clips(&state.pool, library).await?;
    Ok(Json(
        json!({ "library": library, "version": state.library.loaded_version(), "clips": clips }),
    ))
}

pub async fn upload_motion(
    State(state): State<AppState>,
    headers: HeaderMap,
    req: Request,
) -> Result<Response, ApiError> {
    super::require_admin(&state.settings, &headers)?;
    let max = state.settings.max_upload_bytes;
    let mime = super::media_type(&headers);
    let query_name = super::query_pairs(req.uri())?
        .into_iter()
        .find(|(k, _)| k == "name")
        .map(|(_, v)| v);
    let (name, bytes) = if mime == "multipart/form-data" {
        let mut mp = Multipart::from_request(req, &()).await.map_err(|e| {
            ApiError::new(
                ErrorCode::BadRequest,
                format!("malformed multipart body: {e}"),
            )
        })?;
        let mut found = None;
        while let Some(field) = mp.next_field().await.map_err(|e| multipart_error(e, max))? {
            if field.name() == Some("file") {
                let fname = field.file_name().map(str::to_string);
                let data = field.bytes().await.map_err(|e| multipart_error(e, max))?;
                found = Some((query_name.clone().or(fname), data.to_vec()));
            }
        }
        found
            .ok_or_else(|| ApiError::new(ErrorCode::MissingFile, "add the BVH as a `file` part"))?
    } else if matches!(
        mime.as_str(),
        "text/plain" | "application/octet-stream" | "application/x-bvh" | "text/x-bvh"
    ) {
        (query_name, super::generate::read_body(req, max).await?)
    } else {
        return Err(ApiError::new(ErrorCode::UnsupportedMediaType,
            "send the BVH as text/plain or application/octet-stream (with ?name=), or multipart with a `file` part",
        ));
    };
    check_bvh(&bytes, max)?;
    let name = clip_name(name.as_deref(), &bytes)?;
    let report = state
        .admin
        .ingest_bvh_bytes(&state.pool, state.library.name(), &name, &bytes)
        .await?;
    let added = report["added"].as_array().is_some_and(|a| !a.is_empty());
    if !added {
        // Same content as a clip in the library (hashed over the BVH text, gzipped or not).
        return Err(ApiError::new(
            ErrorCode::DuplicateClip,
            format!("`{name}` has the same motion as a clip already in the library"),
        ));
    }
    reload(&state).await;
    Ok((StatusCode::CREATED, Json(report)).into_response())
}

pub async fn delete_motion(
    State(state): State<AppState>,
    headers: HeaderMap,
    Path(id): Path<String>,
) -> Result<StatusCode, ApiError> {
    super::require_admin(&state.settings, &headers)?;
    let id: i64 = id
        .parse()
        .map_err(|_| ApiError::new(ErrorCode::UnknownClip, "clip ids are integers"))?;
    state
        .admin
        .delete_clip(&state.pool, state.library.name(), id)
        .await?;
    reload(&state).await;
    Ok(StatusCode::NO_CONTENT)
}

async fn reload(state: &AppState) {
    if let Err(err) = state.library.reload(&state.pool).await {
        tracing::warn!(%err, "reloading the motion library after a change failed");
    }
}

pub(super) fn multipart_error(e: axum::extract::multipart::MultipartError, max: usize) -> ApiError {
    if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
        ApiError::new(
            ErrorCode::PayloadTooLarge,
            format!("uploads are limited to {max} bytes"),
        )
    } else {
        ApiError::new(
            ErrorCode::BadRequest,
            format!("malformed multipart body: {}", e.body_text()),
        )
    }
}

/// The clip's name: `?name=` or the part's file name (without `.bvh`/`.bvh.gz`);
/// without either, one made from the content, so an unnamed upload still works.
fn clip_name(name: Option<&str>, bytes: &[u8]) -> Result<String, ApiError> {
    let name = name.map(str::trim).unwrap_or("");
    let name = name.strip_suffix(".gz").unwrap_or(name);
    let name = name.strip_suffix(".bvh").unwrap_or(name);
    if name.chars().count() > 200 || name.chars().any(char::is_control) {
        return Err(ApiError::new(
            ErrorCode::InvalidOption,
            "a clip name is at most 200 characters, none of them control characters",
        ));
    }
    if name.is_empty() {
        let hash = crate::store::ingest::content_hash(bytes);
        return Ok(format!("upload-{}", &hash[..12]));
    }
    Ok(name.to_string())
}

/// Cheap checks before the parser: size, text, and the `HIERARCHY` keyword.
fn check_bvh(bytes: &[u8], max: usize) -> Result<(), ApiError> {
    if bytes.is_empty() {
        return Err(ApiError::new(
            ErrorCode::EmptyUpload,
            "the BVH file is empty",
        ));
    }
    if bytes.len() > max {
        return Err(ApiError::new(
            ErrorCode::PayloadTooLarge,
            format!("uploads are limited to {max} bytes"),
        ));
    }
    if bytes.starts_with(&[0x1f, 0x8b]) {
        // Gzipped BVH: the parser reads it after decompressing (with a cap).
        return Ok(());
    }
    let head = &bytes[..bytes.len().min(64)];
    let text = String::from_utf8_lossy(head);
    if !text
        .trim_start_matches('\u{feff}')
        .trim_start()
        .starts_with("HIERARCHY")
    {
        return Err(ApiError::new(
            ErrorCode::NotBvh,
            "a BVH file starts with `HIERARCHY`",
        ));
    }
    Ok(())
}
