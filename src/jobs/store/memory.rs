//! The in-process store: everything in memory behind one lock, lost on
//! restart (tests and `--store memory`).

use super::collection::Collection;
use super::{
    cancel_run, Claimed, DeleteError, InsertTerrainError, JobRecipe, KeyRecord, KeyScope,
    NewTerrain, PendingWebhook, Retention, Store, StoreError, StoreResult, StudyRecipe,
    TerrainQuota, TerrainUsage,
};
use crate::jobs::fan_out::fan_out;
use crate::jobs::ids::{JobId, StudyId, TerrainId};
use crate::jobs::model::{
    stored_bytes, Job, JobStatus, Lease, Page, RunInfo, Study, TerrainRecord,
};
use crate::jobs::owner::Owner;
use crate::jobs::time::unix_ms;
use crate::terrain::Terrain;
use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

/// A terrain's record with its grid (this store is the heap).
#[derive(Clone, Debug)]
struct StoredTerrain {
    record: TerrainRecord,
    grid: Arc<Terrain>,
}

/// A job or study with what it takes to run it again.
#[derive(Clone, Debug)]
struct Entry<T, R> {
    record: T,
    recipe: R,
}

#[derive(Debug)]
struct Inner {
    jobs: Collection<JobId, Entry<Job, JobRecipe>>,
    studies: Collection<StudyId, Entry<Study, StudyRecipe>>,
    terrains: Collection<TerrainId, StoredTerrain>,
    keys: HashMap<(&'static str, String), KeyRecord>,
    /// Pending webhooks by insertion number (oldest first).
    webhooks: BTreeMap<u64, PendingWebhook>,
    /// Until when (Unix ms) a replica holds a pending webhook, by id.
    webhook_holds: HashMap<String, u64>,
    next_webhook: u64,
}

/// Everything in process memory behind one lock; lost on restart.
#[derive(Debug)]
pub struct MemoryStore {
    inner: RwLock<Inner>,
}

impl Default for MemoryStore {
    fn default() -> Self {
        MemoryStore {
            inner: RwLock::new(Inner {
                jobs: Collection::new(),
                studies: Collection::new(),
                terrains: Collection::new(),
                keys: HashMap::new(),
                webhooks: BTreeMap::new(),
                webhook_holds: HashMap::new(),
                next_webhook: 0,
            }),
        }
    }
}

impl Inner {
    /// The uploaded terrains' count and bytes (of `owner` only, if given).
    fn usage(&self, owner: Option<&Owner>) -> TerrainUsage {
        let uploaded = self
            .terrains
            .values()
            .filter(|t| !t.record.builtin && t.record.is_visible_in(owner));
        let mut usage = TerrainUsage::default();
        for t in uploaded {
            usage.count += 1;
            usage.bytes += t.record.stored_bytes();
        }
        usage
    }

    /// Fails unless `key` may be kept: its last use is the one it replaces.
    fn check_key(&self, key: &KeyRecord) -> StoreResult<()> {
        let last = self
            .keys
            .get(&(key.scope.as_str(), key.key.clone()))
            .map(|k| &k.created_at);
        if last == key.replaces.as_ref() {
            Ok(())
        } else {
            Err(StoreError::key_taken(key))
        }
    }

    /// Forgets the runs of studies that are gone.
    fn forget_orphaned_runs(&mut self) {
        let orphaned: Vec<JobId> = self
            .jobs
            .values()
            .filter(|e| {
                e.record
                    .study_run
                    .is_some_and(|r| self.studies.seq(&r.study).is_none())
            })
            .map(|e| e.record.id)
            .collect();
        for id in orphaned {
            self.jobs.remove(&id);
        }
    }

    /// Keeps `key` as the key of `resource` (checked by [`Inner::check_key`]).
    fn keep_key(&mut self, key: &KeyRecord, resource: &str) {
        let record = KeyRecord {
            resource: resource.to_string(),
            replaces: None,
            ..key.clone()
        };
        self.keys
            .insert((record.scope.as_str(), record.key.clone()), record);
    }
}

impl MemoryStore {
    // A panic while holding the lock leaves plain data behind, still usable.
    fn read(&self) -> RwLockReadGuard<'_, Inner> {
        self.inner.read().unwrap_or_else(PoisonError::into_inner)
    }

    fn write(&self) -> RwLockWriteGuard<'_, Inner> {
        self.inner.write().unwrap_or_else(PoisonError::into_inner)
    }
}

