//! Studies fan out: every run of a study (algorithm × seed) is a job of
//! its own, which any replica may claim, and the study ends when its last
//! run does, with the table one machine would have made.
//!
//! A store's claim fans a queued study out (the study starts and its runs
//! are queued in one transaction); the runner runs those jobs like any
//! other and, as each ends, settles the study from its runs
//! ([`study_outcome`], then [`study_report`] once all have succeeded).
//! Everything here is a pure function of the records, so every replica
//! settling a study comes to the same end.

use super::ids::JobId;
use super::model::{Job, JobStatus, RunInfo, Study, StudyRun, Timestamps};
use super::store::StudyRecipe;
use crate::optim::Budget;
use crate::planning::{run_seed, task_budget, StudyReport, StudySpec, StudyTask, GUIDED_SHARE};
use std::collections::HashMap;

/// Starts a queued study (queued → running, counted as an attempt, with
/// no lease: its runs hold their own) and gives the jobs of its runs, in
/// [`StudySpec::tasks`] order (instance, budget, algorithm, run), queued;
/// empty unless it was queued. The runs keep the study's creation time
/// (they are as old as the request that made them), and stores claim them
/// in the study's turn. A run's recipe is `recipe.run_recipe(instance)`.
pub fn fan_out(study: &mut Study, recipe: &StudyRecipe) -> Vec<Job> {
    if !study.run.start() {
        return Vec::new();
    }
    let spec = study_spec(study, recipe);
    let created_at = study.run.timestamps.created_at;
    spec.tasks()
        .into_iter()
        .map(|task| {
            let run_info = RunInfo {
                label: None,
                status: JobStatus::Queued,
                seed: run_seed(study.run.seed, task.run),
                iterations: task_budget(&spec.budget, task.max_evaluations).iterations,
                attempts: 0,
                // The study reports its end, not each run.
                callback_url: None,
                lease: None,
                timestamps: Timestamps {
                    created_at,
                    started_at: None,
                    finished_at: None,
                },
                ..study.run.clone()
            };
            Job {
                study_run: Some(StudyRun {
                    study: study.id,
                    instance: task.instance,
                    algorithm: task.algorithm,
                    run: task.run,
                    max_evaluations: task.max_evaluations,
                    symmetry: spec.run_symmetry(task.run),
                }),
                ..Job::new(
                    JobId::fresh(),
                    run_info,
                    recipe.algorithms[task.algorithm].clone(),
                )
            }
        })
        .collect()
}

/// The study as the planning core describes it: what `run_study` would
/// run on one machine.
fn study_spec(study: &Study, recipe: &StudyRecipe) -> StudySpec {
    let mut budget = Budget::new(study.run.population, study.run.iterations);
    budget.max_evaluations = recipe.evaluations;
    StudySpec {
        algorithms: recipe.algorithms.clone(),
        runs: study.runs,
        seed: study.run.seed,
        budget,
        initialization: study.run.initialization,
        guided_share: GUIDED_SHARE,
        polish: study.run.polish,
        symmetries: recipe.symmetries.clone(),
        budgets: recipe.budgets.clone(),
        instances: recipe.instances.clone(),
    }
}

/// Where a study stands, by its runs.
#[derive(Clone, Debug, PartialEq)]
pub enum StudyOutcome {
    /// Runs are still queued or running.
    Running,
    /// Every run succeeded: the table can be made.
    Succeeded,
    /// A run failed (the study fails with its error), or was cancelled.
    Ended {
        status: JobStatus,
        error: Option<String>,
    },
}

