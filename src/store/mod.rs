//! SQLite storage through sqlx migrations.

pub mod blob;
pub mod correlation;
pub mod graph;
pub mod ingest;
pub mod manifest;
pub mod migrations;
pub mod rigs;
pub mod sources;

pub use graph::{delete_clip, library_totals, list_clips, load_library, ClipInfo};
pub use ingest::{ingest, ClipSource, IngestError, IngestReport, LibraryTotals};

use crate::error_code::ErrorCode;
use crate::graph::MotionGraph;
use crate::motion::Skeleton;

pub use crate::motion::StoredClip;

/// A whole library as loaded for generation: read-only, shared by the workers.
#[derive(Debug, Clone)]
pub struct Library {
    pub id: i64,
    pub name: String,
    pub version: i64,
    pub skeleton: Skeleton,
    /// Metres per skeleton unit.
    pub unit_m: f64,
    pub height_m: f64,
    pub clips: Vec<StoredClip>,
    pub graph: MotionGraph,
    /// Music-to-motion correlations for step 2 of matching, resolved to feature indices.
    pub model: crate::matching::CorrelationModel,
}

impl Library {
    /// What synthesis reads of the library.
    pub fn source(&self) -> crate::synthesis::Source<'_> {
        // Contacts are physical: real metres (the body's real height), not the
        // height-normalised unit the features use.
        let real = self.unit_m * self.height_m / crate::motion::units::STANDARD_HEIGHT_M;
        crate::synthesis::Source {
            skeleton: &self.skeleton,
            clips: &self.clips,
            graph: &self.graph,
            unit_m: self.unit_m,
            accents: None,
            real_unit_m: if real.is_finite() && real > 0.0 {
                real
            } else {
                self.unit_m
            },
        }
    }
}

use std::str::FromStr;
use std::time::Duration;

use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::SqlitePool;

#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error("database {url}: {source}")]
    Open { url: String, source: sqlx::Error },
    #[error("database migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
    #[error("database error: {0}")]
    Sql(#[from] sqlx::Error),
    #[error("library `{0}` does not exist")]
    NoSuchLibrary(String),
    #[error("library `{0}` is empty: ingest some clips first")]
    EmptyLibrary(String),
    #[error("corrupt data in the database: {0}")]
    Corrupt(String),
}

impl StoreError {
    pub fn code(&self) -> ErrorCode {
        match self {
            StoreError::Open { .. } | StoreError::Migrate(_) | StoreError::Sql(_) => {
                ErrorCode::DatabaseError
            }
            StoreError::NoSuchLibrary(_) => ErrorCode::UnknownLibrary,
            StoreError::EmptyLibrary(_) => ErrorCode::EmptyLibrary,
            StoreError::Corrupt(_) => ErrorCode::DatabaseCorrupt,
        }
    }
}

/// Open (creating if needed) the SQLite database at `url` and bring its schema up to date.
///
/// WAL lets status polling read while a worker writes; foreign keys make deletes cascade.
pub async fn open(url: &str) -> Result<SqlitePool, StoreError> {
    let options = SqliteConnectOptions::from_str(url)
        .map_err(|source| StoreError::Open {
            url: url.to_string(),
            source,
        })?
        .create_if_missing(true)
        .journal_mode(SqliteJournalMode::Wal)
        .synchronous(SqliteSynchronous::Normal)
        .foreign_keys(true)
        .busy_timeout(Duration::from_secs(10));
    // No ping before each acquire: a connection to a local file cannot drop, and
    // the ping is a round trip to the connection's thread, as costly as a status
    // read itself. A broken connection still fails its query and is replaced.
    let pool = SqlitePoolOptions::new()
        .max_connections(8)
        .test_before_acquire(false)
        .connect_with(options)
        .await
        .map_err(|source| StoreError::Open {
            url: url.to_string(),
            source,
        })?;
    migrations::migrator().await?.run(&pool).await?;
    Ok(pool)
}

/// Bring every library stored in an older graph layout up to date (re-analysing its clips
/// from their stored frames). Returns the names of the libraries upgraded.
pub async fn upgrade_graphs(pool: &SqlitePool) -> Result<Vec<String>, IngestError> {
    let old: Vec<(i64, String)> = sqlx::query_as(
        "SELECT id, name FROM libraries WHERE graph_format < ? AND skeleton_json IS NOT NULL",
    )
    .bind(graph::GRAPH_FORMAT)
    .fetch_all(pool)
    .await
    .map_err(StoreError::from)?;
    for (id, name) in &old {
        tracing::info!(library = %name, "upgrading the stored motion graph");
        ingest::reanalyse_library(pool, *id, &crate::graph::GraphParams::default()).await?;
    }
    Ok(old.into_iter().map(|(_, n)| n).collect())
}

/// Ingest the bundled library into `name` when that library has no clips yet.
/// Returns whether it ingested anything.
pub async fn ensure_bundled_library(pool: &SqlitePool, name: &str) -> Result<bool, IngestError> {
    upgrade_graphs(pool).await?;
    if let Some(id) = graph::library_id(pool, name).await? {
        let clips: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM clips WHERE library_id = ?")
            .bind(id)
            .fetch_one(pool)
            .await
            .map_err(StoreError::from)?;
        if clips > 0 {
            return Ok(false);
        }
    }
    let dir = crate::config::bundled_library_dir();
    let sources = sources::collect_sources(std::slice::from_ref(&dir))
        .map_err(|e| IngestError::Bundled(format!("{}: {e:#}", dir.display())))?;
    ingest(pool, name, sources, &crate::graph::GraphParams::default()).await?;
    Ok(true)
}
