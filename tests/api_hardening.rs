//! Regression tests for the service's hostile-client and operator findings:
//! bounded headers, a full disk, idempotency, validators and negotiation,
//! queue slots, bounded metric labels, hyper's own error answers, the bearer
//! scheme, streamed results.

mod common;
mod music_common;

use std::time::{Duration, Instant};

use common::*;
use serde_json::Value;

const T: Duration = Duration::from_secs(30);
/// The real pipeline in a debug build.
const GEN: Duration = Duration::from_secs(300);

/// A PCM WAV header that claims `rate` Hz and `data_len` bytes, followed by `body`.
fn wav_claiming(rate: u32, data_len: u32, body: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(b"RIFF");
    out.extend_from_slice(&u32::MAX.to_le_bytes());
    out.extend_from_slice(b"WAVEfmt ");
    out.extend_from_slice(&16u32.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&1u16.to_le_bytes());
    out.extend_from_slice(&rate.to_le_bytes());
    out.extend_from_slice(&rate.wrapping_mul(2).to_le_bytes());
    out.extend_from_slice(&2u16.to_le_bytes());
    out.extend_from_slice(&16u16.to_le_bytes());
    out.extend_from_slice(b"data");
    out.extend_from_slice(&data_len.to_le_bytes());
    out.extend_from_slice(body);
    out
}

