//! `/v1/terrains`: register (JSON or a DEM file body), list, read, delete,
//! sample elevations.

use super::auth::Authenticated;
use super::error::{ApiError, ApiResult, Problem};
use super::extract::{is_json, media_type, parse_json, ApiQuery, IdPath, UploadBytes};
use super::input;
use super::jobs::created;
use super::types::{
    ElevationQuery, ElevationResponse, ElevationSample, PageQuery, TerrainRequest,
    TerrainUploadQuery,
};
use super::AppState;
use crate::geo::{self, GeoTerrain};
use crate::jobs::{Page, TerrainId, TerrainView};
use crate::terrain::{
    self, DemFormat, DemSource, ReadLimits, Terrain, TerrainError, MAX_CELLS_HARD,
};
use axum::extract::{FromRequest, State};
use axum::http::{HeaderMap, StatusCode};
use axum::response::Response;
use axum::Json;

/// The upload route's own middleware: gzip bodies are decompressed as they
/// are read (tower-http), so `UploadBytes` counts the decompressed bytes
/// against `max_upload_bytes`; any other `Content-Encoding` is a 415
/// problem first. (The list shares the path; a GET has no body to decode.)
pub fn upload_layers(
    routes: utoipa_axum::router::UtoipaMethodRouter<AppState>,
) -> utoipa_axum::router::UtoipaMethodRouter<AppState> {
    use tower_http::decompression::RequestDecompressionLayer;
    use utoipa_axum::router::UtoipaMethodRouterExt;
    routes
        .layer(RequestDecompressionLayer::new().gzip(true))
        .layer(axum::middleware::from_fn(
            super::body_limit::refuse_unknown_encoding,
        ))
}

/// Default samples along a `line`.
pub const DEFAULT_LINE_SAMPLES: usize = 100;

