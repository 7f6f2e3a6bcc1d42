//! Deterministic synthetic terrains: the paper's preset, seeded random
//! hills, planes and flat ground.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::error::TerrainError;
use super::grid::Terrain;

/// Most samples a synthetic terrain may have.
pub const MAX_SYNTHETIC_CELLS: usize = 25_000_000;

/// Most (sample, peak) evaluations [`hills`] may do (about a second).
pub const MAX_HILLS_WORK: u128 = 2_000_000_000;

/// Most peaks a [`HillsSpec`] may ask for.
pub const MAX_PEAKS: usize = 1000;

/// Highest `max_height` a [`HillsSpec`] may ask for (m): the highest
/// height any terrain may have ([`super::bounds::HEIGHTS`]).
pub const MAX_HILL_HEIGHT: f64 = *super::bounds::HEIGHTS.end();

/// A Gaussian bump `height * exp(-r² / (2 sigma²))` centred on (x, y).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Bump {
    x: f64,
    y: f64,
    height: f64,
    sigma: f64,
}

impl Bump {
    const fn new(x: f64, y: f64, height: f64, sigma: f64) -> Self {
        Bump {
            x,
            y,
            height,
            sigma,
        }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.x, y - self.y);
        self.height * (-(dx * dx + dy * dy) / (2.0 * self.sigma * self.sigma)).exp()
    }
}

/// The hills of [`paper`]: (x, y, height above base, sigma), metres.
const PAPER_BUMPS: [Bump; 6] = [
    Bump::new(330.0, 300.0, 240.0, 70.0),
    Bump::new(760.0, 720.0, 290.0, 110.0),
    Bump::new(230.0, 820.0, 180.0, 90.0),
    Bump::new(830.0, 260.0, 200.0, 85.0),
    Bump::new(560.0, 580.0, 130.0, 75.0),
    Bump::new(170.0, 370.0, 100.0, 45.0),
];

/// The paper's 1000 m × 1000 m area: 101 × 101 samples, 10 m cells, origin
/// (0, 0), extent 0..1000 m on both axes. Deterministic (no randomness).
///
/// Height = base + Σ Gaussian bumps, with the gently tilted base
/// `8 + 0.006 x + 0.004 y` (8–18 m) and the bumps
/// `height * exp(-((x - cx)² + (y - cy)²) / (2 sigma²))`:
///
/// | # | centre (m) | height (m) | sigma (m) | role |
/// |---|---|---|---|---|
/// | 1 | (330, 300) | 240 | 70 | on the start→goal line: the straight climb 100→300 m passes ~34 m *below* its south-west slope (ground ≈ 239 m at (309, 291), line at 204.5 m) |
/// | 2 | (760, 720) | 290 | 110 | the highest peak (≈ 306 m with base), far north-east |
/// | 3 | (230, 820) | 180 | 90 | north-west hill |
/// | 4 | (830, 260) | 200 | 85 | south-east hill |
/// | 5 | (560, 580) | 130 | 75 | central hill north-east of the line |
/// | 6 | (170, 370) | 100 | 45 | knoll beside the line near the start (line clears it by ~60 m) |
///
/// Ground is ≈ 11 m at the start (100, 500) and ≈ 12 m at the goal
/// (500, 100); the terrain spans ≈ 8–306 m. Except hill 1, nothing within
/// 100 m of the line x + y = 600 between (150, 450) and (450, 150) rises
/// above ≈ 111 m, and wide low ground (< 60 m) lies south of hill 1 and
/// between hill 1 and hill 5, so detours around or over it are easy.
pub fn paper() -> Terrain {
    const N: usize = 101;
    const CELL: f64 = 10.0;
    let mut heights = Vec::with_capacity(N * N);
    for row in 0..N {
        let y = row as f64 * CELL;
        for col in 0..N {
            let x = col as f64 * CELL;
            let base = 8.0 + 0.006 * x + 0.004 * y;
            let z = PAPER_BUMPS.iter().fold(base, |acc, b| acc + b.at(x, y));
            heights.push(z as f32);
        }
    }
    Terrain::new("paper", N, N, CELL, (0.0, 0.0), heights)
        .expect("the paper terrain is a valid 101 x 101 grid")
}

