//! The training loop: environment steps, updates, CSV log, checkpoints.
//!
//! Each tick computes the actions of all environments, then steps the environments and runs
//! the tick's updates at the same time on two threads (`rayon::join`). The updates sample a
//! replay buffer that does not yet hold this tick's transitions, so the result is the same
//! whichever thread finishes first: a run is a function of its configuration.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, UpdateStats};
use crate::config::{Algo, TrainConfig};
use crate::env::{EnvBatch, EnvSettings, GoalEnv};
use crate::error::{Result, TrainError};
use crate::evaluate::{reach_rate, stack, unstack};
use crate::log::{LogRow, MetricLog};
use crate::nn::Matrix;
use crate::norm::ObsNorm;
use crate::replay::ReplayBuffer;

/// Deterministic evaluation episodes at every log row.
pub const EVAL_EPISODES: usize = 20;

/// Everything a run needs to continue where it stopped.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Trainer {
    /// The run's settings.
    pub config: TrainConfig,
    /// Networks and optimisers.
    pub agent: Agent,
    replay: ReplayBuffer,
    rng: ChaCha8Rng,
    /// Environment steps done.
    pub env_steps: usize,
    update_debt: f64,
    episodes: usize,
    recent_returns: VecDeque<f64>,
    recent_reached: VecDeque<bool>,
    /// Wall seconds spent in earlier segments of this run (before a resume).
    pub elapsed_before: f64,
    sink: Vec<f32>,
    #[serde(skip)]
    envs: Option<EnvBatch>,
}

/// Running means between two log rows.
#[derive(Debug, Default)]
struct Accum {
    n: usize,
    actor_n: usize,
    lyap_n: usize,
    critic: f64,
    q: f64,
    actor: f64,
    risk: f64,
    sat: f64,
    lq: f64,
}

impl Accum {
    fn add(&mut self, s: &UpdateStats) {
        self.n += 1;
        self.critic += f64::from(s.critic_loss);
        self.q += f64::from(s.mean_q);
        if s.actor_loss.is_finite() {
            self.actor_n += 1;
            self.actor += f64::from(s.actor_loss);
        }
        if let Some(t) = s.tnlf {
            self.lyap_n += 1;
            self.risk += f64::from(t.risk.loss);
            self.sat += f64::from(t.risk.satisfied);
            self.lq += f64::from(t.lq_loss);
        }
    }

    fn mean(sum: f64, n: usize) -> f64 {
        if n == 0 { f64::NAN } else { sum / n as f64 }
    }
}

impl Trainer {
    /// A fresh run of TD3 or co-learning.
    ///
    /// # Errors
    /// [`TrainError::Invalid`] if the configuration is out of range or asks for PPO.
    pub fn new(config: TrainConfig) -> Result<Trainer> {
        config.validate()?;
        if config.algo == Algo::Ppo {
            let why = "an off-policy learner: PPO trains with crate::ppo::PpoTrainer";
            return Err(TrainError::Invalid { name: "algo", value: "ppo".into(), why });
        }
        let env = GoalEnv::new(config.robot, EnvSettings::from_config(&config));
        let (od, ad) = (env.obs_dim(), env.action_dim());
        let sink: Vec<f32> = env.sink_obs().iter().map(|&x| x as f32).collect();
        let rest = env.rest_obs(config.lyap_rest_states, config.seed);
        let agent = Agent::new(&config, (od, ad), (&sink, &rest), ObsNorm::identity(od));
        let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
        rng.set_stream(0xac7);
        Ok(Trainer {
            replay: ReplayBuffer::new(od, ad, config.buffer_size),
            agent,
            rng,
            env_steps: 0,
            update_debt: 0.0,
            episodes: 0,
            recent_returns: VecDeque::new(),
            recent_reached: VecDeque::new(),
            elapsed_before: 0.0,
            sink,
            envs: None,
            config,
        })
    }

    /// The raw sink observation.
    pub fn sink(&self) -> &[f32] {
        &self.sink
    }

    /// Writes a checkpoint (postcard) to `path`.
    ///
    /// # Errors
    /// [`TrainError::Checkpoint`] or [`TrainError::Io`] naming the file.
    pub fn save(&self, path: &Path) -> Result<()> {
        save_checkpoint(self, path)
    }

    /// Reads a checkpoint. The episodes in flight when it was written are not in it: the
    /// environments restart at rest, from a stream seeded by the seed and the step count.
    ///
    /// # Errors
    /// [`TrainError::Io`] or [`TrainError::Checkpoint`] naming the file.
    pub fn load(path: &Path) -> Result<Trainer> {
        load_checkpoint(path)
    }

    fn envs(&mut self) -> &mut EnvBatch {
        let (c, steps) = (&self.config, self.env_steps);
        self.envs.get_or_insert_with(|| env_batch(c, steps))
    }

