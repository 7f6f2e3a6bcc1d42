//! Bounds on every number, over HTTP: DEM heights outside the physical
//! range name the file's cell, absurd cell sizes and extents name their
//! field, `1e999` names its field, iterations have a maximum, and a
//! terrain at the edge of the bounds still draws with finite numbers.

use crate::support::server::{small_config, start};
use crate::support::{pointers, problem};
use reqwest::StatusCode;
use serde_json::{json, Value};

fn detail(p: &Value) -> &str {
    p["detail"].as_str().expect("detail")
}

#[tokio::test]
async fn dem_heights_outside_the_physical_range_name_the_file_cell() {
    let s = start(small_config()).await;
    // ESRI ASCII: row 2 of the file (from the top), column 3.
    let asc = "ncols 3\nnrows 3\nxllcorner 0\nyllcorner 0\ncellsize 10\n\
               1 2 3\n4 5 30000\n7 8 9\n";
    let p = problem(
        s.post_bytes("/v1/terrains", "text/plain", asc.into()).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(p["type"], "urn:ridgeline:problem:invalid-terrain");
    assert!(detail(&p).contains("file row 2, column 3"), "{p}");
    assert!(
        detail(&p).contains("30000 m") && detail(&p).contains("-12000 to 9000"),
        "{p}"
    );
    // 3e38 m, the float32 value the issue found accepted.
    let asc = asc.replace("30000", "3e38");
    let p = problem(
        s.post_bytes("/v1/terrains", "text/plain", asc.into()).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(detail(&p).contains("3e38 m"), "{p}");
    // SRTM: a 9,500 m spike at file row 5, column 7 (1-based).
    let mut tile = vec![0u8; 1201 * 1201 * 2];
    let at = (4 * 1201 + 6) * 2;
    tile[at..at + 2].copy_from_slice(&9500i16.to_be_bytes());
    let p = problem(
        s.post_bytes("/v1/terrains?name=N45E006.hgt", "application/x-hgt", tile)
            .await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(detail(&p).contains("file row 5, column 7"), "{p}");
    // The NODATA rule comes first: a filled void is no offender.
    let asc = "ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 10\nNODATA_value -9999\n\
               1 -9999 3\n4 5 6\n";
    s.upload("", "text/plain", asc.into()).await;
}

#[tokio::test]
async fn json_terrains_name_the_field_that_is_out_of_bounds() {
    let s = start(small_config()).await;
    let grid = |cell_size: Value, origin: Value, heights: Vec<f64>| json!({"grid": {"cols": 2, "rows": 2, "cell_size": cell_size, "origin": origin, "heights": heights}});
    let flat = vec![1.0; 4];
    for (body, pointer) in [
        (
            grid(json!(1e308), json!([0, 0]), flat.clone()),
            "/grid/cell_size",
        ),
        (
            grid(json!(0.0), json!([0, 0]), flat.clone()),
            "/grid/cell_size",
        ),
        (
            grid(json!(10), json!([1e300, 0]), flat.clone()),
            "/grid/origin",
        ),
        (
            grid(json!(10), json!([0, 0]), vec![1.0, 2.0, 9001.0, 4.0]),
            "/grid/heights/2",
        ),
        (
            grid(json!(10), json!([0, 0]), vec![1.0, 2.0, 3.0]),
            "/grid/heights",
        ),
        (
            grid(json!(10), json!([0, 0]), vec![1.0, -1e30, 3.0, 4.0]),
            "/grid/heights/1",
        ),
        (
            json!({"synthetic": {"width": 1e308, "height": 1000, "cell_size": 10, "peaks": 3, "max_height": 100, "seed": 1}}),
            "/synthetic/width",
        ),
        (
            json!({"synthetic": {"width": 1000, "height": 1000, "cell_size": 1e308, "peaks": 3, "max_height": 100, "seed": 1}}),
            "/synthetic/cell_size",
        ),
        (
            json!({"synthetic": {"width": 1000, "height": 1000, "cell_size": 10, "peaks": 3, "max_height": 20000, "seed": 1}}),
            "/synthetic/max_height",
        ),
        (
            json!({"synthetic": {"width": 1000, "height": 1000, "cell_size": 10, "peaks": 5000, "max_height": 100, "seed": 1}}),
            "/synthetic/peaks",
        ),
    ] {
        let r = s.post_json("/v1/terrains", &body).await;
        assert_eq!(r.status(), StatusCode::UNPROCESSABLE_ENTITY, "{body}");
        let p = problem(r, StatusCode::UNPROCESSABLE_ENTITY).await;
        assert_eq!(pointers(&p), [pointer], "{body}: {p}");
        assert!(!detail(&p).contains("inf"), "{p}");
    }
    let mut thin = grid(json!(10), json!([0, 0]), vec![1.0, 2.0]);
    thin["grid"]["cols"] = json!(1);
    let p = problem(
        s.post_json("/v1/terrains", &thin).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(pointers(&p), ["/grid/cols"], "{p}");
    // Over the generator's own cell limit too: the configured limit is named.
    let huge = json!({"synthetic": {"width": 1e7, "height": 1e7, "cell_size": 1, "peaks": 3, "max_height": 100, "seed": 1}});
    let p = problem(
        s.post_json("/v1/terrains", &huge).await,
        StatusCode::PAYLOAD_TOO_LARGE,
    )
    .await;
    assert_eq!(p["limit"], "max_dem_cells");
    assert_eq!(p["limit_value"], ridgeline::config::DEFAULT_MAX_DEM_CELLS);
    // A grid wider than 10,000 km: named by its cell size.
    let mut wide = grid(json!(100_000), json!([0, 0]), vec![0.0; 204]);
    wide["grid"]["cols"] = json!(102);
    wide["grid"]["rows"] = json!(2);
    let p = problem(
        s.post_json("/v1/terrains", &wide).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(pointers(&p), ["/grid/cell_size"], "{p}");
}

/// `1e999` is JSON but no f64: a 422 at its field, not a 400 for the body.
#[tokio::test]
async fn out_of_range_numbers_name_their_field() {
    let s = start(small_config()).await;
    for (path, body, pointer) in [
        (
            "/v1/jobs",
            r#"{"scenario": "paper-s1", "population": 1e999}"#,
            "/population",
        ),
        (
            "/v1/jobs",
            r#"{"scenario": {"terrain": "builtin:paper", "start": [100, 500, 1e999], "goal": [500, 100, 300]}}"#,
            "/scenario/start/2",
        ),
        (
            "/v1/terrains",
            r#"{"grid": {"cols": 2, "rows": 2, "cell_size": -1e999, "heights": [1, 2, 3, 4]}}"#,
            "/grid/cell_size",
        ),
    ] {
        let p = problem(
            s.post_bytes(path, "application/json", body.into()).await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(pointers(&p), [pointer], "{body}: {p}");
    }
}

#[tokio::test]
async fn iterations_have_a_maximum_of_their_own() {
    let s = start(small_config()).await;
    for path in ["/v1/jobs", "/v1/studies"] {
        let body = json!({"scenario": "paper-s1", "population": 2, "iterations": 1_000_001});
        let p = problem(
            s.post_json(path, &body).await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(pointers(&p), ["/iterations"], "{p}");
        assert!(
            p["errors"][0]["message"]
                .as_str()
                .expect("m")
                .contains("1000000"),
            "{p}"
        );
    }
}

#[tokio::test]
async fn a_terrain_at_the_edge_of_the_bounds_draws_with_finite_numbers() {
    let s = start(small_config()).await;
    // 100 km cells, 9,900 km wide, origin near −1e8, heights at both ends.
    let (cols, rows) = (100usize, 3usize);
    let heights: Vec<f64> = (0..cols * rows)
        .map(|i| if i % 2 == 0 { -12_000.0 } else { 9_000.0 })
        .collect();
    let body = json!({"name": "edge", "grid": {
        "cols": cols, "rows": rows, "cell_size": 100_000.0,
        "origin": [-99_000_000.0, 99_000_000.0], "heights": heights}});
    let r = s.post_json("/v1/terrains", &body).await;
    assert_eq!(r.status(), StatusCode::CREATED);
    let terrain: Value = r.json().await.expect("terrain");
    // serde_json writes a non-finite f64 as null.
    for key in ["x_min", "x_max", "y_min", "y_max"] {
        assert!(
            terrain["extent"][key].as_f64().is_some_and(f64::is_finite),
            "{terrain}"
        );
    }
    for key in ["min", "max", "mean"] {
        assert!(
            terrain["stats"][key].as_f64().is_some_and(f64::is_finite),
            "{terrain}"
        );
    }
    let id = terrain["id"].as_str().expect("id");
    let r = s.get(&format!("/v1/terrains/{id}/preview.svg")).await;
    assert_eq!(r.status(), StatusCode::OK);
    let svg = r.text().await.expect("svg");
    let doc = roxmltree::Document::parse(&svg).expect("well-formed SVG");
    // Every number drawn is finite (the raster's base64 is no number).
    let not_finite = |text: &str| {
        text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '.' || c == '-'))
            .any(|t| matches!(t.trim_start_matches('-'), "inf" | "NaN"))
    };
    for node in doc.descendants() {
        for a in node.attributes().filter(|a| a.name() != "href") {
            assert!(!not_finite(a.value()), "{}={:?}", a.name(), a.value());
        }
        if let Some(text) = node.text() {
            assert!(!not_finite(text), "{text:?}");
        }
    }
}