/// Seeded random hills: see [`hills`].
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct HillsSpec {
    /// Extent along x (m); the grid has `floor(width / cell_size) + 1` columns.
    #[schema(schema_with = width_schema)]
    pub width: f64,
    /// Extent along y (m).
    #[schema(schema_with = height_schema)]
    pub height: f64,
    /// Cell size (m).
    #[schema(schema_with = cell_size_schema)]
    pub cell_size: f64,
    /// Number of Gaussian hills (at most [`MAX_PEAKS`]).
    #[schema(maximum = 1000)]
    pub peaks: usize,
    /// Height of the highest sample (m); the lowest ground is near 0.
    #[schema(schema_with = max_height_schema)]
    pub max_height: f64,
    /// RNG seed (ChaCha8).
    pub seed: u64,
}

impl Default for HillsSpec {
    /// 1000 m × 1000 m, 10 m cells, 8 peaks up to 300 m, seed 0.
    fn default() -> Self {
        HillsSpec {
            width: 1000.0,
            height: 1000.0,
            cell_size: 10.0,
            peaks: 8,
            max_height: 300.0,
            seed: 0,
        }
    }
}

// The schemas state the bounds `validate` checks, from the same constants
// (positive sides: `validate` also refuses 0, which a maximum-only range
// cannot say; the schema's minimum is the smallest cell size).
fn width_schema() -> utoipa::openapi::schema::Object {
    let range = *super::bounds::CELL_SIZES.start()..=super::bounds::MAX_EXTENT;
    super::bounds::number_schema(
        range,
        "Extent along x (m); the grid has `floor(width / cell_size) + 1` columns.",
    )
}

fn height_schema() -> utoipa::openapi::schema::Object {
    let range = *super::bounds::CELL_SIZES.start()..=super::bounds::MAX_EXTENT;
    super::bounds::number_schema(range, "Extent along y (m).")
}

fn cell_size_schema() -> utoipa::openapi::schema::Object {
    super::bounds::number_schema(super::bounds::CELL_SIZES, "Cell size (m).")
}

fn max_height_schema() -> utoipa::openapi::schema::Object {
    super::bounds::number_schema(
        0.0..=MAX_HILL_HEIGHT,
        "Height of the highest sample (m); the lowest ground is near 0.",
    )
}

fn spec_err(message: impl Into<String>) -> TerrainError {
    TerrainError::InvalidSpec(message.into())
}

fn field_err(field: &'static str, message: String) -> TerrainError {
    TerrainError::Field { field, message }
}

impl HillsSpec {
    /// Checks every field against its bounds ([`super::bounds`]), naming
    /// the first offender, and returns the grid size (cols, rows). Cheap:
    /// callers check it before estimating or generating anything.
    pub fn validate(&self) -> Result<(usize, usize), TerrainError> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v <= 0.0 {
                return Err(field_err(name, format!("must be positive, got {v}")));
            }
            super::bounds::extent(v).map_err(|m| field_err(name, m))?;
        }
        super::bounds::within(self.cell_size, &super::bounds::CELL_SIZES, "m")
            .map_err(|m| field_err("cell_size", m))?;
        if self.peaks > MAX_PEAKS {
            return Err(field_err(
                "peaks",
                format!("must be at most {MAX_PEAKS}, got {}", self.peaks),
            ));
        }
        super::bounds::within(self.max_height, &(0.0..=MAX_HILL_HEIGHT), "m")
            .map_err(|m| field_err("max_height", m))?;
        grid_dims(self.width, self.height, self.cell_size)
    }
}