    /// Trains until `config.steps` environment steps, logging to `log` and checkpointing to
    /// `checkpoint` (if given); `progress` is called with the step count after every tick.
    ///
    /// # Errors
    /// Log or checkpoint I/O.
    pub fn run(
        &mut self,
        log: &mut MetricLog,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(usize, &str),
    ) -> Result<()> {
        let mut cadence = Cadence::new(self.env_steps, &self.config);
        let mut acc = Accum::default();
        let mut updates_since = 0usize;
        if self.env_steps == 0 {
            let row = self.log_row(&acc, 0.0, 0.0, 0.0);
            log.write(&row)?;
        }
        while self.env_steps < self.config.steps {
            let k = self.tick(&mut acc);
            updates_since += k;
            if let Some(due) = cadence.log_due(self.env_steps) {
                let row =
                    self.log_row(&acc, due.steps_per_s, updates_since as f64 / due.dt, due.now);
                log.write(&row)?;
                progress(
                    self.env_steps,
                    &format!(
                        "return {:.1} reach {:.2} sat {:.4}",
                        row.eval_return, row.eval_reach, row.lyap_satisfied
                    ),
                );
                (acc, updates_since) = (Accum::default(), 0);
            } else {
                progress(self.env_steps, "");
            }
            if let (Some(path), true) = (checkpoint, cadence.checkpoint_due(self.env_steps)) {
                self.elapsed_before += cadence.elapsed();
                self.save(path)?;
                self.elapsed_before -= cadence.elapsed();
            }
        }
        self.elapsed_before += cadence.elapsed();
        if let Some(path) = checkpoint {
            self.save(path)?;
        }
        Ok(())
    }

    /// One tick: actions, then environment steps alongside updates. Returns the updates done.
    fn tick(&mut self, acc: &mut Accum) -> usize {
        let obs = stack(self.envs().observations());
        let warm = self.env_steps < self.config.start_steps;
        let actions = if warm {
            let ad = self.replay_action_dim();
            let data = (0..obs.rows * ad).map(|_| self.rng.random_range(-1.0f32..1.0)).collect();
            Matrix::from_rows(obs.rows, ad, data)
        } else {
            self.agent.explore(&obs, self.config.expl_noise, &mut self.rng)
        };
        let ready = !warm && self.replay.len() >= self.config.batch_size;
        let mut k = 0;
        if ready {
            self.update_debt += obs.rows as f64 * self.config.update_ratio;
            k = self.update_debt.floor() as usize;
            self.update_debt -= k as f64;
        }
        let actions = unstack(&actions);
        let envs = self.envs.as_mut().expect("created above");
        let (agent, replay, rng) = (&mut self.agent, &self.replay, &mut self.rng);
        let sizes = (self.config.batch_size, self.config.lyap_window);
        let (steps, stats) = rayon::join(
            || envs.step(&actions),
            || (0..k).map(|_| update(agent, replay, rng, sizes)).collect::<Vec<_>>(),
        );
        stats.iter().for_each(|s| acc.add(s));
        let f = |v: &[f64]| v.iter().map(|&x| x as f32).collect::<Vec<f32>>();
        for s in &steps {
            let t = &s.transition;
            self.replay.push(&f(&s.obs), &f(&s.action), t.reward as f32, &f(&t.obs), t.terminal);
            if let Some(r) = s.episode_return {
                self.episodes += 1;
                push_recent(&mut self.recent_returns, r);
                push_recent(&mut self.recent_reached, t.reached);
            }
        }
        let before = self.env_steps;
        self.env_steps += steps.len();
        if before < self.config.start_steps && self.env_steps >= self.config.start_steps {
            self.fit_norm();
        }
        k
    }

    fn replay_action_dim(&self) -> usize {
        self.envs.as_ref().map_or(2, |e| e.envs()[0].action_dim())
    }

    /// Freezes the input scaling on the warm-up transitions.
    fn fit_norm(&mut self) {
        let n = self.replay.len();
        let data: Vec<f32> = (0..n).flat_map(|i| self.replay.obs(i).to_vec()).collect();
        self.agent.set_norm(ObsNorm::fit(&data, self.replay.obs_dim()));
    }

    fn log_row(&self, acc: &Accum, sps: f64, ups: f64, wall: f64) -> LogRow {
        let c = &self.config;
        let eval = reach_rate(
            &self.agent.export_actor(),
            c.robot,
            EnvSettings::from_config(c),
            EVAL_EPISODES,
            c.seed ^ 0xe7a1,
        );
        let mean = |q: &VecDeque<f64>| {
            if q.is_empty() { f64::NAN } else { q.iter().sum::<f64>() / q.len() as f64 }
        };
        let reach = if self.recent_reached.is_empty() {
            f64::NAN
        } else {
            self.recent_reached.iter().filter(|&&r| r).count() as f64
                / self.recent_reached.len() as f64
        };
        LogRow {
            env_steps: self.env_steps,
            updates: self.agent.updates,
            episodes: self.episodes,
            train_return: mean(&self.recent_returns),
            train_reach: reach,
            eval_return: eval.mean_return,
            eval_reach: eval.reach_rate,
            critic_loss: Accum::mean(acc.critic, acc.n),
            mean_q: Accum::mean(acc.q, acc.n),
            actor_loss: Accum::mean(acc.actor, acc.actor_n),
            lyap_risk: Accum::mean(acc.risk, acc.lyap_n),
            lyap_satisfied: Accum::mean(acc.sat, acc.lyap_n),
            lq_loss: Accum::mean(acc.lq, acc.lyap_n),
            alpha_on: self.agent.alpha_on && self.agent.tnlf.is_some(),
            env_steps_per_s: sps,
            updates_per_s: ups,
            wall_s: self.elapsed_before + wall,
        }
    }
}

