//! Whether the database can be written. A write that fails because the disk is
//! full (or read-only, or failing) marks storage unavailable: `/readyz` says not
//! ready and `POST /generate` answers 503. Any later successful write, or a
//! probe that can grow the database, marks it available again.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

#[derive(Debug)]
pub struct StorageHealth {
    writable: AtomicBool,
    last_error: Mutex<Option<String>>,
}

impl Default for StorageHealth {
    fn default() -> Self {
        StorageHealth {
            writable: AtomicBool::new(true),
            last_error: Mutex::new(None),
        }
    }
}

impl StorageHealth {
    pub fn is_writable(&self) -> bool {
        self.writable.load(Ordering::SeqCst)
    }

    /// Why the last write failed, while storage is unavailable.
    pub fn last_error(&self) -> Option<String> {
        if self.is_writable() {
            return None;
        }
        self.last_error
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    pub fn wrote(&self) {
        if !self.writable.swap(true, Ordering::SeqCst) {
            tracing::info!("the database can be written again");
        }
    }

    /// Record a failed write; only storage errors change the state.
    pub fn failed(&self, err: &sqlx::Error) {
        if !is_storage_error(err) {
            return;
        }
        *self.last_error.lock().unwrap_or_else(|e| e.into_inner()) = Some(err.to_string());
        if self.writable.swap(false, Ordering::SeqCst) {
            tracing::error!(%err, "the database cannot be written");
        }
    }

    /// While unavailable, try to grow the database; returns whether it is writable.
    pub async fn probe(&self, pool: &sqlx::SqlitePool) -> bool {
        if self.is_writable() {
            return true;
        }
        match super::db::probe_storage(pool).await {
            Ok(()) => self.wrote(),
            Err(err) => self.failed(&err),
        }
        self.is_writable()
    }
}

/// SQLite's primary result codes for a database that cannot take writes: FULL
/// (13), IOERR (10), READONLY (8), CANTOPEN (14). Extended codes carry the
/// primary one in their low byte.
pub fn is_storage_error(err: &sqlx::Error) -> bool {
    match err {
        sqlx::Error::Database(db) => db
            .code()
            .and_then(|c| c.parse::<i64>().ok())
            .is_some_and(|c| matches!(c & 0xff, 8 | 10 | 13 | 14)),
        sqlx::Error::Io(_) => true,
        _ => false,
    }
}