/// The grid size (cols, rows) of an area of bounded, positive sides.
fn grid_dims(width: f64, height: f64, cell: f64) -> Result<(usize, usize), TerrainError> {
    // Small tolerance so that 1000 / 10 counts 101 samples despite rounding.
    let fc = (width / cell * (1.0 + 1e-12)).floor() + 1.0;
    let fr = (height / cell * (1.0 + 1e-12)).floor() + 1.0;
    if fc < 2.0 || fr < 2.0 {
        let name = if fc < 2.0 { "width" } else { "height" };
        return Err(field_err(
            name,
            format!("must be at least one cell_size ({cell}), got {width} x {height}"),
        ));
    }
    let cells = fc * fr;
    if cells > MAX_SYNTHETIC_CELLS as f64 {
        return Err(TerrainError::TooManyCells {
            cells: cells as u128,
            limit: MAX_SYNTHETIC_CELLS,
        });
    }
    Ok((fc as usize, fr as usize))
}

/// Seeded random Gaussian hills over flat ground at 0 m, scaled so that the
/// highest sample is exactly `max_height` (all zero when `peaks` or
/// `max_height` is 0). Sample (0, 0) is at the origin (0, 0).
///
/// Peak i draws, in order from `ChaCha8Rng::seed_from_u64(seed)`: centre x
/// and y uniform over the area, relative height uniform in [0.35, 1), sigma
/// uniform in [0.05, 0.15) × min(width, height) (at least one cell). The
/// result is a pure function of the spec, on any number of threads.
pub fn hills(spec: &HillsSpec) -> Result<Terrain, TerrainError> {
    let (cols, rows) = spec.validate()?;
    let work = (cols as u128) * (rows as u128) * (spec.peaks as u128);
    if work > MAX_HILLS_WORK {
        return Err(spec_err(format!(
            "{cols} x {rows} samples x {} peaks is {work} evaluations, more than the limit of {MAX_HILLS_WORK}",
            spec.peaks
        )));
    }
    let cell = spec.cell_size;
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let span = spec.width.min(spec.height);
    let bumps: Vec<Bump> = (0..spec.peaks)
        .map(|_| {
            let x = rng.random::<f64>() * spec.width;
            let y = rng.random::<f64>() * spec.height;
            let height = 0.35 + 0.65 * rng.random::<f64>();
            let sigma = ((0.05 + 0.10 * rng.random::<f64>()) * span).max(cell);
            Bump::new(x, y, height, sigma)
        })
        .collect();

    // Separable evaluation: exp(-(dx² + dy²)/2s²) = gx(col) * gy(row), each
    // bump restricted to the columns where it exceeds 1e-7 of its height.
    let cut = (2.0 * 1e7f64.ln()).sqrt(); // radius in sigmas
    let col_factors: Vec<(usize, Vec<f64>)> = bumps
        .iter()
        .map(|b| {
            let r = cut * b.sigma;
            let c0 = (((b.x - r) / cell).ceil().max(0.0) as usize).min(cols);
            let c1 = (((b.x + r) / cell).floor().max(0.0) as usize).min(cols - 1);
            let g = (c0..=c1)
                .map(|c| {
                    let dx = c as f64 * cell - b.x;
                    (-(dx * dx) / (2.0 * b.sigma * b.sigma)).exp()
                })
                .collect();
            (c0, g)
        })
        .collect();
    let mut heights = vec![0.0f32; cols * rows];
    heights
        .par_chunks_mut(cols)
        .enumerate()
        .for_each(|(row, out)| {
            let y = row as f64 * cell;
            let mut acc = vec![0.0f64; cols];
            for (b, (c0, g)) in bumps.iter().zip(&col_factors) {
                let dy = y - b.y;
                let gy = (-(dy * dy) / (2.0 * b.sigma * b.sigma)).exp();
                if gy < 1e-7 {
                    continue;
                }
                let amp = b.height * gy;
                for (a, gx) in acc[*c0..].iter_mut().zip(g) {
                    *a += amp * gx;
                }
            }
            for (o, a) in out.iter_mut().zip(&acc) {
                *o = *a as f32;
            }
        });
    let raw_max = heights.iter().fold(0.0f32, |m, &h| m.max(h));
    let scale = if raw_max > 0.0 {
        spec.max_height / f64::from(raw_max)
    } else {
        0.0
    };
    for h in &mut heights {
        *h = (f64::from(*h) * scale) as f32;
    }
    Terrain::new("hills", cols, rows, cell, (0.0, 0.0), heights)
}

