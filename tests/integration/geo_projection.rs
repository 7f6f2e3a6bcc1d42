//! Projections against published coordinate pairs, and round trips.

use ridgeline::geo::{proj_for_epsg, Projector};

/// Degrees from degrees, minutes, seconds (sign on the degrees).
fn dms(d: f64, m: f64, s: f64) -> f64 {
    d.signum() * (d.abs() + m / 60.0 + s / 3600.0)
}

#[test]
fn flinders_peak_in_mga_zone_55() {
    // GDA Technical Manual (ICSM), worked example of the geographic → grid
    // conversion: Flinders Peak, GDA94 φ = −37°57′03.7203″,
    // λ = 144°25′29.5244″ → MGA zone 55 E 273 741.297 m, N 5 796 489.777 m.
    // GDA94 and WGS 84 coincide here (towgs84 zero), so the WGS 84 input is
    // the GDA94 position.
    let mga55 = Projector::new(proj_for_epsg(28355).expect("EPSG:28355")).expect("proj");
    let (lat, lon) = (dms(-37.0, 57.0, 3.7203), dms(144.0, 25.0, 29.5244));
    let (e, n) = mga55.from_wgs84(lon, lat).expect("forward");
    assert!((e - 273_741.297).abs() < 0.01, "E {e}");
    assert!((n - 5_796_489.777).abs() < 0.01, "N {n}");
    let (lon2, lat2) = mga55.to_wgs84(273_741.297, 5_796_489.777).expect("inverse");
    // 1e-7° is about 1 cm.
    assert!(
        (lon2 - lon).abs() < 1e-7 && (lat2 - lat).abs() < 1e-7,
        "{lon2} {lat2}"
    );
}

#[test]
fn snyder_transverse_mercator_example() {
    // Snyder, Map Projections — A Working Manual (USGS PP 1395), p. 269:
    // Clarke 1866, φ = 40°30′N, λ = 73°30′W, λ0 = 75°W, k0 = 0.9996 →
    // x = 127 106.5 m, y = 4 484 124.4 m (given to 0.1 m).
    // Geodetic coordinates on the same ellipsoid: no datum shift.
    let clarke =
        proj4rs::Proj::from_proj_string("+proj=longlat +ellps=clrk66 +no_defs").expect("proj");
    let tm = proj4rs::Proj::from_proj_string(
        "+proj=tmerc +lat_0=0 +lon_0=-75 +k=0.9996 +x_0=0 +y_0=0 +ellps=clrk66 +units=m +no_defs",
    )
    .expect("proj");
    let mut p = ((-73.5f64).to_radians(), 40.5f64.to_radians(), 0.0);
    proj4rs::transform::transform(&clarke, &tm, &mut p).expect("forward");
    let (x, y) = (p.0, p.1);
    assert!((x - 127_106.5).abs() < 0.1, "x {x}");
    assert!((y - 4_484_124.4).abs() < 0.1, "y {y}");
}

#[test]
fn round_trips_on_the_real_frames() {
    // ChrismasTerrain.tif's frame (GDA94 / MGA 48 as built from its GeoKeys)
    // and the UTM zones the resampling rule picks.
    for (proj, lon, lat) in [
        (
            "+proj=utm +zone=48 +south +ellps=GRS80 +towgs84=0,0,0,0,0,0,0 +units=m +no_defs",
            105.63,
            -10.49,
        ),
        (
            "+proj=utm +zone=16 +datum=WGS84 +units=m +no_defs",
            -84.25,
            36.6,
        ),
        (
            "+proj=utm +zone=25 +south +a=6378137 +rf=298.257222101 +units=m +no_defs",
            -34.87,
            -8.0,
        ),
    ] {
        let p = Projector::new(proj).expect("proj");
        let (x, y) = p.from_wgs84(lon, lat).expect("forward");
        let (lon2, lat2) = p.to_wgs84(x, y).expect("inverse");
        assert!(
            (lon2 - lon).abs() < 1e-9 && (lat2 - lat).abs() < 1e-9,
            "{proj}"
        );
        let (x2, y2) = p.from_wgs84(lon2, lat2).expect("forward");
        assert!((x2 - x).abs() < 0.001 && (y2 - y).abs() < 0.001, "{proj}");
    }
    // The island lies in MGA zone 48: the tie point of ChrismasTerrain.tif,
    // (566 710, 8 842 640), is about 105.61°E, 10.47°S.
    let mga48 = Projector::new(proj_for_epsg(28348).expect("EPSG:28348")).expect("proj");
    let (lon, lat) = mga48.to_wgs84(566_710.0, 8_842_640.0).expect("inverse");
    assert!(
        (lon - 105.6096).abs() < 0.001 && (lat + 10.4692).abs() < 0.001,
        "{lon} {lat}"
    );
}
