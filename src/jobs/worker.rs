//! The worker pool: a fixed number of tasks claim queued jobs from the database
//! and run the pipeline in `spawn_blocking` on the lower-priority job threads
//! ([`super::compute`]), so the async runtime keeps serving polls. While a job runs its worker renews the lease and records progress
//! every [`HEARTBEAT`].
//!
//! Bookkeeping never leaves a job in limbo: a failed write is retried with
//! backoff; if the database stays unwritable the lease simply expires and the
//! job is recovered (run again, or failed after [`super::MAX_ATTEMPTS`] runs).

use std::future::Future;
use std::sync::Arc;
use std::time::{Duration, Instant};

use super::db::{self, Claimed};
use super::{Jobs, LiveProgress};
use crate::cancel::Cancel;
use crate::error_code::ErrorCode;
use crate::generate::{GenerateError, GenerateOptions, Generated};

/// How often a running job's lease is renewed and its progress written.
pub const HEARTBEAT: Duration = Duration::from_millis(500);
/// Longest wait between two tries of a failed database write.
const MAX_BACKOFF: Duration = Duration::from_secs(5);
/// How long a job's final state is retried before the lease is left to expire.
const FINAL_WRITE_PATIENCE: Duration = Duration::from_secs(120);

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
    let mut shutdown = jobs.subscribe_shutdown();
    let mut backoff = Duration::from_millis(100);
    let lease_ms = lease_ms(&jobs);
    while !jobs.is_shutting_down() {
        let wait = match db::claim_next(&jobs.pool, &jobs.owner, lease_ms).await {
            Ok(Some(claimed)) => {
                backoff = Duration::from_millis(100);
                run_job(&jobs, claimed).await;
                continue;
            }
            Ok(None) => jobs.timing.poll,
            Err(err) => {
                jobs.storage.failed(&err);
                tracing::error!(worker, %err, "claiming a job failed; retrying");
                backoff = (backoff * 2).min(MAX_BACKOFF);
                backoff
            }
        };
        tokio::select! {
            _ = jobs.wake.notified() => {}
            _ = tokio::time::sleep(wait) => {}
            _ = shutdown.changed() => {}
        }
    }
}

fn lease_ms(jobs: &Jobs) -> i64 {
    i64::try_from(jobs.timing.lease.as_millis()).unwrap_or(i64::MAX)
}

/// Retry a database write with backoff until it succeeds or `patience` runs out.
async fn retry<T, F, Fut>(jobs: &Jobs, what: &str, patience: Duration, mut op: F) -> Option<T>
where
    F: FnMut() -> Fut,
    Fut: Future<Output = Result<T, sqlx::Error>>,
{
    let start = Instant::now();
    let mut backoff = Duration::from_millis(100);
    loop {
        match op().await {
            Ok(v) => return Some(v),
            Err(err) => {
                jobs.storage.failed(&err);
                if start.elapsed() >= patience {
                    tracing::error!(%err, "{what} failed; giving up (the lease will expire)");
                    return None;
                }
                tracing::warn!(%err, "{what} failed; retrying in {backoff:?}");
                tokio::time::sleep(backoff).await;
                backoff = (backoff * 2).min(MAX_BACKOFF);
            }
        }
    }
}

/// Why a run stopped before its end.
fn stop_reason(jobs: &Jobs, lost: bool) -> &'static str {
    if jobs.is_shutting_down() {
        "shutdown"
    } else if lost {
        "lease lost"
    } else {
        "cancelled"
    }
}

async fn run_job(jobs: &Arc<Jobs>, claimed: Claimed) {
    let id = claimed.id.clone();
    jobs.runs_started
        .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    tracing::info!(job = %id, attempt = claimed.attempts, "job running");
    let fail = |code: ErrorCode, msg: String| {
        let jobs = Arc::clone(jobs);
        let id = id.clone();
        async move {
            let done = retry(&jobs, "failing a job", FINAL_WRITE_PATIENCE, || {
                db::fail(&jobs.pool, &id, &jobs.owner, code, &msg)
            })
            .await;
            if done == Some(true) {
                tracing::info!(job = %id, code = %code, "job failed");
            }
        }
    };
    let mut opts: GenerateOptions = match serde_json::from_str(&claimed.options_json) {
        Ok(o) => o,
        Err(err) => {
            let msg = format!("stored options are unreadable: {err}");
            return fail(ErrorCode::InternalError, msg).await;
        }
    };
    let library = match jobs.library.get() {
        Ok(lib) => lib,
        Err(why) => {
            let msg = format!("the motion library is not available: {}", why.message);
            return fail(why.code, msg).await;
        }
    };
    let input = retry(jobs, "loading an upload", FINAL_WRITE_PATIENCE, || {
        db::load_input(&jobs.pool, &id)
    })
    .await;
    let Some(Some((input, _))) = input else {
        let msg = "the upload of this job is missing".to_string();
        return fail(ErrorCode::DatabaseCorrupt, msg).await;
    };

    let cancel = Cancel::new();
    opts.cancel = cancel.clone();
    jobs.register(&id, cancel.clone());
    let (outcome, lost) = compute(jobs, &id, library, input, opts).await;
    jobs.unregister(&id);

    match outcome {
        _ if cancel.is_cancelled() && !jobs.is_shutting_down() => {
            // Cancelled (already marked in the database) or taken over: nothing to write.
            tracing::info!(job = %id, reason = stop_reason(jobs, lost), "job stopped");
        }
        Ok(Ok(g)) => store_result(jobs, &id, &g).await,
        Ok(Err(GenerateError::Cancelled)) if jobs.is_shutting_down() => {
            // Interrupted by shutdown, not by the user: run again after a restart.
            let patience = Duration::from_secs(5);
            retry(jobs, "releasing a job", patience, || {
                db::release(&jobs.pool, &id, &jobs.owner)
            })
            .await;
            tracing::info!(job = %id, "job interrupted by shutdown; queued again");
        }
        Ok(Err(err)) => fail(err.code(), err.to_string()).await,
        Err(join) => {
            // The panic's text stays in the log.
            tracing::error!(job = %id, %join, "generation task failed");
            let msg = if join.is_panic() {
                "the generation panicked"
            } else {
                "the generation was aborted"
            };
            fail(ErrorCode::InternalError, msg.to_string()).await
        }
    }
}

