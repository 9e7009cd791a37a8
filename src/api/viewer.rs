//! The web viewer: `GET /` is a single page that uploads a song, follows the
//! job, plays the dance with its music and explains the match; `GET
//! /assets/{name}` serves its scripts, styles and the vendored three.js. Every
//! file is compiled into the binary (nothing to install next to it) and the
//! page loads nothing from another origin, so it works offline.
//!
//! The page's own data routes: [`audio`] (`GET /jobs/{id}/audio`) and
//! [`clip_bvh`] (`GET /motions/{id}/bvh`).

pub mod audio;
pub mod clip_bvh;

use std::collections::HashMap;
use std::sync::OnceLock;

use axum::extract::Path;
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::routing::get;
use axum::Router;
use sha2::{Digest, Sha256};

use super::error::{ApiError, ErrorCode};
use super::AppState;

/// The viewer's routes, merged into the service's router.
pub fn routes() -> Router<AppState> {
    Router::new()
        .route("/", get(index))
        .route("/assets/{name}", get(asset))
        .route("/jobs/{id}/audio", get(audio::get_audio))
        .route("/motions/{id}/bvh", get(clip_bvh::get_clip_bvh))
}

/// One embedded file, served at `/assets/{name}` (the page at `/`).
pub struct Asset {
    pub name: &'static str,
    pub content_type: &'static str,
    pub body: &'static [u8],
}

const HTML: &str = "text/html; charset=utf-8";
const JS: &str = "text/javascript; charset=utf-8";
const CSS: &str = "text/css; charset=utf-8";
const SVG: &str = "image/svg+xml";
const TEXT: &str = "text/plain; charset=utf-8";

macro_rules! asset {
    ($name:literal, $path:literal, $ct:expr) => {
        Asset {
            name: $name,
            content_type: $ct,
            body: include_bytes!(concat!(env!("CARGO_MANIFEST_DIR"), "/web/", $path)),
        }
    };
}

pub static INDEX: Asset = asset!("index.html", "index.html", HTML);

/// Flat names, so the modules import each other as `./name.js`.
pub static ASSETS: &[Asset] = &[
    asset!("style.css", "style.css", CSS),
    asset!("favicon.svg", "favicon.svg", SVG),
    asset!("main.js", "js/main.js", JS),
    asset!("api.js", "js/api.js", JS),
    asset!("upload.js", "js/upload.js", JS),
    asset!("jobs.js", "js/jobs.js", JS),
    asset!("motion.js", "js/motion.js", JS),
    asset!("player.js", "js/player.js", JS),
    asset!("timeline.js", "js/timeline.js", JS),
    asset!("heatmap.js", "js/heatmap.js", JS),
    asset!("library.js", "js/library.js", JS),
    asset!("three.module.js", "vendor/three/three.module.js", JS),
    asset!("three.core.js", "vendor/three/three.core.js", JS),
    asset!("BVHLoader.js", "vendor/three/BVHLoader.js", JS),
    asset!("OrbitControls.js", "vendor/three/OrbitControls.js", JS),
    asset!("three-LICENSE.txt", "vendor/three/LICENSE", TEXT),
];

/// Only this origin: the page must not reach anywhere else, even by mistake.
const PAGE_CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self'; \
    img-src 'self' data: blob:; media-src 'self' blob:; connect-src 'self'; \
    object-src 'none'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

pub async fn index(headers: HeaderMap) -> Response {
    let mut resp = serve(&INDEX, &headers);
    resp.headers_mut().insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(PAGE_CSP),
    );
    resp
}

pub async fn asset(Path(name): Path<String>, headers: HeaderMap) -> Result<Response, ApiError> {
    let found = ASSETS.iter().find(|a| a.name == name).ok_or_else(|| {
        let shown: String = name.chars().take(64).collect();
        ApiError::new(ErrorCode::NotFound, format!("no asset `{shown}`"))
    })?;
    Ok(serve(found, &headers))
}

/// A weak validator (the body may be gzipped on the way) from the file's hash,
/// computed once: a reload revalidates with a 304 instead of fetching again.
fn etag(asset: &Asset) -> &'static str {
    static TAGS: OnceLock<HashMap<&'static str, String>> = OnceLock::new();
    let tags = TAGS.get_or_init(|| {
        std::iter::once(&INDEX)
            .chain(ASSETS)
            .map(|a| {
                let digest = Sha256::digest(a.body);
                (a.name, format!("W/\"{}\"", hex::encode(&digest[..12])))
            })
            .collect()
    });
    tags.get(asset.name).map_or("", String::as_str)
}

fn serve(asset: &Asset, headers: &HeaderMap) -> Response {
    let tag = etag(asset);
    let fresh = headers
        .get(header::IF_NONE_MATCH)
        .and_then(|v| v.to_str().ok())
        .is_some_and(|v| v.split(',').any(|t| t.trim() == tag || t.trim() == "*"));
    let mut resp = if fresh {
        StatusCode::NOT_MODIFIED.into_response()
    } else {
        (
            [(
                header::CONTENT_TYPE,
                HeaderValue::from_static(asset.content_type),
            )],
            asset.body,
        )
            .into_response()
    };
    let h = resp.headers_mut();
    if let Ok(v) = HeaderValue::from_str(tag) {
        h.insert(header::ETAG, v);
    }
    h.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-cache"));
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    resp
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asset_names_are_unique_and_flat() {
        for (i, a) in ASSETS.iter().enumerate() {
            assert!(!a.name.contains('/'), "{}", a.name);
            assert!(!a.body.is_empty(), "{}", a.name);
            assert!(
                ASSETS[i + 1..].iter().all(|b| b.name != a.name),
                "duplicate {}",
                a.name
            );
        }
    }

    /// Every module the page imports is embedded, and none imports a bare
    /// specifier such as `'three'` (there is no import map: the CSP forbids
    /// inline scripts), so the vendored addons must keep their patched imports.
    #[test]
    fn every_import_resolves_to_an_embedded_asset() {
        let scripts = ASSETS.iter().filter(|a| a.content_type == JS);
        let mut imports = 0;
        for a in scripts {
            let text = std::str::from_utf8(a.body).expect("utf-8 script");
            // Statements only: the vendored files mention bare imports in comments.
            let statements = text.lines().map(str::trim_start).filter(|l| {
                l.starts_with("import ") || l.starts_with("export ") || l.starts_with("} from ")
            });
            for line in statements {
                let Some((_, rest)) = line.split_once(" from ") else {
                    continue;
                };
                let spec = rest
                    .trim_start()
                    .trim_matches(|c| matches!(c, '\'' | '"' | ';'));
                let target = spec.strip_prefix("./").unwrap_or_else(|| {
                    panic!("{} imports `{spec}`: use a ./relative name", a.name)
                });
                assert!(
                    ASSETS.iter().any(|b| b.name == target),
                    "{} imports {spec}, which is not embedded",
                    a.name
                );
                imports += 1;
            }
        }
        assert!(imports > 10, "the scan found the imports ({imports})");
    }

    #[test]
    fn the_page_links_only_embedded_assets() {
        let html = std::str::from_utf8(INDEX.body).unwrap();
        let mut linked = 0;
        for part in html.split("/assets/").skip(1) {
            let name: String = part.chars().take_while(|c| *c != '"').collect();
            assert!(ASSETS.iter().any(|a| a.name == name), "{name}");
            linked += 1;
        }
        assert!(linked >= 3, "the page links its script, style and icon");
        assert!(!html.contains("http://") && !html.contains("https://"));
    }
}
