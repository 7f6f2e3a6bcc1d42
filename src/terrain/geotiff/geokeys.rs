//! The GeoKey directory and the CRS it describes.

use super::{invalid, unsupported, USER_DEFINED};
use crate::terrain::crs::{
    datum_ellipsoid, ellipsoid_from_epsg, utm_from_name, utm_from_tm, CrsKind, Ellipsoid,
    GeoReference, LinearUnit,
};
use crate::terrain::error::TerrainError;

// GeoKey ids.
pub(super) const GT_MODEL_TYPE: u16 = 1024;
pub(super) const GT_RASTER_TYPE: u16 = 1025;
pub(super) const GT_CITATION: u16 = 1026;
pub(super) const GEOGRAPHIC_TYPE: u16 = 2048;
pub(super) const GEOG_CITATION: u16 = 2049;
pub(super) const GEOG_GEODETIC_DATUM: u16 = 2050;
pub(super) const GEOG_ANGULAR_UNITS: u16 = 2054;
pub(super) const GEOG_ELLIPSOID: u16 = 2056;
pub(super) const GEOG_SEMI_MAJOR_AXIS: u16 = 2057;
pub(super) const GEOG_SEMI_MINOR_AXIS: u16 = 2058;
pub(super) const GEOG_INV_FLATTENING: u16 = 2059;
pub(super) const PROJECTED_CS_TYPE: u16 = 3072;
pub(super) const PCS_CITATION: u16 = 3073;
pub(super) const PROJECTION: u16 = 3074;
pub(super) const PROJ_COORD_TRANS: u16 = 3075;
pub(super) const PROJ_LINEAR_UNITS: u16 = 3076;
pub(super) const PROJ_NAT_ORIGIN_LONG: u16 = 3080;
pub(super) const PROJ_NAT_ORIGIN_LAT: u16 = 3081;
pub(super) const PROJ_FALSE_EASTING: u16 = 3082;
pub(super) const PROJ_FALSE_NORTHING: u16 = 3083;
pub(super) const PROJ_CENTER_LONG: u16 = 3088;
pub(super) const PROJ_SCALE_AT_NAT_ORIGIN: u16 = 3092;

// TIFF tags of the GeoKey directory's value arrays.
pub(super) const TAG_GEO_KEY_DIRECTORY: u16 = 34735;
pub(super) const TAG_GEO_DOUBLE_PARAMS: u16 = 34736;
pub(super) const TAG_GEO_ASCII_PARAMS: u16 = 34737;

/// One GeoKey's value.
#[derive(Debug)]
pub(super) enum KeyValue {
    Shorts(Vec<u16>),
    Doubles(Vec<f64>),
    Ascii(String),
}

/// The GeoKey directory, resolved against its value arrays.
#[derive(Debug, Default)]
pub(super) struct GeoKeys {
    keys: Vec<(u16, KeyValue)>,
}

impl GeoKeys {
    pub(super) fn parse(
        dir: &[u16],
        doubles: &[f64],
        ascii: &str,
    ) -> Result<GeoKeys, TerrainError> {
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

    pub(super) fn short(&self, id: u16) -> Option<u16> {
        match self.get(id)? {
            KeyValue::Shorts(v) => v.first().copied(),
            _ => None,
        }
    }

    /// An EPSG code: present and neither 0 nor user-defined.
    pub(super) fn code(&self, id: u16) -> Option<u32> {
        self.short(id)
            .filter(|&c| c != 0 && c != USER_DEFINED)
            .map(u32::from)
    }

    pub(super) fn double(&self, id: u16) -> Option<f64> {
        match self.get(id)? {
            KeyValue::Doubles(v) => v.first().copied().filter(|x| x.is_finite()),
            _ => None,
        }
    }

    pub(super) fn ascii(&self, id: u16) -> Option<&str> {
        match self.get(id)? {
            KeyValue::Ascii(s) if !s.is_empty() => Some(s),
            _ => None,
        }
    }
}

/// GeoAscii text for descriptions: `|` separators and control characters
/// removed, at most 200 characters.
pub(super) fn clean_text(s: &str) -> String {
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
pub(super) fn crs_from_keys(k: &GeoKeys) -> GeoReference {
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
