//! The viewer's routes over real HTTP: the embedded page and its assets, a
//! job's audio with byte ranges, a library clip as BVH, and the report fields
//! the page draws (both self-similarity matrices, each segment's style).

mod common;

use std::time::Duration;

use common::*;
use serde_json::Value;

const GEN: Duration = Duration::from_secs(300);

/// A server whose jobs finish at once (the test engine), on an empty database.
async fn quick_server(dir: &std::path::Path) -> TestServer {
    let engine = StepEngine::new(1, Duration::ZERO);
    spawn_engine(config(&dir.join("db.sqlite"), 1, 4), engine).await
}

async fn get(srv: &TestServer, path: &str) -> reqwest::Response {
    srv.client.get(srv.url(path)).send().await.expect("GET")
}

async fn get_json(srv: &TestServer, path: &str) -> Value {
    get(srv, path).await.json().await.expect("JSON body")
}

fn header<'a>(resp: &'a reqwest::Response, name: &str) -> &'a str {
    resp.headers()
        .get(name)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_and_its_assets_are_served_from_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let srv = quick_server(dir.path()).await;
    let page = get(&srv, "/").await;
    assert_eq!(page.status(), 200);
    assert_eq!(header(&page, "content-type"), "text/html; charset=utf-8");
    let csp = header(&page, "content-security-policy").to_string();
    assert!(csp.contains("default-src 'self'") && csp.contains("connect-src 'self'"));
    let tag = header(&page, "etag").to_string();
    assert!(tag.starts_with("W/\""), "{tag}");
    let html = page.text().await.unwrap();
    for testid in [
        "data-testid=\"generate\"",
        "data-testid=\"job-state\"",
        "data-testid=\"play\"",
        "data-testid=\"player\"",
        "type=\"file\"",
    ] {
        assert!(html.contains(testid), "the page has {testid}");
    }

    // A reload revalidates instead of downloading again.
    let again = srv
        .client
        .get(srv.url("/"))
        .header("if-none-match", &tag)
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 304);
    assert!(again.bytes().await.unwrap().is_empty());

    // three.js is embedded, compressed on the way when the client accepts gzip.
    let three = srv
        .client
        .get(srv.url("/assets/three.module.js"))
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(three.status(), 200);
    assert_eq!(
        header(&three, "content-type"),
        "text/javascript; charset=utf-8"
    );
    assert_eq!(header(&three, "content-encoding"), "gzip");
    assert_eq!(header(&three, "x-content-type-options"), "nosniff");
    let css = get(&srv, "/assets/style.css").await;
    assert_eq!(header(&css, "content-type"), "text/css; charset=utf-8");
    assert!(css.text().await.unwrap().contains(":root"));

    for missing in [
        "/assets/nothing.js",
        "/assets/..%2FCargo.toml",
        "/assets/js%2Fmain.js",
    ] {
        let resp = get(&srv, missing).await;
        assert_problem(resp, 404, "not_found").await;
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_jobs_audio_is_the_upload_with_byte_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let srv = quick_server(dir.path()).await;
    let music = music_fixture();
    let len = music.len();
    let id = srv.submit(music.clone(), &[]).await;
    let audio = srv.url(&format!("/jobs/{id}/audio"));
    let ranged = |range: Option<&str>| {
        let mut req = srv.client.get(&audio).header("accept-encoding", "gzip");
        if let Some(r) = range {
            req = req.header("range", r);
        }
        req.send()
    };

    let whole = ranged(None).await.unwrap();
    assert_eq!(whole.status(), 200);
    assert_eq!(header(&whole, "content-type"), "audio/ogg");
    assert_eq!(header(&whole, "accept-ranges"), "bytes");
    // Sent as stored: a compressed body would lose the byte ranges.
    assert_eq!(header(&whole, "content-encoding"), "");
    assert_eq!(whole.bytes().await.unwrap().as_ref(), music.as_slice());

    let part = ranged(Some("bytes=100-1099")).await.unwrap();
    assert_eq!(part.status(), 206);
    assert_eq!(
        header(&part, "content-range"),
        format!("bytes 100-1099/{len}")
    );
    assert_eq!(header(&part, "content-length"), "1000");
    assert_eq!(part.bytes().await.unwrap().as_ref(), &music[100..1100]);

    let tail = ranged(Some("bytes=-16")).await.unwrap();
    assert_eq!(tail.status(), 206);
    assert_eq!(tail.bytes().await.unwrap().as_ref(), &music[len - 16..]);
    let open = ranged(Some(&format!("bytes={}-", len - 5))).await.unwrap();
    assert_eq!(open.status(), 206);
    assert_eq!(open.bytes().await.unwrap().as_ref(), &music[len - 5..]);

    // Several ranges: the whole file (no multipart body).
    let several = ranged(Some("bytes=0-9,20-29")).await.unwrap();
    assert_eq!(several.status(), 200);
    assert_eq!(several.bytes().await.unwrap().len(), len);

    for bad in [
        format!("bytes={len}-"),
        "bytes=9-3".into(),
        "pages=1-2".into(),
    ] {
        let resp = ranged(Some(&bad)).await.unwrap();
        assert_eq!(
            header(&resp, "content-range"),
            format!("bytes */{len}"),
            "{bad}"
        );
        assert_problem(resp, 416, "range_not_satisfiable").await;
    }

    let head = srv.client.head(&audio).send().await.unwrap();
    assert_eq!(head.status(), 200);
    assert_eq!(header(&head, "content-length"), len.to_string());

    let unknown = get(&srv, "/jobs/no-such-job/audio").await;
    assert_problem(unknown, 404, "unknown_job").await;

    // A raw upload that names no audio type comes back as opaque bytes.
    let raw = srv
        .client
        .post(srv.url("/generate"))
        .header("content-type", "application/octet-stream")
        .body(music.clone())
        .send()
        .await
        .unwrap();
    assert_eq!(raw.status(), 202);
    let raw_id = raw.json::<Value>().await.unwrap()["job_id"]
        .as_str()
        .unwrap()
        .to_string();
    let back = get(&srv, &format!("/jobs/{raw_id}/audio")).await;
    assert_eq!(header(&back, "content-type"), "application/octet-stream");
    assert_eq!(back.bytes().await.unwrap().len(), len);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_library_clip_comes_as_bvh_on_the_library_skeleton() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn(config(&db, 1, 4), StepEngine::new(1, Duration::ZERO)).await;
    let list: Value = get_json(&srv, "/motions").await;
    let clips = list["clips"].as_array().unwrap();
    assert!(clips.len() > 1);
    let clip = &clips[1];
    let id = clip["id"].as_i64().unwrap();
    let resp = get(&srv, &format!("/motions/{id}/bvh")).await;
    assert_eq!(resp.status(), 200);
    assert_eq!(header(&resp, "content-type"), "text/plain; charset=utf-8");
    assert!(header(&resp, "content-disposition").contains(".bvh\""));
    let text = resp.text().await.unwrap();
    let parsed = dancegraph::motion::parse_bvh(text.as_bytes()).expect("the preview parses as BVH");
    assert_eq!(
        parsed.frame_count() as i64,
        clip["frame_count"].as_i64().unwrap(),
        "every stored frame of the clip"
    );

    for (path, status, code) in [
        ("/motions/999999/bvh", 404, "unknown_clip"),
        ("/motions/first/bvh", 404, "unknown_clip"),
    ] {
        let resp = get(&srv, path).await;
        assert_problem(resp, status, code).await;
    }
    srv.stop().await;
}

