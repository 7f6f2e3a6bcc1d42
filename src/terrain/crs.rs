//! Coordinate reference systems of DEM grids, as read from their files.
//!
//! [`GeoReference`] records what a file says about its CRS: an EPSG code
//! when it names one, otherwise the parameters of the user-defined system
//! the readers understand (UTM zones on a datum or ellipsoid), so a later
//! step can build a projection from it ([`GeoReference::implied_epsg`],
//! [`GeoReference::proj_string`]). Nothing here projects coordinates.
//!
//! Sources: GeoTIFF GeoKeys (`geotiff`), SRTM tiles (always WGS 84
//! geographic, `hgt`) and ESRI `.prj` / OGC WKT text
//! ([`GeoReference::from_wkt`]), which accepts WKT1 (`PROJCS`, `GEOGCS`,
//! `AUTHORITY`, ESRI spellings) and the common WKT2 keywords (`PROJCRS`,
//! `GEOGCRS`, `BASEGEOGCRS`, `CONVERSION`, `ID`, `LENGTHUNIT`). A projected
//! WKT that names neither an EPSG code nor a UTM zone (an ESRI `.prj` of a
//! Lambert, Albers or State Plane grid) keeps the PROJ string of its
//! parameters ([`GeoReference::proj`], through `proj4wkt`).

use serde::Serialize;

use super::error::TerrainError;

/// What kind of coordinates a grid's x and y are.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum CrsKind {
    /// Projected (easting, northing), usually metres.
    Projected,
    /// Geographic (longitude, latitude), degrees.
    Geographic,
    /// Not known (no CRS in the file, or one the readers do not understand).
    Unknown,
}

/// Unit of the grid's x/y coordinates (and so of its cell size).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearUnit {
    /// Metres.
    Metre,
    /// Degrees of longitude/latitude (geographic grids: NOT metres).
    Degree,
    /// Anything else (feet, radians, ...) or not stated.
    Unknown,
}

/// A reference ellipsoid given by its parameters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ellipsoid {
    /// Semi-major axis (m).
    pub semi_major_m: f64,
    /// Inverse flattening `a / (a - b)`.
    pub inverse_flattening: f64,
}

/// The coordinate reference system of a grid, as described by its file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GeoReference {
    /// EPSG code of the (projected or geographic) CRS when the file names
    /// one; `None` for user-defined systems (see [`Self::implied_epsg`]).
    pub epsg: Option<u32>,
    /// Projected, geographic or unknown.
    pub kind: CrsKind,
    /// Human-readable description, e.g. "GDA94 / MGA zone 48 (user-defined:
    /// UTM zone 48S on datum 6283)".
    pub description: String,
    /// Unit of x, y and the cell size.
    pub units: LinearUnit,
    /// UTM zone (1-60) when the projection is UTM (named by EPSG code,
    /// projection code, WKT name or Transverse Mercator parameters).
    pub utm_zone: Option<u8>,
    /// Southern-hemisphere UTM (false northing 10 000 km).
    pub south: bool,
    /// EPSG code of the geodetic datum (6326 WGS 84, 6283 GDA94, ...).
    pub datum_epsg: Option<u32>,
    /// EPSG code of the geographic CRS (4326 WGS 84, 4283 GDA94, ...).
    pub geographic_epsg: Option<u32>,
    /// Ellipsoid parameters when the file gives them (or a known code).
    pub ellipsoid: Option<Ellipsoid>,
    /// PROJ string of a projection the file describes by its parameters
    /// (`.prj` WKT without an EPSG code, e.g. an ESRI Lambert conformal
    /// conic), when it is not a UTM zone the readers build themselves.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub proj: Option<String>,
    /// Grid geometry no CRS states: the north-south spacing of the file's
    /// rows (CRS units) when its pixels are not square. The grid read with
    /// it has square cells of the east-west spacing, so its y coordinates
    /// are NOT the CRS's until `geo::georeference` resamples it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub row_spacing: Option<f64>,
}

/// Datums the readers know: (datum EPSG, geographic CRS EPSG, name, PROJ
/// datum parameters, ellipsoid).
const DATUMS: &[(u32, u32, &str, &str, Ellipsoid)] = &[
    (6326, 4326, "WGS 84", "+datum=WGS84", WGS84_ELLIPSOID),
    (
        6283,
        4283,
        "GDA94",
        "+ellps=GRS80 +towgs84=0,0,0,0,0,0,0",
        GRS80_ELLIPSOID,
    ),
    (6269, 4269, "NAD83", "+datum=NAD83", GRS80_ELLIPSOID),
    (
        6258,
        4258,
        "ETRS89",
        "+ellps=GRS80 +towgs84=0,0,0,0,0,0,0",
        GRS80_ELLIPSOID,
    ),
];

/// WGS 84 ellipsoid (EPSG 7030).
pub const WGS84_ELLIPSOID: Ellipsoid = Ellipsoid {
    semi_major_m: 6_378_137.0,
    inverse_flattening: 298.257_223_563,
};

/// GRS 1980 ellipsoid (EPSG 7019).
pub const GRS80_ELLIPSOID: Ellipsoid = Ellipsoid {
    semi_major_m: 6_378_137.0,
    inverse_flattening: 298.257_222_101,
};

/// UTM families of projected EPSG codes: (code of zone 0, south, first
/// zone, last zone, datum EPSG).
const UTM_FAMILIES: &[(u32, bool, u8, u8, u32)] = &[
    (32600, false, 1, 60, 6326),  // WGS 84 / UTM zone nnN
    (32700, true, 1, 60, 6326),   // WGS 84 / UTM zone nnS
    (28300, true, 48, 58, 6283),  // GDA94 / MGA zone nn
    (26900, false, 1, 23, 6269),  // NAD83 / UTM zone nnN
    (25800, false, 28, 38, 6258), // ETRS89 / UTM zone nnN
];

