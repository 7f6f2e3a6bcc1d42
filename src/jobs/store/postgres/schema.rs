//! Versioned migrations of the PostgreSQL schema.
//!
//! `schema_migrations` lists the versions applied, with when. Each
//! migration runs in one transaction of its own under a transaction-level
//! advisory lock, so servers starting together on one database apply each
//! step once, in order, and the second finds it done. A database whose
//! version is newer than this build knows is refused, as the SQLite store
//! refuses a newer file.

use super::error::db_error;
use crate::jobs::store::{StoreError, StoreResult};
use postgres::Client;

/// Migration `i` (file `000{i+1}_*.sql`) takes the schema from version
/// `i` to `i + 1`.
const MIGRATIONS: &[&str] = &[
    include_str!("migrations/0001_initial.sql"),
    include_str!("migrations/0002_leases.sql"),
    include_str!("migrations/0003_owners.sql"),
    include_str!("migrations/0004_study_runs.sql"),
    include_str!("migrations/0005_runs.sql"),
];

/// The schema this code writes.
pub const SCHEMA_VERSION: i64 = MIGRATIONS.len() as i64;

/// The advisory lock key of migrations ("RIDGELIN" in ASCII); advisory
/// locks are per database, so other databases on the server do not wait.
const MIGRATION_LOCK: i64 = 0x5249_4447_454c_494e;

/// Brings the database at `client` to [`SCHEMA_VERSION`].
pub fn migrate(client: &mut Client) -> StoreResult<()> {
    migrate_to(client, SCHEMA_VERSION)
}

/// Brings the database at `client` to version `target` (tests make the
/// databases of earlier builds with it).
pub fn migrate_to(client: &mut Client, target: i64) -> StoreResult<()> {
    loop {
        // Dropped without a commit, the transaction rolls back (and
        // releases the lock).
        let mut tx = client.transaction().map_err(db_error)?;
        tx.execute("SELECT pg_advisory_xact_lock($1)", &[&MIGRATION_LOCK])
            .map_err(db_error)?;
        // Without the NOTICE "already exists, skipping" at every start.
        tx.batch_execute(
            "SET LOCAL client_min_messages = warning;
             CREATE TABLE IF NOT EXISTS schema_migrations (
                 version bigint PRIMARY KEY,
                 applied_at timestamptz NOT NULL DEFAULT now())",
        )
        .map_err(db_error)?;
        let version: i64 = tx
            .query_one(
                "SELECT coalesce(max(version), 0) FROM schema_migrations",
                &[],
            )
            .and_then(|row| row.try_get(0))
            .map_err(db_error)?;
        if version > SCHEMA_VERSION {
            return Err(StoreError::permanent(format!(
                "the database has schema version {version}, newer than this build's \
                 {SCHEMA_VERSION}: upgrade ridgeline or restore a backup"
            )));
        }
        let Some(sql) = MIGRATIONS
            .get(version as usize)
            .filter(|_| version < target)
        else {
            return tx.commit().map_err(db_error);
        };
        let to = version + 1;
        let failed = |e: StoreError| {
            StoreError::permanent(format!(
                "migrating the schema to version {to}: {}",
                e.message
            ))
        };
        tx.batch_execute(sql).map_err(db_error).map_err(failed)?;
        tx.execute(
            "INSERT INTO schema_migrations (version) VALUES ($1)",
            &[&to],
        )
        .map_err(db_error)
        .map_err(failed)?;
        tx.commit().map_err(db_error).map_err(failed)?;
        tracing::info!(version = to, "store schema migrated");
    }
}
