//! The route search on legs of few cells (issue 22): a leg whose ends share a grid cell,
//! or lie in adjacent cells, is a route with no interior cells, never a panic.
//!
//! - `mv34`, the scene of the issue (kept as `tests/scenes/mv34.toml`): its blocked
//!   run's stop point lies in the start's cell, which made `trajred run` panic in
//!   `RouteGrid::search`; it now runs to an outcome, in the library and the binary;
//! - two static scenes, one whose start and target share a cell, one whose two via
//!   points do: the search on their endpoints and the run;
//! - a property test of the search on random grids, obstacles and endpoints (equal,
//!   in the same or adjacent cells, on the grid's `q2` edges and across its `q1` seam):
//!   no panic, and either a connected route that ends at every endpoint or a reason.

use crate::common;

use common::Rng;
use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};
use trajred::geometry::clearance::ArmClearance;
use trajred::geometry::obstacle::Obstacle;
use trajred::model::arm::{ElbowBranch, Robot};
use trajred::plan::route::{Route, RouteGrid, RouteSettings, Waypoint};
use trajred::run::{self as episode, Outcome};
use trajred::scenario::Scenario;

const BIN: &str = env!("CARGO_BIN_EXE_trajred");

const MV34: &str = include_str!("scenes/mv34.toml");

/// The cell of joint angles `q` on the grid of `settings` built from `start` (the
/// layout of the module doc of `trajred::plan::route`: `q1` from `q1(0) − π` over the
/// turn, `q2` over the start's branch without the singular bands).
fn cell(settings: &RouteSettings, start: &Vector2<f64>, q: &Vector2<f64>) -> (i64, i64) {
    let (n1, n2) = (settings.cells_q1 as f64, settings.cells_q2 as f64);
    let band = settings.singular_band_rad;
    let low = if start[1].sin() >= 0.0 {
        band
    } else {
        -PI + band
    };
    let i = ((q[0] - (start[0] - PI)) / (TAU / n1))
        .floor()
        .rem_euclid(n1);
    let j = ((q[1] - low) / ((PI - 2.0 * band) / n2)).floor();
    (i as i64, j as i64)
}

/// The scenario's waypoints as the run builds them (the run's own function).
fn waypoints(s: &Scenario) -> Vec<Waypoint> {
    episode::waypoints_for(s, &s.target, true)
}

/// Checks a route found from `start` through `waypoints`: a leg per waypoint, each of
/// at least two points, the first leg from `start` (its `q2` taken into `(−π, π]`),
/// every leg from the end of the one before, every leg's end at its waypoint's tip;
/// then the route's plan input is finite and of the plan's length.
fn check_route(robot: &Robot, start: &Vector2<f64>, waypoints: &[Waypoint], route: &Route) {
    assert_eq!(route.legs.len(), waypoints.len());
    let mut from = *start;
    from[1] = from[1].sin().atan2(from[1].cos());
    for (k, (leg, w)) in route.legs.iter().zip(waypoints).enumerate() {
        assert!(leg.len() >= 2, "leg {k}: {leg:?}");
        let first = leg[0];
        assert!(
            (first[0] - from[0]).abs() < 1e-12 && (first[1] - from[1]).abs() < 1e-9,
            "leg {k} starts at {first:?}, not at {from:?}"
        );
        let end = leg[leg.len() - 1];
        let miss = (robot.tip(&end) - w.position).norm();
        assert!(miss < 1e-9, "leg {k} ends {miss} m from its waypoint");
        for q in leg {
            assert!(q.iter().all(|x| x.is_finite()), "leg {k}: {q:?}");
            assert!(
                q[1] > -PI && q[1] <= PI,
                "leg {k}: q2 = {} off the strip",
                q[1]
            );
            assert_eq!(ElbowBranch::of(q), ElbowBranch::of(start), "leg {k}: {q:?}");
        }
        from = end;
    }
    let samples = waypoints.last().map_or(0, |w| w.sample);
    let nu = route.reference_input(robot, 1e-3, Vector2::zeros(), waypoints);
    assert_eq!(nu.len(), 2 * samples);
    assert!(nu.iter().all(|x| x.is_finite()));
}

