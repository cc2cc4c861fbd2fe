//! The board's imperfections, and the metrics over episodes.

use monitor_core::{Point, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_harness::analytic::{search_config, sweeping_model};
use sim_harness::board::{Board, BoardMonitor, Hardware};
use sim_harness::metrics::{EpisodeResult, Outcome, Summary};
use sim_harness::robot::{RobotKind, make_robot};

fn board_run(hardware: Hardware, periods: usize) -> (Vec<[f64; 2]>, Vec<Status>) {
    let arrays = sweeping_model(3.0).unwrap();
    let model = arrays.view();
    let mut monitor = BoardMonitor::new(&model, search_config(RobotKind::Sweeping)).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let mut robot = make_robot(RobotKind::Sweeping);
    robot.reset(&mut ChaCha8Rng::seed_from_u64(0), [0.0, 0.0]);
    let mut board = Board::new(robot, monitor, &[[1.0, 1.0]], hardware, 7);
    let mut positions = Vec::new();
    let mut statuses = Vec::new();
    for _ in 0..periods {
        statuses.push(board.period().decision.status);
        positions.push(board.robot().position());
    }
    (positions, statuses)
}

#[test]
fn saturation_limits_every_actuator() {
    let (free, _) = board_run(Hardware::default(), 50);
    let (limited, _) = board_run(Hardware { saturation: 0.5, ..Hardware::default() }, 50);
    let step = |p: &[[f64; 2]]| p.windows(2).map(|w| (w[1][0] - w[0][0]).abs()).fold(0.0, f64::max);
    assert!(step(&limited) <= 0.005 + 1e-12);
    assert!(step(&free) > 0.009);
}

#[test]
fn noise_and_dropout_are_seeded() {
    let noisy = Hardware { position_noise: 0.01, dropout: 0.3, ..Hardware::default() };
    assert_eq!(board_run(noisy, 100), board_run(noisy, 100));
    assert_ne!(board_run(noisy, 100).0, board_run(Hardware::default(), 100).0);
}

#[test]
fn dropped_frames_leave_the_monitor_on_stale_data() {
    // Every frame after the first is lost: the monitor keeps seeing the start,
    // so its sink stops where the goal vector leaves its quantization range,
    // and it holds there, while with fresh frames the robot arrives.
    let (_, stale) = board_run(Hardware { dropout: 1.0, ..Hardware::default() }, 300);
    assert_eq!(stale.last(), Some(&Status::Hold));
    assert!(!stale.contains(&Status::Reached));
    let (_, fresh) = board_run(Hardware::default(), 300);
    assert_eq!(fresh.last(), Some(&Status::Reached));
}

#[test]
fn summary_follows_the_paper() {
    let result = |outcome, steps| EpisodeResult {
        episode: 0,
        seed: 0,
        outcome,
        steps,
        holds: 1,
        faults: 0,
        path_length: 1.0,
        map_rejected_draws: 0,
        planner_margin: 0.0,
    };
    let results = [
        result(Outcome::Reached, 100),
        result(Outcome::Reached, 200),
        result(Outcome::Collision, 50),
        result(Outcome::PlanFailed, 0),
    ];
    let s = Summary::of(&results);
    assert_eq!(s.episodes, 4);
    assert!((s.safety_violation - 0.25).abs() < 1e-12);
    assert!((s.reach_rate - 0.5).abs() < 1e-12);
    assert!((s.steps_mean - 150.0).abs() < 1e-12);
    assert!((s.steps_std - 50.0).abs() < 1e-12);
    assert_eq!(s.plan_failures, 1);
    assert!((s.hold_fraction - 4.0 / 350.0).abs() < 1e-12);
}
