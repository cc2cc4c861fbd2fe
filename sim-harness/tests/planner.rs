//! Planner tests: success on the generated maps, exact clearance of every segment, the
//! no-path error, and RRT*'s cost bookkeeping (including REFERENCE.md bug 5).

use std::time::Instant;

use sim_harness::map::passage::widest_passage;
use sim_harness::map::{Bounds, Endpoint, Level, Map, Point};
use sim_harness::planner::{
    Algorithm, Path, PlanError, PlannerConfig, Preference, Tree, plan, plan_with_tree,
};
use sim_harness::robot::RobotKind;

fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The least squared distance from `c` to the segment `a`–`b`, written independently of
/// the planner's projection: the squared distance along `a + t·(b − a)` is a quadratic
/// in `t`, minimised at its vertex or at an end of `[0, 1]`.
fn segment_circle_distance_sq(a: Point, b: Point, c: Point) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (ex, ey) = (a[0] - c[0], a[1] - c[1]);
    let q = |t: f64| (ex + t * dx).powi(2) + (ey + t * dy).powi(2);
    let quad = dx * dx + dy * dy;
    let mut best = q(0.0).min(q(1.0));
    if quad > 0.0 {
        let vertex = -(ex * dx + ey * dy) / quad;
        if (0.0..=1.0).contains(&vertex) {
            best = best.min(q(vertex));
        }
    }
    best
}

/// The clearance a path must keep on `map` under `config`.
fn clearance(map: &Map, config: &PlannerConfig) -> f64 {
    map.robot().geometry().robot_radius + map.hazard_radius() + config.margin
}

/// Start and goal at the ends, and every segment at least the clearance from every hazard.
fn assert_path_is_free(map: &Map, config: &PlannerConfig, path: &Path) {
    assert_eq!(path.start(), map.start());
    assert_eq!(path.goal(), map.goal());
    // A hair of slack for the rounding of two different formulas for the same distance.
    let c2 = (clearance(map, config) - 1e-9).powi(2);
    for (a, b) in path.segments() {
        assert!(map.bounds().contains(a) && map.bounds().contains(b));
        for &h in map.hazards() {
            assert!(
                segment_circle_distance_sq(a, b, h) >= c2,
                "segment {a:?}-{b:?} cuts hazard {h:?}"
            );
        }
    }
}

/// Every node's stored cost is the sum of the edge lengths on its branch to the root.
fn assert_costs_consistent(tree: &Tree) {
    for (i, node) in tree.nodes().iter().enumerate() {
        let (mut sum, mut at, mut hops) = (0.0, i, 0);
        while let Some(parent) = tree.node(at).parent {
            sum += dist(tree.node(at).point, tree.node(parent).point);
            at = parent;
            hops += 1;
            assert!(hops <= tree.len(), "cycle through node {i}");
        }
        assert_eq!(at, 0, "node {i} does not reach the root");
        assert!((node.cost - sum).abs() <= 1e-9 * sum.max(1.0), "node {i}: {} vs {sum}", node.cost);
    }
}

fn reference_map(robot: RobotKind, level: Level, seed: u64) -> Map {
    Map::generate(robot, level, seed).expect("reference spec fits").map
}