#[test]
fn hostile_wav_headers_are_refused_before_anything_is_allocated() {
    use dancegraph::music::{decode, Limits};
    let body = vec![0x11u8; 441_000];
    // 4 GHz (the crash), a prime rate near u32::MAX (rubato's sinc table), a rate
    // below telephone speech: all refused from the header.
    for rate in [4_000_000_000u32, 4_294_967_291, 1_000, 0] {
        for data_len in [441_000u32, u32::MAX] {
            let e = decode::decode(&wav_claiming(rate, data_len, &body), &Limits::default())
                .expect_err("refused");
            assert_eq!(e.code(), "bad_sample_rate", "{rate} Hz: {e}");
        }
    }
    // A sane rate with a data length of 4 GiB: the claim exceeds the duration
    // limit and is refused, nothing reserved for it.
    let e = decode::decode(&wav_claiming(44_100, u32::MAX, &body), &Limits::default())
        .expect_err("refused");
    assert_eq!(e.code(), "too_long", "{e}");
    // The highest accepted rate still decodes what is really there.
    let real: Vec<u8> = (0..200_000u32)
        .flat_map(|i| (((i as f32 * 0.01).sin() * 9000.0) as i16).to_le_bytes())
        .collect();
    let d = decode::decode(
        &wav_claiming(decode::MAX_SAMPLE_RATE, real.len() as u32, &real),
        &Limits::default(),
    )
    .unwrap();
    assert_eq!((d.sample_rate, d.samples.len()), (384_000, 200_000));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hostile_wav_fails_its_job_and_the_server_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    let hostile = wav_claiming(4_000_000_000, u32::MAX, &vec![7u8; 441_000]);
    let id = srv.submit(hostile, &[]).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_eq!(job["state"], "failed", "{job}");
    assert_eq!(job["error"]["code"], "bad_sample_rate", "{job}");
    assert_eq!(job["error"]["status"], 422);
    assert_eq!(job["attempts"], 1);
    let ok = srv.submit(click_track(20.0, 120.0), &[]).await;
    assert_eq!(
        srv.wait_finished(&ok, GEN).await["state"],
        "succeeded",
        "the worker goes on"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_full_disk_refuses_uploads_with_503_and_loses_no_accepted_job() {
    let dir = tempfile::tempdir().unwrap();
    let engine = StepEngine::new(30, Duration::from_millis(50));
    let srv = spawn_engine(config(&dir.path().join("db.sqlite"), 1, 4), engine).await;
    let mut big = b"OggS".to_vec();
    big.extend_from_slice(b"BIG");
    let accepted = srv.submit(big, &[]).await;
    srv.wait_state(&accepted, "running", T).await;

    set_page_limit(&srv.state.pool, 1).await;
    let refused = srv.post_music(music_fixture(), &[]).await;
    let retry = refused.headers().get("retry-after").cloned();
    assert_problem(refused, 503, "storage_unavailable").await;
    assert!(retry.is_some(), "503 without Retry-After");
    let ready = srv.client.get(srv.url("/readyz")).send().await.unwrap();
    assert_eq!(ready.status(), 503);
    let body: Value = ready.json().await.unwrap();
    assert_eq!(body["writable"], false, "{body}");
    // The running job cannot store its 3 MiB result: it stays running, retrying,
    // and the server stays not ready all along.
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(3) {
        assert_eq!(srv.job(&accepted).await["state"], "running");
        let ready = srv.client.get(srv.url("/readyz")).send().await.unwrap();
        assert_eq!(ready.status(), 503);
        tokio::time::sleep(Duration::from_millis(100)).await;
    }

    // Space again: the result is stored, and uploads are taken, without a restart.
    set_page_limit(&srv.state.pool, 1 << 30).await;
    let job = srv.wait_finished(&accepted, T).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let result = srv
        .client
        .get(srv.url(&format!("/jobs/{accepted}/result?format=json")))
        .send()
        .await
        .unwrap();
    assert_eq!(result.text().await.unwrap(), big_output());
    let start = Instant::now();
    loop {
        let ready = srv.client.get(srv.url("/readyz")).send().await.unwrap();
        if ready.status() == 200 {
            break;
        }
        assert!(start.elapsed() < T, "never ready again");
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    srv.submit(music_fixture(), &[]).await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idempotency_keys_replay_even_when_full_and_refuse_other_requests() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 0, 1),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let send = |key: &'static str, body: Vec<u8>, query: &'static str| {
        srv.client
            .post(srv.url(&format!("/generate{query}")))
            .header("content-type", "audio/ogg")
            .header("idempotency-key", key)
            .body(body)
            .send()
    };
    let first = send("k1", music_fixture(), "?seed=1").await.unwrap();
    assert_eq!(first.status(), 202);
    let id = first.json::<Value>().await.unwrap()["job_id"].clone();
    // The queue (of one) is full now; the replay still gets its job.
    let again = send("k1", music_fixture(), "?seed=1").await.unwrap();
    assert_eq!(again.status(), 202);
    assert_eq!(again.headers()["idempotent-replayed"], "true");
    assert_eq!(again.json::<Value>().await.unwrap()["job_id"], id);
    let other = send("k2", music_fixture(), "?seed=1").await.unwrap();
    assert_problem(other, 503, "queue_full").await;
    // The same key with other options, or another upload: refused.
    let options = send("k1", music_fixture(), "?seed=2").await.unwrap();
    assert_problem(options, 422, "idempotency_key_reused").await;
    let mut other_music = music_fixture();
    other_music.push(0);
    let upload = send("k1", other_music, "?seed=1").await.unwrap();
    assert_problem(upload, 422, "idempotency_key_reused").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancelled_job_frees_its_queue_slot() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 0, 1),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let a = srv.submit(music_fixture(), &[]).await;
    assert_problem(
        srv.post_music(music_fixture(), &[]).await,
        503,
        "queue_full",
    )
    .await;
    let del = srv
        .client
        .delete(srv.url(&format!("/jobs/{a}")))
        .send()
        .await
        .unwrap();
    assert_eq!(del.status(), 200);
    srv.submit(music_fixture(), &[]).await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_stream_with_validators_and_accept_q_values() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 1, 4),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let mut big = b"OggS".to_vec();
    big.extend_from_slice(b"BIG");
    let id = srv.submit(big, &[]).await;
    assert_eq!(srv.wait_finished(&id, T).await["state"], "succeeded");
    let chunks: i64 =
        sqlx::query_scalar("SELECT chunks FROM job_outputs WHERE job_id = ? AND name = 'json'")
            .bind(&id)
            .fetch_one(&srv.state.pool)
            .await
            .unwrap();
    assert!(chunks > 1, "a 3 MiB result is stored in pieces");

    let get = |path: String, accept: Option<&'static str>, etag: Option<String>| {
        let mut r = srv.client.get(srv.url(&path));
        if let Some(a) = accept {
            r = r.header("accept", a);
        }
        if let Some(e) = etag {
            r = r.header("if-none-match", e);
        }
        r.send()
    };
    let result = format!("/jobs/{id}/result");
    let resp = get(
        result.clone(),
        Some("text/plain;q=0.1, application/json"),
        None,
    )
    .await
    .unwrap();
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.headers()["content-type"], "application/json");
    let etag = resp.headers()["etag"].to_str().unwrap().to_string();
    assert!(resp.headers()["cache-control"]
        .to_str()
        .unwrap()
        .contains("immutable"));
    assert_eq!(resp.text().await.unwrap(), big_output(), "streamed whole");
    // A browser asks for gzip: the streamed chunks go through the compression layer whole.
    let gz = srv
        .client
        .get(srv.url(&result))
        .header("accept", "application/json")
        .header("accept-encoding", "gzip")
        .send()
        .await
        .unwrap();
    assert_eq!(gz.status(), 200);
    assert_eq!(gz.headers()["content-encoding"], "gzip");
    let packed = gz.bytes().await.expect("the whole compressed body");
    let mut unpacked = String::new();
    std::io::Read::read_to_string(
        &mut flate2::read::GzDecoder::new(&packed[..]),
        &mut unpacked,
    )
    .unwrap();
    assert_eq!(unpacked, big_output(), "compressed whole");

    let cached = get(result.clone(), Some("application/json"), Some(etag.clone()))
        .await
        .unwrap();
    assert_eq!(cached.status(), 304);
    assert_eq!(cached.headers()["etag"], etag.as_str());
    assert!(cached.bytes().await.unwrap().is_empty());
    let weak = get(
        result.clone(),
        Some("application/json"),
        Some(format!("W/{etag}")),
    )
    .await
    .unwrap();
    assert_eq!(weak.status(), 304, "If-None-Match compares weakly");
    // Another representation has another tag.
    let bvh = get(result.clone(), Some("text/plain"), Some(etag.clone()))
        .await
        .unwrap();
    assert_eq!(bvh.status(), 200);
    assert_ne!(bvh.headers()["etag"], etag.as_str());
    // q=0 refuses; the specific range beats the wildcard.
    let none = get(
        result.clone(),
        Some("application/json;q=0, text/plain;q=0, application/octet-stream;q=0"),
        None,
    )
    .await
    .unwrap();
    assert_problem(none, 406, "not_acceptable").await;
    let octet = get(result.clone(), Some("text/plain;q=0, */*;q=0.5"), None)
        .await
        .unwrap();
    assert_eq!(octet.headers()["content-type"], "application/json");

    let report = get(format!("/jobs/{id}/report"), None, None).await.unwrap();
    let tag = report.headers()["etag"].to_str().unwrap().to_string();
    let again = get(format!("/jobs/{id}/report"), None, Some(tag))
        .await
        .unwrap();
    assert_eq!(again.status(), 304);
    let bad = get(format!("{result}?format=AAA"), None, None)
        .await
        .unwrap();
    assert_problem(bad, 400, "invalid_option").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metric_labels_stay_bounded() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 0, 4),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let zztop = reqwest::Method::from_bytes(b"ZZTOP1").unwrap();
    for i in 0..3 {
        let r = srv
            .client
            .request(zztop.clone(), srv.url("/healthz"))
            .send()
            .await
            .unwrap();
        assert_problem(r, 405, "method_not_allowed").await;
        let r = srv
            .client
            .get(srv.url(&format!("/no/such/{i}")))
            .send()
            .await
            .unwrap();
        assert_problem(r, 404, "not_found").await;
    }
    let metrics = srv
        .client
        .get(srv.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(
        !metrics.contains("ZZTOP1") && !metrics.contains("/no/such"),
        "{metrics}"
    );
    assert!(
        metrics.contains(
            "dancegraph_http_requests_total{method=\"other\",route=\"unmatched\",status=\"405\"} 3"
        ),
        "{metrics}"
    );
    assert!(
        metrics.contains(
            "dancegraph_http_requests_total{method=\"GET\",route=\"unmatched\",status=\"404\"} 3"
        ),
        "{metrics}"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn hyper_errors_carry_problem_bodies_and_the_bearer_scheme_is_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 0, 4),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let long = format!(
        "GET /jobs?x={} HTTP/1.1\r\nhost: localhost\r\n\r\n",
        "a".repeat(70_000)
    );
    let answer = raw_http(&srv.base, long.as_bytes()).await;
    let (head, body) = answer.split_once("\r\n\r\n").expect("an HTTP answer");
    assert!(head.starts_with("HTTP/1.1 414"), "{head}");
    assert!(
        head.contains("content-type: application/problem+json"),
        "{head}"
    );
    let v: Value = serde_json::from_str(body).expect("problem body");
    assert_eq!(
        (v["code"].as_str(), v["status"].as_u64()),
        (Some("uri_too_long"), Some(414))
    );
    let garbage = raw_http(&srv.base, b"NOT HTTP AT ALL\r\n\r\n").await;
    assert!(garbage.starts_with("HTTP/1.1 400"), "{garbage}");
    assert!(garbage.contains("\"code\":\"bad_request\""), "{garbage}");

    for scheme in ["bearer", "BEARER", "Bearer"] {
        let r = srv
            .client
            .delete(srv.url("/motions/999999"))
            .header("authorization", format!("{scheme} {ADMIN_TOKEN}"))
            .send()
            .await
            .unwrap();
        assert_ne!(r.status(), 401, "scheme `{scheme}` refused");
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn status_rows_hold_no_uploads_or_results() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 1, 4),
        StepEngine::new(1, Duration::ZERO),
    )
    .await;
    let id = srv.submit(music_fixture(), &[]).await;
    srv.wait_finished(&id, T).await;
    let widest: i64 = sqlx::query_scalar(
        "SELECT MAX(length(CAST(id || options_json || stage || COALESCE(error_message, '') \
         || COALESCE(warnings_json, '') AS BLOB))) FROM jobs",
    )
    .fetch_one(&srv.state.pool)
    .await
    .unwrap();
    assert!(widest < 2048, "a job row of {widest} bytes");
    let upload = dancegraph::jobs::db::load_input(&srv.state.pool, &id)
        .await
        .unwrap()
        .expect("the upload is kept");
    assert_eq!(upload.0, music_fixture());
    assert_eq!(upload.1.as_deref(), Some("audio/ogg"));
    srv.stop().await;
}

