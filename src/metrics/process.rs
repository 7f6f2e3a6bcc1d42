//! The standard `process_*` metrics (Prometheus' client libraries' names
//! and units), read from Linux's `/proc/self` at every scrape. Elsewhere
//! they are left out: the exposition stays valid, only without them.

use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::registry::Registry;
use std::sync::atomic::AtomicU64;

/// `/proc/<pid>/stat` counts CPU time and start time in USER_HZ ticks, which
/// the kernel fixes at 100 for user space on every architecture Rust targets.
const TICKS_PER_SECOND: f64 = 100.0;

/// What the process uses, as of the last scrape.
#[derive(Default)]
pub struct ProcessMetrics {
    cpu_seconds: Counter<f64, AtomicU64>,
    resident_memory_bytes: Gauge,
    virtual_memory_bytes: Gauge,
    threads: Gauge,
    open_fds: Gauge,
    max_fds: Gauge,
    start_time_seconds: Gauge<f64, AtomicU64>,
}

/// One reading of `/proc/self`.
#[derive(Debug, Default, PartialEq)]
pub struct Reading {
    pub cpu_seconds: f64,
    pub resident_memory_bytes: u64,
    pub virtual_memory_bytes: u64,
    pub threads: u64,
    pub open_fds: u64,
    pub max_fds: u64,
    /// Seconds since the Unix epoch.
    pub start_time_seconds: f64,
}

impl ProcessMetrics {
    /// Registers the metrics, unprefixed, in `registry`.
    pub fn register(&self, registry: &mut Registry) {
        registry.register(
            "process_cpu_seconds",
            "Total user and system CPU time spent in seconds",
            self.cpu_seconds.clone(),
        );
        registry.register(
            "process_resident_memory_bytes",
            "Resident memory size in bytes",
            self.resident_memory_bytes.clone(),
        );
        registry.register(
            "process_virtual_memory_bytes",
            "Virtual memory size in bytes",
            self.virtual_memory_bytes.clone(),
        );
        registry.register(
            "process_threads",
            "Number of OS threads in the process",
            self.threads.clone(),
        );
        registry.register(
            "process_open_fds",
            "Number of open file descriptors",
            self.open_fds.clone(),
        );
        registry.register(
            "process_max_fds",
            "Maximum number of open file descriptors",
            self.max_fds.clone(),
        );
        registry.register(
            "process_start_time_seconds",
            "Start time of the process since unix epoch in seconds",
            self.start_time_seconds.clone(),
        );
    }

    /// Reads `/proc/self` into the metrics (nothing changes off Linux or
    /// when `/proc` is not mounted).
    pub fn refresh(&self) {
        let Some(now) = read() else { return };
        // A counter only rises; CPU time never falls, but a rounding of
        // the ticks could, so only a rise is added.
        let rise = now.cpu_seconds - self.cpu_seconds.get();
        if rise > 0.0 {
            self.cpu_seconds.inc_by(rise);
        }
        self.resident_memory_bytes
            .set(now.resident_memory_bytes as i64);
        self.virtual_memory_bytes
            .set(now.virtual_memory_bytes as i64);
        self.threads.set(now.threads as i64);
        self.open_fds.set(now.open_fds as i64);
        self.max_fds.set(now.max_fds as i64);
        self.start_time_seconds.set(now.start_time_seconds);
    }
}

/// This process's reading, if `/proc` has one.
pub fn read() -> Option<Reading> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let limits = std::fs::read_to_string("/proc/self/limits").ok()?;
    let boot = std::fs::read_to_string("/proc/stat").ok()?;
    let open_fds = std::fs::read_dir("/proc/self/fd").ok()?.count() as u64;
    parse(&stat, &status, &limits, &boot, open_fds)
}

/// A reading from the texts of `/proc/self/{stat,status,limits}` and `/proc/stat`.
fn parse(stat: &str, status: &str, limits: &str, boot: &str, open_fds: u64) -> Option<Reading> {
    // The command name (field 2) is in parentheses and may hold spaces:
    // fields are counted after its closing one, from field 3 (state).
    let after_name = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = after_name.split_whitespace().collect();
    let field = |n: usize| fields.get(n - 3)?.parse::<u64>().ok();
    let (utime, stime, start_ticks) = (field(14)?, field(15)?, field(22)?);
    let kib = |key: &str| {
        status
            .lines()
            .find_map(|line| line.strip_prefix(key))?
            .split_whitespace()
            .next()?
            .parse::<u64>()
            .ok()
    };
    let max_fds = limits
        .lines()
        .find_map(|line| line.strip_prefix("Max open files"))?
        .split_whitespace()
        .next()?
        .parse::<u64>()
        .ok()?;
    let boot_time = boot
        .lines()
        .find_map(|line| line.strip_prefix("btime "))?
        .trim()
        .parse::<u64>()
        .ok()?;
    Some(Reading {
        cpu_seconds: (utime + stime) as f64 / TICKS_PER_SECOND,
        resident_memory_bytes: kib("VmRSS:")? * 1024,
        virtual_memory_bytes: kib("VmSize:")? * 1024,
        threads: kib("Threads:")?,
        open_fds,
        max_fds,
        start_time_seconds: boot_time as f64 + start_ticks as f64 / TICKS_PER_SECOND,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_procfs_texts_with_spaces_in_the_command_name() {
        let stat = "4242 (ridge line) S 1 4242 4242 0 -1 4194560 2000 0 0 0 \
                    1234 566 0 0 20 0 9 0 50000 1000000000 3000 18446744073709551615";
        let status = "Name:\tridge line\nVmSize:\t  976564 kB\nVmRSS:\t   12000 kB\nThreads:\t9\n";
        let limits = "Limit                     Soft Limit           Hard Limit           Units     \n\
                      Max open files            1024                 524288               files     \n";
        let boot = "cpu  1 2 3\nbtime 1797868381\nprocesses 7\n";
        let reading = parse(stat, status, limits, boot, 17).expect("reading");
        assert_eq!(
            reading,
            Reading {
                cpu_seconds: 18.0,
                resident_memory_bytes: 12_000 * 1024,
                virtual_memory_bytes: 976_564 * 1024,
                threads: 9,
                open_fds: 17,
                max_fds: 1024,
                start_time_seconds: 1_797_868_381.0 + 500.0,
            }
        );
        assert_eq!(parse("garbage", status, limits, boot, 1), None);
    }

    #[test]
    fn reads_this_process_on_linux() {
        if !cfg!(target_os = "linux") {
            return;
        }
        let reading = read().expect("/proc/self");
        assert!(reading.threads >= 1, "{reading:?}");
        assert!(reading.resident_memory_bytes > 1 << 20, "{reading:?}");
        assert!(reading.open_fds >= 3 && reading.open_fds <= reading.max_fds);
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .expect("clock")
            .as_secs_f64();
        // Started within the last day, not in the future (one tick of slack).
        assert!(reading.start_time_seconds <= now + 1.0, "{reading:?}");
        assert!(reading.start_time_seconds > now - 86_400.0, "{reading:?}");
    }
}
