//! Where the PostgreSQL store lives: a connection string, parsed once at
//! the edge. It may carry a password, so it has no `Display` and its
//! `Debug` shows where it points with the password replaced by `***`.

use postgres::config::Host;
use std::fmt;
use std::str::FromStr;

/// A PostgreSQL connection string: a URL
/// (`postgres://user:password@host:5432/db`) or libpq's `key=value` form.
/// (Boxed: the driver's settings are large, the serve settings hold them.)
#[derive(Clone)]
pub struct DatabaseUrl(Box<postgres::Config>);

/// Not a connection string the driver understands.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("not a PostgreSQL connection string ({0})")]
pub struct BadDatabaseUrl(String);

impl FromStr for DatabaseUrl {
    type Err = BadDatabaseUrl;

    fn from_str(text: &str) -> Result<Self, BadDatabaseUrl> {
        // The driver's message names the part it rejects, never the password.
        text.parse::<postgres::Config>()
            .map(|config| DatabaseUrl(Box::new(config)))
            .map_err(|e| BadDatabaseUrl(super::error::describe(&e)))
    }
}

impl From<postgres::Config> for DatabaseUrl {
    fn from(config: postgres::Config) -> Self {
        DatabaseUrl(Box::new(config))
    }
}

impl DatabaseUrl {
    /// The driver's settings (what connects).
    pub fn config(&self) -> &postgres::Config {
        &self.0
    }

    /// `postgres://user:***@host:port/db`: safe for logs and errors.
    pub fn redacted(&self) -> String {
        let c = &self.0;
        let mut out = String::from("postgres://");
        if let Some(user) = c.get_user() {
            out.push_str(user);
        }
        if c.get_password().is_some() {
            out.push_str(":***");
        }
        if c.get_user().is_some() || c.get_password().is_some() {
            out.push('@');
        }
        let ports = c.get_ports();
        let hosts: Vec<String> = c
            .get_hosts()
            .iter()
            .enumerate()
            .map(|(i, host)| {
                let name = match host {
                    Host::Tcp(name) => name.clone(),
                    Host::Unix(path) => path.display().to_string(),
                };
                // One port for all hosts, or one each.
                match ports.get(i).or(ports.first()) {
                    Some(port) => format!("{name}:{port}"),
                    None => name,
                }
            })
            .collect();
        out.push_str(&hosts.join(","));
        out.push('/');
        if let Some(db) = c.get_dbname() {
            out.push_str(db);
        }
        out
    }
}

impl fmt::Debug for DatabaseUrl {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.redacted())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_password_never_shows() {
        for text in [
            "postgres://ridge:s3cret-pw@db.internal:6432/plans",
            "host=db.internal port=6432 user=ridge password=s3cret-pw dbname=plans",
            "postgresql://ridge@db.internal:6432/plans?password=s3cret-pw",
        ] {
            let url: DatabaseUrl = text.parse().expect("parses");
            let shown = format!("{url:?}");
            assert!(!shown.contains("s3cret"), "{shown}");
            assert_eq!(shown, "\"postgres://ridge:***@db.internal:6432/plans\"");
            assert_eq!(url.config().get_password(), Some(&b"s3cret-pw"[..]));
        }
        let plain: DatabaseUrl = "postgres://postgres@127.0.0.1:5432/test"
            .parse()
            .expect("url");
        assert_eq!(plain.redacted(), "postgres://postgres@127.0.0.1:5432/test");
        let e = "postgres://ridge:s3cret@host:notaport/db"
            .parse::<DatabaseUrl>()
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.starts_with("not a PostgreSQL connection string"), "{e}");
        assert!(!e.contains("s3cret"), "{e}");
    }
}
