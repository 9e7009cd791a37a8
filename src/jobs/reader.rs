//! Status reads served on the request's own thread.
//!
//! Polling is the service's most frequent request, and a status read is one
//! primary-key lookup of a small row: a few microseconds inside SQLite. Through
//! the sqlx pool the same read is handed to the connection's own thread and its
//! row handed back, two thread wake-ups that cost far more than the lookup
//! (docs/api.md, "Load, measured"). So `GET /jobs/{id}` and `GET /jobs` read
//! through a few read-only connections of their own, on the async thread.
//!
//! That is safe to do there because in WAL mode a reader never waits for the
//! writer; the connections have no busy timeout, so in the rare case SQLite
//! still answers "busy" (a checkpoint resetting the log) the read returns
//! `None` at once and the caller takes the pool's path, which may wait.
//! In-memory databases have no file to share: every read takes the pool's path.

use std::path::PathBuf;
use std::sync::Mutex;

use rusqlite::{Connection, OpenFlags};
use sqlx::SqlitePool;

use super::db::{self, JobRow};
use super::JobState;

/// Idle connections kept; more are opened under load and dropped after.
const IDLE: usize = 8;

#[derive(Default)]
pub struct StatusReader {
    path: Option<PathBuf>,
    idle: Mutex<Vec<Connection>>,
}

impl std::fmt::Debug for StatusReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StatusReader")
            .field("path", &self.path)
            .finish()
    }
}

impl StatusReader {
    /// Readers of the file `pool` is open on (as SQLite itself names it), or
    /// none for a database without a file.
    pub async fn for_pool(pool: &SqlitePool) -> StatusReader {
        let file: Option<String> =
            sqlx::query_scalar("SELECT file FROM pragma_database_list WHERE name = 'main'")
                .fetch_optional(pool)
                .await
                .ok()
                .flatten();
        let path = file.filter(|f| !f.is_empty()).map(PathBuf::from);
        let reader = StatusReader {
            path,
            idle: Mutex::new(Vec::new()),
        };
        // Open one now, so a file that cannot be read this way is known at start.
        if reader.with(|_| Ok(())).is_none() && reader.path.is_some() {
            tracing::warn!(path = ?reader.path, "status reads take the pool's path");
        }
        reader
    }

    /// Whether reads can bypass the pool at all.
    pub fn is_direct(&self) -> bool {
        self.path.is_some()
    }

    /// `GET /jobs/{id}`: `None` when this path could not answer (ask the pool).
    pub fn get(&self, id: &str) -> Option<Option<JobRow>> {
        self.with(|c| {
            let mut stmt = c.prepare_cached(db::GET_SQL)?;
            let mut rows = stmt.query([id])?;
            match rows.next()? {
                None => Ok(None),
                Some(r) => row_of(r).map(Some),
            }
        })
    }

    /// `GET /jobs`: `None` when this path could not answer (ask the pool).
    pub fn list(
        &self,
        state: Option<JobState>,
        limit: i64,
        offset: i64,
    ) -> Option<(Vec<JobRow>, i64)> {
        self.with(|c| {
            let filtered = state.is_some();
            let st = state.map(JobState::as_str);
            let mut page = c.prepare_cached(db::list_sql(filtered))?;
            let rows = match st {
                Some(st) => page.query_map(rusqlite::params![st, limit, offset], row_of)?,
                None => page.query_map(rusqlite::params![limit, offset], row_of)?,
            };
            let rows = rows.collect::<Result<Vec<_>, _>>()?;
            let mut count = c.prepare_cached(db::count_sql(filtered))?;
            let total = match st {
                Some(st) => count.query_row([st], |r| r.get(0))?,
                None => count.query_row([], |r| r.get(0))?,
            };
            Ok((rows, total))
        })
    }

    /// Run `f` on an idle connection (or a new one); a connection that failed
    /// is dropped rather than put back.
    fn with<R>(&self, f: impl FnOnce(&Connection) -> rusqlite::Result<R>) -> Option<R> {
        let path = self.path.as_ref()?;
        let conn = self.idle.lock().ok()?.pop();
        let conn = match conn {
            Some(c) => c,
            None => Connection::open_with_flags(
                path,
                OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
            )
            .and_then(|c| c.busy_timeout(std::time::Duration::ZERO).map(|()| c))
            .map_err(|err| tracing::debug!(%err, "opening a status reader"))
            .ok()?,
        };
        match f(&conn) {
            Ok(r) => {
                if let Ok(mut idle) = self.idle.lock() {
                    if idle.len() < IDLE {
                        idle.push(conn);
                    }
                }
                Some(r)
            }
            Err(err) => {
                tracing::debug!(%err, "a status read takes the pool's path");
                None
            }
        }
    }
}

fn row_of(r: &rusqlite::Row<'_>) -> rusqlite::Result<JobRow> {
    let state: String = r.get("state")?;
    let state = JobState::parse(&state).ok_or_else(|| {
        rusqlite::Error::InvalidColumnType(1, "state".into(), rusqlite::types::Type::Text)
    })?;
    let status: Option<i64> = r.get("error_status")?;
    let warnings: Option<String> = r.get("warnings_json")?;
    Ok(JobRow {
        id: r.get("id")?,
        state,
        progress: r.get("progress")?,
        stage: r.get("stage")?,
        options_json: r.get("options_json")?,
        error_code: r.get("error_code")?,
        error_message: r.get("error_message")?,
        error_status: status.and_then(|s| u16::try_from(s).ok()),
        created_at: r.get("created_at")?,
        updated_at: r.get("updated_at")?,
        started_at: r.get("started_at")?,
        finished_at: r.get("finished_at")?,
        attempts: r.get("attempts")?,
        warnings: db::parse_warnings(warnings),
    })
}
