//! The worker pool: a fixed number of tasks take job ids from the bounded queue and
//! run the pipeline in `spawn_blocking`, so the async runtime keeps serving polls.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::{db, Jobs, LiveProgress};
use crate::generate::{GenerateError, GenerateOptions};

/// How often a running job's progress is written to the database.
const PERSIST_EVERY: Duration = Duration::from_millis(500);

/// Start `n` workers; each ends after the service shuts down.
pub fn spawn_workers(jobs: &Arc<Jobs>, n: usize) -> Vec<tokio::task::JoinHandle<()>> {
    (0..n)
        .map(|i| {
            let jobs = Arc::clone(jobs);
            tokio::spawn(async move { worker_loop(jobs, i).await })
        })
        .collect()
}

async fn worker_loop(jobs: Arc<Jobs>, worker: usize) {
    let mut shutdown = jobs.shutdown_tx.subscribe();
    loop {
        if jobs.is_shutting_down() {
            break;
        }
        let next = {
            let mut rx = jobs.rx.lock().await;
            tokio::select! {
                id = rx.recv() => id,
                _ = shutdown.changed() => None,
            }
        };
        let Some(id) = next else { break };
        if let Err(err) = run_job(&jobs, &id).await {
            tracing::error!(worker, job = %id, %err, "job bookkeeping failed");
        }
    }
}

async fn run_job(jobs: &Arc<Jobs>, id: &str) -> Result<(), sqlx::Error> {
    let Some((options_json, input)) = db::claim(&jobs.pool, id).await? else {
        return Ok(()); // cancelled while queued
    };
    let opts: GenerateOptions = match serde_json::from_str(&options_json) {
        Ok(o) => o,
        Err(err) => {
            let msg = format!("stored options are unreadable: {err}");
            db::fail(&jobs.pool, id, "internal_error", &msg, 500).await?;
            return Ok(());
        }
    };
    let library = match jobs.library.get() {
        Ok(lib) => lib,
        Err(why) => {
            let msg = format!("the motion library is not available: {}", why.message);
            let status = crate::api::error::status_for(why.code, false);
            db::fail(&jobs.pool, id, why.code, &msg, status.as_u16()).await?;
            return Ok(());
        }
    };

    let cancel = Arc::new(AtomicBool::new(false));
    jobs.cancels
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(id.to_string(), Arc::clone(&cancel));
    let live = Arc::new(Mutex::new(LiveProgress {
        stage: "starting".into(),
        progress: 0.0,
    }));

    let task = {
        let jobs = Arc::clone(jobs);
        let cancel = Arc::clone(&cancel);
        let live = Arc::clone(&live);
        let shutdown = Arc::clone(&jobs.shutdown);
        let id = id.to_string();
        tokio::task::spawn_blocking(move || {
            let mut stage = String::from("starting");
            let mut stage_start = Instant::now();
            let mut callback = |name: &str, progress: f64| -> bool {
                if name != stage {
                    jobs.stages
                        .record(&stage, stage_start.elapsed().as_secs_f64());
                    stage = name.to_string();
                    stage_start = Instant::now();
                }
                let p = if progress.is_finite() {
                    progress.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let update = LiveProgress {
                    stage: name.to_string(),
                    progress: p,
                };
                *live.lock().unwrap_or_else(|e| e.into_inner()) = update.clone();
                jobs.live
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .insert(id.clone(), update);
                !(cancel.load(Ordering::SeqCst) || shutdown.load(Ordering::SeqCst))
            };
            let out = jobs.engine.generate(&library, &input, &opts, &mut callback);
            jobs.stages
                .record(&stage, stage_start.elapsed().as_secs_f64());
            out
        })
    };

    // Persist progress now and then while the pipeline runs.
    tokio::pin!(task);
    let mut tick = tokio::time::interval(PERSIST_EVERY);
    let mut persisted = LiveProgress {
        stage: "starting".into(),
        progress: 0.0,
    };
    let outcome = loop {
        tokio::select! {
            out = &mut task => break out,
            _ = tick.tick() => {
                let now = live.lock().unwrap_or_else(|e| e.into_inner()).clone();
                if now != persisted {
                    db::set_progress(&jobs.pool, id, &now.stage, now.progress).await?;
                    persisted = now;
                }
            }
        }
    };
    jobs.cancels
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .remove(id);
    jobs.live
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .remove(id);

    let cancelled = cancel.load(Ordering::SeqCst);
    match outcome {
        // Cancelled jobs are already marked in the database.
        _ if cancelled => {}
        Ok(Ok(g)) => {
            db::succeed(&jobs.pool, id, &g.outputs, &g.report).await?;
        }
        Ok(Err(GenerateError::Cancelled)) if jobs.is_shutting_down() => {
            // Interrupted by shutdown, not by the user: run again after a restart.
            db::requeue(&jobs.pool, id).await?;
        }
        Ok(Err(err)) => {
            let input = matches!(
                err,
                GenerateError::Music(_) | GenerateError::InvalidOption(_)
            );
            let status = crate::api::error::status_for(err.code(), input);
            db::fail(
                &jobs.pool,
                id,
                err.code(),
                &err.to_string(),
                status.as_u16(),
            )
            .await?;
        }
        Err(join) => {
            let msg = if join.is_panic() {
                "the generation panicked"
            } else {
                "the generation was aborted"
            };
            tracing::error!(job = %id, %join, "generation task failed");
            db::fail(&jobs.pool, id, "internal_error", msg, 500).await?;
        }
    }
    Ok(())
}
