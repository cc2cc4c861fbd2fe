//! The board's imperfections, and the metrics over episodes.

use monitor_core::{Checks, Point, Status};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use sim_harness::analytic::{search_config, sweeping_model};
use sim_harness::board::{Board, BoardMonitor, DropoutMode, Hardware, Stuck, StuckSensor};
use sim_harness::metrics::{EpisodeResult, Outcome, Summary};
use sim_harness::robot::{RobotKind, make_robot};

fn board_run(hardware: Hardware, periods: usize) -> (Vec<[f64; 2]>, Vec<Status>) {
    board_run_with(hardware, periods, Checks::DEFAULT)
}

fn board_run_with(
    hardware: Hardware,
    periods: usize,
    checks: Checks,
) -> (Vec<[f64; 2]>, Vec<Status>) {
    let arrays = sweeping_model(3.0).unwrap();
    let model = arrays.view();
    let mut monitor = BoardMonitor::new(&model, search_config(RobotKind::Sweeping)).unwrap();
    monitor.set_checks(checks).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(2.0, 0.0)]).unwrap();
    let mut robot = make_robot(RobotKind::Sweeping);
    robot.reset(&mut ChaCha8Rng::seed_from_u64(0), [0.0, 0.0]);
    let mut board = Board::new(robot, monitor, &[[1.0, 1.0]], hardware, 7).unwrap();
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
fn nan_frames_fault_and_stale_frames_do_not() {
    let nan = Hardware { dropout: 0.5, dropout_mode: DropoutMode::Nan, ..Hardware::default() };
    let (_, statuses) = board_run(nan, 200);
    let faults = statuses.iter().filter(|s| matches!(s, Status::Fault(_))).count();
    assert!((60..140).contains(&faults), "{faults} faulted periods of 200");
    let (_, stale) = board_run(Hardware { dropout: 0.5, ..Hardware::default() }, 200);
    assert!(!stale.iter().any(|s| matches!(s, Status::Fault(_))));
    // Both modes drop the same frames: the fault pattern is the stale one's.
    assert_eq!(board_run(nan, 200), board_run(nan, 200));
}

#[test]
fn a_control_delay_shifts_the_motion_by_whole_periods() {
    let (free, _) = board_run(Hardware::default(), 60);
    for delay in [1, 2] {
        let (late, _) = board_run(Hardware { delay, ..Hardware::default() }, 60);
        // The first `delay` periods apply the zero action.
        assert!(late[..delay].iter().all(|p| *p == [0.0, 0.0]), "{:?}", &late[..3]);
        assert_ne!(late[delay], [0.0, 0.0]);
        // The first applied action is the one decided at period 0.
        assert_eq!(late[delay], free[0]);
    }
}