/// RRT on ten maps per robot and level. Car maps equal point maps (same geometry), so
/// the car is covered by the point robot; see `car_maps_are_point_maps`.
#[test]
fn rrt_finds_free_paths_on_generated_maps() {
    let mut failures = Vec::new();
    for robot in [RobotKind::Sweeping, RobotKind::Point] {
        for level in Level::ALL {
            for seed in 0..10 {
                let map = reference_map(robot, level, seed);
                let config = PlannerConfig::for_map(&map, Algorithm::Rrt);
                match plan(&map, &config, seed) {
                    Ok(path) => {
                        assert_path_is_free(&map, &config, &path);
                        // Without shortcuts every segment is one tree edge or the goal link.
                        assert!(path.segments().all(|(a, b)| dist(a, b) <= config.step + 1e-12));
                    }
                    Err(e) => failures.push(format!("{robot} L{level} seed {seed}: {e}")),
                }
            }
        }
    }
    // Measured: none of these 60 fails (the measurement test below reports 100 seeds).
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn car_maps_are_point_maps() {
    assert_eq!(
        reference_map(RobotKind::Car, Level::TWO, 5).hazards(),
        reference_map(RobotKind::Point, Level::TWO, 5).hazards()
    );
}

/// RRT* finds free paths, keeps consistent costs, and is on average no longer than RRT.
#[test]
fn rrt_star_is_consistent_and_no_longer_than_rrt() {
    let (mut rrt_total, mut star_total) = (0.0, 0.0);
    for robot in [RobotKind::Sweeping, RobotKind::Point] {
        for (level, seeds) in [(Level::ONE, 0..6), (Level::TWO, 0..3)] {
            for seed in seeds {
                let map = reference_map(robot, level, seed);
                let rrt_config = PlannerConfig::for_map(&map, Algorithm::Rrt);
                let star_config = PlannerConfig::for_map(&map, Algorithm::RrtStar);
                let (Ok(rrt), Ok(star)) =
                    (plan(&map, &rrt_config, seed), plan_with_tree(&map, &star_config, seed))
                else {
                    panic!("{robot} L{level} seed {seed}: no path");
                };
                assert_path_is_free(&map, &star_config, &star.path);
                assert_costs_consistent(&star.tree);
                assert!((star.path.length() - star.stats.tree_cost).abs() < 1e-9);
                rrt_total += rrt.length();
                star_total += star.path.length();
            }
        }
    }
    assert!(star_total <= rrt_total, "RRT* {star_total} > RRT {rrt_total}");
}

#[test]
fn rrt_star_runs_on_level_three() {
    let map = reference_map(RobotKind::Point, Level::THREE, 1);
    let config = PlannerConfig::for_map(&map, Algorithm::RrtStar);
    let star = plan_with_tree(&map, &config, 1).expect("path");
    assert_path_is_free(&map, &config, &star.path);
    assert_costs_consistent(&star.tree);
}

#[test]
fn rrt_star_is_near_straight_on_an_empty_map() {
    let map =
        Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, -1.8], [1.8, 1.6], Vec::new())
            .expect("valid");
    let config = PlannerConfig::for_map(&map, Algorithm::RrtStar);
    let path = plan(&map, &config, 3).expect("path");
    let straight = dist(map.start(), map.goal());
    assert!(path.length() < 1.05 * straight, "{} vs {straight}", path.length());
}

/// REFERENCE.md bug 5: their choose-parent compared every candidate with the nearest
/// node's cost and never lowered that bar, so it kept the *last* candidate that beat the
/// nearest rather than the cheapest. Here the candidates are [nearest, cheapest, middle]:
/// that bug picks "middle"; the right answer is "cheapest".
#[test]
fn choose_parent_takes_the_cheapest_candidate() {
    let mut tree = Tree::new([-3.0, 0.0]);
    let detour = tree.push([-3.0, 5.0], 0);
    let nearest = tree.push([0.1, 0.0], detour); // close to p, but 10.9 from the root
    let cheapest = tree.push([-1.0, 0.0], 0); // 2 + 1 = 3 via this one
    let middle = tree.push([0.0, 1.0], 0); // 3.16 + 1 = 4.16 via this one
    let p = [0.0, 0.0];
    let all_free = |_: Point, _: Point| true;
    let (parent, cost) =
        tree.choose_parent(p, &[nearest, cheapest, middle], all_free).expect("free candidates");
    assert_eq!(parent, cheapest);
    assert!((cost - 3.0).abs() < 1e-12);
    // With the cheapest edge blocked, the next cheapest free candidate wins.
    let blocked = |a: Point, _: Point| a != [-1.0, 0.0];
    let (parent, _) =
        tree.choose_parent(p, &[nearest, cheapest, middle], blocked).expect("free candidates");
    assert_eq!(parent, middle);
    assert_eq!(tree.choose_parent(p, &[cheapest], blocked), None);
}

