//! The job tables. The `jobs` row holds only small columns (state, progress,
//! lease, error); the upload is in `job_inputs`, the results in `job_outputs` and
//! `job_output_chunks`. Timestamps are SQLite's own `strftime` UTC strings, so
//! they sort and compare as text; lease expiries are milliseconds since 1970 by
//! SQLite's clock, so every server on one database reads the same clock.

use sqlx::{Row, SqlitePool};

use super::{JobState, NewJob};
use crate::error_code::ErrorCode;

const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";
const NOW_MS: &str = "CAST((julianday('now') - 2440587.5) * 86400000 AS INTEGER)";

/// Results are stored and streamed in pieces of this size.
pub const CHUNK_BYTES: usize = 256 * 1024;

/// A job's status row (no upload, no result).
#[derive(Debug, Clone, PartialEq)]
pub struct JobRow {
    pub id: String,
    pub state: JobState,
    pub progress: f64,
    pub stage: String,
    pub options_json: String,
    pub error_code: Option<String>,
    pub error_message: Option<String>,
    pub error_status: Option<u16>,
    pub created_at: String,
    pub updated_at: String,
    pub started_at: Option<String>,
    pub finished_at: Option<String>,
    /// Runs started (a job whose server died is run once more).
    pub attempts: i64,
    pub warnings: Vec<String>,
}

macro_rules! row_columns {
    () => {
        "id, state, progress, stage, options_json, error_code, error_message, error_status, \
         created_at, updated_at, started_at, finished_at, attempts, warnings_json"
    };
}

fn row_of(r: &sqlx::sqlite::SqliteRow) -> Result<JobRow, sqlx::Error> {
    let state: String = r.try_get("state")?;
    let state = JobState::parse(&state)
        .ok_or_else(|| sqlx::Error::Decode(format!("unknown job state `{state}`").into()))?;
    let status: Option<i64> = r.try_get("error_status")?;
    let warnings: Option<String> = r.try_get("warnings_json")?;
    Ok(JobRow {
        id: r.try_get("id")?,
        state,
        progress: r.try_get("progress")?,
        stage: r.try_get("stage")?,
        options_json: r.try_get("options_json")?,
        error_code: r.try_get("error_code")?,
        error_message: r.try_get("error_message")?,
        error_status: status.and_then(|s| u16::try_from(s).ok()),
        created_at: r.try_get("created_at")?,
        updated_at: r.try_get("updated_at")?,
        started_at: r.try_get("started_at")?,
        finished_at: r.try_get("finished_at")?,
        attempts: r.try_get("attempts")?,
        warnings: parse_warnings(warnings),
    })
}

/// The stored `warnings_json` as a list (unreadable or missing: none).
pub fn parse_warnings(stored: Option<String>) -> Vec<String> {
    stored
        .and_then(|w| serde_json::from_str(&w).ok())
        .unwrap_or_default()
}

/// One job's status row by id.
pub const GET_SQL: &str = concat!("SELECT ", row_columns!(), " FROM jobs WHERE id = ?");

/// Insert a queued job and its upload, unless `capacity` jobs are already queued.
/// One transaction: a refused or failed insert leaves nothing behind.
pub async fn insert(
    pool: &SqlitePool,
    id: &str,
    job: &NewJob,
    request_hash: &str,
    capacity: usize,
) -> Result<bool, sqlx::Error> {
    let mut tx = pool.begin().await?;
    // A write first, so the transaction holds the write lock for the count it reads.
    let created = sqlx::query(
        "INSERT INTO jobs (id, options_json, idempotency_key, request_hash) \
         SELECT ?, ?, ?, ? WHERE (SELECT COUNT(*) FROM jobs WHERE state = 'queued') < ?",
    )
    .bind(id)
    .bind(&job.options_json)
    .bind(&job.idempotency_key)
    .bind(request_hash)
    .bind(i64::try_from(capacity).unwrap_or(i64::MAX))
    .execute(&mut *tx)
    .await?
    .rows_affected()
        == 1;
    if !created {
        return Ok(false);
    }
    sqlx::query("INSERT INTO job_inputs (job_id, content_type, bytes) VALUES (?, ?, ?)")
        .bind(id)
        .bind(&job.input_content_type)
        .bind(&job.input)
        .execute(&mut *tx)
        .await?;
    tx.commit().await?;
    Ok(true)
}

/// The job made with `key`, and the hash of the request that made it.
pub async fn find_by_idempotency_key(
    pool: &SqlitePool,
    key: &str,
) -> Result<Option<(String, Option<String>)>, sqlx::Error> {
    sqlx::query_as("SELECT id, request_hash FROM jobs WHERE idempotency_key = ?")
        .bind(key)
        .fetch_optional(pool)
        .await
}

