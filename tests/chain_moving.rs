//! Moving obstacles for n-link arms (issue 19): a hand-made 3-link scene with a ball
//! crossing the path of the arm's middle joint, which the straight (least-norm) plan's
//! predicted arm would hit, is planned against the ball's known path (reached, no
//! contact, whole-arm clearance recomputed from `q1..q3` and the ball's path ≥ 1 mm);
//! the run is deterministic and its CSV places the ball on its path; the scenario keys
//! are read as for two links, a ball on the start arm at `t = 0` and `online =
//! "replan"` are refused; a seeded slice of `fuzz --links 3/4 --moving` has no contact
//! of the controller's, nor have the campaign's blocked scenes 129 and 132, where balls
//! closed on a link from both sides.

use crate::common;
use trajred::model::chain::JointVector;
use trajred::run::{
    chain_controller, predicted_clearance, run_chain, ChainEpisode, ChainPlanKind, Outcome,
};
use trajred::scenario::ChainRun;

/// `elbow`'s arm and motion with a 3 cm ball moving left at 1 m/s along y = 1.80 m,
/// across the middle joint's path (the joint passes x ≈ 0.88 m at 0.37 s, when the
/// ball does).
pub const CROSSING: &str = r#"
name = "elbow_crossing"
duration_s = 0.6
dt_s = 0.001
gravity_mps2 = 0.0
[[robot.links]]
length_m = 1.93
com_m = 0.165
mass_kg = 0.31
inertia_kgm2 = 0.0141
[[robot.links]]
length_m = 0.76
com_m = 0.095
mass_kg = 0.17
inertia_kgm2 = 0.00235
[[robot.links]]
length_m = 0.76
com_m = 0.095
mass_kg = 0.17
inertia_kgm2 = 0.00235
[start]
q_rad = [0.7853981633974483, 1.5707963267948966, 0.0]
[target]
offset_m = [0.25, 0.0]
[[obstacles]]
shape = "ball"
center_m = [1.25, 1.80]
radius_m = 0.03
motion = "constant_velocity"
velocity_mps = [-1.0, 0.0]
"#;

fn crossing() -> ChainRun {
    ChainRun::from_toml("elbow_crossing.toml", CROSSING).unwrap()
}

/// The distance (m) of point `p` from the segment `a`–`b`.
fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let s = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p[0] - a[0] - s * dx).powi(2) + (p[1] - a[1] - s * dy).powi(2)).sqrt()
}

/// The least whole-arm clearance (m) of the joint angles `q` at `t` (s) from the ball
/// of `CROSSING` where its path puts it then, by hand: the forward kinematics of `q`
/// and the ball–capsule distance (no library clearance query).
pub fn crossing_clearance(s: &ChainRun, t: f64, q: &[f64]) -> f64 {
    let centre = [1.25 - t, 1.80];
    let (mut x, mut y, mut angle) = (s.arm.chain.base.x, s.arm.chain.base.y, 0.0);
    let mut least = f64::INFINITY;
    for (link, qi) in s.arm.chain.links().iter().zip(q) {
        angle += qi;
        let (nx, ny) = (x + link.length * angle.cos(), y + link.length * angle.sin());
        least = least.min(point_segment(centre, [x, y], [nx, ny]) - link.radius - 0.03);
        (x, y) = (nx, ny);
    }
    least
}

fn joint_angles(q: &JointVector, n: usize) -> Vec<f64> {
    q.iter().take(n).copied().collect()
}

fn run() -> (ChainRun, ChainEpisode) {
    let s = crossing();
    let e = run_chain(&s).unwrap();
    (s, e)
}

#[test]
fn a_ball_crossing_the_middle_joints_path_is_planned_against_its_known_path() {
    let s = crossing();
    let straight = chain_controller(&s).unwrap();
    let (hit, _) = predicted_clearance(&s, &straight).unwrap();
    let (s, e) = run();
    let n = s.arm.chain.n();
    let lowest = e
        .rows
        .iter()
        .map(|r| crossing_clearance(&s, r.t, &joint_angles(&r.q, n)))
        .fold(f64::INFINITY, f64::min);
    println!(
        "straight plan {:.2} mm; {} plan, {} evaluations: predicted {:.2} mm, run {:.2} mm \
         from q, error {:.3e} m, filter {}",
        1e3 * hit,
        e.planning.kind.name(),
        e.planning.evaluations,
        1e3 * e.plan_min_clearance,
        1e3 * lowest,
        e.final_error,
        e.filter_steps
    );
    assert!(hit < 0.0, "the straight plan clears it by {hit} m");
    // Where the ball is at t = 0 it is in nobody's way: its path is what the plan avoids.
    let still = ChainRun::from_toml(
        "still.toml",
        &CROSSING.replace(
            "motion = \"constant_velocity\"\nvelocity_mps = [-1.0, 0.0]\n",
            "",
        ),
    )
    .unwrap();
    assert!(still.motions.iter().all(|m| !m.is_dynamic()));
    let (clear, _) = predicted_clearance(&still, &chain_controller(&still).unwrap()).unwrap();
    assert!(clear > 0.1, "{clear} m");
    assert_eq!(e.planning.kind, ChainPlanKind::Planned);
    assert_eq!(e.outcome, Outcome::Reached, "{:.3e} m", e.final_error);
    assert_eq!(e.contact_steps, 0);
    assert!(lowest >= 1e-3, "{lowest} m");
    assert!(
        (lowest - e.min_clearance).abs() < 1e-9,
        "{lowest} against {}",
        e.min_clearance
    );
}

