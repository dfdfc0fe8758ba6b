//! The sampling route of n-link arms (issue 19: RRT-Connect in joint space, `n > 2`):
//! on seeded random scenes of 3 to 6 links whose straight plan runs into balls, every
//! route found is certified clear (rechecked densely with the exact distances), ends
//! with the tip at the target, and is the same on every call and thread; a target
//! enclosed by balls is `blocked`, "no route found within budget"; and scenes the
//! planner's descent alone blocks are reached by route + descent without contact.

use std::f64::consts::PI;
use trajred::geometry::chain::ChainClearance;
use trajred::model::chain::JointVector;
use trajred::plan::chain::SINGULAR_FLOOR_M;
use trajred::plan::chain::{
    ChainRoute, ChainRouteFailure, ChainRouteSearch, ChainRouteSettings, IK_TOLERANCE_M,
    ROUTE_ROOM_M,
};
use trajred::report::fuzz::chain as fuzz;
use trajred::report::sweep::SweepOutcome;
use trajred::run::{
    chain_controller, chain_waypoints, predicted_clearance, run_chain, ChainPlanKind, Outcome,
    NO_ROUTE_WITHIN_BUDGET,
};
use trajred::scenario::{ChainRun, ChainScenario};

use crate::common;
use common::Rng;

/// A scene's TOML: links of `lengths` (m), start `q` (rad), absolute target (m), balls
/// `(x, y, r)` (m), the `clearance` joint task.
fn scene_text(lengths: &[f64], q: &[f64], target: [f64; 2], balls: &[[f64; 3]]) -> String {
    let mut t = String::from("name = \"route\"\nduration_s = 0.8\ndt_s = 0.001\n");
    t.push_str("gravity_mps2 = 0.0\n");
    for l in lengths {
        t.push_str(&format!(
            "\n[[robot.links]]\nlength_m = {l}\ncom_m = {}\nmass_kg = 0.5\ninertia_kgm2 = {}\n",
            0.5 * l,
            0.08 * 0.5 * l * l
        ));
    }
    let q: Vec<String> = q.iter().map(|x| format!("{x}")).collect();
    t.push_str(&format!("\n[start]\nq_rad = [{}]\n", q.join(", ")));
    t.push_str(&format!(
        "\n[target]\nposition_m = [{}, {}]\n\n[controller]\njoint_task = \"clearance\"\n",
        target[0], target[1]
    ));
    for [x, y, r] in balls {
        t.push_str(&format!(
            "\n[[obstacles]]\nshape = \"ball\"\ncenter_m = [{x}, {y}]\nradius_m = {r}\n"
        ));
    }
    t
}

/// Scene `i` of the tests' generator: `n` = 3 to 6 links, balls on the tip's straight
/// path that the least-norm plan's predicted arm runs into (redrawn until it does and
/// the start is 3 cm clear).
fn random_scene(i: u64) -> ChainRun {
    let mut g = Rng::new(0x726f_7574 ^ i);
    let n = 3 + (i % 4) as usize;
    for _ in 0..1000 {
        let lengths: Vec<f64> = (0..n).map(|_| g.uniform(0.3, 0.6)).collect();
        let mut q = vec![g.uniform(-PI, PI)];
        q.extend((1..n).map(|_| {
            let sign = if g.below(2) == 0 { 1.0 } else { -1.0 };
            sign * g.uniform(0.3, 1.0)
        }));
        let text = scene_text(&lengths, &q, [0.0, 0.0], &[]);
        let Ok(arm) = ChainScenario::from_toml("bare.toml", &text) else {
            continue;
        };
        let tip = arm.chain.tip(&arm.start_q);
        let (d, th) = (g.uniform(0.2, 0.4), g.uniform(-PI, PI));
        let target = [tip.x + d * th.cos(), tip.y + d * th.sin()];
        let balls: Vec<[f64; 3]> = (0..1 + g.below(2))
            .map(|_| {
                let f = g.uniform(0.35, 0.65);
                let off = g.uniform(-0.02, 0.02);
                let (x, y) = (tip.x + f * d * th.cos(), tip.y + f * d * th.sin());
                [
                    x - off * th.sin(),
                    y + off * th.cos(),
                    g.uniform(0.03, 0.05),
                ]
            })
            .collect();
        let text = scene_text(&lengths, &q, target, &balls);
        let Ok(s) = ChainRun::from_toml("route.toml", &text) else {
            continue;
        };
        let geometry = ChainClearance::new(&s.arm.chain, &s.obstacles).unwrap();
        if geometry.min_distance(&s.arm.start_q) < 0.03 {
            continue;
        }
        let Ok(straight) = chain_controller(&s) else {
            continue;
        };
        if predicted_clearance(&s, &straight).unwrap().0 < s.margin {
            return s;
        }
    }
    panic!("scene {i}: no blocked scene in 1000 draws");
}

/// The route of `s` with the default settings.
fn route_of(s: &ChainRun) -> Result<ChainRoute, ChainRouteFailure> {
    let chain = s.estimate();
    let obstacles = ChainClearance::new(&chain, &s.obstacles).unwrap();
    let straight = chain_controller(s).unwrap();
    let hints: Vec<JointVector> = straight
        .predicted_motion(&s.arm.start_q)
        .last()
        .copied()
        .into_iter()
        .collect();
    let q0 = s.arm.start_q;
    ChainRouteSearch::new(
        &chain,
        &obstacles,
        s.margin,
        (&q0, &s.arm.joint_limits),
        ChainRouteSettings::default(),
    )
    .search(&q0, &chain_waypoints(s), &hints)
}

