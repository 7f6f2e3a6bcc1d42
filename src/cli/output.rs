//! Text renderings for people; `--format json` prints the structs instead.

use crate::planning::{
    AlgorithmSummary, PaperReading, PathReport, PlanResult, RankSumMethod, StudyReport,
};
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
    let _ = writeln!(
        s,
        "\ncost breakdown ({}):",
        profile_text(&r.breakdown.profile, r.breakdown.paper_reading())
    );
    let total = r.breakdown.total;
    for t in &r.breakdown.terms {
        let _ = writeln!(
            s,
            "  {:<18} {:>12.4} {:<4} × {:<8} = {:>12.4}{}",
            t.name,
            t.value,
            t.unit,
            t.weight,
            t.contribution,
            percent(t.contribution, total).map_or(String::new(), |p| format!("  ({p:.1} %)"))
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

/// `paper profile; altitude rms, smoothness radians, penalty integrated`.
fn profile_text(profile: &str, reading: Option<PaperReading>) -> String {
    match reading {
        Some(r) => format!("{profile} profile; {}", r.describe()),
        None => format!("{profile} profile"),
    }
}

/// A contribution's share of the total (%), when both are positive and finite.
fn percent(contribution: f64, total: f64) -> Option<f64> {
    (contribution > 0.0 && contribution.is_finite() && total.is_finite() && total > 0.0)
        .then(|| 100.0 * contribution / total)
}

/// `reading` names how the scenario's profile was read (see `profile_text`).
pub fn study_text(r: &StudyReport, profile: &str, reading: Option<PaperReading>) -> String {
    let mut s = String::new();
    let budgets: Vec<Option<u64>> = if r.tables.is_empty() {
        vec![r.max_evaluations]
    } else {
        let mut b: Vec<Option<u64>> = r.tables.iter().map(|t| t.max_evaluations).collect();
        b.sort();
        b.dedup();
        b
    };
    let effort = |e: Option<u64>| match e {
        Some(e) => format!("{e} evaluations each"),
        None => format!("{} iterations", r.iterations),
    };
    let instances = r.rankings.first().map(|k| k.instances);
    let _ = writeln!(
        s,
        "{}{}: {} runs per algorithm, seed {}, population {}, {}\n",
        r.scenario,
        instances.map_or_else(String::new, |n| format!(" ({n} generated instances)")),
        r.runs,
        r.seed,
        r.population,
        budgets
            .iter()
            .map(|&e| effort(e))
            .collect::<Vec<_>>()
            .join(", then ")
    );
    if r.symmetries.iter().any(|s| !s.is_identity()) {
        let names: Vec<&str> = r.symmetries.iter().map(|s| s.name()).collect();
        let _ = writeln!(
            s,
            "frames (run r in frames[r % {}]): {}\n",
            names.len(),
            names.join(", ")
        );
    }
    let reference = r.reference.as_deref();
    let mut notes = TableNotes::default();
    if r.tables.is_empty() {
        s.push_str(&table_text(&r.algorithms, reference, &mut notes));
    }
    for t in &r.tables {
        let which = match (&t.instance, &t.scenario) {
            (Some(i), Some(sc)) => format!(
                "instance {i} (start {:.0}, {:.0}, {:.0} → goal {:.0}, {:.0}, {:.0}; {} obstacles), ",
                sc.start[0], sc.start[1], sc.start[2], sc.goal[0], sc.goal[1], sc.goal[2],
                sc.obstacles.len()
            ),
            _ => String::new(),
        };
        let _ = writeln!(s, "{which}{}:\n", effort(t.max_evaluations));
        s.push_str(&table_text(&t.algorithms, reference, &mut notes));
        s.push('\n');
    }
    for k in &r.rankings {
        let _ = writeln!(
            s,
            "\nover {} instances, {} (rank by mean cost on each instance):\n",
            k.instances,
            effort(k.max_evaluations)
        );
        let _ = writeln!(
            s,
            "| algorithm | mean rank | wins | win rate | feasible runs |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for st in &k.standings {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {}/{} | {:.0} % | {:.0} % |",
                st.algorithm,
                st.mean_rank,
                st.wins,
                k.instances,
                100.0 * st.win_rate,
                100.0 * st.feasible_share
            );
        }
    }
    // After a blank line, or Markdown would read the notes as table rows.
    let mut lines = Vec::new();
    if notes.collapsed {
        lines.push("collapsed: runs whose best vector has every coordinate at the same fraction of its interval (all waypoints at one point).");
    }
    if notes.exact {
        lines.push("* exact p-value (distribution of U: no ties, at most 8 runs in a sample); the others by the normal approximation.");
    }
    if r.reference.is_some() {
        lines.push("p (Holm): adjusted over the algorithms tested against the reference. A12: share of run pairs in which the algorithm ends lower (better) than the reference, ties counting half.");
    }
    if !r.rankings.is_empty() {
        lines.push("wins: instances on which the algorithm's mean cost was the lowest (ties count for each).");
    }
    if !lines.is_empty() {
        let _ = writeln!(s, "\n{}", lines.join("\n"));
    }
    s.push_str(&contributions_text(r, profile, reading));
    s
}

/// What the tables printed need explained below them.
#[derive(Default)]
struct TableNotes {
    collapsed: bool,
    exact: bool,
}

/// One table of a study: a row per algorithm.
fn table_text(
    rows: &[AlgorithmSummary],
    reference: Option<&str>,
    notes: &mut TableNotes,
) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| algorithm | best | mean | std | median | worst | feasible | collapsed | evaluations | evals to 1 % | p vs {} | p (Holm) | A12 | time (s) |",
        reference.unwrap_or("–")
    );
    let _ = writeln!(
        s,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    let dash = || "–".to_string();
    for a in rows {
        let p = a.rank_sum.map_or_else(dash, |r| {
            let exact = r.method == RankSumMethod::Exact;
            notes.exact |= exact;
            format!("{:.2e}{}", r.p_value, if exact { "*" } else { "" })
        });
        let holm = a.p_value_holm.map_or_else(dash, |p| format!("{p:.2e}"));
        let a12 = a.a12.map_or_else(dash, |v| format!("{v:.2}"));
        let time = a.mean_seconds.map_or_else(dash, |t| format!("{t:.3}"));
        // Rows stored before the diagnostic have no spreads: unknown, not 0.
        let collapsed = if a.coordinate_spreads.iter().all(Option::is_none) && a.runs > 0 {
            dash()
        } else {
            a.collapsed_runs.to_string()
        };
        notes.collapsed |= a.collapsed_runs > 0;
        let _ = writeln!(
            s,
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {}/{} | {}/{} | {:.0} | {:.0} | {p} | {holm} | {a12} | {time} |",
            a.algorithm,
            a.best,
            a.mean,
            a.std,
            a.median,
            a.worst,
            a.feasible_runs,
            a.runs,
            collapsed,
            a.runs,
            a.mean_evaluations,
            a.mean_evaluations_to_1pct
        );
    }
    s
}

