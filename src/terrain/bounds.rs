//! The physical and numeric bounds every terrain satisfies, whatever it was
//! read from: [`Terrain::new`](super::Terrain::new) checks them, so no
//! reader, generator or store can build a grid outside them.
//!
//! Within these bounds every derived number (extent, cell counts, picture
//! scales, exported coordinates) stays finite: a cell size of 1e308 or a
//! height of 3e38 m cannot reach a picture or a JSON response as `inf`.

use super::error::{Cell, TerrainError};
use std::ops::RangeInclusive;

/// Heights (m) after NODATA handling: below the Challenger Deep
/// (−10,935 m) and above Everest (8,849 m), with room to spare.
pub const HEIGHTS: RangeInclusive<f64> = -12_000.0..=9_000.0;

/// Cell sizes in the grid's unit. Metric grids use 1 mm to 100 km; the
/// floor is lower than 1 mm because geographic grids pass through here in
/// degrees before they are resampled onto UTM (1″ SRTM = 2.8e-4°,
/// 1/9″ 3DEP = 3.1e-5°).
pub const CELL_SIZES: RangeInclusive<f64> = 1e-6..=100_000.0;

/// Largest width or height of a grid (10,000 km).
pub const MAX_EXTENT: f64 = 10_000_000.0;

/// Largest |x| or |y| of any sample (1e8: beyond every projected CRS's
/// range, far inside f64's exact range for cell-sized steps).
pub const MAX_COORDINATE: f64 = 1e8;

fn field(field: &'static str, message: String) -> TerrainError {
    TerrainError::Field { field, message }
}

/// A number for a message: plain when short, else in exponent form
/// (Rust writes 1e308 with 308 digits).
pub fn show(value: f64) -> String {
    let magnitude = value.abs();
    if value == 0.0 || (1e-4..1e15).contains(&magnitude) || !value.is_finite() {
        format!("{value}")
    } else {
        format!("{value:e}")
    }
}

/// `value` is finite and within `range`, or a message saying so.
pub fn within(value: f64, range: &RangeInclusive<f64>, unit: &str) -> Result<(), String> {
    if value.is_finite() && range.contains(&value) {
        Ok(())
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(format!(
            "must be between {} and {}{unit}, got {}",
            show(*range.start()),
            show(*range.end()),
            show(value)
        ))
    }
}

/// Checks a height against [`HEIGHTS`].
pub fn height(value: f64) -> Result<(), String> {
    within(value, &HEIGHTS, "m")
}

/// Checks an extent (width or height of an area) against [`MAX_EXTENT`].
pub fn extent(value: f64) -> Result<(), String> {
    within(value, &(0.0..=MAX_EXTENT), "m")
}

/// Checks a grid's cell size, origin and extent; `field` names the
/// offender (`cell_size`, `origin`, `width`, `height`; a grid reaching
/// past [`MAX_COORDINATE`] blames its `origin`).
pub fn geometry(
    cols: usize,
    rows: usize,
    cell_size: f64,
    origin: (f64, f64),
) -> Result<(), TerrainError> {
    within(cell_size, &CELL_SIZES, "").map_err(|m| field("cell_size", m))?;
    let coordinates = -MAX_COORDINATE..=MAX_COORDINATE;
    for value in [origin.0, origin.1] {
        within(value, &coordinates, "").map_err(|m| field("origin", m))?;
    }
    let width = (cols.saturating_sub(1)) as f64 * cell_size;
    let height = (rows.saturating_sub(1)) as f64 * cell_size;
    for (name, span, start) in [("width", width, origin.0), ("height", height, origin.1)] {
        extent(span).map_err(|m| field(name, format!("(cells − 1) × cell_size {m}")))?;
        within(start + span, &coordinates, "").map_err(|m| {
            field(
                "origin",
                format!("puts the far edge of the grid out of range: it {m}"),
            )
        })?;
    }
    Ok(())
}

/// The first height outside [`HEIGHTS`] (row-major, row 0 south), if any;
/// a non-finite height is one of them.
pub fn heights(values: &[f32], cols: usize) -> Result<(), TerrainError> {
    let (low, high) = (*HEIGHTS.start() as f32, *HEIGHTS.end() as f32);
    match values.iter().position(|&h| !(low..=high).contains(&h)) {
        None => Ok(()),
        Some(i) => Err(TerrainError::HeightOutOfRange {
            cell: Cell::Grid {
                column: i % cols.max(1),
                row: i / cols.max(1),
            },
            // Through the f32's shortest decimal, so 3e38 reads "3e38", not
            // 3.0000000054977558e38.
            value: values[i].to_string().parse().unwrap_or(f64::NAN),
        }),
    }
}