/// Register a terrain.
///
/// `Content-Type: application/json`: a `TerrainRequest` (seeded synthetic
/// hills, or an inline grid). Otherwise the body is a DEM file, by type:
/// `image/tiff` (also `image/geotiff`, `application/geotiff`): GeoTIFF;
/// `application/x-hgt`: SRTM `.hgt` (tile corner from `?name=N45E006.hgt`
/// or `?origin=6,45`); `text/plain` or `application/x-esri-ascii-grid`:
/// ESRI ASCII grid (CRS from `?prj=` WKT or `?epsg=`);
/// `application/octet-stream`: the `?format=` given, or detected from the
/// content. `?format=` always wins over the Content-Type.
///
/// A DEM file may be up to `max_upload_bytes` (counted after decompression:
/// `Content-Encoding: gzip` is accepted); a JSON body up to `max_body_bytes`.
///
/// NODATA cells (GeoTIFF `GDAL_NODATA`, NaN, SRTM voids −32768, ASCII
/// `nodata_value`) are filled from their neighbours and counted in
/// `filled_cells`. Projected grids in metres are kept as they are; grids
/// in degrees are resampled onto the UTM zone of their centre; grids
/// without a CRS are local-only (no WGS 84 input or exports). Every grid
/// is checked against `max_dem_cells` before its pixel data is read.
#[utoipa::path(
    post, path = "/v1/terrains", tag = "terrains",
    params(TerrainUploadQuery),
    request_body(
        description = "A TerrainRequest as JSON, or a DEM file (GeoTIFF, SRTM .hgt, ESRI ASCII grid)",
        content(
            (TerrainRequest = "application/json"),
            (Vec<u8> = "image/tiff"),
            (Vec<u8> = "application/x-hgt"),
            (String = "text/plain"),
            (String = "application/x-esri-ascii-grid"),
            (Vec<u8> = "application/octet-stream"),
        )
    ),
    responses(
        (status = 201, description = "Registered", body = TerrainView,
         headers(("Location" = String, description = "/v1/terrains/{id}")),
         links(
             ("metadata" = (operation_id = "get_terrain", parameters(("id" = "$response.body#/id")))),
             ("elevation" = (operation_id = "elevation", parameters(("id" = "$response.body#/id")))),
             ("delete" = (operation_id = "delete_terrain", parameters(("id" = "$response.body#/id")))),
             ("preview" = (operation_id = "terrain_preview", parameters(("id" = "$response.body#/id"))))
         )),
        (status = 400, description = "Malformed body or query", body = Problem, content_type = "application/problem+json"),
        (status = 413, description = "DEM file over max_upload_bytes (after gzip decompression), JSON body over max_body_bytes, or grid over max_dem_cells", body = Problem, content_type = "application/problem+json",
         example = json!({"type": "urn:ridgeline:problem:payload-too-large", "title": "Payload too large", "status": 413,
                          "detail": "grid has 10000000000 cells, more than the limit of 16000000", "limit": "max_dem_cells", "limit_value": 16000000})),
        (status = 415, description = "Unsupported content type, or a Content-Encoding other than gzip", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Invalid or corrupt DEM, unknown CRS, bad query value, or a terrain larger than max_terrain_bytes on its own", body = Problem, content_type = "application/problem+json",
         example = json!({"type": "urn:ridgeline:problem:invalid-terrain", "title": "Invalid terrain", "status": 422,
                          "detail": "invalid GeoTIFF file: not a TIFF file"})),
        (status = 503, description = "Every upload slot (max_concurrent_uploads) is reading and decoding another upload: retry after Retry-After", body = Problem, content_type = "application/problem+json",
         headers(("Retry-After" = u64, description = "Seconds to wait before retrying"))),
        (status = 507, description = "The uploaded terrains are at max_terrains, or this one would take them over max_terrain_bytes (named in `limit`): delete some first", body = Problem, content_type = "application/problem+json",
         example = json!({"type": "urn:ridgeline:problem:insufficient-storage", "title": "Insufficient storage", "status": 507,
                          "detail": "100 uploaded terrains are stored, the limit max_terrains = 100; delete one (DELETE /v1/terrains/{id}) to make room",
                          "limit": "max_terrains", "limit_value": 100})),
    )
)]
pub async fn create_terrain(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    ApiQuery(q): ApiQuery<TerrainUploadQuery>,
    headers: HeaderMap,
    request: axum::extract::Request,
) -> ApiResult<Response> {
    let query_format = q.format;
    // The query is checked whatever the body, so a bad value is refused
    // rather than silently ignored by a JSON body.
    let upload = upload_options(q)?;
    // A full quota is refused before the body is parsed.
    state
        .blocking({
            let caller = caller.clone();
            move |state| state.service.terrains().check_room(&caller)
        })
        .await?;
    // One decoding slot for the whole upload, taken before the body is
    // read, so that bodies, rasters and grids in memory stay bounded.
    let _slot = state
        .uploads
        .clone()
        .try_acquire_owned()
        .map_err(|_| ApiError::uploads_busy(state.service.limits().max_concurrent_uploads))?;
    let UploadBytes(body) = UploadBytes::from_request(request, &state).await?;
    let media = media_type(&headers).unwrap_or_default();
    let max_cells = state.service.limits().max_dem_cells.min(MAX_CELLS_HARD);
    let max_bytes = state.service.limits().max_upload_bytes;
    type Build = Box<dyn FnOnce() -> ApiResult<GeoTerrain> + Send>;
    let local = |grid: Terrain| GeoTerrain {
        terrain: grid,
        frame: None,
    };
    let build: Build = if is_json(&media) && query_format.is_none() {
        // JSON is held to the JSON limit; only DEM files get max_upload_bytes.
        let json_limit = state.service.limits().max_body_bytes;
        if body.len() > json_limit {
            return Err(super::body_limit::too_large(json_limit));
        }
        let req: TerrainRequest = parse_json(&body)?;
        let name = input::label(req.name, "/name")?;
        match (req.synthetic, req.grid) {
            (Some(spec), None) => {
                // Bounds first, so the cell count below is finite; the
                // configured limit is the one a client hears of, even when
                // the spec is also over the generator's own.
                let (cols, rows) = spec.validate().map_err(|e| match e {
                    TerrainError::TooManyCells { cells, .. } if cells > max_cells as u128 => {
                        too_many_cells(cells as f64, max_cells)
                    }
                    e => at_field(e, "/synthetic"),
                })?;
                check_cells(cols as f64 * rows as f64, max_cells)?;
                let name = name.unwrap_or_else(|| "synthetic".into());
                Box::new(move || {
                    let hills = terrain::hills(&spec).map_err(|e| at_field(e, "/synthetic"))?;
                    Ok(local(hills.rename(name)))
                })
            }
            (None, Some(grid)) => {
                check_cells(grid.cols as f64 * grid.rows as f64, max_cells)?;
                let heights = grid_heights(&grid.heights)?;
                let name = name.unwrap_or_else(|| "grid".into());
                Box::new(move || {
                    let built = Terrain::new(
                        name,
                        grid.cols,
                        grid.rows,
                        grid.cell_size,
                        (grid.origin[0], grid.origin[1]),
                        heights,
                    );
                    Ok(local(built.map_err(grid_error)?))
                })
            }
            _ => {
                return Err(ApiError::invalid(
                    "",
                    "give exactly one of `synthetic` and `grid`",
                ))
            }
        }
    } else {
        let format = match (query_format, media.as_str()) {
            (Some(f), _) => f,
            (None, "image/tiff" | "image/geotiff" | "application/geotiff") => DemFormat::Geotiff,
            (None, "application/x-hgt") => DemFormat::Hgt,
            (None, "text/plain" | "application/x-esri-ascii-grid") => DemFormat::Asc,
            (None, "application/octet-stream") => DemFormat::sniff(&body),
            (None, other) => {
                return Err(ApiError::unsupported_media_type(format!(
                    "expected application/json, image/tiff, application/x-hgt, text/plain, \
                     application/x-esri-ascii-grid or application/octet-stream, got {}",
                    if other.is_empty() { "none" } else { other }
                )))
            }
        };
        Box::new(move || {
            let limits = ReadLimits {
                max_cells,
                max_bytes,
            };
            let source = DemSource {
                name: &upload.name,
                epsg: upload.epsg,
                prj: upload.prj.as_deref(),
                origin: upload.origin,
            };
            let (grid, crs) = terrain::read_dem(&body, format, &source, &limits)?;
            // The file is no longer needed: free it before cropping and resampling.
            drop(body);
            let grid = match upload.bbox {
                None => grid,
                Some((bbox, in_wgs84)) => {
                    geo::crop(&grid, &crs, bbox, in_wgs84).map_err(|e| match e {
                        TerrainError::Field { field, message } => ApiError::invalid(field, message),
                        other => other.into(),
                    })?
                }
            };
            Ok(geo::georeference(grid, &crs, max_cells)?)
        })
    };
    // Parsing and generating grids is computation: keep it off the runtime.
    let built = tokio::task::spawn_blocking(build)
        .await
        .map_err(|_| ApiError::internal("building the terrain failed"))??;
    let view = state
        .blocking(move |state| {
            state
                .service
                .terrains()
                .register(&caller, built.terrain, built.frame)
        })
        .await?;
    tracing::info!(terrain = %view.id, cols = view.info.cols, rows = view.info.rows,
        crs = view.crs.as_ref().map_or("none", |c| c.name.as_str()), "terrain registered");
    Ok(created(
        StatusCode::CREATED,
        format!("/v1/terrains/{}", view.id),
        view,
    ))
}

