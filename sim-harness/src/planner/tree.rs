//! The search tree shared by RRT and RRT*: nodes with parents and costs to the root.
//!
//! Every node stores its cost, the sum of its branch's edge costs to the root: their
//! lengths, or their lengths with the room toll ([`EdgeCost`]). The tree keeps that cost
//! exact under rewiring: re-parenting a node recomputes the cost of its whole subtree from
//! the new parent down, so a stored cost is always that sum (up to floating-point
//! rounding).
//!
//! Node indices are positions in insertion order; the root is 0. Methods that take an
//! index panic, like slice indexing, if it is not a node of this tree.

use super::room::EdgeCost;
use crate::map::{Point, geometry};

/// One node of a [`Tree`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    /// Where the node is.
    pub point: Point,
    /// Index of its parent; `None` for the root.
    pub parent: Option<usize>,
    /// Cost of the branch from the root to this node (its length, with [`EdgeCost::Length`]).
    pub cost: f64,
}

/// A tree rooted at the start.
#[derive(Debug, Clone)]
pub struct Tree {
    nodes: Vec<Node>,
    /// Children of each node, kept so that a cost change can reach the subtree.
    children: Vec<Vec<usize>>,
    edge_cost: EdgeCost,
}

impl Tree {
    /// A tree holding only the root, at cost 0, whose edges cost their length.
    pub fn new(root: Point) -> Self {
        Self::with_cost(root, EdgeCost::Length)
    }

    /// A tree holding only the root, at cost 0, whose edges cost `edge_cost`.
    pub fn with_cost(root: Point, edge_cost: EdgeCost) -> Self {
        Tree {
            nodes: vec![Node { point: root, parent: None, cost: 0.0 }],
            children: vec![Vec::new()],
            edge_cost,
        }
    }

    /// The cost of the edge `a`–`b`.
    pub fn edge_cost(&self, a: Point, b: Point) -> f64 {
        self.edge_cost.of(a, b)
    }

    /// Number of nodes, at least 1.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Always `false`: a tree has its root.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Every node, in insertion order.
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The node at `index`.
    pub fn node(&self, index: usize) -> &Node {
        &self.nodes[index]
    }

    /// Adds `point` as a child of `parent`; returns its index.
    pub fn push(&mut self, point: Point, parent: usize) -> usize {
        let cost = self.cost_via(parent, point);
        let index = self.nodes.len();
        self.nodes.push(Node { point, parent: Some(parent), cost });
        self.children.push(Vec::new());
        self.children[parent].push(index);
        index
    }

    /// The node nearest to `p`; ties go to the lower index.
    pub fn nearest(&self, p: Point) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, n) in self.nodes.iter().enumerate() {
            let d = geometry::distance(n.point, p);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// Indices of the nodes within `radius` of `p`, in increasing order.
    pub fn within(&self, p: Point, radius: f64) -> Vec<usize> {
        (0..self.nodes.len())
            .filter(|&i| geometry::distance(self.nodes[i].point, p) <= radius)
            .collect()
    }

    /// The candidate that gives `p` the cheapest branch over a free edge, with that cost.
    ///
    /// The cost through candidate `c` is `cost(c)` plus the edge cost of `c`–`p`. The best cost found so far
    /// is tracked and every candidate is compared with it, so the result is the minimum
    /// (the authors' RRT* compared each candidate with the first one's cost only and
    /// kept the last that beat it). Candidates are tried cheapest first so that the
    /// first free edge ends the search; equal costs go to the earlier candidate.
    /// `None` if no candidate has a free edge to `p`.
    pub fn choose_parent(
        &self,
        p: Point,
        candidates: &[usize],
        mut edge_is_free: impl FnMut(Point, Point) -> bool,
    ) -> Option<(usize, f64)> {
        let mut ranked: Vec<(usize, f64)> =
            candidates.iter().map(|&c| (c, self.cost_via(c, p))).collect();
        // Stable sort: equal costs keep the candidates' order.
        ranked.sort_by(|a, b| a.1.total_cmp(&b.1));
        ranked.into_iter().find(|&(c, _)| edge_is_free(self.nodes[c].point, p))
    }

    /// RRT*'s rewiring: every candidate that is cheaper to reach through `via` over a free
    /// edge is re-parented to it, and its subtree's costs follow. Returns how many were.
    ///
    /// A strictly lower cost is required, which also rules out a cycle: an ancestor of
    /// `via` cannot be reached more cheaply through it.
    pub fn rewire(
        &mut self,
        via: usize,
        candidates: &[usize],
        mut edge_is_free: impl FnMut(Point, Point) -> bool,
    ) -> usize {
        let mut rewired = 0;
        for &c in candidates {
            let cost = self.cost_via(via, self.nodes[c].point);
            if c != via
                && cost < self.nodes[c].cost
                && edge_is_free(self.nodes[via].point, self.nodes[c].point)
            {
                self.reparent(c, via);
                rewired += 1;
            }
        }
        rewired
    }

    /// The points from the root to `index`, both included.
    pub fn branch(&self, index: usize) -> Vec<Point> {
        let mut points = Vec::new();
        let mut at = Some(index);
        while let Some(i) = at {
            points.push(self.nodes[i].point);
            at = self.nodes[i].parent;
        }
        points.reverse();
        points
    }

    fn cost_via(&self, parent: usize, p: Point) -> f64 {
        self.nodes[parent].cost + self.edge_cost(self.nodes[parent].point, p)
    }

    /// Moves `node` under `parent` and recomputes the costs of its subtree top-down.
    fn reparent(&mut self, node: usize, parent: usize) {
        if let Some(old) = self.nodes[node].parent {
            self.children[old].retain(|&c| c != node);
        }
        self.children[parent].push(node);
        self.nodes[node].parent = Some(parent);
        // An explicit stack: a long branch must not overflow the call stack.
        let mut stack = vec![node];
        while let Some(n) = stack.pop() {
            if let Some(p) = self.nodes[n].parent {
                self.nodes[n].cost = self.cost_via(p, self.nodes[n].point);
            }
            stack.extend_from_slice(&self.children[n]);
        }
    }
}