/// The least whole-arm clearance (m) and `σ_min(J)` (m) along `route`, each edge
/// sampled every 0.2 mm of the tip-motion bound.
fn dense_recheck(s: &ChainRun, route: &ChainRoute) -> (f64, f64) {
    let chain = s.estimate();
    let geometry = ChainClearance::new(&chain, &s.obstacles).unwrap();
    let reach: Vec<f64> = (0..chain.n())
        .map(|k| chain.links()[k..].iter().map(|l| l.length).sum())
        .collect();
    let (mut least, mut sigma) = (f64::INFINITY, f64::INFINITY);
    for leg in &route.legs {
        for e in leg.windows(2) {
            let dq = e[1] - e[0];
            let bound: f64 = (0..chain.n()).map(|k| reach[k] * dq[k].abs()).sum();
            let steps = (bound / 2e-4).ceil().max(1.0) as usize;
            for k in 0..=steps {
                let q = e[0] + dq * (k as f64 / steps as f64);
                least = least.min(geometry.min_distance(&q));
                sigma = sigma.min(chain.smallest_singular_value(&q));
            }
        }
    }
    (least, sigma)
}

#[test]
fn routes_on_random_blocked_scenes_are_certified_clear_and_end_at_the_target() {
    let mut found = 0;
    for i in 0..12 {
        let s = random_scene(i);
        let n = s.arm.chain.n();
        let route = match route_of(&s) {
            Ok(r) => r,
            Err(why) => {
                println!("scene {i} (n = {n}): no route ({why:?})");
                continue;
            }
        };
        found += 1;
        let (least, sigma) = dense_recheck(&s, &route);
        let nodes: usize = route.legs.iter().map(Vec::len).sum();
        println!(
            "scene {i} (n = {n}): {nodes} nodes, {} extensions, {} checks; least \
             clearance {:.2} mm, σ_min {:.1} mm",
            route.extensions,
            route.checks,
            1e3 * least,
            1e3 * sigma
        );
        assert!(least >= s.margin + ROUTE_ROOM_M, "scene {i}: {least} m");
        assert!(sigma >= SINGULAR_FLOOR_M, "scene {i}: σ {sigma} m");
        let first = route.legs[0][0];
        assert_eq!(first, s.arm.start_q, "scene {i}: starts at q0");
        let last = route.legs.last().unwrap().last().unwrap();
        let miss = (s.arm.chain.tip(last) - s.target).norm();
        assert!(miss <= IK_TOLERANCE_M, "scene {i}: tip {miss} m off");
    }
    assert!(found >= 10, "{found} of 12 scenes routed");
}

#[test]
fn the_route_is_the_same_on_every_call_and_thread() {
    let s = random_scene(5);
    let first = route_of(&s).unwrap();
    let threads: Vec<_> = (0..2)
        .map(|_| {
            let s = s.clone();
            std::thread::spawn(move || route_of(&s).unwrap())
        })
        .collect();
    for t in threads {
        assert_eq!(t.join().unwrap(), first);
    }
    assert_eq!(route_of(&s).unwrap(), first);
}

#[test]
fn a_target_enclosed_by_balls_is_blocked_none_found_within_budget() {
    // `three_link`'s target ringed by eight 3 cm balls 5 cm from it (touching): the
    // tip's last link cannot pass the ring.
    let base = ChainRun::built_in("three_link").unwrap().unwrap();
    let t = base.target;
    let balls: Vec<[f64; 3]> = (0..8)
        .map(|k| {
            let a = k as f64 * PI / 4.0;
            [t.x + 0.05 * a.cos(), t.y + 0.05 * a.sin(), 0.03]
        })
        .collect();
    let lengths: Vec<f64> = base.arm.chain.links().iter().map(|l| l.length).collect();
    let q: Vec<f64> = base.arm.start_q.iter().take(3).copied().collect();
    let text = scene_text(&lengths, &q, [t.x, t.y], &balls);
    let s = ChainRun::from_toml("enclosed.toml", &text).unwrap();
    assert_eq!(route_of(&s), Err(ChainRouteFailure::Goal(0)));
    let e = run_chain(&s).unwrap();
    assert_eq!(e.planning.kind, ChainPlanKind::NotFound);
    assert_eq!(e.outcome, Outcome::Blocked);
    assert_eq!(e.contact_steps, 0);
    assert_eq!(NO_ROUTE_WITHIN_BUDGET, "no route found within budget");
}

#[test]
fn scenes_the_descent_alone_blocks_are_reached_by_route_and_descent() {
    // `fuzz --links 3 --seed 1`: scenes 150, 168 and 211 were blocked by the descent
    // alone (300 evaluations, or its trust radius, without a clear plan).
    for i in [150, 168, 211] {
        let r = fuzz::run_scene(3, 1, i);
        println!(
            "scene {i}: {} (plan {}, {} evaluations), {:.2} mm",
            r.run.outcome.name(),
            r.plan.map_or("-", |p| p.name()),
            r.plan_evaluations,
            1e3 * r.run.min_clearance
        );
        assert_eq!(r.plan, Some(ChainPlanKind::Routed), "scene {i}");
        assert_eq!(
            r.run.outcome,
            SweepOutcome::Run(Outcome::Reached),
            "scene {i}"
        );
        assert_eq!(r.run.contact_steps, 0, "scene {i}");
        assert!(
            r.run.min_clearance >= 1e-3,
            "scene {i}: {} m",
            r.run.min_clearance
        );
    }
}
