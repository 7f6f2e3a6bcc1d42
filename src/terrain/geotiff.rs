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
//! gets a CRS of kind [`CrsKind::Unknown`].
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

mod lzw;

use std::io::Cursor;
use std::panic::{catch_unwind, AssertUnwindSafe};

use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::{PhotometricInterpretation, Tag};
use tiff::{ColorType, TiffError};

use super::asc::ReadLimits;
use super::crs::{
    datum_ellipsoid, ellipsoid_from_epsg, utm_from_name, utm_from_tm, CrsKind, Ellipsoid,
    GeoReference, LinearUnit,
};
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

// GeoKey ids.
const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GT_CITATION: u16 = 1026;
const GEOGRAPHIC_TYPE: u16 = 2048;
const GEOG_CITATION: u16 = 2049;
const GEOG_GEODETIC_DATUM: u16 = 2050;
const GEOG_ANGULAR_UNITS: u16 = 2054;
const GEOG_ELLIPSOID: u16 = 2056;
const GEOG_SEMI_MAJOR_AXIS: u16 = 2057;
const GEOG_SEMI_MINOR_AXIS: u16 = 2058;
const GEOG_INV_FLATTENING: u16 = 2059;
const PROJECTED_CS_TYPE: u16 = 3072;
const PCS_CITATION: u16 = 3073;
const PROJECTION: u16 = 3074;
const PROJ_COORD_TRANS: u16 = 3075;
const PROJ_LINEAR_UNITS: u16 = 3076;
const PROJ_NAT_ORIGIN_LONG: u16 = 3080;
const PROJ_NAT_ORIGIN_LAT: u16 = 3081;
const PROJ_FALSE_EASTING: u16 = 3082;
const PROJ_FALSE_NORTHING: u16 = 3083;
const PROJ_CENTER_LONG: u16 = 3088;
const PROJ_SCALE_AT_NAT_ORIGIN: u16 = 3092;

// TIFF tags of the GeoKey directory's value arrays.
const TAG_GEO_KEY_DIRECTORY: u16 = 34735;
const TAG_GEO_DOUBLE_PARAMS: u16 = 34736;
const TAG_GEO_ASCII_PARAMS: u16 = 34737;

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

fn tiff_error(context: &str, e: TiffError) -> TerrainError {
    match e {
        TiffError::UnsupportedError(u) => unsupported(format!("{context}: {u}")),
        TiffError::LimitsExceeded => invalid(format!(
            "{context}: a strip, tile or tag is larger than the file or the cell limit allows"
        )),
        other => invalid(format!("{context}: {other}")),
    }
}

/// Runs a step of the `tiff` decoder, turning a panic inside it (a decoder
/// bug on hostile input) into an error rather than taking the caller down.
fn guarded<T>(context: &str, f: impl FnOnce() -> Result<T, TiffError>) -> Result<T, TerrainError> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(tiff_error(context, e)),
        Err(_) => Err(invalid(format!(
            "{context}: the TIFF decoder failed (corrupt file)"
        ))),
    }
}

/// A tag's numbers as f64, whatever numeric type the writer used.
fn numbers(v: tiff::decoder::ifd::Value) -> Option<Vec<f64>> {
    use tiff::decoder::ifd::Value as V;
    fn one(v: &V) -> Option<f64> {
        Some(match *v {
            V::Double(x) => x,
            V::Float(x) => f64::from(x),
            V::Byte(x) => f64::from(x),
            V::Short(x) => f64::from(x),
            V::Unsigned(x) => f64::from(x),
            V::SignedShort(x) => f64::from(x),
            V::Signed(x) => f64::from(x),
            _ => return None,
        })
    }
    match v {
        V::List(items) => items.iter().map(one).collect(),
        other => one(&other).map(|x| vec![x]),
    }
}

