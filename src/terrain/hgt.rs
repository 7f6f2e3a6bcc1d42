//! SRTM `.hgt` tile reader.
//!
//! # Format
//! A square grid of big-endian i16 heights (metres above the EGM96 geoid),
//! rows north first, no header. The size gives the resolution: 3601 × 3601
//! samples (25 934 402 bytes) is 1″, 1201 × 1201 (2 884 802 bytes) is 3″;
//! any other length is an error. Samples are node-registered on whole
//! seconds: the tile's south-west sample sits exactly on its south-west
//! corner and the edge rows/columns are shared with the neighbouring tiles.
//!
//! # Position
//! The south-west corner comes from the file name (`N36W084.hgt` → latitude
//! 36, longitude −84; case-insensitive; a leading path and any suffix after
//! the seven-character tile name, such as `.SRTMGL1.hgt`, are allowed) or
//! from the explicit `origin` `(lon, lat)`, which wins when given.
//!
//! # The grid is in DEGREES
//! The [`Terrain`] has x = longitude and y = latitude, its cell size is
//! 1/3600 or 1/1200 of a DEGREE and its CRS is WGS 84 geographic (EPSG
//! 4326). Such a grid must not be planned on as if its units were metres:
//! the planning layer has to reproject it to a metric grid first.
//!
//! # Voids
//! −32768 marks a void. Voids are filled from their neighbours by the rule of
//! `asc`/[`fill_nodata`] and counted in [`Terrain::filled_cells`]; a tile of
//! voids only is an error.

use super::asc::ReadLimits;
use super::crs::GeoReference;
use super::error::TerrainError;
use super::fill::fill_nodata;
use super::grid::{Terrain, MAX_CELLS_HARD};

const FORMAT: &str = "SRTM .hgt";

/// The void marker.
pub const HGT_VOID: i16 = -32768;

fn invalid(message: impl Into<String>) -> TerrainError {
    TerrainError::Format {
        format: FORMAT,
        message: message.into(),
    }
}

/// South-west corner `(lon, lat)` of the tile named like `N36W084` at the
/// start of the file name (after any directory).
fn origin_from_name(name: &str) -> Option<(f64, f64)> {
    let base = name.rsplit(['/', '\\']).next().unwrap_or(name).as_bytes();
    if base.len() < 7 || base.get(7).is_some_and(|&b| b != b'.') {
        return None;
    }
    let digits = |s: &[u8]| -> Option<i32> {
        s.iter().try_fold(0i32, |acc, &b| {
            b.is_ascii_digit().then(|| acc * 10 + i32::from(b - b'0'))
        })
    };
    let lat = digits(&base[1..3])?;
    let lon = digits(&base[4..7])?;
    let lat = match base[0].to_ascii_uppercase() {
        b'N' => lat,
        b'S' => -lat,
        _ => return None,
    };
    let lon = match base[3].to_ascii_uppercase() {
        b'E' => lon,
        b'W' => -lon,
        _ => return None,
    };
    ((-90..=89).contains(&lat) && (-180..=179).contains(&lon))
        .then_some((f64::from(lon), f64::from(lat)))
}