pub async fn get(pool: &SqlitePool, id: &str) -> Result<Option<JobRow>, sqlx::Error> {
    let row = sqlx::query(GET_SQL).bind(id).fetch_optional(pool).await?;
    row.as_ref().map(row_of).transpose()
}

pub async fn state_of(pool: &SqlitePool, id: &str) -> Result<Option<JobState>, sqlx::Error> {
    let s: Option<String> = sqlx::query_scalar("SELECT state FROM jobs WHERE id = ?")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    Ok(s.as_deref().and_then(JobState::parse))
}

/// The upload of a job and its content type; `None` for an unknown (or pruned) job.
pub async fn load_input(
    pool: &SqlitePool,
    id: &str,
) -> Result<Option<(Vec<u8>, Option<String>)>, sqlx::Error> {
    sqlx::query_as("SELECT bytes, content_type FROM job_inputs WHERE job_id = ?")
        .bind(id)
        .fetch_optional(pool)
        .await
}

/// A page of status rows, newest first: the state when `filtered`, then limit and offset.
pub fn list_sql(filtered: bool) -> &'static str {
    if filtered {
        concat!(
            "SELECT ",
            row_columns!(),
            " FROM jobs WHERE state = ? ",
            "ORDER BY created_at DESC, id LIMIT ? OFFSET ?"
        )
    } else {
        concat!(
            "SELECT ",
            row_columns!(),
            " FROM jobs ORDER BY created_at DESC, id LIMIT ? OFFSET ?"
        )
    }
}

/// The count under the filter of [`list_sql`].
pub fn count_sql(filtered: bool) -> &'static str {
    if filtered {
        "SELECT COUNT(*) FROM jobs WHERE state = ?"
    } else {
        "SELECT COUNT(*) FROM jobs"
    }
}

/// One page of jobs, newest first, and the total count under the same filter.
/// Status reads normally take [`super::reader`]; this is their fallback.
pub async fn list(
    pool: &SqlitePool,
    state: Option<JobState>,
    limit: i64,
    offset: i64,
) -> Result<(Vec<JobRow>, i64), sqlx::Error> {
    let filtered = state.is_some();
    let mut q = sqlx::query(list_sql(filtered));
    let mut cq = sqlx::query_scalar::<_, i64>(count_sql(filtered));
    if let Some(st) = state {
        q = q.bind(st.as_str());
        cq = cq.bind(st.as_str());
    }
    let rows = q.bind(limit).bind(offset).fetch_all(pool).await?;
    let rows = rows.iter().map(row_of).collect::<Result<Vec<_>, _>>()?;
    Ok((rows, cq.fetch_one(pool).await?))
}

pub async fn queued_count(pool: &SqlitePool) -> Result<i64, sqlx::Error> {
    sqlx::query_scalar("SELECT COUNT(*) FROM jobs WHERE state = 'queued'")
        .fetch_one(pool)
        .await
}

/// A job a worker has taken, with the lease it now holds.
#[derive(Debug, Clone)]
pub struct Claimed {
    pub id: String,
    pub options_json: String,
    pub attempts: i64,
}

/// Take the oldest queued job under a lease of `lease_ms` owned by `owner`.
/// The one UPDATE both picks and claims, so two servers never take the same job.
pub async fn claim_next(
    pool: &SqlitePool,
    owner: &str,
    lease_ms: i64,
) -> Result<Option<Claimed>, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'running', stage = 'starting', progress = 0, attempts = attempts + 1, \
         lease_owner = ?, lease_expires_ms = {NOW_MS} + ?, started_at = {NOW}, updated_at = {NOW} \
         WHERE id = (SELECT id FROM jobs WHERE state = 'queued' ORDER BY created_at, id LIMIT 1) \
         AND state = 'queued' RETURNING id, options_json, attempts"
    );
    let row = sqlx::query(&sql)
        .bind(owner)
        .bind(lease_ms)
        .fetch_optional(pool)
        .await?;
    row.map(|r| {
        Ok(Claimed {
            id: r.try_get("id")?,
            options_json: r.try_get("options_json")?,
            attempts: r.try_get("attempts")?,
        })
    })
    .transpose()
}

/// Renew the lease and record progress. `false`: the job is no longer ours to run
/// (cancelled, or the lease expired and another server took it).
pub async fn heartbeat(
    pool: &SqlitePool,
    id: &str,
    owner: &str,
    stage: &str,
    progress: f64,
    lease_ms: i64,
) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET stage = ?, progress = ?, lease_expires_ms = {NOW_MS} + ?, updated_at = {NOW} \
         WHERE id = ? AND state = 'running' AND lease_owner = ?"
    );
    let done = sqlx::query(&sql)
        .bind(stage)
        .bind(progress.clamp(0.0, 1.0))
        .bind(lease_ms)
        .bind(id)
        .bind(owner)
        .execute(pool)
        .await?;
    Ok(done.rows_affected() == 1)
}