/// The OpenAPI schema of a number within `range`, so the document states
/// the bound the code checks (from the same constant).
pub fn number_schema(
    range: RangeInclusive<f64>,
    description: &str,
) -> utoipa::openapi::schema::Object {
    use utoipa::openapi::schema::{KnownFormat, ObjectBuilder, SchemaFormat, Type};
    ObjectBuilder::new()
        .schema_type(Type::Number)
        .format(Some(SchemaFormat::KnownFormat(KnownFormat::Double)))
        .minimum(Some(*range.start()))
        .maximum(Some(*range.end()))
        .description(Some(description))
        .build()
}

/// The schema of a list of heights within [`HEIGHTS`].
pub fn heights_schema(description: &str) -> utoipa::openapi::schema::Array {
    utoipa::openapi::schema::ArrayBuilder::new()
        .items(number_schema(HEIGHTS, "Height (m)."))
        .description(Some(description))
        .build()
}

/// The schema of an `[x, y]` origin within ±[`MAX_COORDINATE`].
pub fn origin_schema(description: &str) -> utoipa::openapi::schema::Array {
    utoipa::openapi::schema::ArrayBuilder::new()
        .items(number_schema(
            -MAX_COORDINATE..=MAX_COORDINATE,
            "Coordinate (m).",
        ))
        .min_items(Some(2))
        .max_items(Some(2))
        .description(Some(description))
        .build()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heights_outside_the_physical_range_name_their_cell() {
        assert!(heights(&[-12_000.0, 0.0, 9_000.0, 8_848.9], 2).is_ok());
        for bad in [9_000.5, -12_001.0, 3e38, f32::INFINITY, f32::NAN] {
            let e = heights(&[1.0, 2.0, 3.0, bad], 2).expect_err("out of range");
            match e {
                TerrainError::HeightOutOfRange {
                    cell: Cell::Grid { column, row },
                    value,
                } => {
                    assert_eq!((column, row), (1, 1));
                    assert!(
                        value as f32 == bad || value.is_nan() && bad.is_nan(),
                        "{value}"
                    );
                }
                other => panic!("{other}"),
            }
        }
        let e = heights(&[1.0, 2.0, 3.0, 3e38], 2).expect_err("out of range");
        assert!(
            e.to_string().contains("-12000") && e.to_string().contains("9000"),
            "{e}"
        );
    }

    #[test]
    fn geometry_names_the_field_and_never_overflows() {
        assert!(geometry(101, 101, 10.0, (0.0, 0.0)).is_ok());
        assert!(geometry(3601, 3601, 1.0 / 3600.0, (6.0, 45.0)).is_ok());
        let name = |r: Result<(), TerrainError>| match r {
            Err(TerrainError::Field { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(name(geometry(2, 2, 1e308, (0.0, 0.0))), "cell_size");
        assert_eq!(name(geometry(2, 2, 0.0, (0.0, 0.0))), "cell_size");
        assert_eq!(name(geometry(2, 2, 1e-9, (0.0, 0.0))), "cell_size");
        assert_eq!(name(geometry(2, 2, f64::NAN, (0.0, 0.0))), "cell_size");
        assert_eq!(name(geometry(2, 2, 1.0, (1e300, 0.0))), "origin");
        assert_eq!(
            name(geometry(2, 2, 1.0, (0.0, f64::NEG_INFINITY))),
            "origin"
        );
        assert_eq!(name(geometry(200, 2, 100_000.0, (0.0, 0.0))), "width");
        assert_eq!(name(geometry(2, 200, 100_000.0, (0.0, 0.0))), "height");
        assert_eq!(name(geometry(11, 2, 10.0, (1e8 - 50.0, 0.0))), "origin");
        let e = geometry(2, 2, 1e308, (0.0, 0.0)).expect_err("huge");
        assert_eq!(
            e.to_string(),
            "cell_size: must be between 1e-6 and 100000, got 1e308"
        );
    }
}
