//! The replay buffer: flat `f32` arrays, overwritten oldest first.

use rand::{Rng, RngCore};
use serde::{Deserialize, Serialize};

use crate::nn::Matrix;

/// A sampled minibatch, one row per transition.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// Observations `s`.
    pub obs: Matrix,
    /// Actions `a`.
    pub action: Matrix,
    /// Rewards, one column.
    pub reward: Matrix,
    /// Next observations `s′`.
    pub next_obs: Matrix,
    /// 1 where `s′` is terminal (arrival), else 0; one column.
    pub terminal: Matrix,
}

/// Fixed-capacity ring of transitions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReplayBuffer {
    obs_dim: usize,
    action_dim: usize,
    capacity: usize,
    len: usize,
    head: usize,
    obs: Vec<f32>,
    action: Vec<f32>,
    reward: Vec<f32>,
    next_obs: Vec<f32>,
    terminal: Vec<f32>,
}

impl ReplayBuffer {
    /// An empty buffer; memory grows with use up to `capacity` transitions.
    pub fn new(obs_dim: usize, action_dim: usize, capacity: usize) -> ReplayBuffer {
        ReplayBuffer {
            obs_dim,
            action_dim,
            capacity,
            len: 0,
            head: 0,
            obs: Vec::new(),
            action: Vec::new(),
            reward: Vec::new(),
            next_obs: Vec::new(),
            terminal: Vec::new(),
        }
    }

    /// Stored transitions.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Adds one transition, replacing the oldest when full.
    ///
    /// # Panics
    /// If a slice length differs from the buffer's dimensions.
    pub fn push(
        &mut self,
        obs: &[f32],
        action: &[f32],
        reward: f32,
        next_obs: &[f32],
        terminal: bool,
    ) {
        assert_eq!(obs.len(), self.obs_dim, "observation length");
        assert_eq!(next_obs.len(), self.obs_dim, "next observation length");
        assert_eq!(action.len(), self.action_dim, "action length");
        let t = if terminal { 1.0 } else { 0.0 };
        if self.len < self.capacity {
            self.obs.extend_from_slice(obs);
            self.action.extend_from_slice(action);
            self.reward.push(reward);
            self.next_obs.extend_from_slice(next_obs);
            self.terminal.push(t);
            self.len += 1;
        } else {
            let i = self.head;
            let (o, a) = (self.obs_dim, self.action_dim);
            self.obs[i * o..(i + 1) * o].copy_from_slice(obs);
            self.action[i * a..(i + 1) * a].copy_from_slice(action);
            self.reward[i] = reward;
            self.next_obs[i * o..(i + 1) * o].copy_from_slice(next_obs);
            self.terminal[i] = t;
        }
        self.head = (self.head + 1) % self.capacity;
    }

    /// Observation `i` (in storage order).
    pub fn obs(&self, i: usize) -> &[f32] {
        &self.obs[i * self.obs_dim..(i + 1) * self.obs_dim]
    }

    /// `n` transitions drawn uniformly with replacement.
    ///
    /// # Panics
    /// If the buffer is empty.
    pub fn sample(&self, rng: &mut dyn RngCore, n: usize) -> Batch {
        assert!(self.len > 0, "sampling an empty replay buffer");
        let idx: Vec<usize> = (0..n).map(|_| rng.random_range(0..self.len)).collect();
        self.gather(&idx)
    }

    /// `n` transitions drawn uniformly with replacement from the newest `window` (all when
    /// fewer are stored).
    ///
    /// # Panics
    /// If the buffer is empty or `window` is 0.
    pub fn sample_recent(&self, rng: &mut dyn RngCore, n: usize, window: usize) -> Batch {
        assert!(self.len > 0 && window > 0, "sampling an empty window");
        let w = window.min(self.len);
        let newest = self.head + self.capacity - 1;
        let idx: Vec<usize> =
            (0..n).map(|_| (newest - rng.random_range(0..w)) % self.capacity).collect();
        self.gather(&idx)
    }

    /// The transitions at `idx`, in that order.
    pub fn gather(&self, idx: &[usize]) -> Batch {
        let (o, a) = (self.obs_dim, self.action_dim);
        let rows = |src: &[f32], w: usize| {
            let mut data = Vec::with_capacity(idx.len() * w);
            for &i in idx {
                data.extend_from_slice(&src[i * w..(i + 1) * w]);
            }
            Matrix::from_rows(idx.len(), w, data)
        };
        Batch {
            obs: rows(&self.obs, o),
            action: rows(&self.action, a),
            reward: rows(&self.reward, 1),
            next_obs: rows(&self.next_obs, o),
            terminal: rows(&self.terminal, 1),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ring_overwrites_oldest() {
        let mut b = ReplayBuffer::new(1, 1, 3);
        for k in 0..5 {
            let x = k as f32;
            b.push(&[x], &[x], x, &[x + 1.0], k == 4);
        }
        assert_eq!(b.len(), 3);
        let all = b.gather(&[0, 1, 2]);
        assert_eq!(all.obs.data, vec![3.0, 4.0, 2.0]);
        assert_eq!(all.next_obs.data, vec![4.0, 5.0, 3.0]);
        assert_eq!(all.terminal.data, vec![0.0, 1.0, 0.0]);
    }

    #[test]
    fn recent_window_holds_only_the_newest() {
        use rand::SeedableRng;
        let mut b = ReplayBuffer::new(1, 1, 4);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        b.push(&[0.0], &[0.0], 0.0, &[1.0], false);
        assert_eq!(b.sample_recent(&mut rng, 8, 2).obs.data, vec![0.0; 8]);
        for k in 1..7 {
            b.push(&[k as f32], &[0.0], 0.0, &[1.0], false);
        }
        let got = b.sample_recent(&mut rng, 200, 2).obs.data;
        assert!(got.iter().all(|&x| x == 5.0 || x == 6.0), "{got:?}");
        assert!(got.contains(&5.0) && got.contains(&6.0));
    }
}