#[test]
fn the_scene_of_issue_22_runs_to_an_outcome() {
    let s = Scenario::from_toml("mv34.toml", MV34).expect("mv34 parses");
    let e = episode::run(&s).expect("mv34 runs");
    println!(
        "mv34: {} after a route search {:?}, {:.1} mm from the target",
        e.outcome.name(),
        e.route,
        e.final_error * 1e3
    );
    // The route search is what panicked: the stop point of the blocked run lies in the
    // start's cell.
    assert!(e.route.searched, "{:?}", e.route);
    // The moving capsule (obstacle 1) covers the arm at the target at T and vanishes at
    // 1.19 s, within the hold: judged from what happened (issue 18), the arm either
    // comes to rest short of it or reaches it once it has gone; never a panic.
    assert!(
        matches!(e.outcome, Outcome::Blocked | Outcome::Reached),
        "{:?} {}",
        e.outcome,
        e.final_error
    );
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn the_binary_runs_the_scene_of_issue_22_without_a_panic() {
    let dir = std::env::temp_dir().join(format!("trajred-route-cells-{}", std::process::id()));
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/scenes/mv34.toml");
    let o = std::process::Command::new(BIN)
        .args(["run", scene, "--out"])
        .arg(&dir)
        .output()
        .expect("trajred run");
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    print!("{stdout}");
    assert_eq!(o.status.code(), Some(0), "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    assert!(
        stdout.contains("mv34") && (stdout.contains("blocked") || stdout.contains("reached")),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A ball 6 cm below the start's tip (the default start, the tip at (0.290, 2.440) m):
/// near the arm, clear of it.
const BALL_BELOW: &str =
    "[[obstacles]]\nshape = \"ball\"\ncenter_m = [0.29, 2.35]\nradius_m = 0.03\n";

/// Searches the route of `s` on the default grid, checks it and returns it.
fn search_scene(s: &Scenario) -> Route {
    let clearance = ArmClearance::new(&s.robot, &s.obstacles).expect("geometry");
    let settings = RouteSettings::default();
    let mut grid = RouteGrid::new(&clearance, s.margin, &s.start_q, &settings);
    let w = waypoints(s);
    let route = grid
        .search(&clearance, &s.start_q, &w)
        .unwrap_or_else(|no| panic!("{}: no route: {no:?}", s.name));
    check_route(&s.robot, &s.start_q, &w, &route);
    route
}

#[test]
fn a_static_scene_whose_start_and_target_share_a_cell_has_a_route_and_runs() {
    // The default start (π/4, π/2) lies on a corner of its cell, (1024, 512): the
    // grid starts half a turn before it and the strip's middle is a cell edge. The
    // target: the arm moved by 0.3 of a cell each way into that cell (about 1.5 mm).
    let settings = RouteSettings::default();
    let robot = Robot::default();
    let start = Vector2::new(PI / 4.0, PI / 2.0);
    let c1 = TAU / settings.cells_q1 as f64;
    let c2 = (PI - 2.0 * settings.singular_band_rad) / settings.cells_q2 as f64;
    let tip = robot.tip(&(start + Vector2::new(0.3 * c1, 0.3 * c2)));
    let text = format!(
        "name = \"same_cell\"\n[target]\nposition_m = [{:?}, {:?}]\n{BALL_BELOW}",
        tip.x, tip.y
    );
    let s = Scenario::from_toml("same_cell.toml", &text).expect("valid");
    assert_eq!(s.start_q, start);
    let qt = s
        .robot
        .inverse_kinematics(&s.target, ElbowBranch::of(&s.start_q), s.start_q[0])
        .expect("in reach");
    assert_eq!(cell(&settings, &start, &start), (1024, 512));
    assert_eq!(cell(&settings, &start, &qt), (1024, 512));
    let route = search_scene(&s);
    assert_eq!(route.cells, 1, "{route:?}");
    assert_eq!(route.legs[0].len(), 2, "{route:?}");
    let e = episode::run(&s).expect("runs");
    assert_eq!(e.outcome, Outcome::Reached, "{}", e.final_error);
    assert_eq!(e.contact_steps, 0);
}

#[test]
fn a_static_scene_whose_two_via_points_share_a_cell_has_a_route_and_runs() {
    // Two via points 0.4 mm apart, 0.1 s apart (at rest: the arm waits there), on the
    // way to a target 25 cm right.
    let text = format!(
        "name = \"vias_same_cell\"\n[target]\noffset_m = [0.25, 0.0]\n\
         [[via]]\ntime_s = 0.3\nposition_m = [0.4, 2.48]\n\
         [[via]]\ntime_s = 0.4\nposition_m = [0.4004, 2.48]\n{BALL_BELOW}"
    );
    let s = Scenario::from_toml("vias_same_cell.toml", &text).expect("valid");
    let settings = RouteSettings::default();
    let q: Vec<Vector2<f64>> = s
        .vias
        .iter()
        .map(|v| {
            s.robot
                .inverse_kinematics(&v.position, ElbowBranch::of(&s.start_q), s.start_q[0])
                .expect("in reach")
        })
        .collect();
    assert_eq!(
        cell(&settings, &s.start_q, &q[0]),
        cell(&settings, &s.start_q, &q[1])
    );
    let route = search_scene(&s);
    assert_eq!(route.legs[1].len(), 2, "{route:?}");
    let e = episode::run(&s).expect("runs");
    assert_eq!(e.outcome, Outcome::Reached, "{}", e.final_error);
    assert!(e.vias.iter().all(|v| v.met), "{:?}", e.vias);
    assert_eq!(e.contact_steps, 0);
}

/// A random grid: a few cells to a few hundred each way, blocks of 1 to 8 cells, a
/// band of 0 to 0.3 rad; one case in eight the default grid.
fn random_settings(rng: &mut Rng) -> RouteSettings {
    if rng.below(8) == 0 {
        return RouteSettings::default();
    }
    let block_cells = *rng.pick(&[1, 2, 4, 8]);
    RouteSettings {
        cells_q1: block_cells * (1 + rng.below(48)),
        cells_q2: block_cells * (1 + rng.below(24)),
        block_cells,
        singular_band_rad: rng.uniform(0.0, 0.3),
    }
}

/// Joint angles on the grid of `settings` from `start`: anywhere on the start's
/// branch, or in a chosen spot (a `q2` edge of the strip or in the singular band, the
/// `q1` seam at `q1(0) ± π`, a multiple turn away), or near `near`: the same point, the
/// same cell, an adjacent cell.
fn random_q(
    rng: &mut Rng,
    settings: &RouteSettings,
    start: &Vector2<f64>,
    near: &Vector2<f64>,
) -> Vector2<f64> {
    let sign = if start[1].sin() >= 0.0 { 1.0 } else { -1.0 };
    let band = settings.singular_band_rad;
    let c1 = TAU / settings.cells_q1 as f64;
    let c2 = (PI - 2.0 * band) / settings.cells_q2 as f64;
    let tiny = 1e-9 * rng.signed();
    match rng.below(8) {
        0 => *near,
        1 => near + Vector2::new(0.2 * c1 * rng.signed(), 0.2 * c2 * rng.signed()),
        2 => {
            let step = [-1.0, 0.0, 1.0];
            near + Vector2::new(*rng.pick(&step) * c1, *rng.pick(&step) * c2)
        }
        3 => {
            // A q2 edge of the strip, just inside or just outside, or in the band.
            let q2 = *rng.pick(&[band + tiny, PI - band + tiny, 0.5 * band, PI - 0.5 * band]);
            Vector2::new(rng.uniform(-PI, PI), sign * q2)
        }
        4 => Vector2::new(start[0] + *rng.pick(&[-PI, PI]) + tiny, near[1]),
        5 => near + Vector2::new(TAU * rng.below(3) as f64, 0.0),
        _ => Vector2::new(rng.uniform(-PI, PI), sign * rng.uniform(0.05, PI - 0.05)),
    }
}

/// 0 to 3 balls about the arm's reach (they may cover an endpoint or the start).
fn random_obstacles(rng: &mut Rng) -> Vec<Obstacle> {
    (0..rng.below(4))
        .map(|_| {
            let (r, a) = (rng.uniform(0.3, 3.2), rng.uniform(-PI, PI));
            Obstacle::Ball {
                center: Point2::new(r * a.cos(), r * a.sin()),
                radius: rng.uniform(0.02, 0.4),
            }
        })
        .collect()
}

#[test]
fn the_search_on_random_grids_and_endpoints_finds_a_route_or_a_reason_never_a_panic() {
    let robot = Robot::default();
    let mut rng = Rng::new(22);
    let (mut found, mut closed, mut few_cells) = (0, 0, 0);
    let cases = 400;
    for case in 0..cases {
        let settings = random_settings(&mut rng);
        let obstacles = random_obstacles(&mut rng);
        let clearance = ArmClearance::new(&robot, &obstacles).expect("balls");
        let sign = if rng.below(2) == 0 { 1.0 } else { -1.0 };
        let mut start = Vector2::new(rng.uniform(-PI, PI), sign * rng.uniform(0.05, PI - 0.05));
        if rng.below(8) == 0 {
            // A start given a turn away (the file may say so).
            start[rng.below(2)] += TAU * (rng.below(3) as f64 - 1.0);
        }
        let mut waypoints = Vec::new();
        let (mut near, mut sample) = (start, 0);
        for _ in 0..1 + rng.below(4) {
            let q = random_q(&mut rng, &settings, &start, &near);
            // Equal samples too: a leg of no time.
            sample += rng.below(300);
            waypoints.push(Waypoint {
                sample,
                position: robot.tip(&q),
                velocity: Vector2::new(rng.signed(), rng.signed()),
            });
            near = q;
        }
        let margin = rng.uniform(0.0, 0.03);
        let mut grid = RouteGrid::new(&clearance, margin, &start, &settings);
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            grid.search(&clearance, &start, &waypoints)
        }));
        let what =
            format!("case {case}: {settings:?}, start {start:?}, {waypoints:?}, {obstacles:?}");
        match run.unwrap_or_else(|_| panic!("the search panicked on {what}")) {
            Ok(route) => {
                found += 1;
                few_cells += usize::from(route.cells <= 2 * waypoints.len());
                let checked = std::panic::catch_unwind(|| {
                    check_route(&robot, &start, &waypoints, &route);
                });
                assert!(checked.is_ok(), "the route is wrong on {what}: {route:?}");
            }
            Err(no) => {
                closed += 1;
                assert!(no.leg < waypoints.len(), "{no:?} on {what}");
                assert!(
                    no.workspace_edge || !no.obstacles.is_empty(),
                    "no route and no reason on {what}"
                );
                assert!(no.obstacles.iter().all(|&k| k < obstacles.len()), "{no:?}");
            }
        }
    }
    println!(
        "{cases} searches: {found} routes ({few_cells} of one or two cells a leg), {closed} closed"
    );
    // The draws reach both answers and the short legs the issue is about.
    assert!(
        found > cases / 4 && closed > 0 && few_cells > 10,
        "{found} {closed} {few_cells}"
    );
}
