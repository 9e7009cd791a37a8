//! `GET /jobs/{id}/audio`: the job's uploaded music, byte for byte, so the page
//! can play the song the dance was made for. Single byte ranges are answered
//! with 206 so the browser can seek; a range outside the file is 416.

use std::ops::RangeInclusive;

use axum::body::{Body, Bytes};
use axum::extract::{Path, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};

use crate::api::error::{ApiError, ErrorCode};
use crate::api::AppState;
use crate::jobs::db;

pub async fn get_audio(
    State(state): State<AppState>,
    Path(id): Path<String>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    let (bytes, content_type) = db::load_input(&state.pool, &id)
        .await?
        .ok_or_else(|| crate::api::jobs::unknown_job(&id))?;
    if bytes.is_empty() {
        return Err(ApiError::new(
            ErrorCode::UnknownJob,
            "the job's upload is no longer stored",
        ));
    }
    let bytes = Bytes::from(bytes);
    let len = bytes.len() as u64;
    let wanted = headers.get(header::RANGE).map(|v| byte_range(v, len));
    let mut resp = match wanted {
        None | Some(Ok(None)) => (StatusCode::OK, Body::from(bytes)).into_response(),
        Some(Ok(Some(r))) => {
            let (start, end) = (*r.start(), *r.end());
            // Both ends were validated against `len`, which came from a usize.
            let part = bytes.slice(start as usize..=end as usize);
            let mut resp = (StatusCode::PARTIAL_CONTENT, Body::from(part)).into_response();
            if let Ok(v) = HeaderValue::from_str(&format!("bytes {start}-{end}/{len}")) {
                resp.headers_mut().insert(header::CONTENT_RANGE, v);
            }
            resp
        }
        Some(Err(why)) => {
            let mut resp = ApiError::new(
                ErrorCode::RangeNotSatisfiable,
                format!("{why}: the audio is {len} bytes"),
            )
            .into_response();
            if let Ok(v) = HeaderValue::from_str(&format!("bytes */{len}")) {
                resp.headers_mut().insert(header::CONTENT_RANGE, v);
            }
            return Ok(resp);
        }
    };
    let h = resp.headers_mut();
    h.insert(header::CONTENT_TYPE, playable_type(content_type.as_deref()));
    h.insert(header::ACCEPT_RANGES, HeaderValue::from_static("bytes"));
    // An upload never changes under its job id.
    h.insert(
        header::CACHE_CONTROL,
        HeaderValue::from_static("private, max-age=86400"),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    Ok(resp)
}

/// The range to send: `Ok(None)` for the whole file (several ranges are
/// answered with all of it, which RFC 9110 allows, rather than a multipart
/// body), `Err` when the header is malformed or lies outside the file.
fn byte_range(value: &HeaderValue, len: u64) -> Result<Option<RangeInclusive<u64>>, String> {
    let text = value
        .to_str()
        .map_err(|_| "the Range header is not ASCII".to_string())?;
    let ranges = http_range_header::parse_range_header(text)
        .and_then(|parsed| parsed.validate(len))
        .map_err(|e| format!("unsatisfiable range `{}`: {e}", truncate(text)))?;
    Ok(match ranges.as_slice() {
        [one] => Some(one.clone()),
        _ => None,
    })
}

fn truncate(s: &str) -> String {
    s.chars().take(64).collect()
}

/// The upload's own type when it names audio; anything else (or none) is sent
/// as opaque bytes, so a stored type can never make the browser render a page.
fn playable_type(stored: Option<&str>) -> HeaderValue {
    stored
        .map(str::trim)
        .filter(|t| {
            let t = t.to_ascii_lowercase();
            t.starts_with("audio/") || t == "video/ogg" || t == "application/ogg"
        })
        .and_then(|t| HeaderValue::from_str(t).ok())
        .unwrap_or_else(|| HeaderValue::from_static("application/octet-stream"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn range(s: &str, len: u64) -> Result<Option<RangeInclusive<u64>>, String> {
        byte_range(&HeaderValue::from_str(s).unwrap(), len)
    }

    #[test]
    fn ranges_are_clamped_validated_or_refused() {
        assert_eq!(range("bytes=0-", 10), Ok(Some(0..=9)));
        assert_eq!(range("bytes=2-4", 10), Ok(Some(2..=4)));
        assert_eq!(range("bytes=-3", 10), Ok(Some(7..=9)));
        assert_eq!(range("bytes=5-100", 10), Ok(Some(5..=9)));
        assert_eq!(range("bytes=0-1,4-5", 10), Ok(None));
        assert!(range("bytes=10-", 10).is_err());
        assert!(range("bytes=4-2", 10).is_err());
        assert!(range("lines=1-2", 10).is_err());
        assert!(range("bytes=0-0", 0).is_err());
    }

    #[test]
    fn only_audio_types_pass_through() {
        assert_eq!(playable_type(Some("audio/ogg")), "audio/ogg");
        assert_eq!(playable_type(Some("text/html")), "application/octet-stream");
        assert_eq!(playable_type(None), "application/octet-stream");
    }
}
