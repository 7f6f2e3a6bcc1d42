//! Generated study instances: seeded, asymmetric variations of a scenario,
//! so that a comparison rests on many problems rather than on one or two
//! hand-made ones (the paper's two are mirror images about x = y, which
//! favours algorithms that pull every coordinate together).
//!
//! Instance i keeps the base scenario's terrain, limits, vehicle, weights,
//! objective and encoding, and draws (from `run_seed(seed, i)`) a new
//! start, goal and field of columns:
//! - start and goal uniformly in the terrain's inner 80 %, at least 35 % of
//!   the inner diagonal apart, each at a random height in the lower half of
//!   the band it may fly in (above `min_clearance` and within the limits);
//! - as many columns (infinite cylinders) as the base has obstacles (5 if
//!   it has none), radii scaled by the start–goal distance L: the first
//!   centred on the direct line (radius 0.06–0.10 L), so that line is
//!   blocked, the rest scattered about it (0.04–0.08 L, offsets up to
//!   ±0.25 L), none within 0.08 L of the start or goal.
//!
//! Draws that give an invalid scenario (terrain above the ceiling, say)
//! are drawn again, a bounded number of times.

use super::limits::AltitudeReference;
use super::obstacle::Obstacle;
use super::scenario::{Scenario, ScenarioSpec};
use super::study::run_seed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Most instances one study may generate.
pub const MAX_INSTANCES: usize = 100;

/// Columns an instance gets when its base scenario has no obstacles.
const DEFAULT_COLUMNS: usize = 5;

/// Attempts at a valid start and goal before an instance is given up.
const ENDPOINT_ATTEMPTS: usize = 1_000;

/// Attempts at placing one column clear of the start and goal.
const COLUMN_ATTEMPTS: usize = 100;

/// How many instances to generate, and from which seed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(deny_unknown_fields)]
pub struct InstancesSpec {
    /// Instances (1–100).
    #[schema(minimum = 1, maximum = 100, example = 30)]
    pub count: usize,
    /// Generator seed: instance i is drawn from `run_seed(seed, i)` (default 1).
    #[serde(default = "default_seed")]
    pub seed: u64,
}

fn default_seed() -> u64 {
    1
}

impl InstancesSpec {
    /// Checks the count, naming the field at `pointer`.
    pub fn check(&self, pointer: &str) -> Result<(), (String, String)> {
        if self.count == 0 || self.count > MAX_INSTANCES {
            return Err((
                format!("{pointer}/count"),
                format!("must be between 1 and {MAX_INSTANCES}, got {}", self.count),
            ));
        }
        Ok(())
    }
}

/// The instances of `spec` drawn from `base`, in order; each is a valid
/// scenario on `base`'s terrain. Fails (naming the instance) when no valid
/// start and goal can be drawn, e.g. when the terrain rises above the
/// altitude limits almost everywhere.
pub fn generate_instances(
    base: &Scenario,
    spec: &InstancesSpec,
) -> Result<Vec<ScenarioSpec>, String> {
    (0..spec.count)
        .map(|i| {
            let mut rng = ChaCha8Rng::seed_from_u64(run_seed(spec.seed, i));
            (0..ENDPOINT_ATTEMPTS)
                .find_map(|_| draw(base, &mut rng))
                .ok_or_else(|| {
                    format!(
                        "instance {i}: no valid start and goal found in {ENDPOINT_ATTEMPTS} draws \
                         (is the terrain within the altitude limits?)"
                    )
                })
        })
        .collect()
}

/// One draw of an instance, or `None` when it is not a valid scenario.
fn draw(base: &Scenario, rng: &mut ChaCha8Rng) -> Option<ScenarioSpec> {
    let extent = base.terrain().extent();
    let (w, h) = (extent.width(), extent.height());
    let inner = |rng: &mut ChaCha8Rng| {
        [
            extent.x_min + w * rng.random_range(0.1..0.9),
            extent.y_min + h * rng.random_range(0.1..0.9),
        ]
    };
    let (s, g) = (inner(rng), inner(rng));
    let length = (g[0] - s[0]).hypot(g[1] - s[1]);
    if length < 0.35 * (0.8 * w).hypot(0.8 * h) {
        return None;
    }
    let start = endpoint(base, s, rng)?;
    let goal = endpoint(base, g, rng)?;
    let mut spec = base.spec().clone();
    spec.start = start;
    spec.goal = goal;
    let count = match base.spec().obstacles.len() {
        0 => DEFAULT_COLUMNS,
        n => n,
    };
    spec.obstacles = columns(s, g, count, rng);
    Scenario::new(spec.clone(), base.terrain_arc().clone()).ok()?;
    Some(spec)
}

