//! `POST /generate`: take the music, queue a job, answer `202 Accepted`.
//!
//! Checked here, before any job exists: content type, empty or oversized upload,
//! option names and values, and a cheap container sniff that turns away uploads
//! that are no known audio container (`not_audio`). Everything that needs the
//! decoder (truncated or hostile files, silence, too long, no beat) is found by
//! the worker: the job fails with that code and its problem in `GET /jobs/{id}`.

use axum::extract::{FromRequest, Multipart, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::response::{IntoResponse, Response};
use serde_json::json;

use super::error::{ApiError, ErrorCode};
use super::AppState;
use crate::generate::{GenerateOptions, OutputFormat, Strategy};
use crate::jobs::{NewJob, Submitted};

/// Frame rates a client may ask for.
pub const FPS_RANGE: std::ops::RangeInclusive<f64> = 1.0..=240.0;

pub async fn post_generate(
    State(state): State<AppState>,
    headers: HeaderMap,
    req: Request,
) -> Result<Response, ApiError> {
    let idempotency_key = idempotency_key(&headers)?;
    let max = state.settings.max_upload_bytes;
    let mut upload = read_upload(req, max).await?;
    check_style(&state, upload.options.style.as_deref())?;
    // `rig` names a stored rig: looked up now, so a job never starts on an unknown one.
    if let Some(id) = &upload.rig {
        upload.options.rig = Some(super::rigs::lookup(&state, id).await?);
    }
    let options_json = serde_json::to_string(&upload.options).map_err(ApiError::internal)?;
    let (music, music_type) = (upload.music, upload.content_type);
    let submitted = state
        .jobs
        .submit(NewJob {
            options_json,
            input: music,
            input_content_type: music_type,
            idempotency_key,
        })
        .await?;
    let id = submitted.id().to_string();
    let status_url = format!("/jobs/{id}");
    let body = json!({
        "job_id": id,
        "status_url": status_url,
        "result_url": format!("/jobs/{id}/result"),
    });
    let mut resp = (StatusCode::ACCEPTED, axum::Json(body)).into_response();
    if let Ok(loc) = HeaderValue::from_str(&status_url) {
        resp.headers_mut().insert(header::LOCATION, loc);
    }
    if matches!(submitted, Submitted::Existing(_)) {
        resp.headers_mut()
            .insert("idempotent-replayed", HeaderValue::from_static("true"));
    }
    Ok(resp)
}

/// A style the library in service has no motion of is refused now, not by a failed job.
/// (Without a loaded library the job decides, as it does for everything else.)
fn check_style(state: &AppState, style: Option<&str>) -> Result<(), ApiError> {
    let (Some(style), Ok(lib)) = (style, state.library.get()) else {
        return Ok(());
    };
    let styles = crate::store::graph::nodes_per_style(&lib.graph);
    if styles.contains_key(style) && style != "mixed" {
        return Ok(());
    }
    let known: Vec<&str> = styles
        .keys()
        .map(String::as_str)
        .filter(|s| *s != "mixed")
        .collect();
    Err(ApiError::new(
        ErrorCode::UnknownStyle,
        format!(
            "the library has no motion of style `{style}`: it has {}, or `any`",
            known.join(", ")
        ),
    ))
}

fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(v) = headers.get("idempotency-key") else {
        return Ok(None);
    };
    let key = v.to_str().map_err(|_| {
        ApiError::new(
            ErrorCode::InvalidIdempotencyKey,
            "the key must be visible ASCII",
        )
    })?;
    let key = key.trim();
    if key.is_empty() || key.len() > 255 {
        return Err(ApiError::new(
            ErrorCode::InvalidIdempotencyKey,
            "the key must be 1 to 255 characters",
        ));
    }
    Ok(Some(key.to_string()))
}

/// A checked upload: the music, its declared type and the options.
#[derive(Debug)]
pub struct Upload {
    pub music: Vec<u8>,
    pub content_type: Option<String>,
    pub options: GenerateOptions,
    /// The id of a stored rig to put the dance on (`rig` option), not yet looked up.
    pub rig: Option<String>,
}

/// Media types an upload of music may carry: `audio/*`, bytes of no stated type, and the
/// video containers whose sound track the decoder reads (browsers label a `.webm`,
/// `.mp4` or `.ogv` file by its container, as video, whatever it holds; a music video's
/// sound is danced). What the bytes are is then sniffed, whatever the label says.
fn is_audio_media_type(mime: &str) -> bool {
    const VIDEO_CONTAINERS: [&str; 5] = [
        "video/ogg",
        "video/webm",
        "video/mp4",
        "video/x-matroska",
        "video/quicktime",
    ];
    let base = mime.split(';').next().unwrap_or("").trim();
    base.starts_with("audio/")
        || base == "application/octet-stream"
        || VIDEO_CONTAINERS.contains(&base)
}

