//! Peak memory of a run, estimated from its shape before it is accepted.
//!
//! Population-shaped buffers dominate: every algorithm keeps a few
//! populations of positions (one `Vec<f64>` of `dimension` values per
//! member), plus per-member costs. The convergence record grows with the
//! iterations. The counts below follow each algorithm's file (what `init`
//! and `next_iter` hold at once, transient copies included); a test runs
//! the real binary at the largest accepted sizes and checks its peak RSS
//! against [`run_bytes`] (`tests/integration/memory.rs`).

use super::spec::AlgorithmSpec;

/// Bytes of one member's position: the `Vec` header in its population's
/// buffer plus the heap block of `dimension` f64 (malloc rounds a block
/// up to 16 bytes with an 8-byte header).
fn position(dimension: u128) -> u128 {
    let payload = dimension.saturating_mul(8).saturating_add(8);
    24 + payload.div_ceil(16).saturating_mul(16)
}

/// Bytes of `n` scalars (costs, indices) in one buffer.
fn scalars(n: u128) -> u128 {
    n.saturating_mul(8)
}

fn saturate(bytes: u128) -> u64 {
    u64::try_from(bytes).unwrap_or(u64::MAX)
}

/// Bytes of the convergence record of `iterations` iterations: 24-byte
/// points in a `Vec` that grows by doubling (up to 3 × during its last
/// reallocation), and the record written out once as JSON when the run
/// ends (the store, the API and the CLI all do), ~80 bytes a point.
pub fn convergence_bytes(iterations: usize) -> u64 {
    let points = iterations as u128 + 1;
    saturate(points.saturating_mul(3 * 24 + 80))
}

/// What a finished run keeps until its caller has written it out (a study
/// keeps every run's): the convergence record at its final capacity, and
/// the path with its report.
pub fn result_bytes(iterations: usize) -> u64 {
    let points = iterations as u128 + 1;
    saturate(points.saturating_mul(2 * 24).saturating_add(FIXED_BYTES))
}

/// The decoded best path (at most 66 points), its report and the
/// outcome's copy of the best position: a few kilobytes, rounded up.
const FIXED_BYTES: u128 = 64 * 1024;

/// Estimated peak heap bytes of one run of `algorithm` with `population`
/// members of `dimension` variables for `iterations` iterations.
pub fn run_bytes(
    algorithm: &AlgorithmSpec,
    population: usize,
    dimension: usize,
    iterations: usize,
) -> u64 {
    let n = population as u128;
    let v = position(dimension as u128);
    let d = dimension as u128;
    // `k` populations of positions.
    let populations = |k: u128| k.saturating_mul(n).saturating_mul(v);
    let buffers = match algorithm {
        // MTBO engine: the population and, per iteration, the sort's order,
        // new buffer and costs (`Population::sort_by_cost`), the mean and
        // one candidate. NQSMA's refraction opposition first evaluates 2N
        // members (the N drawn and their N opposites) and sorts all 2N.
        AlgorithmSpec::Nqsma(p) => {
            let k = if p.refraction_opposition { 2 } else { 1 };
            populations(k).saturating_add(scalars(5 * k * n))
        }
        AlgorithmSpec::Mtbo(_) => populations(1).saturating_add(scalars(5 * n)),
        // DBO: current positions x, personal bests, the previous
        // iteration's personal bests, and the moved beetles, built before
        // they replace x: four populations; costs fit, pbest_fit and a batch.
        AlgorithmSpec::Dbo(_) => populations(4).saturating_add(scalars(3 * n)),
        // GWO: one population moved in place, its costs and (at init) the
        // order that picks the three leaders.
        AlgorithmSpec::Gwo(_) => populations(1).saturating_add(scalars(2 * n)),
        // WOA: the population and the next one, built before it replaces it.
        AlgorithmSpec::Woa(_) => populations(2).saturating_add(scalars(n)),
        // SPSO: positions, velocities and personal bests (an `Elite` each).
        AlgorithmSpec::Spso(_) => populations(3).saturating_add(scalars(2 * n)),
        // CMA-ES: λ = N samples, the μ = λ/2 selected steps, costs and
        // order, the weights (twice: the constants are cloned each
        // generation), and about eight n × n matrices at once (C, B, the
        // symmetrised copy and its transpose, the eigenvectors, the rank-one
        // and rank-μ terms, a product).
        AlgorithmSpec::Cmaes(_) => (n + n / 2)
            .saturating_mul(v)
            .saturating_add(scalars(3 * n))
            .saturating_add(scalars(d.saturating_mul(d).saturating_mul(8))),
        // L-SHADE: positions, trials, and the archive (`archive_rate` × N
        // after the last trim, plus up to N parents moved in by this
        // iteration's successes), and, when the population shrinks, the
        // kept members cloned before the old population goes; F/CR
        // settings, trial costs, orders and success lists per member.
        AlgorithmSpec::Lshade(p) => {
            let archive = (p.archive_rate * population as f64).ceil() as u128 + n;
            (3 * n + archive)
                .saturating_mul(v)
                .saturating_add(scalars(9 * n))
        }
    };
    // Every batch evaluation collects one cost per member.
    let batch = scalars(2 * n);
    saturate(
        buffers
            .saturating_add(batch)
            .saturating_add(u128::from(convergence_bytes(iterations)))
            .saturating_add(FIXED_BYTES),
    )
}

/// This process's peak resident set so far (`VmHWM` of
/// `/proc/self/status`), on Linux; how the estimates are checked.
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let kib: u64 = status
        .lines()
        .find_map(|line| line.strip_prefix("VmHWM:"))?
        .trim()
        .strip_suffix("kB")?
        .trim()
        .parse()
        .ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn population_buffers_dominate_and_scale_with_the_shape() {
        let lshade = AlgorithmSpec::from_name("lshade").expect("lshade");
        let small = run_bytes(&lshade, 100, 30, 1);
        let big = run_bytes(&lshade, 10_000, 192, 1);
        // 100 × as many members of 6.1 × the size: ~600 × the bytes.
        assert!(
            big > 500 * (small - 2 * FIXED_BYTES as u64),
            "{small} {big}"
        );
        // NQSMA with refraction opposition holds twice MTBO's population.
        let nqsma = run_bytes(&AlgorithmSpec::default(), 10_000, 192, 1);
        let mtbo = run_bytes(
            &AlgorithmSpec::from_name("mtbo").expect("mtbo"),
            10_000,
            192,
            1,
        );
        assert!(nqsma > 19 * mtbo / 10, "{nqsma} {mtbo}");
        // The convergence record counts for a run of many iterations.
        let woa = AlgorithmSpec::from_name("woa").expect("woa");
        assert!(run_bytes(&woa, 2, 30, 999_999) > 100_000_000);
        assert_eq!(position(30), 24 + 256);
    }

    #[test]
    fn absurd_shapes_saturate_instead_of_overflowing() {
        for name in AlgorithmSpec::NAMES {
            let spec = AlgorithmSpec::from_name(name).expect("algorithm");
            assert!(run_bytes(&spec, usize::MAX / 2, 192, usize::MAX) > 0);
        }
    }
}