#[test]
fn an_offset_misleads_the_monitor_and_a_stuck_position_stops_the_robot() {
    // Read 5 cm ahead: the monitor stops the robot 5 cm short of the goal.
    let offset = Hardware { position_offset: [0.05, 0.0], ..Hardware::default() };
    let (track, statuses) = board_run(offset, 400);
    assert_eq!(statuses.last(), Some(&Status::Reached));
    let end = track.last().unwrap();
    assert!(end[0] < 2.0 - 0.05 + 0.1 && end[0] > 1.8, "{end:?}");
    // The position reading sticks at period 20. Without the checks the robot
    // drives on blind past the 2 m goal the monitor never sees it reach.
    let stuck = Stuck { sensor: StuckSensor::Position, from: 20 };
    let stuck = Hardware { stuck: Some(stuck), ..Hardware::default() };
    let (blind, statuses) = board_run_with(stuck, 400, Checks::OFF);
    assert!(!statuses.contains(&Status::Reached));
    assert!(blind.last().unwrap()[0] > 2.0, "{:?}", blind.last());
    // With them the repeated reading stops it, for good, `frozen_steps`
    // periods after the sensor froze.
    let (stopped, statuses) = board_run(stuck, 400);
    let alarm = 20 + usize::from(Checks::DEFAULT.frozen_steps);
    assert!(statuses[..20].iter().all(|s| *s == Status::Tracking), "{statuses:?}");
    assert!(statuses[alarm..].iter().all(|s| *s == Status::Hold), "{statuses:?}");
    assert!(stopped[alarm..].iter().all(|p| *p == stopped[alarm]), "{:?}", stopped.last());
    // The sweeping robot has no other sensor: a stuck intrinsic changes nothing.
    let intrinsic = Stuck { sensor: StuckSensor::Intrinsic, from: 20 };
    let with = board_run(Hardware { stuck: Some(intrinsic), ..Hardware::default() }, 100);
    assert_eq!(with, board_run(Hardware::default(), 100));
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
        lyapunov_alarms: 0,
        circle_alarms: 0,
        frozen_alarms: 0,
        first_alarm: None,
        path_length: 1.0,
        map_rejected_draws: 0,
        planner_margin: 0.0,
        passage: None,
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

#[test]
fn a_position_filter_needs_a_gain_in_range() {
    use sim_harness::estimator::FilterError;
    let arrays = sweeping_model(3.0).unwrap();
    let model = arrays.view();
    let board = |kind, gain| {
        let monitor = BoardMonitor::new(&model, search_config(RobotKind::Sweeping)).unwrap();
        let hardware = Hardware { position_filter: Some(gain), ..Hardware::default() };
        Board::new(make_robot(kind), monitor, &[], hardware, 0).map(|_| ())
    };
    assert_eq!(board(RobotKind::Sweeping, 0.1), Ok(()));
    assert_eq!(board(RobotKind::Point, 0.0), Err(FilterError::Gain(0.0)));
    assert_eq!(board(RobotKind::Point, 0.1), Ok(()));
}

#[test]
fn the_estimate_follows_the_applied_action_through_delay_and_saturation() {
    // On noise-free readings an estimate carried by the action the robot received is the
    // reading itself, so the monitor drives as it does on the raw reading; one carried by the
    // action decided this period, or before saturation, runs ahead of the robot.
    for hardware in [
        Hardware { delay: 2, ..Hardware::default() },
        Hardware { saturation: 0.5, ..Hardware::default() },
    ] {
        let (raw, raw_statuses) = board_run(hardware, 150);
        let filtered = Hardware { position_filter: Some(0.05), ..hardware };
        let (estimated, statuses) = board_run(filtered, 150);
        assert_eq!(statuses, raw_statuses);
        for (a, b) in raw.iter().zip(&estimated) {
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9, "{a:?} {b:?}");
        }
    }
}

/// Steps of a noisy point drive to a waypoint 1.5 m ahead on which the monitor alarmed, and
/// the distance covered. The heading drawn by seed 2 lets a clean drive arrive without an
/// alarm (seeds 0 and 4 start with a turn whose V rise holds the robot, noise or not).
fn noisy_point_drive(position_filter: Option<f64>) -> (usize, f64) {
    let path = sim_harness::shipped::default_bundle(RobotKind::Point);
    let bundle = sim_harness::shipped::load(&path, RobotKind::Point, 2.0).unwrap();
    let model = bundle.arrays.view();
    let mut monitor = BoardMonitor::new(&model, search_config(RobotKind::Point)).unwrap();
    // The checks of Table I's noisy cells.
    monitor.set_checks(Checks { v_rise_bounds: 4.0, ..Checks::DEFAULT }).unwrap();
    monitor.set_path(&[Point::new(0.0, 0.0), Point::new(1.5, 0.0)]).unwrap();
    let mut robot = make_robot(RobotKind::Point);
    robot.reset(&mut ChaCha8Rng::seed_from_u64(2), [0.0, 0.0]);
    let hardware = Hardware {
        position_noise: 0.05,
        sensor_noise: 0.02,
        position_filter,
        ..Hardware::default()
    };
    let mut board = Board::new(robot, monitor, &[], hardware, 3).unwrap();
    let alarmed = (0..300).filter(|_| !board.period().telemetry.alarms.is_empty()).count();
    (alarmed, board.robot().position()[0])
}

#[test]
fn the_monitor_reads_the_position_estimate() {
    let (raw_alarms, raw_x) = noisy_point_drive(None);
    let (alarms, x) = noisy_point_drive(Some(0.05));
    assert!(alarms * 10 < raw_alarms, "{alarms} alarmed steps filtered, {raw_alarms} raw");
    assert!(x > 1.4 && raw_x < 1.0, "the filtered drive reached x = {x}, the raw one {raw_x}");
}