/// Everything `POST /generate` checks before a job exists: the content type,
/// the multipart structure or raw body, the options, the size and the container.
pub async fn read_upload(req: Request, max: usize) -> Result<Upload, ApiError> {
    let mime = super::media_type(req.headers());
    let (music, content_type, pairs) = if mime == "multipart/form-data" {
        read_multipart(req, max).await?
    } else if is_audio_media_type(&mime) {
        let pairs = super::query_pairs(req.uri())?;
        let body = read_body(req, max).await?;
        (body, Some(mime.clone()), pairs)
    } else {
        return Err(ApiError::new(
            ErrorCode::UnsupportedMediaType,
            format!(
                "send multipart/form-data with a `file` part, or the raw audio with an audio/* (or video/webm, video/mp4, video/ogg) content type (got `{}`)",
                if mime.is_empty() { "none" } else { &mime }
            ),
        ));
    };
    let (rig, pairs): (Vec<_>, Vec<_>) = pairs.into_iter().partition(|(k, _)| k == "rig");
    let options = parse_options(&pairs)?;
    check_music(&music, max)?;
    Ok(Upload {
        music,
        content_type,
        options,
        rig: rig.into_iter().last().map(|(_, id)| id),
    })
}

/// Read a raw body with a hard limit.
pub async fn read_body(req: Request, max: usize) -> Result<Vec<u8>, ApiError> {
    match axum::body::to_bytes(req.into_body(), max).await {
        Ok(b) => Ok(b.to_vec()),
        Err(err) => Err(body_error(&err.to_string(), max)),
    }
}

fn body_error(msg: &str, max: usize) -> ApiError {
    if msg.contains("length limit") {
        too_large(max)
    } else {
        ApiError::new(
            ErrorCode::BadRequest,
            format!("the request body could not be read: {msg}"),
        )
    }
}

fn too_large(max: usize) -> ApiError {
    ApiError::new(
        ErrorCode::PayloadTooLarge,
        format!("uploads are limited to {} bytes", max),
    )
}

/// Multipart: one file part (`file`, `music` or `audio`) and option fields.
async fn read_multipart(
    req: Request,
    max: usize,
) -> Result<(Vec<u8>, Option<String>, Vec<(String, String)>), ApiError> {
    let mut mp = Multipart::from_request(req, &()).await.map_err(|e| {
        ApiError::new(
            ErrorCode::BadRequest,
            format!("malformed multipart body: {e}"),
        )
    })?;
    let mut file: Option<(Vec<u8>, Option<String>)> = None;
    let mut pairs = Vec::new();
    loop {
        let field = match mp.next_field().await {
            Ok(Some(f)) => f,
            Ok(None) => break,
            Err(e) => return Err(multipart_error(e, max)),
        };
        let name = field.name().unwrap_or("").to_string();
        match name.as_str() {
            "file" | "music" | "audio" => {
                let ct = field.content_type().map(|s| s.to_ascii_lowercase());
                if let Some(ct) = &ct {
                    if !is_audio_media_type(ct) {
                        return Err(ApiError::new(ErrorCode::UnsupportedMediaType,
                            format!("the `{name}` part must be audio/*, a video container (video/webm, video/mp4, video/ogg) or application/octet-stream (got `{ct}`)"),
                        ));
                    }
                }
                let data = field.bytes().await.map_err(|e| multipart_error(e, max))?;
                if file.is_some() {
                    return Err(ApiError::new(
                        ErrorCode::BadRequest,
                        "send exactly one music file",
                    ));
                }
                file = Some((data.to_vec(), ct));
            }
            _ => {
                let value = field.text().await.map_err(|e| multipart_error(e, max))?;
                pairs.push((name, value));
            }
        }
    }
    let (data, ct) = file
        .ok_or_else(|| ApiError::new(ErrorCode::MissingFile, "add the music as a `file` part"))?;
    Ok((data, ct, pairs))
}

fn multipart_error(e: axum::extract::multipart::MultipartError, max: usize) -> ApiError {
    if e.status() == StatusCode::PAYLOAD_TOO_LARGE {
        too_large(max)
    } else {
        ApiError::new(
            ErrorCode::BadRequest,
            format!("malformed multipart body: {}", e.body_text()),
        )
    }
}

/// Option names and values, from the query string or the multipart fields.
pub fn parse_options(pairs: &[(String, String)]) -> Result<GenerateOptions, ApiError> {
    let mut opts = GenerateOptions::default();
    for (name, value) in pairs {
        let v = value.trim();
        match name.as_str() {
            "strategy" => {
                opts.strategy = match v.to_ascii_lowercase().as_str() {
                    "matched" => Strategy::Matched,
                    "random" => Strategy::Random,
                    _ => return Err(bad_option("strategy", v, "`matched` or `random`")),
                }
            }
            "format" => {
                opts.format = OutputFormat::parse(v)
                    .ok_or_else(|| bad_option("format", v, &super::jobs::format_names()))?
            }
            "seed" => {
                opts.seed = v
                    .parse()
                    .map_err(|_| bad_option("seed", v, "an integer from 0 to 2^64-1"))?
            }
            "fps" => {
                let fps: f64 = v.parse().map_err(|_| bad_option("fps", v, "a number"))?;
                if !fps.is_finite() || !FPS_RANGE.contains(&fps) {
                    return Err(bad_option("fps", v, "a number from 1 to 240"));
                }
                opts.fps = fps;
            }
            "style" => {
                let ok = (1..=32).contains(&v.len())
                    && v.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
                if !ok {
                    return Err(bad_option("style", v, "a style name such as `salsa`, or `any`"));
                }
                opts.style = crate::generate::style_option(v);
            }
            other => {
                return Err(ApiError::new(
                    ErrorCode::UnknownOption,
                    format!(
                        "unknown option `{other}`: the options are strategy, seed, format, fps, style and rig"
                    ),
                ))
            }
        }
    }
    Ok(opts)
}