/// The plane z = a + b·x + c·y sampled on a `cols × rows` grid (for tests).
pub fn plane(
    cols: usize,
    rows: usize,
    cell_size: f64,
    origin: (f64, f64),
    a: f64,
    b: f64,
    c: f64,
) -> Result<Terrain, TerrainError> {
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return Err(spec_err(format!(
            "plane coefficients must be finite, got {a}, {b}, {c}"
        )));
    }
    let cells = (cols as u128) * (rows as u128);
    if cells > MAX_SYNTHETIC_CELLS as u128 {
        return Err(TerrainError::TooManyCells {
            cells,
            limit: MAX_SYNTHETIC_CELLS,
        });
    }
    let mut heights = Vec::with_capacity(cols * rows);
    for row in 0..rows {
        let y = origin.1 + row as f64 * cell_size;
        for col in 0..cols {
            let x = origin.0 + col as f64 * cell_size;
            heights.push((a + b * x + c * y) as f32);
        }
    }
    Terrain::new("plane", cols, rows, cell_size, origin, heights)
}

/// Flat ground at `height` on a `cols × rows` grid with origin (0, 0).
pub fn flat(
    cols: usize,
    rows: usize,
    cell_size: f64,
    height: f64,
) -> Result<Terrain, TerrainError> {
    plane(cols, rows, cell_size, (0.0, 0.0), height, 0.0, 0.0).map(|t| t.rename("flat"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_terrain() {
        let t = paper();
        assert_eq!(
            (t.cols(), t.rows(), t.cell_size(), t.origin()),
            (101, 101, 10.0, (0.0, 0.0))
        );
        let e = t.extent();
        assert_eq!(
            (e.x_min, e.x_max, e.y_min, e.y_max),
            (0.0, 1000.0, 0.0, 1000.0)
        );
        let s = t.stats();
        assert!(s.max < 350.0 && s.max > 250.0, "{s:?}");
        assert!(s.min >= 0.0 && s.min <= 20.0, "{s:?}");
        assert!(t.height_at(100.0, 500.0) <= 40.0);
        assert!(t.height_at(500.0, 100.0) <= 60.0);
        // The straight climb from (100, 500, 100) to (500, 100, 300) hits hill 1.
        let mut worst: f64 = f64::NEG_INFINITY;
        for k in 0..=400 {
            let f = k as f64 / 400.0;
            let (x, y, z) = (100.0 + 400.0 * f, 500.0 - 400.0 * f, 100.0 + 200.0 * f);
            worst = worst.max(t.height_at(x, y) - z);
        }
        assert!(
            worst > 20.0 && worst < 60.0,
            "line is {worst} m below ground at worst"
        );
        // Band around x + y = 600: only hill 1 exceeds 200 m.
        for row in 15..=45 {
            for col in 15..=45 {
                let (x, y) = (t.x_of(col), t.y_of(row));
                let d1 = ((x - 330.0).powi(2) + (y - 300.0).powi(2)).sqrt();
                if (x + y - 600.0).abs() <= 141.0 && d1 > 150.0 {
                    assert!(t.height(col, row) < 200.0, "({x}, {y})");
                }
            }
        }
        // Deterministic.
        assert_eq!(paper().heights(), t.heights());
    }

    #[test]
    fn hills_are_seeded_and_validated() {
        let spec = HillsSpec::default();
        let a = hills(&spec).unwrap();
        assert_eq!((a.cols(), a.rows()), (101, 101));
        assert_eq!(a.stats().max, 300.0);
        assert!(a.stats().min >= 0.0);
        assert_eq!(hills(&spec).unwrap().heights(), a.heights());
        let b = hills(&HillsSpec {
            seed: 1,
            ..spec.clone()
        })
        .unwrap();
        assert_ne!(a.heights(), b.heights());
        // Same on a single thread.
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert_eq!(
            pool.install(|| hills(&spec)).unwrap().heights(),
            a.heights()
        );
        // Non-multiple width: floor + 1 samples.
        let c = hills(&HillsSpec {
            width: 995.0,
            height: 20.0,
            ..spec.clone()
        })
        .unwrap();
        assert_eq!((c.cols(), c.rows()), (100, 3));
        // Zero peaks / zero height: flat.
        let z = hills(&HillsSpec {
            peaks: 0,
            ..spec.clone()
        })
        .unwrap();
        assert_eq!((z.stats().min, z.stats().max), (0.0, 0.0));
        let z = hills(&HillsSpec {
            max_height: 0.0,
            ..spec.clone()
        })
        .unwrap();
        assert_eq!(z.stats().max, 0.0);
        // Invalid.
        for bad in [
            HillsSpec {
                width: 0.0,
                ..spec.clone()
            },
            HillsSpec {
                height: -5.0,
                ..spec.clone()
            },
            HillsSpec {
                cell_size: f64::NAN,
                ..spec.clone()
            },
            HillsSpec {
                width: f64::INFINITY,
                ..spec.clone()
            },
            HillsSpec {
                cell_size: 2000.0,
                ..spec.clone()
            },
            HillsSpec {
                peaks: 1001,
                ..spec.clone()
            },
            HillsSpec {
                max_height: -1.0,
                ..spec.clone()
            },
            HillsSpec {
                max_height: f64::NAN,
                ..spec.clone()
            },
            HillsSpec {
                cell_size: 0.01,
                ..spec.clone()
            },
            HillsSpec {
                width: 1e300,
                height: 1e300,
                ..spec.clone()
            },
            HillsSpec {
                cell_size: 0.5,
                peaks: 1000,
                ..spec.clone()
            },
        ] {
            assert!(hills(&bad).is_err(), "{bad:?}");
        }
        let e = hills(&HillsSpec {
            cell_size: 0.01,
            ..spec.clone()
        })
        .unwrap_err();
        assert!(e.to_string().contains("limit of 25000000"), "{e}");
        // Serde: unknown fields rejected.
        let json = serde_json::to_string(&spec).unwrap();
        assert_eq!(serde_json::from_str::<HillsSpec>(&json).unwrap(), spec);
        let bad = json.replace("\"seed\"", "\"sead\"");
        assert!(serde_json::from_str::<HillsSpec>(&bad).is_err());
    }

    #[test]
    fn plane_and_flat() {
        let t = plane(5, 4, 2.0, (10.0, 20.0), 1.0, 0.5, -0.25).unwrap();
        assert_eq!(t.height_at(13.0, 23.0), 1.0 + 6.5 - 5.75);
        assert_eq!(t.height(4, 3), (1.0 + 0.5 * 18.0 - 0.25 * 26.0) as f32);
        let f = flat(3, 3, 1.0, 42.0).unwrap();
        assert_eq!(
            (f.stats().min, f.stats().max, f.name()),
            (42.0, 42.0, "flat")
        );
        assert!(plane(5, 4, 2.0, (0.0, 0.0), f64::NAN, 0.0, 0.0).is_err());
        assert!(plane(1, 4, 2.0, (0.0, 0.0), 0.0, 0.0, 0.0).is_err());
        assert!(plane(100_000, 100_000, 1.0, (0.0, 0.0), 0.0, 0.0, 0.0).is_err());
        assert!(flat(3, 3, 0.0, 1.0).is_err());
        assert!(flat(3, 3, 1.0, 1e300).is_err()); // not finite as f32
    }
}
