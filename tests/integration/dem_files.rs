//! DEM files as they come (issue 13, item 1): a 1″ SRTM tile with the
//! default limits, gzip bodies (and a gzip bomb), non-square pixels, Web
//! Mercator grids, and a Lambert `.prj` without an EPSG code. Every
//! expected number is computed here from the test's own formulas.

use crate::support::server::{small_config, start, Server};
use crate::support::{data, problem};
use reqwest::StatusCode;
use ridgeline::geo::Projector;
use serde_json::Value;
use std::io::Write;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

/// WGS 84 meridian radius of curvature at `lat` (degrees): metres per
/// radian of latitude.
fn meridian_radius(lat: f64) -> f64 {
    let (a, fl) = (6_378_137.0, 1.0 / 298.257_223_563);
    let e2 = fl * (2.0 - fl);
    let s = lat.to_radians().sin();
    a * (1.0 - e2) / (1.0 - e2 * s * s).powf(1.5)
}

/// The local coordinates of lon/lat in the terrain's frame.
fn local(terrain: &Value, lon: f64, lat: f64) -> (f64, f64) {
    let proj = terrain["crs"]["proj"].as_str().expect("proj");
    Projector::new(proj)
        .expect("projector")
        .from_wgs84(lon, lat)
        .expect("inside")
}

/// Heights the service samples at local points.
async fn heights_at(s: &Server, terrain: &Value, points: &[(f64, f64)]) -> Vec<f64> {
    let list: Vec<String> = points
        .iter()
        .map(|(x, y)| format!("{x:.3},{y:.3}"))
        .collect();
    let id = terrain["id"].as_str().expect("id");
    let v = s
        .get_json(&format!(
            "/v1/terrains/{id}/elevation?points={}",
            list.join(";")
        ))
        .await;
    v["samples"]
        .as_array()
        .expect("samples")
        .iter()
        .map(|p| f(&p["z"]))
        .collect()
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).expect("gzip");
    e.finish().expect("gzip")
}

async fn post_gzip(
    s: &Server,
    query: &str,
    content_type: &str,
    body: Vec<u8>,
) -> reqwest::Response {
    s.client
        .post(s.url(&format!("/v1/terrains{query}")))
        .header("content-type", content_type)
        .header("content-encoding", "gzip")
        .body(body)
        .send()
        .await
        .expect("POST")
}

/// SRTM 1″ tile N46E007: height = 1000 + (file column) / 2 − (file row) / 3
/// (integer metres), one void.
fn one_second_tile() -> Vec<u8> {
    let mut bytes = Vec::with_capacity(3601 * 3601 * 2);
    for r in 0..3601i32 {
        for c in 0..3601i32 {
            let h = if (r, c) == (100, 100) {
                -32768
            } else {
                (1000 + c / 2 - r / 3) as i16
            };
            bytes.extend_from_slice(&h.to_be_bytes());
        }
    }
    bytes
}

