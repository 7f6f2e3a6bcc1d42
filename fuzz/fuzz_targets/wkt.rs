//! Any text as a `.prj` / WKT coordinate reference system, then the
//! geo-referencing rule on a small grid in that system (projection set-up,
//! UTM resampling of geographic grids, the WGS 84 bounding box).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::{flat, CrsKind, GeoReference, Terrain};

/// 11 × 11 samples where a grid in `kind` would sit: degrees near 6°E
/// 45°N, or metres near a UTM false easting.
fn grid(kind: CrsKind) -> Option<Terrain> {
    let (cell, origin) = match kind {
        CrsKind::Geographic => (0.001, (6.0, 45.0)),
        _ => (10.0, (500_000.0, 5_000_000.0)),
    };
    let t = flat(11, 11, cell, 100.0).ok()?;
    Terrain::new("fuzz", 11, 11, cell, origin, t.heights().to_vec()).ok()
}

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(crs) = GeoReference::from_wkt(text) else {
        return;
    };
    let _ = crs.implied_epsg();
    let _ = crs.proj_string();
    if let Some(grid) = grid(crs.kind) {
        if let Ok(geo) = ridgeline::geo::georeference(grid, &crs, 10_000) {
            assert!(geo.terrain.extent().x_max.is_finite());
        }
    }
});
