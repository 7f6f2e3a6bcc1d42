//! Any bytes as a GeoTIFF: an error or a terrain within the bounds, never a
//! panic, a hang or an allocation past the limits; a terrain read then goes
//! through the geo-referencing rule with the file's own CRS, as an upload does.
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::read_geotiff;
use ridgeline_fuzz::{within_bounds, LIMITS};

fuzz_target!(|data: &[u8]| {
    if let Ok((terrain, crs)) = read_geotiff(data, "fuzz", &LIMITS) {
        assert!(within_bounds(&terrain));
        if let Ok(geo) = ridgeline::geo::georeference(terrain, &crs, LIMITS.max_cells) {
            assert!(geo.terrain.extent().x_max.is_finite());
        }
    }
});