/// Rewiring a node lowers the costs of its whole subtree, not only its own.
#[test]
fn rewiring_propagates_cost_to_descendants() {
    let mut tree = Tree::new([0.0, 0.0]);
    let a = tree.push([0.0, 5.0], 0);
    let b = tree.push([5.0, 5.0], a);
    let c = tree.push([5.0, 6.0], b);
    let d = tree.push([6.0, 6.0], c);
    let via = tree.push([3.0, 3.0], 0);
    let rewired = tree.rewire(via, &[0, a, b], |_, _| true);
    assert_eq!(rewired, 1);
    assert_eq!(tree.node(b).parent, Some(via));
    let expected_b = 18f64.sqrt() + 8f64.sqrt();
    assert!((tree.node(b).cost - expected_b).abs() < 1e-12);
    assert!((tree.node(d).cost - (expected_b + 2.0)).abs() < 1e-12);
    assert_costs_consistent(&tree);
}

/// A ring of touching hazards around the goal: the budget runs out, and that is an error.
#[test]
fn walled_off_goal_is_no_path() {
    let goal = [1.0, 1.0];
    let ring: Vec<Point> = (0..16)
        .map(|k| {
            let angle = f64::from(k) * std::f64::consts::TAU / 16.0;
            [goal[0] + 0.8 * angle.cos(), goal[1] + 0.8 * angle.sin()]
        })
        .collect();
    let map = Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, -1.8], goal, ring)
        .expect("valid");
    for algorithm in [Algorithm::Rrt, Algorithm::RrtStar] {
        let mut config = PlannerConfig::for_map(&map, algorithm);
        config.max_iterations = 2_000;
        match plan(&map, &config, 0) {
            Err(PlanError::NoPath { algorithm: a, iterations: 2_000, nodes }) => {
                assert!(a == algorithm && nodes > 1)
            }
            other => panic!("expected NoPath, got {other:?}"),
        }
    }
}

#[test]
fn endpoint_inside_the_clearance_and_bad_config_are_errors() {
    // 0.4 from the start: outside the hazard (a valid map), inside robot + hazard radius.
    let map = Map::new(
        RobotKind::Point,
        None,
        Bounds::square(2.0),
        [-1.8, -1.8],
        [1.8, 1.6],
        vec![[-1.4, -1.8]],
    )
    .expect("valid");
    let config = PlannerConfig::for_map(&map, Algorithm::Rrt);
    assert!(matches!(
        plan(&map, &config, 0),
        Err(PlanError::EndpointBlocked { endpoint: Endpoint::Start, hazard: 0, .. })
    ));
    let empty =
        Map::new(RobotKind::Point, None, Bounds::square(2.0), [-1.8, -1.8], [1.8, 1.6], vec![])
            .expect("valid");
    let mut bad = PlannerConfig::for_map(&empty, Algorithm::Rrt);
    bad.step = 0.0;
    assert!(matches!(plan(&empty, &bad, 0), Err(PlanError::BadConfig { field: "step", .. })));
}

#[test]
fn same_seed_same_path() {
    let map = reference_map(RobotKind::Sweeping, Level::TWO, 4);
    for algorithm in [Algorithm::Rrt, Algorithm::RrtStar] {
        let config = PlannerConfig::for_map(&map, algorithm);
        assert_eq!(plan(&map, &config, 11), plan(&map, &config, 11));
        assert_ne!(plan(&map, &config, 11), plan(&map, &config, 12));
    }
}

