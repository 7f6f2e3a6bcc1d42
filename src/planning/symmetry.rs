//! The eight symmetries of the map's rectangle (the dihedral group D4 of a
//! square map), applied to a whole scenario: an exactly equivalent problem
//! in another frame.
//!
//! A symmetry acts on the horizontal plane only (z is kept), about the
//! terrain's extent: with `u = x − x_min`, `v = y − y_min`, `W` and `H` the
//! extent's width and height,
//!
//! | symmetry        | (u, v) ↦        | extent after |
//! |-----------------|-----------------|--------------|
//! | `identity`      | (u, v)          | W × H        |
//! | `rot90`         | (H − v, u)      | H × W        |
//! | `rot180`        | (W − u, H − v)  | W × H        |
//! | `rot270`        | (v, W − u)      | H × W        |
//! | `mirror_x`      | (W − u, v)      | W × H        |
//! | `mirror_y`      | (u, H − v)      | W × H        |
//! | `transpose`     | (v, u)          | H × W        |
//! | `antitranspose` | (H − v, W − u)  | H × W        |
//!
//! and the image keeps the origin `(x_min, y_min)`. Rotations are
//! anticlockwise (x east, y north). On a square map every symmetry maps
//! the map onto itself; on a rectangular one the four that swap the axes
//! give the transposed rectangle, which is the same problem all the same.
//!
//! The terrain's grid is permuted, not resampled: the node at (col, row)
//! moves to the node the same map gives in index space (`W = cols − 1`,
//! `H = rows − 1`), so every height is kept exactly and bilinear
//! interpolation at the image of a point equals the original's at the
//! point (up to rounding). Start, goal and the obstacles' centres are
//! mapped; nothing else in a scenario is positioned in the map frame.

use super::error::ValidationErrors;
use super::geometry::Point;
use super::obstacle::Obstacle;
use super::scenario::{EncodingKind, Scenario, ScenarioSpec};
use crate::terrain::{Extent, Terrain, TerrainError};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// One of the eight symmetries of the map's rectangle.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize, utoipa::ToSchema,
)]
#[serde(rename_all = "snake_case")]
pub enum Symmetry {
    #[default]
    Identity,
    /// A quarter turn anticlockwise about the map's centre.
    Rot90,
    Rot180,
    /// A quarter turn clockwise.
    Rot270,
    /// x → W − x (about the vertical midline).
    MirrorX,
    /// y → H − y.
    MirrorY,
    /// x ↔ y (about the main diagonal).
    Transpose,
    /// About the other diagonal.
    Antitranspose,
}

/// A symmetry as a signed permutation of (u, v): first swap the axes if
/// `swap`, then flip the first and/or second of the result.
#[derive(Clone, Copy, PartialEq, Eq)]
struct Action {
    swap: bool,
    flip_first: bool,
    flip_second: bool,
}

impl Symmetry {
    /// All eight, in a fixed order (the group's, as `"all"` gives them).
    pub const ALL: [Symmetry; 8] = [
        Symmetry::Identity,
        Symmetry::Rot90,
        Symmetry::Rot180,
        Symmetry::Rot270,
        Symmetry::MirrorX,
        Symmetry::MirrorY,
        Symmetry::Transpose,
        Symmetry::Antitranspose,
    ];

    /// A study's default: the scenario as given.
    pub fn identity_only() -> Vec<Symmetry> {
        vec![Symmetry::Identity]
    }

    /// The frame of run `run` of a study over `frames` (`frames[run %
    /// len]`; `identity` for no frames).
    pub fn of_run(frames: &[Symmetry], run: usize) -> Symmetry {
        match frames.len() {
            0 => Symmetry::Identity,
            n => frames[run % n],
        }
    }

    /// Whether the image of a scenario with `encoding` is the same search
    /// problem. The spherical encoding centres its heading window on the
    /// goal direction with its components swapped (the SPSO benchmark's
    /// convention), so only the symmetries that commute with that swap
    /// (identity, rot180, transpose, antitranspose) keep the window on the
    /// image of the goal.
    pub fn preserves(self, encoding: EncodingKind) -> bool {
        match encoding {
            EncodingKind::Cartesian => true,
            EncodingKind::Spherical => matches!(
                self,
                Symmetry::Identity
                    | Symmetry::Rot180
                    | Symmetry::Transpose
                    | Symmetry::Antitranspose
            ),
        }
    }

