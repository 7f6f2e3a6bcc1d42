//! Any bytes as an ESRI ASCII grid (through the same entry point as an
//! upload, UTF-8 check included).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::{read_dem, DemFormat, DemSource, ReadLimits};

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
    let source = DemSource {
        name: "fuzz",
        ..DemSource::default()
    };
    if let Ok((terrain, _crs)) = read_dem(data, DemFormat::Asc, &source, &limits) {
        assert!(within_bounds(&terrain));
    }
});
