//! The in-process store: everything in memory behind one lock, lost on
//! restart (tests and `--store memory`).

use super::collection::Collection;
use super::{
    cancel_run, check_same_run, Claimed, DeleteError, InsertTerrainError, KeyRecord, KeyScope,
    NewTerrain, PendingWebhook, Recipe, Retention, Store, StoreError, StoreResult, TerrainQuota,
    TerrainUsage,
};
use crate::jobs::fan_out::fan_out;
use crate::jobs::ids::{JobId, StudyId, TerrainId};
use crate::jobs::model::{stored_bytes, Job, JobStatus, Lease, Page, TerrainRecord};
use crate::jobs::owner::Owner;
use crate::jobs::run::{Run, RunId, RunKind};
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

/// A run with what it takes to run it again.
#[derive(Clone, Debug)]
struct Entry {
    record: Run,
    recipe: Recipe,
}

#[derive(Debug)]
struct Inner {
    /// Jobs, studies and the runs of studies, in the order they were stored.
    runs: Collection<RunId, Entry>,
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
                runs: Collection::new(),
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

    /// The queued run to claim first: the oldest of the first turn (a
    /// study's runs take their study's turn: they are as old as the
    /// request that made them).
    fn first_queued(&self) -> Option<RunId> {
        self.runs
            .values()
            .filter(|e| e.record.info().status == JobStatus::Queued)
            .filter_map(|e| {
                let id = e.record.id();
                let seq = self.runs.seq(&id)?;
                let turn = e.record.study().and_then(|s| self.runs.seq(&s.into()));
                Some(((turn.unwrap_or(seq), seq), id))
            })
            .min_by_key(|(order, _)| *order)
            .map(|(_, id)| id)
    }

