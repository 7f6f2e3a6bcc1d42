//! How the persistent stores write records: JSON text for jobs, studies
//! and recipes (new fields round-trip without schema changes), little-endian
//! `f32` bytes for terrain heights, and the columns derived from a run.

use super::{StoreError, StoreResult};
use crate::jobs::model::{JobStatus, RunInfo};
use serde::{de::DeserializeOwned, Serialize};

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
