//! A fixed replay buffer and an agent for timing updates (the criterion bench and
//! `host-trainer bench`).

use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::agent::Agent;
use crate::config::TrainConfig;
use crate::env::EnvSettings;
use crate::env::GoalEnv;
use crate::norm::ObsNorm;
use crate::replay::ReplayBuffer;

/// An agent and 10 000 transitions of random actions to sample its batches from.
#[derive(Debug)]
pub struct UpdateBench {
    agent: Agent,
    replay: ReplayBuffer,
    rng: ChaCha8Rng,
    batch_size: usize,
}

impl UpdateBench {
    /// Networks and batch size of `config`; α is applied from the first update so that every
    /// timed policy step includes the Lyapunov-Q term.
    pub fn new(config: &TrainConfig) -> UpdateBench {
        let config = &TrainConfig { alpha_gate: false, ..config.clone() };
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        let mut env = GoalEnv::new(config.robot, EnvSettings::from_config(config));
        let (od, ad) = (env.obs_dim(), env.action_dim());
        let mut replay = ReplayBuffer::new(od, ad, 10_000);
        let mut obs = env.reset(&mut rng);
        while replay.len() < 10_000 {
            let a: Vec<f64> = (0..ad).map(|_| rng.random_range(-1.0..1.0)).collect();
            let t = env.step(&a);
            let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
            replay.push(&f(&obs), &f(&a), t.reward as f32, &f(&t.obs), t.reached);
            obs = if t.done { env.reset(&mut rng) } else { t.obs };
        }
        let sink: Vec<f32> = env.sink_obs().iter().map(|&x| x as f32).collect();
        let rest = env.rest_obs(config.lyap_rest_states, config.seed);
        let agent = Agent::new(config, (od, ad), (&sink, &rest), ObsNorm::identity(od));
        UpdateBench { agent, replay, rng, batch_size: config.batch_size }
    }

    /// One sampled batch and one update.
    pub fn step(&mut self) {
        let batch = self.replay.sample(&mut self.rng, self.batch_size);
        std::hint::black_box(self.agent.update(&batch, None));
    }

    /// Updates per second over `iters` updates after `iters / 10` of warm-up.
    pub fn updates_per_second(&mut self, iters: usize) -> f64 {
        for _ in 0..iters / 10 {
            self.step();
        }
        let t = Instant::now();
        for _ in 0..iters {
            self.step();
        }
        iters as f64 / t.elapsed().as_secs_f64()
    }
}
