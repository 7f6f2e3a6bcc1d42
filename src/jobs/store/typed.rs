//! Typed access to a store's runs: a job's id reads a [`Job`], a study's a
//! [`Study`]. Written once over [`Store`]'s run methods, for every store.

use super::{JobRecipe, KeyRecord, Recipe, Store, StoreError, StoreResult, StudyRecipe};
use crate::jobs::ids::{JobId, StudyId};
use crate::jobs::model::{Job, JobStatus, Page, Study};
use crate::jobs::owner::Owner;
use crate::jobs::run::{Run, RunKind};

/// A run the store gave back as another kind than its id's: a record it
/// cannot read as what it should be.
fn wrong_kind(id: impl std::fmt::Display) -> StoreError {
    StoreError::permanent(format!("the store holds {id} as another kind of run"))
}

/// Jobs and studies by their own types; see [`Store`] for what each does.
pub trait TypedRuns {
    /// Stores a new job built from its new id ([`Store::insert_run`]).
    fn insert_job(
        &self,
        build: &mut (dyn FnMut(JobId) -> Job + Send),
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job>;
    fn insert_study(
        &self,
        build: &mut (dyn FnMut(StudyId) -> Study + Send),
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study>;
    fn job(&self, id: JobId) -> StoreResult<Option<Job>>;
    fn study(&self, id: StudyId) -> StoreResult<Option<Study>>;
    fn update_job(
        &self,
        id: JobId,
        change: &mut (dyn FnMut(&mut Job) + Send),
    ) -> StoreResult<Option<Job>>;
    fn update_study(
        &self,
        id: StudyId,
        change: &mut (dyn FnMut(&mut Study) + Send),
    ) -> StoreResult<Option<Study>>;
    /// Plan jobs newest first (a study's runs are left out).
    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>>;
    fn list_studies(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>>;
    fn job_recipe(&self, id: JobId) -> StoreResult<Option<JobRecipe>>;
    fn study_recipe(&self, id: StudyId) -> StoreResult<Option<StudyRecipe>>;
}

impl<S: Store + ?Sized> TypedRuns for S {
    fn insert_job(
        &self,
        build: &mut (dyn FnMut(JobId) -> Job + Send),
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job> {
        let job = build(JobId::fresh());
        self.insert_run(&Run::Job(job.clone()), &Recipe::Job(recipe.clone()), key)?;
        Ok(job)
    }

    fn insert_study(
        &self,
        build: &mut (dyn FnMut(StudyId) -> Study + Send),
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study> {
        let study = build(StudyId::fresh());
        self.insert_run(
            &Run::Study(study.clone()),
            &Recipe::Study(recipe.clone()),
            key,
        )?;
        Ok(study)
    }

    fn job(&self, id: JobId) -> StoreResult<Option<Job>> {
        self.run(id.into())?
            .map(|run| run.into_job().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }

    fn study(&self, id: StudyId) -> StoreResult<Option<Study>> {
        self.run(id.into())?
            .map(|run| run.into_study().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }

    fn update_job(
        &self,
        id: JobId,
        change: &mut (dyn FnMut(&mut Job) + Send),
    ) -> StoreResult<Option<Job>> {
        let changed = self.update_run(id.into(), &mut |run| {
            if let Run::Job(job) = run {
                change(job);
            }
        })?;
        changed
            .map(|run| run.into_job().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }

    fn update_study(
        &self,
        id: StudyId,
        change: &mut (dyn FnMut(&mut Study) + Send),
    ) -> StoreResult<Option<Study>> {
        let changed = self.update_run(id.into(), &mut |run| {
            if let Run::Study(study) = run {
                change(study);
            }
        })?;
        changed
            .map(|run| run.into_study().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }

    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>> {
        let page = self.list_runs(RunKind::Plan, status, owner, cursor, limit)?;
        typed_page(page, Run::into_job)
    }

    fn list_studies(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>> {
        let page = self.list_runs(RunKind::Study, status, owner, cursor, limit)?;
        typed_page(page, Run::into_study)
    }

    fn job_recipe(&self, id: JobId) -> StoreResult<Option<JobRecipe>> {
        self.recipe(id.into())?
            .map(|r| r.into_job().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }

    fn study_recipe(&self, id: StudyId) -> StoreResult<Option<StudyRecipe>> {
        self.recipe(id.into())?
            .map(|r| r.into_study().ok_or_else(|| wrong_kind(id)))
            .transpose()
    }
}

/// A page of runs as their kind's type.
fn typed_page<T>(page: Page<Run>, as_kind: fn(Run) -> Option<T>) -> StoreResult<Page<T>> {
    let items = page
        .items
        .into_iter()
        .map(|run| {
            let id = run.id();
            as_kind(run).ok_or_else(|| wrong_kind(id))
        })
        .collect::<StoreResult<_>>()?;
    Ok(Page {
        items,
        next_cursor: page.next_cursor,
    })
}
