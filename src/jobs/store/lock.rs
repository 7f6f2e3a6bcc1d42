//! One server per SQLite file: an exclusive lock on `DB.lock` beside the
//! database, held for as long as the store is open.
//!
//! SQLite's own locks only serialise single writes, so two servers on one
//! file would both take and run jobs. `PRAGMA locking_mode=EXCLUSIVE` would
//! also lock out the store's own reader connection, so the lock is a plain
//! `flock` (std's `File::try_lock`) on a separate file: the kernel releases
//! it when the process ends, however it ends, so a killed server never
//! leaves a stale lock behind. The holder writes its pid into the file so
//! the second server can say who holds it.

use super::{StoreError, StoreResult};
use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock on a database file; released when dropped.
#[derive(Debug)]
pub struct WriterLock {
    _file: File,
}

/// `DB.lock` beside `db`.
pub fn lock_path(db: &Path) -> PathBuf {
    let mut name = db.file_name().unwrap_or_default().to_os_string();
    name.push(".lock");
    db.with_file_name(name)
}

impl WriterLock {
    /// Takes the lock of `db` or says which process holds it.
    pub fn acquire(db: &Path) -> StoreResult<WriterLock> {
        let path = lock_path(db);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| StoreError::permanent(format!("cannot open {}: {e}", path.display())))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let who = if holder.is_empty() {
                    String::new()
                } else {
                    format!(" (pid {holder})")
                };
                return Err(StoreError::permanent(format!(
                    "another ridgeline server{who} holds {}, so it is using {} already: \
                     run one server per SQLite file (stop the other, or give this one its own --database)",
                    path.display(),
                    db.display()
                )));
            }
            Err(TryLockError::Error(e)) => {
                return Err(StoreError::permanent(format!(
                    "cannot lock {}: {e}",
                    path.display()
                )))
            }
        }
        // Who holds it, for the message above; the lock works without it.
        let _ = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| writeln!(file, "{}", std::process::id()));
        Ok(WriterLock { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_the_same_database_is_refused_until_the_first_is_dropped() {
        let dir = std::env::temp_dir().join(format!("ridgeline-lock-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let db = dir.join("r.db");
        assert_eq!(lock_path(&db), dir.join("r.db.lock"));
        let first = WriterLock::acquire(&db).expect("first");
        let e = WriterLock::acquire(&db).expect_err("second");
        let pid = std::process::id().to_string();
        assert!(e.message.contains(&format!("(pid {pid})")), "{e}");
        assert!(
            e.message.contains("r.db.lock") && e.message.contains("one server per SQLite file"),
            "{e}"
        );
        drop(first);
        WriterLock::acquire(&db).expect("free again");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