/// One line per algorithm: each term's mean contribution to the final cost
/// and its share of their sum, largest first, zero terms left out.
fn contributions_text(r: &StudyReport, profile: &str, reading: Option<PaperReading>) -> String {
    let mut s = String::new();
    if r.algorithms.iter().all(|a| a.mean_contributions.is_empty()) {
        return s;
    }
    let _ = writeln!(
        s,
        "\nmean contribution to the cost per term ({}):",
        profile_text(profile, reading)
    );
    for a in &r.algorithms {
        let mut terms: Vec<(&String, f64)> = a
            .mean_contributions
            .iter()
            .map(|(name, c)| (name, *c))
            .filter(|(_, c)| *c != 0.0)
            .collect();
        terms.sort_by(|x, y| y.1.total_cmp(&x.1));
        let sum: f64 = terms.iter().map(|(_, c)| c).sum();
        let parts: Vec<String> = terms
            .iter()
            .map(|(name, c)| match percent(*c, sum) {
                Some(p) => format!("{name} {} ({p:.1} %)", short(*c)),
                None => format!("{name} {}", short(*c)),
            })
            .collect();
        let parts = if parts.is_empty() {
            "–".to_string()
        } else {
            parts.join(", ")
        };
        let _ = writeln!(s, "  {}: {parts}", a.algorithm);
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

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn row(name: &str, costs: [f64; 3]) -> serde_json::Value {
        json!({
            "algorithm": name, "runs": 3, "feasible_runs": 3,
            "best": costs[0], "mean": costs[1], "std": 1.0, "median": costs[1],
            "worst": costs[2], "mean_evaluations": 100.0,
            "mean_evaluations_to_1pct": 50.0, "mean_convergence": [],
            "final_costs": costs,
        })
    }

    #[test]
    fn study_table_has_holm_and_a12_and_marks_exact_p_values() {
        let mut r: StudyReport = serde_json::from_value(json!({
            "scenario": "s", "runs": 3, "seed": 1, "population": 10, "iterations": 5,
            "algorithms": [
                row("ref", [4.0, 5.0, 6.0]),
                row("a", [1.0, 2.0, 3.0]),
                row("b", [4.0, 5.0, 7.0]),
            ],
        }))
        .unwrap();
        r.compare_with("ref").unwrap();
        let text = study_text(&r, "paper", None);
        assert!(
            text.contains("| p vs ref | p (Holm) | A12 | time (s) |"),
            "{text}"
        );
        // Rows without spreads (stored before the diagnostic): unknown.
        assert!(text.contains("| 3/3 | –/3 | 100 | 50 |"), "{text}");
        // a: exact p = 0.1, Holm 2·0.1, A12 = 1; b ties ref, so normal.
        assert!(text.contains("| 1.00e-1* | 2.00e-1 | 1.00 | – |"), "{text}");
        let b = text.lines().find(|l| l.starts_with("| b |")).unwrap();
        assert!(!b.contains('*'), "{b}");
        assert!(text.contains("\n\n* exact p-value"), "{text}");
        assert!(text
            .lines()
            .any(|l| l.starts_with("| ref |") && l.contains("| – | – | – |")));
    }

    #[test]
    fn study_text_names_the_reading_and_each_terms_mean_share() {
        let mut with = row("nqsma", [4.0, 5.0, 6.0]);
        with["mean_contributions"] =
            json!({"length": 3.0, "turning": 1.0, "altitude_change": 1.0, "obstacles": 0.0});
        let r: StudyReport = serde_json::from_value(json!({
            "scenario": "s", "runs": 3, "seed": 1, "population": 10, "iterations": 5,
            "algorithms": [with, row("old", [4.0, 5.0, 6.0])],
        }))
        .unwrap();
        let reading = PaperReading {
            smoothness_unit: crate::planning::SmoothnessUnit::Degrees,
            ..PaperReading::default()
        };
        let text = study_text(&r, "paper", Some(reading));
        assert!(
            text.contains(
                "mean contribution to the cost per term (paper profile; altitude rms, smoothness degrees, penalty integrated):"
            ),
            "{text}"
        );
        // Largest first, zero terms left out, shares of their sum.
        assert!(
            text.contains(
                "  nqsma: length 3.00 (60.0 %), altitude_change 1.00 (20.0 %), turning 1.00 (20.0 %)\n"
            ),
            "{text}"
        );
        // A row stored before the field: nothing to show.
        assert!(text.contains("  old: –\n"), "{text}");
    }
}
