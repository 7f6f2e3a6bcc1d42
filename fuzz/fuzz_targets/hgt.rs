//! SRTM tiles. A tile has exactly 1201² or 3601² samples, far more than a
//! fuzz input, so the input is the head of a 3″ tile of flat ground (its
//! voids, −32768, and heights exercise the filling and the height bounds)
//! after a first byte choosing the tile's corner; inputs of other lengths
//! are also read as they are. (A tile of voids around the input made every
//! run fill 1.4 M cells: 2.5 s under ASan, 72 runs in 3 minutes.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use ridgeline::terrain::{read_hgt, ReadLimits};

const SIDE: usize = 1201;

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
        max_cells: 4_000_000,
        max_bytes: 32 << 20,
    };
    let _ = read_hgt(data, "N45E006.hgt", None, &limits);
    let Some((&corner, body)) = data.split_first() else {
        return;
    };
    let mut tile = vec![0u8; SIDE * SIDE * 2]; // 0 m
    let n = body.len().min(tile.len());
    tile[..n].copy_from_slice(&body[..n]);
    let lon = f64::from(corner) - 180.0;
    let lat = f64::from(corner % 180) - 90.0;
    if let Ok((terrain, _crs)) = read_hgt(&tile, "tile", Some((lon, lat)), &limits) {
        assert!(within_bounds(&terrain));
    }
});