fn gunzip(bytes: &[u8]) -> Vec<u8> {
    use std::io::Read;
    let mut out = Vec::new();
    flate2::read::GzDecoder::new(bytes)
        .read_to_end(&mut out)
        .unwrap();
    out
}

async fn post_bvh(srv: &TestServer, name: &str, body: Vec<u8>) -> reqwest::Response {
    srv.client
        .post(srv.url(&format!("/motions?name={name}")))
        .bearer_auth(ADMIN_TOKEN)
        .header("content-type", "application/octet-stream")
        .body(body)
        .send()
        .await
        .unwrap()
}

fn bundled_bytes() -> Vec<u8> {
    std::fs::read(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/motions/cmu/05_02.bvh.gz"),
    )
    .unwrap()
}

/// The BVH text without its last `drop` frames.
fn shortened(text: &str, drop: usize) -> Vec<u8> {
    let motion = text.find("MOTION").unwrap();
    let mut lines: Vec<&str> = text[motion..].lines().collect();
    let frames: usize = lines[1]
        .trim_start_matches("Frames:")
        .trim()
        .parse()
        .unwrap();
    lines.truncate(lines.len() - drop);
    let count = format!("Frames: {}", frames - drop);
    lines[1] = &count;
    format!("{}{}\n", &text[..motion], lines.join("\n")).into_bytes()
}

