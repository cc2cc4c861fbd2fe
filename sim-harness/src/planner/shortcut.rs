//! Seeded shortcutting: replace a stretch of the path by a straight free segment.

use rand::Rng;
use rand_chacha::ChaCha8Rng;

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
