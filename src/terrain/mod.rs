//! Terrain: digital elevation models as regular grids of f32 heights.
//!
//! - [`Terrain`] (`grid`): the grid, bilinear [`Terrain::height_at`] (the hot
//!   path of path evaluation), statistics, extent.
//! - [`read_asc`] / [`parse_asc`] (`asc`): ESRI ASCII grids, with size limits
//!   ([`ReadLimits`]) and NODATA filling ([`fill_nodata`]).
//! - [`read_geotiff`] (`geotiff`): single-band GeoTIFF rasters, and
//!   [`read_hgt`] (`hgt`): SRTM `.hgt` tiles (WGS 84 degrees), both also
//!   returning the file's CRS as a [`GeoReference`] (`crs`, which also parses
//!   `.prj` WKT: [`GeoReference::from_wkt`]).
//! - [`bounds`]: the physical and numeric ranges every grid is checked
//!   against (heights −12,000..9,000 m, cell sizes, extents, coordinates).
//! - `synthetic`: deterministic presets ([`paper`], [`builtin`]) and
//!   generators ([`hills`], [`plane`], [`flat`]).
//!
//! Conventions: node-registered samples, square cells, row 0 is the
//! southernmost row, y grows northwards with the row index.

mod asc;
mod blocks;
pub mod bounds;
mod builtin;
mod crs;
mod dem;
mod error;
mod fill;
mod geo_frame;
mod geotiff;
mod grid;
mod hgt;
mod synthetic;

pub use asc::{parse_asc, read_asc, ReadLimits};
pub use builtin::{builtin, data_dir, real_dem, spso_christmas, BUILTIN_NAMES};
pub use crs::{CrsKind, Ellipsoid, GeoReference, LinearUnit};
pub use dem::{read_dem, DemFormat, DemSource};
pub use error::{Cell, TerrainError};
pub use fill::fill_nodata;
pub use geo_frame::{GeoFrame, HEIGHT_REFERENCE};
pub use geotiff::read_geotiff;
pub use grid::{Extent, HeightStats, Terrain, TerrainInfo, MAX_CELLS_HARD};
pub use hgt::read_hgt;
pub use synthetic::{flat, hills, paper, plane, HillsSpec};
