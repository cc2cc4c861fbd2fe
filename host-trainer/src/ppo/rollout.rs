//! One rollout of the parallel environments, and its GAE(λ) advantages.
//!
//! Rows are stored tick by tick: row `t · lanes + i` is environment `i` at tick `t`. Every row
//! keeps its true next observation (also when the environment was reset after it), so
//! bootstrapping never reads across an episode boundary:
//! `δ = r + γ·(1 − terminal)·V(s′) − V(s)` and `A = δ + γλ·(1 − cut)·A_next`, where `cut`
//! marks the last row of a trace (the episode ended, by arrival, collision or truncation, or
//! the environment restarted on a resume). A truncated step is cut but not terminal: it
//! bootstraps from `V(s′)`. The last tick of a rollout is cut too, bootstrapped from `V(s′)`.

use serde::{Deserialize, Serialize};

use crate::env::BatchStep;
use crate::nn::Matrix;

/// What [`gae`] needs per row.
#[derive(Debug, Clone, Copy)]
pub struct GaeInputs<'a> {
    /// Rewards.
    pub reward: &'a [f32],
    /// `V(s)`.
    pub value: &'a [f32],
    /// `V(s′)` of the true next observation.
    pub next_value: &'a [f32],
    /// No bootstrapping from `s′`.
    pub terminal: &'a [bool],
    /// The trace ends after this row.
    pub cut: &'a [bool],
}

/// GAE(λ) advantages and the value targets `A + V(s)` of a tick-major rollout of `lanes`
/// environments (module docs).
///
/// # Panics
/// If the slices differ in length or are not a whole number of ticks.
pub fn gae(x: &GaeInputs<'_>, lanes: usize, gamma: f32, lambda: f32) -> (Vec<f32>, Vec<f32>) {
    let n = x.reward.len();
    let lens = [x.value.len(), x.next_value.len(), x.terminal.len(), x.cut.len()];
    assert!(lens.iter().all(|&k| k == n), "one value per row");
    assert!(lanes > 0 && n.is_multiple_of(lanes), "{n} rows are not ticks of {lanes} lanes");
    let mut adv = vec![0.0f32; n];
    for row in (0..n).rev() {
        let bootstrap = if x.terminal[row] { 0.0 } else { gamma * x.next_value[row] };
        let delta = x.reward[row] + bootstrap - x.value[row];
        let next = row + lanes;
        let carry = if x.cut[row] || next >= n { 0.0 } else { gamma * lambda * adv[next] };
        adv[row] = delta + carry;
    }
    let returns = adv.iter().zip(x.value).map(|(a, v)| a + v).collect();
    (adv, returns)
}

/// The transitions of the current rollout, raw observations.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Rollout {
    /// Environments per tick.
    pub lanes: usize,
    /// `s`, flat rows.
    pub obs: Vec<f32>,
    /// The sampled action (before clipping), flat rows.
    pub action: Vec<f32>,
    /// `log π(a | s)` when sampled.
    pub log_prob: Vec<f32>,
    /// Rewards.
    pub reward: Vec<f32>,
    /// True next observations, flat rows.
    pub next_obs: Vec<f32>,
    /// No bootstrapping.
    pub terminal: Vec<bool>,
    /// The trace ends after this row.
    pub cut: Vec<bool>,
}

impl Rollout {
    /// An empty rollout of `lanes` environments.
    pub fn new(lanes: usize) -> Rollout {
        Rollout { lanes, ..Rollout::default() }
    }

    /// Rows stored.
    pub fn len(&self) -> usize {
        self.reward.len()
    }

    /// Whether no row is stored.
    pub fn is_empty(&self) -> bool {
        self.reward.is_empty()
    }

    /// Ticks stored.
    pub fn ticks(&self) -> usize {
        self.len() / self.lanes.max(1)
    }

    /// Appends one environment's step with the action as sampled (before the environment
    /// clipped it: the log-likelihood belongs to it); call once per environment per tick, in
    /// lane order.
    pub fn push(&mut self, step: &BatchStep, action: &[f32], log_prob: f32) {
        let t = &step.transition;
        self.obs.extend(step.obs.iter().map(|&x| x as f32));
        self.action.extend_from_slice(action);
        self.log_prob.push(log_prob);
        self.reward.push(t.reward as f32);
        self.next_obs.extend(t.obs.iter().map(|&x| x as f32));
        self.terminal.push(t.terminal);
        self.cut.push(t.done);
    }

    /// Ends every lane's trace at the last stored tick: the environments restart (resume).
    pub fn cut_last_tick(&mut self) {
        let n = self.cut.len();
        self.cut[n.saturating_sub(self.lanes)..].fill(true);
    }

    /// Empties the rollout, keeping its allocations.
    pub fn clear(&mut self) {
        self.obs.clear();
        self.action.clear();
        self.log_prob.clear();
        self.reward.clear();
        self.next_obs.clear();
        self.terminal.clear();
        self.cut.clear();
    }

    /// The rows `idx` of a flat table of `width`-wide rows, as a matrix.
    pub fn gather(table: &[f32], width: usize, idx: &[usize]) -> Matrix {
        let data = idx.iter().flat_map(|&i| &table[i * width..(i + 1) * width]).copied().collect();
        Matrix::from_rows(idx.len(), width, data)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &[f32], b: &[f32]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6)
    }

    /// One lane, three steps; `end` says how the last one ends.
    fn three_steps(terminal: bool, cut: bool) -> Vec<f32> {
        let x = GaeInputs {
            reward: &[1.0, 0.0, 2.0],
            value: &[0.5, 0.25, 1.0],
            next_value: &[0.25, 1.0, 4.0],
            terminal: &[false, false, terminal],
            cut: &[false, false, cut],
        };
        gae(&x, 1, 0.5, 0.5).0
    }

    #[test]
    fn terminal_steps_do_not_bootstrap_and_truncated_ones_do() {
        // δ = r + γV(s′)(1 − terminal) − V(s); A = δ + γλ A_next.
        let d1 = 1.0 + 0.5 * 0.25 - 0.5;
        let d2 = 0.5 * 1.0 - 0.25;
        let terminal = 2.0 - 1.0;
        let truncated = 2.0 + 0.5 * 4.0 - 1.0;
        for (last, adv) in
            [(terminal, three_steps(true, true)), (truncated, three_steps(false, true))]
        {
            let a2 = d2 + 0.25 * last;
            assert!(close(&adv, &[d1 + 0.25 * a2, a2, last]), "{adv:?}");
        }
        // The rollout's last row needs no cut flag: nothing follows it.
        assert!(close(&three_steps(false, false), &three_steps(false, true)));
    }

    #[test]
    fn a_cut_stops_the_trace_and_lanes_stay_apart() {
        // Two lanes, two ticks; lane 0 ends its episode at tick 0, lane 1 does not.
        let x = GaeInputs {
            reward: &[1.0, 10.0, 100.0, 1000.0],
            value: &[0.0; 4],
            next_value: &[0.0; 4],
            terminal: &[true, false, false, false],
            cut: &[true, false, false, false],
        };
        let (adv, returns) = gae(&x, 2, 0.5, 1.0);
        assert!(close(&adv, &[1.0, 10.0 + 0.5 * 1000.0, 100.0, 1000.0]), "{adv:?}");
        assert!(close(&returns, &adv));
    }

    #[test]
    fn resume_cuts_the_last_tick() {
        let mut r = Rollout::new(2);
        r.cut = vec![false, true, false, false];
        r.cut_last_tick();
        assert_eq!(r.cut, vec![false, true, true, true]);
    }
}
