//! `--plot DIR`: the same pictures the HTTP API draws, written as files.

use crate::planning::{PlanResult, Scenario, StudyReport};
use crate::plot::{self, Curve};
use std::error::Error;
use std::path::{Path, PathBuf};

/// File names `plan --plot` writes.
pub const PLAN_FILES: [&str; 3] = ["map.svg", "profile.svg", "convergence.svg"];
/// File name `study --plot` writes.
pub const STUDY_FILE: &str = "study-convergence.svg";

fn write(dir: &Path, name: &str, svg: &str) -> Result<PathBuf, Box<dyn Error>> {
    let path = dir.join(name);
    std::fs::write(&path, svg).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    Ok(path)
}

fn create(dir: &Path) -> Result<(), Box<dyn Error>> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()).into())
}

/// Map, profile and convergence of one plan into `dir` (created if needed).
pub fn write_plan_pictures(
    dir: &Path,
    scenario_name: &str,
    scenario: &Scenario,
    result: &PlanResult,
) -> Result<Vec<PathBuf>, Box<dyn Error>> {
    create(dir)?;
    let what = format!(
        "{scenario_name}, {}, seed {}",
        result.algorithm.name(),
        result.seed
    );
    let map = plot::map_svg(scenario, Some(&result.path), &format!("Map — {what}"))?;
    let profile = plot::profile_svg(scenario, &result.path, &format!("Profile — {what}"))?;
    let curve = Curve::of_plan(result);
    let convergence =
        plot::convergence_svg(&[curve], &format!("Convergence — {what}"), "iteration")?;
    Ok(vec![
        write(dir, PLAN_FILES[0], &map)?,
        write(dir, PLAN_FILES[1], &profile)?,
        write(dir, PLAN_FILES[2], &convergence)?,
    ])
}

/// The mean convergence curves of a study into `dir`.
pub fn write_study_pictures(
    dir: &Path,
    report: &StudyReport,
) -> Result<Vec<PathBuf>, Box<dyn Error>> {
    create(dir)?;
    let title = format!(
        "Mean convergence — {}, {} runs, seed {}",
        report.scenario, report.runs, report.seed
    );
    let svg = plot::convergence::study_svg(report, &title)?;
    Ok(vec![write(dir, STUDY_FILE, &svg)?])
}

/// Tells (on stderr, so stdout stays the result) which files were written.
pub fn announce(paths: &[PathBuf]) {
    for p in paths {
        eprintln!("wrote {}", p.display());
    }
}
