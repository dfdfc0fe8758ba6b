//! The global route (issue 9, items 1–2): a local minimum the route gets the learning
//! out of, via points judged and checked, a way closed by obstacles, and the grid's
//! verdict against an independent brute-force search.

use nalgebra::Vector2;
use std::f64::consts::PI;
use trajred::geometry::clearance::ArmClearance;
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::{ElbowBranch, Robot};
use trajred::plan::route::{RouteGrid, RouteSettings, Waypoint};
use trajred::run::{self as episode, build_controller, plan_clearance, BlockReason, Outcome};
use trajred::scenario::{Scenario, BUILT_IN};

use crate::common;
use common::{Rng, LOCAL_MINIMUM};

fn scenario(name: &str, text: &str) -> Scenario {
    common::parse(&format!("{name}.toml"), text)
}

#[test]
fn a_local_minimum_of_the_learning_is_left_by_the_route_and_the_run_reaches() {
    let s = scenario("local_minimum", LOCAL_MINIMUM);
    // Without the route: the whole iteration budget from the least-norm plan leaves
    // the plan inside the obstacle (−54.6 mm when this test was written).
    let (controller, blocked, _) = build_controller(&s).unwrap();
    assert!(blocked.is_none());
    let mut alone = controller.planner().clone();
    alone.converge(s.controller.pre_iterations_max, s.controller.convergence);
    let stuck = plan_clearance(&alone);
    assert!(stuck < 0.0, "the learning alone clears by {stuck} m");
    // With it: the route is searched, seeds the plan, and the run reaches.
    let e = episode::run(&s).unwrap();
    assert!(e.route.searched && e.route.seeded, "{:?}", e.route);
    assert_eq!(e.outcome, Outcome::Reached, "error {} m", e.final_error);
    assert!(
        e.plan_min_clearance > 0.5 * s.margin,
        "{}",
        e.plan_min_clearance
    );
    assert_eq!(e.contact_steps, 0);
    assert!(e.min_clearance > s.controller.safety.distance);
}

#[test]
fn built_in_scenarios_never_search_a_route() {
    for (name, _) in BUILT_IN {
        let s = common::built_in(name);
        // `orbit`'s ball stands on the path at t = 0, where the plan before motion is
        // judged: it searches the route (and reaches, tests/moving.rs).
        if s.has_moving_obstacles() {
            continue;
        }
        let e = episode::run(&s).unwrap();
        assert!(!e.route.searched, "{name}");
    }
}

const BALL_ON_PATH: &str = r#"
[[obstacles]]
shape = "ball"
path_fraction = 0.5
path_offset_m = 0.0
radius_m = 0.05
"#;

#[test]
fn a_via_point_inside_an_obstacle_blocks_the_run_and_is_named() {
    // The via point is the ball's centre (start (0.290, 2.440) m, ball at mid-path).
    let text = format!(
        "[target]\noffset_m = [0.25, 0.0]\n[[via]]\ntime_s = 0.3\nposition_m = [0.415, 2.44]\n\
         {BALL_ON_PATH}"
    );
    let s = scenario("via_in_obstacle", &text);
    let e = episode::run(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Blocked);
    let b = e.blocked.as_ref().unwrap();
    assert_eq!(b.reason, BlockReason::ViaInObstacle { via: 0 });
    assert_eq!(b.obstacles, vec![0]);
    assert!(b.describe(s.margin, &s.target).contains("via point 0"));
    assert!(e.final_speed <= s.speed_tolerance, "not at rest");
    assert_eq!(e.contact_steps, 0);
    assert_eq!(e.vias.len(), 1);
    assert!(!e.vias[0].met);
}

