//! Shortcutting: replace a stretch of the path by a straight free segment, at random
//! (seeded) or, for a path that pays a room toll, in order and only where the toll allows.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::room::EdgeCost;
use super::{FreeSpace, Path};

/// Tries `rounds` random shortcuts on `path`, each between two points at least two apart;
/// a shortcut is taken only if its segment is free, so the path stays collision-free and
/// never gets longer (triangle inequality). Stops early once the path is one segment.
pub(super) fn shorten(path: &mut Path, free: &FreeSpace<'_>, rounds: usize, rng: &mut ChaCha8Rng) {
    for _ in 0..rounds {
        let n = path.points().len();
        if n < 3 {
            return;
        }
        let i = rng.random_range(0..n - 2);
        let j = rng.random_range(i + 2..n);
        if free.segment_is_free(path.points()[i], path.points()[j]) {
            path.cut(i, j);
        }
    }
}

/// From each kept point, the farthest later point joined to it by a free segment that costs
/// no more than the stretch of path it replaces, by `cost`. With the room toll this
/// straightens the zigzags a sampled tree leaves without cutting into narrower space than
/// the path already crossed there; the path's cost never rises. Deterministic: it draws no
/// random number.
pub(super) fn straighten(path: &mut Path, free: &FreeSpace<'_>, cost: &EdgeCost) {
    let points = path.points();
    let mut along = vec![0.0];
    for (a, b) in path.segments() {
        along.push(along[along.len() - 1] + cost.of(a, b));
    }
    let mut kept = vec![0];
    let mut i = 0;
    while i + 1 < points.len() {
        // The next point always qualifies: its segment is the path's own.
        let j = (i + 2..points.len())
            .rev()
            .find(|&j| {
                cost.of(points[i], points[j]) <= along[j] - along[i]
                    && free.segment_is_free(points[i], points[j])
            })
            .unwrap_or(i + 1);
        kept.push(j);
        i = j;
    }
    for w in kept.windows(2).rev() {
        path.cut(w[0], w[1]);
    }
}
