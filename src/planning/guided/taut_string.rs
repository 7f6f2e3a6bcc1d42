//! The shortest altitude profile through a tube: a string pulled taut
//! between a floor and a ceiling along a route.
//!
//! Among all profiles that stay in the tube, the taut string minimises
//! Σ φ(slope) for every convex φ at once: its length, its squared climb and
//! its steepest climb. So if any profile inside the tube keeps a climb
//! limit, this one does, and its straight runs are long, which is what
//! makes few waypoints enough.

/// Altitudes at `s` (strictly increasing distances along the route) of the
/// taut string, and the samples where it bends (ends excluded), of the
/// taut string from (s₀, floor₀) to (s_K, floor_K) through
/// `floor[k] ≤ z ≤ ceiling[k]`. The ends are pinned to their floors;
/// `floor[k] ≤ ceiling[k]` is assumed (the caller closes empty intervals).
///
/// The funnel method: from the last bend, keep the range of slopes that
/// pass above every floor and below every ceiling seen so far, with the
/// samples that set its two sides. When a new sample falls outside the
/// range, the string bends at the sample that set the side it crossed.
pub fn taut_string(s: &[f64], floor: &[f64], ceiling: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let last = s.len().saturating_sub(1);
    let mut bends = vec![(0usize, floor[0])];
    let (mut a, mut za) = (0usize, floor[0]);
    while a < last {
        let (mut low, mut high) = (f64::NEG_INFINITY, f64::INFINITY);
        let (mut at_low, mut at_high) = (a, a);
        let mut bend = None;
        for k in a + 1..=last {
            // The last sample is pinned: its interval is its floor alone.
            let top = if k == last { floor[k] } else { ceiling[k] };
            let d = s[k] - s[a];
            let (need, allow) = ((floor[k] - za) / d, (top - za) / d);
            if need > high {
                bend = Some((at_high, ceiling[at_high]));
                break;
            }
            if allow < low {
                bend = Some((at_low, floor[at_low]));
                break;
            }
            if need > low {
                low = need;
                at_low = k;
            }
            if allow < high {
                high = allow;
                at_high = k;
            }
        }
        match bend {
            Some((k, z)) => {
                bends.push((k, z));
                (a, za) = (k, z);
            }
            None => {
                bends.push((last, floor[last]));
                break;
            }
        }
    }
    let mut z = vec![0.0; s.len()];
    let inner = bends[1..bends.len().saturating_sub(1)]
        .iter()
        .map(|&(k, _)| k)
        .collect();
    for w in bends.windows(2) {
        let ((i, zi), (j, zj)) = (w[0], w[1]);
        for k in i..=j {
            let t = if s[j] > s[i] {
                (s[k] - s[i]) / (s[j] - s[i])
            } else {
                0.0
            };
            z[k] = zi + (zj - zi) * t;
        }
    }
    (z, inner)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wide_tube_gives_the_straight_line() {
        let s: Vec<f64> = (0..=10).map(f64::from).collect();
        let floor = vec![-100.0; 11];
        let ceiling = vec![100.0; 11];
        let mut f = floor.clone();
        (f[0], f[10]) = (0.0, 10.0);
        let (z, bends) = taut_string(&s, &f, &ceiling);
        assert!(bends.is_empty());
        for (k, z) in z.iter().enumerate() {
            assert!((z - k as f64).abs() < 1e-12, "{k}: {z}");
        }
    }

    #[test]
    fn the_string_bends_over_a_ridge_and_under_a_ceiling() {
        // Floor 0 with a ridge at s = 5 rising to 10; the ends at 0.
        let s: Vec<f64> = (0..=10).map(f64::from).collect();
        let mut floor = vec![0.0; 11];
        floor[5] = 10.0;
        let ceiling = vec![50.0; 11];
        let (z, bends) = taut_string(&s, &floor, &ceiling);
        assert_eq!(bends, [5]);
        // Two straight legs meeting on the ridge top: a tent.
        for (k, z) in z.iter().enumerate() {
            let expected = 10.0 - 2.0 * (k as f64 - 5.0).abs();
            assert!((z - expected).abs() < 1e-12, "{k}: {z} vs {expected}");
        }
        // Now a low ceiling at s = 5 over ends at 10: the string dips to it.
        let floor = {
            let mut f = vec![-50.0; 11];
            (f[0], f[10]) = (10.0, 10.0);
            f
        };
        let mut ceiling = vec![50.0; 11];
        ceiling[5] = 0.0;
        let (z, _) = taut_string(&s, &floor, &ceiling);
        assert!((z[5] - 0.0).abs() < 1e-12);
        assert!((z[2] - 6.0).abs() < 1e-12, "{}", z[2]);
    }

    #[test]
    fn the_profile_stays_inside_a_winding_tube() {
        let n = 400;
        let s: Vec<f64> = (0..n).map(|k| k as f64 * 2.5).collect();
        let ground: Vec<f64> = s
            .iter()
            .map(|&x| 80.0 * (x / 90.0).sin() + 30.0 * (x / 23.0).cos())
            .collect();
        let mut floor: Vec<f64> = ground.iter().map(|g| g + 30.0).collect();
        let ceiling: Vec<f64> = ground.iter().map(|g| g + 120.0).collect();
        (floor[0], floor[n - 1]) = (ground[0] + 75.0, ground[n - 1] + 75.0);
        let (z, _) = taut_string(&s, &floor, &ceiling);
        for k in 1..n - 1 {
            assert!(
                z[k] >= floor[k] - 1e-9 && z[k] <= ceiling[k] + 1e-9,
                "{k}: {} not in [{}, {}]",
                z[k],
                floor[k],
                ceiling[k]
            );
        }
        assert_eq!((z[0], z[n - 1]), (floor[0], floor[n - 1]));
    }
}
