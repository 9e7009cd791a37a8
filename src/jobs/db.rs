//! The `jobs` table. Timestamps are SQLite's own `strftime` UTC strings, so they
//! sort and compare as text.

use sqlx::{Row, SqlitePool};

use super::{JobState, NewJob};
use crate::generate::OutputFormat;

const NOW: &str = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

/// A job's status row (no upload, no result).
#[derive(Debug, Clone)]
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
}

const ROW_COLUMNS: &str =
    "id, state, progress, stage, options_json, error_code, error_message, error_status, \
                           created_at, updated_at, started_at, finished_at";

fn row_of(r: &sqlx::sqlite::SqliteRow) -> Result<JobRow, sqlx::Error> {
    let state: String = r.try_get("state")?;
    let state = JobState::parse(&state)
        .ok_or_else(|| sqlx::Error::Decode(format!("unknown job state `{state}`").into()))?;
    let status: Option<i64> = r.try_get("error_status")?;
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
    })
}

pub async fn insert(pool: &SqlitePool, id: &str, job: &NewJob) -> Result<(), sqlx::Error> {
    sqlx::query(
        "INSERT INTO jobs (id, options_json, input, input_content_type, idempotency_key) VALUES (?, ?, ?, ?, ?)",
    )
    .bind(id)
    .bind(&job.options_json)
    .bind(&job.input)
    .bind(&job.input_content_type)
    .bind(&job.idempotency_key)
    .execute(pool)
    .await?;
    Ok(())
}

pub async fn find_by_idempotency_key(
    pool: &SqlitePool,
    key: &str,
) -> Result<Option<String>, sqlx::Error> {
    sqlx::query_scalar("SELECT id FROM jobs WHERE idempotency_key = ?")
        .bind(key)
        .fetch_optional(pool)
        .await
}

pub async fn get(pool: &SqlitePool, id: &str) -> Result<Option<JobRow>, sqlx::Error> {
    let sql = format!("SELECT {ROW_COLUMNS} FROM jobs WHERE id = ?");
    let row = sqlx::query(&sql).bind(id).fetch_optional(pool).await?;
    row.as_ref().map(row_of).transpose()
}

pub async fn state_of(pool: &SqlitePool, id: &str) -> Result<Option<JobState>, sqlx::Error> {
    let s: Option<String> = sqlx::query_scalar("SELECT state FROM jobs WHERE id = ?")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    Ok(s.as_deref().and_then(JobState::parse))
}

/// One page of jobs, newest first, and the total count under the same filter.
pub async fn list(
    pool: &SqlitePool,
    state: Option<JobState>,
    limit: i64,
    offset: i64,
) -> Result<(Vec<JobRow>, i64), sqlx::Error> {
    let filter = if state.is_some() {
        "WHERE state = ?"
    } else {
        ""
    };
    let sql = format!(
        "SELECT {ROW_COLUMNS} FROM jobs {filter} ORDER BY created_at DESC, id LIMIT ? OFFSET ?"
    );
    let mut q = sqlx::query(&sql);
    if let Some(st) = state {
        q = q.bind(st.as_str());
    }
    let rows = q.bind(limit).bind(offset).fetch_all(pool).await?;
    let rows = rows.iter().map(row_of).collect::<Result<Vec<_>, _>>()?;
    let count_sql = format!("SELECT COUNT(*) FROM jobs {filter}");
    let mut cq = sqlx::query_scalar::<_, i64>(&count_sql);
    if let Some(st) = state {
        cq = cq.bind(st.as_str());
    }
    let total = cq.fetch_one(pool).await?;
    Ok((rows, total))
}

/// The report of a finished job.
#[derive(Debug, Clone)]
pub struct JobResult {
    pub report: Option<String>,
}

pub async fn result(pool: &SqlitePool, id: &str) -> Result<Option<JobResult>, sqlx::Error> {
    let row = sqlx::query("SELECT report_json FROM jobs WHERE id = ?")
        .bind(id)
        .fetch_optional(pool)
        .await?;
    row.map(|r| {
        Ok(JobResult {
            report: r.try_get("report_json")?,
        })
    })
    .transpose()
}

/// One rendered file of a finished job. Jobs finished before outputs had their own
/// table kept BVH and the BVH-shaped JSON in their row.
pub async fn output(
    pool: &SqlitePool,
    id: &str,
    format: OutputFormat,
) -> Result<Option<Vec<u8>>, sqlx::Error> {
    let body: Option<Vec<u8>> =
        sqlx::query_scalar("SELECT body FROM job_outputs WHERE job_id = ? AND format = ?")
            .bind(id)
            .bind(format.name())
            .fetch_optional(pool)
            .await?;
    if body.is_some() {
        return Ok(body);
    }
    let legacy = match format {
        OutputFormat::Bvh => "result_bvh",
        OutputFormat::BvhJson => "result_json",
        _ => return Ok(None),
    };
    let sql = format!("SELECT {legacy} FROM jobs WHERE id = ?");
    let text: Option<Option<String>> = sqlx::query_scalar(&sql)
        .bind(id)
        .fetch_optional(pool)
        .await?;
    Ok(text.flatten().map(String::into_bytes))
}

