//! `GET /rigs`, `POST /rigs`: the characters a dance can be put on.
//!
//! An upload is a BVH (its hierarchy and offsets; at least one frame) or a glTF skin
//! (`.glb`, or `.gltf` JSON), as multipart `file` plus optional `name`, `preset`,
//! `mapping` and `unit_m` fields, or as the raw body with the same names in the query.
//! Adding one needs the admin token, like changing the motion library.

use std::collections::BTreeMap;

use axum::extract::{FromRequest, Multipart, Request, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use super::error::{ApiError, ErrorCode};
use super::AppState;
use crate::rig::{Preset, Rig, RigOptions};

pub async fn list_rigs(State(state): State<AppState>) -> Result<Json<Value>, ApiError> {
    let rigs = crate::store::rigs::list(&state.pool)
        .await
        .map_err(store_error)?;
    Ok(Json(json!({ "rigs": rigs })))
}

fn store_error(e: crate::store::StoreError) -> ApiError {
    ApiError::new(e.code(), e.to_string())
}

/// The upload and its fields, from multipart or from the raw body and query string.
async fn read_upload(
    req: Request,
    mime: &str,
    max: usize,
) -> Result<(Option<String>, Vec<u8>, Vec<(String, String)>), ApiError> {
    let mut fields = super::query_pairs(req.uri())?;
    if mime != "multipart/form-data" {
        let raw = matches!(
            mime,
            "text/plain"
                | "application/octet-stream"
                | "application/x-bvh"
                | "text/x-bvh"
                | "model/gltf-binary"
                | "model/gltf+json"
                | "application/json"
        );
        if !raw {
            return Err(ApiError::new(
                ErrorCode::UnsupportedMediaType,
                "send the rig (BVH or glTF) as the raw body with ?name=, or multipart with a `file` part",
            ));
        }
        return Ok((None, super::generate::read_body(req, max).await?, fields));
    }
    let mut mp = Multipart::from_request(req, &()).await.map_err(|e| {
        ApiError::new(
            ErrorCode::BadRequest,
            format!("malformed multipart body: {e}"),
        )
    })?;
    let mut file = None;
    let too_large = |e| super::motions::multipart_error(e, max);
    while let Some(field) = mp.next_field().await.map_err(too_large)? {
        let name = field.name().unwrap_or("").to_string();
        if name == "file" {
            let file_name = field.file_name().map(str::to_string);
            let data = field.bytes().await.map_err(too_large)?;
            if file.is_some() {
                return Err(ApiError::new(
                    ErrorCode::BadRequest,
                    "send exactly one rig file",
                ));
            }
            file = Some((file_name, data.to_vec()));
        } else {
            fields.push((name, field.text().await.map_err(too_large)?));
        }
    }
    let (file_name, data) =
        file.ok_or_else(|| ApiError::new(ErrorCode::MissingFile, "add the rig as a `file` part"))?;
    Ok((file_name, data, fields))
}

/// The rig's name and how to read it.
fn options(
    file_name: Option<String>,
    fields: &[(String, String)],
    data: &[u8],
) -> Result<(String, RigOptions), ApiError> {
    let mut name = file_name;
    let mut opts = RigOptions::default();
    let bad = |detail: String| ApiError::new(ErrorCode::InvalidOption, detail);
    for (k, v) in fields {
        let v = v.trim();
        match k.as_str() {
            "name" => name = Some(v.to_string()),
            "preset" if v.eq_ignore_ascii_case("auto") => opts.preset = None,
            "preset" => {
                opts.preset = Some(Preset::parse(v).ok_or_else(|| {
                    bad(format!(
                        "`preset` must be auto, {} (got `{}`)",
                        Preset::ALL.map(Preset::name).join(", "),
                        v.chars().take(32).collect::<String>()
                    ))
                })?)
            }
            // An empty field (a form left blank) is no mapping.
            "mapping" if v.trim().is_empty() => {}
            "mapping" => {
                opts.mapping = serde_json::from_str::<BTreeMap<String, String>>(v).map_err(|e| {
                    bad(format!(
                        "`mapping` must be a JSON object of role → joint name: {e}"
                    ))
                })?
            }
            "unit_m" => {
                let u: f64 = v
                    .parse()
                    .map_err(|_| bad("`unit_m` must be a number".into()))?;
                if !(u.is_finite() && u > 0.0 && u <= 1000.0) {
                    return Err(bad("`unit_m` must be a positive number of metres".into()));
                }
                opts.unit_m = Some(u);
            }
            other => {
                return Err(ApiError::new(
                    ErrorCode::UnknownOption,
                    format!("unknown field `{other}`: use name, preset, mapping, unit_m"),
                ))
            }
        }
    }
    let name = name.map(|n| {
        let n = n.trim();
        let stem = [".bvh.gz", ".bvh", ".glb", ".gltf"]
            .iter()
            .find_map(|ext| n.strip_suffix(ext))
            .unwrap_or(n);
        stem.to_string()
    });
    match name {
        // No name (a raw body without `?name=`, a blank field): one made from the content.
        None => Ok((default_name(data), opts)),
        Some(n) if n.is_empty() => Ok((default_name(data), opts)),
        Some(n) if n.chars().count() <= 200 && !n.chars().any(char::is_control) => Ok((n, opts)),
        Some(_) => Err(bad(
            "a rig name is at most 200 characters, without control characters".into(),
        )),
    }
}

/// `rig-` and the first 8 hex digits of the upload's SHA-256.
fn default_name(data: &[u8]) -> String {
    format!("rig-{}", &hex::encode(Sha256::digest(data))[..8])
}

pub async fn upload_rig(
    State(state): State<AppState>,
    headers: HeaderMap,
    req: Request,
) -> Result<Response, ApiError> {
    super::require_admin(&state.settings, &headers)?;
    let max = state.settings.max_upload_bytes;
    let mime = super::media_type(&headers);
    let (file_name, bytes, fields) = read_upload(req, &mime, max).await?;
    let (name, opts) = options(file_name, &fields, &bytes)?;
    if bytes.is_empty() {
        return Err(ApiError::new(
            ErrorCode::EmptyUpload,
            "the rig file is empty",
        ));
    }
    let (rig, bytes) = tokio::task::spawn_blocking(move || {
        let rig = Rig::from_bytes(&name, &bytes, &opts);
        (rig, bytes)
    })
    .await
    .map_err(ApiError::internal)?;
    let rig = rig.map_err(|e| ApiError::new(e.code(), e.to_string()))?;
    let id = crate::store::rigs::insert(&state.pool, &rig, &bytes)
        .await
        .map_err(store_error)?;
    let roles: BTreeMap<String, &str> = rig
        .roles
        .iter()
        .zip(&rig.skeleton.joints)
        .filter_map(|(r, j)| r.map(|r| (r.name(), j.name.as_str())))
        .collect();
    let mut body = rig.summary();
    body["id"] = json!(id);
    body["roles"] = json!(roles);
    Ok((StatusCode::CREATED, Json(body)).into_response())
}

/// The rig a `POST /generate` names by id.
pub async fn lookup(state: &AppState, value: &str) -> Result<Rig, ApiError> {
    let unknown = || {
        let shown: String = value.chars().take(32).collect();
        ApiError::new(
            ErrorCode::UnknownRig,
            format!("no rig `{shown}`: see GET /rigs"),
        )
    };
    let id: i64 = value.trim().parse().map_err(|_| unknown())?;
    crate::store::rigs::get(&state.pool, id)
        .await
        .map_err(store_error)?
        .ok_or_else(unknown)
}