fn tile_height(lon: f64, lat: f64) -> f64 {
    let c = (lon - 7.0) * 3600.0;
    let r = (47.0 - lat) * 3600.0;
    1000.0 + c / 2.0 - r / 3.0
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_one_arc_second_srtm_tile_uploads_with_the_default_limits() {
    let config = small_config();
    assert_eq!(
        (config.limits.max_upload_bytes, config.limits.max_dem_cells),
        (64 * 1024 * 1024, 16_000_000),
        "this test is about the defaults"
    );
    let s = start(config).await;
    let tile = one_second_tile();
    assert_eq!(tile.len(), 25_934_402);
    let started = std::time::Instant::now();
    let t = s
        .upload("?name=N46E007.hgt", "application/x-hgt", tile)
        .await;
    eprintln!("1″ tile uploaded in {:?}", started.elapsed());
    assert_eq!(t["crs"]["epsg"], 32632, "{}", t["crs"]);
    assert_eq!(t["filled_cells"], 1);
    // 1″ at 46.5° N is 21.3 m east-west and 30.9 m north-south; 21.3 m cells
    // would be 3601 × 5200 = 18.7 M, over 16 M, so the cell grows to fit.
    let cells = t["cols"].as_u64().expect("cols") * t["rows"].as_u64().expect("rows");
    let cell = f(&t["cell_size"]);
    assert!(cells <= 16_000_000 && cells > 15_500_000, "{cells}");
    assert!((22.0..24.0).contains(&cell), "{cell}");
    let from = t["crs"]["resampled_from"].as_str().expect("resampled_from");
    assert!(
        from.contains("grown from") && from.contains("max_dem_cells"),
        "{from}"
    );
    // Heights where the tile's formula says, at three lon/lat points.
    let places = [(7.5, 46.5), (7.2, 46.2), (7.81, 46.77)];
    let points: Vec<(f64, f64)> = places
        .iter()
        .map(|&(lon, lat)| local(&t, lon, lat))
        .collect();
    let got = heights_at(&s, &t, &points).await;
    for ((lon, lat), z) in places.iter().zip(got) {
        let want = tile_height(*lon, *lat);
        assert!((z - want).abs() < 1.5, "({lon}, {lat}): {z} vs {want}");
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn gzip_uploads_are_decoded_and_a_gzip_bomb_stops_at_the_limit() {
    let s = start(small_config()).await;
    let plain = s
        .upload("", "image/tiff", data("ChrismasTerrain.tif"))
        .await;
    let r = post_gzip(&s, "", "image/tiff", gzip(&data("ChrismasTerrain.tif"))).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let zipped: Value = r.json().await.expect("json");
    for key in ["cols", "rows", "cell_size", "extent", "stats"] {
        assert_eq!(zipped[key], plain[key], "{key}");
    }

    // 100 MiB of zeros in about 100 kB: the decompressed body is cut at
    // max_upload_bytes (64 MiB), a 413 naming it.
    let mut bomb = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..100 {
        bomb.write_all(&zeros).expect("gzip");
    }
    let bomb = bomb.finish().expect("gzip");
    assert!(bomb.len() < 1 << 20, "{}", bomb.len());
    let p = problem(
        post_gzip(&s, "?format=hgt", "application/octet-stream", bomb).await,
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    assert_eq!(p["limit"], "max_upload_bytes");
    assert_eq!(p["limit_value"], 64 * 1024 * 1024);

    // Broken gzip is a 400; another encoding a 415; both problems.
    let mut broken = gzip(&data("olinda_dem_utm25s.tif"));
    broken.truncate(broken.len() / 2);
    problem(
        post_gzip(&s, "", "image/tiff", broken).await,
        StatusCode::BAD_REQUEST,
    )
    .await;
    let r = s
        .client
        .post(s.url("/v1/terrains"))
        .header("content-type", "image/tiff")
        .header("content-encoding", "br")
        .body(vec![1, 2, 3])
        .send()
        .await
        .expect("POST");
    let p = problem(r, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    assert!(p["detail"].as_str().expect("detail").contains("br"), "{p}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dem_files_get_max_upload_bytes_and_json_keeps_max_body_bytes() {
    let s = start({
        let mut config = small_config();
        config.limits.max_body_bytes = 4096;
        config.limits.max_upload_bytes = 1_000_000;
        config
    })
    .await;
    // Olinda (50 kB) is over the JSON limit but a DEM file: accepted.
    s.upload("", "image/tiff", data("olinda_dem_utm25s.tif"))
        .await;
    // Chrismas (3.7 MB) is over the upload limit, refused from its length.
    let p = problem(
        s.post_bytes("/v1/terrains", "image/tiff", data("ChrismasTerrain.tif"))
            .await,
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    assert_eq!(
        (p["limit"].as_str(), p["limit_value"].as_u64()),
        (Some("max_upload_bytes"), Some(1_000_000))
    );
    // A JSON terrain over max_body_bytes is refused by that limit.
    let big = serde_json::json!({"grid": {"cols": 30, "rows": 30, "cell_size": 10.0,
        "origin": [0.0, 0.0], "heights": vec![12.345_678; 900]}});
    let p = problem(
        s.post_json("/v1/terrains", &big).await,
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    assert_eq!(p["limit"], "max_body_bytes");
}

/// A GeoTIFF (tiff's own encoder) of u16 heights on WGS 84 degrees with
/// `dx` × `dy` pixels from (`lon0`, `lat0`) at the north-west corner.
fn geographic_tiff(
    cols: u32,
    rows: u32,
    dx: f64,
    dy: f64,
    lon0: f64,
    lat0: f64,
    h: impl Fn(f64, f64) -> f64,
) -> Vec<u8> {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let mut buf = std::io::Cursor::new(Vec::new());
    let mut enc = TiffEncoder::new(&mut buf).expect("encoder");
    let mut img = enc
        .new_image::<colortype::Gray16>(cols, rows)
        .expect("image");
    let e = img.encoder();
    e.write_tag(Tag::ModelPixelScaleTag, &[dx, dy, 0.0][..])
        .expect("tag");
    e.write_tag(Tag::ModelTiepointTag, &[0.0, 0.0, 0.0, lon0, lat0, 0.0][..])
        .expect("tag");
    // Geographic model, PixelIsArea, WGS 84.
    e.write_tag(
        Tag::GeoKeyDirectoryTag,
        &[
            1u16, 1, 0, 3, 1024, 0, 1, 2, 1025, 0, 1, 1, 2048, 0, 1, 4326,
        ][..],
    )
    .expect("tag");
    let data: Vec<u16> = (0..rows)
        .flat_map(|r| {
            let h = &h;
            (0..cols).map(move |c| {
                let lon = lon0 + (f64::from(c) + 0.5) * dx;
                let lat = lat0 - (f64::from(r) + 0.5) * dy;
                h(lon, lat).round() as u16
            })
        })
        .collect();
    img.write_data(&data).expect("pixels");
    buf.into_inner()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn non_square_geographic_pixels_are_resampled_onto_utm() {
    let s = start(small_config()).await;
    // 0.00275° × 0.00211° pixels over 10.0–10.55° E, 45.7–45.3° N.
    let (dx, dy) = (0.00275, 0.00211);
    let h = |lon: f64, lat: f64| 200.0 + (lon - 10.0) * 2000.0 + (45.7 - lat) * 3000.0;
    let t = s
        .upload(
            "?name=nonsquare",
            "image/tiff",
            geographic_tiff(200, 190, dx, dy, 10.0, 45.7, h),
        )
        .await;
    assert_eq!(t["crs"]["epsg"], 32632);
    // East-west 0.00275° at 45.5° N = 214.6 m, north-south 0.00211° = 234.4 m.
    let cell = f(&t["cell_size"]);
    assert!((cell - 214.6).abs() < 1.0, "{cell}");
    let places = [(10.27, 45.5), (10.05, 45.35), (10.5, 45.65)];
    let points: Vec<(f64, f64)> = places
        .iter()
        .map(|&(lon, lat)| local(&t, lon, lat))
        .collect();
    for ((lon, lat), z) in places.iter().zip(heights_at(&s, &t, &points).await) {
        assert!((z - h(*lon, *lat)).abs() < 1.0, "({lon}, {lat}): {z}");
    }
}

/// Web Mercator y of a latitude (spherical, R = 6378137 m).
fn merc_y(lat: f64) -> f64 {
    6_378_137.0
        * (std::f64::consts::FRAC_PI_4 + lat.to_radians() / 2.0)
            .tan()
            .ln()
}

fn merc_lat(y: f64) -> f64 {
    (2.0 * (y / 6_378_137.0).exp().atan() - std::f64::consts::FRAC_PI_2).to_degrees()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn web_mercator_grids_measure_ground_distances_right() {
    let s = start(small_config()).await;
    // 300 × 300 cells of 100 Mercator metres from (6° E, 48.9° N): about
    // 30 × 30 km of Mercator, 19.7 × 19.7 km of ground. Height = 100 m per
    // km north of 48.9° N along the meridian.
    let (x0, y0) = (6.0f64.to_radians() * 6_378_137.0, merc_y(48.9));
    let n = 300;
    let height = |lat: f64| (lat - 48.9).to_radians() * meridian_radius(48.95) / 10.0;
    let mut asc = format!("ncols {n}\nnrows {n}\nxllcenter {x0}\nyllcenter {y0}\ncellsize 100\n");
    for r in (0..n).rev() {
        let lat = merc_lat(y0 + f64::from(r) * 100.0);
        let row: Vec<String> = (0..n).map(|_| format!("{:.3}", height(lat))).collect();
        asc.push_str(&row.join(" "));
        asc.push('\n');
    }
    let t = s
        .upload("?epsg=3857&name=merc", "text/plain", asc.into_bytes())
        .await;
    assert_eq!(t["crs"]["epsg"], 32632, "{}", t["crs"]);
    assert!(
        t["crs"]["resampled_from"]
            .as_str()
            .is_some_and(|s| s.contains("EPSG:3857")),
        "{}",
        t["crs"]
    );
    // Two points on 6.1° E 10 km apart along the meridian, about 49° N.
    let lat_a = 48.95;
    let lat_b = lat_a + (10_000.0 / meridian_radius(lat_a + 0.045)).to_degrees();
    let (a, b) = (local(&t, 6.1, lat_a), local(&t, 6.1, lat_b));
    let planned = (b.0 - a.0).hypot(b.1 - a.1);
    assert!(
        (planned / 10_000.0 - 1.0).abs() < 0.005,
        "10 km measure {planned} m in the terrain's frame"
    );
    // And the ground there is where the file put it: 1,000 m apart in height.
    let z = heights_at(&s, &t, &[a, b]).await;
    assert!((z[1] - z[0] - 1000.0).abs() < 5.0, "{z:?}");
    assert!((z[0] - height(lat_a)).abs() < 2.0, "{z:?}");
}

/// EPSG Guidance Note 7-2's Lambert Conic Conformal (2SP) example (NAD27 /
/// Texas South Central) with its false easting in metres (2,000,000 US ft
/// = 609,601.219 m) instead of feet, as an ESRI `.prj` without AUTHORITY.
const LCC_PRJ: &str = r#"PROJCS["Texas_South_Central_metres",GEOGCS["GCS_North_American_1927",DATUM["D_North_American_1927",SPHEROID["Clarke_1866",6378206.4,294.9786982]],PRIMEM["Greenwich",0.0],UNIT["Degree",0.0174532925199433]],PROJECTION["Lambert_Conformal_Conic"],PARAMETER["False_Easting",609601.2192024384],PARAMETER["False_Northing",0.0],PARAMETER["Central_Meridian",-99.0],PARAMETER["Standard_Parallel_1",28.38333333333333],PARAMETER["Standard_Parallel_2",30.28333333333333],PARAMETER["Latitude_Of_Origin",27.83333333333333],UNIT["Meter",1.0]]"#;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lambert_prj_without_an_epsg_code_is_georeferenced() {
    let s = start(small_config()).await;
    // The guidance note: 28°30' N, 96°00' W is E = 2,963,503.91 US ft,
    // N = 254,759.80 US ft, that is (903,277.80 m, 77,650.94 m).
    let ft = 1200.0 / 3937.0;
    let (e, n) = (2_963_503.91 * ft, 254_759.80 * ft);
    // A 50 × 50 grid of 100 m cells centred on that point.
    let mut asc = format!(
        "ncols 50\nnrows 50\nxllcenter {}\nyllcenter {}\ncellsize 100\n",
        e - 2450.0,
        n - 2450.0
    );
    for _ in 0..50 {
        asc.push_str(&vec!["100"; 50].join(" "));
        asc.push('\n');
    }
    let url =
        reqwest::Url::parse_with_params(&s.url("/v1/terrains"), [("prj", LCC_PRJ)]).expect("url");
    let r = s
        .client
        .post(url)
        .header("content-type", "text/plain")
        .body(asc)
        .send()
        .await
        .expect("POST");
    let status = r.status();
    let t: Value = r.json().await.expect("json");
    assert_eq!(status, StatusCode::CREATED, "{t}");
    let proj = t["crs"]["proj"].as_str().expect("proj");
    assert!(proj.contains("+proj=lcc"), "{proj}");
    // Kept as it is (scale ≈ 1 between the standard parallels), so the
    // local frame is the Lambert grid itself.
    assert!(t["crs"]["resampled_from"].is_null(), "{}", t["crs"]);
    let (x, y) = local(&t, -96.0, 28.5);
    assert!(
        (x - e).abs() < 0.05 && (y - n).abs() < 0.05,
        "({x}, {y}) vs ({e}, {n})"
    );
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bbox_crops_the_upload_in_the_files_crs_or_in_wgs84() {
    let s = start(small_config()).await;
    let whole = s
        .upload("", "image/tiff", data("ChrismasTerrain.tif"))
        .await;
    // In the file's CRS (MGA zone 48): 1 km × 1 km of 5 m cells.
    let t = s
        .upload(
            "?bbox=567000,8840000,568000,8841000&bbox_crs=file",
            "image/tiff",
            data("ChrismasTerrain.tif"),
        )
        .await;
    let e = &t["extent"];
    assert!(
        f(&e["x_min"]) <= 567_000.0 && f(&e["x_max"]) >= 568_000.0,
        "{e}"
    );
    assert!(
        f(&e["y_min"]) <= 8_840_000.0 && f(&e["y_max"]) >= 8_841_000.0,
        "{e}"
    );
    assert!(
        t["cols"].as_u64() <= Some(203) && t["rows"].as_u64() <= Some(203),
        "{t}"
    );
    // The same ground as the whole file.
    let inside = [(567_123.0, 8_840_456.0), (567_890.0, 8_840_987.0)];
    assert_eq!(
        heights_at(&s, &t, &inside).await,
        heights_at(&s, &whole, &inside).await
    );
    // In WGS 84 degrees.
    let t = s
        .upload(
            "?bbox=105.62,-10.5,105.63,-10.49",
            "image/tiff",
            data("ChrismasTerrain.tif"),
        )
        .await;
    let b: Vec<f64> = t["crs"]["bbox_wgs84"]
        .as_array()
        .expect("bbox")
        .iter()
        .map(f)
        .collect();
    assert!(
        b[0] <= 105.62 && b[2] >= 105.63 && b[1] <= -10.5 && b[3] >= -10.49,
        "{b:?}"
    );
    assert!(b[2] - b[0] < 0.012 && b[3] - b[1] < 0.012, "{b:?}");
    // Bad boxes are 422s naming the parameter: a box off the grid once the
    // file is read, a reversed box or an unknown bbox_crs before (with a
    // small body, as a refused body is not read and ends the connection).
    for (query, pointer, body) in [
        (
            "?bbox=0,0,1,1&bbox_crs=file",
            "bbox",
            data("ChrismasTerrain.tif"),
        ),
        ("?bbox=105.63,-10.5,105.62,-10.49", "bbox", vec![0; 8]),
        ("?bbox=1,2,3,4&bbox_crs=utm", "bbox_crs", vec![0; 8]),
    ] {
        let p = problem(
            s.post_bytes(&format!("/v1/terrains{query}"), "image/tiff", body)
                .await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(crate::support::pointers(&p), [pointer], "{query}: {p}");
    }
}