async fn store_result(jobs: &Arc<Jobs>, id: &str, g: &Generated) {
    let mut outputs: Vec<db::Output<'_>> = g
        .outputs
        .iter()
        .map(|(f, bytes)| db::Output {
            name: f.name(),
            media_type: f.media_type(),
            bytes,
        })
        .collect();
    outputs.push(db::Output {
        name: "report",
        media_type: "application/json",
        bytes: g.report.as_bytes(),
    });
    let done = retry(jobs, "storing a result", FINAL_WRITE_PATIENCE, || {
        db::succeed(&jobs.pool, id, &jobs.owner, &outputs, &g.warnings)
    })
    .await;
    if done == Some(true) {
        // New rows were written: the database can grow again.
        jobs.storage.wrote();
    }
    match done {
        Some(true) => tracing::info!(job = %id, "job succeeded"),
        Some(false) => tracing::info!(job = %id, "result discarded: the job is no longer ours"),
        None => {}
    }
}

type Outcome = Result<Result<Generated, GenerateError>, tokio::task::JoinError>;

/// Run the pipeline, renewing the lease meanwhile. Returns the outcome and
/// whether the job stopped being ours (cancelled elsewhere, lease taken over).
async fn compute(
    jobs: &Arc<Jobs>,
    id: &str,
    library: Arc<crate::store::Library>,
    input: Vec<u8>,
    opts: GenerateOptions,
) -> (Outcome, bool) {
    let cancel = opts.cancel.clone();
    let task = {
        let jobs = Arc::clone(jobs);
        let id = id.to_string();
        tokio::task::spawn_blocking(move || {
            let mut stage = String::from("starting");
            let mut stage_start = Instant::now();
            let cancel = opts.cancel.clone();
            let mut callback = |name: &str, progress: f64| -> bool {
                if name != stage {
                    jobs.stages
                        .record(&stage, stage_start.elapsed().as_secs_f64());
                    stage = name.to_string();
                    stage_start = Instant::now();
                }
                let progress = if progress.is_finite() {
                    progress.clamp(0.0, 1.0)
                } else {
                    0.0
                };
                jobs.set_live(
                    &id,
                    LiveProgress {
                        stage: name.to_string(),
                        progress,
                    },
                );
                !cancel.is_cancelled()
            };
            let engine = &jobs.engine;
            let out = jobs
                .compute
                .run(|| engine.generate(&library, &input, &opts, &mut callback));
            jobs.stages
                .record(&stage, stage_start.elapsed().as_secs_f64());
            out
        })
    };
    tokio::pin!(task);
    let mut tick = tokio::time::interval(HEARTBEAT);
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut lost = false;
    let lease_ms = lease_ms(jobs);
    loop {
        tokio::select! {
            out = &mut task => return (out, lost),
            _ = tick.tick() => {
                let live = jobs.live_progress(id).unwrap_or(LiveProgress { stage: "starting".into(), progress: 0.0 });
                match db::heartbeat(&jobs.pool, id, &jobs.owner, &live.stage, live.progress, lease_ms).await {
                    // An in-place update: it says nothing about room to grow.
                    Ok(true) => {}
                    Ok(false) => {
                        // Cancelled by a request to another server, or our lease was taken.
                        lost = true;
                        cancel.cancel();
                    }
                    // Keep computing: the lease outlives a few failed renewals.
                    Err(err) => {
                        jobs.storage.failed(&err);
                        tracing::warn!(job = %id, %err, "renewing a lease failed");
                    }
                }
            }
        }
    }
}
