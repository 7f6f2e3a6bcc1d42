//! The terrain registry: the built-in terrains and the uploads, each
//! within its owner's view and the terrain quotas.

use super::error::{not_found, ServiceError, ServiceResult};
use super::ids::TerrainId;
use super::limits::Limits;
use super::model::{stored_bytes, LoadedTerrain, Page, TerrainRecord, TerrainView};
use super::owner::Caller;
use super::run::{RunId, RunKind};
use super::runner::Runner;
use super::store::{
    DeleteError, InsertTerrainError, NewTerrain, Store, TerrainQuota, TerrainUsage,
};
use super::time::Timestamp;
use crate::planning::ValidationErrors;
use crate::terrain::{self, GeoFrame, Terrain};
use std::sync::Arc;

pub struct TerrainRegistry {
    store: Arc<dyn Store>,
    /// Decodes grids through its cache, and forgets deleted ones.
    runner: Arc<Runner>,
    limits: Limits,
}

impl TerrainRegistry {
    /// The registry over `store`, with the built-in terrains registered.
    ///
    /// A store error here is logged; readiness then reports the store.
    pub(super) fn new(store: Arc<dyn Store>, runner: Arc<Runner>, limits: Limits) -> Self {
        for name in terrain::BUILTIN_NAMES {
            if let Some(grid) = terrain::builtin(name) {
                let record = TerrainRecord {
                    id: TerrainId::builtin(name),
                    builtin: true,
                    created_at: Timestamp::now(),
                    info: grid.info(),
                    geo: None,
                    owner: None,
                };
                if let Err(e) = store.put_builtin_terrain(&record, Arc::new(grid)) {
                    tracing::error!(terrain = %record.id, error = %e, "cannot register a built-in terrain");
                }
            }
        }
        TerrainRegistry {
            store,
            runner,
            limits,
        }
    }

    /// What the uploaded terrains take in the store (metrics).
    pub fn usage(&self) -> ServiceResult<TerrainUsage> {
        Ok(self.store.terrain_usage(None)?)
    }

    /// Registers a terrain with its geo-reference (if any) under a new id,
    /// within the terrain quota: a terrain larger than the whole quota is
    /// refused as invalid (422), one the stored terrains leave no room for
    /// as a full store (507).
    pub fn register(
        &self,
        caller: &Caller,
        grid: Terrain,
        geo: Option<GeoFrame>,
    ) -> ServiceResult<TerrainView> {
        let quota = self.quota(caller);
        let bytes = stored_bytes(&grid.info());
        // Larger than a whole quota on its own: no deletion makes room.
        let whole = [
            (
                "max_terrain_bytes_per_key",
                quota.max_bytes_per_key,
                "for all of this API key's uploaded terrains together",
            ),
            (
                "max_terrain_bytes",
                quota.max_bytes,
                "for all uploaded terrains together",
            ),
        ];
        if let Some((limit, value, scope)) = whole.into_iter().find(|(_, v, _)| bytes > *v) {
            return Err(ServiceError::Limit {
                limit,
                value,
                errors: ValidationErrors::single(
                    "",
                    format!(
                        "the terrain's heights take {bytes} bytes, more than the limit \
                         {limit} = {value} {scope}"
                    ),
                ),
            });
        }
        let new = NewTerrain {
            grid: Arc::new(grid),
            geo,
            created_at: Timestamp::now(),
            owner: caller.owner().cloned(),
        };
        match self.store.insert_terrain(&new, &quota) {
            Ok(record) => Ok(record.view()),
            Err(InsertTerrainError::Store(e)) => Err(ServiceError::Store(e)),
            Err(InsertTerrainError::Full { limit, value, used }) => {
                let whose = terrains_of(limit);
                let detail = match limit {
                    "max_terrains" => format!(
                        "{used} uploaded terrains are stored, the limit {limit} = {value}; \
                         delete one (DELETE /v1/terrains/{{id}}) to make room"
                    ),
                    "max_terrains_per_key" => format!(
                        "this API key has {used} uploaded terrains stored, the limit {limit} = \
                         {value}; delete one (DELETE /v1/terrains/{{id}}) to make room"
                    ),
                    _ => format!(
                        "{whose} take {used} bytes; this one's {bytes} more would exceed the \
                         limit {limit} = {value}; delete some (DELETE /v1/terrains/{{id}}) to \
                         make room"
                    ),
                };
                Err(ServiceError::Full {
                    limit,
                    value,
                    detail,
                })
            }
        }
    }