/// When a training loop writes a log row and a checkpoint: every `log_every` and
/// `checkpoint_every` environment steps (0: never), counted from step 0 also in a resumed run.
pub(crate) struct Cadence {
    start: Instant,
    every: (usize, usize),
    next: (usize, usize),
    /// Environment steps and wall seconds at the last log row.
    last: (usize, f64),
}

/// A log row that is due, with the wall clock since the previous one.
pub(crate) struct LogDue {
    /// Wall seconds since the loop started.
    pub now: f64,
    /// Wall seconds since the previous row (never 0).
    pub dt: f64,
    /// Environment steps per second since the previous row.
    pub steps_per_s: f64,
}

impl Cadence {
    /// The cadence of `config` for a loop that starts at `env_steps`.
    pub(crate) fn new(env_steps: usize, config: &TrainConfig) -> Cadence {
        let every = (config.log_every, config.checkpoint_every);
        let next = |k: usize| env_steps.checked_div(k).map_or(usize::MAX, |q| (q + 1) * k);
        Cadence {
            start: Instant::now(),
            every,
            next: (next(every.0), next(every.1)),
            last: (env_steps, 0.0),
        }
    }

    /// Wall seconds since the loop started.
    pub(crate) fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The log row due at `env_steps`, if one is; the next is measured from it.
    pub(crate) fn log_due(&mut self, env_steps: usize) -> Option<LogDue> {
        if env_steps < self.next.0 {
            return None;
        }
        let now = self.elapsed();
        let dt = (now - self.last.1).max(1e-9);
        let steps_per_s = (env_steps - self.last.0) as f64 / dt;
        self.last = (env_steps, now);
        self.next.0 += self.every.0;
        Some(LogDue { now, dt, steps_per_s })
    }

    /// Whether a checkpoint is due at `env_steps`.
    pub(crate) fn checkpoint_due(&mut self, env_steps: usize) -> bool {
        let due = env_steps >= self.next.1;
        if due {
            self.next.1 += self.every.1;
        }
        due
    }
}

/// Writes `value` (postcard) to `path` through a temporary file, so a crash mid-write leaves
/// the previous checkpoint whole.
///
/// # Errors
/// [`TrainError::Checkpoint`] or [`TrainError::Io`] naming the file.
pub(crate) fn save_checkpoint<T: Serialize>(value: &T, path: &Path) -> Result<()> {
    let bytes = postcard::to_stdvec(value)
        .map_err(|source| TrainError::Checkpoint { path: path.into(), source })?;
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, bytes).map_err(|e| TrainError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| TrainError::io(path, e))
}

/// Reads what [`save_checkpoint`] wrote.
///
/// # Errors
/// [`TrainError::Io`] or [`TrainError::Checkpoint`] naming the file.
pub(crate) fn load_checkpoint<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
    postcard::from_bytes(&bytes)
        .map_err(|source| TrainError::Checkpoint { path: path.into(), source })
}

/// One update on a uniform batch; V and the Lyapunov-Q take a batch of the newest
/// `lyap_window` transitions when that is set.
fn update(
    agent: &mut Agent,
    replay: &ReplayBuffer,
    rng: &mut ChaCha8Rng,
    (n, window): (usize, usize),
) -> UpdateStats {
    let batch = replay.sample(rng, n);
    let recent = (window > 0 && agent.tnlf.is_some()).then(|| replay.sample_recent(rng, n, window));
    agent.update(&batch, recent.as_ref())
}

/// The environments of a run at `env_steps`, from a stream seeded by the seed and the step
/// count (a resumed run restarts its episodes at rest).
pub(crate) fn env_batch(c: &TrainConfig, env_steps: usize) -> EnvBatch {
    let seed = c.seed ^ (env_steps as u64).rotate_left(32);
    EnvBatch::new(c.robot, EnvSettings::from_config(c), c.num_envs, seed)
}

/// Keeps the last 50 finished episodes.
pub(crate) fn push_recent<T>(q: &mut VecDeque<T>, x: T) {
    if q.len() == 50 {
        q.pop_front();
    }
    q.push_back(x);
}

/// Where a run writes: `<out>/train.csv`, `<out>/checkpoint.bin`, `<out>/config.toml`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunDir(pub PathBuf);

impl RunDir {
    /// The metric log.
    pub fn log(&self) -> PathBuf {
        self.0.join("train.csv")
    }

    /// The checkpoint.
    pub fn checkpoint(&self) -> PathBuf {
        self.0.join("checkpoint.bin")
    }

    /// The configuration, as run.
    pub fn config(&self) -> PathBuf {
        self.0.join("config.toml")
    }
}
