//! The whole monitor, end to end: the sweeping robot's exact model through
//! monitor-core, the board and the planner, on seeded hazard maps.

use monitor_core::Checks;
use sim_harness::analytic::{SWEEPING_PLANNER_MARGIN, search_config, sweeping_model};
use sim_harness::board::Hardware;
use sim_harness::episode::EpisodeConfig;
use sim_harness::evaluation::evaluate;
use sim_harness::map::Level;
use sim_harness::metrics::{Outcome, Summary};
use sim_harness::planner::Algorithm;
use sim_harness::robot::RobotKind;

fn config(level: Level) -> EpisodeConfig {
    EpisodeConfig {
        map: None,
        robot: RobotKind::Sweeping,
        level,
        algorithm: Algorithm::RrtStar,
        planner_margin: Some(SWEEPING_PLANNER_MARGIN),
        planner_room: Some(sim_harness::shipped::planner_room(RobotKind::Sweeping)),
        hardware: Hardware::default(),
        search: search_config(RobotKind::Sweeping),
        checks: Checks::DEFAULT,
    }
}

fn run(level: Level, episodes: usize) -> Summary {
    let bound = level.half_extent(RobotKind::Sweeping) as f32 + 1.0;
    let arrays = sweeping_model(bound).unwrap();
    let model = arrays.view();
    let evaluation = evaluate(&model, &config(level), episodes, 0, false, false).unwrap();
    let collided: Vec<u64> = evaluation
        .results
        .iter()
        .filter(|r| r.outcome == Outcome::Collision)
        .map(|r| r.seed)
        .collect();
    assert!(collided.is_empty(), "level {}: collisions at seeds {collided:?}", level.number());
    Summary::of(&evaluation.results)
}

#[test]
fn exact_model_never_collides_and_mostly_arrives() {
    for (level, episodes) in [(Level::ONE, 100), (Level::TWO, 50), (Level::THREE, 20)] {
        let s = run(level, episodes);
        assert_eq!(s.safety_violation, 0.0);
        assert_eq!(s.faults, 0, "level {}: {s:?}", level.number());
        // Only planner failures may keep an episode from arriving.
        let planned = s.episodes - s.plan_failures - s.map_failures;
        let arrived = (s.reach_rate * s.episodes as f64).round() as usize;
        assert!(arrived * 100 >= planned * 95, "level {}: {s:?}", level.number());
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let arrays = sweeping_model(2.0).unwrap();
    let model = arrays.view();
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| evaluate(&model, &config(Level::ONE), 8, 42, true, false).unwrap())
    };
    assert_eq!(run(1), run(2));
}
