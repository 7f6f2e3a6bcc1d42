//! Whose a record is, and who is asking.
//!
//! Every job, study and uploaded terrain records the id of the API key that
//! made it (never the key). A key sees only what it made: anything else is
//! "not found", exactly as an id that does not exist, so a key cannot even
//! learn that another key's records exist. An admin key sees everything.
//! Without keys (authentication off) every request is [`Caller::Open`],
//! records have no owner and everyone sees everything.

use serde::{Deserialize, Serialize};
use std::fmt;
use utoipa::ToSchema;

/// An API key's id: `key-` and 16 hex digits (the first 64 bits of the
/// key's SHA-256, so an operator can compute it with `sha256sum`).
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(transparent)]
#[schema(value_type = String, example = "key-3f9a2c1b7e4d5a60")]
pub struct Owner(String);

impl Owner {
    /// The owner whose id is `id` (as the authentication layer computed it).
    pub fn new(id: impl Into<String>) -> Owner {
        Owner(id.into())
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl fmt::Display for Owner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

/// Who sent a request.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Caller {
    /// Authentication is off, or the service itself asks (metrics): no
    /// owner, sees everything.
    Open,
    /// An admin key: sees everything; what it makes is its own.
    Admin(Owner),
    /// An ordinary key: sees only what it made.
    Key(Owner),
}

impl Caller {
    /// The owner stamped on what this caller makes.
    pub fn owner(&self) -> Option<&Owner> {
        match self {
            Caller::Open => None,
            Caller::Admin(owner) | Caller::Key(owner) => Some(owner),
        }
    }

    /// The one owner whose records this caller sees; `None` for all.
    pub fn scope(&self) -> Option<&Owner> {
        match self {
            Caller::Key(owner) => Some(owner),
            Caller::Open | Caller::Admin(_) => None,
        }
    }

    /// Whether this caller may see a record owned by `owner`.
    pub fn sees(&self, owner: Option<&Owner>) -> bool {
        self.scope().is_none_or(|me| owner == Some(me))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_key_sees_its_own_records_only_and_admins_and_open_see_all() {
        let a = Owner::new("key-a");
        let b = Owner::new("key-b");
        let key_a = Caller::Key(a.clone());
        assert!(key_a.sees(Some(&a)));
        assert!(!key_a.sees(Some(&b)));
        assert!(!key_a.sees(None), "records from before keys are nobody's");
        for all in [Caller::Open, Caller::Admin(b.clone())] {
            assert!(all.sees(Some(&a)) && all.sees(None));
        }
        assert_eq!(Caller::Admin(b.clone()).owner(), Some(&b));
        assert_eq!(Caller::Open.owner(), None);
    }
}