async fn clip_ids(srv: &TestServer) -> Vec<i64> {
    let list: Value = srv
        .client
        .get(srv.url("/motions"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    list["clips"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["id"].as_i64().unwrap())
        .collect()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn clips_are_unique_by_motion_and_their_ids_never_come_back() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 0, 4)).await;
    let before = clip_ids(&srv).await;

    // A bundled clip, uploaded uncompressed: the same motion.
    let bundled = bundled_bytes();
    let resp = post_bvh(&srv, "again", gunzip(&bundled)).await;
    assert_problem(resp, 409, "duplicate_clip").await;
    assert_problem(
        post_bvh(&srv, "again", bundled).await,
        409,
        "duplicate_clip",
    )
    .await;
    assert_eq!(clip_ids(&srv).await, before, "nothing added");

    // A new clip (the bundled one without its last 30 frames), twice: added, then refused.
    let clip = shortened(&String::from_utf8(gunzip(&bundled_bytes())).unwrap(), 30);
    let added = post_bvh(&srv, "new", clip.clone()).await;
    assert_eq!(added.status(), 201, "{:?}", added.text().await);
    assert_problem(
        post_bvh(&srv, "new", clip.clone()).await,
        409,
        "duplicate_clip",
    )
    .await;
    let with_new = clip_ids(&srv).await;
    let new_id = *with_new.iter().max().unwrap();
    assert!(!before.contains(&new_id));

    // Deleted and added again: a new id, never the old one.
    let del = srv
        .client
        .delete(srv.url(&format!("/motions/{new_id}")))
        .bearer_auth(ADMIN_TOKEN)
        .send()
        .await
        .unwrap();
    assert_eq!(del.status(), 204);
    let again = post_bvh(&srv, "new", clip).await;
    assert_eq!(again.status(), 201);
    let ids = clip_ids(&srv).await;
    let newest = *ids.iter().max().unwrap();
    assert!(newest > new_id, "id {new_id} came back as {newest}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_absurd_frame_time_is_refused_and_no_internals_leak() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 0, 4)).await;
    let text = String::from_utf8(gunzip(
        &std::fs::read(fixture("motion/cmu_93_04.bvh.gz")).unwrap(),
    ))
    .unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("Frame Time:"))
        .unwrap()
        .to_string();
    for bad in ["1e-300", "0.0000001", "2", "0"] {
        let hostile = text.replace(&line, &format!("Frame Time: {bad}"));
        let resp = post_bvh(&srv, "fast", hostile.into_bytes()).await;
        let body = assert_problem(resp, 422, "bad_frame_time").await;
        let s = body.to_string();
        assert!(!s.contains("panic") && !s.contains("capacity"), "{s}");
    }
    srv.stop().await;
}