    /// Why a study of `runs` runs per algorithm over `spec` cannot plan in
    /// `frames`: a frame that changes the search problem (`/symmetries/i`),
    /// or runs that do not give every frame as many (`/runs`).
    pub fn check_study(
        spec: &ScenarioSpec,
        frames: &[Symmetry],
        runs: usize,
    ) -> Result<(), ValidationErrors> {
        let mut errors = ValidationErrors::default();
        for (i, frame) in frames.iter().enumerate() {
            if !frame.preserves(spec.encoding) {
                errors.push(
                    format!("/symmetries/{i}"),
                    format!(
                        "{} changes the problem of a spherical encoding, whose heading \
                         window follows the SPSO benchmark's axes: use identity, rot180, \
                         transpose or antitranspose",
                        frame.name()
                    ),
                );
            }
        }
        if frames.len() > 1 && !runs.is_multiple_of(frames.len()) {
            errors.push(
                "/runs",
                format!(
                    "must be a multiple of the {} symmetries, so that every frame has as \
                     many runs, got {runs}",
                    frames.len()
                ),
            );
        }
        errors.into_result(())
    }

    /// Whether it is the identity (for `skip_serializing_if`).
    pub fn is_identity(&self) -> bool {
        *self == Symmetry::Identity
    }

    /// The name used in JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Symmetry::Identity => "identity",
            Symmetry::Rot90 => "rot90",
            Symmetry::Rot180 => "rot180",
            Symmetry::Rot270 => "rot270",
            Symmetry::MirrorX => "mirror_x",
            Symmetry::MirrorY => "mirror_y",
            Symmetry::Transpose => "transpose",
            Symmetry::Antitranspose => "antitranspose",
        }
    }

    /// `"all"`, or comma-separated names (the CLI's `--symmetries`).
    pub fn parse_list(text: &str) -> Result<Vec<Symmetry>, String> {
        if text.trim() == "all" {
            return Ok(Symmetry::ALL.to_vec());
        }
        let list = text
            .split(',')
            .map(|name| name.trim().parse())
            .collect::<Result<Vec<_>, _>>()?;
        if list.is_empty() {
            return Err("must name at least one symmetry".into());
        }
        Ok(list)
    }

    fn action(self) -> Action {
        let (swap, flip_first, flip_second) = match self {
            Symmetry::Identity => (false, false, false),
            Symmetry::MirrorX => (false, true, false),
            Symmetry::MirrorY => (false, false, true),
            Symmetry::Rot180 => (false, true, true),
            Symmetry::Transpose => (true, false, false),
            Symmetry::Rot90 => (true, true, false),
            Symmetry::Rot270 => (true, false, true),
            Symmetry::Antitranspose => (true, true, true),
        };
        Action {
            swap,
            flip_first,
            flip_second,
        }
    }

    fn of_action(action: Action) -> Symmetry {
        Symmetry::ALL
            .into_iter()
            .find(|s| s.action() == action)
            .unwrap_or_default()
    }

    /// Whether it exchanges the axes (the image's extent is H × W).
    pub fn swaps_axes(self) -> bool {
        self.action().swap
    }

    /// The symmetry that undoes this one.
    pub fn inverse(self) -> Symmetry {
        match self {
            Symmetry::Rot90 => Symmetry::Rot270,
            Symmetry::Rot270 => Symmetry::Rot90,
            other => other,
        }
    }

    /// `self ∘ first`: `first`, then `self`.
    pub fn after(self, first: Symmetry) -> Symmetry {
        // As 2 × 2 matrices on centred coordinates: M = F·S (S swaps, F
        // flips), so M_self·M_first = F_a·S_a·F_b·S_b, and moving F_b past
        // S_a exchanges its two flips when S_a swaps.
        let (a, b) = (self.action(), first.action());
        let (b_first, b_second) = if a.swap {
            (b.flip_second, b.flip_first)
        } else {
            (b.flip_first, b.flip_second)
        };
        Symmetry::of_action(Action {
            swap: a.swap != b.swap,
            flip_first: a.flip_first != b_first,
            flip_second: a.flip_second != b_second,
        })
    }

    /// (u, v) in a `w × h` rectangle to its image in the image rectangle.
    fn map_uv(self, u: f64, v: f64, w: f64, h: f64) -> (f64, f64) {
        let a = self.action();
        let (p, q, pw, qh) = if a.swap { (v, u, h, w) } else { (u, v, w, h) };
        (
            if a.flip_first { pw - p } else { p },
            if a.flip_second { qh - q } else { q },
        )
    }

    /// The image of (x, y) in a map spanning `extent`.
    pub fn map_xy(self, extent: &Extent, x: f64, y: f64) -> (f64, f64) {
        if self == Symmetry::Identity {
            return (x, y);
        }
        let (u, v) = self.map_uv(
            x - extent.x_min,
            y - extent.y_min,
            extent.width(),
            extent.height(),
        );
        (extent.x_min + u, extent.y_min + v)
    }

    /// The image of a point (z kept) in a map spanning `extent`.
    pub fn point(self, extent: &Extent, p: Point) -> Point {
        let (x, y) = self.map_xy(extent, p.x, p.y);
        Point::new(x, y, p.z)
    }

    /// The image of a path (in a map spanning `extent`, the original's).
    pub fn path(self, extent: &Extent, path: &[Point]) -> Vec<Point> {
        path.iter().map(|p| self.point(extent, *p)).collect()
    }

    /// The image of the extent (same origin; W × H or H × W).
    pub fn extent(self, extent: &Extent) -> Extent {
        let (w, h) = if self.swaps_axes() {
            (extent.height(), extent.width())
        } else {
            (extent.width(), extent.height())
        };
        Extent {
            x_min: extent.x_min,
            x_max: extent.x_min + w,
            y_min: extent.y_min,
            y_max: extent.y_min + h,
        }
    }

    /// The image of the terrain: its heights permuted over the grid (same
    /// origin and cell size; cols and rows exchanged when the axes are).
    pub fn terrain(self, terrain: &Terrain) -> Result<Terrain, TerrainError> {
        let (cols, rows) = (terrain.cols(), terrain.rows());
        let (image_cols, image_rows) = if self.swaps_axes() {
            (rows, cols)
        } else {
            (cols, rows)
        };
        let (w, h) = ((cols - 1) as f64, (rows - 1) as f64);
        let mut heights = vec![0.0f32; cols * rows];
        for (i, &height) in terrain.heights().iter().enumerate() {
            let (col, row) = (i % cols, i / cols);
            // Integers below 2^53 stay exact through the f64 map.
            let (c, r) = self.map_uv(col as f64, row as f64, w, h);
            heights[r as usize * image_cols + c as usize] = height;
        }
        let name = match self {
            Symmetry::Identity => terrain.name().to_string(),
            other => format!("{} ({other})", terrain.name()),
        };
        Ok(Terrain::new(
            name,
            image_cols,
            image_rows,
            terrain.cell_size(),
            terrain.origin(),
            heights,
        )?
        .with_filled_cells(terrain.filled_cells()))
    }

    /// The image of a scenario's definition over a map spanning `extent`:
    /// start, goal and obstacle centres mapped. Its `terrain` still names
    /// the source of the grid; pair it with [`Symmetry::terrain`]'s image.
    pub fn spec(self, spec: &ScenarioSpec, extent: &Extent) -> ScenarioSpec {
        let endpoint = |p: [f64; 3]| {
            let (x, y) = self.map_xy(extent, p[0], p[1]);
            [x, y, p[2]]
        };
        let obstacles = spec
            .obstacles
            .iter()
            .map(|o| match o.clone() {
                Obstacle::Cylinder {
                    center,
                    radius,
                    top,
                } => {
                    let (x, y) = self.map_xy(extent, center[0], center[1]);
                    Obstacle::Cylinder {
                        center: [x, y],
                        radius,
                        top,
                    }
                }
                Obstacle::Sphere { center, radius } => Obstacle::Sphere {
                    center: endpoint(center),
                    radius,
                },
            })
            .collect();
        ScenarioSpec {
            start: endpoint(spec.start),
            goal: endpoint(spec.goal),
            obstacles,
            ..spec.clone()
        }
    }

    /// The image of a validated scenario: its definition and terrain
    /// mapped, validated again. A `"waypoints": "auto"` count is chosen
    /// again (in the image's frame) by whoever plans it.
    pub fn scenario(self, scenario: &Scenario) -> Result<Scenario, String> {
        let why = |e: &dyn fmt::Display| format!("the {self} image of the scenario: {e}");
        let terrain = self.terrain(scenario.terrain()).map_err(|e| why(&e))?;
        let spec = self.spec(scenario.spec(), &scenario.terrain().extent());
        Scenario::new(spec, Arc::new(terrain)).map_err(|e: ValidationErrors| why(&e))
    }

    /// [`Symmetry::scenario`] of a shared scenario: the same one for the
    /// identity (what a study's run in this frame plans on any replica).
    pub fn image(self, scenario: Arc<Scenario>) -> Result<Arc<Scenario>, String> {
        match self {
            Symmetry::Identity => Ok(scenario),
            other => other.scenario(&scenario).map(Arc::new),
        }
    }
}

