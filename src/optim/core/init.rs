//! Initialisers shared by the algorithms: uniform sampling, the SEL0
//! chaotic map and refraction opposition-based learning.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::problem::Bounds;

/// `n` points drawn uniformly from the box, member by member.
pub fn uniform_population(bounds: &Bounds, n: usize, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    (0..n).map(|_| bounds.uniform(rng)).collect()
}

/// Distance within which a chaotic value counts as hitting 0, 1, the map's
/// fixed point or a previous value.
const SEL0_GUARD: f64 = 1e-12;

/// One step of the SEL0 (skew tent) map: `c/α` if `c <= α`, else
/// `(1 − c)/(1 − α)`. Requires `α` in (0, 1).
pub fn sel0_step(c: f64, alpha: f64) -> f64 {
    if c <= alpha {
        c / alpha
    } else {
        (1.0 - c) / (1.0 - alpha)
    }
}

/// Whether `c` would make the SEL0 orbit stick: too close to 0 or 1 (0 is a
/// fixed point, 1 maps to 0), to the interior fixed point `1/(2 − α)`, or
/// to one of the two previous values (a period-1 or period-2 cycle, which
/// finite precision can fall into).
fn sel0_degenerate(c: f64, alpha: f64, recent: [f64; 2]) -> bool {
    let fixed_point = 1.0 / (2.0 - alpha);
    !(c > SEL0_GUARD && c < 1.0 - SEL0_GUARD)
        || (c - fixed_point).abs() < SEL0_GUARD
        || recent.iter().any(|r| (c - r).abs() < SEL0_GUARD)
}

/// A guarded SEL0 orbit of length `len`: `c_0 ~ U(0,1)`, `c_j = map(c_{j−1})`
/// for j = 1..=len; returns `c_1..c_len`. Whenever a value is degenerate
/// (see above) it is replaced by a fresh `U(0,1)` draw, so every value lies
/// strictly inside (0, 1) and no value repeats its predecessor.
pub fn sel0_sequence(alpha: f64, len: usize, rng: &mut impl Rng) -> Vec<f64> {
    let mut recent = [f64::NAN; 2];
    let mut c = redraw(alpha, recent, rng);
    let mut out = Vec::with_capacity(len);
    for _ in 0..len {
        recent = [c, recent[0]];
        c = sel0_step(c, alpha);
        if sel0_degenerate(c, alpha, recent) {
            c = redraw(alpha, recent, rng);
        }
        out.push(c);
    }
    out
}

/// A fresh `U(0,1)` value that is not degenerate. The rejection loop is
/// bounded; hitting the bound would need ~64 consecutive draws within 1e-12
/// of a forbidden value, so it only guards against a broken generator.
fn redraw(alpha: f64, recent: [f64; 2], rng: &mut impl Rng) -> f64 {
    let mut c = 0.5;
    for _ in 0..64 {
        c = rng.random::<f64>();
        if !sel0_degenerate(c, alpha, recent) {
            break;
        }
    }
    c
}

/// Which way the SEL0 map runs through the population's chaotic values
/// `c_ij` (member i, coordinate j). Default `per_individual`: the paper's
/// formula `x_ij = f(x_i,j−1)`, one orbit per member chained along its
/// dimensions, `c_i1 = f(c_i0)`, `c_ij = f(c_i,j−1)`, a fresh `c_i0 ~ U(0,1)`
/// per member. `per_coordinate`: one orbit per coordinate chained across
/// the members, `c_1j = f(c_0j)`, `c_ij = f(c_i−1,j)`, a fresh `c_0j` per
/// coordinate (the formula read with i and j swapped; the paper publishes
/// no code to settle it). Both guard the orbit the same way and map
/// `x_ij = lb_j + c_ij·(ub_j − lb_j)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Sel0Orbit {
    /// One orbit per member, along its dimensions (the paper's formula).
    #[default]
    PerIndividual,
    /// One orbit per coordinate, across the members.
    PerCoordinate,
}

impl Sel0Orbit {
    /// Every variant, the default first.
    pub const ALL: [Sel0Orbit; 2] = [Sel0Orbit::PerIndividual, Sel0Orbit::PerCoordinate];
}

/// NQSMA's chaotic initialisation: `x_ij = lb_j + c_ij·(ub_j − lb_j)`, the
/// `c_ij` from guarded SEL0 orbits running as `orbit` says. Draw order:
/// member by member (`per_individual`) or coordinate by coordinate
/// (`per_coordinate`), each orbit's start and re-draws in turn.
pub fn sel0_population(
    bounds: &Bounds,
    n: usize,
    alpha: f64,
    orbit: Sel0Orbit,
    rng: &mut impl Rng,
) -> Vec<Vec<f64>> {
    let dimension = bounds.dimension();
    let chaos: Vec<Vec<f64>> = match orbit {
        Sel0Orbit::PerIndividual => (0..n)
            .map(|_| sel0_sequence(alpha, dimension, rng))
            .collect(),
        Sel0Orbit::PerCoordinate => {
            let columns: Vec<Vec<f64>> = (0..dimension)
                .map(|_| sel0_sequence(alpha, n, rng))
                .collect();
            (0..n)
                .map(|i| columns.iter().map(|column| column[i]).collect())
                .collect()
        }
    };
    chaos
        .into_iter()
        .map(|c| {
            let mut x: Vec<f64> = bounds
                .lower()
                .iter()
                .zip(bounds.upper())
                .zip(c)
                .map(|((&lo, &hi), c)| lo + c * (hi - lo))
                .collect();
            // Only rounding (or a box too wide for `hi − lo`) can leave it.
            bounds.clip(&mut x);
            x
        })
        .collect()
}

