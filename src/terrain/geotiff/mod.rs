//! GeoTIFF reader (through the `tiff` crate).
//!
//! # Accepted
//! The first image of the file: one sample per pixel (`BlackIsZero`),
//! unsigned or signed 8/16/32-bit integers or 16/32/64-bit floats, in strips
//! or tiles, uncompressed or compressed with anything the `tiff` crate
//! decodes here (Deflate, LZW, PackBits, ZSTD; with or without a predictor).
//! Classic TIFF and BigTIFF, either byte order. `tiff` 0.11.x wrongly
//! rejects some valid LZW tiles/strips ("no lzw end code found",
//! image-rs/image-tiff#395); such LZW rasters are decoded by a small
//! fallback in `geotiff/lzw.rs` instead (only when the crate has failed).
//!
//! # Geo-referencing
//! Required: `ModelPixelScaleTag` (33550) with one `ModelTiepointTag`
//! (33922), or else a `ModelTransformationTag` (34264) that is a pure scale
//! and translation (rotation or shear is refused). A TIFF without either is
//! refused ([`TerrainError::Unsupported`]): there is no documented default.
//! Pixels need not be square: when `|scale_x| != |scale_y|` (beyond 1e-9
//! relative) the grid is returned with square cells of `|scale_x|`, its
//! origin where the file puts it, and the true row spacing `|scale_y|` in
//! [`GeoReference::row_spacing`] (so its y coordinates are not the CRS's
//! until `geo::georeference` resamples it onto square cells).
//! `GTRasterTypeGeoKey` says where a pixel's sample is: PixelIsArea (the
//! default) puts it at the pixel centre, half a pixel from the corner the
//! tie point names; PixelIsPoint at the tie point itself. Rows are flipped
//! to the [`Terrain`] convention (row 0 southernmost; TIFF rows run north
//! first when the y scale is positive), columns too if x runs westwards.
//! For the usual north-up file with a PixelIsArea tie point `(x, y)` at
//! pixel (0, 0): `origin = (x + cell/2, y − (rows − 0.5)·cell)`.
//!
//! The CRS comes from the GeoKeys ([`GeoReference`]): EPSG codes when the
//! file names them (`ProjectedCSTypeGeoKey`, `GeographicTypeGeoKey`), and for
//! user-defined (32767) systems the UTM zone from `ProjectionGeoKey`
//! (160zz = zone zz north, 161zz = zone zz south), from Transverse Mercator
//! parameters, or from the citation text, on the datum
//! (`GeogGeodeticDatumGeoKey`) or ellipsoid given. A file without GeoKeys
//! gets a CRS of kind [`CrsKind::Unknown`](super::crs::CrsKind::Unknown).
//!
//! # Limits
//! The input size is checked against [`ReadLimits::max_bytes`] and
//! `width × height` against [`ReadLimits::max_cells`] (and
//! [`MAX_CELLS_HARD`]) before any pixel data is decoded; the decoder's own
//! buffers are bounded by the same numbers.
//!
//! # NODATA
//! A pixel is NODATA when it is NaN, when it equals `GDAL_NODATA` (42113,
//! ASCII; compared exactly for integer rasters, and as f64 or after rounding
//! both to f32 for float rasters), or when it is finite and `<= -1e30` (the
//! float32-minimum fill). An infinite pixel, or a float64 one beyond the f32
//! range, is an error unless it is the NODATA value. NODATA pixels are filled
//! from their neighbours by the rule of `asc`/[`fill_nodata`] and counted in
//! [`Terrain::filled_cells`]; a raster without any valid pixel is an error.
//! Heights are kept as stored (no clamping, no vertical unit conversion).

mod affine;
mod geokeys;
mod lzw;
mod pixels;
mod raster;
#[cfg(test)]
mod test_writer;

use std::io::Cursor;

use tiff::decoder::{Decoder, Limits};
use tiff::tags::{PhotometricInterpretation, Tag};
use tiff::ColorType;

use self::affine::affine;
use self::geokeys::{clean_text, crs_from_keys, GeoKeys, GT_RASTER_TYPE};
use self::pixels::{heights_of, reorient};
use self::raster::{guarded, lzw_fallback, numbers, tag};
use super::asc::ReadLimits;
use super::crs::GeoReference;
use super::error::TerrainError;
use super::fill::fill_nodata;
use super::grid::{Terrain, MAX_CELLS_HARD};

const FORMAT: &str = "GeoTIFF";

/// Values at or below this are NODATA whatever `GDAL_NODATA` says (as in `asc`).
const NODATA_FLOOR: f64 = -1e30;

/// The GeoKey value meaning "user-defined".
const USER_DEFINED: u16 = 32767;

/// Largest tile side accepted beyond the image's own size (tiles may be
/// larger than a small image, e.g. 256 × 256 tiles on a 111 × 111 image).
const MAX_TILE_SIDE: u32 = 4096;

fn invalid(message: impl Into<String>) -> TerrainError {
    TerrainError::Format {
        format: FORMAT,
        message: message.into(),
    }
}

fn unsupported(message: impl Into<String>) -> TerrainError {
    TerrainError::Unsupported {
        format: FORMAT,
        message: message.into(),
    }
}