/// Reads an optional tag through the guard; a tag that is present but
/// unreadable is an error naming it.
fn tag<T>(
    decoder: &mut Decoder<Cursor<&[u8]>>,
    tag: Tag,
    what: &str,
    convert: impl FnOnce(tiff::decoder::ifd::Value) -> Option<T>,
) -> Result<Option<T>, TerrainError> {
    let context = format!("reading {what}");
    match guarded(&context, || decoder.find_tag(tag))? {
        None => Ok(None),
        Some(v) => convert(v)
            .map(Some)
            .ok_or_else(|| invalid(format!("{what} has values of the wrong type"))),
    }
}

/// One GeoKey's value.
#[derive(Debug)]
enum KeyValue {
    Shorts(Vec<u16>),
    Doubles(Vec<f64>),
    Ascii(String),
}

/// The GeoKey directory, resolved against its value arrays.
#[derive(Debug, Default)]
struct GeoKeys {
    keys: Vec<(u16, KeyValue)>,
}

impl GeoKeys {
    fn parse(dir: &[u16], doubles: &[f64], ascii: &str) -> Result<GeoKeys, TerrainError> {
        let bad = |m: String| invalid(format!("GeoKeyDirectoryTag: {m}"));
        if dir.len() < 4 {
            return Err(bad(format!(
                "{} values, a directory needs at least 4",
                dir.len()
            )));
        }
        if dir[0] != 1 {
            return Err(unsupported(format!(
                "GeoKey directory version {} (expected 1)",
                dir[0]
            )));
        }
        let n = usize::from(dir[3]);
        if dir.len() < 4 + 4 * n {
            return Err(bad(format!(
                "declares {n} keys but holds only {} values",
                dir.len()
            )));
        }
        let mut keys = Vec::with_capacity(n);
        for entry in dir[4..4 + 4 * n].chunks_exact(4) {
            let (id, location, count, offset) = (
                entry[0],
                entry[1],
                usize::from(entry[2]),
                usize::from(entry[3]),
            );
            let range = offset..offset + count;
            let value = match location {
                0 => KeyValue::Shorts(vec![entry[3]]),
                TAG_GEO_KEY_DIRECTORY => KeyValue::Shorts(
                    dir.get(range)
                        .ok_or_else(|| bad(format!("key {id} points past the directory")))?
                        .to_vec(),
                ),
                TAG_GEO_DOUBLE_PARAMS => KeyValue::Doubles(
                    doubles
                        .get(range)
                        .ok_or_else(|| bad(format!("key {id} points past GeoDoubleParamsTag")))?
                        .to_vec(),
                ),
                TAG_GEO_ASCII_PARAMS => {
                    let s = ascii
                        .get(range)
                        .ok_or_else(|| bad(format!("key {id} points past GeoAsciiParamsTag")))?;
                    KeyValue::Ascii(clean_text(s))
                }
                _ => continue, // stored in a tag this reader does not know: ignored
            };
            if !keys.iter().any(|(k, _)| *k == id) {
                keys.push((id, value));
            }
        }
        Ok(GeoKeys { keys })
    }

    fn get(&self, id: u16) -> Option<&KeyValue> {
        self.keys.iter().find(|(k, _)| *k == id).map(|(_, v)| v)
    }

    fn short(&self, id: u16) -> Option<u16> {
        match self.get(id)? {
            KeyValue::Shorts(v) => v.first().copied(),
            _ => None,
        }
    }

    /// An EPSG code: present and neither 0 nor user-defined.
    fn code(&self, id: u16) -> Option<u32> {
        self.short(id)
            .filter(|&c| c != 0 && c != USER_DEFINED)
            .map(u32::from)
    }

    fn double(&self, id: u16) -> Option<f64> {
        match self.get(id)? {
            KeyValue::Doubles(v) => v.first().copied().filter(|x| x.is_finite()),
            _ => None,
        }
    }

    fn ascii(&self, id: u16) -> Option<&str> {
        match self.get(id)? {
            KeyValue::Ascii(s) if !s.is_empty() => Some(s),
            _ => None,
        }
    }
}