/// Take a queued job for a worker: `None` when it was cancelled (or pruned) meanwhile.
pub async fn claim(pool: &SqlitePool, id: &str) -> Result<Option<(String, Vec<u8>)>, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'running', stage = 'starting', progress = 0, started_at = {NOW}, updated_at = {NOW} \
         WHERE id = ? AND state = 'queued' RETURNING options_json, input"
    );
    let row = sqlx::query(&sql).bind(id).fetch_optional(pool).await?;
    row.map(|r| {
        let input: Option<Vec<u8>> = r.try_get("input")?;
        Ok((r.try_get("options_json")?, input.unwrap_or_default()))
    })
    .transpose()
}

pub async fn set_progress(
    pool: &SqlitePool,
    id: &str,
    stage: &str,
    progress: f64,
) -> Result<(), sqlx::Error> {
    let sql = format!("UPDATE jobs SET stage = ?, progress = ?, updated_at = {NOW} WHERE id = ? AND state = 'running'");
    sqlx::query(&sql)
        .bind(stage)
        .bind(progress.clamp(0.0, 1.0))
        .bind(id)
        .execute(pool)
        .await?;
    Ok(())
}

/// Store the result; a job cancelled meanwhile stays cancelled. One transaction: a
/// job is never `succeeded` with some of its files missing.
pub async fn succeed(
    pool: &SqlitePool,
    id: &str,
    outputs: &[(OutputFormat, Vec<u8>)],
    report: &str,
) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'succeeded', stage = 'done', progress = 1, \
         report_json = ?, finished_at = {NOW}, updated_at = {NOW} WHERE id = ? AND state = 'running'"
    );
    let mut tx = pool.begin().await?;
    let done = sqlx::query(&sql)
        .bind(report)
        .bind(id)
        .execute(&mut *tx)
        .await?;
    if done.rows_affected() != 1 {
        tx.rollback().await?;
        return Ok(false);
    }
    for (format, body) in outputs {
        sqlx::query("INSERT OR REPLACE INTO job_outputs (job_id, format, body) VALUES (?, ?, ?)")
            .bind(id)
            .bind(format.name())
            .bind(body)
            .execute(&mut *tx)
            .await?;
    }
    tx.commit().await?;
    Ok(true)
}

pub async fn fail(
    pool: &SqlitePool,
    id: &str,
    code: &str,
    message: &str,
    status: u16,
) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'failed', error_code = ?, error_message = ?, error_status = ?, \
         finished_at = {NOW}, updated_at = {NOW} WHERE id = ? AND state IN ('queued', 'running')"
    );
    let done = sqlx::query(&sql)
        .bind(code)
        .bind(message)
        .bind(i64::from(status))
        .bind(id)
        .execute(pool)
        .await?;
    Ok(done.rows_affected() == 1)
}

/// Mark a queued or running job cancelled; false when it was unknown or already finished.
pub async fn cancel(pool: &SqlitePool, id: &str) -> Result<bool, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'cancelled', stage = 'cancelled', finished_at = {NOW}, updated_at = {NOW} \
         WHERE id = ? AND state IN ('queued', 'running')"
    );
    Ok(sqlx::query(&sql)
        .bind(id)
        .execute(pool)
        .await?
        .rows_affected()
        == 1)
}

/// A running job interrupted by shutdown goes back to the queue.
pub async fn requeue(pool: &SqlitePool, id: &str) -> Result<(), sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'queued', stage = 'interrupted', progress = 0, started_at = NULL, updated_at = {NOW} \
         WHERE id = ? AND state = 'running'"
    );
    sqlx::query(&sql).bind(id).execute(pool).await?;
    Ok(())
}

/// After a restart: running jobs go back to queued; returns every queued job, oldest first.
pub async fn requeue_interrupted(pool: &SqlitePool) -> Result<Vec<String>, sqlx::Error> {
    let sql = format!(
        "UPDATE jobs SET state = 'queued', stage = 'interrupted', progress = 0, started_at = NULL, updated_at = {NOW} \
         WHERE state = 'running'"
    );
    sqlx::query(&sql).execute(pool).await?;
    sqlx::query_scalar("SELECT id FROM jobs WHERE state = 'queued' ORDER BY created_at, id")
        .fetch_all(pool)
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