fn bad_option(name: &str, value: &str, expected: &str) -> ApiError {
    let shown: String = value.chars().take(64).collect();
    ApiError::new(
        ErrorCode::InvalidOption,
        format!("`{name}` must be {expected} (got `{shown}`)"),
    )
}

fn check_music(music: &[u8], max: usize) -> Result<(), ApiError> {
    if music.is_empty() {
        return Err(ApiError::new(
            ErrorCode::EmptyUpload,
            "the music file is empty",
        ));
    }
    if music.len() > max {
        return Err(too_large(max));
    }
    if !looks_like_audio(music) {
        return Err(ApiError::new(ErrorCode::NotAudio,
            "the upload is no known audio container (WAV, Ogg, FLAC, MP3, AAC/MP4, AIFF, CAF, Matroska/WebM)",
        ));
    }
    Ok(())
}

/// Magic numbers of the containers the decoder reads. Only a first look: a file
/// that passes can still fail to decode in the worker.
pub fn looks_like_audio(b: &[u8]) -> bool {
    let starts = |m: &[u8]| b.starts_with(m);
    let at = |off: usize, m: &[u8]| b.len() >= off + m.len() && &b[off..off + m.len()] == m;
    (starts(b"RIFF") && (at(8, b"WAVE") || at(8, b"RF64")))
        || starts(b"RF64")
        || starts(b"OggS")
        || starts(b"fLaC")
        || starts(b"ID3")
        || (starts(b"FORM") && (at(8, b"AIFF") || at(8, b"AIFC")))
        || starts(b"caff")
        || starts(&[0x1A, 0x45, 0xDF, 0xA3])
        || at(4, b"ftyp")
        // MPEG audio / ADTS frame sync: 11 set bits.
        || (b.len() >= 2 && b[0] == 0xFF && (b[1] & 0xE0) == 0xE0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pairs(p: &[(&str, &str)]) -> Vec<(String, String)> {
        p.iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect()
    }

    #[test]
    fn options_parse_and_reject() {
        let o = parse_options(&pairs(&[
            ("strategy", "random"),
            ("seed", "7"),
            ("format", "glb"),
            ("fps", "60"),
            ("style", "Salsa"),
        ]))
        .expect("valid options");
        assert_eq!(
            (o.strategy, o.seed, o.format, o.fps, o.style.as_deref()),
            (Strategy::Random, 7, OutputFormat::Glb, 60.0, Some("salsa"))
        );
        let any = parse_options(&pairs(&[("style", "any")])).unwrap();
        assert_eq!(any.style, None);
        for bad in [
            ("strategy", "best"),
            ("seed", "-1"),
            ("fps", "0"),
            ("fps", "NaN"),
            ("format", "fbx"),
            ("style", ""),
            ("style", "salsa; drop"),
        ] {
            assert_eq!(
                parse_options(&pairs(&[bad])).unwrap_err().code,
                "invalid_option",
                "{bad:?}"
            );
        }
        assert_eq!(
            parse_options(&pairs(&[("speed", "2")])).unwrap_err().code,
            "unknown_option"
        );
    }

    #[test]
    fn audio_and_video_containers_are_music_uploads() {
        for ok in [
            "audio/ogg",
            "audio/webm; codecs=opus",
            "application/octet-stream",
            "video/webm;codecs=vp8,opus",
            "video/mp4",
            "video/ogg",
        ] {
            assert!(is_audio_media_type(ok), "{ok}");
        }
        for no in [
            "video/avi",
            "text/plain",
            "image/png",
            "application/json",
            "",
        ] {
            assert!(!is_audio_media_type(no), "{no}");
        }
    }

    #[test]
    fn sniff_knows_containers_and_rejects_text() {
        assert!(looks_like_audio(b"OggS\0\x02rest"));
        assert!(looks_like_audio(b"RIFF\x24\0\0\0WAVEfmt "));
        assert!(looks_like_audio(&[0xFF, 0xFB, 0x90, 0x00]));
        assert!(!looks_like_audio(b"HIERARCHY\nROOT hip"));
        assert!(!looks_like_audio(b"\x89PNG\r\n\x1a\n"));
        assert!(!looks_like_audio(b""));
    }
}