/// GeoAscii text for descriptions: `|` separators and control characters
/// removed, at most 200 characters.
fn clean_text(s: &str) -> String {
    let s: String = s
        .trim_end_matches(['|', '\0'])
        .chars()
        .map(|c| if c == '|' { ';' } else { c })
        .filter(|c| !c.is_control())
        .take(200)
        .collect();
    s.trim().to_string()
}

/// The CRS described by the GeoKeys.
fn crs_from_keys(k: &GeoKeys) -> GeoReference {
    let kind = match k.short(GT_MODEL_TYPE) {
        Some(1) => CrsKind::Projected,
        Some(2) => CrsKind::Geographic,
        Some(_) => CrsKind::Unknown,
        None if k.short(PROJECTED_CS_TYPE).is_some() => CrsKind::Projected,
        None if k.short(GEOGRAPHIC_TYPE).is_some() => CrsKind::Geographic,
        None => CrsKind::Unknown,
    };
    let geographic_epsg = k.code(GEOGRAPHIC_TYPE);
    let mut datum_epsg = k.code(GEOG_GEODETIC_DATUM);
    if datum_epsg.is_none() {
        datum_epsg = geographic_epsg
            .map(GeoReference::from_epsg)
            .and_then(|g| g.datum_epsg);
    }
    let ellipsoid = k
        .code(GEOG_ELLIPSOID)
        .and_then(ellipsoid_from_epsg)
        .or_else(|| {
            let a = k.double(GEOG_SEMI_MAJOR_AXIS).filter(|&a| a > 0.0)?;
            let rf = match (
                k.double(GEOG_INV_FLATTENING),
                k.double(GEOG_SEMI_MINOR_AXIS),
            ) {
                (Some(rf), _) if rf >= 0.0 => rf,
                (_, Some(b)) if b > 0.0 && b < a => a / (a - b),
                (_, Some(b)) if b == a => 0.0,
                _ => return None,
            };
            Some(Ellipsoid {
                semi_major_m: a,
                inverse_flattening: rf,
            })
        })
        .or_else(|| datum_epsg.and_then(datum_ellipsoid));
    let geog_citation = k.ascii(GEOG_CITATION).map(|s| {
        // GDAL's "GCS Name = GDA94;Datum = ...": the name part.
        s.strip_prefix("GCS Name = ")
            .map(|r| r.split(';').next().unwrap_or(r).trim().to_string())
            .unwrap_or_else(|| s.to_string())
    });
    let citation = match kind {
        CrsKind::Geographic => k.ascii(GT_CITATION).map(str::to_string).or(geog_citation),
        _ => k
            .ascii(GT_CITATION)
            .or_else(|| k.ascii(PCS_CITATION))
            .map(str::to_string),
    };
    let on_what = || match (datum_epsg, ellipsoid) {
        (Some(d), _) => format!("datum {d}"),
        (None, Some(e)) => format!("ellipsoid a={} rf={}", e.semi_major_m, e.inverse_flattening),
        (None, None) => "an unspecified datum".to_string(),
    };
    let with_citation = |detail: String| match &citation {
        Some(c) => format!("{c} ({detail})"),
        None => detail,
    };
    match kind {
        CrsKind::Projected => {
            let units_key = k.short(PROJ_LINEAR_UNITS);
            if let Some(code) = k.code(PROJECTED_CS_TYPE) {
                let mut g = GeoReference::from_epsg(code);
                if g.kind == CrsKind::Unknown {
                    g.kind = CrsKind::Projected;
                    g.units = match units_key {
                        Some(9001) => LinearUnit::Metre,
                        _ => LinearUnit::Unknown,
                    };
                    g.description = with_citation(format!("EPSG:{code}"));
                    g.datum_epsg = datum_epsg;
                    g.geographic_epsg = geographic_epsg;
                    g.ellipsoid = ellipsoid;
                }
                return g;
            }
            let projection = k.short(PROJECTION);
            let zone = match projection {
                Some(p @ 16001..=16060) => Some(((p - 16000) as u8, false)),
                Some(p @ 16101..=16160) => Some(((p - 16100) as u8, true)),
                _ => None,
            }
            .or_else(|| {
                // Transverse Mercator (ProjCoordTransGeoKey 1) with UTM parameters.
                (k.short(PROJ_COORD_TRANS) == Some(1)).then_some(())?;
                utm_from_tm(
                    k.double(PROJ_NAT_ORIGIN_LONG)
                        .or_else(|| k.double(PROJ_CENTER_LONG))?,
                    k.double(PROJ_NAT_ORIGIN_LAT).unwrap_or(0.0),
                    k.double(PROJ_SCALE_AT_NAT_ORIGIN)?,
                    k.double(PROJ_FALSE_EASTING)?,
                    k.double(PROJ_FALSE_NORTHING)?,
                )
            })
            .or_else(|| {
                let (z, south) = utm_from_name(citation.as_deref()?)?;
                Some((z, south?))
            });
            let units = match (units_key, zone) {
                (Some(9001), _) | (None, Some(_)) => LinearUnit::Metre,
                _ => LinearUnit::Unknown,
            };
            let detail = match zone {
                Some((z, s)) => format!(
                    "user-defined: UTM zone {z}{} on {}",
                    if s { 'S' } else { 'N' },
                    on_what()
                ),
                None => match projection {
                    Some(p) if p != USER_DEFINED => {
                        format!("user-defined: projection {p} on {}", on_what())
                    }
                    _ => format!("user-defined projection on {}", on_what()),
                },
            };
            GeoReference {
                epsg: None,
                kind,
                description: with_citation(detail),
                units,
                utm_zone: zone.map(|z| z.0),
                south: zone.is_some_and(|z| z.1),
                datum_epsg,
                geographic_epsg,
                ellipsoid,
                proj: None,
                row_spacing: None,
            }
        }
        CrsKind::Geographic => {
            let units = match k.short(GEOG_ANGULAR_UNITS) {
                None | Some(9102) | Some(9122) => LinearUnit::Degree,
                Some(_) => LinearUnit::Unknown,
            };
            let mut g = match geographic_epsg {
                Some(code) => {
                    let mut g = GeoReference::from_epsg(code);
                    if g.kind == CrsKind::Unknown {
                        g.description = with_citation(format!("EPSG:{code}"));
                    }
                    g
                }
                None => GeoReference {
                    description: with_citation(format!("user-defined geographic on {}", on_what())),
                    ..GeoReference::unknown("")
                },
            };
            g.kind = CrsKind::Geographic;
            g.units = units;
            g.geographic_epsg = geographic_epsg;
            g.datum_epsg = g.datum_epsg.or(datum_epsg);
            g.ellipsoid = g.ellipsoid.or(ellipsoid);
            g
        }
        CrsKind::Unknown => {
            let model = k
                .short(GT_MODEL_TYPE)
                .map_or("no model type".to_string(), |m| format!("model type {m}"));
            GeoReference::unknown(with_citation(format!("GeoTIFF with {model}")))
        }
    }
}

