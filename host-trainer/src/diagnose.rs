//! Where a V fails Table III's conditions on a controller's transitions.
//!
//! Transitions are binned by the distance to the goal at `s` (the first two entries of every
//! robot's observation are the goal vector) and by the distance covered in the step
//! (`|g − g′|`, a speed that needs no knowledge of the robot's sensors), and by the sign of the
//! radial progress: a step that moves away from the goal is the one a distance-like V cannot
//! follow, so the bins say whether failures are a V that is too flat near the sink, too slow to
//! track fast motion, or a controller that overshoots.

use serde::{Deserialize, Serialize};

use crate::evaluate::Rollouts;
use crate::v_function::VFunction;

/// Upper edges of the distance bins, metres (the last bin is open).
pub const DISTANCE_EDGES: [f64; 6] = [0.3, 0.5, 1.0, 1.5, 2.0, 3.0];

/// Upper edges of the episode-age bins, steps (the last bin is open).
pub const AGE_EDGES: [u32; 5] = [10, 30, 100, 200, 300];

/// Counts of one bin.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Bin {
    /// Label of the bin.
    pub label: String,
    /// Transitions in it.
    pub transitions: usize,
    /// Those that fail `V(s) > 0`, `V(s′) > 0` or `V(s′) < V(s)`.
    pub failed: usize,
    /// Of the failures, those that moved away from the goal.
    pub failed_receding: usize,
}

/// The breakdown of one V on one set of transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Breakdown {
    /// By distance to the goal at `s`.
    pub by_distance: Vec<Bin>,
    /// By speed quartile (edges are the quartiles of the step length over all transitions).
    pub by_speed: Vec<Bin>,
    /// Transitions that move away from the goal, and their failures.
    pub receding: Bin,
    /// By steps since the episode (or chained goal) began: early steps start from rest or
    /// from a turn; the late bins belong to goals the controller is slow to reach.
    pub by_age: Vec<Bin>,
    /// Median of `V(s) − V(s′)` over the transitions that pass.
    pub median_decrease_ok: f64,
}

/// One transition as the breakdown needs it.
struct Row {
    dist: f64,
    step: f64,
    receding: bool,
    age: u32,
    failed: bool,
    drop: f64,
}

fn rows_of(v: &VFunction, r: &Rollouts) -> Vec<Row> {
    let (vs, vn) = (v.forward(&r.obs), v.forward(&r.next_obs));
    (0..r.obs.rows)
        .map(|i| {
            let (g, gn) = (r.obs.row(i), r.next_obs.row(i));
            let dist = f64::from(g[0].hypot(g[1]));
            let dist_next = f64::from(gn[0].hypot(gn[1]));
            let step = f64::from((g[0] - gn[0]).hypot(g[1] - gn[1]));
            let (a, b) = (vs.data[i], vn.data[i]);
            Row {
                dist,
                step,
                receding: dist_next > dist,
                age: r.age[i],
                failed: !(a > 0.0 && b > 0.0 && b < a),
                drop: f64::from(a - b),
            }
        })
        .collect()
}

fn bin<'a>(label: String, rows: impl Iterator<Item = &'a Row>) -> Bin {
    let mut b = Bin { label, ..Bin::default() };
    for r in rows {
        b.transitions += 1;
        b.failed += usize::from(r.failed);
        b.failed_receding += usize::from(r.failed && r.receding);
    }
    b
}

/// Bins the failures of `v` (raw observations in, as saved) on `rollouts`.
pub fn breakdown(v: &VFunction, rollouts: &Rollouts) -> Breakdown {
    let rows = rows_of(v, rollouts);
    let mut lo = 0.0;
    let mut by_distance = Vec::new();
    for hi in DISTANCE_EDGES.iter().copied().chain(std::iter::once(f64::INFINITY)) {
        let label = format!("dist [{lo:.1}, {hi:.1})");
        by_distance.push(bin(label, rows.iter().filter(|r| r.dist >= lo && r.dist < hi)));
        lo = hi;
    }
    let mut steps: Vec<f64> = rows.iter().map(|r| r.step).collect();
    steps.sort_by(f64::total_cmp);
    let q = |p: f64| steps.get(((steps.len().max(1) - 1) as f64 * p) as usize).copied();
    let edges: Vec<f64> = [0.25, 0.5, 0.75].iter().filter_map(|&p| q(p)).collect();
    let mut by_speed = Vec::new();
    let mut lo = 0.0;
    for hi in edges.iter().copied().chain(std::iter::once(f64::INFINITY)) {
        let label = format!("step [{lo:.4}, {hi:.4}) m");
        by_speed.push(bin(label, rows.iter().filter(|r| r.step >= lo && r.step < hi)));
        lo = hi;
    }
    let mut by_age = Vec::new();
    let mut lo = 0;
    for hi in AGE_EDGES.iter().copied().chain(std::iter::once(u32::MAX)) {
        let label = format!("age [{lo}, {hi})");
        by_age.push(bin(label, rows.iter().filter(|r| r.age >= lo && r.age < hi)));
        lo = hi;
    }
    let mut ok: Vec<f64> = rows.iter().filter(|r| !r.failed).map(|r| r.drop).collect();
    ok.sort_by(f64::total_cmp);
    Breakdown {
        by_distance,
        by_speed,
        receding: bin("receding".into(), rows.iter().filter(|r| r.receding)),
        by_age,
        median_decrease_ok: ok.get(ok.len() / 2).copied().unwrap_or(f64::NAN),
    }
}

/// The breakdown as a plain-text table.
pub fn format(b: &Breakdown) -> String {
    let mut s =
        String::from("bin                         transitions  failed  fail%  failed&receding\n");
    for x in
        b.by_distance.iter().chain(&b.by_speed).chain(std::iter::once(&b.receding)).chain(&b.by_age)
    {
        let pct = 100.0 * x.failed as f64 / x.transitions.max(1) as f64;
        s += &format!(
            "{:<28}{:>11}{:>8}{:>7.2}{:>17}\n",
            x.label, x.transitions, x.failed, pct, x.failed_receding
        );
    }
    s += &format!("median V(s) - V(s') where satisfied: {:.4e}\n", b.median_decrease_ok);
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nn::{Activation, Dense, Matrix, Mlp};

    /// V = g₀ on a 2-d observation: a step along −g₀ decreases it, one along +g₀ does not.
    #[test]
    fn receding_steps_fail_a_distance_like_v() {
        let obs = Matrix::from_rows(2, 2, vec![1.0, 0.0, 0.2, 0.0]);
        let next = Matrix::from_rows(2, 2, vec![0.9, 0.0, 0.25, 0.0]);
        let r = Rollouts { obs, action: Matrix::zeros(2, 2), next_obs: next, age: vec![0, 250] };
        let layers = vec![Dense { inputs: 2, outputs: 1, weight: vec![1.0, 0.0], bias: vec![0.0] }];
        let v = Mlp { layers, hidden: Activation::Relu, output: Activation::Identity };
        let b = breakdown(&VFunction::network(v), &r);
        assert_eq!(b.receding.transitions, 1);
        assert_eq!(b.receding.failed, 1);
        assert_eq!(b.by_distance[0].failed, 1);
        assert_eq!(b.by_distance[2].failed, 0);
        assert_eq!((b.by_age[0].failed, b.by_age[4].failed), (0, 1));
        assert!((b.median_decrease_ok - 0.1).abs() < 1e-6);
    }
}
