//! `GET /motions/{id}/bvh`: one library clip as BVH on the library skeleton, as
//! the generator sees it (retargeted, trimmed), for previews.

use axum::extract::{Path, State};
use axum::http::{header, HeaderValue};
use axum::response::{IntoResponse, Response};

use crate::api::error::{ApiError, ErrorCode};
use crate::api::AppState;

pub async fn get_clip_bvh(
    State(state): State<AppState>,
    Path(id): Path<String>,
) -> Result<Response, ApiError> {
    let id: i64 = id
        .parse()
        .map_err(|_| ApiError::new(ErrorCode::UnknownClip, "clip ids are integers"))?;
    let library = state
        .library
        .get()
        .map_err(|why| ApiError::new(ErrorCode::LibraryNotLoaded, why.message))?;
    // Writing a long clip's text takes a while: keep it off the async runtime.
    let written = tokio::task::spawn_blocking(move || {
        let clip = library.clips.iter().find(|c| c.id == id)?;
        let text = crate::synthesis::write_bvh(&library.skeleton, clip.fps, &clip.values);
        Some((clip.name.clone(), text))
    })
    .await
    .map_err(ApiError::internal)?;
    let (name, text) = written.ok_or_else(|| {
        ApiError::new(
            ErrorCode::UnknownClip,
            format!("no clip {id} in the library in service"),
        )
    })?;
    let mut resp = (
        [(
            header::CONTENT_TYPE,
            HeaderValue::from_static("text/plain; charset=utf-8"),
        )],
        text,
    )
        .into_response();
    let disposition = format!("inline; filename=\"{}.bvh\"", file_stem(&name));
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        resp.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(resp)
}

/// A clip name made safe for a quoted header parameter.
fn file_stem(name: &str) -> String {
    let stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .take(100)
        .collect();
    if stem.is_empty() {
        "clip".into()
    } else {
        stem
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn file_names_lose_quotes_and_paths() {
        assert_eq!(super::file_stem("05_02"), "05_02");
        assert_eq!(super::file_stem("a\"b/c d"), "a_b_c_d");
        assert_eq!(super::file_stem(""), "clip");
    }
}