/// Raster coordinates (I, J) to model coordinates: `x = a·I + c`,
/// `y = e·J + f` (no rotation).
#[derive(Clone, Copy, Debug)]
struct Affine {
    a: f64,
    c: f64,
    e: f64,
    f: f64,
}

fn affine(
    scale: Option<Vec<f64>>,
    tiepoints: Option<Vec<f64>>,
    transform: Option<Vec<f64>>,
) -> Result<Affine, TerrainError> {
    let t = match (scale, tiepoints, transform) {
        (Some(s), Some(tp), _) => {
            if s.len() < 2 {
                return Err(invalid(format!("ModelPixelScaleTag has {} values, needs 3", s.len())));
            }
            if tp.len() < 6 || tp.len() % 6 != 0 {
                return Err(invalid(format!(
                    "ModelTiepointTag has {} values, needs a multiple of 6",
                    tp.len()
                )));
            }
            if tp.len() > 6 {
                return Err(unsupported(format!(
                    "{} tie points (ground control points); only one tie point with a pixel scale is supported",
                    tp.len() / 6
                )));
            }
            let (sx, sy) = (s[0], s[1]);
            let (i, j, x, y) = (tp[0], tp[1], tp[3], tp[4]);
            Affine {
                a: sx,
                c: x - i * sx,
                e: -sy,
                f: y + j * sy,
            }
        }
        (_, _, Some(m)) => {
            if m.len() != 16 {
                return Err(invalid(format!(
                    "ModelTransformationTag has {} values, needs 16",
                    m.len()
                )));
            }
            let size = m[0].abs().max(m[5].abs());
            if !(m[1].abs() <= 1e-12 * size && m[4].abs() <= 1e-12 * size) {
                return Err(unsupported(format!(
                    "ModelTransformationTag rotates or shears the grid (terms {} and {}); only north-up grids are supported",
                    m[1], m[4]
                )));
            }
            Affine {
                a: m[0],
                c: m[3],
                e: m[5],
                f: m[7],
            }
        }
        _ => {
            return Err(unsupported(
                "the TIFF has no geo-referencing: neither ModelPixelScaleTag with ModelTiepointTag nor ModelTransformationTag",
            ))
        }
    };
    if ![t.a, t.c, t.e, t.f].iter().all(|v| v.is_finite()) || t.a == 0.0 || t.e == 0.0 {
        return Err(invalid(format!(
            "degenerate geo-referencing: pixel size ({}, {}), offset ({}, {})",
            t.a, -t.e, t.c, t.f
        )));
    }
    Ok(t)
}