#[test]
fn shortcuts_and_goal_bias_keep_paths_free() {
    let map = reference_map(RobotKind::Point, Level::TWO, 2);
    let config = PlannerConfig::for_map(&map, Algorithm::Rrt);
    let raw = plan(&map, &config, 5).expect("path");
    let short_config = config.clone().with_shortcuts(200);
    let short = plan(&map, &short_config, 5).expect("path");
    assert_path_is_free(&map, &short_config, &short);
    assert!(short.length() <= raw.length() + 1e-12);
    assert!(short.points().len() < raw.points().len());

    let mut biased = config;
    biased.goal_bias = 0.1;
    assert_path_is_free(&map, &biased, &plan(&map, &biased, 5).expect("path"));
}

/// The hand-built corridor: the only way east is the 3 m passage, where the robot
/// centre must keep |y| < 0.35 − margin.
#[test]
fn paths_thread_the_shipped_corridor() {
    let map = Map::load(concat!(env!("CARGO_MANIFEST_DIR"), "/maps/narrow_corridor.toml"))
        .expect("shipped map");
    for algorithm in [Algorithm::Rrt, Algorithm::RrtStar] {
        let config = PlannerConfig::for_map(&map, algorithm);
        let path = plan(&map, &config, 1).expect("corridor is passable");
        assert_path_is_free(&map, &config, &path);
        let crossing =
            path.segments().find(|(a, b)| a[0] <= 0.0 && 0.0 <= b[0]).expect("path crosses x = 0");
        let t = -crossing.0[0] / (crossing.1[0] - crossing.0[0]);
        let y = crossing.0[1] + t * (crossing.1[1] - crossing.0[1]);
        assert!(y.abs() < 0.35, "crossed x = 0 at y = {y}");
    }
}

/// Success rate and timing per robot, level and planner, for the report.
/// `cargo test -p sim-harness --release --test planner -- --ignored --nocapture`
#[test]
#[ignore = "measurement: prints a table, takes about a minute"]
fn measure_success_and_time() {
    let seeds = 0..100u64;
    println!("robot    level planner  ok/n    median_ms  max_ms  mean_iters  mean_length");
    for robot in [RobotKind::Sweeping, RobotKind::Point] {
        for level in Level::ALL {
            for algorithm in [Algorithm::Rrt, Algorithm::RrtStar] {
                let (mut times, mut iterations, mut length, mut failed) =
                    (Vec::new(), 0, 0.0, Vec::new());
                for seed in seeds.clone() {
                    let map = reference_map(robot, level, seed);
                    let config = PlannerConfig::for_map(&map, algorithm);
                    let clock = Instant::now();
                    let result = plan_with_tree(&map, &config, seed);
                    times.push(clock.elapsed().as_secs_f64() * 1e3);
                    match result {
                        Ok(p) => {
                            iterations += p.stats.iterations;
                            length += p.path.length();
                        }
                        Err(_) => failed.push(seed),
                    }
                }
                times.sort_by(f64::total_cmp);
                let ok = times.len() - failed.len();
                println!(
                    "{robot:8} {level}     {:8} {ok:3}/{} {:9.2} {:7.1} {:11} {:12.2}  failed seeds {failed:?}",
                    format!("{algorithm:?}"),
                    times.len(),
                    times[times.len() / 2],
                    times[times.len() - 1],
                    iterations / ok.max(1),
                    length / ok.max(1) as f64,
                );
            }
        }
    }
}

/// No path keeps more than the widest passage's upper bound, and the bracket is two grid
/// half-diagonals wide (2 × 0.007 m for the point robot). RRT* plans 2 cm below the lower
/// bound on these maps.
#[test]
fn no_path_is_wider_than_the_widest_passage() {
    for seed in 0..8 {
        let map = reference_map(RobotKind::Point, Level::ONE, seed);
        let passage = widest_passage(&map);
        assert!(passage.upper - passage.lower < 0.015, "seed {seed}: {passage:?}");
        let mut config = PlannerConfig::for_map(&map, Algorithm::RrtStar);
        config.margin = passage.upper + 1e-3;
        assert!(plan(&map, &config, seed).is_err(), "seed {seed}: a path above {passage:?}");
        config.margin = passage.lower - 0.02;
        assert!(plan(&map, &config, seed).is_ok(), "seed {seed}: no path below {passage:?}");
    }
}

