//! Items under increasing sequence numbers, paged newest first: the
//! in-memory part of both stores.

use crate::jobs::model::Page;
use std::collections::BTreeMap;

/// Items with increasing sequence numbers.
#[derive(Debug)]
pub struct Collection<T> {
    pub next: u64,
    pub items: BTreeMap<u64, T>,
}

impl<T: Clone> Default for Collection<T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<T: Clone> Collection<T> {
    pub fn new() -> Self {
        Collection {
            next: 1,
            items: BTreeMap::new(),
        }
    }

    pub fn insert(&mut self, build: impl FnOnce(u64) -> T) -> T {
        let seq = self.next;
        self.next += 1;
        let item = build(seq);
        self.items.insert(seq, item.clone());
        item
    }

    pub fn get(&self, seq: u64) -> Option<T> {
        self.items.get(&seq).cloned()
    }

    pub fn update(&mut self, seq: u64, change: &mut dyn FnMut(&mut T)) -> Option<T> {
        let item = self.items.get_mut(&seq)?;
        change(item);
        Some(item.clone())
    }

    pub fn remove(&mut self, seq: u64) {
        self.items.remove(&seq);
    }

    /// Up to `limit` items older than `cursor` that `keep` accepts, newest
    /// first, each as `show` makes it.
    pub fn page<U>(
        &self,
        keep: impl Fn(&T) -> bool,
        show: impl Fn(&T) -> U,
        cursor: Option<u64>,
        limit: usize,
    ) -> Page<U> {
        let upper = cursor.unwrap_or(u64::MAX);
        let mut iter = self
            .items
            .range(..upper)
            .rev()
            .filter(|(_, item)| keep(item));
        let page: Vec<(u64, U)> = iter
            .by_ref()
            .take(limit)
            .map(|(seq, item)| (*seq, show(item)))
            .collect();
        let more = iter.next().is_some();
        Page {
            next_cursor: if more {
                page.last().map(|(seq, _)| seq.to_string())
            } else {
                None
            },
            items: page.into_iter().map(|(_, item)| item).collect(),
        }
    }

    /// Forgets finished items (those `finished_at` gives an end time for)
    /// that ended before `before`, then the oldest beyond `keep`; returns
    /// how many it forgot.
    pub fn prune(
        &mut self,
        finished_at: impl Fn(&T) -> Option<&str>,
        keep: usize,
        before: Option<&str>,
    ) -> usize {
        let count = self.items.len();
        if let Some(before) = before {
            self.items
                .retain(|_, item| finished_at(item).is_none_or(|at| at >= before));
        }
        let done: Vec<u64> = self
            .items
            .iter()
            .filter(|(_, item)| finished_at(item).is_some())
            .map(|(seq, _)| *seq)
            .collect();
        for seq in done.iter().take(done.len().saturating_sub(keep)) {
            self.items.remove(seq);
        }
        count - self.items.len()
    }
}
