//! A `POST /generate` body as multipart/form-data: the upload checks (parts,
//! options, size, container sniff) answer with a problem or an upload.
#![no_main]

use libfuzzer_sys::fuzz_target;

/// The boundary catches panics of the parsers it wraps (symphonia, bvh_anim) and
/// answers with an error, as the service does: only a panic that escapes it, or an
/// abort, is a crash. libFuzzer's hook would abort on every panic, caught or not.
fn quiet_caught_panics() {
    std::panic::set_hook(Box::new(|_| {}));
}

const MAX: usize = 1 << 20;

fuzz_target!(init: quiet_caught_panics(), |data: &[u8]| {
    let rt = tokio::runtime::Builder::new_current_thread()
        .build()
        .expect("runtime");
    let req = axum::http::Request::builder()
        .method("POST")
        .uri("/generate")
        .header("content-type", "multipart/form-data; boundary=XyZ")
        .body(axum::body::Body::from(data.to_vec()))
        .expect("request");
    rt.block_on(async {
        match dancegraph::api::generate::read_upload(req, MAX).await {
            Ok(up) => assert!(!up.music.is_empty() && up.music.len() <= MAX),
            Err(e) => assert!((400..500).contains(&e.code.status()), "{:?}", e.code),
        }
    });
});
