//! A fresh PostgreSQL database for one test, dropped with it: made on the
//! server `RIDGELINE_TEST_DATABASE_URL` names (default
//! `postgres://postgres@127.0.0.1:5432/test`, a role that may create
//! databases). An unreachable server fails the test, saying how to
//! provide one.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

const DEFAULT_ADMIN_URL: &str = "postgres://postgres@127.0.0.1:5432/test";

/// `url` (a URL or `key=value` pairs) naming database `name` instead.
fn with_dbname(url: &str, name: &str) -> String {
    let Some(scheme_end) = url.find("://") else {
        // key=value: a later key wins.
        return format!("{url} dbname={name}");
    };
    let rest = &url[scheme_end + 3..];
    let authority_end = rest.find(['/', '?']).unwrap_or(rest.len());
    let (authority, tail) = rest.split_at(authority_end);
    let query = tail.find('?').map_or("", |q| &tail[q..]);
    format!("{}{authority}/{name}{query}", &url[..scheme_end + 3])
}

/// Runs `sql` (one statement) on the database at `url`, on a thread of its
/// own: the synchronous client must not run inside the tests' runtime.
fn execute(url: &str, sql: &str) -> Result<(), String> {
    let (url, sql) = (url.to_string(), sql.to_string());
    std::thread::spawn(move || {
        let mut config: postgres::Config = url.parse().map_err(|e| format!("{e}"))?;
        config.connect_timeout(Duration::from_secs(5));
        let mut client = config.connect(postgres::NoTls).map_err(|e| {
            format!(
                "{e}: {}",
                std::error::Error::source(&e).map_or(String::new(), |s| s.to_string())
            )
        })?;
        client
            .batch_execute(&sql)
            .map_err(|e| match e.as_db_error() {
                Some(db) => db.message().to_string(),
                None => e.to_string(),
            })
    })
    .join()
    .unwrap_or_else(|_| Err("the database thread panicked".into()))
}

/// A database of its own, dropped (with its connections) on drop.
pub struct TestDatabase {
    admin: String,
    name: String,
    url: String,
}

impl TestDatabase {
    pub fn new() -> TestDatabase {
        static COUNT: AtomicUsize = AtomicUsize::new(0);
        let admin = std::env::var("RIDGELINE_TEST_DATABASE_URL")
            .unwrap_or_else(|_| DEFAULT_ADMIN_URL.to_string());
        let name = format!(
            "ridgeline_it_{}_{}",
            std::process::id(),
            COUNT.fetch_add(1, Ordering::Relaxed)
        );
        let created = execute(
            &admin,
            &format!("DROP DATABASE IF EXISTS {name} WITH (FORCE)"),
        )
        .and_then(|()| execute(&admin, &format!("CREATE DATABASE {name}")));
        if let Err(e) = created {
            panic!(
                "the PostgreSQL tests need a server: cannot create a database through \
                 RIDGELINE_TEST_DATABASE_URL (or {DEFAULT_ADMIN_URL}): {e}. Start PostgreSQL on \
                 127.0.0.1:5432 with trust authentication for role postgres (what .ci/run sets \
                 up), or point RIDGELINE_TEST_DATABASE_URL at a server where its role may \
                 CREATE DATABASE"
            );
        }
        let url = with_dbname(&admin, &name);
        TestDatabase { admin, name, url }
    }

    /// What `--database-url` takes.
    pub fn url(&self) -> &str {
        &self.url
    }
}

impl Drop for TestDatabase {
    fn drop(&mut self) {
        let _ = execute(
            &self.admin,
            &format!("DROP DATABASE IF EXISTS {} WITH (FORCE)", self.name),
        );
    }
}

#[test]
fn a_database_name_replaces_the_one_in_the_url() {
    assert_eq!(
        with_dbname("postgres://u:p@h:5432/test", "x"),
        "postgres://u:p@h:5432/x"
    );
    assert_eq!(
        with_dbname("postgres://u@h:5432/test?sslmode=disable", "x"),
        "postgres://u@h:5432/x?sslmode=disable"
    );
    assert_eq!(with_dbname("postgresql://h", "x"), "postgresql://h/x");
    assert_eq!(
        with_dbname("host=h user=u dbname=test", "x"),
        "host=h user=u dbname=test dbname=x"
    );
}
