//! Job lifecycle over real HTTP with a controllable test engine in place of the
//! pipeline: progress, concurrency bounds, cancellation, restart, failures.

mod common;

use std::sync::atomic::Ordering;
use std::time::Duration;

use common::*;
use serde_json::Value;

const T: Duration = Duration::from_secs(20);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn upload_poll_download_with_progress() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 1, 4),
        StepEngine::new(10, Duration::from_millis(40)),
    )
    .await;
    let music = music_fixture();
    let resp = srv
        .post_music(music.clone(), &[("seed", "9"), ("fps", "60")])
        .await;
    assert_eq!(resp.status(), 202);
    let location = resp.headers()["location"].to_str().unwrap().to_string();
    let body: Value = resp.json().await.unwrap();
    let id = body["job_id"].as_str().unwrap().to_string();
    assert_eq!(location, format!("/jobs/{id}"));
    assert_eq!(body["status_url"], location);
    assert_eq!(body["result_url"], format!("/jobs/{id}/result"));

    let running = srv.wait_state(&id, "running", T).await;
    assert!(running.get("error").is_none());
    // Progress moves while running and ends at 1.
    let (done, seen) = srv.progress_until_finished(&id, T).await;
    assert_eq!(done["state"], "succeeded", "{done}");
    assert!(
        seen.iter().any(|p| *p > 0.0 && *p < 1.0),
        "no intermediate progress in {seen:?}"
    );
    assert_eq!(done["progress"], 1.0);
    assert_eq!(done["options"]["seed"], 9);

    let bvh = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .send()
        .await
        .unwrap();
    assert_eq!(bvh.status(), 200);
    assert!(bvh.headers()["content-type"]
        .to_str()
        .unwrap()
        .starts_with("text/plain"));
    assert!(bvh.headers()["content-disposition"]
        .to_str()
        .unwrap()
        .contains(".bvh"));
    let text = bvh.text().await.unwrap();
    assert!(text.starts_with("HIERARCHY"));
    assert!(
        text.contains(&format!("Frames: {}", music.len())),
        "the result is this job's"
    );

    let json = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result?format=json")))
        .send()
        .await
        .unwrap();
    assert_eq!(json.headers()["content-type"], "application/json");
    assert_eq!(json.json::<Value>().await.unwrap()["seed"], 9);
    let by_accept = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .header("accept", "application/octet-stream")
        .send()
        .await
        .unwrap();
    assert_eq!(
        by_accept.headers()["content-type"],
        "application/octet-stream"
    );
    let report = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/report")))
        .send()
        .await
        .unwrap();
    assert_eq!(report.json::<Value>().await.unwrap()["steps"], 10);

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
        metrics.contains("dancegraph_jobs{state=\"succeeded\"} 1"),
        "{metrics}"
    );
    assert!(
        metrics.contains("dancegraph_stage_seconds_count{stage=\"matching\"} 1"),
        "{metrics}"
    );
    assert!(metrics.contains("route=\"/jobs/{id}\""), "{metrics}");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn workers_bound_concurrency_and_queue_bounds_waiting() {
    let dir = tempfile::tempdir().unwrap();
    let engine = StepEngine::new(40, Duration::from_millis(50));
    let srv = spawn_engine(config(&dir.path().join("db.sqlite"), 2, 3), engine.clone()).await;
    // Two jobs take the two workers...
    let mut ids = Vec::new();
    for seed in ["0", "1"] {
        ids.push(srv.submit(music_fixture(), &[("seed", seed)]).await);
    }
    for id in &ids {
        srv.wait_state(id, "running", T).await;
    }
    // ...three more fill the queue, and the next is refused.
    for seed in ["2", "3", "4"] {
        ids.push(srv.submit(music_fixture(), &[("seed", seed)]).await);
    }
    let resp = srv.post_music(music_fixture(), &[("seed", "5")]).await;
    let retry = resp.headers().get("retry-after").cloned();
    assert_problem(resp, 503, "queue_full").await;
    assert!(retry.is_some(), "503 without Retry-After");
    for id in &ids {
        assert_eq!(srv.wait_finished(id, T).await["state"], "succeeded");
    }
    assert_eq!(
        engine.max_running.load(Ordering::SeqCst),
        2,
        "two workers run two jobs at once"
    );
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn cancelling_a_running_job_stops_it() {
    let dir = tempfile::tempdir().unwrap();
    let engine = StepEngine::new(200, Duration::from_millis(20));
    let srv = spawn_engine(config(&dir.path().join("db.sqlite"), 1, 4), engine.clone()).await;
    let id = srv.submit(music_fixture(), &[]).await;
    srv.wait_state(&id, "running", T).await;
    let resp = srv
        .client
        .delete(srv.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.status(), 200);
    assert_eq!(resp.json::<Value>().await.unwrap()["state"], "cancelled");
    // The engine notices through its progress callback and the worker is free again.
    let start = std::time::Instant::now();
    while engine.running.load(Ordering::SeqCst) > 0 {
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "engine still running after cancel"
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    assert_eq!(srv.job(&id).await["state"], "cancelled");
    let result = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .send()
        .await
        .unwrap();
    assert_problem(result, 409, "job_cancelled").await;
    let again = srv
        .client
        .delete(srv.url(&format!("/jobs/{id}")))
        .send()
        .await
        .unwrap();
    assert_eq!(again.status(), 200, "cancelling twice is harmless");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn restart_runs_interrupted_and_queued_jobs_and_keeps_results() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("db.sqlite");
    let slow = StepEngine::new(1000, Duration::from_millis(10));
    let srv = spawn_engine(config(&db, 1, 4), slow).await;
    let running = srv.submit(music_fixture(), &[("seed", "1")]).await;
    let queued = srv.submit(music_fixture(), &[("seed", "2")]).await;
    srv.wait_state(&running, "running", T).await;
    srv.stop().await;

    let fast = StepEngine::new(3, Duration::from_millis(5));
    let srv = spawn_engine(config(&db, 1, 4), fast).await;
    for id in [&running, &queued] {
        assert_eq!(srv.wait_finished(id, T).await["state"], "succeeded", "{id}");
    }
    srv.stop().await;

    // A finished result survives another restart.
    let srv = spawn_engine(config(&db, 0, 4), StepEngine::new(1, Duration::ZERO)).await;
    let resp = srv
        .client
        .get(srv.url(&format!("/jobs/{queued}/result?format=json")))
        .send()
        .await
        .unwrap();
    assert_eq!(resp.json::<Value>().await.unwrap()["seed"], 2);
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn failing_and_panicking_jobs_report_problems_and_the_server_lives_on() {
    let dir = tempfile::tempdir().unwrap();
    let srv = spawn_engine(
        config(&dir.path().join("db.sqlite"), 1, 4),
        StepEngine::new(2, Duration::from_millis(5)),
    )
    .await;
    let mut fail = b"OggS".to_vec();
    fail.extend_from_slice(b"...FAIL...");
    let id = srv.submit(fail, &[]).await;
    let job = srv.wait_finished(&id, T).await;
    assert_eq!(job["state"], "failed");
    assert_eq!(job["error"]["code"], "invalid_option");
    assert_eq!(job["error"]["status"], 400);
    let result = srv
        .client
        .get(srv.url(&format!("/jobs/{id}/result")))
        .send()
        .await
        .unwrap();
    assert_problem(result, 409, "job_failed").await;

    let mut panic = b"OggS".to_vec();
    panic.extend_from_slice(b"PANIC");
    let id = srv.submit(panic, &[]).await;
    let job = srv.wait_finished(&id, T).await;
    assert_eq!(job["error"]["code"], "internal_error");
    assert_eq!(job["error"]["status"], 500);

    let ok = srv.submit(music_fixture(), &[]).await;
    assert_eq!(srv.wait_finished(&ok, T).await["state"], "succeeded");
    srv.stop().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn pruning_removes_old_finished_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let mut cfg = config(&dir.path().join("db.sqlite"), 1, 4);
    cfg.job_ttl = Duration::from_secs(1);
    let srv = spawn_engine(cfg, StepEngine::new(1, Duration::ZERO)).await;
    let id = srv.submit(music_fixture(), &[]).await;
    assert_eq!(srv.wait_finished(&id, T).await["state"], "succeeded");
    let start = std::time::Instant::now();
    loop {
        let resp = srv
            .client
            .get(srv.url(&format!("/jobs/{id}")))
            .send()
            .await
            .unwrap();
        if resp.status() == 404 {
            assert_problem(resp, 404, "unknown_job").await;
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "job never pruned"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    srv.stop().await;
}