/// One rendered output to store: its name (`bvh`, `json`, `report`), media type, bytes.
pub struct Output<'a> {
    pub name: &'a str,
    pub media_type: &'a str,
    pub bytes: &'a [u8],
}

/// Store the outputs and mark the job succeeded, in one transaction; a job that is
/// no longer ours (cancelled meanwhile, lease lost) is left as it is.
pub async fn succeed(
    pool: &SqlitePool,
    id: &str,
    owner: &str,
    outputs: &[Output<'_>],
    warnings: &[String],
) -> Result<bool, sqlx::Error> {
    let mut tx = pool.begin().await?;
    let warnings = (!warnings.is_empty())
        .then(|| serde_json::to_string(warnings).unwrap_or_else(|_| "[]".into()));
    let sql = format!(
        "UPDATE jobs SET state = 'succeeded', stage = 'done', progress = 1, warnings_json = ?, \
         lease_owner = NULL, lease_expires_ms = NULL, finished_at = {NOW}, updated_at = {NOW} \
         WHERE id = ? AND state = 'running' AND lease_owner = ?"
    );
    let ours = sqlx::query(&sql)
        .bind(warnings)
        .bind(id)
        .bind(owner)
        .execute(&mut *tx)
        .await?
        .rows_affected()
        == 1;
    if !ours {
        return Ok(false);
    }
    for out in outputs {
        let chunks: Vec<&[u8]> = out.bytes.chunks(CHUNK_BYTES).collect();
        sqlx::query(
            "INSERT INTO job_outputs (job_id, name, media_type, size, chunks) VALUES (?, ?, ?, ?, ?)",
        )
        .bind(id)
        .bind(out.name)
        .bind(out.media_type)
        .bind(out.bytes.len() as i64)
        .bind(chunks.len() as i64)
        .execute(&mut *tx)
        .await?;
        for (seq, chunk) in chunks.iter().enumerate() {
            sqlx::query(
                "INSERT INTO job_output_chunks (job_id, name, seq, bytes) VALUES (?, ?, ?, ?)",
            )
            .bind(id)
            .bind(out.name)
            .bind(seq as i64)
            .bind(*chunk)
            .execute(&mut *tx)
            .await?;
        }
    }
    tx.commit().await?;
    Ok(true)
}

/// Fail a queued job, or a running one this `owner` holds.
pub async fn fail(
    pool: &SqlitePool,
    id: &str,
    owner: &str,
    code: ErrorCode,
    message: &str,
) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'failed', error_code = ?, error_message = ?, error_status = ?, \
         lease_owner = NULL, lease_expires_ms = NULL, finished_at = {NOW}, updated_at = {NOW} \
         WHERE id = ? AND (state = 'queued' OR (state = 'running' AND lease_owner = ?))"
    );
    let done = sqlx::query(&sql)
        .bind(code.as_str())
        .bind(message)
        .bind(i64::from(code.status()))
        .bind(id)
        .bind(owner)
        .execute(pool)
        .await?;
    Ok(done.rows_affected() == 1)
}

/// Mark a queued or running job cancelled; false when it was unknown or already finished.
pub async fn cancel(pool: &SqlitePool, id: &str) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'cancelled', stage = 'cancelled', lease_owner = NULL, \
         lease_expires_ms = NULL, finished_at = {NOW}, updated_at = {NOW} \
         WHERE id = ? AND state IN ('queued', 'running')"
    );
    Ok(sqlx::query(&sql)
        .bind(id)
        .execute(pool)
        .await?
        .rows_affected()
        == 1)
}

/// A running job interrupted by a shutdown goes back to the queue; the run does
/// not count as an attempt (the server stopped it, the job did not crash it).
pub async fn release(pool: &SqlitePool, id: &str, owner: &str) -> Result<(), sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'queued', stage = 'interrupted', progress = 0, started_at = NULL, \
         attempts = MAX(attempts - 1, 0), lease_owner = NULL, lease_expires_ms = NULL, updated_at = {NOW} \
         WHERE id = ? AND state = 'running' AND lease_owner = ?"
    );
    sqlx::query(&sql).bind(id).bind(owner).execute(pool).await?;
    Ok(())
}

