//! Generation jobs: persisted in SQLite ([`db`]), claimed under leases by a fixed
//! pool of workers ([`worker`]) that run the CPU-bound pipeline off the async
//! runtime; expired leases are recovered and old jobs pruned ([`prune`]).
//!
//! The queue is the `jobs` table itself: a worker claims the oldest queued job in
//! one UPDATE, so a job is never lost between a channel and the database, and
//! several servers can share one database without taking each other's jobs.

pub mod compute;
pub mod db;
pub mod engine;
pub mod library;
pub mod prune;
pub mod reader;
pub mod storage;
pub mod worker;

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use sqlx::SqlitePool;
use tokio::sync::{watch, Notify};

use crate::cancel::Cancel;
use crate::error_code::ErrorCode;
pub use engine::{Engine, Pipeline};
pub use library::LibraryHandle;
pub use storage::StorageHealth;

/// Runs a job may start: a job whose server died while running it is run once more.
pub const MAX_ATTEMPTS: i64 = 2;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JobState {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    pub fn parse(s: &str) -> Option<JobState> {
        JobState::ALL.into_iter().find(|st| st.as_str() == s)
    }

    pub fn is_finished(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

#[derive(Debug, thiserror::Error)]
pub enum JobError {
    #[error("the job queue is full ({0} jobs waiting)")]
    QueueFull(usize),
    #[error("the server is shutting down")]
    ShuttingDown,
    #[error("the Idempotency-Key was first used with a different upload or options (job {0})")]
    KeyReused(String),
    #[error("the database cannot be written: {0}")]
    Storage(sqlx::Error),
    #[error("database error: {0}")]
    Sql(#[from] sqlx::Error),
}

impl JobError {
    pub fn code(&self) -> ErrorCode {
        match self {
            JobError::QueueFull(_) => ErrorCode::QueueFull,
            JobError::ShuttingDown => ErrorCode::ShuttingDown,
            JobError::KeyReused(_) => ErrorCode::IdempotencyKeyReused,
            JobError::Storage(_) => ErrorCode::StorageUnavailable,
            JobError::Sql(_) => ErrorCode::DatabaseError,
        }
    }
}

/// A job to create: the upload and its options.
#[derive(Debug, Clone)]
pub struct NewJob {
    pub options_json: String,
    pub input: Vec<u8>,
    pub input_content_type: Option<String>,
    pub idempotency_key: Option<String>,
}

impl NewJob {
    /// What an Idempotency-Key stands for: these options and this upload.
    fn request_hash(&self) -> String {
        let mut h = Sha256::new();
        h.update(self.options_json.as_bytes());
        h.update([0]);
        h.update(self.input_content_type.as_deref().unwrap_or("").as_bytes());
        h.update([0]);
        h.update(&self.input);
        hex::encode(h.finalize())
    }
}

/// What `submit` did: a new job, or the one an earlier request with the same key made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Submitted {
    Created(String),
    Existing(String),
}

impl Submitted {
    pub fn id(&self) -> &str {
        match self {
            Submitted::Created(id) | Submitted::Existing(id) => id,
        }
    }
}

/// Accumulated wall time per pipeline stage, for `/metrics`.
#[derive(Debug, Default)]
pub struct StageTimings {
    inner: Mutex<HashMap<String, (f64, u64)>>,
}

impl StageTimings {
    pub fn record(&self, stage: &str, seconds: f64) {
        let mut map = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let entry = map.entry(stage.to_string()).or_insert((0.0, 0));
        entry.0 += seconds;
        entry.1 += 1;
    }

    /// `(stage, total seconds, count)`, sorted by stage.
    pub fn snapshot(&self) -> Vec<(String, f64, u64)> {
        let map = self.inner.lock().unwrap_or_else(|e| e.into_inner());
        let mut out: Vec<_> = map.iter().map(|(k, (s, n))| (k.clone(), *s, *n)).collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }
}

/// Progress of a running job as last reported by the pipeline; polled status reads
/// this so it is fresh without a database write per callback.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveProgress {
    pub stage: String,
    pub progress: f64,
}

/// A job running in this process.
struct Running {
    cancel: Cancel,
    live: LiveProgress,
}

/// How long a claim lasts without renewal, and how the workers poll.
#[derive(Debug, Clone, Copy)]
pub struct JobTiming {
    /// A running job's lease; renewed every [`worker::HEARTBEAT`].
    pub lease: Duration,
    /// Idle workers look for jobs (other servers', recovered ones) this often.
    pub poll: Duration,
    /// How many nice steps below the server's own CPU priority jobs compute
    /// ([`compute`]), so that polls stay fast while every core runs a job.
    pub nice: i32,
}

impl Default for JobTiming {
    fn default() -> Self {
        JobTiming {
            lease: Duration::from_secs(30),
            poll: Duration::from_secs(1),
            nice: 10,
        }
    }
}

/// The job service shared by the HTTP handlers and the workers.
pub struct Jobs {
    pub pool: SqlitePool,
    pub library: Arc<LibraryHandle>,
    pub stages: StageTimings,
    pub storage: StorageHealth,
    /// This process's name on the leases it holds.
    pub owner: String,
    pub timing: JobTiming,
    /// Runs started by this process, for `/metrics`.
    pub runs_started: std::sync::atomic::AtomicU64,
    /// The threads jobs compute on.
    pub compute: compute::ComputePool,
    engine: Arc<dyn Engine>,
    capacity: usize,
    wake: Notify,
    running: Mutex<HashMap<String, Running>>,
    shutdown: AtomicBool,
    shutdown_tx: watch::Sender<bool>,
}

impl Jobs {
    /// `capacity`: how many jobs may wait for a worker before submissions are refused.
    pub fn new(
        pool: SqlitePool,
        library: Arc<LibraryHandle>,
        engine: Arc<dyn Engine>,
        capacity: usize,
        timing: JobTiming,
    ) -> Result<Arc<Jobs>, rayon::ThreadPoolBuildError> {
        let (shutdown_tx, _) = watch::channel(false);
        let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
        let compute = compute::ComputePool::new(threads, timing.nice)?;
        Ok(Arc::new(Jobs {
            pool,
            library,
            stages: StageTimings::default(),
            storage: StorageHealth::default(),
            owner: uuid::Uuid::new_v4().to_string(),
            timing,
            runs_started: Default::default(),
            compute,
            engine,
            capacity: capacity.max(1),
            wake: Notify::new(),
            running: Mutex::new(HashMap::new()),
            shutdown: AtomicBool::new(false),
            shutdown_tx,
        }))
    }

    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Jobs waiting for a worker (of any server on this database).
    pub async fn queue_depth(&self) -> Result<i64, sqlx::Error> {
        db::queued_count(&self.pool).await
    }

    pub fn is_shutting_down(&self) -> bool {
        self.shutdown.load(Ordering::SeqCst)
    }

    /// Persist a job and wake a worker. A retried request with a known
    /// idempotency key gets the earlier job back and takes no queue slot; the
    /// same key with another upload or other options is refused.
    pub async fn submit(&self, job: NewJob) -> Result<Submitted, JobError> {
        if self.is_shutting_down() {
            return Err(JobError::ShuttingDown);
        }
        let hash = job.request_hash();
        if let Some(found) = self.replay(&job, &hash).await? {
            return Ok(found);
        }
        let id = uuid::Uuid::new_v4().to_string();
        match db::insert(&self.pool, &id, &job, &hash, self.capacity).await {
            Ok(true) => {
                self.storage.wrote();
                self.wake.notify_one();
                tracing::info!(job = %id, "job queued");
                Ok(Submitted::Created(id))
            }
            // A concurrent request with the same key may have won the race.
            Ok(false) => match self.replay(&job, &hash).await? {
                Some(found) => Ok(found),
                None => Err(JobError::QueueFull(self.capacity)),
            },
            Err(err) if is_unique_violation(&err) => match self.replay(&job, &hash).await? {
                Some(found) => Ok(found),
                None => Err(JobError::Sql(err)),
            },
            Err(err) if storage::is_storage_error(&err) => {
                self.storage.failed(&err);
                Err(JobError::Storage(err))
            }
            Err(err) => Err(JobError::Sql(err)),
        }
    }

    async fn replay(&self, job: &NewJob, hash: &str) -> Result<Option<Submitted>, JobError> {
        let Some(key) = &job.idempotency_key else {
            return Ok(None);
        };
        match db::find_by_idempotency_key(&self.pool, key).await? {
            None => Ok(None),
            Some((id, Some(h))) if h != hash => Err(JobError::KeyReused(id)),
            Some((id, _)) => Ok(Some(Submitted::Existing(id))),
        }
    }

    /// Cancel a queued or running job. Returns the state after the call, or `None`
    /// for an unknown job. A job running here stops within one loop iteration of
    /// its stage; one running on another server at that server's next heartbeat.
    pub async fn cancel(&self, id: &str) -> Result<Option<JobState>, JobError> {
        if db::cancel(&self.pool, id).await? {
            if let Some(r) = self
                .running
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .get(id)
            {
                r.cancel.cancel();
            }
            return Ok(Some(JobState::Cancelled));
        }
        Ok(db::state_of(&self.pool, id).await?)
    }

    /// Latest in-memory progress of a job running in this process.
    pub fn live_progress(&self, id: &str) -> Option<LiveProgress> {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(id)
            .map(|r| r.live.clone())
    }

    fn set_live(&self, id: &str, live: LiveProgress) {
        if let Some(r) = self
            .running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get_mut(id)
        {
            r.live = live;
        }
    }

    fn register(&self, id: &str, cancel: Cancel) {
        if self.is_shutting_down() {
            cancel.cancel();
        }
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .insert(
                id.to_string(),
                Running {
                    cancel,
                    live: LiveProgress {
                        stage: "starting".into(),
                        progress: 0.0,
                    },
                },
            );
    }

    fn unregister(&self, id: &str) {
        self.running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .remove(id);
    }

    /// Jobs whose server died (expired leases): queued again, or failed after
    /// [`MAX_ATTEMPTS`] runs. Wakes the workers when some came back.
    pub async fn recover(&self) -> Result<(u64, u64), sqlx::Error> {
        let (queued, failed) = db::recover_expired(&self.pool, MAX_ATTEMPTS).await?;
        if queued > 0 || failed > 0 {
            tracing::warn!(
                queued,
                failed,
                "recovered jobs whose server stopped while running them"
            );
        }
        for _ in 0..queued {
            self.wake.notify_one();
        }
        Ok((queued, failed))
    }

    /// Ask the workers to stop: running jobs are interrupted inside their stage
    /// and go back to `queued`, so they run again after a restart.
    pub fn shutdown(&self) {
        self.shutdown.store(true, Ordering::SeqCst);
        for r in self
            .running
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .values()
        {
            r.cancel.cancel();
        }
        self.shutdown_tx.send_replace(true);
    }

    pub fn subscribe_shutdown(&self) -> watch::Receiver<bool> {
        self.shutdown_tx.subscribe()
    }
}

fn is_unique_violation(err: &sqlx::Error) -> bool {
    matches!(err, sqlx::Error::Database(db) if db.is_unique_violation())
}
