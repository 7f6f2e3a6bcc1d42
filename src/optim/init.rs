//! Initialisers shared by the algorithms: uniform sampling, the SEL0
//! chaotic map and refraction opposition-based learning.

use rand::Rng;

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

/// NQSMA's chaotic initialisation: member i's coordinates are
/// `lb_j + c_j·(ub_j − lb_j)` along its own guarded SEL0 orbit.
pub fn sel0_population(bounds: &Bounds, n: usize, alpha: f64, rng: &mut impl Rng) -> Vec<Vec<f64>> {
    (0..n)
        .map(|_| {
            let c = sel0_sequence(alpha, bounds.dimension(), rng);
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
        for x in sel0_population(&bounds, 500, 0.7, &mut rng) {
            assert!(bounds.contains(&x), "{x:?}");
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