impl Store for MemoryStore {
    fn insert_job(
        &self,
        build: &mut (dyn FnMut(JobId) -> Job + Send),
        recipe: &JobRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Job> {
        let mut inner = self.write();
        if let Some(key) = key {
            inner.check_key(key)?;
        }
        let id = JobId::fresh();
        let entry = inner.jobs.insert(
            id,
            Entry {
                record: build(id),
                recipe: recipe.clone(),
            },
        );
        if let Some(key) = key {
            inner.keep_key(key, &entry.record.id.to_string());
        }
        Ok(entry.record)
    }

    fn job(&self, id: JobId) -> StoreResult<Option<Job>> {
        Ok(self.read().jobs.get(&id).map(|e| e.record.clone()))
    }

    fn job_recipe(&self, id: JobId) -> StoreResult<Option<JobRecipe>> {
        Ok(self.read().jobs.get(&id).map(|e| e.recipe.clone()))
    }

    fn remove_job(&self, id: JobId) -> StoreResult<()> {
        self.write().jobs.remove(&id);
        Ok(())
    }

    fn update_job(
        &self,
        id: JobId,
        change: &mut (dyn FnMut(&mut Job) + Send),
    ) -> StoreResult<Option<Job>> {
        Ok(self
            .write()
            .jobs
            .update(&id, &mut |e| change(&mut e.record))
            .map(|e| e.record))
    }

    fn list_jobs(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Job>> {
        let page = self.read().jobs.page(
            |e| {
                e.record.study_run.is_none()
                    && status.is_none_or(|s| e.record.run.status == s)
                    && owner.is_none_or(|o| e.record.run.owner.as_ref() == Some(o))
            },
            |e| e.record.summary(),
            cursor,
            limit,
        );
        Ok(page)
    }

    fn running_jobs(&self) -> StoreResult<Vec<Job>> {
        Ok(self
            .read()
            .jobs
            .values()
            .filter(|e| e.record.run.status == JobStatus::Running)
            .map(|e| e.record.summary())
            .collect())
    }

    fn unfinished_jobs(&self) -> StoreResult<Vec<(Job, JobRecipe)>> {
        Ok(self
            .read()
            .jobs
            .values()
            .filter(|e| !e.record.run.status.is_finished())
            .map(|e| (e.record.clone(), e.recipe.clone()))
            .collect())
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        let mut inner = self.write();
        loop {
            // The first queued job and study, and when each was made.
            let job = inner
                .jobs
                .values()
                .find(|e| e.record.run.status == JobStatus::Queued)
                .map(|e| (e.record.run.timestamps.created_at, e.record.id));
            let study = inner
                .studies
                .values()
                .find(|e| e.record.run.status == JobStatus::Queued)
                .map(|e| (e.record.run.timestamps.created_at, e.record.id));
            match (job, study) {
                (j, Some((created_at, id))) if j.is_none_or(|j| created_at < j.0) => {
                    let mut runs = Vec::new();
                    let started = inner.studies.update(&id, &mut |e| {
                        runs = fan_out(&mut e.record, &e.recipe);
                    });
                    let recipe = JobRecipe {
                        scenario: started.map(|e| e.recipe.scenario).ok_or_else(|| {
                            StoreError::permanent("a queued study vanished while it was claimed")
                        })?,
                    };
                    for job in runs {
                        inner.jobs.insert(
                            job.id,
                            Entry {
                                record: job,
                                recipe: recipe.clone(),
                            },
                        );
                    }
                }
                (Some((_, id)), _) => {
                    let entry = inner.jobs.update(&id, &mut |e| {
                        e.record.run.claim(lease);
                    });
                    return Ok(entry.map(|e| Claimed {
                        job: e.record,
                        recipe: e.recipe,
                    }));
                }
                (None, _) => return Ok(None),
            }
        }
    }

    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize> {
        let inner = self.read();
        let queued = |run: &RunInfo| {
            run.status == JobStatus::Queued && owner.is_none_or(|o| run.owner.as_ref() == Some(o))
        };
        Ok(inner
            .jobs
            .values()
            .filter(|e| e.record.study_run.is_none() && queued(&e.record.run))
            .count()
            + inner
                .studies
                .values()
                .filter(|e| queued(&e.record.run))
                .count())
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        Ok(self
            .read()
            .jobs
            .values()
            .filter(|e| e.record.study_run.is_some() && e.record.run.status == JobStatus::Queued)
            .count())
    }

    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>> {
        let mut inner = self.write();
        let ids: Vec<JobId> = inner
            .jobs
            .values()
            .filter(|e| e.record.study_run.is_some_and(|r| r.study == study))
            .map(|e| e.record.id)
            .collect();
        let mut running = Vec::new();
        for id in ids {
            let changed = inner.jobs.update(&id, &mut |e| {
                cancel_run(&mut e.record);
            });
            if changed.is_some_and(|e| e.record.run.status == JobStatus::Running) {
                running.push(id);
            }
        }
        Ok(running)
    }

    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>> {
        let inner = self.read();
        let mut runs: Vec<Job> = inner
            .jobs
            .values()
            .filter(|e| e.record.study_run.is_some_and(|r| r.study == study))
            .map(|e| {
                if results {
                    e.record.clone()
                } else {
                    e.record.summary()
                }
            })
            .collect();
        runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
        Ok(runs)
    }

    fn insert_study(
        &self,
        build: &mut (dyn FnMut(StudyId) -> Study + Send),
        recipe: &StudyRecipe,
        key: Option<&KeyRecord>,
    ) -> StoreResult<Study> {
        let mut inner = self.write();
        if let Some(key) = key {
            inner.check_key(key)?;
        }
        let id = StudyId::fresh();
        let entry = inner.studies.insert(
            id,
            Entry {
                record: build(id),
                recipe: recipe.clone(),
            },
        );
        if let Some(key) = key {
            inner.keep_key(key, &entry.record.id.to_string());
        }
        Ok(entry.record)
    }

    fn study(&self, id: StudyId) -> StoreResult<Option<Study>> {
        Ok(self.read().studies.get(&id).map(|e| e.record.clone()))
    }

    fn list_studies(
        &self,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Study>> {
        let page = self.read().studies.page(
            |e| {
                status.is_none_or(|s| e.record.run.status == s)
                    && owner.is_none_or(|o| e.record.run.owner.as_ref() == Some(o))
            },
            |e| e.record.summary(),
            cursor,
            limit,
        );
        Ok(page)
    }

    fn remove_study(&self, id: StudyId) -> StoreResult<()> {
        let mut inner = self.write();
        inner.studies.remove(&id);
        inner.forget_orphaned_runs();
        Ok(())
    }

    fn update_study(
        &self,
        id: StudyId,
        change: &mut (dyn FnMut(&mut Study) + Send),
    ) -> StoreResult<Option<Study>> {
        Ok(self
            .write()
            .studies
            .update(&id, &mut |e| change(&mut e.record))
            .map(|e| e.record))
    }

    fn unfinished_studies(&self) -> StoreResult<Vec<(Study, StudyRecipe)>> {
        Ok(self
            .read()
            .studies
            .values()
            .filter(|e| !e.record.run.status.is_finished())
            .map(|e| (e.record.clone(), e.recipe.clone()))
            .collect())
    }

    fn study_recipe(&self, id: StudyId) -> StoreResult<Option<StudyRecipe>> {
        Ok(self.read().studies.get(&id).map(|e| e.recipe.clone()))
    }

    fn insert_terrain(
        &self,
        new: &NewTerrain,
        quota: &TerrainQuota,
    ) -> Result<TerrainRecord, InsertTerrainError> {
        let mut inner = self.write();
        let info = new.grid.info();
        let owned = new.owner.as_ref().map(|o| inner.usage(Some(o)));
        if let Some(full) = quota.refuses(inner.usage(None), owned, stored_bytes(&info)) {
            return Err(full);
        }
        let id = TerrainId::fresh();
        let stored = inner.terrains.insert(
            id.clone(),
            StoredTerrain {
                record: TerrainRecord {
                    id,
                    builtin: false,
                    created_at: new.created_at,
                    info,
                    geo: new.geo.clone(),
                    owner: new.owner.clone(),
                },
                grid: Arc::clone(&new.grid),
            },
        );
        Ok(stored.record)
    }

    fn put_builtin_terrain(&self, record: &TerrainRecord, grid: Arc<Terrain>) -> StoreResult<()> {
        let mut inner = self.write();
        let stored = StoredTerrain {
            record: record.clone(),
            grid,
        };
        match inner.terrains.seq(&record.id) {
            Some(seq) => inner.terrains.put(seq, record.id.clone(), stored),
            None => {
                inner.terrains.insert(record.id.clone(), stored);
            }
        }
        Ok(())
    }

    fn terrain(&self, id: &TerrainId) -> StoreResult<Option<TerrainRecord>> {
        let inner = self.read();
        Ok(inner.terrains.get(id).map(|t| t.record.clone()))
    }

    fn terrain_grid(&self, id: &TerrainId) -> StoreResult<Option<Arc<Terrain>>> {
        let inner = self.read();
        Ok(inner.terrains.get(id).map(|t| Arc::clone(&t.grid)))
    }

    fn list_terrains(
        &self,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<TerrainRecord>> {
        Ok(self.read().terrains.page(
            |t| t.record.is_visible_in(owner),
            |t| t.record.clone(),
            cursor,
            limit,
        ))
    }

    fn terrain_usage(&self, owner: Option<&Owner>) -> StoreResult<TerrainUsage> {
        Ok(self.read().usage(owner))
    }

    fn delete_terrain(&self, id: &TerrainId) -> Result<(), DeleteError> {
        let mut inner = self.write();
        match inner.terrains.get(id) {
            None => return Err(DeleteError::NotFound),
            Some(t) if t.record.builtin => return Err(DeleteError::Builtin),
            Some(_) => {}
        }
        let uses = |run: &RunInfo| run.terrain == *id && !run.status.is_finished();
        let job_user = inner
            .jobs
            .values()
            .find(|e| e.record.study_run.is_none() && uses(&e.record.run))
            .map(|e| e.record.id.to_string());
        let study_user = inner
            .studies
            .values()
            .find(|e| uses(&e.record.run))
            .map(|e| e.record.id.to_string());
        if let Some(user) = job_user.or(study_user) {
            return Err(DeleteError::InUse(user));
        }
        inner.terrains.remove(id);
        Ok(())
    }

    fn idempotency_key(&self, scope: KeyScope, key: &str) -> StoreResult<Option<KeyRecord>> {
        Ok(self
            .read()
            .keys
            .get(&(scope.as_str(), key.to_string()))
            .cloned())
    }

    fn set_idempotency_key(&self, record: &KeyRecord) -> StoreResult<()> {
        let mut inner = self.write();
        inner.check_key(record)?;
        inner.keep_key(record, &record.resource);
        Ok(())
    }

    fn prune(&self, retention: &Retention) -> StoreResult<usize> {
        let mut inner = self.write();
        let before = retention.finished_before;
        // A study's runs go with their study, not by themselves.
        let mut forgotten = inner.jobs.prune(
            |e| {
                e.record
                    .study_run
                    .is_none()
                    .then(|| e.record.run.ended_at())?
            },
            retention.keep,
            before,
        );
        forgotten += inner
            .studies
            .prune(|e| e.record.run.ended_at(), retention.keep, before);
        inner.forget_orphaned_runs();
        let Inner {
            jobs,
            studies,
            keys,
            ..
        } = &mut *inner;
        keys.retain(|_, k| {
            let current = retention
                .keys_before
                .is_none_or(|before| k.created_at >= before);
            let exists = match k.scope {
                KeyScope::Jobs => k
                    .resource
                    .parse::<JobId>()
                    .is_ok_and(|id| jobs.seq(&id).is_some()),
                KeyScope::Studies => k
                    .resource
                    .parse::<StudyId>()
                    .is_ok_and(|id| studies.seq(&id).is_some()),
            };
            current && exists
        });
        Ok(forgotten)
    }

    fn insert_webhook(&self, webhook: &PendingWebhook) -> StoreResult<()> {
        let mut inner = self.write();
        if inner.webhooks.values().any(|w| w.id == webhook.id) {
            return Ok(());
        }
        let n = inner.next_webhook;
        inner.next_webhook += 1;
        inner.webhooks.insert(n, webhook.clone());
        Ok(())
    }

    fn remove_webhook(&self, id: &str) -> StoreResult<()> {
        let mut inner = self.write();
        inner.webhooks.retain(|_, w| w.id != id);
        inner.webhook_holds.remove(id);
        Ok(())
    }

    fn claim_webhooks(&self, lease: &Lease, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        let now = unix_ms();
        let mut inner = self.write();
        let Inner {
            webhooks,
            webhook_holds,
            ..
        } = &mut *inner;
        let free = webhooks
            .values()
            .filter(|w| webhook_holds.get(&w.id).is_none_or(|&until| until < now))
            .take(limit)
            .cloned()
            .collect::<Vec<_>>();
        for w in &free {
            webhook_holds.insert(w.id.clone(), lease.expires_at_ms);
        }
        Ok(free)
    }

    fn pending_webhooks(&self, limit: usize) -> StoreResult<Vec<PendingWebhook>> {
        Ok(self.read().webhooks.values().take(limit).cloned().collect())
    }

    fn pending_webhook_count(&self) -> StoreResult<usize> {
        Ok(self.read().webhooks.len())
    }

    fn is_ready(&self) -> bool {
        let _inner = self.read();
        true
    }
}