#[test]
fn a_via_point_met_is_reported_and_one_missed_is_not_reached() {
    // Met: 0.5 m/s along the path, 14 cm below the ball.
    let met = format!(
        "[target]\noffset_m = [0.25, 0.0]\n[[via]]\ntime_s = 0.3\nposition_m = [0.415, 2.30]\n\
         velocity_mps = [0.5, 0.0]\n{BALL_ON_PATH}"
    );
    let e = episode::run(&scenario("via_met", &met)).unwrap();
    assert_eq!(e.outcome, Outcome::Reached);
    let v = &e.vias[0];
    assert!(v.met && v.position_error <= 1e-3, "{v:?}");
    assert!((v.time - 0.3).abs() < 1e-12);
    // Missed: the via point asks for 2 m/s straight at a ball 8.5 cm above it; a
    // safety filter with a slower barrier (a double pole at 100 1/s, where the default
    // is 300 1/s) brakes the arm before the via point, so its velocity is not met.
    let missed = "[target]\noffset_m = [0.25, 0.0]\n[[via]]\ntime_s = 0.3\n\
                  position_m = [0.415, 2.44]\nvelocity_mps = [0.0, 2.0]\n[[obstacles]]\n\
                  shape = \"ball\"\ncenter_m = [0.415, 2.525]\nradius_m = 0.05\n\
                  [controller]\nsafety_k1_per_s = 200\nsafety_k0_per_s2 = 10000\n";
    let s = scenario("via_missed", missed);
    let e = episode::run(&s).unwrap();
    assert_ne!(e.outcome, Outcome::Reached);
    assert!(!e.vias[0].met, "{:?}", e.vias[0]);
    assert!(e.filter_interventions > 0);
    assert_eq!(e.contact_steps, 0);
}

/// Two thin walls along rays from near the base, at 30° and 95°: the start arm lies
/// between them, the target arm outside; neither link can cross a wall.
fn walls() -> String {
    let wall = |deg: f64| {
        let a = deg.to_radians();
        let (r0, r1) = (0.3, 3.6);
        let c = 0.5 * (r0 + r1);
        format!(
            "[[obstacles]]\nshape = \"cuboid\"\ncenter_m = [{}, {}]\nhalf_extents_m = [{}, 0.01]\n\
             angle_rad = {a}\n",
            c * a.cos(),
            c * a.sin(),
            0.5 * (r1 - r0)
        )
    };
    let t = 140f64.to_radians();
    format!(
        "[target]\nposition_m = [{}, {}]\n{}{}",
        2.457 * t.cos(),
        2.457 * t.sin(),
        wall(30.0),
        wall(95.0)
    )
}

#[test]
fn a_wall_of_obstacles_closing_the_way_is_blocked_with_no_route_naming_them() {
    let s = scenario("walls", &walls());
    let e = episode::run(&s).unwrap();
    assert_eq!(e.outcome, Outcome::Blocked);
    let b = e.blocked.as_ref().unwrap();
    assert!(
        matches!(b.reason, BlockReason::NoRoute { leg: 0, .. }),
        "{b:?}"
    );
    assert_eq!(b.obstacles, vec![0, 1]);
    assert!(b.describe(s.margin, &s.target).starts_with("no route"));
    // At rest at the stop point, clear, as in fig1f.
    assert!(e.final_speed <= s.speed_tolerance);
    assert!(e.goal_error <= s.position_tolerance, "{}", e.goal_error);
    assert_eq!(e.contact_steps, 0);
    assert!(e.min_clearance > s.margin);
    // One wall alone leaves the way round the base open.
    let mut one = s.clone();
    one.obstacles.truncate(1);
    let clearance = ArmClearance::new(&one.robot, &one.obstacles).unwrap();
    let mut grid = RouteGrid::new(
        &clearance,
        one.margin,
        &one.start_q,
        &RouteSettings::default(),
    );
    let target = Waypoint {
        sample: one.samples,
        position: one.target,
        velocity: Vector2::zeros(),
    };
    assert!(grid.search(&clearance, &one.start_q, &[target]).is_ok());
}