/// Running jobs whose lease expired (their server died): queued again, or failed
/// as `interrupted` once `max_attempts` runs have started. Returns (queued, failed).
pub async fn recover_expired(
    pool: &SqlitePool,
    max_attempts: i64,
) -> Result<(u64, u64), sqlx::Error> {
    let expired =
        format!("state = 'running' AND (lease_expires_ms IS NULL OR lease_expires_ms < {NOW_MS})");
    let mut tx = pool.begin().await?;
    let fail = format!(
        "UPDATE jobs SET state = 'failed', error_code = ?, error_status = ?, error_message = ?, \
         lease_owner = NULL, lease_expires_ms = NULL, finished_at = {NOW}, updated_at = {NOW} \
         WHERE {expired} AND attempts >= ?"
    );
    let code = ErrorCode::Interrupted;
    let failed = sqlx::query(&fail)
        .bind(code.as_str())
        .bind(i64::from(code.status()))
        .bind(format!(
            "the server running this job stopped {max_attempts} times while it ran; \
             it is not run again"
        ))
        .bind(max_attempts)
        .execute(&mut *tx)
        .await?
        .rows_affected();
    let requeue = format!(
        "UPDATE jobs SET state = 'queued', stage = 'interrupted', progress = 0, started_at = NULL, \
         lease_owner = NULL, lease_expires_ms = NULL, updated_at = {NOW} WHERE {expired}"
    );
    let queued = sqlx::query(&requeue)
        .execute(&mut *tx)
        .await?
        .rows_affected();
    tx.commit().await?;
    Ok((queued, failed))
}

/// What is stored of one output: enough to answer `If-None-Match` and to stream it.
#[derive(Debug, Clone)]
pub struct OutputMeta {
    pub media_type: String,
    pub size: i64,
    pub chunks: i64,
}

pub async fn output_meta(
    pool: &SqlitePool,
    id: &str,
    name: &str,
) -> Result<Option<OutputMeta>, sqlx::Error> {
    let row = sqlx::query(
        "SELECT media_type, size, chunks FROM job_outputs WHERE job_id = ? AND name = ?",
    )
    .bind(id)
    .bind(name)
    .fetch_optional(pool)
    .await?;
    row.map(|r| {
        Ok(OutputMeta {
            media_type: r.try_get("media_type")?,
            size: r.try_get("size")?,
            chunks: r.try_get("chunks")?,
        })
    })
    .transpose()
}

/// The names of the outputs stored for a job.
pub async fn output_names(pool: &SqlitePool, id: &str) -> Result<Vec<String>, sqlx::Error> {
    sqlx::query_scalar("SELECT name FROM job_outputs WHERE job_id = ?")
        .bind(id)
        .fetch_all(pool)
        .await
}

pub async fn output_chunk(
    pool: &SqlitePool,
    id: &str,
    name: &str,
    seq: i64,
) -> Result<Option<Vec<u8>>, sqlx::Error> {
    sqlx::query_scalar(
        "SELECT bytes FROM job_output_chunks WHERE job_id = ? AND name = ? AND seq = ?",
    )
    .bind(id)
    .bind(name)
    .bind(seq)
    .fetch_optional(pool)
    .await
}

/// Delete finished jobs (with their uploads and results) older than `ttl_secs`.
pub async fn prune(pool: &SqlitePool, ttl_secs: u64) -> Result<u64, sqlx::Error> {
    let cutoff = format!("-{ttl_secs} seconds");
    let done = sqlx::query(
        "DELETE FROM jobs WHERE state IN ('succeeded', 'failed', 'cancelled') \
         AND finished_at < strftime('%Y-%m-%dT%H:%M:%fZ', 'now', ?)",
    )
    .bind(cutoff)
    .execute(pool)
    .await?;
    Ok(done.rows_affected())
}

pub async fn counts_by_state(pool: &SqlitePool) -> Result<Vec<(JobState, i64)>, sqlx::Error> {
    let rows: Vec<(String, i64)> =
        sqlx::query_as("SELECT state, COUNT(*) FROM jobs GROUP BY state")
            .fetch_all(pool)
            .await?;
    Ok(JobState::ALL
        .into_iter()
        .map(|st| {
            (
                st,
                rows.iter()
                    .find(|(s, _)| s == st.as_str())
                    .map_or(0, |(_, n)| *n),
            )
        })
        .collect())
}

/// Whether the database can grow: write 64 KiB and take it back. New pages are
/// needed, so a full disk (or page limit) fails here as a real write would.
pub async fn probe_storage(pool: &SqlitePool) -> Result<(), sqlx::Error> {
    let mut tx = pool.begin().await?;
    sqlx::query("INSERT INTO storage_probe (pad) VALUES (zeroblob(65536))")
        .execute(&mut *tx)
        .await?;
    sqlx::query("DELETE FROM storage_probe")
        .execute(&mut *tx)
        .await?;
    tx.commit().await
}