/// The inline grid's heights as stored (f32), each checked against the
/// physical range ([`terrain::bounds::HEIGHTS`]) and named by its pointer.
fn grid_heights(heights: &[f64]) -> ApiResult<Vec<f32>> {
    let mut errors = crate::planning::ValidationErrors::default();
    // Name the first few offenders, not a million of them.
    let offenders = heights
        .iter()
        .enumerate()
        .filter_map(|(i, &h)| terrain::bounds::height(h).err().map(|m| (i, m)));
    for (i, message) in offenders.take(10) {
        errors.push(format!("/grid/heights/{i}"), message);
    }
    let heights = heights.iter().map(|&h| h as f32).collect();
    errors.into_result(heights).map_err(ApiError::validation)
}

/// A terrain error of a JSON request as a 422 naming its field under
/// `prefix` (`/synthetic`, `/grid`), when it has one.
fn at_field(e: TerrainError, prefix: &str) -> ApiError {
    match e {
        TerrainError::Field { field, message } => {
            ApiError::invalid(format!("{prefix}/{field}"), message)
        }
        other => other.into(),
    }
}

/// [`at_field`] for an inline grid, whose width and height are
/// (`cols`/`rows` − 1) × `cell_size`: named by `cell_size`.
fn grid_error(e: TerrainError) -> ApiError {
    match e {
        TerrainError::Field {
            field: "width" | "height",
            message,
        } => ApiError::invalid("/grid/cell_size", message),
        other => at_field(other, "/grid"),
    }
}

