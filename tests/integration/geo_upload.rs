//! DEM uploads over a real socket: every format by Content-Type, CRS from
//! the file, a `.prj` or an EPSG code, the geographic → UTM rule, and
//! corrupt, truncated and oversized bodies.

use crate::support::server::{small_config, start};
use crate::support::{data, problem};
use reqwest::StatusCode;
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().expect("number")
}

/// An SRTM 3″ tile: heights = 100 + column, a void at (10, 10).
fn hgt_tile() -> Vec<u8> {
    let mut bytes = Vec::with_capacity(1201 * 1201 * 2);
    for r in 0..1201 {
        for c in 0..1201i16 {
            let h: i16 = if (r, c) == (10, 10) {
                -32768
            } else {
                100 + c / 10
            };
            bytes.extend_from_slice(&h.to_be_bytes());
        }
    }
    bytes
}

#[tokio::test]
async fn geotiffs_keep_their_projected_frame() {
    let s = start(small_config()).await;
    let t = s
        .upload("?name=christmas", "image/tiff", data("ChrismasTerrain.tif"))
        .await;
    assert_eq!(
        (t["cols"].as_u64(), t["rows"].as_u64()),
        (Some(1045), Some(879))
    );
    assert_eq!(t["cell_size"], 5.0);
    // Tie point (566710, 8842640) at pixel (0, 0), PixelIsArea: first sample
    // half a pixel in.
    assert!((f(&t["extent"]["x_min"]) - 566_712.5).abs() < 1e-6);
    assert!((f(&t["extent"]["y_max"]) - 8_842_637.5).abs() < 1e-6);
    let crs = &t["crs"];
    assert_eq!(crs["epsg"], 28348);
    assert!(crs["proj"]
        .as_str()
        .expect("proj")
        .contains("+zone=48 +south"));
    let b = crs["bbox_wgs84"].as_array().expect("bbox");
    // Christmas Island's north-east: about 105.61–105.66 E, 10.47–10.51 S.
    assert!(
        f(&b[0]) > 105.60 && f(&b[2]) < 105.66 && f(&b[1]) > -10.51 && f(&b[3]) < -10.46,
        "{b:?}"
    );
    // Olinda: user-defined UTM 25S on GRS80, no EPSG code; by octet-stream sniffing.
    let t = s
        .upload(
            "",
            "application/octet-stream",
            data("olinda_dem_utm25s.tif"),
        )
        .await;
    assert_eq!(t["cols"], 111);
    assert!(t["crs"]["epsg"].is_null());
    assert!(t["crs"]["proj"]
        .as_str()
        .expect("proj")
        .contains("+zone=25 +south"));
    let b = t["crs"]["bbox_wgs84"].as_array().expect("bbox");
    assert!(
        f(&b[0]) > -35.0 && f(&b[2]) < -34.8 && f(&b[1]) > -8.1 && f(&b[3]) < -7.9,
        "{b:?}"
    );
}

#[tokio::test]
async fn ascii_grids_take_a_prj_or_an_epsg_code() {
    let s = start(small_config()).await;
    let prj = String::from_utf8(data("jacksboro_fault_dem_utm16n_90m.prj")).expect("text");
    let url = reqwest::Url::parse_with_params(
        &s.url("/v1/terrains"),
        [("name", "jacksboro"), ("prj", prj.as_str())],
    )
    .expect("url");
    let r = s
        .client
        .post(url)
        .header("content-type", "text/plain")
        .body(data("jacksboro_fault_dem_utm16n_90m.asc"))
        .send()
        .await
        .expect("POST");
    assert_eq!(r.status(), StatusCode::CREATED);
    let t: Value = r.json().await.expect("json");
    assert_eq!(t["crs"]["epsg"], 32616);
    assert_eq!(
        (t["cols"].as_u64(), t["cell_size"].as_f64()),
        (Some(325), Some(90.0))
    );
    // The same grid with ?epsg= instead, as application/x-esri-ascii-grid.
    let t = s
        .upload(
            "?epsg=32616",
            "application/x-esri-ascii-grid",
            data("jacksboro_fault_dem_utm16n_90m.asc"),
        )
        .await;
    assert_eq!(t["crs"]["epsg"], 32616);
    // No CRS: local-only, NODATA filled and counted.
    let t = s.upload("", "text/plain", data("hugo_site.asc")).await;
    assert!(t.get("crs").is_none());
    assert_eq!(t["filled_cells"], 2028);
}

