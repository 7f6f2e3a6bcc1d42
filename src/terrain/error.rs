//! Errors of the terrain module.

/// Everything that can go wrong while building or reading a terrain.
///
/// Messages name what is wrong and, for limits, the limit itself, so they can
/// be passed to API clients as they are.
#[derive(Debug, thiserror::Error)]
pub enum TerrainError {
    /// The underlying reader failed.
    #[error("failed to read the DEM: {0}")]
    Io(#[from] std::io::Error),

    /// The ESRI ASCII grid header is malformed (missing, duplicate or unknown
    /// key, bad value, ...).
    #[error("invalid ASCII grid header (line {line}): {message}")]
    Header {
        /// 1-based line of the input the problem was found on.
        line: usize,
        /// What is wrong.
        message: String,
    },

    /// The data section of a DEM file is malformed (non-numeric or non-finite
    /// value, too few or too many values, ...).
    #[error("invalid grid data (line {line}): {message}")]
    Data {
        /// 1-based line of the input the problem was found on.
        line: usize,
        /// What is wrong, including the value index where it applies.
        message: String,
    },

    /// The grid has more cells than allowed (checked before allocating).
    #[error("grid has {cells} cells, more than the limit of {limit}")]
    TooManyCells {
        /// Cells the input asks for (`cols * rows`; u128 so it cannot overflow).
        cells: u128,
        /// The limit in force.
        limit: usize,
    },

    /// The input is longer than allowed; reading stopped at the limit.
    #[error("input is larger than the limit of {limit} bytes")]
    TooManyBytes {
        /// The limit in force.
        limit: usize,
    },

    /// Every cell of the grid is NODATA, so there is no ground to fill from.
    #[error("the grid has no valid cell: all {cells} cells are NODATA")]
    NoValidCells {
        /// Number of cells of the grid.
        cells: usize,
    },

    /// The grid itself is invalid (dimensions, cell size, origin, heights).
    #[error("invalid grid: {0}")]
    InvalidGrid(String),

    /// A binary DEM file (GeoTIFF, SRTM `.hgt`) is malformed, truncated or
    /// inconsistent.
    #[error("invalid {format} file: {message}")]
    Format {
        /// The file format ("GeoTIFF", "SRTM .hgt").
        format: &'static str,
        /// What is wrong.
        message: String,
    },

    /// A well-formed DEM file uses a feature the readers do not support
    /// (several bands, rotated grid, non-square pixels, ...).
    #[error("unsupported {format} file: {message}")]
    Unsupported {
        /// The file format ("GeoTIFF", "SRTM .hgt").
        format: &'static str,
        /// What is not supported.
        message: String,
    },

    /// A coordinate reference system description (WKT) cannot be parsed.
    #[error("invalid coordinate reference system: {0}")]
    Crs(String),

    /// A synthetic terrain specification is invalid or too expensive.
    #[error("invalid synthetic terrain spec: {0}")]
    InvalidSpec(String),
}

impl TerrainError {
    /// True when the error is a size limit (cells or bytes), which an
    /// HTTP layer usually answers with 413 rather than 400/422.
    pub fn is_limit(&self) -> bool {
        matches!(
            self,
            TerrainError::TooManyCells { .. } | TerrainError::TooManyBytes { .. }
        )
    }
}