/// The NODATA rule of the module doc.
struct Nodata {
    value: Option<f64>,
    integer: bool,
}

impl Nodata {
    /// The height of a pixel value: NaN for NODATA, `None` when invalid.
    #[inline]
    fn height(&self, v: f64) -> Option<f32> {
        let is_nodata = v.is_nan()
            || match self.value {
                Some(nd) if self.integer => v == nd,
                Some(nd) => v == nd || (v as f32) == (nd as f32),
                None => false,
            }
            || (v.is_finite() && v <= NODATA_FLOOR);
        if is_nodata {
            Some(f32::NAN)
        } else if v.is_finite() && v.abs() <= f64::from(f32::MAX) {
            Some(v as f32)
        } else {
            None
        }
    }
}

/// A pixel no height can be (infinite, or beyond f32), as the file stores it.
fn bad_pixel(index: usize, cols: usize, value: f64) -> TerrainError {
    TerrainError::HeightOutOfRange {
        cell: super::error::Cell::File {
            row: index / cols + 1,
            column: index % cols + 1,
        },
        value,
    }
}

/// Heights (NaN = NODATA) in file order from the decoded samples.
fn heights_of(
    data: DecodingResult,
    cols: usize,
    nodata: Option<f64>,
) -> Result<Vec<f32>, TerrainError> {
    fn convert<T: Copy>(
        v: &[T],
        cols: usize,
        rule: &Nodata,
        f: impl Fn(T) -> f64,
    ) -> Result<Vec<f32>, TerrainError> {
        v.iter()
            .enumerate()
            .map(|(i, &x)| {
                let x = f(x);
                rule.height(x).ok_or_else(|| bad_pixel(i, cols, x))
            })
            .collect()
    }
    let rule = &Nodata {
        value: nodata,
        integer: !matches!(
            data,
            DecodingResult::F16(_) | DecodingResult::F32(_) | DecodingResult::F64(_)
        ),
    };
    match data {
        DecodingResult::F32(mut v) => {
            // In place: no second buffer for the common case.
            for (i, x) in v.iter_mut().enumerate() {
                let d = f64::from(*x);
                *x = rule.height(d).ok_or_else(|| bad_pixel(i, cols, d))?;
            }
            Ok(v)
        }
        DecodingResult::F64(v) => convert(&v, cols, rule, |x| x),
        DecodingResult::F16(v) => convert(&v, cols, rule, |x| f64::from(x.to_f32())),
        DecodingResult::U8(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I8(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U16(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I16(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U32(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::I32(v) => convert(&v, cols, rule, f64::from),
        DecodingResult::U64(_) | DecodingResult::I64(_) => {
            Err(unsupported("64-bit integer samples are not supported"))
        }
    }
}

/// Reverses the row order and/or the order within rows of a row-major grid.
fn reorient(h: &mut [f32], cols: usize, rows: usize, flip_rows: bool, flip_cols: bool) {
    if flip_rows {
        for r in 0..rows / 2 {
            let (top, bottom) = h.split_at_mut((rows - 1 - r) * cols);
            top[r * cols..(r + 1) * cols].swap_with_slice(&mut bottom[..cols]);
        }
    }
    if flip_cols {
        for row in h.chunks_exact_mut(cols) {
            row.reverse();
        }
    }
}

/// Decodes an LZW-compressed raster with [`lzw::decode_image`] after the
/// `tiff` crate failed on it; `None` when the file is not LZW or that fails
/// too (the caller then reports the crate's error).
fn lzw_fallback(
    decoder: &mut Decoder<Cursor<&[u8]>>,
    bytes: &[u8],
    width: u32,
    height: u32,
    color: &ColorType,
) -> Option<DecodingResult> {
    let mut short = |t: Tag, default: u16| match tag(decoder, t, "", |v| v.into_u16().ok()) {
        Ok(v) => Some(v.unwrap_or(default)),
        Err(_) => None,
    };
    if short(Tag::Compression, 1)? != 5 {
        return None;
    }
    let predictor = short(Tag::Predictor, 1)?;
    let format = short(Tag::SampleFormat, 1)?;
    let bits = color.bit_depth();
    let mut long = |t: Tag| tag(decoder, t, "", |v| v.into_u32().ok()).ok().flatten();
    let tiled = long(Tag::TileWidth).is_some();
    let (chunk_w, chunk_h) = if tiled {
        (long(Tag::TileWidth)?, long(Tag::TileLength)?)
    } else {
        (width, long(Tag::RowsPerStrip).unwrap_or(height).min(height))
    };
    let (off_tag, count_tag) = if tiled {
        (Tag::TileOffsets, Tag::TileByteCounts)
    } else {
        (Tag::StripOffsets, Tag::StripByteCounts)
    };
    let mut vec = |t: Tag| {
        tag(decoder, t, "", |v| v.into_u64_vec().ok())
            .ok()
            .flatten()
    };
    let layout = lzw::Layout {
        width: width as usize,
        height: height as usize,
        chunk_w: chunk_w as usize,
        chunk_h: chunk_h as usize,
        tiled,
        sample_bytes: usize::from(bits / 8),
        big_endian: bytes.starts_with(b"MM"),
        predictor,
        offsets: vec(off_tag)?,
        counts: vec(count_tag)?,
    };
    let raw = lzw::decode_image(bytes, &layout).ok()?;
    fn typed<const N: usize, T>(raw: &[u8], f: fn([u8; N]) -> T) -> Vec<T> {
        raw.chunks_exact(N)
            .map(|c| {
                let mut a = [0u8; N];
                a.copy_from_slice(c);
                f(a)
            })
            .collect()
    }
    Some(match (bits, format) {
        (8, 1) => DecodingResult::U8(raw),
        (8, 2) => DecodingResult::I8(typed(&raw, i8::from_ne_bytes)),
        (16, 1) => DecodingResult::U16(typed(&raw, u16::from_ne_bytes)),
        (16, 2) => DecodingResult::I16(typed(&raw, i16::from_ne_bytes)),
        (32, 1) => DecodingResult::U32(typed(&raw, u32::from_ne_bytes)),
        (32, 2) => DecodingResult::I32(typed(&raw, i32::from_ne_bytes)),
        (32, 3) => DecodingResult::F32(typed(&raw, f32::from_ne_bytes)),
        (64, 3) => DecodingResult::F64(typed(&raw, f64::from_ne_bytes)),
        _ => return None,
    })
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

    #[derive(Clone)]
    enum Val {
        Short(Vec<u16>),
        Long(Vec<u32>),
        Double(Vec<f64>),
        Ascii(String),
    }

    /// A little-endian classic TIFF: header, the chunks, then the IFD with
    /// its out-of-line values. Strip/tile offsets and byte counts are added.
    fn tiff_file(mut tags: Vec<(u16, Val)>, chunks: &[Vec<u8>], tiled: bool) -> Vec<u8> {
        let mut out = b"II*\0\0\0\0\0".to_vec();
        let mut offsets = Vec::new();
        for c in chunks {
            offsets.push(out.len() as u32);
            out.extend_from_slice(c);
        }
        let (off_tag, count_tag) = if tiled { (324, 325) } else { (273, 279) };
        tags.push((off_tag, Val::Long(offsets)));
        tags.push((
            count_tag,
            Val::Long(chunks.iter().map(|c| c.len() as u32).collect()),
        ));
        tags.sort_by_key(|t| t.0);
        if out.len() % 2 == 1 {
            out.push(0);
        }
        let ifd = out.len();
        out[4..8].copy_from_slice(&(ifd as u32).to_le_bytes());
        let mut extra_at = ifd + 2 + 12 * tags.len() + 4;
        let mut extra = Vec::new();
        out.extend_from_slice(&(tags.len() as u16).to_le_bytes());
        for (tag, v) in &tags {
            let (typ, count, bytes): (u16, usize, Vec<u8>) = match v {
                Val::Short(s) => (3, s.len(), s.iter().flat_map(|x| x.to_le_bytes()).collect()),
                Val::Long(s) => (4, s.len(), s.iter().flat_map(|x| x.to_le_bytes()).collect()),
                Val::Double(s) => (
                    12,
                    s.len(),
                    s.iter().flat_map(|x| x.to_le_bytes()).collect(),
                ),
                Val::Ascii(s) => {
                    let mut b = s.as_bytes().to_vec();
                    b.push(0);
                    (2, b.len(), b)
                }
            };
            out.extend_from_slice(&tag.to_le_bytes());
            out.extend_from_slice(&typ.to_le_bytes());
            out.extend_from_slice(&(count as u32).to_le_bytes());
            if bytes.len() <= 4 {
                let mut b = bytes.clone();
                b.resize(4, 0);
                out.extend_from_slice(&b);
            } else {
                out.extend_from_slice(&(extra_at as u32).to_le_bytes());
                extra.extend_from_slice(&bytes);
                extra_at += bytes.len();
                if extra_at % 2 == 1 {
                    extra.push(0);
                    extra_at += 1;
                }
            }
        }
        out.extend_from_slice(&0u32.to_le_bytes());
        out.extend_from_slice(&extra);
        out
    }

    /// Pixel type of a hand-made raster: (bits, SampleFormat, encoder).
    #[derive(Clone, Copy)]
    enum Px {
        U8,
        I16,
        U16,
        I32,
        F32,
        F64,
    }

    impl Px {
        fn bits_format(self) -> (u16, u16) {
            match self {
                Px::U8 => (8, 1),
                Px::I16 => (16, 2),
                Px::U16 => (16, 1),
                Px::I32 => (32, 2),
                Px::F32 => (32, 3),
                Px::F64 => (64, 3),
            }
        }

        fn encode(self, v: f64) -> Vec<u8> {
            match self {
                Px::U8 => vec![v as u8],
                Px::I16 => (v as i16).to_le_bytes().to_vec(),
                Px::U16 => (v as u16).to_le_bytes().to_vec(),
                Px::I32 => (v as i32).to_le_bytes().to_vec(),
                Px::F32 => (v as f32).to_le_bytes().to_vec(),
                Px::F64 => v.to_le_bytes().to_vec(),
            }
        }
    }

    /// Base tags of a single-band image.
    fn base_tags(cols: u32, rows: u32, px: Px, compression: u16) -> Vec<(u16, Val)> {
        let (bits, format) = px.bits_format();
        vec![
            (256, Val::Long(vec![cols])),
            (257, Val::Long(vec![rows])),
            (258, Val::Short(vec![bits])),
            (259, Val::Short(vec![compression])),
            (262, Val::Short(vec![1])),
            (277, Val::Short(vec![1])),
            (339, Val::Short(vec![format])),
        ]
    }

    /// Tie point (1000, 2000) at pixel (0, 0), 10 m pixels, WGS 84 / UTM 16N.
    fn geo_tags() -> Vec<(u16, Val)> {
        vec![
            (33550, Val::Double(vec![10.0, 10.0, 0.0])),
            (33922, Val::Double(vec![0.0, 0.0, 0.0, 1000.0, 2000.0, 0.0])),
            (
                34735,
                Val::Short(vec![
                    1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32616,
                ]),
            ),
        ]
    }

    /// File pixel value of the test rasters (file row 0 = north).
    fn pattern(c: usize, r: usize) -> f64 {
        (10 + c * 3 + r * 7) as f64
    }

    /// A strip-organised raster of `pattern` with 2 rows per strip.
    fn strips(
        cols: usize,
        rows: usize,
        px: Px,
        extra: Vec<(u16, Val)>,
        value: impl Fn(usize, usize) -> f64,
    ) -> Vec<u8> {
        let mut tags = base_tags(cols as u32, rows as u32, px, 1);
        tags.push((278, Val::Long(vec![2])));
        tags.extend(extra);
        let chunks: Vec<Vec<u8>> = (0..rows)
            .step_by(2)
            .map(|r0| {
                let mut chunk = Vec::new();
                for r in r0..(r0 + 2).min(rows) {
                    for c in 0..cols {
                        chunk.extend(px.encode(value(c, r)));
                    }
                }
                chunk
            })
            .collect();
        tiff_file(tags, &chunks, false)
    }

    /// PackBits literal runs of at most 128 bytes.
    fn packbits(data: &[u8]) -> Vec<u8> {
        data.chunks(128)
            .flat_map(|c| std::iter::once((c.len() - 1) as u8).chain(c.iter().copied()))
            .collect()
    }

    /// A tiled raster of `pattern` (16 x 16 tiles, edge tiles padded).
    fn tiles(cols: usize, rows: usize, px: Px, compression: u16) -> Vec<u8> {
        let mut tags = base_tags(cols as u32, rows as u32, px, compression);
        tags.push((322, Val::Long(vec![16])));
        tags.push((323, Val::Long(vec![16])));
        tags.extend(geo_tags());
        let mut chunks = Vec::new();
        for tr in 0..rows.div_ceil(16) {
            for tc in 0..cols.div_ceil(16) {
                let mut raw = Vec::new();
                for r in tr * 16..tr * 16 + 16 {
                    for c in tc * 16..tc * 16 + 16 {
                        let v = if r < rows && c < cols {
                            pattern(c, r)
                        } else {
                            0.0
                        };
                        raw.extend(px.encode(v));
                    }
                }
                chunks.push(match compression {
                    32773 => packbits(&raw),
                    5 => lzw::encode_literal(&raw),
                    // ZSTD (50000), as GDAL writes it: one zstd frame a tile.
                    50000 => zstd::encode_all(&raw[..], 3).unwrap(),
                    _ => raw,
                });
            }
        }
        tiff_file(tags, &chunks, true)
    }

    #[track_caller]
    fn check_pattern(t: &Terrain, cols: usize, rows: usize) {
        assert_eq!((t.cols(), t.rows()), (cols, rows));
        for r in 0..rows {
            for c in 0..cols {
                assert_eq!(
                    f64::from(t.height(c, rows - 1 - r)),
                    pattern(c, r),
                    "file ({c}, {r})"
                );
            }
        }
    }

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