/// Reads an SRTM `.hgt` tile held in memory; see the module documentation.
///
/// Returns the terrain (named `name`, x = longitude and y = latitude in
/// degrees) and its CRS (WGS 84 geographic).
pub fn read_hgt(
    bytes: &[u8],
    name: &str,
    origin: Option<(f64, f64)>,
    limits: &ReadLimits,
) -> Result<(Terrain, GeoReference), TerrainError> {
    if bytes.len() > limits.max_bytes {
        return Err(TerrainError::TooManyBytes {
            limit: limits.max_bytes,
        });
    }
    let (side, arcsec) = match bytes.len() {
        n if n == 3601 * 3601 * 2 => (3601usize, 1u32),
        n if n == 1201 * 1201 * 2 => (1201, 3),
        n => {
            return Err(invalid(format!(
                "{n} bytes: a tile has {} (1\", 3601 x 3601) or {} (3\", 1201 x 1201) bytes",
                3601 * 3601 * 2,
                1201 * 1201 * 2
            )))
        }
    };
    let (lon, lat) = match origin {
        Some((lon, lat)) => {
            if !((-180.0..=179.0).contains(&lon) && (-90.0..=89.0).contains(&lat)) {
                return Err(invalid(format!(
                    "origin ({lon}, {lat}) is not a tile corner: need longitude in [-180, 179] and latitude in [-90, 89]"
                )));
            }
            (lon, lat)
        }
        None => origin_from_name(name).ok_or_else(|| {
            invalid(format!(
                "cannot tell the tile's position from the name {:?}: expected a name like N36W084.hgt, or give the origin",
                name.chars().take(64).collect::<String>()
            ))
        })?,
    };
    let cells = side * side;
    let limit = limits.max_cells.min(MAX_CELLS_HARD);
    if cells > limit {
        return Err(TerrainError::TooManyCells {
            cells: cells as u128,
            limit,
        });
    }
    // File rows run north first; row 0 of the terrain is the southern edge.
    let mut heights = Vec::with_capacity(cells);
    for file_row in bytes.chunks_exact(side * 2).rev() {
        heights.extend(file_row.chunks_exact(2).map(|b| {
            let v = i16::from_be_bytes([b[0], b[1]]);
            if v == HGT_VOID {
                f32::NAN
            } else {
                f32::from(v)
            }
        }));
    }
    let filled = fill_nodata(side, side, &mut heights)?;
    let cell = 1.0 / f64::from(3600 / arcsec);
    let terrain = Terrain::new(name, side, side, cell, (lon, lat), heights)
        .map_err(|e| e.in_file(side, side, true, false))?
        .with_filled_cells(filled);
    let mut crs = GeoReference::wgs84_geographic();
    crs.description = format!("WGS 84 (EPSG:4326), SRTM {arcsec}\" tile, heights above EGM96");
    Ok((terrain, crs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::terrain::crs::{CrsKind, LinearUnit};

    /// A synthetic tile: height = f(file column, file row), rows north first.
    fn tile(side: usize, f: impl Fn(usize, usize) -> i16) -> Vec<u8> {
        let mut out = Vec::with_capacity(side * side * 2);
        for r in 0..side {
            for c in 0..side {
                out.extend_from_slice(&f(c, r).to_be_bytes());
            }
        }
        out
    }

    fn ramp(c: usize, r: usize) -> i16 {
        (c as i32 * 3 - r as i32 * 2 + 500) as i16
    }

    fn limits() -> ReadLimits {
        ReadLimits::default()
    }

    #[test]
    fn three_second_tile_orientation_and_position() {
        let bytes = tile(1201, ramp);
        let (t, crs) = read_hgt(&bytes, "N36W084.hgt", None, &limits()).unwrap();
        assert_eq!((t.cols(), t.rows()), (1201, 1201));
        assert_eq!(t.cell_size(), 1.0 / 1200.0);
        assert_eq!(t.origin(), (-84.0, 36.0));
        let e = t.extent();
        assert!(
            (e.x_max - -83.0).abs() < 1e-12 && (e.y_max - 37.0).abs() < 1e-12,
            "{e:?}"
        );
        // File row 0 is the north edge: terrain row 1200.
        assert_eq!(t.height(0, 1200), f32::from(ramp(0, 0)));
        assert_eq!(t.height(1200, 1200), f32::from(ramp(1200, 0)));
        assert_eq!(t.height(0, 0), f32::from(ramp(0, 1200)));
        assert_eq!(t.height(17, 100), f32::from(ramp(17, 1100)));
        assert_eq!(t.height_at(-84.0, 37.0), f64::from(ramp(0, 0)));
        assert_eq!(t.filled_cells(), 0);
        assert_eq!(crs.epsg, Some(4326));
        assert_eq!(
            (crs.kind, crs.units),
            (CrsKind::Geographic, LinearUnit::Degree)
        );
        assert_eq!(crs.datum_epsg, Some(6326));
        assert!(crs.description.contains("3\""), "{}", crs.description);
        // Names: case, paths, suffixes, other hemispheres.
        for (n, o) in [
            ("n36w084.HGT", (-84.0, 36.0)),
            ("/data/srtm/S12E130.hgt", (130.0, -12.0)),
            ("C:\\srtm\\N00E000.SRTMGL3.hgt", (0.0, 0.0)),
            ("S90W180.hgt", (-180.0, -90.0)),
            ("N89E179", (179.0, 89.0)),
        ] {
            let (t, _) = read_hgt(&bytes, n, None, &limits()).unwrap();
            assert_eq!(t.origin(), o, "{n}");
            assert_eq!(t.name(), n);
        }
        // An explicit origin wins over the name and needs no name.
        let (t, _) = read_hgt(&bytes, "N36W084.hgt", Some((10.0, -5.0)), &limits()).unwrap();
        assert_eq!(t.origin(), (10.0, -5.0));
        let (t, _) = read_hgt(&bytes, "upload", Some((-84.0, 36.0)), &limits()).unwrap();
        assert_eq!(t.origin(), (-84.0, 36.0));
    }

    #[test]
    fn one_second_tile() {
        let bytes = tile(3601, |c, r| ((c + r) % 3000) as i16);
        let (t, crs) = read_hgt(&bytes, "S01E010.hgt", None, &limits()).unwrap();
        assert_eq!((t.cols(), t.rows()), (3601, 3601));
        assert_eq!(t.cell_size(), 1.0 / 3600.0);
        assert_eq!(t.origin(), (10.0, -1.0));
        assert_eq!(t.height(5, 3600), 5.0);
        assert_eq!(t.height(5, 0), ((5 + 3600) % 3000) as f32);
        assert!(crs.description.contains("1\""));
        // 12.97 M cells: over a smaller cell limit, refused.
        let small = ReadLimits {
            max_cells: 10_000_000,
            ..limits()
        };
        let e = read_hgt(&bytes, "S01E010.hgt", None, &small).unwrap_err();
        assert!(
            matches!(
                e,
                TerrainError::TooManyCells {
                    cells: 12_967_201,
                    limit: 10_000_000
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn voids_are_filled() {
        let mut bytes = tile(1201, |_, _| 100);
        let mut set = |c: usize, r: usize, v: i16| {
            let i = (r * 1201 + c) * 2;
            bytes[i..i + 2].copy_from_slice(&v.to_be_bytes());
        };
        // A void in the middle of a 3 x 3 patch of 90..=98 ...
        for (k, (dc, dr)) in (-1i32..=1)
            .flat_map(|r| (-1i32..=1).map(move |c| (c, r)))
            .enumerate()
        {
            set((600 + dc) as usize, (600 + dr) as usize, 90 + k as i16);
        }
        set(600, 600, HGT_VOID);
        // ... and a void corner and a void strip along the north edge.
        set(0, 1200, HGT_VOID);
        for c in 0..10 {
            set(c, 0, HGT_VOID);
        }
        let (t, _) = read_hgt(&bytes, "N10E010.hgt", None, &limits()).unwrap();
        assert_eq!(t.filled_cells(), 12);
        // Mean of its 8 neighbours 90..=98 without 94.
        assert_eq!(t.height(600, 600), 94.0);
        assert_eq!(t.height(0, 0), 100.0);
        assert_eq!(t.height(3, 1200), 100.0);
        assert!(t.heights().iter().all(|h| h.is_finite()));
        // Only voids.
        let voids = tile(1201, |_, _| HGT_VOID);
        assert!(matches!(
            read_hgt(&voids, "N10E010.hgt", None, &limits()),
            Err(TerrainError::NoValidCells { cells: 1_442_401 })
        ));
        // Heights at the physical bounds are kept; the i16 extremes are not.
        let (t, _) = read_hgt(
            &tile(1201, |c, _| if c == 0 { -12_000 } else { 9_000 }),
            "N10E010.hgt",
            None,
            &limits(),
        )
        .unwrap();
        assert_eq!(
            (t.stats().min, t.stats().max, t.filled_cells()),
            (-12_000.0, 9_000.0, 0)
        );
        let e = read_hgt(
            &tile(1201, |c, _| if c == 0 { -32767 } else { 100 }),
            "N10E010.hgt",
            None,
            &limits(),
        )
        .unwrap_err();
        assert!(matches!(e, TerrainError::HeightOutOfRange { .. }), "{e}");
    }

    #[test]
    fn wrong_sizes_names_and_origins() {
        let good = tile(1201, ramp);
        for n in [
            0usize,
            1,
            2,
            1201 * 1201 * 2 - 1,
            1201 * 1201 * 2 + 1,
            1201 * 1201 * 2 + 2,
            1201 * 1201,
            3601 * 3601 * 2 - 2,
        ] {
            let bytes = vec![0u8; n];
            match read_hgt(&bytes, "N36W084.hgt", None, &limits()) {
                Err(e @ TerrainError::Format { .. }) => {
                    assert!(e.to_string().contains(&format!("{n} bytes")), "{e}")
                }
                other => panic!("{n} bytes: {other:?}"),
            }
        }
        for n in [
            "",
            "hgt",
            "N36W084x.hgt",
            "N36W84.hgt",
            "N3W084.hgt",
            "X36W084.hgt",
            "N36X084.hgt",
            "N90E000.hgt",
            "S91E000.hgt",
            "N00E180.hgt",
            "N00W181.hgt",
            "N+6W084.hgt",
            "N36W-84.hgt",
            "dir/",
            "Ñ36W084.hgt",
            "N36W08\u{e9}.hgt",
        ] {
            let e = read_hgt(&good, n, None, &limits()).unwrap_err();
            assert!(matches!(e, TerrainError::Format { .. }), "{n:?}: {e}");
            assert!(e.to_string().contains("N36W084.hgt"), "{e}");
        }
        for o in [
            (f64::NAN, 0.0),
            (0.0, f64::INFINITY),
            (180.0, 0.0),
            (0.0, 89.5),
            (-181.0, 0.0),
            (0.0, -90.1),
        ] {
            let e = read_hgt(&good, "N36W084.hgt", Some(o), &limits()).unwrap_err();
            assert!(e.to_string().contains("origin"), "{o:?}: {e}");
        }
        let e = read_hgt(
            &good,
            "N36W084.hgt",
            None,
            &ReadLimits {
                max_cells: 1000,
                max_bytes: 1 << 30,
            },
        )
        .unwrap_err();
        assert!(e.is_limit(), "{e}");
        let e = read_hgt(
            &good,
            "N36W084.hgt",
            None,
            &ReadLimits {
                max_cells: 1 << 30,
                max_bytes: 1000,
            },
        )
        .unwrap_err();
        assert!(
            matches!(e, TerrainError::TooManyBytes { limit: 1000 }),
            "{e}"
        );
    }

    #[test]
    fn heights_outside_the_physical_range_name_the_file_cell() {
        let mut tile = vec![0u8; 1201 * 1201 * 2];
        // File row 3, column 2 (1-based; file rows run north first).
        let at = (2 * 1201 + 1) * 2;
        tile[at..at + 2].copy_from_slice(&(-13_000i16).to_be_bytes());
        let e = read_hgt(&tile, "N36W084.hgt", None, &limits()).unwrap_err();
        assert!(e.to_string().contains("file row 3, column 2"), "{e}");
        assert!(e.to_string().contains("-13000 m"), "{e}");
    }
}
