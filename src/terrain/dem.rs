//! One entry point for every DEM format: [`read_dem`] picks the reader
//! by [`DemFormat`] and attaches the CRS the caller gives (a `.prj` text or
//! an EPSG code) where the file has none.

use super::asc::{parse_asc, ReadLimits};
use super::crs::GeoReference;
use super::error::TerrainError;
use super::geotiff::read_geotiff;
use super::grid::Terrain;
use super::hgt::read_hgt;

/// The DEM file formats the readers understand.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum DemFormat {
    /// ESRI ASCII grid (`.asc`).
    Asc,
    /// GeoTIFF (`.tif`, `.tiff`); `tiff` and `tif` are accepted too.
    #[serde(alias = "tiff", alias = "tif")]
    Geotiff,
    /// SRTM tile (`.hgt`).
    Hgt,
}

impl DemFormat {
    /// The format a file name's extension names, if any.
    pub fn from_file_name(name: &str) -> Option<DemFormat> {
        let ext = name.rsplit_once('.')?.1.to_ascii_lowercase();
        match ext.as_str() {
            "asc" | "txt" => Some(DemFormat::Asc),
            "tif" | "tiff" | "gtiff" => Some(DemFormat::Geotiff),
            "hgt" => Some(DemFormat::Hgt),
            _ => None,
        }
    }

    /// The format of a body by its content: TIFF magic, the two SRTM tile
    /// sizes, otherwise an ASCII grid.
    pub fn sniff(bytes: &[u8]) -> DemFormat {
        if bytes.starts_with(b"II*\0")
            || bytes.starts_with(b"MM\0*")
            || bytes.starts_with(b"II+\0")
            || bytes.starts_with(b"MM\0+")
        {
            DemFormat::Geotiff
        } else if bytes.len() == 3601 * 3601 * 2 || bytes.len() == 1201 * 1201 * 2 {
            DemFormat::Hgt
        } else {
            DemFormat::Asc
        }
    }
}

/// What the caller knows about a DEM besides its bytes.
#[derive(Clone, Debug, Default)]
pub struct DemSource<'a> {
    /// Terrain name; for `.hgt` also where the tile origin is read from
    /// (`N45E006.hgt`).
    pub name: &'a str,
    /// CRS as an EPSG code: used for grids whose file names none, and
    /// wins over the file's own CRS.
    pub epsg: Option<u32>,
    /// CRS as `.prj` / WKT text (ASCII grids); `epsg` wins when both are given.
    pub prj: Option<&'a str>,
    /// South-west corner (lon, lat) of an SRTM tile, instead of its name.
    pub origin: Option<(f64, f64)>,
}

/// Reads a DEM of `format` with `limits` (cells checked before pixel data
/// is read); returns the grid and its CRS.
pub fn read_dem(
    bytes: &[u8],
    format: DemFormat,
    source: &DemSource,
    limits: &ReadLimits,
) -> Result<(Terrain, GeoReference), TerrainError> {
    let (grid, file_crs) = match format {
        DemFormat::Asc => {
            let text = std::str::from_utf8(bytes).map_err(|e| TerrainError::Format {
                format: "ESRI ASCII grid",
                message: format!("not UTF-8 text: {e}"),
            })?;
            let grid = parse_asc(text, source.name, limits)?;
            let crs = match source.prj {
                Some(wkt) => GeoReference::from_wkt(wkt)?,
                None => GeoReference::unknown("no CRS given"),
            };
            (grid, crs)
        }
        DemFormat::Geotiff => read_geotiff(bytes, source.name, limits)?,
        DemFormat::Hgt => read_hgt(bytes, source.name, source.origin, limits)?,
    };
    let crs = match source.epsg {
        // The code replaces the CRS, not the grid's own geometry.
        Some(code) => GeoReference {
            row_spacing: file_crs.row_spacing,
            ..GeoReference::from_epsg(code)
        },
        None => file_crs,
    };
    Ok((grid, crs))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_name_and_content() {
        assert_eq!(
            DemFormat::from_file_name("a/N45E006.HGT"),
            Some(DemFormat::Hgt)
        );
        assert_eq!(DemFormat::from_file_name("x.tif"), Some(DemFormat::Geotiff));
        assert_eq!(DemFormat::from_file_name("x.asc"), Some(DemFormat::Asc));
        assert_eq!(DemFormat::from_file_name("x"), None);
        assert_eq!(DemFormat::sniff(b"II*\0...."), DemFormat::Geotiff);
        assert_eq!(DemFormat::sniff(b"MM\0*...."), DemFormat::Geotiff);
        assert_eq!(DemFormat::sniff(&vec![0; 1201 * 1201 * 2]), DemFormat::Hgt);
        assert_eq!(DemFormat::sniff(b"ncols 3"), DemFormat::Asc);
    }

    #[test]
    fn epsg_wins_and_prj_is_read() {
        let asc = "ncols 2\nnrows 2\nxllcorner 500000\nyllcorner 4000000\ncellsize 10\n1 2\n3 4\n";
        let src = DemSource {
            name: "a",
            prj: Some(
                r#"PROJCS["WGS 84 / UTM zone 16N",GEOGCS["WGS 84",DATUM["WGS_1984",SPHEROID["WGS 84",6378137,298.257223563]]],PROJECTION["Transverse_Mercator"],UNIT["metre",1],AUTHORITY["EPSG","32616"]]"#,
            ),
            ..DemSource::default()
        };
        let (_, crs) =
            read_dem(asc.as_bytes(), DemFormat::Asc, &src, &ReadLimits::default()).unwrap();
        assert_eq!(crs.implied_epsg(), Some(32616));
        let src = DemSource {
            epsg: Some(32617),
            ..src
        };
        let (_, crs) =
            read_dem(asc.as_bytes(), DemFormat::Asc, &src, &ReadLimits::default()).unwrap();
        assert_eq!(crs.epsg, Some(32617));
        let e = read_dem(&[0xff, 0xfe], DemFormat::Asc, &src, &ReadLimits::default()).unwrap_err();
        assert!(e.to_string().contains("UTF-8"), "{e}");
    }
}
