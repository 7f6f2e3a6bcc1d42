//! Population bookkeeping shared by the algorithms: cost ordering with
//! `total_cmp` (so `+inf` costs sort last and never produce `NaN`),
//! argmin/argmax, the mean position and a best-ever record.

use std::cmp::Ordering;

/// Index of the smallest cost (the first one on ties). `0` for an empty slice.
pub fn argmin(costs: &[f64]) -> usize {
    let mut best = 0;
    for (i, c) in costs.iter().enumerate().skip(1) {
        if c.total_cmp(&costs[best]) == Ordering::Less {
            best = i;
        }
    }
    best
}

/// Index of the largest cost (the first one on ties). `0` for an empty slice.
pub fn argmax(costs: &[f64]) -> usize {
    let mut worst = 0;
    for (i, c) in costs.iter().enumerate().skip(1) {
        if c.total_cmp(&costs[worst]) == Ordering::Greater {
            worst = i;
        }
    }
    worst
}

/// Indices `0..costs.len()` ordered by cost, stable (ties keep their order).
pub fn order_by_cost(costs: &[f64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&a, &b| costs[a].total_cmp(&costs[b]));
    order
}

/// Component-wise mean of a non-empty set of equally long vectors.
pub fn mean_position(positions: &[Vec<f64>]) -> Vec<f64> {
    let dim = positions.first().map_or(0, Vec::len);
    let mut mean = vec![0.0; dim];
    for x in positions {
        for (m, v) in mean.iter_mut().zip(x) {
            *m += v;
        }
    }
    let n = positions.len().max(1) as f64;
    for m in &mut mean {
        *m /= n;
    }
    mean
}

/// Positions with their costs, kept in step.
#[derive(Clone, Debug, Default)]
pub struct Population {
    /// Member positions.
    pub positions: Vec<Vec<f64>>,
    /// `costs[i]` is the cost of `positions[i]`.
    pub costs: Vec<f64>,
}

impl Population {
    /// Pairs positions with their costs (same length).
    pub fn new(positions: Vec<Vec<f64>>, costs: Vec<f64>) -> Population {
        debug_assert_eq!(positions.len(), costs.len());
        Population { positions, costs }
    }

    /// Number of members.
    pub fn len(&self) -> usize {
        self.costs.len()
    }

    /// Sorts members by ascending cost (stable, `total_cmp`).
    pub fn sort_by_cost(&mut self) {
        let order = order_by_cost(&self.costs);
        let mut positions = std::mem::take(&mut self.positions);
        let costs = order.iter().map(|&i| self.costs[i]).collect();
        self.positions = order
            .iter()
            .map(|&i| std::mem::take(&mut positions[i]))
            .collect();
        self.costs = costs;
    }

    /// Keeps the first `n` members.
    pub fn truncate(&mut self, n: usize) {
        self.positions.truncate(n);
        self.costs.truncate(n);
    }

    /// Index of the best member.
    pub fn best_index(&self) -> usize {
        argmin(&self.costs)
    }

    /// Mean position.
    pub fn mean(&self) -> Vec<f64> {
        mean_position(&self.positions)
    }
}

/// A best-so-far record: replaced only by a strictly smaller cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Elite {
    /// Position.
    pub position: Vec<f64>,
    /// Its cost.
    pub cost: f64,
}

impl Elite {
    /// A record holding `position` with `cost`.
    pub fn new(position: Vec<f64>, cost: f64) -> Elite {
        Elite { position, cost }
    }

    /// Takes `(x, cost)` if `cost < self.cost`; returns whether it did.
    pub fn offer(&mut self, x: &[f64], cost: f64) -> bool {
        if cost < self.cost {
            self.position.clear();
            self.position.extend_from_slice(x);
            self.cost = cost;
            true
        } else {
            false
        }
    }

    /// The best member of a non-empty population.
    pub fn best_of(population: &Population) -> Elite {
        let i = population.best_index();
        Elite::new(population.positions[i].clone(), population.costs[i])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ordering_handles_infinity() {
        let costs = [3.0, f64::INFINITY, 1.0, 1.0, f64::INFINITY];
        assert_eq!(argmin(&costs), 2);
        assert_eq!(argmax(&costs), 1);
        assert_eq!(order_by_cost(&costs), vec![2, 3, 0, 1, 4]);
        let mut p = Population::new(costs.iter().map(|&c| vec![c]).collect(), costs.to_vec());
        p.sort_by_cost();
        assert_eq!(p.costs, vec![1.0, 1.0, 3.0, f64::INFINITY, f64::INFINITY]);
        assert_eq!(p.positions[2], vec![3.0]);
    }

    #[test]
    fn mean_and_elite() {
        let m = mean_position(&[vec![0.0, 2.0], vec![2.0, 4.0]]);
        assert_eq!(m, vec![1.0, 3.0]);
        let mut e = Elite::new(vec![0.0], f64::INFINITY);
        assert!(!e.offer(&[1.0], f64::INFINITY));
        assert!(e.offer(&[1.0], 5.0));
        assert!(!e.offer(&[2.0], 5.0));
        assert_eq!(e.position, vec![1.0]);
    }
}