/// Known ellipsoid EPSG codes.
pub(crate) fn ellipsoid_from_epsg(code: u32) -> Option<Ellipsoid> {
    match code {
        7030 => Some(WGS84_ELLIPSOID),
        7019 => Some(GRS80_ELLIPSOID),
        _ => None,
    }
}

/// Ellipsoid of a known datum EPSG code.
pub(crate) fn datum_ellipsoid(datum: u32) -> Option<Ellipsoid> {
    datum_entry(Some(datum), None).map(|d| d.4)
}

fn datum_entry(
    datum: Option<u32>,
    geographic: Option<u32>,
) -> Option<&'static (u32, u32, &'static str, &'static str, Ellipsoid)> {
    DATUMS
        .iter()
        .find(|d| Some(d.0) == datum || Some(d.1) == geographic)
}

/// UTM zone and hemisphere of a Transverse Mercator projection with the UTM
/// parameters (latitude of origin 0, scale 0.9996, false easting 500 km,
/// false northing 0 or 10 000 km, central meridian 6·zone − 183).
pub(crate) fn utm_from_tm(
    central_meridian: f64,
    latitude_of_origin: f64,
    scale: f64,
    false_easting: f64,
    false_northing: f64,
) -> Option<(u8, bool)> {
    // Written so that NaN fails every test.
    if !(latitude_of_origin.abs() <= 1e-9
        && (scale - 0.9996).abs() <= 1e-9
        && (false_easting - 500_000.0).abs() <= 1e-6)
    {
        return None;
    }
    let south = if false_northing.abs() < 1e-6 {
        false
    } else if (false_northing - 10_000_000.0).abs() < 1e-6 {
        true
    } else {
        return None;
    };
    let z = (central_meridian + 183.0) / 6.0;
    let zr = z.round();
    if !((z - zr).abs() <= 1e-9 && (1.0..=60.0).contains(&zr)) {
        return None;
    }
    Some((zr as u8, south))
}

/// UTM zone (and hemisphere when stated) from a CRS name such as
/// "WGS 84 / UTM zone 16N", "WGS_1984_UTM_Zone_16N", "UTM Zone 25, Southern
/// Hemisphere" or "GDA94 / MGA zone 48" (MGA zones are UTM south).
pub(crate) fn utm_from_name(name: &str) -> Option<(u8, Option<bool>)> {
    let lower = name.to_ascii_lowercase();
    let (at, mga) = match (lower.find("utm"), lower.find("mga")) {
        (Some(a), _) => (a, false),
        (None, Some(a)) => (a, true),
        (None, None) => return None,
    };
    let rest = &lower[at + 3..];
    let rest = &rest[rest.find("zone")? + 4..];
    let rest = rest.trim_start_matches([' ', '_', '-']);
    let digits = rest.bytes().take_while(u8::is_ascii_digit).count();
    if digits == 0 || digits > 2 {
        return None;
    }
    let zone: u8 = rest[..digits].parse().ok()?;
    if !(1..=60).contains(&zone) {
        return None;
    }
    let after = &rest[digits..];
    let south = if mga {
        Some(true)
    } else {
        match after.bytes().next() {
            Some(b'n') => Some(false),
            Some(b's') => Some(true),
            _ if after.contains("south") => Some(true),
            _ if after.contains("north") => Some(false),
            _ => None,
        }
    };
    Some((zone, south))
}

impl GeoReference {
    /// A grid without a known CRS.
    pub fn unknown(description: impl Into<String>) -> Self {
        GeoReference {
            epsg: None,
            kind: CrsKind::Unknown,
            description: description.into(),
            units: LinearUnit::Unknown,
            utm_zone: None,
            south: false,
            datum_epsg: None,
            geographic_epsg: None,
            ellipsoid: None,
            proj: None,
            row_spacing: None,
        }
    }

    /// WGS 84 geographic (EPSG 4326), degrees.
    pub fn wgs84_geographic() -> Self {
        GeoReference::from_epsg(4326)
    }

    /// The CRS of an EPSG code. Geographic codes of the known datums and the
    /// UTM families (WGS 84 326zz/327zz, GDA94 MGA 283zz, NAD83 269zz,
    /// ETRS89 258zz) are filled in completely; any other code is kept with
    /// kind and units [`CrsKind::Unknown`] / [`LinearUnit::Unknown`] for a
    /// later step to resolve.
    pub fn from_epsg(code: u32) -> Self {
        if let Some(d) = DATUMS.iter().find(|d| d.1 == code) {
            return GeoReference {
                epsg: Some(code),
                kind: CrsKind::Geographic,
                description: format!("{} (EPSG:{code})", d.2),
                units: LinearUnit::Degree,
                utm_zone: None,
                south: false,
                datum_epsg: Some(d.0),
                geographic_epsg: Some(d.1),
                ellipsoid: Some(d.4),
                proj: None,
                row_spacing: None,
            };
        }
        for &(base, south, first, last, datum) in UTM_FAMILIES {
            if (base + u32::from(first)..=base + u32::from(last)).contains(&code) {
                let zone = (code - base) as u8;
                let d = datum_entry(Some(datum), None);
                let (name, geog, ell) =
                    d.map_or(("?", None, None), |d| (d.2, Some(d.1), Some(d.4)));
                let description = if base == 28300 {
                    format!("{name} / MGA zone {zone} (EPSG:{code})")
                } else {
                    let h = if south { 'S' } else { 'N' };
                    format!("{name} / UTM zone {zone}{h} (EPSG:{code})")
                };
                return GeoReference {
                    epsg: Some(code),
                    kind: CrsKind::Projected,
                    description,
                    units: LinearUnit::Metre,
                    utm_zone: Some(zone),
                    south,
                    datum_epsg: Some(datum),
                    geographic_epsg: geog,
                    ellipsoid: ell,
                    proj: None,
                    row_spacing: None,
                };
            }
        }
        GeoReference {
            epsg: Some(code),
            ..GeoReference::unknown(format!("EPSG:{code}"))
        }
    }