    /// Stop uploads early when the quota is already used up (the store
    /// checks it again, atomically, when the terrain is stored).
    pub fn check_room(&self, caller: &Caller) -> ServiceResult<()> {
        let usage = self.store.terrain_usage(None)?;
        let quota = self.quota(caller);
        let owned = match caller {
            Caller::Key(owner) => Some(self.store.terrain_usage(Some(owner))?),
            _ => None,
        };
        match quota.refuses(usage, owned, 0) {
            Some(InsertTerrainError::Full { limit, value, used }) => Err(ServiceError::Full {
                limit,
                value,
                detail: format!(
                    "{} are at the limit {limit} = {value} ({used} stored); delete some \
                     (DELETE /v1/terrains/{{id}}) to make room",
                    terrains_of(limit)
                ),
            }),
            _ => Ok(()),
        }
    }

    /// The quota `caller`'s uploads are held to: an ordinary key's has its
    /// per-key limits, an admin's and an open service's only the totals.
    fn quota(&self, caller: &Caller) -> TerrainQuota {
        let per_key = matches!(caller, Caller::Key(_));
        TerrainQuota {
            max_terrains: self.limits.max_terrains,
            max_bytes: self.limits.max_terrain_bytes,
            max_terrains_per_key: if per_key {
                self.limits.max_terrains_per_key
            } else {
                usize::MAX
            },
            max_bytes_per_key: if per_key {
                self.limits.max_terrain_bytes_per_key
            } else {
                u64::MAX
            },
        }
    }

    /// A terrain's metadata (never its heights), if `caller` may see it:
    /// built-ins are everyone's.
    pub fn get(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<TerrainRecord> {
        self.store
            .terrain(id)?
            .filter(|t| t.is_visible_in(caller.scope()))
            .ok_or_else(|| not_found("terrain", id))
    }

    /// A terrain `caller` may see with its grid, decoded through the cache
    /// if need be.
    pub fn load(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<LoadedTerrain> {
        let record = self.get(caller, id)?;
        let grid = self
            .runner
            .terrain_grid(id)?
            .ok_or_else(|| not_found("terrain", id))?;
        Ok(LoadedTerrain { record, grid })
    }

    /// The built-ins and the uploads `caller` may see, newest first.
    pub fn list(
        &self,
        caller: &Caller,
        cursor: Option<u64>,
        limit: usize,
    ) -> ServiceResult<Page<TerrainView>> {
        let page = self.store.list_terrains(caller.scope(), cursor, limit)?;
        Ok(page.map(|record| record.view()))
    }

    /// Deletes an upload `caller` may see (built-ins are read-only).
    pub fn delete(&self, caller: &Caller, id: &TerrainId) -> ServiceResult<()> {
        self.get(caller, id)?;
        let deleted = self.store.delete_terrain(id);
        if deleted.is_ok() {
            self.runner.forget_terrain(id);
        }
        deleted.map_err(|e| match e {
            DeleteError::NotFound => not_found("terrain", id),
            DeleteError::Builtin => {
                ServiceError::Conflict(format!("terrain {id} is built in and read-only"))
            }
            DeleteError::InUse(user) if self.run_is_visible(caller, &user) => {
                ServiceError::Conflict(format!(
                    "terrain {id} is used by {user}, which has not finished"
                ))
            }
            // Another key's run: named, it would tell that it exists.
            DeleteError::InUse(_) => ServiceError::Conflict(format!(
                "terrain {id} is used by a job or study that has not finished"
            )),
            DeleteError::Store(e) => ServiceError::Store(e),
        })
    }

    /// Whether `caller` may see the job or study `id` names (a study's
    /// runs are the study's, never named).
    fn run_is_visible(&self, caller: &Caller, id: &str) -> bool {
        if caller.scope().is_none() {
            return true;
        }
        let owner = id
            .parse::<RunId>()
            .ok()
            .and_then(|id| self.store.run(id).ok().flatten())
            .filter(|run| run.kind() != RunKind::StudyRun)
            .map(|run| run.info().owner.clone());
        owner.is_some_and(|owner| caller.sees(owner.as_ref()))
    }
}

/// Whose uploaded terrains a terrain quota's `limit` counts.
fn terrains_of(limit: &str) -> &'static str {
    if limit.ends_with("_per_key") {
        "this API key's uploaded terrains"
    } else {
        "the uploaded terrains"
    }
}
