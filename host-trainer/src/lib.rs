//! Host-side training for the monitor: co-learning of the policy and the Twin
//! Neural Lyapunov Function (DDPG/TD3 with a Lyapunov critic), the baselines (TD3, PPO),
//! the C_RoA→radius table, int8 quantization and export of the model bundle.

pub mod agent;
pub mod artifact;
pub mod baseline;
pub mod bench;
pub mod config;
pub mod diagnose;
pub mod env;
pub mod error;
pub mod evaluate;
pub mod export;
pub mod learner;
pub mod log;
pub mod lyapunov;
pub mod nn;
pub mod norm;
pub mod plot;
pub mod postlearn;
pub mod ppo;
pub mod quantize;
pub mod radius;
pub mod replay;
pub mod train;
pub mod v_function;
