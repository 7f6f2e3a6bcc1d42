//! How the persistent stores write records: JSON text for runs and
//! recipes (new fields round-trip without schema changes), a run's result
//! in a column of its own (listings never read it), little-endian `f32`
//! bytes for terrain heights, and the columns derived from a run.

use super::{JobRecipe, Recipe, StoreError, StoreResult, StudyRecipe};
use crate::jobs::model::{Job, JobStatus, RunInfo, Study};
use crate::jobs::run::{Run, RunKind};
use crate::planning::{PlanResult, StudyReport};
use serde::{de::DeserializeOwned, Serialize};

/// A run's `record` (without its result) and `result` columns.
pub fn run_columns(run: &Run) -> StoreResult<(String, Option<String>)> {
    match run {
        Run::Job(job) => Ok((
            to_json(&job.summary())?,
            job.result.as_ref().map(to_json).transpose()?,
        )),
        Run::Study(study) => Ok((
            to_json(&study.summary())?,
            study.result.as_ref().map(to_json).transpose()?,
        )),
    }
}

/// A run of the `kind` column's kind from its `record` and `result`.
pub fn run_of(kind: &str, record: &str, result: Option<&str>) -> StoreResult<Run> {
    if kind == RunKind::Study.as_str() {
        let mut study: Study = from_json("a study", record)?;
        if let Some(result) = result {
            study.result = Some(from_json::<StudyReport>("a study's table", result)?);
        }
        Ok(Run::Study(study))
    } else {
        let mut job: Job = from_json("a job", record)?;
        if let Some(result) = result {
            job.result = Some(from_json::<PlanResult>("a job's result", result)?);
        }
        Ok(Run::Job(job))
    }
}

pub fn recipe_column(recipe: &Recipe) -> StoreResult<String> {
    match recipe {
        Recipe::Job(recipe) => to_json(recipe),
        Recipe::Study(recipe) => to_json(recipe),
    }
}

/// The recipe of a run of the `kind` column's kind.
pub fn recipe_of(kind: &str, text: &str) -> StoreResult<Recipe> {
    if kind == RunKind::Study.as_str() {
        from_json::<StudyRecipe>("a study's recipe", text).map(Recipe::Study)
    } else {
        from_json::<JobRecipe>("a job's recipe", text).map(Recipe::Job)
    }
}

pub fn to_json<T: Serialize>(value: &T) -> StoreResult<String> {
    serde_json::to_string(value)
        .map_err(|e| StoreError::permanent(format!("cannot encode a record: {e}")))
}

pub fn from_json<T: DeserializeOwned>(what: &str, text: &str) -> StoreResult<T> {
    serde_json::from_str(text)
        .map_err(|e| StoreError::permanent(format!("cannot read {what} from the store: {e}")))
}

/// An id column read back.
pub fn parse_id<T: std::str::FromStr>(what: &str, text: &str) -> StoreResult<T> {
    text.parse().map_err(|_| {
        StoreError::permanent(format!("cannot read {what} id {text:?} from the store"))
    })
}

/// `finished_at` column of a run: set exactly when it has finished.
pub fn finished_at(run: &RunInfo) -> Option<String> {
    run.ended_at().map(|at| at.to_string())
}

pub fn status_name(status: JobStatus) -> &'static str {
    status.as_str()
}

/// A sequence number as a signed 64-bit column (ids beyond i64 are never
/// made, so such a number matches no row).
pub fn seq_param(seq: u64) -> i64 {
    i64::try_from(seq).unwrap_or(-1)
}

pub fn heights_blob(heights: &[f32]) -> Vec<u8> {
    heights.iter().flat_map(|h| h.to_le_bytes()).collect()
}

pub fn heights_of(blob: &[u8]) -> Vec<f32> {
    blob.chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}