#[test]
fn the_crossing_run_is_deterministic_and_its_csv_places_the_ball_on_its_path() {
    let (_, a) = run();
    let (s, b) = run();
    assert_eq!(a.rows, b.rows, "two runs of the same scene differ");
    let text = trajred::report::output::chain::csv(&a);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[header.len() - 3..], ["o0_x", "o0_y", "o0_present"]);
    let n = s.arm.chain.n();
    let mut least = f64::INFINITY;
    for line in lines {
        let cells: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        let t = cells[0];
        let o = &cells[cells.len() - 3..];
        assert!(
            (o[0] - (1.25 - t)).abs() < 1e-12 && o[1] == 1.80 && o[2] == 1.0,
            "{line}"
        );
        // The whole-arm clearance from the CSV's q1..q3 and the ball's known path.
        least = least.min(crossing_clearance(&s, t, &cells[1..=n]));
    }
    assert!(least >= 1e-3, "{least} m");
    let summary = trajred::report::output::chain::episode(&a, "x.csv");
    assert_eq!(summary["obstacles"][0]["motion"], "constant_velocity");
    assert_eq!(summary["obstacle_prediction"], "constant_velocity");
}

#[test]
fn moving_keys_are_read_for_n_links_and_what_cannot_be_done_is_refused() {
    // Waypoints, appearing and vanishing, as for two links.
    let waypoints = CROSSING.replace(
        "center_m = [1.25, 1.80]\nradius_m = 0.03\nmotion = \"constant_velocity\"\nvelocity_mps = [-1.0, 0.0]\n",
        "radius_m = 0.03\nmotion = \"waypoints\"\nappear_s = 0.1\nvanish_s = 0.5\n\
         [[obstacles.waypoints]]\ntime_s = 0.0\ncenter_m = [1.25, 1.80]\n\
         [[obstacles.waypoints]]\ntime_s = 0.6\ncenter_m = [0.65, 1.80]\n",
    );
    let s = ChainRun::from_toml("w.toml", &waypoints).unwrap();
    let m = &s.motions[0];
    assert!(m.is_dynamic() && m.appear == 0.1 && m.vanish == 0.5);
    assert!((m.motion.offset(0.3).x + 0.3).abs() < 1e-12);
    // A ball on the start arm at t = 0, and a re-plan every sample: one line each.
    let on_arm = CROSSING.replace("[1.25, 1.80]", "[1.0, 1.73]");
    let e = ChainRun::from_toml("a.toml", &on_arm)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("obstacles[0]") && e.contains("start pose at t = 0"),
        "{e}"
    );
    let replan = CROSSING.replace("[start]", "[controller]\nonline = \"replan\"\n[start]");
    let e = ChainRun::from_toml("r.toml", &replan)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("controller.online") && e.lines().count() == 1,
        "{e}"
    );
}

#[test]
fn a_seeded_slice_of_fuzz_links_moving_has_no_contact_of_the_controllers() {
    use trajred::report::fuzz::chain_moving::{run_scene, scene};
    use trajred::report::fuzz::moving::ContactKind;
    use trajred::report::sweep::SweepOutcome;
    let mut summary = Vec::new();
    for (links, count) in [(3, 6), (4, 4)] {
        for i in 0..count {
            let r = run_scene(links, 1, i);
            let run = &r.chain.run;
            assert!(
                matches!(run.outcome, SweepOutcome::Run(_)),
                "{links} links, scene {i}: {:?} {}",
                run.outcome,
                run.reason
            );
            assert_ne!(
                r.contact,
                Some(ContactKind::Other),
                "{links} links, scene {i}"
            );
            if r.contact.is_none() {
                assert!(
                    run.min_clearance >= 1e-3,
                    "{links} links, scene {i}: {}",
                    run.min_clearance
                );
            }
            summary.push(format!(
                "{links}/{i} {} {:.2} mm",
                run.outcome.name(),
                1e3 * run.min_clearance
            ));
        }
    }
    println!("{}", summary.join("; "));
    // The same arguments give the same scene, byte for byte, and `--show` prints it.
    assert_eq!(scene(3, 1, 2).text, scene(3, 1, 2).text);
    let shown = common::bin()
        .args([
            "fuzz", "--links", "3", "--moving", "--seed", "1", "--show", "2",
        ])
        .output()
        .unwrap();
    assert_eq!(String::from_utf8_lossy(&shown.stdout), scene(3, 1, 2).text);
}

/// Scenes 129 and 132 of `trajred fuzz --links 3 --moving --seed 1` (kept as
/// `tests/scenes/fuzz-links3-moving-1-129.toml` and `…-132.toml`): blocked runs among
/// moving balls that touched a ball by the controller's fault (−0.1 mm and −1.3 mm).
/// Among moving obstacles the blocked hold is damping only (no spring pulling the arm
/// back into the balls the filter pushes it from) and a filter that cannot meet every
/// barrier (C1) keeps them all, relaxed by the least common amount: no contact.
#[test]
fn blocked_runs_among_closing_balls_evade_without_contact() {
    for scene in [129, 132] {
        let name = format!("fuzz-links3-moving-1-{scene}.toml");
        let path = format!("{}/tests/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
        let s = ChainRun::from_toml(&name, &std::fs::read_to_string(path).unwrap()).unwrap();
        let e = run_chain(&s).unwrap();
        assert_eq!(e.outcome, Outcome::Blocked, "scene {scene}");
        assert_eq!(e.contact_steps, 0, "scene {scene}");
        assert!(e.min_clearance > 0.0, "scene {scene}: {}", e.min_clearance);
    }
}