#[tokio::test]
async fn geographic_grids_are_resampled_onto_utm() {
    let s = start(small_config()).await;
    let t = s
        .upload(
            "?epsg=4326&name=jacksboro-deg",
            "text/plain",
            data("jacksboro_fault_dem.asc"),
        )
        .await;
    let crs = &t["crs"];
    assert_eq!(crs["epsg"], 32616, "UTM zone of the centre (84.25°W → 16N)");
    assert_eq!(crs["units"], "metre");
    assert!(crs["resampled_from"]
        .as_str()
        .expect("text")
        .contains("geographic"));
    // 3″ cells are ≈ 74.6 m east-west at 36.6°N (the finer axis).
    let cell = f(&t["cell_size"]);
    assert!((74.0..75.2).contains(&cell), "{cell}");
    // Independent check: the 90 m UTM version of the same DEM (resampled
    // elsewhere) agrees at the same places within a few metres on average.
    let utm = s
        .upload(
            "?epsg=32616",
            "text/plain",
            data("jacksboro_fault_dem_utm16n_90m.asc"),
        )
        .await;
    let (mut sum, mut n) = (0.0, 0);
    let pts: Vec<String> = (0..40)
        .map(|i| {
            let x = 735_000.0 + 500.0 * f64::from(i % 8) * 5.0;
            let y = 4_040_000.0 + 5_000.0 * f64::from(i / 8);
            format!("{x},{y}")
        })
        .collect();
    let q = pts.join(";");
    let a = s
        .get_json(&format!(
            "/v1/terrains/{}/elevation?points={q}",
            t["id"].as_str().expect("id")
        ))
        .await;
    let b = s
        .get_json(&format!(
            "/v1/terrains/{}/elevation?points={q}",
            utm["id"].as_str().expect("id")
        ))
        .await;
    for (p, q) in a["samples"]
        .as_array()
        .expect("s")
        .iter()
        .zip(b["samples"].as_array().expect("s"))
    {
        sum += (f(&p["z"]) - f(&q["z"])).abs();
        n += 1;
    }
    let mean = sum / f64::from(n);
    eprintln!("resampled vs 90 m UTM: mean abs height difference {mean:.2} m over {n} points");
    assert!(mean < 5.0, "mean |Δh| = {mean} m over {n} points");
}

#[tokio::test]
async fn srtm_tiles_by_name_or_origin() {
    let s = start(small_config()).await;
    let t = s
        .upload("?name=N45E006.hgt", "application/x-hgt", hgt_tile())
        .await;
    assert_eq!(
        t["filled_cells"], 1,
        "the void is filled from its neighbours"
    );
    assert_eq!(t["crs"]["epsg"], 32632, "6.5°E, 45.5°N is UTM 32N");
    let b = t["crs"]["bbox_wgs84"].as_array().expect("bbox");
    assert!(
        f(&b[0]) >= 6.0 && f(&b[2]) <= 7.0 && f(&b[1]) >= 45.0 && f(&b[3]) <= 46.0,
        "{b:?}"
    );
    assert!(
        f(&b[0]) < 6.01 && f(&b[3]) > 45.99,
        "nearly the whole tile: {b:?}"
    );
    // Explicit origin, octet-stream with ?format=hgt.
    let t = s
        .upload(
            "?format=hgt&origin=-84,36",
            "application/octet-stream",
            hgt_tile(),
        )
        .await;
    assert_eq!(t["crs"]["epsg"], 32617, "83.5°W is UTM 17N");
    // Without a name or origin the tile cannot be placed.
    let p = problem(
        s.post_bytes("/v1/terrains", "application/x-hgt", hgt_tile())
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(p["detail"].as_str().expect("d").contains("N36W084"), "{p}");
    // A truncated tile.
    let mut short = hgt_tile();
    short.truncate(1000);
    problem(
        s.post_bytes("/v1/terrains?name=N45E006.hgt", "application/x-hgt", short)
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
}

#[tokio::test]
async fn bad_uploads_are_problems() {
    let s = start({
        let mut config = small_config();
        config.limits.max_dem_cells = 500_000;
        config
    })
    .await;
    // Over the cell limit: refused from the header (1045 x 879 > 500k).
    let p = problem(
        s.post_bytes("/v1/terrains", "image/tiff", data("ChrismasTerrain.tif"))
            .await,
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    assert_eq!(p["limit"], "max_dem_cells");
    assert_eq!(p["limit_value"], 500_000);
    // Truncated and corrupt GeoTIFFs.
    let mut olinda = data("olinda_dem_utm25s.tif");
    olinda.truncate(olinda.len() / 2);
    problem(
        s.post_bytes("/v1/terrains", "image/tiff", olinda).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let p = problem(
        s.post_bytes("/v1/terrains", "image/tiff", b"GIF89a not a tiff".to_vec())
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(p["detail"].as_str().expect("d").contains("GeoTIFF"), "{p}");
    // Query values.
    for (query, pointer) in [
        ("?epsg=0", "epsg"),
        ("?epsg=70000", "epsg"),
        ("?origin=6", "origin"),
    ] {
        let p = problem(
            s.post_bytes(
                &format!("/v1/terrains{query}"),
                "text/plain",
                data("hugo_site.asc"),
            )
            .await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(p["errors"][0]["pointer"], pointer, "{query}");
    }
    let long = "x".repeat(9000);
    let p = problem(
        s.post_bytes(
            &format!("/v1/terrains?prj={long}"),
            "text/plain",
            data("hugo_site.asc"),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(p["errors"][0]["pointer"], "prj");
    problem(
        s.post_bytes(
            "/v1/terrains?format=shapefile",
            "text/plain",
            data("hugo_site.asc"),
        )
        .await,
        StatusCode::BAD_REQUEST,
    )
    .await;
    // An EPSG code the database does not know, a broken .prj, a wrong type.
    let p = problem(
        s.post_bytes("/v1/terrains?epsg=1", "text/plain", data("hugo_site.asc"))
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(p["detail"].as_str().expect("d").contains("EPSG:1"), "{p}");
    problem(
        s.post_bytes(
            "/v1/terrains?prj=PROJCS%5B%22x",
            "text/plain",
            data("hugo_site.asc"),
        )
        .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    problem(
        s.post_bytes("/v1/terrains", "image/png", vec![1, 2, 3])
            .await,
        StatusCode::UNSUPPORTED_MEDIA_TYPE,
    )
    .await;
}