/// Reads a single-band GeoTIFF held in memory; see the module documentation.
///
/// Returns the terrain (named `name`) and the CRS the file describes.
pub fn read_geotiff(
    bytes: &[u8],
    name: &str,
    limits: &ReadLimits,
) -> Result<(Terrain, GeoReference), TerrainError> {
    if bytes.len() > limits.max_bytes {
        return Err(TerrainError::TooManyBytes {
            limit: limits.max_bytes,
        });
    }
    if bytes.len() < 8 || !(bytes.starts_with(b"II") || bytes.starts_with(b"MM")) {
        return Err(invalid("not a TIFF file (no II/MM byte-order mark)"));
    }
    let mut decoder = guarded("reading the TIFF header", || {
        Decoder::new(Cursor::new(bytes))
    })?;

    // ---- the raster's shape, before anything big is read -------------------
    let (width, height) = guarded("reading the image size", || decoder.dimensions())?;
    let cells = u128::from(width) * u128::from(height);
    let limit = limits.max_cells.min(MAX_CELLS_HARD);
    if cells > limit as u128 {
        return Err(TerrainError::TooManyCells { cells, limit });
    }
    let (cols, rows) = (width as usize, height as usize);
    if cols < 2 || rows < 2 {
        return Err(TerrainError::InvalidGrid(format!(
            "a grid needs at least 2 x 2 samples, got {cols} x {rows}"
        )));
    }
    let color = guarded("reading the pixel layout", || decoder.colortype())?;
    match color {
        ColorType::Gray(8 | 16 | 32 | 64) => {}
        ColorType::Gray(bits) => {
            return Err(unsupported(format!(
                "{bits}-bit samples (need 8, 16, 32 or 64)"
            )))
        }
        ColorType::Multiband { num_samples, .. } => {
            return Err(unsupported(format!(
                "{num_samples} samples per pixel; only single-band rasters are supported"
            )))
        }
        other => {
            return Err(unsupported(format!(
                "colour image ({other:?}); only single-band elevation rasters are supported"
            )))
        }
    }
    let photometric = tag(
        &mut decoder,
        Tag::PhotometricInterpretation,
        "PhotometricInterpretation",
        |v| v.into_u16().ok(),
    )?;
    if photometric == Some(PhotometricInterpretation::WhiteIsZero.to_u16()) {
        return Err(unsupported(
            "WhiteIsZero photometric interpretation (would invert heights)",
        ));
    }
    for (t, what, side) in [
        (Tag::TileWidth, "TileWidth", width),
        (Tag::TileLength, "TileLength", height),
    ] {
        if let Some(n) = tag(&mut decoder, t, what, |v| v.into_u32().ok())? {
            if n > side.max(MAX_TILE_SIDE) {
                return Err(invalid(format!(
                    "{what} {n} is larger than the image ({side}) allows"
                )));
            }
        }
    }

    // ---- geo-referencing ---------------------------------------------------
    let scale = tag(
        &mut decoder,
        Tag::ModelPixelScaleTag,
        "ModelPixelScaleTag",
        numbers,
    )?;
    let tiepoints = tag(
        &mut decoder,
        Tag::ModelTiepointTag,
        "ModelTiepointTag",
        numbers,
    )?;
    let transform = tag(
        &mut decoder,
        Tag::ModelTransformationTag,
        "ModelTransformationTag",
        numbers,
    )?;
    let t = affine(scale, tiepoints, transform)?;
    let dir = tag(
        &mut decoder,
        Tag::GeoKeyDirectoryTag,
        "GeoKeyDirectoryTag",
        |v| v.into_u16_vec().ok(),
    )?;
    let keys = match dir {
        Some(dir) => {
            let doubles = tag(
                &mut decoder,
                Tag::GeoDoubleParamsTag,
                "GeoDoubleParamsTag",
                numbers,
            )?;
            let ascii = tag(
                &mut decoder,
                Tag::GeoAsciiParamsTag,
                "GeoAsciiParamsTag",
                |v| v.into_string().ok(),
            )?;
            Some(GeoKeys::parse(
                &dir,
                doubles.as_deref().unwrap_or(&[]),
                ascii.as_deref().unwrap_or(""),
            )?)
        }
        None => None,
    };
    let crs = match &keys {
        Some(k) => crs_from_keys(k),
        None => GeoReference::unknown("GeoTIFF without GeoKeys (CRS not stated)"),
    };
    let offset = match keys.as_ref().and_then(|k| k.short(GT_RASTER_TYPE)) {
        None | Some(1) => 0.5, // PixelIsArea: samples at pixel centres
        Some(2) => 0.0,        // PixelIsPoint
        Some(v) => return Err(invalid(format!("GTRasterTypeGeoKey {v} (expected 1 or 2)"))),
    };
    let nodata_text = tag(&mut decoder, Tag::GdalNodata, "GDAL_NODATA", |v| {
        v.into_string().ok()
    })?;
    let nodata = match nodata_text
        .as_deref()
        .map(|s| s.trim_matches(|c: char| c == '\0' || c.is_whitespace()))
    {
        None | Some("") => None,
        Some(s) => Some(
            s.parse::<f64>()
                .map_err(|_| invalid(format!("GDAL_NODATA {:?} is not a number", clean_text(s))))?,
        ),
    };

    // ---- pixels --------------------------------------------------------------
    let mut dec_limits = Limits::default();
    dec_limits.decoding_buffer_size = cells as usize * 8;
    dec_limits.intermediate_buffer_size = bytes.len();
    let mut decoder = decoder.with_limits(dec_limits);
    let data = match guarded("decoding the pixels", || decoder.read_image()) {
        Ok(d) => d,
        // tiff 0.11 rejects some valid LZW chunks (see `lzw`): decode them here.
        Err(e) => lzw_fallback(&mut decoder, bytes, width, height, &color).ok_or(e)?,
    };
    let mut heights = heights_of(data, cols, nodata)?;
    if heights.len() != cols * rows {
        return Err(invalid(format!(
            "decoded {} samples for a {cols} x {rows} image",
            heights.len()
        )));
    }
    reorient(&mut heights, cols, rows, t.e < 0.0, t.a < 0.0);
    let filled = fill_nodata(cols, rows, &mut heights)?;

    let cell = t.a.abs();
    // Non-square pixels: rows are kept `cell` apart in the grid and their
    // true spacing goes with the CRS, for `geo` to resample onto square cells.
    let (ax, ay) = (t.a.abs(), t.e.abs());
    let row_spacing = ((ax - ay).abs() > 1e-9 * ax.max(ay)).then_some(ay);
    let crs = GeoReference { row_spacing, ..crs };
    let origin_x = if t.a > 0.0 {
        t.c + t.a * offset
    } else {
        t.c + t.a * (cols as f64 - 1.0 + offset)
    };
    let origin_y = if t.e < 0.0 {
        t.f + t.e * (rows as f64 - 1.0 + offset)
    } else {
        t.f + t.e * offset
    };
    let terrain = Terrain::new(name, cols, rows, cell, (origin_x, origin_y), heights)
        .map_err(|e| e.in_file(cols, rows, t.e < 0.0, t.a < 0.0))?
        .with_filled_cells(filled);
    Ok((terrain, crs))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::path::PathBuf;

    fn data(file: &str) -> Vec<u8> {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        for rel in ["../shared/data", "../../shared/data"] {
            let p = root.join(rel).join(file);
            if p.is_file() {
                return std::fs::read(p).unwrap();
            }
        }
        panic!(
            "shared test data {file} not found next to {}",
            root.display()
        );
    }

    fn read(bytes: &[u8]) -> Result<(Terrain, GeoReference), TerrainError> {
        read_geotiff(bytes, "t", &ReadLimits::default())
    }

    // ---- a minimal TIFF writer for hand-made test files ---------------------
    use super::test_writer::*;
    use crate::terrain::crs::{CrsKind, LinearUnit};

    // ---- the real files ------------------------------------------------------

    #[test]
    fn chrismas_terrain() {
        let bytes = data("ChrismasTerrain.tif");
        let start = std::time::Instant::now();
        let (t, crs) = read_geotiff(&bytes, "ChrismasTerrain.tif", &ReadLimits::default()).unwrap();
        eprintln!("ChrismasTerrain.tif read in {:?}", start.elapsed());
        assert_eq!((t.cols(), t.rows(), t.cell_size()), (1045, 879, 5.0));
        assert_eq!(t.name(), "ChrismasTerrain.tif");
        // Tie point (566710, 8842640) at the corner of pixel (0, 0), PixelIsArea.
        let (ox, oy) = t.origin();
        assert!((ox - 566_712.5).abs() < 1e-6, "{ox}");
        assert!((oy - (8_842_640.0 - 878.5 * 5.0)).abs() < 1e-6, "{oy}");
        let e = t.extent();
        assert!((e.x_max - (566_712.5 + 1044.0 * 5.0)).abs() < 1e-6);
        assert!((e.y_max - 8_842_637.5).abs() < 1e-6);
        // Known pixels (file row, column) read independently with Python's
        // tifffile; file row 0 is the north row = terrain row 878.
        for ((fr, fc), want) in [
            ((0, 0), 117.203_048_706_054_69),
            ((10, 20), 120.235_717_773_437_5),
            ((500, 600), 164.872_909_545_898_44),
            ((878, 1044), 219.574_996_948_242_2),
            ((878, 0), 82.369_575_500_488_28),
            ((439, 522), 179.368_179_321_289_06),
        ] {
            assert_eq!(f64::from(t.height(fc, 878 - fr)), want, "file ({fr}, {fc})");
        }
        assert_eq!(t.height_at(e.x_min, e.y_max), 117.203_048_706_054_69);
        let s = t.stats();
        assert_eq!(s.min, f64::from(48.924_694f32));
        assert_eq!(s.max, f64::from(296.036_2f32));
        assert_eq!(t.height(138, 0), 48.924_694); // the minimum, file (878, 138)
        assert_eq!(t.height(892, 878 - 76), 296.036_2); // the maximum, file (76, 892)
        assert!((s.mean - 198.574_527_727_870_22).abs() < 1e-9, "{s:?}");
        assert_eq!(t.filled_cells(), 0);
        // The CRS: user-defined, no EPSG code in the file.
        assert_eq!(crs.epsg, None);
        assert_eq!(crs.kind, CrsKind::Projected);
        assert_eq!(crs.units, LinearUnit::Metre);
        assert_eq!((crs.utm_zone, crs.south), (Some(48), true));
        assert_eq!((crs.datum_epsg, crs.geographic_epsg), (Some(6283), None));
        assert_eq!(
            crs.description,
            "GDA94 / MGA zone 48 (user-defined: UTM zone 48S on datum 6283)"
        );
        assert_eq!(crs.ellipsoid.map(|e| e.semi_major_m), Some(6_378_137.0));
        assert_eq!(crs.implied_epsg(), Some(28348));
        assert_eq!(
            crs.proj_string().unwrap(),
            "+proj=utm +zone=48 +south +ellps=GRS80 +towgs84=0,0,0,0,0,0,0 +units=m +no_defs"
        );
    }

    #[test]
    fn olinda_dem() {
        let bytes = data("olinda_dem_utm25s.tif");
        let (t, crs) = read(&bytes).unwrap();
        let cell = 89.994_067_349_451_16;
        assert_eq!((t.cols(), t.rows(), t.cell_size()), (111, 111, cell));
        let (ox, oy) = t.origin();
        assert!(
            (ox - (288_776.250_000_803_15 + cell / 2.0)).abs() < 1e-6,
            "{ox}"
        );
        assert!(
            (oy - (9_120_760.750_028_737 - 110.5 * cell)).abs() < 1e-6,
            "{oy}"
        );
        for ((fr, fc), want) in [
            ((0, 0), 38.0),
            ((10, 20), 62.0),
            ((55, 55), 33.0),
            ((110, 110), 0.0),
            ((110, 0), 12.0),
        ] {
            assert_eq!(t.height(fc, 110 - fr), want, "file ({fr}, {fc})");
        }
        assert_eq!((t.stats().min, t.stats().max), (-1.0, 88.0));
        assert_eq!(t.height(91, 110 - 8), -1.0);
        assert!((t.stats().mean - 21.665_205_746_286_826).abs() < 1e-9);
        assert_eq!(t.filled_cells(), 0);
        assert_eq!(
            (crs.epsg, crs.kind, crs.units),
            (None, CrsKind::Projected, LinearUnit::Metre)
        );
        assert_eq!(
            (crs.utm_zone, crs.south, crs.datum_epsg),
            (Some(25), true, None)
        );
        assert_eq!(crs.ellipsoid, Some(crate::terrain::crs::GRS80_ELLIPSOID));
        assert!(
            crs.description.starts_with(
                "UTM Zone 25, Southern Hemisphere (user-defined: UTM zone 25S on ellipsoid"
            ),
            "{}",
            crs.description
        );
        assert_eq!(crs.implied_epsg(), None); // the datum is not named
        assert_eq!(
            crs.proj_string().unwrap(),
            "+proj=utm +zone=25 +south +a=6378137 +rf=298.257222101 +units=m +no_defs"
        );
    }

    // ---- hand-made rasters ---------------------------------------------------

    #[test]
    fn sample_types_strips_and_tiles() {
        for px in [Px::U8, Px::I16, Px::U16, Px::I32, Px::F32, Px::F64] {
            let (t, crs) = read(&strips(7, 5, px, geo_tags(), pattern)).unwrap();
            check_pattern(&t, 7, 5);
            assert_eq!(t.origin(), (1005.0, 2000.0 - 4.5 * 10.0));
            assert_eq!(crs.epsg, Some(32616));
            assert_eq!((crs.utm_zone, crs.south), (Some(16), false));
            for compression in [1, 32773] {
                let (t, _) = read(&tiles(37, 20, px, compression)).unwrap();
                check_pattern(&t, 37, 20);
                assert_eq!(t.origin(), (1005.0, 2000.0 - 19.5 * 10.0));
            }
        }
    }

    #[test]
    fn zstd_tiles() {
        // GDAL's COMPRESS=ZSTD: the `tiff` crate's zstd feature decodes it.
        for px in [Px::U16, Px::I16, Px::F32] {
            let bytes = tiles(37, 20, px, 50000);
            let (t, crs) = read(&bytes).unwrap();
            check_pattern(&t, 37, 20);
            assert_eq!(crs.epsg, Some(32616));
            // The tiles really are compressed.
            assert!(bytes.len() < tiles(37, 20, px, 1).len(), "{}", bytes.len());
        }
    }

    #[test]
    fn lzw_tiles() {
        for px in [Px::U8, Px::I16, Px::F32] {
            let (t, _) = read(&tiles(37, 20, px, 5)).unwrap();
            check_pattern(&t, 37, 20);
        }
        // A valid 16 x 16 LZW tile (with its end code) that tiff 0.11.3
        // rejects with "no lzw end code found" (image-rs/image-tiff#395):
        // tile 329 of ChrismasTerrain.tif rewritten by Python's tifffile as
        // uint8 with 16 x 16 LZW tiles; here as the only tile of a 5 x 16
        // image. Expected values from imagecodecs.lzw_decode.
        let z = "803d20502004160d070040e090884429e70c86c0e1f108343a29158945e0b168d4722f1e8a482212286492230289c7e331d95ca9e72f8d002020";
        let z: Vec<u8> = (0..z.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&z[i..i + 2], 16).unwrap())
            .collect();
        let mut tags = base_tags(5, 16, Px::U8, 5);
        tags.push((322, Val::Long(vec![16])));
        tags.push((323, Val::Long(vec![16])));
        tags.extend(geo_tags());
        let bytes = tiff_file(tags, &[z], true);
        let by_crate = Decoder::new(Cursor::new(&bytes[..])).and_then(|mut d| d.read_image());
        assert!(
            by_crate.is_err(),
            "the tiff crate decodes this tile now (issue #395 fixed?): the LZW fallback may be unnecessary"
        );
        let (t, _) = read(&bytes).unwrap();
        assert_eq!((t.cols(), t.rows()), (5, 16));
        let sum: f64 = t.heights().iter().map(|&h| f64::from(h)).sum();
        assert_eq!((sum, t.stats().min, t.stats().max), (19504.0, 243.0, 244.0));
        assert_eq!(&t.heights()[..5], &[244.0, 244.0, 243.0, 243.0, 243.0]); // file row 15
        assert_eq!(&t.heights()[75..], &[244.0; 5]); // file row 0
        assert_eq!(t.height(4, 13), 243.0); // file row 2
        assert_eq!(t.height(4, 14), 244.0); // file row 1
    }

    #[test]
    fn compressed_by_the_tiff_encoder() {
        use tiff::encoder::{
            colortype, compression::DeflateLevel, Compression, Predictor, TiffEncoder,
        };
        let (cols, rows) = (45u32, 31u32);
        let vals: Vec<f64> = (0..rows as usize)
            .flat_map(|r| (0..cols as usize).map(move |c| pattern(c, r)))
            .collect();
        for (compression, predictor, big) in [
            (
                Compression::Deflate(DeflateLevel::Fast),
                Predictor::None,
                false,
            ),
            (Compression::Lzw, Predictor::None, false),
            (Compression::Packbits, Predictor::None, false),
            (Compression::Lzw, Predictor::Horizontal, false),
            (
                Compression::Deflate(DeflateLevel::Balanced),
                Predictor::Horizontal,
                true,
            ),
        ] {
            let mut buf = Cursor::new(Vec::new());
            macro_rules! write {
                ($enc:expr, $ct:ty, $data:expr) => {{
                    let mut enc = $enc.with_compression(compression).with_predictor(predictor);
                    let mut img = enc.new_image::<$ct>(cols, rows).unwrap();
                    img.rows_per_strip(4).unwrap();
                    let e = img.encoder();
                    e.write_tag(Tag::ModelPixelScaleTag, &[2.0f64, 2.0, 0.0][..])
                        .unwrap();
                    e.write_tag(
                        Tag::ModelTiepointTag,
                        &[0.0f64, 0.0, 0.0, -50.0, 80.0, 0.0][..],
                    )
                    .unwrap();
                    e.write_tag(
                        Tag::GeoKeyDirectoryTag,
                        &[1u16, 1, 0, 2, 1024, 0, 1, 2, 2048, 0, 1, 4326][..],
                    )
                    .unwrap();
                    img.write_data(&$data).unwrap();
                }};
            }
            if big {
                let data: Vec<i16> = vals.iter().map(|&v| v as i16).collect();
                write!(
                    TiffEncoder::new_big(&mut buf).unwrap(),
                    colortype::GrayI16,
                    data
                );
            } else if predictor == Predictor::Horizontal {
                let data: Vec<u16> = vals.iter().map(|&v| v as u16).collect();
                write!(TiffEncoder::new(&mut buf).unwrap(), colortype::Gray16, data);
            } else {
                let data: Vec<f32> = vals.iter().map(|&v| v as f32).collect();
                write!(
                    TiffEncoder::new(&mut buf).unwrap(),
                    colortype::Gray32Float,
                    data
                );
            }
            let (t, crs) = read(buf.get_ref()).unwrap();
            check_pattern(&t, cols as usize, rows as usize);
            assert_eq!(t.origin(), (-49.0, 80.0 - 30.5 * 2.0));
            assert_eq!(
                (crs.epsg, crs.kind, crs.units),
                (Some(4326), CrsKind::Geographic, LinearUnit::Degree)
            );
        }
    }

    #[test]
    fn georeferencing_variants() {
        let with = |geo: Vec<(u16, Val)>| read(&strips(4, 3, Px::F32, geo, pattern));
        // PixelIsPoint: the tie point is the sample itself.
        let point = vec![
            (33550, Val::Double(vec![10.0, 10.0, 0.0])),
            (33922, Val::Double(vec![0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0])),
            (34735, Val::Short(vec![1, 1, 0, 1, 1025, 0, 1, 2])),
        ];
        let (t, crs) = with(point).unwrap();
        assert_eq!(t.origin(), (1000.0, 1980.0));
        assert_eq!(crs.kind, CrsKind::Unknown);
        // A tie point at another pixel.
        let (t, _) = with(vec![
            (33550, Val::Double(vec![10.0, 10.0, 0.0])),
            (33922, Val::Double(vec![2.0, 1.0, 0.0, 1000.0, 2000.0, 0.0])),
        ])
        .unwrap();
        assert_eq!(t.origin(), (1000.0 - 20.0 + 5.0, 2000.0 + 10.0 - 25.0));
        // ModelTransformation, north-up: same as scale + tie point.
        let m = |a: f64, b: f64, d: f64, e: f64| {
            vec![(
                34264,
                Val::Double(vec![
                    a, b, 0.0, 1000.0, d, e, 0.0, 2000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0,
                ]),
            )]
        };
        let (t, _) = with(m(10.0, 0.0, 0.0, -10.0)).unwrap();
        assert_eq!(t.origin(), (1005.0, 1975.0));
        check_pattern(&t, 4, 3);
        // South-up rows (positive y step): no row flip.
        let (t, _) = with(m(10.0, 0.0, 0.0, 10.0)).unwrap();
        assert_eq!(t.origin(), (1005.0, 2005.0));
        assert_eq!(f64::from(t.height(0, 0)), pattern(0, 0));
        // West-running columns: columns flipped.
        let (t, _) = with(m(-10.0, 0.0, 0.0, -10.0)).unwrap();
        assert_eq!(t.origin(), (1000.0 - 35.0, 1975.0));
        assert_eq!(f64::from(t.height(0, 2)), pattern(3, 0));
        // Rotation and shear are refused.
        for geo in [m(10.0, 0.5, 0.0, -10.0), m(10.0, 0.0, 0.1, -10.0)] {
            let e = with(geo).unwrap_err();
            assert!(
                matches!(e, TerrainError::Unsupported { .. }) && e.to_string().contains("rotates"),
                "{e}"
            );
        }
        // Non-square pixels: square cells of the x step, the true row
        // spacing beside the CRS, the origin where the file puts it.
        let (t, crs) = with(vec![
            (33550, Val::Double(vec![10.0, 10.5, 0.0])),
            (33922, Val::Double(vec![0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0])),
        ])
        .unwrap();
        assert_eq!((t.cell_size(), crs.row_spacing), (10.0, Some(10.5)));
        let south = 2000.0 - (t.rows() as f64 - 0.5) * 10.5;
        assert!((t.origin().1 - south).abs() < 1e-9, "{:?}", t.origin());
        // Within 1e-9 relative is square.
        let (t, crs) = with(vec![
            (33550, Val::Double(vec![10.0, 10.0 * (1.0 + 1e-12), 0.0])),
            (33922, Val::Double(vec![0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0])),
        ])
        .unwrap();
        assert_eq!((t.cell_size(), crs.row_spacing), (10.0, None));
        // Missing, partial or broken geo tags.
        for (geo, needle) in [
            (vec![], "no geo-referencing"),
            (
                vec![(33550, Val::Double(vec![10.0, 10.0, 0.0]))],
                "no geo-referencing",
            ),
            (
                vec![(33922, Val::Double(vec![0.0; 6]))],
                "no geo-referencing",
            ),
            (
                vec![
                    (33550, Val::Double(vec![10.0, 10.0, 0.0])),
                    (33922, Val::Double(vec![0.0; 12])),
                ],
                "2 tie points",
            ),
            (
                vec![
                    (33550, Val::Double(vec![10.0])),
                    (33922, Val::Double(vec![0.0; 6])),
                ],
                "needs 3",
            ),
            (
                vec![
                    (33550, Val::Double(vec![10.0, 10.0, 0.0])),
                    (33922, Val::Double(vec![0.0; 5])),
                ],
                "multiple of 6",
            ),
            (
                vec![
                    (33550, Val::Double(vec![0.0, 0.0, 0.0])),
                    (33922, Val::Double(vec![0.0; 6])),
                ],
                "degenerate",
            ),
            (
                vec![
                    (33550, Val::Double(vec![f64::NAN, 1.0, 0.0])),
                    (33922, Val::Double(vec![0.0; 6])),
                ],
                "degenerate",
            ),
            (vec![(34264, Val::Double(vec![1.0; 15]))], "needs 16"),
            (
                vec![
                    (33550, Val::Ascii("x".into())),
                    (33922, Val::Double(vec![0.0; 6])),
                ],
                "wrong type",
            ),
        ] {
            let e = with(geo).unwrap_err();
            assert!(e.to_string().contains(needle), "{needle}: {e}");
        }
    }

    #[test]
    fn geokeys() {
        let keys = |dir: Vec<u16>, doubles: Vec<f64>, ascii: &str| {
            let mut geo = geo_tags();
            geo[2] = (34735, Val::Short(dir));
            geo.push((34736, Val::Double(doubles)));
            geo.push((34737, Val::Ascii(ascii.to_string())));
            read(&strips(3, 2, Px::I16, geo, pattern)).map(|r| r.1)
        };
        // User-defined TM with UTM parameters; units in feet are not metres.
        let crs = keys(
            vec![
                1, 1, 0, 9, 1024, 0, 1, 1, 2048, 0, 1, 4326, 3072, 0, 1, 32767, 3074, 0, 1, 32767,
                3075, 0, 1, 1, 3080, 34736, 1, 0, 3092, 34736, 1, 1, 3082, 34736, 1, 2, 3083,
                34736, 1, 3,
            ],
            vec![-87.0, 0.9996, 500000.0, 0.0],
            "",
        )
        .unwrap();
        assert_eq!(
            (crs.utm_zone, crs.south, crs.datum_epsg, crs.geographic_epsg),
            (Some(16), false, Some(6326), Some(4326))
        );
        assert_eq!(crs.implied_epsg(), Some(32616));
        assert_eq!(crs.units, LinearUnit::Metre);
        // Zone from the citation; unit feet.
        let crs = keys(
            vec![
                1, 1, 0, 3, 1024, 0, 1, 1, 1026, 34737, 21, 0, 3076, 0, 1, 9002,
            ],
            vec![],
            "NAD27 / UTM zone 15N|",
        )
        .unwrap();
        assert_eq!((crs.utm_zone, crs.units), (Some(15), LinearUnit::Unknown));
        assert!(
            crs.description.starts_with(
                "NAD27 / UTM zone 15N (user-defined: UTM zone 15N on an unspecified datum"
            ),
            "{}",
            crs.description
        );
        // Unknown EPSG projected code, geocentric model.
        let crs = keys(
            vec![1, 1, 0, 2, 1024, 0, 1, 1, 3072, 0, 1, 3857],
            vec![],
            "",
        )
        .unwrap();
        assert_eq!(
            (crs.epsg, crs.kind, crs.units),
            (Some(3857), CrsKind::Projected, LinearUnit::Unknown)
        );
        let crs = keys(vec![1, 1, 0, 1, 1024, 0, 1, 3], vec![], "").unwrap();
        assert_eq!(crs.kind, CrsKind::Unknown);
        // Keys stored in the directory itself, unknown locations ignored.
        let crs = keys(
            vec![1, 1, 0, 2, 1024, 34735, 1, 12, 3072, 999, 1, 0, 1],
            vec![],
            "",
        )
        .unwrap();
        assert_eq!((crs.kind, crs.epsg), (CrsKind::Projected, None));
        // Broken directories.
        for (dir, needle) in [
            (vec![1, 1, 0], "at least 4"),
            (vec![1, 1, 0, 2, 1024, 0, 1, 1], "declares 2 keys"),
            (vec![2, 1, 0, 0], "version 2"),
            (
                vec![1, 1, 0, 1, 1026, 34737, 50, 0],
                "past GeoAsciiParamsTag",
            ),
            (
                vec![1, 1, 0, 1, 2057, 34736, 1, 9],
                "past GeoDoubleParamsTag",
            ),
            (vec![1, 1, 0, 1, 2057, 34735, 9, 9], "past the directory"),
            (vec![1, 1, 0, 1, 1025, 0, 1, 7], "GTRasterTypeGeoKey 7"),
        ] {
            let e = keys(dir, vec![1.0], "abc|").unwrap_err();
            assert!(e.to_string().contains(needle), "{needle}: {e}");
        }
    }

    #[test]
    fn nodata_and_nan_are_filled() {
        let hole = |c: usize, r: usize| {
            if (c, r) == (2, 1) {
                -9999.0
            } else {
                pattern(c, r)
            }
        };
        let mut geo = geo_tags();
        geo.push((42113, Val::Ascii("-9999".into())));
        for px in [Px::I16, Px::I32, Px::F32, Px::F64] {
            let (t, _) = read(&strips(5, 3, px, geo.clone(), hole)).unwrap();
            assert_eq!(t.filled_cells(), 1);
            // Mean of the 8 neighbours of file (2, 1) in a plane: the plane.
            assert_eq!(f64::from(t.height(2, 1)), pattern(2, 1));
        }
        // Unsigned raster, NODATA 0 given with spaces and a NUL.
        let mut geo0 = geo_tags();
        geo0.push((42113, Val::Ascii(" 0\0".into())));
        let zero = |c: usize, _: usize| if c == 0 { 0.0 } else { 50.0 };
        let (t, _) = read(&strips(4, 4, Px::U8, geo0, zero)).unwrap();
        assert_eq!((t.filled_cells(), t.stats().min), (4, 50.0));
        // NaN and float32-minimum cells are NODATA without a tag.
        let odd = |c: usize, r: usize| match (c, r) {
            (0, 0) => f64::NAN,
            (4, 2) => -3.402_823_466e38,
            _ => 20.0,
        };
        let (t, _) = read(&strips(5, 3, Px::F32, geo_tags(), odd)).unwrap();
        assert_eq!(
            (t.filled_cells(), t.stats().min, t.stats().max),
            (2, 20.0, 20.0)
        );
        // The GDAL float32 NODATA as GDAL prints it.
        let mut geo_f = geo_tags();
        geo_f.push((42113, Val::Ascii("-3.40282299999999995e+38".into())));
        assert_eq!(
            read(&strips(5, 3, Px::F32, geo_f, odd))
                .unwrap()
                .0
                .filled_cells(),
            2
        );
        // Without a tag, -9999 is a height.
        let (t, _) = read(&strips(5, 3, Px::F32, geo_tags(), hole)).unwrap();
        assert_eq!((t.filled_cells(), t.stats().min), (0, -9999.0));
        // Infinite pixels are errors unless they are the NODATA value.
        let inf = |c: usize, r: usize| if (c, r) == (1, 2) { f64::INFINITY } else { 1.0 };
        let e = read(&strips(5, 3, Px::F32, geo_tags(), inf)).unwrap_err();
        assert!(
            e.to_string()
                .contains("the height at file row 3, column 2 is inf m"),
            "{e}"
        );
        let mut geo_inf = geo_tags();
        geo_inf.push((42113, Val::Ascii("inf".into())));
        assert_eq!(
            read(&strips(5, 3, Px::F32, geo_inf, inf))
                .unwrap()
                .0
                .filled_cells(),
            1
        );
        let e = read(&strips(5, 3, Px::F64, geo_tags(), |_, _| 1e300)).unwrap_err();
        assert!(
            e.to_string().contains("file row 1, column 1 is 1e300 m"),
            "{e}"
        );
        // All NODATA; a NODATA tag that is not a number.
        let e = read(&strips(5, 3, Px::F32, geo.clone(), |_, _| -9999.0)).unwrap_err();
        assert!(matches!(e, TerrainError::NoValidCells { cells: 15 }), "{e}");
        let mut geo_bad = geo_tags();
        geo_bad.push((42113, Val::Ascii("none".into())));
        let e = read(&strips(5, 3, Px::F32, geo_bad, pattern)).unwrap_err();
        assert!(
            e.to_string()
                .contains("GDAL_NODATA \"none\" is not a number"),
            "{e}"
        );
    }

    #[test]
    fn unsupported_layouts() {
        let mut tags = base_tags(4, 4, Px::U8, 1);
        tags[4] = (262, Val::Short(vec![2])); // RGB
        tags[5] = (277, Val::Short(vec![3]));
        tags[2] = (258, Val::Short(vec![8, 8, 8]));
        tags.push((278, Val::Long(vec![4])));
        tags.extend(geo_tags());
        let e = read(&tiff_file(tags, &[vec![0; 48]], false)).unwrap_err();
        assert!(matches!(e, TerrainError::Unsupported { .. }), "{e}");
        // Two bands.
        let mut tags = base_tags(4, 4, Px::U8, 1);
        tags[5] = (277, Val::Short(vec![2]));
        tags[2] = (258, Val::Short(vec![8, 8]));
        tags.push((278, Val::Long(vec![4])));
        tags.extend(geo_tags());
        let e = read(&tiff_file(tags, &[vec![0; 32]], false)).unwrap_err();
        assert!(e.to_string().contains("2 samples per pixel"), "{e}");
        // WhiteIsZero.
        let mut tags = base_tags(4, 4, Px::U8, 1);
        tags[4] = (262, Val::Short(vec![0]));
        tags.push((278, Val::Long(vec![4])));
        tags.extend(geo_tags());
        let e = read(&tiff_file(tags, &[vec![0; 16]], false)).unwrap_err();
        assert!(e.to_string().contains("WhiteIsZero"), "{e}");
        // 1 x N is not a grid.
        let e = read(&strips(1, 5, Px::U8, geo_tags(), pattern)).unwrap_err();
        assert!(matches!(e, TerrainError::InvalidGrid(_)), "{e}");
        // Absurd tiles.
        let mut tags = base_tags(4, 4, Px::U8, 1);
        tags.push((322, Val::Long(vec![1 << 30])));
        tags.push((323, Val::Long(vec![16])));
        tags.extend(geo_tags());
        let e = read(&tiff_file(tags, &[vec![0; 16]], true)).unwrap_err();
        assert!(e.to_string().contains("TileWidth"), "{e}");
    }

    #[test]
    fn size_limits_fail_before_decoding() {
        // A hand-written header declaring 100000 x 100000 float32 pixels in
        // a 4-byte strip: refused on the declared size alone.
        let huge = |w: u32, h: u32| {
            let mut tags = base_tags(w, h, Px::F32, 1);
            tags.push((278, Val::Long(vec![h])));
            tags.extend(geo_tags());
            tiff_file(tags, &[vec![0; 4]], false)
        };
        let bytes = huge(100_000, 100_000);
        assert!(bytes.len() < 400, "{}", bytes.len());
        let e = read(&bytes).unwrap_err();
        assert!(
            matches!(
                e,
                TerrainError::TooManyCells {
                    cells: 10_000_000_000,
                    limit: 25_000_000
                }
            ),
            "{e}"
        );
        let e = read(&huge(u32::MAX, u32::MAX)).unwrap_err();
        assert!(e.is_limit(), "{e}");
        // Under the limit but with the pixel data missing: a clear error, no
        // big allocation beyond the declared (allowed) size.
        let e = read(&huge(2000, 1000)).unwrap_err();
        assert!(matches!(e, TerrainError::Format { .. }), "{e}");
        // Custom limits on a real file.
        let bytes = data("olinda_dem_utm25s.tif");
        let tight = ReadLimits {
            max_cells: 12_000,
            max_bytes: 1 << 20,
        };
        assert!(matches!(
            read_geotiff(&bytes, "o", &tight),
            Err(TerrainError::TooManyCells {
                cells: 12_321,
                limit: 12_000
            })
        ));
        let short = ReadLimits {
            max_cells: 1 << 20,
            max_bytes: 1000,
        };
        assert!(matches!(
            read_geotiff(&bytes, "o", &short),
            Err(TerrainError::TooManyBytes { limit: 1000 })
        ));
    }

    #[test]
    fn corrupt_input_is_an_error_not_a_panic() {
        for bad in [
            &b""[..],
            b"II",
            b"II*\0",
            b"MM\0*\0\0\0\x08",
            b"GIF89a..........",
            b"II*\0\xff\xff\xff\xff",
            &[0u8; 64][..],
        ] {
            assert!(
                matches!(read(bad), Err(TerrainError::Format { .. })),
                "{bad:?}"
            );
        }
        let e = read(b"PK\x03\x04 not a tiff").unwrap_err();
        assert!(e.to_string().contains("not a TIFF"), "{e}");
        let olinda = data("olinda_dem_utm25s.tif");
        // Every truncation of the header and IFD region, then coarser steps.
        let ifd_end = 1200.min(olinda.len());
        let cuts = (0..ifd_end).chain((ifd_end..olinda.len()).step_by(97));
        for n in cuts {
            assert!(read(&olinda[..n]).is_err(), "truncated to {n} bytes");
        }
        // Random byte mutations: any result but a panic.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let mut oks = 0;
        for _ in 0..400 {
            let mut m = olinda.clone();
            for _ in 0..rng.random_range(1..8) {
                // Mostly in the header/IFD (the first 400 bytes and the last 400).
                let i = if rng.random_bool(0.5) {
                    rng.random_range(0..400)
                } else {
                    rng.random_range(m.len() - 400..m.len())
                };
                m[i] = rng.random();
            }
            if let Ok((t, _)) = read(&m) {
                assert!(t.heights().iter().all(|h| h.is_finite()));
                oks += 1;
            }
        }
        assert!(oks > 0, "some harmless mutations should still read");
        // Pure noise.
        for len in [8usize, 100, 5000] {
            let mut noise: Vec<u8> = (0..len).map(|_| rng.random()).collect();
            noise[..4].copy_from_slice(b"II*\0");
            assert!(read(&noise).is_err());
        }
    }

    #[test]
    fn heights_outside_the_physical_range_name_the_file_cell() {
        for (px, bad) in [(Px::F32, 50_000.0), (Px::F64, 1e300), (Px::I32, -20_000.0)] {
            let tif = strips(5, 4, px, geo_tags(), |c, r| {
                if (c, r) == (3, 1) {
                    bad
                } else {
                    pattern(c, r)
                }
            });
            let e = read(&tif).unwrap_err();
            // Named as the file stores it: row 2 from the top, column 4.
            assert!(e.to_string().contains("file row 2, column 4"), "{bad}: {e}");
        }
    }
}
