//! SRTM tiles. A tile has exactly 1201² or 3601² samples, far more than a
//! fuzz input, so the input is the head of a 3″ tile of flat ground (its
//! voids, −32768, and heights exercise the filling and the height bounds)
//! after a first byte choosing the tile's corner; inputs of other lengths
//! are also read as they are. (A tile of voids around the input made every
//! run fill 1.4 M cells: 2.5 s under ASan, 72 runs in 3 minutes.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::read_hgt;
use ridgeline_fuzz::{within_bounds, LIMITS};

const SIDE: usize = 1201;

fuzz_target!(|data: &[u8]| {
    let _ = read_hgt(data, "N45E006.hgt", None, &LIMITS);
    let Some((&corner, body)) = data.split_first() else {
        return;
    };
    let mut tile = vec![0u8; SIDE * SIDE * 2]; // 0 m
    let n = body.len().min(tile.len());
    tile[..n].copy_from_slice(&body[..n]);
    let lon = f64::from(corner) - 180.0;
    let lat = f64::from(corner % 180) - 90.0;
    if let Ok((terrain, _crs)) = read_hgt(&tile, "tile", Some((lon, lat)), &LIMITS) {
        assert!(within_bounds(&terrain));
    }
});
