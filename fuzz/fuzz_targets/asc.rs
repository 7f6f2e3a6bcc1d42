//! Any bytes as an ESRI ASCII grid (through the same entry point as an
//! upload, UTF-8 check included).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::{read_dem, DemFormat, DemSource};
use ridgeline_fuzz::{within_bounds, LIMITS};

fuzz_target!(|data: &[u8]| {
    let source = DemSource {
        name: "fuzz",
        ..DemSource::default()
    };
    if let Ok((terrain, _crs)) = read_dem(data, DemFormat::Asc, &source, &LIMITS) {
        assert!(within_bounds(&terrain));
    }
});
