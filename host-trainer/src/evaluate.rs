//! Measurements of a trained controller: reach rate, and the Lyapunov quality of Table III.
//!
//! Both run the deterministic policy as it ships (raw observation in, tanh action out) on
//! [`EnvBatch`]es stepped in lock-step, so a result depends on the seed only.

use serde::{Deserialize, Serialize};
use sim_harness::robot::RobotKind;

use crate::env::{EnvBatch, EnvSettings};
use crate::nn::{Matrix, Mlp};
use crate::v_function::VFunction;

/// Stacks raw observations into one batch.
pub fn stack(obs: &[Vec<f64>]) -> Matrix {
    let cols = obs.first().map_or(0, Vec::len);
    let data = obs.iter().flat_map(|o| o.iter().map(|&x| x as f32)).collect();
    Matrix::from_rows(obs.len(), cols, data)
}

/// Rows of `m` as `f64` vectors.
pub fn unstack(m: &Matrix) -> Vec<Vec<f64>> {
    (0..m.rows).map(|r| m.row(r).iter().map(|&x| f64::from(x)).collect()).collect()
}

/// Result of [`reach_rate`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReachSummary {
    /// Episodes run.
    pub episodes: usize,
    /// Fraction that reached the goal.
    pub reach_rate: f64,
    /// Mean undiscounted return.
    pub mean_return: f64,
    /// Mean steps of the episodes that reached.
    pub mean_steps_reached: f64,
}

/// Runs `episodes` episodes from rest towards goals of the training distribution (no chaining),
/// `lanes` at a time.
pub fn reach_rate(
    policy: &Mlp,
    robot: RobotKind,
    settings: EnvSettings,
    episodes: usize,
    seed: u64,
) -> ReachSummary {
    let mut s = settings;
    s.goals.chain_prob = 0.0;
    let lanes = episodes.clamp(1, 100);
    let mut batch = EnvBatch::new(robot, s, lanes, seed);
    let mut steps = vec![0usize; lanes];
    let (mut done, mut reached, mut ret, mut steps_reached) = (0usize, 0usize, 0.0f64, 0usize);
    // Each lane runs its share of the episodes so the count is exact and the seed decides all.
    let quota: Vec<usize> =
        (0..lanes).map(|i| episodes / lanes + usize::from(i < episodes % lanes)).collect();
    let mut finished = vec![0usize; lanes];
    while done < episodes {
        let actions = unstack(&policy.forward(&stack(batch.observations())));
        for (i, step) in batch.step(&actions).into_iter().enumerate() {
            if finished[i] >= quota[i] {
                continue;
            }
            steps[i] += 1;
            if let Some(r) = step.episode_return {
                finished[i] += 1;
                done += 1;
                ret += r;
                if step.transition.reached {
                    reached += 1;
                    steps_reached += steps[i];
                }
                steps[i] = 0;
            }
        }
    }
    ReachSummary {
        episodes,
        reach_rate: reached as f64 / episodes as f64,
        mean_return: ret / episodes as f64,
        mean_steps_reached: if reached > 0 {
            steps_reached as f64 / reached as f64
        } else {
            f64::NAN
        },
    }
}

/// Transitions `(s, a, s′)` of the deterministic policy, with goal chaining as in training.
#[derive(Debug, Clone, PartialEq)]
pub struct Rollouts {
    /// `s`, one row each.
    pub obs: Matrix,
    /// `a`.
    pub action: Matrix,
    /// `s′`.
    pub next_obs: Matrix,
    /// Steps of its episode (or chained goal) taken before `s`.
    pub age: Vec<u32>,
}