/// Refraction opposition-based learning: per dimension
/// `x' = (a+b)/2 + (a+b)/(2k) − x/k` with `a = lb`, `b = ub`, clipped to the
/// box. Requires `k > 0`.
pub fn refraction_opposite(bounds: &Bounds, x: &[f64], k: f64) -> Vec<f64> {
    let mut y: Vec<f64> = x
        .iter()
        .zip(bounds.lower())
        .zip(bounds.upper())
        .map(|((&v, &a), &b)| (a + b) / 2.0 + (a + b) / (2.0 * k) - v / k)
        .collect();
    bounds.clip(&mut y);
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn sel0_sequence_never_sticks_and_is_roughly_uniform() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for alpha in [0.7, 0.5, 0.3, 0.9] {
            let len = 10_000;
            let c = sel0_sequence(alpha, len, &mut rng);
            assert_eq!(c.len(), len);
            let mut deciles = [0usize; 10];
            for (j, &v) in c.iter().enumerate() {
                assert!(v > 0.0 && v < 1.0, "alpha {alpha}: c[{j}] = {v}");
                if j > 0 {
                    assert_ne!(v, c[j - 1], "alpha {alpha}: repeat at {j}");
                }
                deciles[((v * 10.0) as usize).min(9)] += 1;
            }
            // Uniform invariant density: 1000 per decile expected; allow
            // wide sampling noise (a sticking orbit would fill one decile).
            for (d, &count) in deciles.iter().enumerate() {
                assert!(
                    (700..=1300).contains(&count),
                    "alpha {alpha}: decile {d} has {count} of {len}"
                );
            }
        }
    }

    #[test]
    fn sel0_population_stays_in_box() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let bounds = Bounds::new(vec![-5.0, 0.0, 10.0], vec![5.0, 1.0, 10.0]).unwrap();
        for orbit in Sel0Orbit::ALL {
            for x in sel0_population(&bounds, 500, 0.7, orbit, &mut rng) {
                assert!(bounds.contains(&x), "{x:?}");
            }
        }
    }

    /// A generator whose every `f64` draw is 0.25 (an `f64` is the top 53
    /// bits of a `u64` times 2^-53), so every orbit starts at c_0 = 0.25.
    struct Constant;

    impl rand::RngCore for Constant {
        fn next_u32(&mut self) -> u32 {
            (self.next_u64() >> 32) as u32
        }
        fn next_u64(&mut self) -> u64 {
            1 << 62
        }
        fn fill_bytes(&mut self, dst: &mut [u8]) {
            rand::rand_core::impls::fill_bytes_via_next(self, dst)
        }
    }

    #[test]
    fn sel0_orbits_run_along_members_or_across_them() {
        // α = 0.7 from c_0 = 0.25: c ≤ α maps to c/α, so 0.357, 0.510,
        // 0.729.
        assert_eq!(Constant.random::<f64>(), 0.25);
        let c1 = 0.25 / 0.7;
        let c2 = c1 / 0.7;
        let c3 = c2 / 0.7;
        assert!(c2 <= 0.7 && c3 > 0.7);
        let unit = Bounds::cube(3, 0.0, 1.0).unwrap();
        // Per individual: each member is the orbit c1, c2, c3.
        assert_eq!(
            sel0_population(&unit, 2, 0.7, Sel0Orbit::PerIndividual, &mut Constant),
            vec![vec![c1, c2, c3], vec![c1, c2, c3]]
        );
        // Per coordinate: member i has c_i in every coordinate.
        assert_eq!(
            sel0_population(&unit, 2, 0.7, Sel0Orbit::PerCoordinate, &mut Constant),
            vec![vec![c1, c1, c1], vec![c2, c2, c2]]
        );
        // And from a real generator: the map links consecutive
        // coordinates of a member, or a coordinate of consecutive members.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let along = sel0_population(&unit, 4, 0.7, Sel0Orbit::PerIndividual, &mut rng);
        let across = sel0_population(&unit, 4, 0.7, Sel0Orbit::PerCoordinate, &mut rng);
        for i in 0..4 {
            for j in 0..3 {
                if j > 0 {
                    assert_eq!(along[i][j], sel0_step(along[i][j - 1], 0.7));
                }
                if i > 0 {
                    assert_eq!(across[i][j], sel0_step(across[i - 1][j], 0.7));
                }
            }
        }
    }

    #[test]
    fn refraction_opposite_formula_and_clipping() {
        let bounds = Bounds::cube(2, 0.0, 10.0).unwrap();
        // k = 1: plain opposition a + b − x.
        assert_eq!(
            refraction_opposite(&bounds, &[2.0, 7.0], 1.0),
            vec![8.0, 3.0]
        );
        // k = 0.5: 5 + 10 − 2x, clipped.
        assert_eq!(
            refraction_opposite(&bounds, &[6.0, 1.0], 0.5),
            vec![3.0, 10.0]
        );
    }
}