/// The endpoint over (x, y): a height in the lower half of the band the
/// path may fly in there, or `None` when there is no such band.
fn endpoint(base: &Scenario, [x, y]: [f64; 2], rng: &mut ChaCha8Rng) -> Option<[f64; 3]> {
    let spec = base.spec();
    let ground = base.terrain().height_at(x, y);
    let limits = &spec.altitude;
    let (low, high) = match limits.reference {
        AltitudeReference::Absolute => (limits.min.max(ground + spec.min_clearance), limits.max),
        AltitudeReference::AboveGround => (
            ground + limits.min.max(spec.min_clearance),
            ground + limits.max,
        ),
    };
    // Keep clear of the band's edges, which rounding could cross.
    let margin = 1.0;
    if high - low <= 2.0 * margin {
        return None;
    }
    let z = low + margin + (high - low - 2.0 * margin) * rng.random_range(0.0..0.5);
    Some([x, y, z])
}

/// `count` columns: the first across the direct line from `s` to `g`, the
/// others about it, none close to either end.
fn columns(s: [f64; 2], g: [f64; 2], count: usize, rng: &mut ChaCha8Rng) -> Vec<Obstacle> {
    let (dx, dy) = (g[0] - s[0], g[1] - s[1]);
    let length = dx.hypot(dy);
    let (ux, uy) = (dx / length, dy / length);
    let keep_clear = 0.08 * length;
    let mut placed = Vec::with_capacity(count);
    for k in 0..count {
        let column = (0..COLUMN_ATTEMPTS).find_map(|_| {
            let (t, offset, radius) = if k == 0 {
                let radius = length * rng.random_range(0.06..0.10);
                (
                    rng.random_range(0.35..0.65),
                    radius * rng.random_range(-0.3..0.3),
                    radius,
                )
            } else {
                (
                    rng.random_range(0.15..0.85),
                    length * rng.random_range(-0.25..0.25),
                    length * rng.random_range(0.04..0.08),
                )
            };
            let center = [s[0] + t * dx - offset * uy, s[1] + t * dy + offset * ux];
            let clear =
                |p: [f64; 2]| (center[0] - p[0]).hypot(center[1] - p[1]) >= radius + keep_clear;
            (clear(s) && clear(g)).then_some(Obstacle::Cylinder {
                center,
                radius,
                top: None,
            })
        });
        placed.extend(column);
    }
    placed
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::planning::preset;
    use std::sync::Arc;

    fn paper() -> Scenario {
        let spec = preset("paper-s1").expect("preset").scenario;
        let terrain = Arc::new(crate::terrain::builtin("paper").expect("paper"));
        Scenario::new(spec, terrain).expect("scenario")
    }

    /// Distance from `p` to the segment from `a` to `b` (horizontal).
    fn to_segment(p: [f64; 2], a: [f64; 3], b: [f64; 3]) -> f64 {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
    }

    #[test]
    fn instances_are_valid_blocked_and_reproducible() {
        let base = paper();
        let spec = InstancesSpec { count: 30, seed: 7 };
        let instances = generate_instances(&base, &spec).expect("instances");
        assert_eq!(instances.len(), 30);
        assert_eq!(instances, generate_instances(&base, &spec).expect("again"));
        let other = generate_instances(&base, &InstancesSpec { count: 30, seed: 8 }).expect("8");
        assert_ne!(instances, other);
        for (i, s) in instances.iter().enumerate() {
            Scenario::new(s.clone(), base.terrain_arc().clone())
                .unwrap_or_else(|e| panic!("instance {i}: {e}"));
            assert_eq!(s.obstacles.len(), 5, "instance {i}");
            assert_eq!(
                (&s.altitude, &s.weights),
                (&base.spec().altitude, &base.spec().weights)
            );
            let Obstacle::Cylinder {
                center,
                radius,
                top,
            } = s.obstacles[0]
            else {
                panic!("instance {i}: not a column");
            };
            assert!(top.is_none());
            assert!(
                to_segment(center, s.start, s.goal) < radius,
                "instance {i}: line not blocked"
            );
            let length = (s.goal[0] - s.start[0]).hypot(s.goal[1] - s.start[1]);
            for o in &s.obstacles {
                let Obstacle::Cylinder { center, radius, .. } = *o else {
                    panic!()
                };
                for end in [s.start, s.goal] {
                    let d = (center[0] - end[0]).hypot(center[1] - end[1]);
                    assert!(d >= radius + 0.08 * length - 1e-9, "instance {i}");
                }
            }
        }
    }

    #[test]
    fn instances_break_the_papers_mirror_symmetry() {
        // The paper's start and goal are mirror images about x = y; the
        // instances' are not (x ↔ y would map start onto goal).
        let instances =
            generate_instances(&paper(), &InstancesSpec { count: 30, seed: 1 }).expect("instances");
        let mirrored = instances
            .iter()
            .filter(|s| {
                (s.start[0] - s.goal[1]).abs() < 1.0 && (s.start[1] - s.goal[0]).abs() < 1.0
            })
            .count();
        assert_eq!(mirrored, 0);
        let distinct: std::collections::BTreeSet<u64> =
            instances.iter().map(|s| s.start[0].to_bits()).collect();
        assert_eq!(distinct.len(), 30);
    }

    #[test]
    fn an_above_ground_band_puts_the_ends_in_it() {
        let mut spec = paper().spec().clone();
        spec.altitude = crate::planning::AltitudeLimits {
            reference: AltitudeReference::AboveGround,
            min: 30.0,
            max: 120.0,
        };
        let terrain = Arc::new(crate::terrain::builtin("paper").expect("paper"));
        for end in [&mut spec.start, &mut spec.goal] {
            end[2] = terrain.height_at(end[0], end[1]) + 60.0;
        }
        let base = Scenario::new(spec, terrain.clone()).expect("scenario");
        for s in
            generate_instances(&base, &InstancesSpec { count: 10, seed: 3 }).expect("instances")
        {
            for end in [s.start, s.goal] {
                let agl = end[2] - terrain.height_at(end[0], end[1]);
                assert!((31.0..=75.0).contains(&agl), "{agl}");
            }
        }
    }

    #[test]
    fn terrain_above_the_ceiling_almost_everywhere_is_refused_with_the_instance_named() {
        // 11 × 11 nodes 100 m apart at 1,000 m, but for a low strip along
        // the south edge where the base's start and goal lie.
        let heights = (0..121)
            .map(|i| if i < 11 { 0.0 } else { 1000.0 })
            .collect();
        let terrain = Arc::new(
            crate::terrain::Terrain::new("ridge", 11, 11, 100.0, (0.0, 0.0), heights)
                .expect("terrain"),
        );
        let mut spec = paper().spec().clone();
        spec.terrain = "ridge".into();
        spec.start = [100.0, 1.0, 200.0];
        spec.goal = [900.0, 1.0, 200.0];
        spec.obstacles.clear();
        let base = Scenario::new(spec, terrain).expect("scenario");
        let e = generate_instances(&base, &InstancesSpec { count: 2, seed: 1 }).unwrap_err();
        assert!(e.starts_with("instance 0:"), "{e}");
    }

    #[test]
    fn the_count_is_bounded() {
        assert!(InstancesSpec { count: 30, seed: 1 }
            .check("/instances")
            .is_ok());
        for count in [0, MAX_INSTANCES + 1] {
            let (pointer, message) = InstancesSpec { count, seed: 1 }
                .check("/instances")
                .unwrap_err();
            assert_eq!(pointer, "/instances/count");
            assert!(message.contains("between 1 and 100"), "{message}");
        }
    }
}
