//! The job lifecycle against the real pipeline, as a client sees it: the README's
//! curl session (upload, poll, download), concurrent jobs, a full queue, restart
//! with a queued job, cancellation, idempotent retries, paging.

mod common;

use std::time::Duration;

use common::*;
use serde_json::Value;

/// Generating in a debug build takes a while.
const GEN: Duration = Duration::from_secs(300);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn upload_poll_download_real_music() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 1, 4)).await;
    let ready = srv.client.get(srv.url("/readyz")).send().await.unwrap();
    assert_eq!(ready.status(), 200, "{:?}", ready.text().await);
    let graph: Value = srv
        .client
        .get(srv.url("/graph"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert!(graph["nodes"].as_u64().unwrap() > 0);

    // curl -F file=@song.ogg -F strategy=matched -F seed=7 http://127.0.0.1:8080/generate
    let id = srv
        .submit(music_fixture(), &[("strategy", "matched"), ("seed", "7")])
        .await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["progress"], 1.0);

    // curl -OJ http://127.0.0.1:8080/jobs/$ID/result
    let resp = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    assert!(resp.headers()["content-disposition"]
        .to_str()
        .unwrap()
        .contains("filename="));
    let bvh = resp.text().await.unwrap();
    assert!(bvh.starts_with("HIERARCHY"));
    assert!(bvh.contains("MOTION"));
    let frames: usize = bvh
        .lines()
        .find_map(|l| l.strip_prefix("Frames:"))
        .and_then(|n| n.trim().parse().ok())
        .expect("Frames: line");
    // 30 s of music at 30 fps.
    assert!((800..=1000).contains(&frames), "{frames} frames for 30 s");

    let json = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result?format=json")))
        .send()
        .await
        .unwrap();
    assert_eq!(json.status(), 200);
    json.json::<Value>().await.expect("JSON result");
    let report = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/report")))
        .send()
        .await
        .unwrap();
    assert_eq!(report.status(), 200);
    report.json::<Value>().await.expect("JSON report");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn concurrent_jobs_all_finish() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 2, 8)).await;
    let mut ids = Vec::new();
    for (strategy, seed) in [("matched", "1"), ("random", "2"), ("random", "3")] {
        ids.push(
            srv.submit(music_fixture(), &[("strategy", strategy), ("seed", seed)])
                .await,
        );
    }
    for id in &ids {
        let job = srv.wait_finished(id, GEN).await;
        assert_eq!(job["state"], "succeeded", "{job}");
    }
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn full_queue_answers_503_with_retry_after() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 2)).await;
    srv.submit(music_fixture(), &[]).await;
    srv.submit(music_fixture(), &[]).await;
    let resp = srv.post_music(music_fixture(), &[]).await;
    let retry = resp
        .headers()
        .get("retry-after")
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    assert_problem(resp, 503, "queue_full").await;
    assert!(retry.unwrap_or_default().parse::<u64>().unwrap_or(0) > 0);
    let metrics = srv
        .client
        .get(srv.url("/metrics"))
        .send()
        .await
        .unwrap()
        .text()
        .await
        .unwrap();
    assert!(metrics.contains("dancegraph_queue_depth 2"), "{metrics}");
    let list: Value = srv
        .client
        .get(srv.url("/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["total"], 2, "the refused upload left no job behind");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn queued_job_survives_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 4)).await;
    let id = srv.submit(music_fixture(), &[("seed", "5")]).await;
    srv.stop().await;
    let srv = spawn_real(config(&db, 0, 4)).await;
    let job = srv.job(&id).await;
    assert_eq!(job["state"], "queued");
    assert_eq!(job["options"]["seed"], 5);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn queued_job_runs_after_restart() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 4)).await;
    let id = srv.submit(music_fixture(), &[]).await;
    srv.stop().await;
    let srv = spawn_real(config(&db, 1, 4)).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_queued_job() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 4)).await;
    let id = srv.submit(music_fixture(), &[]).await;
    let pending = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .send()
        .await
        .unwrap();
    assert_problem(pending, 409, "job_not_finished").await;
    let resp = srv
        .client
        .delete(srv.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    let job: Value = resp.json().await.unwrap();
    assert_eq!(job["state"], "cancelled");
    assert!(job.get("finished_at").is_some());
    let report = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/report")))
        .send()
        .await
        .unwrap();
    assert_problem(report, 409, "job_cancelled").await;
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_running_job() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 1, 4)).await;
    let id = srv.submit(music_fixture(), &[]).await;
    srv.wait_state(&id, "running", GEN).await;
    let resp = srv
        .client
        .delete(srv.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    // The worker is free again: a second job runs to the end.
    let next = srv.submit(music_fixture(), &[("strategy", "random")]).await;
    assert_eq!(srv.wait_finished(&next, GEN).await["state"], "succeeded");
    assert_eq!(srv.job(&id).await["state"], "cancelled");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn idempotency_key_returns_the_same_job() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 4)).await;
    let send = || {
        srv.client
            .post(srv.url("/generate?seed=3"))
            .header("content-type", "audio/ogg")
            .header("idempotency-key", "retry-me-1")
            .body(music_fixture())
            .send()
    };
    let first = send().await.unwrap();
    assert_eq!(first.status(), 202);
    let a: Value = first.json().await.unwrap();
    let second = send().await.unwrap();
    assert_eq!(second.status(), 202);
    assert_eq!(second.headers()["idempotent-replayed"], "true");
    let b: Value = second.json().await.unwrap();
    assert_eq!(a["job_id"], b["job_id"]);
    let list: Value = srv
        .client
        .get(srv.url("/jobs"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(list["total"], 1);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn jobs_are_listed_in_pages() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 0, 8)).await;
    let mut ids = Vec::new();
    for _ in 0..5 {
        ids.push(srv.submit(music_fixture(), &[]).await);
    }
    let page: Value = srv
        .client
        .get(srv.url("/jobs?limit=2"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(page["jobs"].as_array().unwrap().len(), 2);
    assert_eq!(page["total"], 5);
    assert_eq!(page["next_offset"], 2);
    let last: Value = srv
        .client
        .get(srv.url("/jobs?limit=2&offset=4"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(last["jobs"].as_array().unwrap().len(), 1);
    assert!(last.get("next_offset").is_none());
    let mut seen: Vec<String> = Vec::new();
    for off in [0, 2, 4] {
        let p: Value = srv
            .client
            .get(srv.url(&format!("/jobs?limit=2&offset={off}")))
            .send()
            .await
            .unwrap()
            .json()
            .await
            .unwrap();
        seen.extend(
            p["jobs"]
                .as_array()
                .unwrap()
                .iter()
                .map(|j| j["job_id"].as_str().unwrap().to_string()),
        );
    }
    seen.sort();
    ids.sort();
    assert_eq!(seen, ids, "pages cover every job once");
    let cancelled: Value = srv
        .client
        .get(srv.url("/jobs?state=cancelled"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(cancelled["total"], 0);
    srv.stop().await;
}

/// `style` on POST /generate: the dance uses only that style's clips; a style the library
/// lacks is refused before any job exists; GET /graph says what each style has.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_style_restricts_the_dance_and_an_unknown_one_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let db = seeded_database(dir.path());
    let srv = spawn_real(config(&db, 1, 4)).await;
    let graph: Value = srv
        .client
        .get(srv.url("/graph"))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let per_style = graph["nodes_per_style"]
        .as_object()
        .expect("nodes_per_style");
    for style in ["modern", "salsa", "lambada", "charleston"] {
        assert!(per_style[style].as_u64().unwrap() > 0, "{style} in {graph}");
    }
    let total: u64 = per_style.values().map(|v| v.as_u64().unwrap()).sum();
    assert_eq!(total, graph["nodes"].as_u64().unwrap());

    let resp = srv.post_music(music_fixture(), &[("style", "tango")]).await;
    assert_eq!(resp.status(), 400);
    let problem: Value = resp.json().await.unwrap();
    assert_eq!(problem["code"], "unknown_style", "{problem}");
    assert!(
        problem["detail"].as_str().unwrap().contains("salsa"),
        "{problem}"
    );

    let id = srv.submit(music_fixture(), &[("style", "modern")]).await;
    let job = srv.wait_finished(&id, GEN).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert_eq!(job["options"]["style"], "modern");
    let report: Value = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/report")))
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let segments = report["segments"].as_array().unwrap();
    assert!(!segments.is_empty());
    for s in segments {
        assert_eq!(s["style"], "modern", "{s}");
    }
    srv.stop().await;
}
