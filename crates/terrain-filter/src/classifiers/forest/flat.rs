//! The per-window form of a forest, derived from its [`Tree`]s when the forest
//! is built or loaded (not serialised).
//!
//! A tree walk is a chain of dependent loads with an unpredictable branch per
//! level; one tree at a time, 100 trees cost ~100 branch mispredictions per
//! level of depth. Here all nodes sit in one array with absolute indices, a leaf
//! loops to itself (threshold NaN, so `x <= threshold` is false whatever `x`,
//! and right child itself), and [`GROUP`] trees are walked in lockstep with a branch-free child
//! select until none moves, so the walks' loads overlap and the only branch is
//! the loop's. [`Tree::leaf`] is the oracle it is tested against.

use super::tree::Tree;
use crate::classifiers::vote::argmax_count;

/// Trees walked in lockstep.
pub(super) const GROUP: usize = 8;

/// One node: go to `index + 1` if `x[feature] <= threshold`, else to `right`.
#[derive(Debug, Clone, Copy)]
struct FlatNode {
    threshold: f64,
    feature: u32,
    right: u32,
}

/// Bitwise, so that leaves (threshold NaN) compare equal to themselves.
impl PartialEq for FlatNode {
    fn eq(&self, other: &Self) -> bool {
        self.threshold.to_bits() == other.threshold.to_bits()
            && self.feature == other.feature
            && self.right == other.right
    }
}

/// All trees, flat. Trees are ordered by depth so that lockstep groups hold
/// trees of similar depth; the order of the sum over trees is therefore fixed
/// by the model, not by the call.
#[derive(Debug, Clone, PartialEq, Default)]
pub(super) struct Flat {
    nodes: Vec<FlatNode>,
    /// Root of each tree, `GROUP`-padded with the index of a leaf (`pad`).
    roots: Vec<u32>,
    /// Number of real trees (`roots.len()` rounded up to `GROUP` is padding).
    n_trees: usize,
    /// Global leaf index of each node (0 for internal nodes).
    leaf_of: Vec<u32>,
    /// Class counts, global leaf × k.
    counts: Vec<u32>,
    /// Argmax of each leaf's counts (ties to the lowest class, A2): the V vote.
    votes: Vec<u32>,
}

impl Flat {
    /// Flattens valid trees with `k` classes.
    pub(super) fn new(trees: &[Tree], k: usize) -> Self {
        let mut order: Vec<usize> = (0..trees.len()).collect();
        order.sort_by_key(|&t| trees[t].depth());
        let mut flat = Flat {
            n_trees: trees.len(),
            ..Flat::default()
        };
        let mut pad = None;
        for &t in &order {
            let tree = &trees[t];
            let base = flat.nodes.len() as u32;
            let leaf_base = (flat.counts.len() / k) as u32;
            flat.roots.push(base);
            for (i, n) in tree.nodes().iter().enumerate() {
                let here = base + i as u32;
                match n.leaf() {
                    Some(leaf) => {
                        pad.get_or_insert(here);
                        flat.nodes.push(FlatNode {
                            threshold: f64::NAN,
                            feature: 0,
                            right: here,
                        });
                        flat.leaf_of.push(leaf_base + leaf);
                    }
                    None => {
                        flat.nodes.push(FlatNode {
                            threshold: n.threshold(),
                            feature: n.feature(),
                            right: base + n.right(),
                        });
                        flat.leaf_of.push(0);
                    }
                }
            }
            flat.counts.extend_from_slice(tree.counts());
        }
        flat.votes = flat
            .counts
            .chunks_exact(k)
            .map(|c| argmax_count(c) as u32)
            .collect();
        let pad = pad.unwrap_or(0);
        while !flat.roots.len().is_multiple_of(GROUP) {
            flat.roots.push(pad);
        }
        flat
    }

    /// Calls `visit(counts)` with the class counts of the leaf `x` reaches in
    /// every tree. `x` must have the forest's dimension.
    #[inline]
    pub(super) fn for_each_leaf<'a>(
        &'a self,
        x: &[f64],
        k: usize,
        mut visit: impl FnMut(&'a [u32]),
    ) {
        self.for_each_leaf_index(x, |leaf| visit(&self.counts[leaf * k..(leaf + 1) * k]));
    }

    /// Calls `visit(class)` with the vote (leaf argmax) of every tree.
    #[inline]
    pub(super) fn for_each_vote(&self, x: &[f64], mut visit: impl FnMut(usize)) {
        self.for_each_leaf_index(x, |leaf| visit(self.votes[leaf] as usize));
    }

    /// Calls `visit(leaf)` with the global index of the leaf `x` reaches in
    /// every tree.
    #[inline]
    fn for_each_leaf_index(&self, x: &[f64], mut visit: impl FnMut(usize)) {
        for (g, group) in self.roots.chunks_exact(GROUP).enumerate() {
            let mut at = [0u32; GROUP];
            at.copy_from_slice(group);
            loop {
                let mut moved = false;
                for a in &mut at {
                    let n = self.nodes[*a as usize];
                    // A plain `if` compiles to a branch with the right-child
                    // load sunk into it: the mispredictions this file avoids.
                    let next = std::hint::select_unpredictable(
                        x[n.feature as usize] <= n.threshold,
                        *a + 1,
                        n.right,
                    );
                    moved |= next != *a;
                    *a = next;
                }
                if !moved {
                    break;
                }
            }
            let real = self.n_trees.saturating_sub(g * GROUP).min(GROUP);
            for &a in &at[..real] {
                visit(self.leaf_of[a as usize] as usize);
            }
        }
    }
}