    /// The EPSG code of the CRS: [`Self::epsg`] when the file names one,
    /// otherwise the code of an equivalent system the readers know (a UTM
    /// zone on WGS 84, GDA94, NAD83 or ETRS89, or the geographic CRS of a
    /// known datum). `ChrismasTerrain.tif`'s user-defined "UTM zone 48S on
    /// GDA94" is EPSG:28348.
    pub fn implied_epsg(&self) -> Option<u32> {
        if self.epsg.is_some() {
            return self.epsg;
        }
        let d = datum_entry(self.datum_epsg, self.geographic_epsg)?;
        match self.kind {
            CrsKind::Geographic => Some(d.1),
            CrsKind::Projected => {
                let zone = self.utm_zone?;
                UTM_FAMILIES
                    .iter()
                    .find(|f| f.4 == d.0 && f.1 == self.south && (f.2..=f.3).contains(&zone))
                    .map(|f| f.0 + u32::from(zone))
            }
            CrsKind::Unknown => None,
        }
    }

    /// A PROJ string for the CRS when it is a UTM zone or geographic on a
    /// known datum or an explicit ellipsoid, e.g. `+proj=utm +zone=48 +south
    /// +ellps=GRS80 +towgs84=0,0,0,0,0,0,0 +units=m +no_defs`; else the
    /// [`Self::proj`] a WKT's parameters gave; `None` otherwise (then use
    /// [`Self::implied_epsg`] with an EPSG database).
    pub fn proj_string(&self) -> Option<String> {
        self.built_proj_string().or_else(|| self.proj.clone())
    }

    fn built_proj_string(&self) -> Option<String> {
        let datum = match (
            datum_entry(self.datum_epsg, self.geographic_epsg),
            self.ellipsoid,
        ) {
            (Some(d), _) => d.3.to_string(),
            (None, Some(e)) => format!("+a={} +rf={}", e.semi_major_m, e.inverse_flattening),
            (None, None) => return None,
        };
        match self.kind {
            CrsKind::Projected if self.units == LinearUnit::Metre => {
                let zone = self.utm_zone?;
                let south = if self.south { " +south" } else { "" };
                Some(format!(
                    "+proj=utm +zone={zone}{south} {datum} +units=m +no_defs"
                ))
            }
            CrsKind::Geographic if self.units == LinearUnit::Degree => {
                Some(format!("+proj=longlat {datum} +no_defs"))
            }
            _ => None,
        }
    }

    /// Parses ESRI `.prj` / OGC WKT text (see the module doc). Syntax errors
    /// are [`TerrainError::Crs`]; well-formed WKT of a kind the parser does
    /// not understand (e.g. `LOCAL_CS`) gives [`CrsKind::Unknown`].
    pub fn from_wkt(text: &str) -> Result<GeoReference, TerrainError> {
        // Size and depth are checked here first, so proj4wkt below only
        // sees bounded, well-formed WKT.
        let root = wkt::parse(text)?;
        let mut g = wkt::interpret(&root);
        if g.kind == CrsKind::Projected && g.utm_zone.is_none() && g.epsg.is_none() {
            g.proj = proj_from_parameters(text);
        }
        Ok(g)
    }
}

/// The PROJ string of a projected WKT's method and parameters (Lambert
/// conformal conic, Albers, Transverse Mercator off the UTM grid, ...), by
/// `proj4wkt`; `None` when it does not know the method. A panic in it is
/// taken as `None` too: WKT comes from requests.
fn proj_from_parameters(text: &str) -> Option<String> {
    let text = ogc_spelling(text.trim_start_matches('\u{feff}'));
    let proj = std::panic::catch_unwind(|| proj4wkt::wkt_to_projstring(&text).ok())
        .ok()
        .flatten()
        .filter(|p| p.contains("+proj="))?;
    // proj4wkt adds `+towgs84=0,0,0,0,0,0,0` to every datum. A WKT without
    // TOWGS84 states no shift, and a zero shift through geocentric space
    // moves a Clarke 1866 (NAD27) latitude by ~200 m; without it proj4rs
    // keeps longitude/latitude as they are (PROJ's "ballpark"), closer to
    // the truth for such datums and identical for WGS 84 / GRS80 ones.
    if text.to_ascii_uppercase().contains("TOWGS84") {
        return Some(proj);
    }
    Some(
        proj.split_whitespace()
            .filter(|p| !p.starts_with("+towgs84="))
            .collect::<Vec<_>>()
            .join(" "),
    )
}

/// ESRI `.prj` files name two common methods otherwise than OGC WKT1, the
/// spelling `proj4wkt` reads: `Lambert_Conformal_Conic` (2SP when it has a
/// second standard parallel, else 1SP) and `Albers` (whose origin ESRI
/// calls `Central_Meridian` / `Latitude_Of_Origin`, OGC
/// `longitude_of_center` / `latitude_of_center`). GDAL's ESRI morphing
/// renames them the same way; other quoted names are left alone.
fn ogc_spelling(text: &str) -> String {
    let lower = text.to_ascii_lowercase();
    let quoted = |name: &str| format!("\"{name}\"");
    let mut renames: Vec<(&str, &str)> = Vec::new();
    if lower.contains(&quoted("lambert_conformal_conic")) {
        let two = lower.contains(&quoted("standard_parallel_2"));
        renames.push((
            "lambert_conformal_conic",
            if two {
                "Lambert_Conformal_Conic_2SP"
            } else {
                "Lambert_Conformal_Conic_1SP"
            },
        ));
    }
    if lower.contains(&quoted("albers")) {
        renames.push(("albers", "Albers_Conic_Equal_Area"));
        renames.push(("central_meridian", "longitude_of_center"));
        renames.push(("latitude_of_origin", "latitude_of_center"));
    }
    if renames.is_empty() {
        return text.to_string();
    }
    // Rewrite quoted tokens equal (ignoring case) to a renamed one.
    let mut out = String::with_capacity(text.len() + 32);
    let mut rest = text;
    while let Some(open) = rest.find('"') {
        out.push_str(&rest[..=open]);
        rest = &rest[open + 1..];
        let Some(close) = rest.find('"') else { break };
        let token = &rest[..close];
        match renames
            .iter()
            .find(|(from, _)| token.eq_ignore_ascii_case(from))
        {
            Some((_, to)) => out.push_str(to),
            None => out.push_str(token),
        }
        out.push('"');
        rest = &rest[close + 1..];
    }
    out.push_str(rest);
    out
}