/// `?epsg=` is an EPSG code (checked for every body, so a JSON one with a
/// bad code is refused rather than ignored).
fn check_epsg(epsg: Option<u32>) -> ApiResult<()> {
    match epsg {
        Some(code) if !(1..=65535).contains(&code) => Err(ApiError::invalid(
            "epsg",
            format!("must be an EPSG code between 1 and 65535, got {code}"),
        )),
        _ => Ok(()),
    }
}

/// Longest accepted `?prj=` text.
pub const MAX_PRJ_CHARS: usize = 8192;

/// The validated query of a DEM upload.
struct UploadOptions {
    name: String,
    epsg: Option<u32>,
    prj: Option<String>,
    origin: Option<(f64, f64)>,
    /// `?bbox=` and whether it is in WGS 84.
    bbox: Option<([f64; 4], bool)>,
}

fn upload_options(q: TerrainUploadQuery) -> ApiResult<UploadOptions> {
    check_epsg(q.epsg)?;
    let name = input::label(q.name, "name")?.unwrap_or_else(|| "upload".into());
    if let Some(prj) = &q.prj {
        if prj.chars().count() > MAX_PRJ_CHARS {
            return Err(ApiError::invalid(
                "prj",
                format!("must be at most {MAX_PRJ_CHARS} characters of WKT"),
            ));
        }
    }
    let origin = match q.origin.as_deref() {
        None => None,
        Some(text) => match numbers(text, "origin")?.as_slice() {
            [lon, lat] => Some((*lon, *lat)),
            _ => {
                return Err(ApiError::invalid(
                    "origin",
                    "must be lon,lat of the tile's south-west corner, e.g. 6,45",
                ))
            }
        },
    };
    let in_wgs84 = match q.bbox_crs.as_deref() {
        None | Some("wgs84") => true,
        Some("file") => false,
        Some(other) => {
            return Err(ApiError::invalid(
                "bbox_crs",
                format!("must be wgs84 or file, got {other:?}"),
            ))
        }
    };
    let bbox = match q.bbox.as_deref() {
        None => None,
        Some(text) => match numbers(text, "bbox")?.as_slice() {
            &[w, s, e, n] if w < e && s < n => {
                if in_wgs84 && !(w >= -180.0 && e <= 180.0 && s >= -90.0 && n <= 90.0) {
                    return Err(ApiError::invalid(
                        "bbox",
                        "a WGS 84 box must lie within longitudes -180..180 and latitudes -90..90",
                    ));
                }
                Some(([w, s, e, n], in_wgs84))
            }
            _ => {
                return Err(ApiError::invalid(
                    "bbox",
                    "must be west,south,east,north with west < east and south < north",
                ))
            }
        },
    };
    Ok(UploadOptions {
        name,
        epsg: q.epsg,
        prj: q.prj,
        origin,
        bbox,
    })
}