impl fmt::Display for Symmetry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Symmetry {
    type Err = String;

    fn from_str(s: &str) -> Result<Symmetry, String> {
        Symmetry::ALL
            .into_iter()
            .find(|sym| sym.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Symmetry::ALL.iter().map(|s| s.name()).collect();
                format!(
                    "unknown symmetry {s:?}; symmetries are all, or a list of {}",
                    names.join(", ")
                )
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::{evaluate_path, preset, Objective};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn scenario(name: &str) -> Scenario {
        preset(name).expect("preset").build().expect("scenario")
    }

    /// A rectangular grid off the origin, with random heights.
    fn rough_terrain() -> Terrain {
        let (cols, rows) = (23, 14);
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let heights = (0..cols * rows)
            .map(|_| rng.random_range(0.0..300.0))
            .collect();
        Terrain::new("rough", cols, rows, 2.5, (-3000.5, 777.25), heights).expect("terrain")
    }

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol * a.abs().max(b.abs()).max(1.0)
    }

    #[test]
    fn names_round_trip_in_json_and_on_the_command_line() {
        for s in Symmetry::ALL {
            let json = serde_json::to_string(&s).expect("json");
            assert_eq!(json, format!("\"{}\"", s.name()));
            assert_eq!(serde_json::from_str::<Symmetry>(&json).expect("read"), s);
            assert_eq!(s.name().parse::<Symmetry>(), Ok(s));
        }
        assert_eq!(
            Symmetry::parse_list("mirror_x, rot90"),
            Ok(vec![Symmetry::MirrorX, Symmetry::Rot90])
        );
        assert_eq!(Symmetry::parse_list("all"), Ok(Symmetry::ALL.to_vec()));
        let e = Symmetry::parse_list("identity,flip").unwrap_err();
        assert!(e.contains("\"flip\"") && e.contains("mirror_x"), "{e}");
    }

    #[test]
    fn a_study_plans_only_in_frames_that_keep_its_search_problem() {
        let paper = crate::planning::preset("paper-s1")
            .expect("preset")
            .scenario;
        assert!(Symmetry::check_study(&paper, &Symmetry::ALL, 16).is_ok());
        let uneven = Symmetry::check_study(&paper, &Symmetry::ALL, 10).expect_err("10 runs");
        assert_eq!(uneven.errors[0].pointer, "/runs");
        // The spherical encoding keeps its window on the goal under the four
        // symmetries that commute with swapping x and y, and only those.
        let spherical = crate::planning::preset("spso-christmas")
            .expect("preset")
            .scenario;
        let refused: Vec<String> = Symmetry::check_study(&spherical, &Symmetry::ALL, 8)
            .expect_err("four frames change it")
            .errors
            .iter()
            .map(|e| e.pointer.clone())
            .collect();
        assert_eq!(
            refused,
            [
                "/symmetries/1",
                "/symmetries/3",
                "/symmetries/4",
                "/symmetries/5"
            ],
            "rot90, rot270, mirror_x, mirror_y"
        );
        let kept = [
            Symmetry::Identity,
            Symmetry::Rot180,
            Symmetry::Transpose,
            Symmetry::Antitranspose,
        ];
        assert!(Symmetry::check_study(&spherical, &kept, 8).is_ok());
    }

    /// The path the middle of `scenario`'s search box decodes to.
    fn middle_path(scenario: &Scenario) -> Vec<Point> {
        let encoding = crate::planning::encoding::for_scenario(scenario).expect("encoding");
        let b = encoding.bounds();
        let x: Vec<f64> = b
            .lower()
            .iter()
            .zip(b.upper())
            .map(|(lo, hi)| 0.5 * (lo + hi))
            .collect();
        let mut out = crate::planning::path::PathBuf::from_points(&[]);
        encoding.decode(&x, &mut out);
        out.as_slice().to_vec()
    }

    #[test]
    fn the_spherical_search_box_maps_onto_its_image_only_in_the_frames_kept() {
        // The same point of the box (its middle) must decode, in the image
        // scenario, to the image of the path it decodes to here.
        let sc = scenario("spso-christmas");
        let extent = sc.terrain().extent();
        let here = middle_path(&sc);
        for s in Symmetry::ALL {
            let image = s.scenario(&sc).expect("image");
            let there = middle_path(&image);
            let mapped = s.path(&extent, &here);
            let same = there.len() == mapped.len()
                && there.iter().zip(&mapped).all(|(a, b)| {
                    close(a.x, b.x, 1e-9) && close(a.y, b.y, 1e-9) && close(a.z, b.z, 1e-9)
                });
            assert_eq!(same, s.preserves(EncodingKind::Spherical), "{}", s.name());
        }
    }

    #[test]
    fn the_eight_compose_as_d4() {
        use Symmetry::*;
        // Known products (`a.after(b)` is b, then a).
        assert_eq!(Rot90.after(Rot90), Rot180);
        assert_eq!(Rot90.after(Rot180), Rot270);
        assert_eq!(Rot270.after(Rot90), Identity);
        assert_eq!(MirrorX.after(MirrorX), Identity);
        assert_eq!(MirrorX.after(MirrorY), Rot180);
        assert_eq!(Transpose.after(Antitranspose), Rot180);
        // Mirror x, then a quarter turn: (W − u, v) ↦ (H − v, W − u).
        assert_eq!(Rot90.after(MirrorX), Antitranspose);
        assert_eq!(MirrorX.after(Rot90), Transpose);
        for a in Symmetry::ALL {
            assert_eq!(a.after(a.inverse()), Identity, "{a}");
            assert_eq!(a.inverse().after(a), Identity, "{a}");
            assert_eq!(a.after(Identity), a);
            assert_eq!(Identity.after(a), a);
            // Closed, and each row of the table a permutation.
            let row: std::collections::HashSet<_> =
                Symmetry::ALL.iter().map(|b| a.after(*b)).collect();
            assert_eq!(row.len(), 8, "{a}");
        }
        // Associative, and `after` is composition of the maps on points.
        let e = rough_terrain().extent();
        let square = Extent {
            x_min: -10.0,
            x_max: 30.0,
            y_min: 5.0,
            y_max: 45.0,
        };
        for a in Symmetry::ALL {
            for b in Symmetry::ALL {
                for c in Symmetry::ALL {
                    assert_eq!(a.after(b).after(c), a.after(b.after(c)));
                }
                let (x, y) = (3.0, 17.5);
                let (bx, by) = b.map_xy(&square, x, y);
                assert_eq!(a.map_xy(&square, bx, by), a.after(b).map_xy(&square, x, y));
                // On a rectangle the second map acts on the first's image.
                let (px, py) = (e.x_min + 7.5, e.y_min + 12.5);
                let (bx, by) = b.map_xy(&e, px, py);
                let (ax, ay) = a.map_xy(&b.extent(&e), bx, by);
                let (cx, cy) = a.after(b).map_xy(&e, px, py);
                assert!(close(ax, cx, 1e-12) && close(ay, cy, 1e-12), "{a} ∘ {b}");
            }
        }
    }

    #[test]
    fn known_images_of_the_paper_start() {
        let e = scenario("paper-s1").terrain().extent();
        assert_eq!(
            (e.x_min, e.x_max, e.y_min, e.y_max),
            (0.0, 1000.0, 0.0, 1000.0)
        );
        let images: Vec<(f64, f64)> = Symmetry::ALL
            .iter()
            .map(|s| s.map_xy(&e, 100.0, 500.0))
            .collect();
        assert_eq!(
            images,
            [
                (100.0, 500.0), // identity
                (500.0, 100.0), // rot90: (H − v, u)
                (900.0, 500.0), // rot180
                (500.0, 900.0), // rot270: (v, W − u)
                (900.0, 500.0), // mirror_x
                (100.0, 500.0), // mirror_y
                (500.0, 100.0), // transpose
                (500.0, 900.0), // antitranspose
            ]
        );
        // A quarter turn moves the south-east corner to the north-east.
        assert_eq!(Symmetry::Rot90.map_xy(&e, 1000.0, 0.0), (1000.0, 1000.0));
    }

    #[test]
    fn the_image_terrain_has_the_same_ground_at_the_image_point() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for terrain in [rough_terrain(), crate::terrain::paper()] {
            let e = terrain.extent();
            for s in Symmetry::ALL {
                let image = s.terrain(&terrain).expect("image");
                assert_eq!(image.extent(), s.extent(&e), "{s}");
                assert_eq!(image.stats(), terrain.stats(), "{s}");
                assert_eq!(image.cols() * image.rows(), terrain.cols() * terrain.rows());
                // Every node lands on a node, exactly.
                for row in 0..terrain.rows() {
                    for col in 0..terrain.cols() {
                        let (x, y) = s.map_xy(&e, terrain.x_of(col), terrain.y_of(row));
                        assert!(
                            close(
                                image.height_at(x, y),
                                f64::from(terrain.height(col, row)),
                                1e-9
                            ),
                            "{s} node ({col}, {row})"
                        );
                    }
                }
                for _ in 0..2000 {
                    let x = e.x_min + rng.random::<f64>() * e.width();
                    let y = e.y_min + rng.random::<f64>() * e.height();
                    let (ix, iy) = s.map_xy(&e, x, y);
                    let (want, got) = (terrain.height_at(x, y), image.height_at(ix, iy));
                    assert!(close(got, want, 1e-9), "{s} at ({x}, {y}): {got} vs {want}");
                }
                // And back.
                let back = s.inverse().terrain(&image).expect("back");
                assert_eq!(back.heights(), terrain.heights(), "{s}");
                assert_eq!((back.cols(), back.rows()), (terrain.cols(), terrain.rows()));
            }
        }
    }

