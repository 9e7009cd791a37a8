//! The schema's migrations (`migrations/*.sql`), compiled into the binary.
//!
//! `sqlx::migrate!` would do the same, but it is a proc macro that links sqlx's SQLite
//! driver, bundled SQLite and tokio into the compiler a second time: a clean build spent
//! minutes on that copy. Each file is embedded with `include_str!` instead and described
//! exactly as sqlx describes a migration directory (`resolve_blocking`: version before the
//! first `_`, the rest without `.sql` and with `_` as spaces, the checksum over the text),
//! so a database migrated by either records the same rows in `_sqlx_migrations`.
//! `tests::embedded_migrations_are_the_directory` keeps this list and the folder the same.

use std::borrow::Cow;
use std::future::Future;
use std::pin::Pin;

use sqlx::error::BoxDynError;
use sqlx::migrate::{Migration, MigrationSource, MigrationType, Migrator};

/// Every file of `migrations/`, oldest first: (file name, contents).
macro_rules! embed {
    ($($file:literal),* $(,)?) => {
        &[$(($file, include_str!(concat!("../../migrations/", $file)))),*]
    };
}

const FILES: &[(&str, &str)] = embed![
    "20261213000001_library.sql",
    "20261213000002_jobs.sql",
    "20261215000001_job_storage.sql",
    "20261215000002_clip_ids.sql",
    "20261215000101_rigs.sql",
    "20261215000102_bvh_json_outputs.sql",
    "20261215000200_units_windows.sql",
    "20261220000001_window_prefixes.sql",
];

/// The embedded files as a migration source for [`Migrator::new`].
#[derive(Debug, Clone, Copy)]
pub struct Embedded;

impl<'s> MigrationSource<'s> for Embedded {
    // sqlx's `BoxFuture`, spelled out.
    #[allow(clippy::type_complexity)]
    fn resolve(
        self,
    ) -> Pin<Box<dyn Future<Output = Result<Vec<Migration>, BoxDynError>> + Send + 's>> {
        Box::pin(async move {
            let mut out = FILES
                .iter()
                .map(|&(file, sql)| migration(file, sql))
                .collect::<Result<Vec<_>, BoxDynError>>()?;
            out.sort_by_key(|m| m.version);
            Ok(out)
        })
    }
}

/// One file as sqlx's directory source reads it.
fn migration(file: &'static str, sql: &'static str) -> Result<Migration, BoxDynError> {
    let (version, rest) = file
        .split_once('_')
        .filter(|(_, rest)| rest.ends_with(".sql"))
        .ok_or_else(|| format!("migration file {file:?} is not VERSION_DESCRIPTION.sql"))?;
    let version: i64 = version
        .parse()
        .map_err(|_| format!("migration file {file:?} has no integer version"))?;
    let kind = MigrationType::from_filename(rest);
    let description = rest.trim_end_matches(kind.suffix()).replace('_', " ");
    Ok(Migration::new(
        version,
        Cow::Owned(description),
        kind,
        Cow::Borrowed(sql),
        sql.starts_with("-- no-transaction"),
    ))
}

/// The migrator over the embedded files.
pub async fn migrator() -> Result<Migrator, sqlx::migrate::MigrateError> {
    Migrator::new(Embedded).await
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(m: &Migrator) -> Vec<(i64, String, Vec<u8>, bool, bool)> {
        m.iter()
            .map(|m| {
                (
                    m.version,
                    m.description.to_string(),
                    m.checksum.to_vec(),
                    m.no_tx,
                    m.migration_type.is_reversible(),
                )
            })
            .collect()
    }

    /// The embedded list holds every file of the folder, and describes each as sqlx's own
    /// directory source does (the source `sqlx::migrate!` expands): same versions,
    /// descriptions and checksums, so databases migrated before keep validating.
    #[tokio::test]
    async fn embedded_migrations_are_the_directory() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("migrations");
        let from_dir = Migrator::new(dir.as_path()).await.unwrap();
        let embedded = migrator().await.unwrap();
        assert!(rows(&from_dir).len() >= 8);
        assert_eq!(rows(&embedded), rows(&from_dir));
    }

    #[test]
    fn a_misnamed_file_is_an_error() {
        assert!(migration("library.sql", "").is_err());
        assert!(migration("v1_library.sql", "").is_err());
        assert!(migration("1_library.txt", "").is_err());
        let m = migration("7_two_words.sql", "-- no-transaction\nSELECT 1;").unwrap();
        assert_eq!(
            (m.version, &*m.description, m.no_tx),
            (7, "two words", true)
        );
    }
}
