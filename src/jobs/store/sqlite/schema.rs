//! The SQLite schema and the steps that bring an older file up to it.

use super::{db_error, from_json, heights_of, to_json};
use crate::jobs::ids::{TerrainId, Token, TERRAIN_PREFIX};
use crate::jobs::store::{StoreError, StoreResult};
use crate::terrain::{Terrain, TerrainInfo};
use rusqlite::{params, Connection, Transaction, TransactionBehavior};
use serde::{Deserialize, Serialize};

/// The schema this code writes (`PRAGMA user_version`).
pub const SCHEMA_VERSION: i64 = 7;

/// Takes the schema from one version to the next.
enum Step {
    Sql(&'static str),
    Code(fn(&Transaction<'_>) -> StoreResult<()>),
}

/// Step `i` takes the schema from version `i` to `i + 1`.
const MIGRATIONS: &[Step] = &[
    // 0 → 1: the first schema.
    Step::Sql(
        "CREATE TABLE sequences (name TEXT PRIMARY KEY, next INTEGER NOT NULL);
         INSERT INTO sequences VALUES ('jobs', 1), ('studies', 1), ('terrains', 1);
         CREATE TABLE jobs (
             seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, status TEXT NOT NULL,
             terrain TEXT NOT NULL, finished_at TEXT,
             record TEXT NOT NULL, result TEXT, recipe TEXT NOT NULL);
         CREATE INDEX jobs_by_status ON jobs (status, seq);
         CREATE INDEX jobs_by_finish ON jobs (finished_at) WHERE finished_at IS NOT NULL;
         CREATE TABLE studies (
             seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, status TEXT NOT NULL,
             terrain TEXT NOT NULL, finished_at TEXT,
             record TEXT NOT NULL, recipe TEXT NOT NULL);
         CREATE INDEX studies_by_status ON studies (status, seq);
         CREATE TABLE terrains (
             seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, builtin INTEGER NOT NULL,
             created_at TEXT NOT NULL, meta TEXT NOT NULL, heights BLOB);
         CREATE TABLE idempotency_keys (
             scope TEXT NOT NULL, key TEXT NOT NULL, fingerprint TEXT NOT NULL,
             resource TEXT NOT NULL, created_at TEXT NOT NULL,
             PRIMARY KEY (scope, key));
         CREATE INDEX keys_by_age ON idempotency_keys (created_at);",
    ),
    // 1 → 2: the webhook outbox (deliveries survive a restart).
    Step::Sql(
        "CREATE TABLE webhooks (
             seq INTEGER PRIMARY KEY AUTOINCREMENT, id TEXT NOT NULL UNIQUE,
             url TEXT NOT NULL, event TEXT NOT NULL, body BLOB NOT NULL,
             created_at TEXT NOT NULL);",
    ),
    // 2 → 3: attempts of runs, terrain metadata read without the heights,
    // canonical terrain references.
    Step::Code(to_version_3),
    // 3 → 4: which replica holds a pending webhook, until when (Unix ms).
    Step::Sql("ALTER TABLE webhooks ADD COLUMN held_until INTEGER;"),
    // 4 → 5: the API key that owns each job and study (NULL: made without
    // keys), for listings and quotas of one key. A terrain's owner is in
    // its `meta`.
    Step::Sql(
        "ALTER TABLE jobs ADD COLUMN owner TEXT;
         ALTER TABLE studies ADD COLUMN owner TEXT;
         CREATE INDEX jobs_by_owner ON jobs (owner, seq) WHERE owner IS NOT NULL;
         CREATE INDEX studies_by_owner ON studies (owner, seq) WHERE owner IS NOT NULL;",
    ),
    // 5 → 6: the study a job is one run of (NULL for a plan job): studies
    // fan out into jobs any replica claims.
    Step::Sql(
        "ALTER TABLE jobs ADD COLUMN study TEXT;
         CREATE INDEX jobs_by_study ON jobs (study, seq) WHERE study IS NOT NULL;",
    ),
    // 6 → 7: one table of runs (plan jobs, studies, the runs of studies),
    // each with its kind; a study's table moves to the `result` column.
    // Rows keep their ids and take new numbers in the order they were made
    // (a study's runs right after it), so listings keep their order. A
    // run's `turn` is the number of the request that made it (a study's
    // runs take their study's): claims go by turn, so the runs of a study
    // run before any later request is started. A record that is not JSON
    // is moved as it is (reading it stays an error of its own).
    Step::Sql(
        "CREATE TABLE runs (
             seq INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE, kind TEXT NOT NULL,
             status TEXT NOT NULL, terrain TEXT NOT NULL, finished_at TEXT,
             record TEXT NOT NULL, result TEXT, recipe TEXT NOT NULL,
             attempts INTEGER NOT NULL DEFAULT 0, owner TEXT, study TEXT,
             turn INTEGER NOT NULL DEFAULT 0);
         INSERT INTO runs (id, kind, status, terrain, finished_at, record, result, recipe,
                           attempts, owner, study)
             SELECT id, kind, status, terrain, finished_at, record, result, recipe,
                    attempts, owner, study
             FROM (SELECT id, CASE WHEN study IS NULL THEN 'plan' ELSE 'study_run' END AS kind,
                          status, terrain, finished_at, record, result, recipe, attempts,
                          owner, study,
                          CASE WHEN json_valid(record)
                               THEN json_extract(record, '$.created_at') END AS made,
                          study IS NOT NULL AS late, seq
                   FROM jobs
                   UNION ALL
                   SELECT id, 'study', status, terrain, finished_at,
                          CASE WHEN json_valid(record) THEN json_remove(record, '$.result')
                               ELSE record END,
                          CASE WHEN json_valid(record) THEN json_extract(record, '$.result') END,
                          recipe, attempts, owner, NULL,
                          CASE WHEN json_valid(record)
                               THEN json_extract(record, '$.created_at') END,
                          0, seq
                   FROM studies)
             ORDER BY made, late, seq;
         UPDATE runs SET turn = coalesce(
             (SELECT s.seq FROM runs AS s WHERE s.id = runs.study AND s.kind = 'study'), seq);
         INSERT OR REPLACE INTO sequences
             VALUES ('runs', (SELECT coalesce(max(seq), 0) + 1 FROM runs));
         DELETE FROM sequences WHERE name IN ('jobs', 'studies');
         DROP TABLE jobs;
         DROP TABLE studies;
         CREATE INDEX runs_by_status ON runs (status, turn, seq);
         CREATE INDEX runs_by_kind ON runs (kind, seq);
         CREATE INDEX runs_by_finish ON runs (finished_at) WHERE finished_at IS NOT NULL;
         CREATE INDEX runs_by_owner ON runs (owner, seq) WHERE owner IS NOT NULL;
         CREATE INDEX runs_by_study ON runs (study, seq) WHERE study IS NOT NULL;",
    ),
];

/// A terrain's metadata as stored beside its heights: everything a listing
/// shows, so start-up and listings never read the heights.
#[derive(Serialize, Deserialize)]
pub struct TerrainMeta {
    pub info: TerrainInfo,
    /// Its coordinate reference system, if it has one.
    #[serde(default)]
    pub geo: Option<crate::terrain::GeoFrame>,
    /// The API key that uploaded it (none in files from before owners).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub owner: Option<crate::jobs::owner::Owner>,
}

/// `meta` as versions 1 and 2 wrote it: no statistics.
#[derive(Deserialize)]
struct MetaV2 {
    name: String,
    cols: usize,
    rows: usize,
    cell_size: f64,
    origin: (f64, f64),
    filled_cells: usize,
    #[serde(default)]
    geo: Option<crate::terrain::GeoFrame>,
}

/// Brings the file at `conn` to [`SCHEMA_VERSION`], each step in one
/// transaction; refuses a file written by a newer build.
pub fn migrate(conn: &Connection) -> StoreResult<()> {
    migrate_to(conn, SCHEMA_VERSION)
}

/// Brings the file at `conn` to version `target` (tests make the files of
/// earlier builds with it).
pub fn migrate_to(conn: &Connection, target: i64) -> StoreResult<()> {
    let version: i64 = conn
        .query_row("PRAGMA user_version", [], |row| row.get(0))
        .map_err(db_error)?;
    if version > SCHEMA_VERSION {
        return Err(StoreError::permanent(format!(
            "the database has schema version {version}, newer than this build's \
             {SCHEMA_VERSION}: upgrade ridgeline or restore a backup"
        )));
    }
    let steps = MIGRATIONS.iter().enumerate().take(target as usize);
    for (from, step) in steps.skip(version as usize) {
        let to = from as i64 + 1;
        let failed = |e: StoreError| {
            StoreError::permanent(format!(
                "migrating the schema to version {to}: {}",
                e.message
            ))
        };
        // Dropped without a commit, the transaction rolls back.
        let tx = Transaction::new_unchecked(conn, TransactionBehavior::Immediate)
            .map_err(db_error)
            .map_err(failed)?;
        match step {
            Step::Sql(sql) => tx.execute_batch(sql).map_err(db_error),
            Step::Code(code) => code(&tx),
        }
        .and_then(|()| tx.pragma_update(None, "user_version", to).map_err(db_error))
        .map_err(failed)?;
        tx.commit().map_err(db_error).map_err(failed)?;
        tracing::info!(version = to, "store schema migrated");
    }
    Ok(())
}

fn to_version_3(tx: &Transaction<'_>) -> StoreResult<()> {
    // A run found running was started once and has not ended: the
    // service stopped once while it ran.
    tx.execute_batch(
        "ALTER TABLE jobs ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
         ALTER TABLE studies ADD COLUMN attempts INTEGER NOT NULL DEFAULT 0;
         UPDATE jobs SET attempts = 1 WHERE status = 'running';
         UPDATE studies SET attempts = 1 WHERE status = 'running';
         ALTER TABLE terrains ADD COLUMN bytes INTEGER NOT NULL DEFAULT 0;",
    )
    .map_err(db_error)?;
    add_terrain_statistics(tx)?;
    for table in ["jobs", "studies"] {
        canonical_terrain_references(tx, table)?;
    }
    Ok(())
}

/// Rewrites every uploaded terrain's metadata with its statistics and
/// size, reading one terrain's heights at a time.
fn add_terrain_statistics(tx: &Transaction<'_>) -> StoreResult<()> {
    let seqs: Vec<i64> = {
        let mut stmt = tx
            .prepare("SELECT seq FROM terrains WHERE builtin = 0 ORDER BY seq")
            .map_err(db_error)?;
        let rows = stmt.query_map([], |row| row.get(0)).map_err(db_error)?;
        rows.collect::<Result<_, _>>().map_err(db_error)?
    };
    for seq in seqs {
        let (meta, heights): (String, Option<Vec<u8>>) = tx
            .query_row(
                "SELECT meta, heights FROM terrains WHERE seq = ?1",
                [seq],
                |row| Ok((row.get(0)?, row.get(1)?)),
            )
            .map_err(db_error)?;
        let old: MetaV2 = from_json("a terrain", &meta)?;
        let heights = heights.unwrap_or_default();
        let bytes = heights.len() as i64;
        let grid = Terrain::new(
            old.name,
            old.cols,
            old.rows,
            old.cell_size,
            old.origin,
            heights_of(&heights),
        )
        .map_err(|e| StoreError::permanent(format!("terrain-{seq} in the store: {e}")))?
        .with_filled_cells(old.filled_cells);
        let meta = TerrainMeta {
            info: grid.info(),
            geo: old.geo,
            owner: None,
        };
        tx.execute(
            "UPDATE terrains SET meta = ?2, bytes = ?3 WHERE seq = ?1",
            params![seq, to_json(&meta)?, bytes],
        )
        .map_err(db_error)?;
    }
    Ok(())
}

/// `terrain-03` (or `terrain-+3`) as the terrain it stood for, `terrain-3`:
/// earlier builds accepted such aliases in scenarios.
fn canonical(reference: &str) -> Option<String> {
    if reference.parse::<TerrainId>().is_ok() {
        return None;
    }
    let n: u64 = reference.strip_prefix(TERRAIN_PREFIX)?.parse().ok()?;
    Some(TerrainId::User(Token::Serial(n)).to_string())
}

/// Writes every alias among `table`'s terrain references in its one
/// spelling (column, record and recipe), so the "in use" check sees it.
fn canonical_terrain_references(tx: &Transaction<'_>, table: &str) -> StoreResult<()> {
    let aliases: Vec<(i64, String)> = {
        let mut stmt = tx
            .prepare(&format!("SELECT seq, terrain FROM {table}"))
            .map_err(db_error)?;
        let rows = stmt
            .query_map([], |row| Ok((row.get(0)?, row.get::<_, String>(1)?)))
            .map_err(db_error)?;
        let mut aliases = Vec::new();
        for row in rows {
            let (seq, terrain) = row.map_err(db_error)?;
            if let Some(id) = canonical(&terrain) {
                aliases.push((seq, id));
            }
        }
        aliases
    };
    for (seq, id) in aliases {
        tx.execute(
            &format!(
                "UPDATE {table} SET terrain = ?2, record = json_set(record, '$.terrain', ?2),
                 recipe = json_set(recipe, '$.scenario.terrain', ?2) WHERE seq = ?1"
            ),
            params![seq, id],
        )
        .map_err(db_error)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::canonical;

    #[test]
    fn aliases_of_uploaded_terrains_become_their_one_spelling() {
        assert_eq!(canonical("terrain-03").as_deref(), Some("terrain-3"));
        assert_eq!(canonical("terrain-+3").as_deref(), Some("terrain-3"));
        assert_eq!(canonical("terrain-3"), None);
        assert_eq!(canonical("builtin:paper"), None);
        assert_eq!(canonical("terrain-x"), None);
    }
}
