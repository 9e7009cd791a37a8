//! A `POST /generate` body as multipart/form-data: the upload checks (parts,
//! options, size, container sniff) answer with a problem or an upload.
#![no_main]

use libfuzzer_sys::fuzz_target;

const MAX: usize = 1 << 20;

fuzz_target!(|data: &[u8]| {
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