/// The brute-force oracle: a grid `k` times finer on the same strip, a cell free when
/// the exact clearance at its centre clears the margin, 8-connected breadth-first
/// search with wrap-around in `q1`.
fn oracle(
    clearance: &ArmClearance,
    margin: f64,
    start: &Vector2<f64>,
    goal: &Vector2<f64>,
    settings: &RouteSettings,
    k: usize,
) -> bool {
    let (n1, n2) = (settings.cells_q1 * k, settings.cells_q2 * k);
    let band = settings.singular_band_rad;
    let low = if start[1].sin() >= 0.0 {
        band
    } else {
        -PI + band
    };
    let (c1, c2) = (2.0 * PI / n1 as f64, (PI - 2.0 * band) / n2 as f64);
    let origin = start[0] - PI;
    let cell = |q: &Vector2<f64>| {
        let i = ((q[0] - origin) / c1).floor().rem_euclid(n1 as f64) as usize % n1;
        let j = (((q[1] - low) / c2).floor() as usize).min(n2 - 1);
        i * n2 + j
    };
    let free: Vec<bool> = (0..n1 * n2)
        .map(|c| {
            let q = Vector2::new(
                origin + ((c / n2) as f64 + 0.5) * c1,
                low + ((c % n2) as f64 + 0.5) * c2,
            );
            clearance.min_distance(&q) >= margin
        })
        .collect();
    let (s, g) = (cell(start), cell(goal));
    let mut seen = vec![false; n1 * n2];
    let mut queue = std::collections::VecDeque::from([s]);
    seen[s] = true;
    while let Some(c) = queue.pop_front() {
        if c == g {
            return true;
        }
        let (i, j) = ((c / n2) as isize, (c % n2) as isize);
        for di in -1..=1 {
            for dj in -1..=1 {
                let jj = j + dj;
                if jj < 0 || jj >= n2 as isize {
                    continue;
                }
                let ii = (i + di).rem_euclid(n1 as isize);
                let cc = ii as usize * n2 + jj as usize;
                if free[cc] && !seen[cc] {
                    seen[cc] = true;
                    queue.push_back(cc);
                }
            }
        }
    }
    false
}

#[test]
fn the_grid_verdict_agrees_with_a_brute_force_search_on_random_scenes() {
    // Seeded random scenes: start and target anywhere on one branch, 1–4 balls of
    // 0.1–0.6 m in the arm's workspace. The grid's "no route" is certain, so the
    // oracle (three times finer, centres only) must find none either; a route through
    // certain cells only is certain, so the oracle must find one.
    let robot = Robot::default();
    let settings = RouteSettings {
        cells_q1: 96,
        cells_q2: 48,
        block_cells: 8,
        singular_band_rad: 0.02,
    };
    let margin = 0.01;
    let mut rng = Rng::new(9);
    let (mut none, mut certain, mut checked) = (0, 0, 0);
    for _ in 0..400 {
        let sign = if rng.unit() < 0.5 { 1.0 } else { -1.0 };
        let q_of = |rng: &mut Rng| Vector2::new(rng.uniform(-PI, PI), sign * rng.uniform(0.3, 2.8));
        let (qs, qg) = (q_of(&mut rng), q_of(&mut rng));
        let obstacles: Vec<Obstacle> = (0..1 + (rng.unit() * 4.0) as usize)
            .map(|_| {
                let (r, a) = (rng.uniform(0.6, 3.3), rng.uniform(-PI, PI));
                Obstacle::Ball {
                    center: nalgebra::Point2::new(r * a.cos(), r * a.sin()),
                    radius: rng.uniform(0.1, 0.6),
                }
            })
            .collect();
        let clearance = ArmClearance::new(&robot, &obstacles).unwrap();
        // Endpoints well clear, so that neither search needs to open its endpoints.
        let far = margin + 0.05;
        if clearance.min_distance(&qs) < far || clearance.min_distance(&qg) < far {
            continue;
        }
        assert_eq!(ElbowBranch::of(&qs), ElbowBranch::of(&qg));
        let mut grid = RouteGrid::new(&clearance, margin, &qs, &settings);
        let target = Waypoint {
            sample: 600,
            position: robot.tip(&qg),
            velocity: Vector2::zeros(),
        };
        let verdict = grid.search(&clearance, &qs, &[target]);
        let brute = oracle(&clearance, margin, &qs, &qg, &settings, 3);
        checked += 1;
        match verdict {
            Err(no) => {
                none += 1;
                assert!(!brute, "grid: no route ({no:?}), oracle: route");
                assert!(!no.obstacles.is_empty() || no.workspace_edge);
            }
            Ok(route) if route.certain => {
                certain += 1;
                assert!(brute, "grid: certain route, oracle: none");
            }
            Ok(_) => {}
        }
    }
    // Both verdicts occur, so the comparison is not empty (counts of this seed).
    assert!(
        checked >= 100 && none >= 5 && certain >= 20,
        "{checked} {none} {certain}"
    );
}