/// A tiny WKT reader: a tree of `KEYWORD[item, ...]` nodes.
mod wkt {
    use super::*;

    /// Longest accepted WKT text.
    pub(super) const MAX_LEN: usize = 64 * 1024;
    /// Deepest accepted nesting.
    pub(super) const MAX_DEPTH: usize = 32;

    #[derive(Debug)]
    pub(super) enum Item<'a> {
        Node(Node<'a>),
        /// Quoted string, quotes removed (doubled quotes not unescaped).
        Str(&'a str),
        /// Number or bare word (`EAST`, `NORTH`, ...).
        Word(&'a str),
    }

    #[derive(Debug)]
    pub(super) struct Node<'a> {
        pub key: &'a str,
        pub items: Vec<Item<'a>>,
    }

    fn err(msg: impl Into<String>) -> TerrainError {
        TerrainError::Crs(msg.into())
    }

    struct Parser<'a> {
        s: &'a str,
        pos: usize,
    }

    impl<'a> Parser<'a> {
        fn skip_ws(&mut self) {
            let rest = &self.s[self.pos..];
            self.pos += rest.len() - rest.trim_start().len();
        }

        fn peek(&self) -> Option<u8> {
            self.s.as_bytes().get(self.pos).copied()
        }

        fn node(&mut self, depth: usize) -> Result<Node<'a>, TerrainError> {
            if depth > MAX_DEPTH {
                return Err(err(format!("WKT nested deeper than {MAX_DEPTH} levels")));
            }
            self.skip_ws();
            let start = self.pos;
            let bytes = self.s.as_bytes();
            while self.pos < bytes.len()
                && (bytes[self.pos].is_ascii_alphanumeric() || bytes[self.pos] == b'_')
            {
                self.pos += 1;
            }
            let key = &self.s[start..self.pos];
            if key.is_empty() || !key.as_bytes()[0].is_ascii_alphabetic() {
                return Err(err(format!("expected a WKT keyword at byte {start}")));
            }
            self.skip_ws();
            let close = match self.peek() {
                Some(b'[') => b']',
                Some(b'(') => b')',
                _ => return Err(err(format!("expected '[' after WKT keyword {key}"))),
            };
            self.pos += 1;
            let mut items = Vec::new();
            loop {
                self.skip_ws();
                match self.peek() {
                    None => return Err(err(format!("unterminated WKT node {key}"))),
                    Some(b'"') => {
                        self.pos += 1;
                        let from = self.pos;
                        loop {
                            match self.s.as_bytes().get(self.pos) {
                                None => return Err(err("unterminated quoted string in WKT")),
                                Some(b'"')
                                    if self.s.as_bytes().get(self.pos + 1) == Some(&b'"') =>
                                {
                                    self.pos += 2
                                }
                                Some(b'"') => break,
                                Some(_) => self.pos += 1,
                            }
                        }
                        items.push(Item::Str(&self.s[from..self.pos]));
                        self.pos += 1;
                    }
                    Some(c) if c.is_ascii_alphabetic() => {
                        // A nested node or a bare word (AXIS["x", EAST]).
                        let save = self.pos;
                        let bytes = self.s.as_bytes();
                        let mut end = self.pos;
                        while end < bytes.len()
                            && (bytes[end].is_ascii_alphanumeric() || bytes[end] == b'_')
                        {
                            end += 1;
                        }
                        let after = self.s[end..].trim_start().as_bytes().first().copied();
                        if matches!(after, Some(b'[') | Some(b'(')) {
                            self.pos = save;
                            items.push(Item::Node(self.node(depth + 1)?));
                        } else {
                            items.push(Item::Word(&self.s[save..end]));
                            self.pos = end;
                        }
                    }
                    Some(c) if c == b'-' || c == b'+' || c == b'.' || c.is_ascii_digit() => {
                        let from = self.pos;
                        let bytes = self.s.as_bytes();
                        while self.pos < bytes.len()
                            && (bytes[self.pos].is_ascii_alphanumeric()
                                || b"+-.".contains(&bytes[self.pos]))
                        {
                            self.pos += 1;
                        }
                        items.push(Item::Word(&self.s[from..self.pos]));
                    }
                    Some(c) => {
                        return Err(err(format!(
                            "unexpected character {:?} in WKT node {key} at byte {}",
                            char::from(c),
                            self.pos
                        )))
                    }
                }
                self.skip_ws();
                match self.peek() {
                    Some(b',') => self.pos += 1,
                    Some(c) if c == close => {
                        self.pos += 1;
                        return Ok(Node { key, items });
                    }
                    None => return Err(err(format!("unterminated WKT node {key}"))),
                    Some(c) => {
                        return Err(err(format!(
                        "expected ',' or closing bracket in WKT node {key} at byte {}, found {:?}",
                        self.pos,
                        char::from(c)
                    )))
                    }
                }
            }
        }
    }

    pub(super) fn parse(text: &str) -> Result<Node<'_>, TerrainError> {
        if text.len() > MAX_LEN {
            return Err(err(format!("WKT text is longer than {MAX_LEN} bytes")));
        }
        let text = text.trim_start_matches('\u{feff}');
        if text.trim().is_empty() {
            return Err(err("empty WKT text"));
        }
        let mut p = Parser { s: text, pos: 0 };
        let root = p.node(0)?;
        p.skip_ws();
        if p.pos != text.len() {
            return Err(err(format!(
                "unexpected text after the WKT at byte {}",
                p.pos
            )));
        }
        Ok(root)
    }

    impl<'a> Node<'a> {
        fn is(&self, keys: &[&str]) -> bool {
            keys.iter().any(|k| self.key.eq_ignore_ascii_case(k))
        }

        fn child(&self, keys: &[&str]) -> Option<&Node<'a>> {
            self.items.iter().find_map(|i| match i {
                Item::Node(n) if n.is(keys) => Some(n),
                _ => None,
            })
        }

        fn children<'s>(&'s self, keys: &'s [&'s str]) -> impl Iterator<Item = &'s Node<'a>> + 's {
            self.items.iter().filter_map(move |i| match i {
                Item::Node(n) if n.is(keys) => Some(n),
                _ => None,
            })
        }

        /// First quoted string: the name.
        fn name(&self) -> Option<&'a str> {
            self.items.iter().find_map(|i| match i {
                Item::Str(s) => Some(*s),
                _ => None,
            })
        }

        /// The n-th number among the items.
        fn number(&self, n: usize) -> Option<f64> {
            self.items
                .iter()
                .filter_map(|i| match i {
                    Item::Word(w) => w.parse::<f64>().ok(),
                    _ => None,
                })
                .nth(n)
                .filter(|v| v.is_finite())
        }

        /// EPSG code from `AUTHORITY["EPSG","n"]` or `ID["EPSG",n]`.
        fn epsg(&self) -> Option<u32> {
            let a = self.child(&["AUTHORITY", "ID"])?;
            let mut it = a.items.iter();
            match it.next()? {
                Item::Str(s) if s.eq_ignore_ascii_case("EPSG") => {}
                _ => return None,
            }
            match it.next()? {
                Item::Str(s) | Item::Word(s) => s.trim().parse::<u32>().ok().filter(|&c| c > 0),
                Item::Node(_) => None,
            }
        }
    }

    /// Normalised name: lower case, spaces and dashes as underscores.
    fn norm(s: &str) -> String {
        s.trim()
            .chars()
            .map(|c| {
                if c == ' ' || c == '-' {
                    '_'
                } else {
                    c.to_ascii_lowercase()
                }
            })
            .collect()
    }

    /// Datum EPSG code from a datum name (WKT or ESRI spelling).
    fn datum_from_name(name: &str) -> Option<u32> {
        let n = norm(name);
        let n = n.strip_prefix("d_").unwrap_or(&n);
        match n {
            "wgs_1984" | "wgs84" | "wgs_84" | "world_geodetic_system_1984" => Some(6326),
            "gda94" | "geocentric_datum_of_australia_1994" | "gda_1994" => Some(6283),
            "north_american_datum_1983" | "nad83" | "north_american_1983" => Some(6269),
            "european_terrestrial_reference_system_1989" | "etrs89" | "etrs_1989" => Some(6258),
            _ => None,
        }
    }

    fn unit_of(node: &Node<'_>, angular: bool) -> Option<LinearUnit> {
        let keys: &[&str] = if angular {
            &["UNIT", "ANGLEUNIT"]
        } else {
            &["UNIT", "LENGTHUNIT"]
        };
        // Directly in the node, else in its coordinate system / axes (WKT2).
        let u = node
            .child(keys)
            .or_else(|| node.children(&["CS", "AXIS"]).find_map(|c| c.child(keys)))?;
        let name = norm(u.name().unwrap_or(""));
        let factor = u.number(0);
        let unit = if matches!(name.as_str(), "metre" | "meter" | "m" | "metres" | "meters")
            || (!angular && factor == Some(1.0) && name.is_empty())
        {
            LinearUnit::Metre
        } else if name.starts_with("degree")
            || factor.is_some_and(|f| (f - std::f64::consts::PI / 180.0).abs() < 1e-12)
        {
            LinearUnit::Degree
        } else {
            LinearUnit::Unknown
        };
        Some(unit)
    }

    pub(super) fn interpret(root: &Node<'_>) -> GeoReference {
        // A compound CRS: its horizontal part.
        let root = if root.is(&["COMPD_CS", "COMPOUNDCRS"]) {
            match root.child(&["PROJCS", "PROJCRS", "GEOGCS", "GEOGCRS", "GEODCRS"]) {
                Some(h) => h,
                None => return GeoReference::unknown(root.name().unwrap_or("compound CRS")),
            }
        } else {
            root
        };
        let projected = root.is(&["PROJCS", "PROJCRS", "PROJECTEDCRS"]);
        let geographic = root.is(&[
            "GEOGCS",
            "GEOGCRS",
            "GEOGRAPHICCRS",
            "GEODCRS",
            "GEODETICCRS",
        ]);
        let name = root.name().unwrap_or("").trim().to_string();
        if !projected && !geographic {
            let what = if name.is_empty() {
                root.key.to_string()
            } else {
                name
            };
            return GeoReference::unknown(format!("{what} (not a projected or geographic CRS)"));
        }
        let geog = if geographic {
            Some(root)
        } else {
            root.child(&["GEOGCS", "GEOGCRS", "BASEGEOGCRS", "BASEGEODCRS", "GEODCRS"])
        };
        let datum = geog.and_then(|g| g.child(&["DATUM", "GEODETICDATUM", "TRF"]));
        let datum_epsg =
            datum.and_then(|d| d.epsg().or_else(|| d.name().and_then(datum_from_name)));
        let geographic_epsg = geog.and_then(Node::epsg);
        let ellipsoid = datum
            .and_then(|d| d.child(&["SPHEROID", "ELLIPSOID"]))
            .and_then(|s| {
                let (a, rf) = (s.number(0)?, s.number(1)?);
                (a > 0.0 && rf >= 0.0).then_some(Ellipsoid {
                    semi_major_m: a,
                    inverse_flattening: rf,
                })
            });
        let epsg = root.epsg();
        let mut out = GeoReference {
            epsg,
            kind: if projected {
                CrsKind::Projected
            } else {
                CrsKind::Geographic
            },
            description: if name.is_empty() {
                root.key.to_string()
            } else {
                name.clone()
            },
            units: unit_of(root, geographic).unwrap_or(LinearUnit::Unknown),
            utm_zone: None,
            south: false,
            datum_epsg,
            geographic_epsg,
            ellipsoid,
            proj: None,
            row_spacing: None,
        };
        if geographic {
            if out.units == LinearUnit::Unknown && unit_of(root, true).is_none() {
                out.units = LinearUnit::Degree; // WKT default for GEOGCS
            }
            if out.geographic_epsg.is_none() {
                out.geographic_epsg = epsg;
            }
            return out;
        }
        // Projected: UTM from the parameters, else from the name, else from the EPSG code.
        let conversion = root.child(&["CONVERSION"]);
        let method = root
            .child(&["PROJECTION"])
            .or_else(|| conversion.and_then(|c| c.child(&["METHOD"])))
            .and_then(Node::name)
            .map(norm)
            .unwrap_or_default();
        let mut params: Vec<(String, f64)> = Vec::new();
        for holder in std::iter::once(root).chain(conversion) {
            for p in holder.children(&["PARAMETER"]) {
                if let (Some(n), Some(v)) = (p.name(), p.number(0)) {
                    params.push((norm(n), v));
                }
            }
        }
        let param = |names: &[&str]| {
            params
                .iter()
                .find(|(n, _)| names.contains(&n.as_str()))
                .map(|&(_, v)| v)
        };
        let from_params = if method.contains("transverse_mercator") {
            match (
                param(&["central_meridian", "longitude_of_natural_origin"]),
                param(&["scale_factor", "scale_factor_at_natural_origin"]),
                param(&["false_easting"]),
                param(&["false_northing"]),
            ) {
                (Some(cm), Some(k), Some(fe), Some(fnorth)) => {
                    let lat0 =
                        param(&["latitude_of_origin", "latitude_of_natural_origin"]).unwrap_or(0.0);
                    utm_from_tm(cm, lat0, k, fe, fnorth)
                }
                _ => None,
            }
        } else {
            None
        };
        let from_name = || {
            utm_from_name(&name)
                .or_else(|| conversion.and_then(Node::name).and_then(utm_from_name))
                .and_then(|(z, s)| s.map(|s| (z, s)))
        };
        let from_code = || {
            epsg.map(GeoReference::from_epsg)
                .and_then(|g| g.utm_zone.map(|z| (z, g.south)))
        };
        if let Some((zone, south)) = from_params.or_else(from_name).or_else(from_code) {
            out.utm_zone = Some(zone);
            out.south = south;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UTM16N_PRJ: &str = r#"PROJCS["WGS 84 / UTM zone 16N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563,AUTHORITY["EPSG","7030"]],AUTHORITY["EPSG","6326"]],PRIMEM["Greenwich",0,AUTHORITY["EPSG","8901"]],UNIT["degree",0.0174532925199433,AUTHORITY["EPSG","9122"]],AUTHORITY["EPSG","4326"]],PROJECTION["Transverse_Mercator"],PARAMETER["latitude_of_origin",0],PARAMETER["central_meridian",-87],PARAMETER["scale_factor",0.9996],PARAMETER["false_easting",500000],PARAMETER["false_northing",0],UNIT["metre",1,AUTHORITY["EPSG","9001"]],AXIS["Easting",EAST],AXIS["Northing",NORTH],AUTHORITY["EPSG","32616"]]"#;

    fn shared(file: &str) -> Option<String> {
        let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        ["../shared/data", "../../shared/data"]
            .iter()
            .map(|rel| root.join(rel).join(file))
            .find(|p| p.is_file())
            .map(|p| std::fs::read_to_string(p).unwrap())
    }

    #[test]
    fn real_prj_files() {
        let text = shared("jacksboro_fault_dem_utm16n_90m.prj").expect("shared data");
        let g = GeoReference::from_wkt(&text).unwrap();
        assert_eq!(g, GeoReference::from_wkt(UTM16N_PRJ).unwrap());
        assert_eq!(g.epsg, Some(32616));
        assert_eq!(g.kind, CrsKind::Projected);
        assert_eq!(g.units, LinearUnit::Metre);
        assert_eq!((g.utm_zone, g.south), (Some(16), false));
        assert_eq!((g.datum_epsg, g.geographic_epsg), (Some(6326), Some(4326)));
        assert_eq!(g.ellipsoid, Some(WGS84_ELLIPSOID));
        assert_eq!(g.description, "WGS 84 / UTM zone 16N");
        assert_eq!(g.implied_epsg(), Some(32616));
        assert_eq!(
            g.proj_string().unwrap(),
            "+proj=utm +zone=16 +datum=WGS84 +units=m +no_defs"
        );

        let text = shared("jacksboro_fault_dem.prj").expect("shared data");
        let g = GeoReference::from_wkt(&text).unwrap();
        assert_eq!(g.kind, CrsKind::Geographic);
        assert_eq!(g.units, LinearUnit::Degree);
        assert_eq!(g.epsg, None); // the file names no code...
        assert_eq!(g.datum_epsg, Some(6326)); // ...but its datum by name
        assert_eq!(g.implied_epsg(), Some(4326));
        assert_eq!(
            g.proj_string().unwrap(),
            "+proj=longlat +datum=WGS84 +no_defs"
        );
        assert_eq!(g.description, "WGS 84");
    }

    #[test]
    fn esri_and_wkt2_spellings() {
        let esri = r#"PROJCS["WGS_1984_UTM_Zone_33S",GEOGCS["GCS_WGS_1984",DATUM["D_WGS_1984",SPHEROID["WGS_1984",6378137.0,298.257223563]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Transverse_Mercator"],PARAMETER["False_Easting",500000.0],PARAMETER["False_Northing",10000000.0],PARAMETER["Central_Meridian",15.0],PARAMETER["Scale_Factor",0.9996],PARAMETER["Latitude_Of_Origin",0.0],UNIT["Meter",1.0]]"#;
        let g = GeoReference::from_wkt(esri).unwrap();
        assert_eq!((g.epsg, g.utm_zone, g.south), (None, Some(33), true));
        assert_eq!((g.units, g.datum_epsg), (LinearUnit::Metre, Some(6326)));
        assert_eq!(g.implied_epsg(), Some(32733));

        let wkt2 = r#"PROJCRS["GDA94 / MGA zone 55",
            BASEGEOGCRS["GDA94", DATUM["Geocentric Datum of Australia 1994",
                ELLIPSOID["GRS 1980",6378137,298.257222101,LENGTHUNIT["metre",1]]],
                ID["EPSG",4283]],
            CONVERSION["Map Grid of Australia zone 55",
                METHOD["Transverse Mercator",ID["EPSG",9807]],
                PARAMETER["Latitude of natural origin",0,ANGLEUNIT["degree",0.0174532925199433]],
                PARAMETER["Longitude of natural origin",147,ANGLEUNIT["degree",0.0174532925199433]],
                PARAMETER["Scale factor at natural origin",0.9996,SCALEUNIT["unity",1]],
                PARAMETER["False easting",500000,LENGTHUNIT["metre",1]],
                PARAMETER["False northing",10000000,LENGTHUNIT["metre",1]]],
            CS[Cartesian,2],
                AXIS["easting (E)",east,ORDER[1],LENGTHUNIT["metre",1]],
                AXIS["northing (N)",north,ORDER[2],LENGTHUNIT["metre",1]],
            ID["EPSG",28355]]"#;
        let g = GeoReference::from_wkt(wkt2).unwrap();
        assert_eq!(g.epsg, Some(28355));
        assert_eq!((g.utm_zone, g.south), (Some(55), true));
        assert_eq!(
            (g.units, g.datum_epsg, g.geographic_epsg),
            (LinearUnit::Metre, Some(6283), Some(4283))
        );
        assert_eq!(g.ellipsoid, Some(GRS80_ELLIPSOID));

        // Zone from the name alone; feet are not metres.
        let g = GeoReference::from_wkt(r#"PROJCS["NAD83 / UTM zone 17N",GEOGCS["NAD83",DATUM["North_American_Datum_1983",SPHEROID["GRS 1980",6378137,298.257222101]]],UNIT["US survey foot",0.3048006096012192]]"#).unwrap();
        assert_eq!(
            (g.utm_zone, g.south, g.datum_epsg),
            (Some(17), false, Some(6269))
        );
        assert_eq!(g.units, LinearUnit::Unknown);
        assert_eq!(g.proj_string(), None); // not metres

        // Not a UTM projection: projected, no zone.
        let g = GeoReference::from_wkt(r#"PROJCS["Lambert",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]]],PROJECTION["Lambert_Conformal_Conic_2SP"],UNIT["metre",1]]"#).unwrap();
        assert_eq!(
            (g.kind, g.utm_zone, g.units),
            (CrsKind::Projected, None, LinearUnit::Metre)
        );
        // Its PROJ string has no parameters; proj4rs refuses it later.
        assert_eq!(g.implied_epsg(), None);
        assert!(g.proj_string().is_some_and(|p| p.starts_with("+proj=lcc")));

        // Compound and local systems.
        let g = GeoReference::from_wkt(&format!(
            r#"COMPD_CS["x",{UTM16N_PRJ},VERT_CS["h",VERT_DATUM["d",2005]]]"#
        ))
        .unwrap();
        assert_eq!(g.epsg, Some(32616));
        let g = GeoReference::from_wkt(r#"LOCAL_CS["site grid",UNIT["metre",1]]"#).unwrap();
        assert_eq!(g.kind, CrsKind::Unknown);
        assert!(g.description.contains("site grid"), "{}", g.description);
        // Round brackets are WKT too.
        let g = GeoReference::from_wkt(&UTM16N_PRJ.replace('[', "(").replace(']', ")")).unwrap();
        assert_eq!(g.epsg, Some(32616));
    }

    #[test]
    fn prj_without_an_epsg_code_keeps_its_parameters() {
        // ESRI spellings, no AUTHORITY anywhere: the PROJ string comes from
        // the method and parameters.
        let lcc = r#"PROJCS["Texas_South_Central",GEOGCS["GCS_North_American_1927",DATUM["D_North_American_1927",SPHEROID["Clarke_1866",6378206.4,294.9786982]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],PARAMETER["False_Easting",609601.2192024384],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-99.0],PARAMETER["Standard_Parallel_1",28.38333333333333],PARAMETER["Standard_Parallel_2",30.28333333333333],PARAMETER["Latitude_Of_Origin",27.83333333333333],UNIT["Meter",1.0]]"#;
        let g = GeoReference::from_wkt(lcc).unwrap();
        assert_eq!(
            (g.kind, g.units, g.epsg),
            (CrsKind::Projected, LinearUnit::Metre, None)
        );
        let p = g.proj_string().expect("a PROJ string");
        for part in [
            "+proj=lcc",
            "+lat_1=28.38333",
            "+lat_2=30.28333",
            "+lon_0=-99",
            "+x_0=609601.2192",
        ] {
            assert!(p.contains(part), "{part} not in {p}");
        }
        let albers = r#"PROJCS["USA_Contiguous_Albers_Equal_Area_Conic",GEOGCS["GCS_North_American_1983",DATUM["D_North_American_1983",SPHEROID["GRS_1980",6378137.0,298.257222101]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Albers"],PARAMETER["False_Easting",0.0],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-96.0],PARAMETER["Standard_Parallel_1",29.5],PARAMETER["Standard_Parallel_2",45.5],PARAMETER["Latitude_Of_Origin",37.5],UNIT["Meter",1.0]]"#;
        let p = GeoReference::from_wkt(albers)
            .unwrap()
            .proj_string()
            .expect("PROJ");
        assert!(p.contains("+proj=aea") && p.contains("+lat_0=37.5"), "{p}");
        // A named EPSG code or UTM zone is not second-guessed.
        assert_eq!(GeoReference::from_wkt(UTM16N_PRJ).unwrap().proj, None);
    }

    #[test]
    fn malformed_wkt_is_an_error() {
        for bad in [
            "",
            "   ",
            "PROJCS",
            "PROJCS[",
            "PROJCS[\"x\"",
            "PROJCS[\"x]",
            "PROJCS[\"x\",]",
            "PROJCS[\"x\"]]",
            "PROJCS[\"x\"] trailing",
            "[\"x\"]",
            "PROJCS[\"x\" \"y\"]",
            "PROJCS[\"x\",GEOGCS[\"y\"]",
            "PROJCS[\"x\",@]",
            "PROJCS[\"x\"]\u{0}",
            "Projection UTM\nZone 16\nDatum WGS84\nUnits METERS",
        ] {
            let e = GeoReference::from_wkt(bad);
            assert!(matches!(e, Err(TerrainError::Crs(_))), "{bad:?}: {e:?}");
        }
        let deep = format!("{}{}", "A[".repeat(40), "]".repeat(40));
        let e = GeoReference::from_wkt(&deep).unwrap_err();
        assert!(e.to_string().contains("deeper"), "{e}");
        let huge = format!("PROJCS[\"{}\"]", "x".repeat(wkt::MAX_LEN));
        assert!(GeoReference::from_wkt(&huge).is_err());
        // Non-ASCII names do not panic.
        let g = GeoReference::from_wkt(
            "GEOGCS[\"Réseau géodésique ✓\",UNIT[\"degré\",0.0174532925199433]]",
        )
        .unwrap();
        assert_eq!(g.units, LinearUnit::Degree);
        // Odd numbers are ignored, not trusted.
        let g = GeoReference::from_wkt(r#"PROJCS["x",PROJECTION["Transverse_Mercator"],PARAMETER["central_meridian",1e999],PARAMETER["scale_factor",0.9996],PARAMETER["false_easting",500000],PARAMETER["false_northing",0]]"#).unwrap();
        assert_eq!(g.utm_zone, None);
    }

    #[test]
    fn epsg_codes_and_names() {
        let g = GeoReference::from_epsg(28348);
        assert_eq!(
            (g.utm_zone, g.south, g.datum_epsg),
            (Some(48), true, Some(6283))
        );
        assert_eq!(g.description, "GDA94 / MGA zone 48 (EPSG:28348)");
        let g = GeoReference::from_epsg(32760);
        assert_eq!((g.utm_zone, g.south), (Some(60), true));
        assert_eq!(GeoReference::from_epsg(32600).kind, CrsKind::Unknown);
        assert_eq!(GeoReference::from_epsg(32661).kind, CrsKind::Unknown); // UPS north
        assert_eq!(GeoReference::from_epsg(28347).kind, CrsKind::Unknown);
        let g = GeoReference::from_epsg(3857);
        assert_eq!(
            (g.epsg, g.kind, g.implied_epsg()),
            (Some(3857), CrsKind::Unknown, Some(3857))
        );
        assert_eq!(
            GeoReference::wgs84_geographic().proj_string().unwrap(),
            "+proj=longlat +datum=WGS84 +no_defs"
        );

        assert_eq!(
            utm_from_name("WGS 84 / UTM zone 16N"),
            Some((16, Some(false)))
        );
        assert_eq!(
            utm_from_name("WGS_1984_UTM_Zone_16S"),
            Some((16, Some(true)))
        );
        assert_eq!(
            utm_from_name("UTM Zone 25, Southern Hemisphere"),
            Some((25, Some(true)))
        );
        assert_eq!(utm_from_name("GDA94 / MGA zone 48"), Some((48, Some(true))));
        assert_eq!(utm_from_name("UTM zone 7"), Some((7, None)));
        assert_eq!(utm_from_name("UTM zone 61N"), None);
        assert_eq!(utm_from_name("UTM zone 123N"), None);
        assert_eq!(utm_from_name("UTM zone N"), None);
        assert_eq!(utm_from_name("Lambert"), None);
        assert_eq!(
            utm_from_tm(-87.0, 0.0, 0.9996, 500000.0, 0.0),
            Some((16, false))
        );
        assert_eq!(
            utm_from_tm(105.0, 0.0, 0.9996, 500000.0, 1e7),
            Some((48, true))
        );
        assert_eq!(utm_from_tm(-86.0, 0.0, 0.9996, 500000.0, 0.0), None);
        assert_eq!(utm_from_tm(-87.0, 0.0, 1.0, 500000.0, 0.0), None);
        assert_eq!(utm_from_tm(f64::NAN, 0.0, 0.9996, 500000.0, 0.0), None);
        assert_eq!(utm_from_tm(-87.0, f64::NAN, f64::NAN, f64::NAN, 0.0), None);

        // Serialises for the API.
        let v = serde_json::to_value(GeoReference::from_epsg(32616)).unwrap();
        assert_eq!(v["kind"], "projected");
        assert_eq!(v["units"], "metre");
        assert_eq!(v["utm_zone"], 16);
    }
}
