//! Items under increasing sequence numbers, found by id and paged newest
//! first: the in-memory part of both stores.

use crate::jobs::model::Page;
use crate::jobs::time::Timestamp;
use std::collections::{BTreeMap, HashMap};
use std::hash::Hash;

/// Items with increasing sequence numbers (their order), each found by its
/// id `K`.
#[derive(Debug)]
pub struct Collection<K, T> {
    next: u64,
    items: BTreeMap<u64, T>,
    seqs: HashMap<K, u64>,
}

impl<K: Eq + Hash + Clone, T: Clone> Default for Collection<K, T> {
    fn default() -> Self {
        Self::new()
    }
}

impl<K: Eq + Hash + Clone, T: Clone> Collection<K, T> {
    pub fn new() -> Self {
        Collection {
            next: 1,
            items: BTreeMap::new(),
            seqs: HashMap::new(),
        }
    }

    /// Keeps `item` as `id`, after every item so far.
    pub fn insert(&mut self, id: K, item: T) -> T {
        let seq = self.next;
        self.put(seq, id, item.clone());
        item
    }

    /// Keeps `item` as `id` under sequence number `seq` (one a database
    /// gave it), in place of what `id` or `seq` held before; later inserts
    /// come after it.
    pub fn put(&mut self, seq: u64, id: K, item: T) {
        self.next = self.next.max(seq + 1);
        if let Some(old) = self.seqs.remove(&id) {
            self.items.remove(&old);
        }
        if self.items.remove(&seq).is_some() {
            self.seqs.retain(|_, s| *s != seq);
        }
        self.items.insert(seq, item);
        self.seqs.insert(id, seq);
    }

    /// The sequence number of `id`.
    pub fn seq(&self, id: &K) -> Option<u64> {
        self.seqs.get(id).copied()
    }

    pub fn get(&self, id: &K) -> Option<&T> {
        self.items.get(&self.seq(id)?)
    }

    pub fn update(&mut self, id: &K, change: &mut dyn FnMut(&mut T)) -> Option<T> {
        let item = self.items.get_mut(&self.seq(id)?)?;
        change(item);
        Some(item.clone())
    }

    pub fn remove(&mut self, id: &K) {
        if let Some(seq) = self.seqs.remove(id) {
            self.items.remove(&seq);
        }
    }

    /// Every item, oldest first.
    pub fn values(&self) -> impl Iterator<Item = &T> {
        self.items.values()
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
        finished_at: impl Fn(&T) -> Option<Timestamp>,
        keep: usize,
        before: Option<Timestamp>,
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
        let items = &self.items;
        self.seqs.retain(|_, seq| items.contains_key(seq));
        count - self.items.len()
    }
}

#[cfg(test)]
mod tests {
    use super::Collection;

    #[test]
    fn an_id_and_a_number_each_hold_one_item() {
        let mut c: Collection<&str, u32> = Collection::new();
        c.insert("a", 1);
        c.insert("b", 2);
        assert_eq!((c.seq(&"a"), c.seq(&"b")), (Some(1), Some(2)));
        // `a` moves to number 5: its old place is gone.
        c.put(5, "a", 10);
        assert_eq!(c.values().copied().collect::<Vec<_>>(), [2, 10]);
        // Number 5 given to `c`: `a` no longer names anything.
        c.put(5, "c", 30);
        assert_eq!((c.get(&"a"), c.get(&"c")), (None, Some(&30)));
        assert_eq!(c.values().count(), 2);
        c.remove(&"b");
        assert_eq!(c.values().copied().collect::<Vec<_>>(), [30]);
        assert_eq!(c.insert("d", 4), 4);
        assert_eq!(c.seq(&"d"), Some(6), "after the highest number given");
    }
}
