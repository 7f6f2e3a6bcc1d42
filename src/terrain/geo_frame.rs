//! The geo-reference a terrain carries: which CRS its local x/y are in and
//! where it lies on the globe (plain data; `geo` builds and converts with
//! it, so that what stores a terrain need not know projections).

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// What every exported height is measured from.
pub const HEIGHT_REFERENCE: &str =
    "orthometric: metres above mean sea level as the DEM gives them \
(the DEM's vertical datum, e.g. EGM96 for SRTM), not above the WGS 84 ellipsoid";

/// The coordinate reference system of a terrain and its WGS 84 footprint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[schema(example = json!({
    "epsg": 28348,
    "name": "GDA94 / MGA zone 48 (user-defined: UTM zone 48S on datum 6283)",
    "proj": "+proj=utm +zone=48 +south +ellps=GRS80 +towgs84=0,0,0,0,0,0,0 +units=m +no_defs",
    "units": "metre",
    "bbox_wgs84": [105.5361, -10.5785, 105.5841, -10.5384],
    "height_reference": HEIGHT_REFERENCE
}))]
pub struct GeoFrame {
    /// EPSG code of the local (metric) CRS, when known or implied.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub epsg: Option<u32>,
    /// Human-readable name of the CRS.
    pub name: String,
    /// PROJ string of the local CRS (what conversions use).
    pub proj: String,
    /// Unit of local x, y and the cell size: always `metre`.
    pub units: String,
    /// WGS 84 bounding box `[west, south, east, north]` (degrees).
    pub bbox_wgs84: [f64; 4],
    /// For a geographic DEM: its own CRS, before resampling onto `name`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub resampled_from: Option<String>,
    /// What heights are measured from.
    pub height_reference: String,
}
