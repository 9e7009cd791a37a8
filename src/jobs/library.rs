//! The motion library the workers generate from: loaded once, shared read-only,
//! swapped whole when the library's version in the database changes.

use std::sync::{Arc, RwLock};

use sqlx::SqlitePool;

use crate::error_code::ErrorCode;
use crate::store::{Library, StoreError};

/// Why no library is available, kept for `/readyz` and failed jobs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Unavailable {
    pub code: ErrorCode,
    pub message: String,
}

pub struct LibraryHandle {
    name: String,
    current: RwLock<Option<Arc<Library>>>,
    error: RwLock<Option<Unavailable>>,
}

impl LibraryHandle {
    pub fn new(name: &str) -> LibraryHandle {
        LibraryHandle {
            name: name.to_string(),
            current: RwLock::new(None),
            error: RwLock::new(Some(Unavailable {
                code: ErrorCode::LibraryNotLoaded,
                message: "not loaded yet".into(),
            })),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn get(&self) -> Result<Arc<Library>, Unavailable> {
        if let Some(lib) = self
            .current
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
        {
            return Ok(Arc::clone(lib));
        }
        Err(self
            .error
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
            .unwrap_or(Unavailable {
                code: ErrorCode::LibraryNotLoaded,
                message: "not loaded yet".into(),
            }))
    }

    /// Serve this library from now on (the loader calls it; tests may too).
    pub fn set(&self, library: Library) {
        *self.current.write().unwrap_or_else(|e| e.into_inner()) = Some(Arc::new(library));
        *self.error.write().unwrap_or_else(|e| e.into_inner()) = None;
    }

    /// Load the library from the database. On failure the previous library (if
    /// any) stays in service and the error is kept for `/readyz`.
    pub async fn reload(&self, pool: &SqlitePool) -> Result<(), StoreError> {
        match crate::store::load_library(pool, &self.name).await {
            Ok(lib) => {
                self.set(lib);
                Ok(())
            }
            Err(err) => {
                *self.error.write().unwrap_or_else(|e| e.into_inner()) = Some(Unavailable {
                    code: err.code(),
                    message: err.to_string(),
                });
                Err(err)
            }
        }
    }

    /// The version of the loaded library, if one is loaded.
    pub fn loaded_version(&self) -> Option<i64> {
        self.current
            .read()
            .unwrap_or_else(|e| e.into_inner())
            .as_ref()
            .map(|l| l.version)
    }

    /// Reload when the database holds a different version than the one in service
    /// (another process, e.g. `dancegraph ingest`, may have changed it).
    pub async fn reload_if_changed(&self, pool: &SqlitePool) -> Result<bool, StoreError> {
        let db_version: Option<i64> =
            sqlx::query_scalar("SELECT version FROM libraries WHERE name = ?")
                .bind(&self.name)
                .fetch_optional(pool)
                .await?;
        match db_version {
            Some(v) if Some(v) != self.loaded_version() => self.reload(pool).await.map(|()| true),
            _ => Ok(false),
        }
    }
}