/// The least margin beyond robot + hazard radius over `path`'s segments.
fn narrowest(map: &Map, path: &Path) -> f64 {
    let body = map.robot().geometry().robot_radius + map.hazard_radius();
    let d2 = path
        .segments()
        .flat_map(|(a, b)| map.hazards().iter().map(move |&h| segment_circle_distance_sq(a, b, h)))
        .fold(f64::INFINITY, f64::min);
    d2.sqrt() - body
}

/// Two ways past a wall: a gap that keeps 0.05 m beyond the body clearance on the straight
/// line, and one that keeps 0.45 m, a detour of about a metre.
fn two_gap_map() -> Map {
    let hazards = vec![[0.0, -0.55], [0.0, 0.55], [0.0, 1.75], [0.0, -1.75], [0.0, -2.6]];
    Map::new(RobotKind::Point, None, Bounds::square(3.0), [-2.5, 0.0], [2.5, 0.0], hazards)
        .expect("valid")
}

#[test]
fn a_room_preference_takes_the_wide_gap_and_keeps_the_margin() {
    let map = two_gap_map();
    let plain = PlannerConfig::for_map(&map, Algorithm::RrtStar);
    let roomy = PlannerConfig {
        preference: Some(Preference { margin: 0.3, weight: 10.0 }),
        ..plain.clone()
    };
    let (short, wide) = (plan(&map, &plain, 1).unwrap(), plan_with_tree(&map, &roomy, 1).unwrap());
    assert_path_is_free(&map, &roomy, &wide.path);
    assert!(narrowest(&map, &short) < 0.1, "the shortest path takes the narrow gap");
    assert!(narrowest(&map, &wide.path) > 0.25, "{}", narrowest(&map, &wide.path));
    assert!(wide.path.length() > short.length());
    // The tree's costs are its edges' tolled costs, each at least the edge's length.
    for (i, node) in wide.tree.nodes().iter().enumerate().skip(1) {
        let parent = wide.tree.node(node.parent.unwrap());
        let edge = node.cost - parent.cost;
        assert!(edge >= dist(node.point, parent.point) - 1e-9, "node {i}");
        assert!((edge - wide.tree.edge_cost(parent.point, node.point)).abs() < 1e-9, "node {i}");
    }
}

#[test]
fn a_room_preference_still_plans_where_only_the_narrow_gap_is_open() {
    // Closes the wide gap and the way round the wall's top end: the gaps left keep 0.05 m
    // (straight ahead) and 0.1 m.
    let mut hazards = two_gap_map().hazards().to_vec();
    hazards.extend([[0.0, 1.15], [0.0, 2.6]]);
    let map =
        Map::new(RobotKind::Point, None, Bounds::square(3.0), [-2.5, 0.0], [2.5, 0.0], hazards)
            .unwrap();
    let roomy = PlannerConfig {
        preference: Some(Preference { margin: 0.3, weight: 10.0 }),
        ..PlannerConfig::for_map(&map, Algorithm::RrtStar)
    };
    let path = plan(&map, &roomy, 1).expect("the narrow gap is still open");
    assert_path_is_free(&map, &roomy, &path);
    assert!(path.length() < 1.5 * dist(map.start(), map.goal()), "{}", path.length());
}

#[test]
fn a_bad_room_preference_is_a_config_error() {
    let map = two_gap_map();
    for preference in [
        Preference { margin: f64::NAN, weight: 10.0 },
        Preference { margin: 0.3, weight: -0.5 },
        Preference { margin: 0.3, weight: f64::INFINITY },
    ] {
        let config = PlannerConfig {
            preference: Some(preference),
            ..PlannerConfig::for_map(&map, Algorithm::RrtStar)
        };
        assert!(
            matches!(plan(&map, &config, 1), Err(PlanError::BadConfig { .. })),
            "{preference:?}"
        );
    }
}
