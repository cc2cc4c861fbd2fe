//! The state and steps RRT and RRT* share: sampling, extending, linking to the goal.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::grid::Grid;
use super::room::{EdgeCost, RoomCost};
use super::{FreeSpace, Path, Plan, PlanError, PlanStats, PlannerConfig, Tree, shortcut};
use crate::map::{Bounds, Endpoint, Map, Point, geometry};

/// One planning run in progress.
pub(super) struct Search<'a> {
    pub free: FreeSpace<'a>,
    pub config: &'a PlannerConfig,
    pub tree: Tree,
    /// Index over the tree's points; every node is filed through [`Search::push`].
    grid: Grid,
    pub rng: ChaCha8Rng,
    bounds: Bounds,
    goal: Point,
    /// Nodes with a free edge of at most one step to the goal. Their costs may still fall
    /// through rewiring, so the best one is picked only at the end.
    goal_links: Vec<usize>,
}

impl<'a> Search<'a> {
    /// A tree holding the start, after checking the config and that start and goal are free.
    pub fn new(map: &'a Map, config: &'a PlannerConfig, seed: u64) -> Result<Self, PlanError> {
        config.check()?;
        let free = FreeSpace::new(map, config.margin);
        for (endpoint, p) in [(Endpoint::Start, map.start()), (Endpoint::Goal, map.goal())] {
            if let Some((hazard, distance)) = free.blocker(p) {
                return Err(PlanError::EndpointBlocked {
                    endpoint,
                    hazard,
                    distance,
                    clearance: free.clearance(),
                });
            }
        }
        let mut grid = Grid::new(map.bounds(), config.step);
        grid.insert(0, map.start());
        let mut search = Search {
            free,
            config,
            tree: Tree::with_cost(map.start(), edge_cost(map, config)),
            grid,
            rng: ChaCha8Rng::seed_from_u64(seed),
            bounds: map.bounds(),
            goal: map.goal(),
            goal_links: Vec::new(),
        };
        search.link_goal(0);
        Ok(search)
    }

    /// A uniform point in the box, or the goal with probability `goal_bias`.
    fn sample(&mut self) -> Point {
        // No draw for the bias when it is off, so its default does not shift the stream.
        if self.config.goal_bias > 0.0 && self.rng.random_bool(self.config.goal_bias) {
            return self.goal;
        }
        self.bounds.lerp(self.rng.random(), self.rng.random())
    }

    /// Samples a point and steps from the nearest node towards it. Returns that node and
    /// the new point if the step is free and not zero-length.
    pub fn extend(&mut self) -> Option<(usize, Point)> {
        let target = self.sample();
        // The grid holds the root from the start, so `None` cannot happen; 0 is the root.
        let nearest = self.grid.nearest(target).unwrap_or(0);
        let from = self.tree.node(nearest).point;
        let to = geometry::steer(from, target, self.config.step);
        (to != from && self.free.segment_is_free(from, to)).then_some((nearest, to))
    }

    /// Adds `point` under `parent` in the tree and the grid.
    pub fn push(&mut self, point: Point, parent: usize) -> usize {
        let node = self.tree.push(point, parent);
        self.grid.insert(node, point);
        node
    }

    /// Indices of the nodes within `radius` of `p`, in increasing order.
    pub fn within(&self, p: Point, radius: f64) -> Vec<usize> {
        self.grid.within(p, radius)
    }

    /// Records `node` if it has a free edge of at most one step to the goal.
    pub fn link_goal(&mut self, node: usize) -> bool {
        let p = self.tree.node(node).point;
        let linked = geometry::distance(p, self.goal) <= self.config.step
            && self.free.segment_is_free(p, self.goal);
        if linked {
            self.goal_links.push(node);
        }
        linked
    }

    /// Area of the map box.
    pub fn area(&self) -> f64 {
        self.bounds.area()
    }

    /// Whether some node links to the goal.
    pub fn solved(&self) -> bool {
        !self.goal_links.is_empty()
    }

    /// The cheapest path to the goal through a linked node, shortcut as configured; or
    /// the no-path error after `iterations`.
    pub fn finish(
        mut self,
        iterations: usize,
        first_solution: Option<usize>,
    ) -> Result<Plan, PlanError> {
        let best = self
            .goal_links
            .iter()
            .map(|&n| {
                let node = self.tree.node(n);
                (n, node.cost + self.tree.edge_cost(node.point, self.goal))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let no_path = PlanError::NoPath {
            algorithm: self.config.algorithm,
            iterations,
            nodes: self.tree.len(),
        };
        let (Some((node, tree_cost)), Some(first_solution)) = (best, first_solution) else {
            return Err(no_path);
        };
        let mut points = self.tree.branch(node);
        points.push(self.goal);
        // A branch holds at least the root, so with the goal there are two points.
        let mut path = Path::from_points(points).ok_or(no_path)?;
        shortcut::shorten(&mut path, &self.free, self.config.shortcut_rounds, &mut self.rng);
        Ok(Plan {
            path,
            tree: self.tree,
            stats: PlanStats { iterations, first_solution, tree_cost },
        })
    }
}

/// The tree's edge cost for `config`: the room toll of its preference, else the length.
fn edge_cost(map: &Map, config: &PlannerConfig) -> EdgeCost {
    config.preference.map_or(EdgeCost::Length, |p| EdgeCost::Room(RoomCost::new(map, p)))
}
