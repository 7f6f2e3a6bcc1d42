//! Any bytes as a GeoTIFF: an error or a terrain within the bounds, never a
//! panic, a hang or an allocation past the limits; a terrain read then goes
//! through the geo-referencing rule with the file's own CRS, as an upload does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::{read_geotiff, ReadLimits};

/// What every terrain satisfies (`ridgeline::terrain::bounds`).
fn within_bounds(t: &ridgeline::terrain::Terrain) -> bool {
    use ridgeline::terrain::bounds;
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

fuzz_target!(|data: &[u8]| {
    let limits = ReadLimits {
        max_cells: 1 << 20,
        max_bytes: 1 << 22,
    };
    if let Ok((terrain, crs)) = read_geotiff(data, "fuzz", &limits) {
        assert!(within_bounds(&terrain));
        if let Ok(geo) = ridgeline::geo::georeference(terrain, &crs, limits.max_cells) {
            assert!(geo.terrain.extent().x_max.is_finite());
        }
    }
});