fn check_cells(cells: f64, max_cells: usize) -> ApiResult<()> {
    if cells > max_cells as f64 {
        Err(too_many_cells(cells, max_cells))
    } else {
        Ok(())
    }
}

fn too_many_cells(cells: f64, max_cells: usize) -> ApiError {
    ApiError::payload_too_large(
        "max_dem_cells",
        max_cells as u64,
        format!(
            "the grid would have {cells:.0} cells, more than the limit max_dem_cells = {max_cells}"
        ),
    )
}

/// List terrains (built-ins and registered), newest first.
#[utoipa::path(
    get, path = "/v1/terrains", tag = "terrains", params(PageQuery),
    responses(
        (status = 200, description = "A page of terrains", body = Page<TerrainView>),
        (status = 400, description = "Bad query", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn list_terrains(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    ApiQuery(q): ApiQuery<PageQuery>,
) -> ApiResult<Json<Page<TerrainView>>> {
    let (limit, cursor) = input::page(q.limit, q.cursor.as_deref())?;
    let page = state
        .blocking(move |state| state.service.terrains().list(&caller, cursor, limit))
        .await?;
    Ok(Json(page))
}

/// A terrain's metadata: size, cell size, extent, height statistics.
#[utoipa::path(
    get, path = "/v1/terrains/{id}", tag = "terrains",
    params(("id" = String, Path, description = "Terrain id", example = "builtin:paper")),
    responses(
        (status = 200, description = "The terrain", body = TerrainView),
        (status = 404, description = "No such terrain", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn get_terrain(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<TerrainId>,
) -> ApiResult<Json<TerrainView>> {
    let record = state
        .blocking(move |state| state.service.terrains().get(&caller, &id))
        .await?;
    Ok(Json(record.view()))
}

/// Delete a terrain (not a built-in, not one a queued or running job uses).
#[utoipa::path(
    delete, path = "/v1/terrains/{id}", tag = "terrains",
    params(("id" = String, Path, description = "Terrain id", example = "terrain-0193d5e1-f2c4-7e58-a61b-9d3c7b5e2f04")),
    responses(
        (status = 204, description = "Deleted"),
        (status = 404, description = "No such terrain", body = Problem, content_type = "application/problem+json"),
        (status = 409, description = "Built in, or in use", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn delete_terrain(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<TerrainId>,
) -> ApiResult<StatusCode> {
    state
        .blocking(move |state| state.service.terrains().delete(&caller, &id))
        .await?;
    Ok(StatusCode::NO_CONTENT)
}

/// Sample ground heights at points or along a line.
#[utoipa::path(
    get, path = "/v1/terrains/{id}/elevation", tag = "terrains",
    params(("id" = String, Path, description = "Terrain id", example = "builtin:paper"), ElevationQuery),
    responses(
        (status = 200, description = "Heights", body = ElevationResponse),
        (status = 400, description = "Bad query", body = Problem, content_type = "application/problem+json"),
        (status = 404, description = "No such terrain", body = Problem, content_type = "application/problem+json"),
        (status = 422, description = "Points outside the terrain, or too many samples", body = Problem, content_type = "application/problem+json"),
    )
)]
pub async fn elevation(
    State(state): State<AppState>,
    Authenticated(caller): Authenticated,
    IdPath(id): IdPath<TerrainId>,
    ApiQuery(q): ApiQuery<ElevationQuery>,
) -> ApiResult<Json<ElevationResponse>> {
    let loaded = state
        .blocking(move |state| state.service.terrains().load(&caller, &id))
        .await?;
    let max = state.service.limits().max_elevation_samples;
    let points = match (q.points.as_deref(), q.line.as_deref()) {
        (Some(points), None) => parse_points(points, max)?,
        (None, Some(line)) => line_points(line, q.samples.unwrap_or(DEFAULT_LINE_SAMPLES), max)?,
        _ => {
            return Err(ApiError::bad_request(
                "give exactly one of `points` (x,y;x,y;…) and `line` (x0,y0,x1,y1)",
            ))
        }
    };
    let grid = &loaded.grid;
    let extent = grid.extent();
    let mut errors = crate::planning::ValidationErrors::default();
    for (i, (x, y)) in points.iter().enumerate() {
        if !extent.contains(*x, *y) {
            errors.push(
                format!("points/{i}"),
                format!(
                    "({x}, {y}) lies outside the terrain (x {}..{}, y {}..{})",
                    extent.x_min, extent.x_max, extent.y_min, extent.y_max
                ),
            );
        }
    }
    if !errors.is_empty() {
        return Err(ApiError::validation(errors));
    }
    let samples = points
        .into_iter()
        .map(|(x, y)| ElevationSample {
            x,
            y,
            z: grid.height_at(x, y),
        })
        .collect();
    Ok(Json(ElevationResponse {
        terrain: loaded.record.id,
        samples,
    }))
}

fn numbers(text: &str, what: &str) -> ApiResult<Vec<f64>> {
    text.split(',')
        .map(|t| {
            Some(t)
                .filter(|t| is_plain_decimal(t))
                .and_then(|t| t.parse::<f64>().ok())
                .ok_or_else(|| {
                    ApiError::bad_request(format!(
                        "{what}: {t:?} is not a decimal number such as -12.5"
                    ))
                })
        })
        .collect()
}

/// `-?D{1,12}(.D{1,12})?`, the grammar the OpenAPI patterns document
/// (Rust's float parser alone would also take "+1", ".5", "1e3" and "inf").
fn is_plain_decimal(t: &str) -> bool {
    let digits = |s: &str| (1..=12).contains(&s.len()) && s.bytes().all(|b| b.is_ascii_digit());
    let unsigned = t.strip_prefix('-').unwrap_or(t);
    match unsigned.split_once('.') {
        Some((whole, fraction)) => digits(whole) && digits(fraction),
        None => digits(unsigned),
    }
}

fn parse_points(text: &str, max: usize) -> ApiResult<Vec<(f64, f64)>> {
    let pairs: Vec<&str> = text.split(';').collect();
    if pairs.is_empty() || pairs.len() > max {
        return Err(ApiError::invalid(
            "points",
            format!(
                "give 1 to {max} points (max_elevation_samples), got {}",
                pairs.len()
            ),
        )
        .with_limit("max_elevation_samples", max as u64));
    }
    pairs
        .into_iter()
        .map(|pair| match numbers(pair, "points")?.as_slice() {
            [x, y] => Ok((*x, *y)),
            _ => Err(ApiError::bad_request(format!(
                "points: {pair:?} is not an x,y pair"
            ))),
        })
        .collect()
}

fn line_points(text: &str, samples: usize, max: usize) -> ApiResult<Vec<(f64, f64)>> {
    let [x0, y0, x1, y1] = numbers(text, "line")?[..] else {
        return Err(ApiError::bad_request("line must be x0,y0,x1,y1"));
    };
    if samples < 2 || samples > max {
        return Err(ApiError::invalid(
            "samples",
            format!("must be between 2 and {max} (max_elevation_samples), got {samples}"),
        )
        .with_limit("max_elevation_samples", max as u64));
    }
    let last = (samples - 1) as f64;
    Ok((0..samples)
        .map(|i| {
            let t = i as f64 / last;
            (x0 + t * (x1 - x0), y0 + t * (y1 - y0))
        })
        .collect())
}