/// Collects `n` transitions of `policy` on 50 lanes.
pub fn collect(
    policy: &Mlp,
    robot: RobotKind,
    settings: EnvSettings,
    n: usize,
    seed: u64,
) -> Rollouts {
    let lanes = 50.min(n.max(1));
    let mut batch = EnvBatch::new(robot, settings, lanes, seed);
    let (mut obs, mut act, mut next) = (Vec::new(), Vec::new(), Vec::new());
    let (mut age, mut lane_age) = (Vec::with_capacity(n), vec![0u32; lanes]);
    let mut count = 0;
    while count < n {
        let actions = unstack(&policy.forward(&stack(batch.observations())));
        for (lane, step) in batch.step(&actions).into_iter().enumerate() {
            if count == n {
                break;
            }
            age.push(lane_age[lane]);
            lane_age[lane] = if step.transition.done { 0 } else { lane_age[lane] + 1 };
            obs.extend(step.obs.iter().map(|&x| x as f32));
            act.extend(step.action.iter().map(|&x| x as f32));
            next.extend(step.transition.obs.iter().map(|&x| x as f32));
            count += 1;
        }
    }
    let (od, ad) = (obs.len() / n.max(1), act.len() / n.max(1));
    Rollouts {
        obs: Matrix::from_rows(n, od, obs),
        action: Matrix::from_rows(n, ad, act),
        next_obs: Matrix::from_rows(n, od, next),
        age,
    }
}

/// Table III's numbers for one V on one set of transitions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LyapunovQuality {
    /// Transitions evaluated.
    pub transitions: usize,
    /// Fraction with `V(s) > 0`.
    pub positive_s: f64,
    /// Fraction with `V(s′) > 0`.
    pub positive_next: f64,
    /// Fraction with `V(s′) − V(s) < 0`.
    pub decrease: f64,
    /// Fraction satisfying all three (Table III).
    pub satisfied: f64,
    /// `|V(s_o)|` of the network as saved.
    pub abs_v_sink: f64,
}

/// Evaluates `v` (raw observations in, as saved) on `rollouts`; `sink` is the raw sink.
pub fn lyapunov_quality(v: &VFunction, rollouts: &Rollouts, sink: &[f32]) -> LyapunovQuality {
    let values = |m: &Matrix| v.forward(m).data;
    let at_sink = values(&Matrix::from_rows(1, sink.len(), sink.to_vec()))[0];
    quality_of(&values(&rollouts.obs), &values(&rollouts.next_obs), at_sink)
}

/// Table III's numbers from V at every `s` (`vs`) and `s′` (`vn`), and at the sink.
pub fn quality_of(vs: &[f32], vn: &[f32], at_sink: f32) -> LyapunovQuality {
    let (mut ps, mut pn, mut dec, mut all) = (0usize, 0usize, 0usize, 0usize);
    for (&a, &b) in vs.iter().zip(vn) {
        let (p1, p2, d) = (a > 0.0, b > 0.0, b - a < 0.0);
        ps += usize::from(p1);
        pn += usize::from(p2);
        dec += usize::from(d);
        all += usize::from(p1 && p2 && d);
    }
    let n = vs.len().min(vn.len());
    let f = |k: usize| k as f64 / n.max(1) as f64;
    LyapunovQuality {
        transitions: n,
        positive_s: f(ps),
        positive_next: f(pn),
        decrease: f(dec),
        satisfied: f(all),
        abs_v_sink: f64::from(at_sink.abs()),
    }
}

/// Per-dimension statistics of visited observations (the quantizer's input box).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObsBox {
    /// Observations summarised.
    pub samples: usize,
    /// Minimum per dimension.
    pub min: Vec<f32>,
    /// Maximum per dimension.
    pub max: Vec<f32>,
    /// 0.1th percentile.
    pub p0_1: Vec<f32>,
    /// 1st percentile.
    pub p1: Vec<f32>,
    /// 99th percentile.
    pub p99: Vec<f32>,
    /// 99.9th percentile.
    pub p99_9: Vec<f32>,
}

impl ObsBox {
    /// Statistics of the rows of `obs`.
    pub fn of(obs: &Matrix) -> ObsBox {
        let mut cols: Vec<Vec<f32>> = vec![Vec::with_capacity(obs.rows); obs.cols];
        for r in 0..obs.rows {
            for (c, &x) in obs.row(r).iter().enumerate() {
                cols[c].push(x);
            }
        }
        cols.iter_mut().for_each(|c| c.sort_by(f32::total_cmp));
        let q = |p: f64| -> Vec<f32> {
            cols.iter().map(|c| c[((c.len() - 1) as f64 * p).round() as usize]).collect()
        };
        ObsBox {
            samples: obs.rows,
            min: q(0.0),
            max: q(1.0),
            p0_1: q(0.001),
            p1: q(0.01),
            p99: q(0.99),
            p99_9: q(0.999),
        }
    }
}