    /// Forgets the runs of studies that are gone.
    fn forget_orphaned_runs(&mut self) {
        let orphaned: Vec<RunId> = self
            .runs
            .values()
            .filter(|e| {
                e.record
                    .study()
                    .is_some_and(|study| self.runs.seq(&study.into()).is_none())
            })
            .map(|e| e.record.id())
            .collect();
        for id in orphaned {
            self.runs.remove(&id);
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
    fn insert_run(&self, run: &Run, recipe: &Recipe, key: Option<&KeyRecord>) -> StoreResult<()> {
        recipe.check_fits(run)?;
        let mut inner = self.write();
        if let Some(key) = key {
            inner.check_key(key)?;
        }
        inner.runs.insert(
            run.id(),
            Entry {
                record: run.clone(),
                recipe: recipe.clone(),
            },
        );
        if let Some(key) = key {
            inner.keep_key(key, &run.id().to_string());
        }
        Ok(())
    }

    fn run(&self, id: RunId) -> StoreResult<Option<Run>> {
        Ok(self.read().runs.get(&id).map(|e| e.record.clone()))
    }

    fn recipe(&self, id: RunId) -> StoreResult<Option<Recipe>> {
        Ok(self.read().runs.get(&id).map(|e| e.recipe.clone()))
    }

    fn update_run(
        &self,
        id: RunId,
        change: &mut (dyn FnMut(&mut Run) + Send),
    ) -> StoreResult<Option<Run>> {
        let mut inner = self.write();
        let Some(entry) = inner.runs.get(&id) else {
            return Ok(None);
        };
        let mut changed = entry.record.clone();
        change(&mut changed);
        check_same_run(&entry.record, &changed)?;
        inner.runs.update(&id, &mut |e| e.record = changed.clone());
        Ok(Some(changed))
    }

    fn remove_run(&self, id: RunId) -> StoreResult<()> {
        let mut inner = self.write();
        inner.runs.remove(&id);
        inner.forget_orphaned_runs();
        Ok(())
    }

    fn list_runs(
        &self,
        kind: RunKind,
        status: Option<JobStatus>,
        owner: Option<&Owner>,
        cursor: Option<u64>,
        limit: usize,
    ) -> StoreResult<Page<Run>> {
        let page = self.read().runs.page(
            |e| {
                let info = e.record.info();
                e.record.kind() == kind
                    && status.is_none_or(|s| info.status == s)
                    && owner.is_none_or(|o| info.owner.as_ref() == Some(o))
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
            .runs
            .values()
            .filter_map(|e| match &e.record {
                Run::Job(job) if job.run.status == JobStatus::Running => Some(job.summary()),
                _ => None,
            })
            .collect())
    }

    fn claim(&self, lease: &Lease) -> StoreResult<Option<Claimed>> {
        let mut inner = self.write();
        loop {
            let Some(id) = inner.first_queued() else {
                return Ok(None);
            };
            let mut runs = Vec::new();
            let claimed = inner
                .runs
                .update(&id, &mut |e| match (&mut e.record, &e.recipe) {
                    (Run::Study(study), Recipe::Study(recipe)) => runs = fan_out(study, recipe),
                    (Run::Job(job), _) => {
                        job.run.claim(lease);
                    }
                    // A study with a job's recipe cannot be stored.
                    (Run::Study(_), Recipe::Job(_)) => {}
                });
            let Some(claimed) = claimed else {
                return Ok(None);
            };
            match (claimed.record, claimed.recipe) {
                (Run::Job(job), Recipe::Job(recipe)) => {
                    return Ok(Some(Claimed { job, recipe }));
                }
                (Run::Study(_), Recipe::Study(recipe)) => {
                    let recipes = recipe.run_recipes(Ok)?;
                    for job in runs {
                        let recipe = recipes.of(&job)?.clone();
                        inner.runs.insert(
                            job.id.into(),
                            Entry {
                                record: Run::Job(job),
                                recipe,
                            },
                        );
                    }
                }
                _ => {
                    return Err(StoreError::permanent(format!(
                        "{id} is stored with another kind's recipe"
                    )))
                }
            }
        }
    }

    fn queued_runs(&self, owner: Option<&Owner>) -> StoreResult<usize> {
        Ok(self
            .read()
            .runs
            .values()
            .filter(|e| {
                let info = e.record.info();
                e.record.kind() != RunKind::StudyRun
                    && info.status == JobStatus::Queued
                    && owner.is_none_or(|o| info.owner.as_ref() == Some(o))
            })
            .count())
    }

    fn queued_study_runs(&self) -> StoreResult<usize> {
        Ok(self
            .read()
            .runs
            .values()
            .filter(|e| {
                e.record.kind() == RunKind::StudyRun && e.record.info().status == JobStatus::Queued
            })
            .count())
    }

    fn cancel_study_runs(&self, study: StudyId) -> StoreResult<Vec<JobId>> {
        let mut inner = self.write();
        let ids: Vec<RunId> = inner
            .runs
            .values()
            .filter(|e| e.record.study() == Some(study))
            .map(|e| e.record.id())
            .collect();
        let mut running = Vec::new();
        for id in ids {
            let changed = inner.runs.update(&id, &mut |e| {
                if let Run::Job(job) = &mut e.record {
                    cancel_run(job);
                }
            });
            if let Some(Run::Job(job)) = changed.map(|e| e.record) {
                if job.run.status == JobStatus::Running {
                    running.push(job.id);
                }
            }
        }
        Ok(running)
    }

    fn study_runs(&self, study: StudyId, results: bool) -> StoreResult<Vec<Job>> {
        let inner = self.read();
        let mut runs: Vec<Job> = inner
            .runs
            .values()
            .filter_map(|e| match &e.record {
                Run::Job(job) if job.study_run.is_some_and(|r| r.study == study) => {
                    Some(if results { job.clone() } else { job.summary() })
                }
                _ => None,
            })
            .collect();
        runs.sort_by_key(|j| j.study_run.map(|r| (r.algorithm, r.run)));
        Ok(runs)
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
        // A plan job first, as the other stores name it.
        let user = [RunKind::Plan, RunKind::Study]
            .into_iter()
            .find_map(|kind| {
                inner
                    .runs
                    .values()
                    .map(|e| &e.record)
                    .find(|r| {
                        r.kind() == kind
                            && r.info().terrain == *id
                            && !r.info().status.is_finished()
                    })
                    .map(|r| r.id().to_string())
            });
        if let Some(user) = user {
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
        // `keep` of each kind; a study's runs go with their study, not by
        // themselves.
        let mut forgotten = 0;
        for kind in [RunKind::Plan, RunKind::Study] {
            forgotten += inner.runs.prune(
                |e| (e.record.kind() == kind).then(|| e.record.info().ended_at())?,
                retention.keep,
                before,
            );
        }
        inner.forget_orphaned_runs();
        let Inner { runs, keys, .. } = &mut *inner;
        keys.retain(|_, k| {
            let current = retention
                .keys_before
                .is_none_or(|before| k.created_at >= before);
            let made: Option<RunId> = match k.scope {
                KeyScope::Jobs => k.resource.parse::<JobId>().ok().map(RunId::from),
                KeyScope::Studies => k.resource.parse::<StudyId>().ok().map(RunId::from),
            };
            current && made.is_some_and(|id| runs.seq(&id).is_some())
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