    #[test]
    fn each_symmetry_then_its_inverse_gives_the_scenario_back() {
        for name in ["paper-s1", "paper-s2"] {
            let original = scenario(name);
            for s in Symmetry::ALL {
                let image = s.scenario(&original).expect("image");
                let back = s.inverse().scenario(&image).expect("back");
                assert_eq!(back.spec(), original.spec(), "{name} {s}");
                assert_eq!(back.terrain().heights(), original.terrain().heights());
                if s != Symmetry::Identity && s != Symmetry::MirrorY {
                    // The paper's start (100, 500) moves under all but these.
                    assert_ne!(image.spec().start, original.spec().start, "{s}");
                }
            }
        }
        // paper-s1 under mirror_x: known positions.
        let image = Symmetry::MirrorX
            .scenario(&scenario("paper-s1"))
            .expect("image");
        assert_eq!(image.spec().start, [900.0, 500.0, 100.0]);
        assert_eq!(image.spec().goal, [500.0, 100.0, 300.0]);
        assert_eq!(
            image.obstacles()[0],
            Obstacle::Cylinder {
                center: [790.0, 390.0],
                radius: 45.0,
                top: None
            }
        );
    }

    /// A path through obstacles, below and above the band and over the
    /// hills, so that every cost term and penalty is non-zero somewhere.
    fn awkward_path(scenario: &Scenario, rng: &mut ChaCha8Rng) -> Vec<Point> {
        let mut path = vec![scenario.start()];
        for i in 1..=10 {
            let t = i as f64 / 11.0;
            let along = scenario.start() + (scenario.goal() - scenario.start()) * t;
            path.push(Point::new(
                along.x + rng.random_range(-150.0..150.0),
                along.y + rng.random_range(-150.0..150.0),
                rng.random_range(0.0..500.0),
            ));
        }
        path.push(scenario.goal());
        path
    }

    #[test]
    fn a_path_costs_the_same_in_every_frame() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for name in ["paper-s1", "paper-s2"] {
            let original = scenario(name);
            let objective = Objective::for_scenario(&original);
            let e = original.terrain().extent();
            for _ in 0..20 {
                let path = awkward_path(&original, &mut rng);
                let want = evaluate_path(&original, &objective, &path);
                for s in Symmetry::ALL {
                    let image = s.scenario(&original).expect("image");
                    let image_objective = Objective::for_scenario(&image);
                    let got = evaluate_path(&image, &image_objective, &s.path(&e, &path));
                    let (a, b) = (got.breakdown.total, want.breakdown.total);
                    assert!(close(a, b, 1e-9), "{name} {s}: {a} vs {b}");
                    assert_eq!(
                        got.feasibility.feasible, want.feasibility.feasible,
                        "{name} {s}"
                    );
                }
            }
        }
    }
}
