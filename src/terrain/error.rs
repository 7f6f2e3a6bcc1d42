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

    /// One value of a grid or a spec is invalid or outside its bounds
    /// ([`super::bounds`]); `field` is its name (`cols`, `rows`,
    /// `heights`, `cell_size`, `origin`, `width`, `height`, `max_height`,
    /// `peaks`).
    #[error("{field}: {message}")]
    Field {
        field: &'static str,
        message: String,
    },

    /// A height is outside the physical range ([`super::bounds::HEIGHTS`]).
    #[error(
        "the height at {cell} is {} m, outside the physical range {} to {} m",
        super::bounds::show(*.value),
        super::bounds::HEIGHTS.start(),
        super::bounds::HEIGHTS.end()
    )]
    HeightOutOfRange { cell: Cell, value: f64 },
}

/// Where a cell is, for messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cell {
    /// In the grid's own order: 0-based, row 0 the southernmost.
    Grid { column: usize, row: usize },
    /// As the file stores it: 1-based, row 1 the first row of the file.
    File { row: usize, column: usize },
}

impl std::fmt::Display for Cell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Cell::Grid { column, row } => write!(
                f,
                "column {column}, row {row} of the grid (0-based, row 0 the southernmost)"
            ),
            Cell::File { row, column } => write!(f, "file row {row}, column {column}"),
        }
    }
}

impl TerrainError {
    /// Names a grid cell as the file stores it: a reader whose file rows
    /// (columns) run the other way from the grid's says so.
    pub fn in_file(self, cols: usize, rows: usize, flip_rows: bool, flip_cols: bool) -> Self {
        match self {
            TerrainError::HeightOutOfRange {
                cell: Cell::Grid { column, row },
                value,
            } => TerrainError::HeightOutOfRange {
                cell: Cell::File {
                    row: 1 + if flip_rows {
                        rows.saturating_sub(row + 1)
                    } else {
                        row
                    },
                    column: 1 + if flip_cols {
                        cols.saturating_sub(column + 1)
                    } else {
                        column
                    },
                },
                value,
            },
            other => other,
        }
    }

    /// True when the error is a size limit (cells or bytes), which an
    /// HTTP layer usually answers with 413 rather than 400/422.
    pub fn is_limit(&self) -> bool {
        matches!(
            self,
            TerrainError::TooManyCells { .. } | TerrainError::TooManyBytes { .. }
        )
    }
}
