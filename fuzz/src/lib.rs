//! What the DEM fuzz targets share: their read limits and the invariant
//! every terrain they read must satisfy.

use ridgeline::terrain::{bounds, ReadLimits, Terrain};

/// Small enough that one input cannot take seconds or gigabytes, large
/// enough for a 3″ SRTM tile (1201² cells, 2.9 MB).
pub const LIMITS: ReadLimits = ReadLimits {
    max_cells: 4_000_000,
    max_bytes: 32 << 20,
};

/// Every bound of `ridgeline::terrain::bounds` holds for `t`.
pub fn within_bounds(t: &Terrain) -> bool {
    let (s, e) = (t.stats(), t.extent());
    bounds::HEIGHTS.contains(&s.min)
        && bounds::HEIGHTS.contains(&s.max)
        && bounds::CELL_SIZES.contains(&t.cell_size())
        && e.width() <= bounds::MAX_EXTENT
        && e.height() <= bounds::MAX_EXTENT
        && [e.x_min, e.x_max, e.y_min, e.y_max]
            .iter()
            .all(|v| v.abs() <= bounds::MAX_COORDINATE)
}
