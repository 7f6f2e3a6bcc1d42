//! Peak memory of a run, estimated from its shape before it is accepted.
//!
//! Population-shaped buffers dominate: every algorithm keeps a few
//! populations of positions (one `Vec<f64>` of `dimension` values per
//! member), plus per-member costs. Each algorithm counts its own buffers in
//! its file ([`Algorithm::state_bytes`](crate::optim::Algorithm::state_bytes),
//! in the units of [`BufferShape`]); this module adds what every run holds:
//! the batch costs, the convergence record, which grows with the
//! iterations, and the result. A test runs the real binary at the largest
//! accepted sizes and checks its peak RSS against
//! [`run_bytes`](crate::optim::run_bytes) (`tests/integration/memory.rs`).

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
pub(crate) const FIXED_BYTES: u128 = 64 * 1024;

/// A run's population and dimension, in the units an algorithm counts its
/// buffers in (u128, saturating: the shape comes from user input).
#[derive(Clone, Copy, Debug)]
pub struct BufferShape {
    population: usize,
    dimension: usize,
}

impl BufferShape {
    /// `population` members of `dimension` variables.
    pub fn new(population: usize, dimension: usize) -> BufferShape {
        BufferShape {
            population,
            dimension,
        }
    }

    /// The population N.
    pub fn population(&self) -> usize {
        self.population
    }

    /// N, to count per-member buffers with.
    pub fn members(&self) -> u128 {
        self.population as u128
    }

    /// The dimension, to count per-variable buffers with.
    pub fn dimension(&self) -> u128 {
        self.dimension as u128
    }

    /// Bytes of one member's position.
    pub fn position(&self) -> u128 {
        position(self.dimension())
    }

    /// Bytes of `k` populations of positions.
    pub fn populations(&self, k: u128) -> u128 {
        k.saturating_mul(self.members())
            .saturating_mul(self.position())
    }

    /// Bytes of `n` scalars (costs, indices) in one buffer.
    pub fn scalars(&self, n: u128) -> u128 {
        scalars(n)
    }

    /// Bytes of `k` populations of positions and `per_member` scalars per
    /// member: the shape of most algorithms' state.
    pub fn populations_and_scalars(&self, k: u128, per_member: u128) -> u128 {
        self.populations(k)
            .saturating_add(scalars(per_member * self.members()))
    }

    /// Estimated peak heap bytes of a run of `iterations` iterations whose
    /// solver holds `state` bytes ([`Algorithm::state_bytes`](crate::optim::Algorithm::state_bytes)).
    pub fn run_bytes(&self, state: u128, iterations: usize) -> u64 {
        // Every batch evaluation collects one cost per member.
        let batch = scalars(2 * self.members());
        saturate(
            state
                .saturating_add(batch)
                .saturating_add(u128::from(convergence_bytes(iterations)))
                .saturating_add(FIXED_BYTES),
        )
    }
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
    fn a_position_is_its_header_and_its_rounded_block() {
        assert_eq!(position(30), 24 + 256);
        assert_eq!(BufferShape::new(10, 30).populations(2), 20 * (24 + 256));
    }
}
