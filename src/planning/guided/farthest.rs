//! The greedy step both simplifications take: from a kept point, the
//! farthest later one it may be joined to.

/// The largest `j` in `i + 1 ..= last` with `good(i, j)`, taking
/// `good(i, i + 1)` as given: searched by doubling, then bisection, so it
/// costs O(log n) tests rather than n. Exact when goodness is monotone in
/// `j`, a greedy choice otherwise; either way every `j` it returns beyond
/// `i + 1` was tested good.
pub fn farthest_good(i: usize, last: usize, good: impl Fn(usize, usize) -> bool) -> usize {
    // `ok` is good; `bad` (if ≤ last) is not.
    let (mut ok, mut stride) = (i + 1, 1);
    let mut bad = last + 1;
    while ok < last {
        let probe = (i + 2 * stride).min(last);
        if good(i, probe) {
            ok = probe;
            stride *= 2;
        } else {
            bad = probe;
            break;
        }
    }
    while bad - ok > 1 {
        let mid = ok + (bad - ok) / 2;
        if good(i, mid) {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_the_last_good_index_of_a_monotone_test() {
        for last in 1..40 {
            for edge in 1..=last {
                let tests = std::cell::Cell::new(0);
                let found = farthest_good(0, last, |_, j| {
                    tests.set(tests.get() + 1);
                    j <= edge
                });
                assert_eq!(found, edge, "last {last}");
                assert!(tests.get() <= 2 * (usize::BITS - last.leading_zeros()) as usize + 1);
            }
        }
    }
}
