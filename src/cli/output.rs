//! Text renderings for people; `--format json` prints the structs instead.

use crate::planning::{PathReport, PlanResult, StudyReport};
use std::fmt::Write;

pub fn plan_text(scenario: &str, r: &PlanResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} on {scenario}, seed {}: cost {:.4} after {} evaluations ({} iterations, {:?}, {:.3} s)",
        r.algorithm.name(),
        r.seed,
        r.report.breakdown.total,
        r.evaluations,
        r.iterations,
        r.stop_reason,
        r.elapsed_seconds
    );
    let stage = |name: &str, st: &crate::planning::StageResult| {
        format!(
            "  {name:<10} cost {:>12.4}  {}  {} waypoints\n",
            st.cost,
            if st.feasible {
                "feasible  "
            } else {
                "infeasible"
            },
            st.waypoints
        )
    };
    let _ = writeln!(
        s,
        "\nstages ({} initialization):",
        r.initialization.as_str()
    );
    if let Some(g) = &r.guided {
        s.push_str(&stage("guided", g));
    }
    s.push_str(&stage("optimized", &r.optimized));
    if let Some(p) = &r.polished {
        s.push_str(&stage("polished", p));
    }
    let _ = writeln!(s, "\npath (x, y, z in m):");
    for (i, p) in r.path.iter().enumerate() {
        let _ = writeln!(s, "  {i:>2}  {:>9.2} {:>9.2} {:>8.2}", p[0], p[1], p[2]);
    }
    s.push_str(&report_text(&r.report));
    if !r.hints.is_empty() {
        let _ = writeln!(s, "\nwhat to change:");
        for h in &r.hints {
            let _ = writeln!(s, "  - {h}");
        }
    }
    s
}

/// Breakdown, metrics and feasibility of one path.
pub fn report_text(r: &PathReport) -> String {
    let mut s = String::new();
    let m = &r.metrics;
    let _ = writeln!(s, "\ncost breakdown ({} profile):", r.breakdown.profile);
    for t in &r.breakdown.terms {
        let _ = writeln!(
            s,
            "  {:<18} {:>12.4} {:<4} × {:<8} = {:>12.4}",
            t.name, t.value, t.unit, t.weight, t.contribution
        );
    }
    let _ = writeln!(s, "  {:<18} {:>44.4}", "total", r.breakdown.total);
    let _ = writeln!(s, "\nmetrics:");
    let _ = writeln!(s, "  length               {:.2} m", m.length_m);
    let _ = writeln!(s, "  RMS altitude change  {:.2} m", m.rms_altitude_change_m);
    let _ = writeln!(
        s,
        "  total turning        {:.2}° (max {:.2}°)",
        m.total_turning_deg, m.max_turn_deg
    );
    let _ = writeln!(
        s,
        "  min terrain clearance {:.2} m",
        m.min_terrain_clearance_m
    );
    if let Some(c) = m.closest_obstacle_m {
        let _ = writeln!(s, "  closest obstacle     {c:.2} m");
    }
    let _ = writeln!(s, "  max climb            {:.2}°", m.max_climb_deg);
    let _ = writeln!(s, "  flight time          {:.2} s", m.flight_time_s);
    let f = &r.feasibility;
    if f.feasible {
        let _ = writeln!(s, "\nfeasible: yes");
    } else {
        let _ = writeln!(s, "\nfeasible: NO");
        for v in &f.violations {
            let _ = writeln!(
                s,
                "  {}: {:.4} {} ({})",
                v.constraint, v.measure, v.unit, v.detail
            );
        }
    }
    s
}

pub fn study_text(r: &StudyReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{}: {} runs per algorithm, seed {}, population {}, {}\n",
        r.scenario,
        r.runs,
        r.seed,
        r.population,
        match r.max_evaluations {
            Some(e) => format!("{e} evaluations each"),
            None => format!("{} iterations", r.iterations),
        }
    );
    let _ = writeln!(
        s,
        "| algorithm | best | mean | std | median | worst | feasible | evaluations | evals to 1 % | p vs {} | time (s) |",
        r.reference.as_deref().unwrap_or("–")
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for a in &r.algorithms {
        let p = a
            .rank_sum
            .map_or("–".to_string(), |r| format!("{:.2e}", r.p_value));
        let time = a
            .mean_seconds
            .map_or("–".to_string(), |t| format!("{t:.3}"));
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {}/{} | {:.0} | {:.0} | {p} | {time} |",
            a.algorithm,
            a.best,
            a.mean,
            a.std,
            a.median,
            a.worst,
            a.feasible_runs,
            a.runs,
            a.mean_evaluations,
            a.mean_evaluations_to_1pct
        );
    }
    s
}

/// The real-terrain suite: one row per case × algorithm, with the guided
/// seed's cost (every run starts from it) and how much lower each
/// algorithm's mean ends.
pub fn suite_text(reports: &[StudyReport]) -> String {
    let mut s = String::new();
    if let Some(r) = reports.first() {
        let _ = writeln!(
            s,
            "real-terrain suite: {} runs per algorithm and case, seed {}, {} initialization, population {}, {}{}\n",
            r.runs,
            r.seed,
            r.initialization.as_str(),
            r.population,
            match r.max_evaluations {
                Some(e) => format!("{e} evaluations each"),
                None => format!("{} iterations", r.iterations),
            },
            if r.polish { ", polished" } else { "" }
        );
    }
    let _ = writeln!(
        s,
        "| case | algorithm | feasible | best | mean | median | worst | guided seed | mean vs seed |"
    );
    let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in reports {
        let seed = r.guided.map_or("–".to_string(), |g| {
            format!(
                "{:.2}{}",
                g.cost,
                if g.feasible { "" } else { " (infeasible)" }
            )
        });
        for a in &r.algorithms {
            let versus = match r.guided {
                Some(g) if g.feasible && a.feasible_runs == a.runs => {
                    format!("{:+.1} %", 100.0 * (a.mean - g.cost) / g.cost)
                }
                _ => "–".to_string(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {}/{} | {} | {} | {} | {} | {seed} | {versus} |",
                r.scenario,
                a.algorithm,
                a.feasible_runs,
                a.runs,
                short(a.best),
                short(a.mean),
                short(a.median),
                short(a.worst),
            );
        }
    }
    s
}

/// A cost in the table: two decimals, or scientific once an infeasible
/// run's offset makes it long.
fn short(v: f64) -> String {
    if v.abs() < 1e6 {
        format!("{v:.2}")
    } else {
        format!("{v:.3e}")
    }
}