/// Where a study stands given its runs' jobs (without results). A failed
/// run fails the study at once; a cancelled one ends it cancelled once no
/// run is left running.
pub fn study_outcome(study: &Study, runs: &[Job]) -> StudyOutcome {
    if let Some(failed) = runs.iter().find(|j| j.run.status == JobStatus::Failed) {
        let name = |j: &Job| j.algorithm.name().to_string();
        let which = failed.study_run.map_or_else(String::new, |r| {
            let mut which = format!("run {} of {}", r.run, name(failed));
            if r.instance > 0 {
                which += &format!(" on instance {}", r.instance);
            }
            which
        });
        return StudyOutcome::Ended {
            status: JobStatus::Failed,
            error: Some(format!(
                "{which} failed: {}",
                failed.error.as_deref().unwrap_or("no reason given")
            )),
        };
    }
    if runs.iter().any(|j| !j.run.status.is_finished()) {
        StudyOutcome::Running
    } else if runs.iter().all(|j| j.run.status == JobStatus::Succeeded) && !study.cancel_requested {
        StudyOutcome::Succeeded
    } else {
        StudyOutcome::Ended {
            status: JobStatus::Cancelled,
            error: None,
        }
    }
}

/// The table of a study whose runs all succeeded (`runs` with their
/// results): what `run_study` makes on one machine, bit for bit (timings
/// aside).
pub fn study_report(
    study: &Study,
    recipe: &StudyRecipe,
    runs: &[Job],
) -> Result<StudyReport, String> {
    let spec = study_spec(study, recipe);
    let tasks = spec.tasks();
    let places: HashMap<StudyTask, usize> =
        tasks.iter().enumerate().map(|(i, t)| (*t, i)).collect();
    let mut ordered: Vec<(usize, &Job)> = Vec::with_capacity(runs.len());
    for job in runs {
        let Some(run) = job.study_run else {
            return Err(format!("job {} is not a study's run", job.id));
        };
        let task = StudyTask {
            instance: run.instance,
            max_evaluations: run.max_evaluations,
            algorithm: run.algorithm,
            run: run.run,
        };
        let place = *places
            .get(&task)
            .ok_or_else(|| format!("run job {} is not one of the study's runs", job.id))?;
        ordered.push((place, job));
    }
    ordered.sort_by_key(|(place, _)| *place);
    if let Some(w) = ordered.windows(2).find(|w| w[0].0 == w[1].0) {
        return Err(format!(
            "run jobs {} and {} are the same run",
            w[0].1.id, w[1].1.id
        ));
    }
    if ordered.len() != tasks.len() {
        return Err(format!(
            "the study has {} of its {} runs",
            ordered.len(),
            tasks.len()
        ));
    }
    let results = ordered
        .iter()
        .map(|(_, j)| {
            j.result
                .clone()
                .ok_or_else(|| format!("run job {} has no result", j.id))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut report = spec.report(&study.run.scenario, &results);
    report.compare_with(&recipe.reference)?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::ids::{StudyId, TerrainId};
    use crate::jobs::model::StudyProgress;
    use crate::optim::{AlgorithmSpec, NoObserver};
    use crate::planning::{
        plan, preset, run_study, Initialization, PlanResult, Planner, Scenario, Symmetry,
    };
    use std::sync::Arc;

    fn recipe() -> StudyRecipe {
        StudyRecipe {
            scenario: preset("paper-s1").expect("preset").scenario,
            algorithms: vec![
                AlgorithmSpec::default(),
                AlgorithmSpec::from_name("gwo").expect("gwo"),
            ],
            evaluations: Some(300),
            reference: "gwo".into(),
            symmetries: Symmetry::identity_only(),
            budgets: Vec::new(),
            instances: Vec::new(),
        }
    }

    fn queued_study(runs: usize) -> Study {
        Study {
            id: StudyId::fresh(),
            run: RunInfo {
                population: 10,
                // As a study with an evaluation budget is queued.
                iterations: 300,
                seed: 7,
                initialization: Initialization::Guided,
                ..RunInfo::queued(None, "paper-s1".into(), TerrainId::builtin("paper"))
            },
            algorithms: vec!["nqsma".into(), "gwo".into()],
            runs,
            progress: StudyProgress {
                completed_runs: 0,
                total_runs: 2 * runs,
            },
            cancel_requested: false,
            error: None,
            result: None,
        }
    }

    /// Fans a study of `recipe` out, plans each run on a planner of its
    /// own (in its frame, as the runner does), and checks that its table
    /// is the one `run_study` makes on one machine.
    fn runs_planned_apart_make_the_one_machine_table(recipe: &StudyRecipe, runs: usize) {
        let terrain = Arc::new(crate::terrain::builtin("paper").expect("paper"));
        let scenario =
            Arc::new(Scenario::new(recipe.scenario.clone(), terrain.clone()).expect("scenario"));
        let mut study = queued_study(runs);
        let mut jobs = fan_out(&mut study, recipe);
        let tables = recipe.instances.len().max(1) * recipe.budgets.len().max(1);
        assert_eq!(jobs.len(), 2 * runs * tables);
        assert_eq!(study.run.status, JobStatus::Running);
        assert!(
            fan_out(&mut study, recipe).is_empty(),
            "a study fans out once"
        );
        assert_eq!(study_outcome(&study, &jobs), StudyOutcome::Running);
        // Each run on a planner of its own, as on any replica, in another
        // order, its result read back from JSON as a store gives it.
        for job in jobs.iter_mut().rev() {
            // On its instance, as the store's recipe of the run gives it.
            let instance = job.study_run.expect("a run").instance;
            let spec = recipe.run_recipe(instance).scenario;
            let on = Arc::new(Scenario::new(spec, terrain.clone()).expect("instance"));
            let image = job.frame().image(on).expect("image");
            let planner = Planner::new(image).expect("planner");
            let budget = Budget::new(job.run.population, job.run.iterations);
            let result = plan(&planner, &job.plan_settings(budget), &mut NoObserver).expect("plan");
            let text = serde_json::to_string(&result).expect("json");
            job.result = Some(serde_json::from_str::<PlanResult>(&text).expect("read back"));
            job.run.finish(JobStatus::Succeeded);
        }
        assert_eq!(study_outcome(&study, &jobs), StudyOutcome::Succeeded);
        let mut fanned = study_report(&study, recipe, &jobs).expect("table");

        let spec = StudySpec {
            algorithms: recipe.algorithms.clone(),
            runs,
            seed: 7,
            budget: Budget::new(10, 300).with_max_evaluations(300),
            initialization: Initialization::Guided,
            guided_share: GUIDED_SHARE,
            polish: false,
            symmetries: recipe.symmetries.clone(),
            budgets: recipe.budgets.clone(),
            instances: recipe.instances.clone(),
        };
        let planner = Planner::new(scenario).expect("planner");
        let mut whole = run_study(&planner, "paper-s1", &spec).expect("study");
        whole.compare_with("gwo").expect("reference");
        for report in [&mut fanned, &mut whole] {
            report.drop_timings();
        }
        assert_eq!(fanned, whole);
        assert_eq!(fanned.tables.len(), if tables > 1 { tables } else { 0 });
        assert_eq!(fanned.symmetries, recipe.symmetries);
        assert!(fanned.algorithms[0].rank_sum.is_some());
        assert_eq!(fanned.algorithms[0].final_costs.len(), runs);
    }

    #[test]
    fn runs_planned_apart_make_the_table_one_machine_makes() {
        runs_planned_apart_make_the_one_machine_table(&recipe(), 3);
    }

    #[test]
    fn runs_at_two_budgets_on_generated_instances_planned_apart_make_the_one_machine_table() {
        let base = recipe();
        let terrain = Arc::new(crate::terrain::builtin("paper").expect("paper"));
        let scenario = Scenario::new(base.scenario.clone(), terrain).expect("scenario");
        let instances = crate::planning::generate_instances(
            &scenario,
            &crate::planning::InstancesSpec { count: 2, seed: 4 },
        )
        .expect("instances");
        let recipe = StudyRecipe {
            evaluations: None,
            budgets: vec![150, 300],
            instances,
            ..base
        };
        let mut study = queued_study(2);
        let jobs = fan_out(&mut study, &recipe);
        // (instance, budget, algorithm, run) order, each run capped at its budget.
        let order: Vec<(usize, Option<u64>, usize, usize, usize)> = jobs
            .iter()
            .map(|j| {
                let r = j.study_run.expect("a run");
                (
                    r.instance,
                    r.max_evaluations,
                    r.algorithm,
                    r.run,
                    j.run.iterations,
                )
            })
            .collect();
        assert_eq!(
            order[..5],
            [
                (0, Some(150), 0, 0, 150),
                (0, Some(150), 0, 1, 150),
                (0, Some(150), 1, 0, 150),
                (0, Some(150), 1, 1, 150),
                (0, Some(300), 0, 0, 300),
            ]
        );
        assert_eq!(order[15], (1, Some(300), 1, 1, 300));
        runs_planned_apart_make_the_one_machine_table(&recipe, 2);
    }

    #[test]
    fn runs_in_all_eight_frames_planned_apart_make_the_one_machine_table() {
        let recipe = StudyRecipe {
            symmetries: Symmetry::ALL.to_vec(),
            ..recipe()
        };
        let mut study = queued_study(9);
        let frames: Vec<Symmetry> = fan_out(&mut study, &recipe)
            .iter()
            .map(|j| j.frame())
            .collect();
        // Run r of each algorithm in frame r mod 8: the ninth back in the first.
        let mut want = Symmetry::ALL.to_vec();
        want.push(Symmetry::Identity);
        assert_eq!(frames, [want.clone(), want].concat());
        runs_planned_apart_make_the_one_machine_table(&recipe, 9);
    }

    #[test]
    fn study_runs_and_recipes_from_before_frames_read_as_the_identity() {
        let mut study = queued_study(2);
        let jobs = fan_out(&mut study, &recipe());
        let mut job = serde_json::to_value(&jobs[1]).expect("json");
        assert!(
            job["study_run"].get("symmetry").is_none(),
            "identity is left out"
        );
        job["study_run"]["symmetry"] = "mirror_x".into();
        let read: Job = serde_json::from_value(job).expect("read");
        assert_eq!(read.frame(), Symmetry::MirrorX);
        let mut old = serde_json::to_value(recipe()).expect("json");
        old.as_object_mut().expect("recipe").remove("symmetries");
        let old: StudyRecipe = serde_json::from_value(old).expect("read");
        assert_eq!(old.symmetries, [Symmetry::Identity]);
    }

    #[test]
    fn a_failed_run_fails_the_study_and_a_cancelled_one_cancels_it() {
        let recipe = recipe();
        let mut study = queued_study(2);
        let mut runs = fan_out(&mut study, &recipe);
        runs[0].run.finish(JobStatus::Succeeded);
        runs[3].run.finish(JobStatus::Cancelled);
        assert_eq!(study_outcome(&study, &runs), StudyOutcome::Running);
        runs[1].run.finish(JobStatus::Succeeded);
        runs[2].run.finish(JobStatus::Succeeded);
        let cancelled = StudyOutcome::Ended {
            status: JobStatus::Cancelled,
            error: None,
        };
        assert_eq!(study_outcome(&study, &runs), cancelled);
        runs[3].run.status = JobStatus::Running;
        study.cancel_requested = true;
        assert_eq!(study_outcome(&study, &runs), StudyOutcome::Running);
        runs[3].run.finish(JobStatus::Succeeded);
        assert_eq!(
            study_outcome(&study, &runs),
            cancelled,
            "a cancelled study reports no table, even if its runs all ended"
        );
        // A failure ends it at once, whatever still runs.
        runs[3].run.status = JobStatus::Running;
        runs[2].run.finish(JobStatus::Failed);
        runs[2].error = Some("the terrain is gone".into());
        assert_eq!(
            study_outcome(&study, &runs),
            StudyOutcome::Ended {
                status: JobStatus::Failed,
                error: Some("run 0 of gwo failed: the terrain is gone".into()),
            }
        );
        // A table needs every run's result, each once.
        let missing = study_report(&study, &recipe, &runs[..3]);
        assert!(missing.is_err(), "{missing:?}");
        let mut twice = runs.clone();
        twice[1] = Job {
            id: JobId::fresh(),
            ..runs[0].clone()
        };
        let twice = study_report(&study, &recipe, &twice).unwrap_err();
        assert!(twice.ends_with("are the same run"), "{twice}");
    }
}
