//! Exhaustive pair search (paper section 4.2, after its reference [8]): every pair of
//! pre-selected motions is scored by |r_i·r_j| of their unit rotation axes (0 is orthogonal and
//! best), and the best K pairs are kept.
//!
//! The M(M-1)/2 scores are streamed, never stored: each rayon task keeps a bounded heap of its
//! best K, and the heaps are merged.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use super::Selection;
use crate::motion::Picked;

/// A pair of candidate motions (indices into the candidates) with its score |r_i·r_j|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScoredPair {
    /// |r_i·r_j|: 0 for orthogonal axes, 1 for parallel.
    pub score: f64,
    /// Index of the first motion.
    pub first: u32,
    /// Index of the second motion (> first).
    pub second: u32,
}

impl Eq for ScoredPair {}

impl Ord for ScoredPair {
    /// Lower score first; ties broken by index so that the result does not depend on how the
    /// work was split between threads.
    fn cmp(&self, other: &Self) -> Ordering {
        self.score
            .total_cmp(&other.score)
            .then(self.first.cmp(&other.first))
            .then(self.second.cmp(&other.second))
    }
}

impl PartialOrd for ScoredPair {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// The `k` best-scored pairs of candidate motions, best first.
pub fn best_pairs<'a>(candidates: impl Into<Picked<'a>>, k: usize) -> Vec<ScoredPair> {
    if k == 0 {
        return Vec::new();
    }
    let candidates: Picked = candidates.into();
    let xs: Vec<f64> = candidates.axes().map(|a| a.x).collect();
    let ys: Vec<f64> = candidates.axes().map(|a| a.y).collect();
    let zs: Vec<f64> = candidates.axes().map(|a| a.z).collect();
    let m = xs.len();
    let heap = (0..m)
        .into_par_iter()
        .fold(
            || BinaryHeap::with_capacity(k + 1),
            |mut heap: BinaryHeap<ScoredPair>, i| {
                let (xi, yi, zi) = (xs[i], ys[i], zs[i]);
                let mut worst = heap.peek().map_or(f64::INFINITY, |p| p.score);
                let full = |heap: &BinaryHeap<ScoredPair>| heap.len() >= k;
                for j in i + 1..m {
                    let score = (xi * xs[j] + yi * ys[j] + zi * zs[j]).abs();
                    // Equal scores go through so that index order decides ties.
                    if full(&heap) && score > worst {
                        continue;
                    }
                    heap.push(ScoredPair {
                        score,
                        first: i as u32,
                        second: j as u32,
                    });
                    if heap.len() > k {
                        heap.pop();
                    }
                    if full(&heap) {
                        worst = heap.peek().map_or(f64::INFINITY, |p| p.score);
                    }
                }
                heap
            },
        )
        .reduce(BinaryHeap::new, |mut a, b| {
            for pair in b {
                a.push(pair);
                if a.len() > k {
                    a.pop();
                }
            }
            a
        });
    heap.into_sorted_vec()
}

/// Exhaustive selection: both motions of each of the best `k` pairs, duplicates included as
/// in the paper's reference \[8\] unless `dedup`.
pub fn exhaustive<'a>(candidates: impl Into<Picked<'a>>, k: usize, dedup: bool) -> Selection {
    let candidates: Picked = candidates.into();
    let pairs = best_pairs(candidates, k);
    let mut used = vec![false; candidates.len()];
    let mut frames = Vec::with_capacity(2 * pairs.len());
    for pair in &pairs {
        for index in [pair.first as usize, pair.second as usize] {
            if dedup && std::mem::replace(&mut used[index], true) {
                continue;
            }
            if let Some(f) = candidates.frames(index) {
                frames.push(f);
            }
        }
    }
    Selection {
        frames,
        ..Selection::default()
    }
}
