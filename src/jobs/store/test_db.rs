//! A fresh PostgreSQL database for one test, dropped with it.
//!
//! The tests connect to the server named by `RIDGELINE_TEST_DATABASE_URL`
//! (default [`DEFAULT_ADMIN_URL`]) as a role that may create databases,
//! and make one database per test, so tests run in parallel on one server
//! and leave nothing behind. An unreachable server fails the test, saying
//! how to provide one: a skipped test could not fail.

use super::postgres::error::db_error;
use super::postgres::off_runtime::off_runtime;
use super::postgres::{DatabaseUrl, PgOptions, PgStore};
use super::StoreResult;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

pub const DEFAULT_ADMIN_URL: &str = "postgres://postgres@127.0.0.1:5432/test";

fn admin_url() -> DatabaseUrl {
    let text = std::env::var("RIDGELINE_TEST_DATABASE_URL")
        .unwrap_or_else(|_| DEFAULT_ADMIN_URL.to_string());
    text.parse()
        .unwrap_or_else(|e| panic!("RIDGELINE_TEST_DATABASE_URL: {e}"))
}

/// Runs `work` on a connection of its own to `url` (off any runtime,
/// where the client is also dropped).
fn with_client<T: Send>(
    url: &DatabaseUrl,
    work: impl FnOnce(&mut postgres::Client) -> Result<T, postgres::Error> + Send,
) -> StoreResult<T> {
    off_runtime(|| {
        let mut config = url.config().clone();
        config.connect_timeout(Duration::from_secs(5));
        let mut client = config.connect(postgres::NoTls).map_err(db_error)?;
        work(&mut client).map_err(db_error)
    })
}

/// Runs `sql` (statements outside a transaction) on the database at `url`.
fn run_sql(url: &DatabaseUrl, sql: &str) -> StoreResult<()> {
    with_client(url, |client| client.batch_execute(sql))
}

/// A database of its own, dropped (with its connections) on drop.
pub struct TestDatabase {
    admin: DatabaseUrl,
    name: String,
    url: DatabaseUrl,
}

impl TestDatabase {
    pub fn new() -> TestDatabase {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let admin = admin_url();
        let name = format!(
            "ridgeline_t_{}_{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        );
        // Left over from an earlier run of a process with the same pid.
        let created = run_sql(
            &admin,
            &format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)"),
        )
        .and_then(|()| run_sql(&admin, &format!("CREATE DATABASE {name}")));
        if let Err(e) = created {
            panic!(
                "the PostgreSQL store tests need a server: cannot create a database through \
                 {admin:?} ({e}). Start PostgreSQL on 127.0.0.1:5432 with trust authentication \
                 for role postgres (what .ci/run sets up), or set RIDGELINE_TEST_DATABASE_URL \
                 to a URL whose role may CREATE DATABASE, e.g. \
                 postgres://user:password@host:5432/postgres"
            );
        }
        let mut config = admin.config().clone();
        config.dbname(&name);
        TestDatabase {
            admin,
            name,
            url: DatabaseUrl::from(config),
        }
    }

    pub fn url(&self) -> &DatabaseUrl {
        &self.url
    }

    /// A store on this database (a small pool: tests run side by side).
    pub fn open(&self) -> PgStore {
        PgStore::open(&self.url, &Self::options()).expect("open the PostgreSQL store")
    }

    pub fn options() -> PgOptions {
        PgOptions {
            pool_size: 4,
            ..PgOptions::default()
        }
    }

    /// Runs `sql` on this database directly (to tamper with it).
    pub fn execute(&self, sql: &str) {
        run_sql(&self.url, sql).unwrap_or_else(|e| panic!("{sql}: {e}"));
    }

    /// Brings this database to schema `version` only: what an earlier
    /// build made.
    pub fn migrate_to(&self, version: i64) {
        off_runtime(|| {
            let mut config = self.url.config().clone();
            config.connect_timeout(Duration::from_secs(5));
            let mut client = config.connect(postgres::NoTls).map_err(db_error)?;
            super::postgres::schema::migrate_to(&mut client, version)
        })
        .unwrap_or_else(|e| panic!("migrating to version {version}: {e}"));
    }

    /// Runs one statement with `params` on this database.
    pub fn execute_with(&self, sql: &str, params: &[&(dyn postgres::types::ToSql + Sync)]) {
        with_client(&self.url, |client| client.execute(sql, params))
            .unwrap_or_else(|e| panic!("{sql}: {e}"));
    }

    /// The one number `sql` selects on this database.
    pub fn scalar(&self, sql: &str) -> i64 {
        with_client(&self.url, |client| client.query_one(sql, &[])?.try_get(0))
            .unwrap_or_else(|e| panic!("{sql}: {e}"))
    }
}

impl Drop for TestDatabase {
    fn drop(&mut self) {
        let _ = run_sql(
            &self.admin,
            &format!("DROP DATABASE IF EXISTS {} WITH (FORCE)", self.name),
        );
    }
}
