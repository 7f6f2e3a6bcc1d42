//! How an optimizer's initial population is drawn: its own initialiser
//! alone (the paper's setting), or a seeded share from the guided start.

use super::geometry::Point;
use super::guided::GuidedPath;
use super::limits::AltitudeReference;
use super::problem::UavProblem;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Where the initial population comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Initialization {
    /// [`GUIDED_SHARE`] of the population is the guided planner's path and
    /// perturbations of it; the rest comes from the algorithm's own
    /// initialiser (NQSMA keeps its SEL0 start and refraction opposition).
    #[default]
    Guided,
    /// The algorithm's own initialiser only, as in the paper.
    Random,
}

impl Initialization {
    /// The paper's setting (a serde default for records that predate the choice).
    pub fn random() -> Initialization {
        Initialization::Random
    }

    /// The name used in JSON and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            Initialization::Guided => "guided",
            Initialization::Random => "random",
        }
    }
}

/// Share of the initial population seeded from the guided path: one
/// exact copy plus perturbations, a fifth of the members (at least one).
/// Elitism holds a feasible path from the first iteration with any share;
/// more seeds end slightly lower (measured: −0.51 % / −0.63 % / −0.70 %
/// below the seed for 0.02 / 0.2 / 0.5 on the real-terrain suite), while
/// four fifths left to the algorithm's own initialiser keep a comparison
/// of algorithms about their search (docs/real-terrain.md).
pub const GUIDED_SHARE: f64 = 0.2;

/// How many members of a population of `population` a `share` seeds (at
/// least one, at most all).
pub fn seeded_members(population: usize, share: f64) -> usize {
    ((population as f64 * share).round() as usize).clamp(1, population.max(1))
}

/// Salt of the perturbations' random stream, so that they never share
/// draws with the optimizer's own stream (which is the same as in a
/// random-initialised run).
const PERTURBATION_SALT: u64 = 0x6775_6964_6564;

/// The seeds of one run, best first: the guided path encoded, then
/// `count − 1` perturbations of it, from tight to loose. A waypoint moves
/// horizontally by N(0, σ²) with σ up to a quarter of its shorter leg, and
/// vertically by up to a tenth of the band, keeping its height above
/// ground in an above-ground band.
pub fn guided_seeds(
    problem: &UavProblem,
    path: &GuidedPath,
    count: usize,
    seed: u64,
) -> Vec<Vec<f64>> {
    let scenario = problem.scenario();
    let waypoints = &path.points[1..path.points.len() - 1];
    let mut seeds = Vec::with_capacity(count);
    if count == 0 {
        return seeds;
    }
    seeds.push(problem.encode(waypoints));
    let limits = scenario.altitude();
    let band = limits.max - limits.min;
    let above_ground = limits.reference == AltitudeReference::AboveGround;
    let terrain = scenario.terrain();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ PERTURBATION_SALT);
    for j in 1..count {
        let spread = j as f64 / (count - 1).max(1) as f64;
        let moved: Vec<Point> = (1..path.points.len() - 1)
            .map(|k| {
                let (prev, here, next) = (path.points[k - 1], path.points[k], path.points[k + 1]);
                let leg = (here - prev).xy().norm().min((next - here).xy().norm());
                let (gx, gy, gz): (f64, f64, f64) = (
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                    StandardNormal.sample(&mut rng),
                );
                let (x, y) = (
                    here.x + 0.25 * leg * spread * gx,
                    here.y + 0.25 * leg * spread * gy,
                );
                let follow = if above_ground {
                    terrain.height_at(x, y) - terrain.height_at(here.x, here.y)
                } else {
                    0.0
                };
                Point::new(x, y, here.z + follow + 0.1 * band * spread * gz)
            })
            .collect();
        seeds.push(problem.encode(&moved));
    }
    seeds
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fifth_is_seeded_and_never_none() {
        assert_eq!(seeded_members(50, GUIDED_SHARE), 10);
        assert_eq!(seeded_members(500, GUIDED_SHARE), 100);
        assert_eq!(seeded_members(4, GUIDED_SHARE), 1);
        assert_eq!(seeded_members(2, GUIDED_SHARE), 1);
        assert_eq!(seeded_members(50, 1.0), 50);
        assert_eq!(seeded_members(50, 0.0), 1);
    }

    #[test]
    fn names() {
        for i in [Initialization::Guided, Initialization::Random] {
            let json = serde_json::to_string(&i).unwrap();
            assert_eq!(json, format!("\"{}\"", i.as_str()));
        }
    }
}
