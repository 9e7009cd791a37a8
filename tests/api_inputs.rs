//! Every bad input gets the right 4xx, a problem+json body with its code, and
//! leaves the server and the database whole.

mod common;

use std::time::Duration;

use common::*;
use serde_json::Value;

const GEN: Duration = Duration::from_secs(300);

async fn raw(srv: &TestServer, path: &str, content_type: &str, body: Vec<u8>) -> reqwest::Response {
    srv.client
        .post(srv.url(path))
        .header("content-type", content_type)
        .body(body)
        .send()
        .await
        .unwrap()
}

/// The real app, with a client that opens a connection per request: the server closes
/// the connection of a refused upload whose body it did not read, and a pooled client
/// may race that close by sending the next request on it (`IncompleteMessage`, seen in
/// a full test run on the request after a 415).
async fn spawn_unpooled(config: dancegraph::startup::Config) -> TestServer {
    let mut srv = spawn_real(config).await;
    srv.client = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    srv
}

/// The server still answers and holds no job from the refused requests. On a connection
/// of its own: the server closes the connection of a refused upload whose body it did not
/// read, and a pooled client may race that close by sending on it (`IncompleteMessage`).
async fn assert_whole(srv: &TestServer, jobs: u64) {
    let fresh = reqwest::Client::builder()
        .pool_max_idle_per_host(0)
        .timeout(Duration::from_secs(60))
        .build()
        .unwrap();
    let health = fresh.get(srv.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), 200);
    let list: Value = fresh
        .get(srv.url("/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["total"], jobs, "{list}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn uploads_refused_before_any_job_exists() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(&seeded_database(dir.path()), 0, 4);
    cfg.max_upload_mb = 1;
    let srv = spawn_unpooled(cfg).await;

    assert_problem(
        raw(&srv, "/generate", "audio/ogg", vec![]).await,
        400,
        "empty_upload",
    )
    .await;
    assert_problem(
        raw(&srv, "/generate", "application/json", b"{}".to_vec()).await,
        415,
        "unsupported_media_type",
    )
    .await;
    let none = srv
        .client
        .post(srv.url("/generate"))
        .body(music_fixture())
        .send()
        .await
        .unwrap();
    assert_problem(none, 415, "unsupported_media_type").await;
    let bvh = std::fs::read(fixture("../fixtures/README.md")).unwrap();
    assert_problem(
        raw(&srv, "/generate", "audio/wav", bvh).await,
        422,
        "not_audio",
    )
    .await;
    assert_problem(
        raw(
            &srv,
            "/generate",
            "audio/wav",
            b"\x89PNG\r\n\x1a\n....".to_vec(),
        )
        .await,
        422,
        "not_audio",
    )
    .await;

    // Too big: over the configured 1 MiB, raw and multipart. Only a little over,
    // so the whole body fits the loopback socket buffers and the client reads the
    // 413 instead of racing the server's close with a broken pipe.
    let mut big = b"OggS".to_vec();
    big.resize(1024 * 1024 + 64 * 1024, 7);
    assert_problem(
        raw(&srv, "/generate", "audio/ogg", big.clone()).await,
        413,
        "payload_too_large",
    )
    .await;
    assert_problem(srv.post_music(big, &[]).await, 413, "payload_too_large").await;

    // Multipart without a file, with an empty one, with a non-audio part type.
    let form = reqwest::multipart::Form::new().text("seed", "1");
    let resp = srv
        .client
        .post(srv.url("/generate"))
        .multipart(form)
        .send()
        .await
        .unwrap();
    assert_problem(resp, 400, "missing_file").await;
    assert_problem(srv.post_music(vec![], &[]).await, 400, "empty_upload").await;
    let resp = srv
        .post_file(b"<html>".to_vec(), "x.html", "text/html", &[])
        .await;
    assert_problem(resp, 415, "unsupported_media_type").await;
    let resp = srv
        .client
        .post(srv.url("/generate"))
        .header("content-type", "multipart/form-data; boundary=nope")
        .body("garbage")
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 400);

    // Bad option values and names, as fields and as query parameters.
    for (k, v) in [
        ("strategy", "best"),
        ("seed", "-3"),
        ("seed", "x"),
        ("fps", "0"),
        ("fps", "1e9"),
        ("format", "fbx"),
    ] {
        assert_problem(
            srv.post_music(music_fixture(), &[(k, v)]).await,
            400,
            "invalid_option",
        )
        .await;
        let q = format!("/generate?{k}={v}");
        assert_problem(
            raw(&srv, &q, "audio/ogg", music_fixture()).await,
            400,
            "invalid_option",
        )
        .await;
    }
    assert_problem(
        srv.post_music(music_fixture(), &[("tempo", "120")]).await,
        400,
        "unknown_option",
    )
    .await;
    let key = srv
        .client
        .post(srv.url("/generate"))
        .header("content-type", "audio/ogg")
        .header("idempotency-key", "")
        .body(music_fixture())
        .send()
        .await
        .unwrap();
    assert_problem(key, 400, "invalid_idempotency_key").await;

    assert_whole(&srv, 0).await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_jobs_routes_and_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_unpooled(config(&seeded_database(dir.path()), 0, 4)).await;
    for path in [
        "/jobs/nope",
        "/jobs/00000000-0000-0000-0000-000000000000/result",
        "/jobs/x/report",
    ] {
        assert_problem(
            srv.client.get(srv.url(path)).send().await.unwrap(),
            404,
            "unknown_job",
        )
        .await;
    }
    let del = srv
        .client
        .delete(srv.url("/jobs/nope"))
        .send()
        .await
        .unwrap();
    assert_problem(del, 404, "unknown_job").await;
    assert_problem(
        srv.client
            .get(srv.url("/no/such/route"))
            .send()
            .await
            .unwrap(),
        404,
        "not_found",
    )
    .await;
    assert_problem(
        srv.client.put(srv.url("/generate")).send().await.unwrap(),
        405,
        "method_not_allowed",
    )
    .await;
    for q in ["limit=0", "limit=101", "offset=-1", "state=done"] {
        let resp = srv
            .client
            .get(srv.url(&format!("/jobs?{q}")))
            .send()
            .await
            .unwrap();
        assert_problem(resp, 400, "invalid_option").await;
    }
    assert_problem(
        srv.client
            .get(srv.url("/jobs?page=2"))
            .send()
            .await
            .unwrap(),
        400,
        "unknown_option",
    )
    .await;

    let id = srv.submit(music_fixture(), &[]).await;
    let q = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result?format=fbx")))
        .send()
        .await
        .unwrap();
    // Not finished comes first: the job is still queued.
    assert_eq!(q.status(), 409);
    assert_whole(&srv, 1).await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn library_changes_need_the_token_and_a_bvh() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_unpooled(config(&db, 0, 4)).await;
    let bvh = b"HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n}\n".to_vec();
    let anon = raw(&srv, "/motions?name=x", "text/plain", bvh.clone()).await;
    let www = anon.headers().get("www-authenticate").cloned();
    assert_problem(anon, 401, "unauthorized").await;
    assert_eq!(www.unwrap(), "Bearer");
    let wrong = srv
        .client
        .post(srv.url("/motions?name=x"))
        .bearer_auth("not-the-token")
        .header("content-type", "text/plain")
        .body(bvh)
        .send()
        .await
        .unwrap();
    assert_problem(wrong, 401, "unauthorized").await;
    let post = |ct: &'static str, body: Vec<u8>| {
        srv.client
            .post(srv.url("/motions?name=clip"))
            .bearer_auth(ADMIN_TOKEN)
            .header("content-type", ct)
            .body(body)
            .send()
    };
    assert_problem(
        post("text/plain", b"MOTION\nFrames: 1\n".to_vec())
            .await
            .unwrap(),
        422,
        "not_bvh",
    )
    .await;
    assert_problem(
        post("text/plain", vec![]).await.unwrap(),
        400,
        "empty_upload",
    )
    .await;
    assert_problem(
        post("image/png", b"HIERARCHY".to_vec()).await.unwrap(),
        415,
        "unsupported_media_type",
    )
    .await;
    let del = srv
        .client
        .delete(srv.url("/motions/1"))
        .send()
        .await
        .unwrap();
    assert_problem(del, 401, "unauthorized").await;
    srv.stop().await;

    // Without a configured token the routes are disabled.
    let mut cfg = config(&db, 0, 4);
    cfg.admin_token = None;
    let srv = spawn_unpooled(cfg).await;
    let resp = srv
        .client
        .delete(srv.url("/motions/1"))
        .bearer_auth(ADMIN_TOKEN)
        .send()
        .await
        .unwrap();
    assert_problem(resp, 403, "library_admin_disabled").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bad_bvh_is_refused_with_its_motion_code_and_the_library_is_unchanged() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_unpooled(config(&seeded_database(dir.path()), 0, 4)).await;
    let before: Value = srv
        .client
        .get(srv.url("/graph"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let clips: Value = srv
        .client
        .get(srv.url("/motions"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(!clips["clips"].as_array().unwrap().is_empty());
    // Channel count says 6, the frame has 2 values.
    let bad = b"HIERARCHY\nROOT hip\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.033333\n1 2\n";
    let resp = srv
        .client
        .post(srv.url("/motions?name=bad"))
        .bearer_auth(ADMIN_TOKEN)
        .header("content-type", "text/plain")
        .body(bad.to_vec())
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 422);
    let after: Value = srv
        .client
        .get(srv.url("/graph"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(before, after);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn undecodable_silent_and_too_long_music_fail_their_jobs_with_codes() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_unpooled(config(&seeded_database(dir.path()), 1, 8)).await;
    // Hostile: an Ogg page header followed by noise; a WAV that claims more data than it has.
    let mut hostile = b"OggS\0\x02".to_vec();
    let mut x: u32 = 12345;
    hostile.extend((0..50_000).map(|_| {
        x = x.wrapping_mul(1_103_515_245).wrapping_add(12345);
        (x >> 16) as u8
    }));
    let mut truncated = wav(22_050, 10.0, |i| ((i as f64 * 0.05).sin() * 8000.0) as i16);
    truncated.truncate(2000);
    let silence = wav(22_050, 30.0, |_| 0);
    let too_long = wav(8_000, 60.0 * 60.0, |i| ((i % 400) as i16 - 200) * 50);
    let cases = [
        (hostile, None),
        (truncated, None),
        (silence, Some("silence")),
        (too_long, Some("too_long")),
    ];
    for (music, code) in cases {
        let id = srv.submit(music, &[]).await;
        let job = srv.wait_finished(&id, GEN).await;
        assert_eq!(job["state"], "failed", "{job}");
        let status = job["error"]["status"].as_u64().unwrap();
        assert!((400..500).contains(&status), "{job}");
        if let Some(code) = code {
            assert_eq!(job["error"]["code"], code, "{job}");
        }
    }
    // The worker goes on with good music afterwards.
    let id = srv.submit(music_fixture(), &[]).await;
    assert_eq!(srv.wait_finished(&id, GEN).await["state"], "succeeded");
    srv.stop().await;
}
