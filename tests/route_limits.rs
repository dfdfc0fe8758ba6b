//! Joint limits as obstacles of the global route (issue 17): the grid in `(q1, q2)`
//! blocks the cells outside `joint_limits_rad`; a limit that closes the route's way
//! forces it the other way round, and limits that close both ways give a `no route`
//! block that names the joint's stops.

use nalgebra::Vector2;
use trajred::plan::route::{Route, RouteGrid, RouteSettings};
use trajred::run::{self as episode, waypoints_for, BlockReason, Outcome};
use trajred::scenario::Scenario;

use crate::common;

use common::LOCAL_MINIMUM;

/// The scene with `lines` in both `[[robot.links]]` tables.
fn scene(links: [&str; 2]) -> Scenario {
    let text = format!(
        "{LOCAL_MINIMUM}\n[[robot.links]]\n{}\n[[robot.links]]\n{}\n",
        links[0], links[1]
    );
    common::parse("local_minimum.toml", &text)
}

/// The route of `s` on the grid with its joint limits.
fn route(s: &Scenario) -> Result<Route, trajred::plan::route::NoRoute> {
    let clearance = s.clearance_at(&s.estimate(), 0.0).expect("geometry");
    let mut grid = RouteGrid::new(&clearance, s.margin, &s.start_q, &RouteSettings::default())
        .with_joint_limits(&s.joint_limits);
    grid.search(&clearance, &s.start_q, &waypoints_for(s, &s.target, true))
}

/// The smallest and largest `q` of joint `k` along the route.
fn range(r: &Route, k: usize) -> [f64; 2] {
    r.legs.iter().flatten().fold(
        [f64::INFINITY, f64::NEG_INFINITY],
        |[lo, hi], q: &Vector2<f64>| [lo.min(q[k]), hi.max(q[k])],
    )
}

/// Without limits the route goes round the ball on the inside (the elbow folding past
/// the target's `q2`); with `q2 ≤ 0.75` rad that way is closed, and the route goes the
/// other way round: the whole arm turning the long way about the base, every point of
/// it within the stops.
#[test]
fn a_joint_limit_forces_the_route_the_other_way_round() {
    let free = route(&scene(["", ""])).expect("a route");
    let [_, q2_max] = range(&free, 1);
    assert!(
        q2_max > 0.8,
        "the free route folds the elbow to {q2_max} rad"
    );
    let s = scene(["", "joint_limits_rad = [-1.0, 0.75]"]);
    let r = route(&s).expect("a route the other way");
    let [q2_lo, q2_hi] = range(&r, 1);
    assert!(q2_lo >= -1.0 && q2_hi <= 0.75, "q2 in [{q2_lo}, {q2_hi}]");
    let [q1_lo, q1_hi] = range(&r, 0);
    let turned = (q1_hi - s.start_q[0]).max(s.start_q[0] - q1_lo);
    assert!(turned > std::f64::consts::PI, "q1 in [{q1_lo}, {q1_hi}]");
}

/// With `q1` kept within `[1, 4]` rad as well, the long way round is closed too: the
/// grid finds no route and names both joints' stops, and the run is `blocked` before
/// moving with a `no route` reason that says so.
#[test]
fn stops_that_close_both_ways_block_the_run_and_are_named() {
    let s = scene([
        "joint_limits_rad = [1.0, 4.0]",
        "joint_limits_rad = [-1.0, 0.75]",
    ]);
    let no = route(&s).expect_err("no route");
    assert_eq!(no.joint_limits, [true, true], "{no:?}");
    let e = episode::run(&s).expect("ran");
    assert_eq!(e.outcome, Outcome::Blocked);
    let b = e.blocked.as_ref().expect("blocked");
    assert!(
        matches!(
            b.reason,
            BlockReason::NoRoute {
                joint_limits: [true, true],
                ..
            }
        ),
        "{b:?}"
    );
    let text = b.describe(s.margin, &s.target);
    assert!(text.contains("the stops of joints 1 and 2"), "{text}");
    assert_eq!(e.contact_steps, 0);
}

/// Stops that leave the free route's way open change nothing in it.
#[test]
fn stops_clear_of_the_way_keep_the_route() {
    let free = route(&scene(["", ""])).expect("a route");
    let wide = route(&scene([
        "joint_limits_rad = [0.0, 5.0]",
        "joint_limits_rad = [0.1, 1.5]",
    ]))
    .expect("a route");
    assert_eq!(free.legs, wide.legs);
}