fn square(v: &Value, n: usize, what: &str) -> Vec<f64> {
    let rows = v.as_array().unwrap_or_else(|| panic!("{what} is an array"));
    assert_eq!(rows.len(), n, "{what} has a row per segment");
    let mut flat = Vec::with_capacity(n * n);
    for row in rows {
        let row = row.as_array().unwrap();
        assert_eq!(row.len(), n, "{what} is square");
        flat.extend(row.iter().map(|x| x.as_f64().unwrap()));
    }
    for i in 0..n {
        assert_eq!(flat[i * n + i], 0.0, "{what}: a segment is like itself");
        for j in 0..n {
            assert!(flat[i * n + j].is_finite() && flat[i * n + j] >= 0.0);
            assert_eq!(flat[i * n + j], flat[j * n + i], "{what} is symmetric");
        }
    }
    assert!(
        flat.iter().any(|&x| x > 0.0),
        "{what}: segments differ somewhere"
    );
    flat
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_report_carries_both_matrices_and_each_segments_style() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 1, 4)).await;
    let id = srv.submit(music_fixture(), &[("seed", "5")]).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let report: Value = get_json(&srv, &format!("/jobs/{id}/report")).await;
    let segments = report["segments"].as_array().unwrap();
    let n = segments.len();
    assert!(n >= 2, "{report}");
    let music = square(&report["music_ssm"], n, "music_ssm");
    let motion = square(&report["motion_ssm"], n, "motion_ssm");
    // They are the matrices the match was scored on.
    let r = dancegraph::matching::ssm_correlation(&music, &motion);
    let reported = report["ssm_correlation"].as_f64().unwrap();
    assert!((r - reported).abs() < 1e-9, "{r} vs {reported}");

    let list: Value = get_json(&srv, "/motions").await;
    for s in segments {
        for key in ["music_start_s", "music_end_s", "clip", "speed"] {
            assert!(s.get(key).is_some(), "segment without {key}: {s}");
        }
        let clip = list["clips"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == s["clip"])
            .unwrap_or_else(|| panic!("{} is a library clip", s["clip"]));
        assert_eq!(s["style"], clip["style"], "{s}");
    }
    assert!(
        segments.iter().any(|s| s["style"].is_string()),
        "the bundled clips have styles"
    );
    srv.stop().await;
}
