//! Decoded terrain grids, least recently used first out, within a byte
//! budget (`--terrain-cache-mb`).
//!
//! The store keeps the heights; a grid is decoded when a request or a run
//! needs it, not at start-up. A grid evicted while a run still holds it is
//! remembered weakly, so it is handed out again rather than decoded twice.
//! Decoding is one at a time, which also bounds the memory it takes.

use super::ids::TerrainId;
use super::store::StoreResult;
use crate::terrain::Terrain;
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, Weak};

/// What the cache holds now and has done (for `/metrics`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CacheStats {
    /// Grids decoded from the store since start.
    pub decoded: u64,
    /// Grids held by the cache.
    pub entries: usize,
    /// Their size.
    pub bytes: u64,
    /// The budget.
    pub budget: u64,
}

struct Entry {
    grid: Arc<Terrain>,
    bytes: u64,
    last_used: u64,
}

#[derive(Default)]
struct Inner {
    tick: u64,
    bytes: u64,
    entries: HashMap<TerrainId, Entry>,
    /// Grids evicted (or never cached) that someone may still hold.
    alive: HashMap<TerrainId, Weak<Terrain>>,
}

pub struct TerrainCache {
    budget: u64,
    inner: Mutex<Inner>,
    /// Held while a grid is decoded: one decode at a time.
    decoding: Mutex<()>,
    decoded: AtomicU64,
}

impl TerrainCache {
    pub fn new(budget_bytes: u64) -> TerrainCache {
        TerrainCache {
            budget: budget_bytes,
            inner: Mutex::new(Inner::default()),
            decoding: Mutex::new(()),
            decoded: AtomicU64::new(0),
        }
    }

    fn inner(&self) -> MutexGuard<'_, Inner> {
        self.inner.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The grid of `id`: from the cache, else from whoever still holds it,
    /// else `decode`d (`Ok(None)`: no such terrain).
    pub fn get(
        &self,
        id: &TerrainId,
        decode: impl FnOnce() -> StoreResult<Option<Arc<Terrain>>>,
    ) -> StoreResult<Option<Arc<Terrain>>> {
        if let Some(grid) = self.inner().lookup(id, self.budget) {
            return Ok(Some(grid));
        }
        let _one_at_a_time = self.decoding.lock().unwrap_or_else(PoisonError::into_inner);
        // Another caller may have decoded it while this one waited.
        if let Some(grid) = self.inner().lookup(id, self.budget) {
            return Ok(Some(grid));
        }
        let Some(grid) = decode()? else {
            return Ok(None);
        };
        self.decoded.fetch_add(1, Ordering::Relaxed);
        self.inner()
            .insert(id.clone(), Arc::clone(&grid), self.budget);
        Ok(Some(grid))
    }

    /// Forgets a deleted terrain (its memory goes once nobody holds it).
    pub fn forget(&self, id: &TerrainId) {
        let mut inner = self.inner();
        if let Some(entry) = inner.entries.remove(id) {
            inner.bytes -= entry.bytes;
        }
        inner.alive.remove(id);
    }

    pub fn stats(&self) -> CacheStats {
        let inner = self.inner();
        CacheStats {
            decoded: self.decoded.load(Ordering::Relaxed),
            entries: inner.entries.len(),
            bytes: inner.bytes,
            budget: self.budget,
        }
    }
}

impl Inner {
    fn lookup(&mut self, id: &TerrainId, budget: u64) -> Option<Arc<Terrain>> {
        self.tick += 1;
        if let Some(entry) = self.entries.get_mut(id) {
            entry.last_used = self.tick;
            return Some(Arc::clone(&entry.grid));
        }
        // Evicted but still held by a run: the same grid, cached again.
        let grid = self.alive.get(id)?.upgrade()?;
        self.insert(id.clone(), Arc::clone(&grid), budget);
        Some(grid)
    }

    /// Caches `grid`, then evicts the least recently used grids (the new
    /// one last) until the cache fits `budget`.
    fn insert(&mut self, id: TerrainId, grid: Arc<Terrain>, budget: u64) {
        self.tick += 1;
        self.alive.retain(|_, weak| weak.strong_count() > 0);
        self.alive.insert(id.clone(), Arc::downgrade(&grid));
        let bytes = grid.heap_bytes() as u64;
        self.bytes += bytes;
        let entry = Entry {
            grid,
            bytes,
            last_used: self.tick,
        };
        if let Some(old) = self.entries.insert(id.clone(), entry) {
            self.bytes -= old.bytes;
        }
        while self.bytes > budget {
            let oldest = self
                .entries
                .iter()
                .filter(|(key, _)| **key != id)
                .min_by_key(|(_, e)| e.last_used)
                .map(|(key, _)| key.clone());
            let victim = oldest.unwrap_or_else(|| id.clone());
            if let Some(entry) = self.entries.remove(&victim) {
                self.bytes -= entry.bytes;
            }
            if victim == id {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jobs::ids::Token;

    fn grid(cols: usize) -> Arc<Terrain> {
        Arc::new(crate::terrain::flat(cols, cols, 1.0, 0.0).expect("flat"))
    }

    #[test]
    fn keeps_the_recently_used_within_its_budget() {
        let one = grid(100).heap_bytes() as u64;
        let cache = TerrainCache::new(2 * one);
        let decode = |cols| move || Ok(Some(grid(cols)));
        let a = TerrainId::User(Token::Serial(1));
        let b = TerrainId::User(Token::Serial(2));
        let c = TerrainId::User(Token::Serial(3));
        drop(cache.get(&a, decode(100)));
        drop(cache.get(&b, decode(100)));
        // a is used again, so b is the one to go when c comes.
        let again = cache.get(&a, || panic!("a is cached")).expect("a");
        assert!(again.is_some());
        drop(again);
        drop(cache.get(&c, decode(100)));
        let stats = cache.stats();
        assert_eq!((stats.decoded, stats.entries, stats.bytes), (3, 2, 2 * one));
        drop(cache.get(&b, decode(100)));
        assert_eq!(cache.stats().decoded, 4, "b was evicted, so decoded again");
        assert!(cache
            .get(&TerrainId::User(Token::Serial(9)), || Ok(None))
            .expect("ok")
            .is_none());
    }

    #[test]
    fn a_grid_in_use_is_shared_not_decoded_twice() {
        let cache = TerrainCache::new(0);
        let id = TerrainId::User(Token::Serial(1));
        let held = cache
            .get(&id, || Ok(Some(grid(50))))
            .expect("ok")
            .expect("grid");
        assert_eq!(cache.stats().bytes, 0, "over the budget: not cached");
        let again = cache
            .get(&id, || panic!("still held, so not decoded"))
            .expect("ok")
            .expect("grid");
        assert!(Arc::ptr_eq(&held, &again));
        drop((held, again));
        cache.forget(&id);
        assert!(cache.get(&id, || Ok(None)).expect("ok").is_none());
    }
}