/// One worker; job A is cancelled inside a stage, so job B waiting behind it starts.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_inside_a_stage_answers_at_once_and_frees_the_worker() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    let long = click_track(240.0, 118.0);
    let a = srv.submit(long.clone(), &[]).await;
    let b = srv.submit(long, &[("seed", "2")]).await;
    // Inside the analysis: the first stage a client can see.
    let start = Instant::now();
    loop {
        let job = srv.job(&a).await;
        if job["state"] == "running" && job["stage"] != "starting" {
            break;
        }
        assert!(start.elapsed() < GEN, "A never ran: {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let t = Instant::now();
    let del = srv
        .client
        .delete(srv.url(&format!("/jobs/{a}")))
        .send()
        .await
        .unwrap();
    let answered = t.elapsed();
    assert_eq!(del.status(), 200);
    // Debug build, shared CI cores: generous bounds, still far below a stage's length.
    assert!(
        answered < Duration::from_secs(1),
        "DELETE took {answered:?}"
    );
    srv.wait_state(&b, "running", Duration::from_secs(5)).await;
    let freed = t.elapsed();
    assert!(freed < Duration::from_secs(5), "worker busy for {freed:?}");
    assert_eq!(srv.job(&a).await["state"], "cancelled");
    srv.stop().await;
}

/// SIGTERM (a graceful stop) interrupts a job inside its stage and queues it again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_graceful_stop_interrupts_the_running_stage_and_requeues_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 1, 4)).await;
    let a = srv.submit(click_track(240.0, 118.0), &[]).await;
    let start = Instant::now();
    loop {
        let job = srv.job(&a).await;
        if job["state"] == "running" && job["stage"] != "starting" {
            break;
        }
        assert!(start.elapsed() < GEN, "never ran: {job}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    let t = Instant::now();
    srv.stop().await;
    let stopped = t.elapsed();
    assert!(
        stopped < Duration::from_secs(10),
        "stopping took {stopped:?}"
    );
    let srv = spawn_real(config(&db, 0, 4)).await;
    let job = srv.job(&a).await;
    assert_eq!(job["state"], "queued", "{job}");
    assert_eq!(
        job["attempts"], 0,
        "a shutdown is not a failed attempt: {job}"
    );
    srv.stop().await;
}

#[test]
fn a_cut_short_ogg_is_noticed() {
    use dancegraph::music::{decode, Limits};
    let full = music_fixture();
    assert!(
        !decode::ogg_cut_short(&full),
        "the whole file ends properly"
    );
    let cut = &full[..full.len() * 3 / 10];
    assert!(decode::ogg_cut_short(cut));
    let d = decode::decode(cut, &Limits::default()).unwrap();
    assert!(
        d.truncated,
        "decoded {} samples of a cut file",
        d.samples.len()
    );
    assert!(!decode::decode(&full, &Limits::default()).unwrap().truncated);
}

/// The job succeeded and one of its warnings says `needle`.
fn assert_succeeded_with_warning(job: &Value, needle: &str) {
    assert_eq!(job["state"], "succeeded", "{job}");
    let warnings = job["warnings"].as_array().expect("warnings listed");
    assert!(
        warnings
            .iter()
            .any(|w| w.as_str().is_some_and(|w| w.contains(needle))),
        "{job}"
    );
}

/// Music that keeps no tempo is danced, and the job says the beat is the dance's guess.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_on_music_without_a_steady_beat_succeeds_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    let sr = 22_050;
    let onsets = music_common::scattered_onsets(3, 0.5, 40.0, 0.1, 2.0);
    let wav = music_common::wav_i16(&music_common::notes(&onsets, 40.0, sr), sr);
    let id = srv.submit(wav, &[]).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_succeeded_with_warning(&job, "no steady beat");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_job_on_a_cut_short_ogg_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    let full = music_fixture();
    let id = srv.submit(full[..full.len() * 3 / 10].to_vec(), &[]).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_succeeded_with_warning(&job, "declared length");
    let whole = srv.submit(full, &[]).await;
    let job = srv.wait_finished(&whole, GEN).await;
    assert_eq!(job["warnings"], serde_json::json!([]), "{job}");
    srv.stop().await;
}

/// A music video as a browser labels it (`video/webm`: VP8 picture, Opus sound), raw and
/// as a multipart file: the job dances its sound track. A video type that holds no
/// container the decoder reads is still refused up front.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_music_video_is_danced_from_its_sound_track() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_real(config(&seeded_database(dir.path()), 1, 4)).await;
    let video = std::fs::read(music_common::fixture("race1_8s_video.webm")).unwrap();
    let raw_body = |mime: &'static str| {
        srv.client
            .post(srv.url("/generate"))
            .header("content-type", mime)
            .body(video.clone())
            .send()
    };
    let raw = raw_body("video/webm").await.unwrap();
    let multi = srv
        .post_file(video.clone(), "clip.webm", "video/webm", &[])
        .await;
    for resp in [raw, multi] {
        assert_eq!(resp.status(), 202);
        let id = resp.json::<Value>().await.unwrap()["job_id"]
            .as_str()
            .unwrap()
            .to_string();
        let job = srv.wait_finished(&id, GEN).await;
        assert_eq!(job["state"], "succeeded", "{job}");
    }
    let avi = raw_body("video/x-msvideo").await.unwrap();
    assert_problem(avi, 415, "unsupported_media_type").await;
    srv.stop().await;
}
