//! `trajred fuzz --links N --moving` (issue 19): random well-formed scenes of an arm of
//! `N` links (3 to 6) among moving balls, each run end to end by
//! [`crate::run::run_chain`].
//!
//! # A scene
//!
//! Scene `i` of `fuzz --links N --moving --seed S` draws every number from SplitMix64
//! seeded with `s_i ⊕ `[`super::chain::LINKS_SALT`]` ⊕ N ⊕ `[`MOVING_SALT`] (`s_i` the
//! static fuzz's scene seed, [`super::scene_seed`]). The arm, start, target, `T`,
//! gravity and joint task are drawn as `fuzz --links N` draws them
//! ([`super::chain`]); then `[outcome] hold_s` 0, 0.3 or 0.6 s and `[controller]
//! obstacle_prediction` `frozen`, `constant_velocity` or `known`, each with equal
//! odds; then 1 to 3 balls (equal odds), radius `U(0.02, 0.06)` m, each on a path drawn
//! exactly as `fuzz --moving` draws an obstacle's ([`super::moving`]: `static`,
//! `constant_velocity`, `sinusoid` or `waypoints` with equal odds, about the
//! start–target line, at most 0.6 m/s; appearing and vanishing with odds 1/3 each),
//! redrawn (at most [`super::MAX_DRAWS`] times) until a ball present at `t = 0` clears
//! the start arm there by [`super::START_CLEARANCE_M`]. One that appears later may
//! appear anywhere, on the arm too.
//!
//! # Contacts
//!
//! A contact is the scene's, *appearing on the arm* (AGREEMENTS 7), when the ball closest
//! to the arm at the run's first contact sample appeared after `t = 0` within its
//! braking distance of some link at the sample it appeared ([`braking_distance`]);
//! every other contact is *other*: the controller's.

use super::chain::{draw_arm, draw_task, record, with_balls, ChainFuzzRun, LINKS_SALT};
use super::moving::{draw_path, draw_presence, ContactKind, PathFrame};
use super::{fixed, guarded, scene_seed, FuzzRun, Scene, SceneInfo, MAX_DRAWS, START_CLEARANCE_M};
use crate::control::safety::BRAKING_SHARE;
use crate::geometry::chain::ChainClearance;
use crate::geometry::motion::{Motion, ObstacleMotion};
use crate::geometry::obstacle::Obstacle;
use crate::report::sweep::{self, SweepOutcome};
use crate::rng::SplitMix64;
use crate::run::{run_chain, ChainEpisode};
use crate::scenario::ChainRun;
use std::fmt::Write;

/// XORed into a scene's seed (after the n-link salt) to seed its draws ("moving").
pub const MOVING_SALT: u64 = 0x6d6f_7669_6e67;

/// The hold times drawn, in s.
const HOLDS_S: [&str; 3] = ["0.0", "0.3", "0.6"];

/// The predictions drawn.
const PREDICTIONS: [&str; 3] = ["frozen", "constant_velocity", "known"];

/// Distance range asked of the clearance queries, in m: every pair counts.
const FAR: f64 = 1.0e3;

/// What an n-link moving scene's run showed beyond a [`ChainFuzzRun`].
#[derive(Clone, Debug, PartialEq)]
pub struct ChainMovingRun {
    /// The run, as the n-link fuzz records it (its least clearance recomputed from the
    /// CSV's `q1..qn` and the balls' known paths).
    pub chain: ChainFuzzRun,
    /// Whose its contact was (`None`: no contact).
    pub contact: Option<ContactKind>,
    /// Some ball appears after `t = 0`.
    pub appearing: bool,
    /// The prediction, as the file says (empty when not parsed).
    pub prediction: &'static str,
}

impl From<FuzzRun> for ChainMovingRun {
    fn from(run: FuzzRun) -> Self {
        ChainMovingRun {
            chain: run.into(),
            contact: None,
            appearing: false,
            prediction: "",
        }
    }
}

impl AsMut<FuzzRun> for ChainMovingRun {
    fn as_mut(&mut self) -> &mut FuzzRun {
        &mut self.chain.run
    }
}

/// The file name of scene `index`.
fn file_name(links: usize, seed: u64, index: usize) -> String {
    format!("fuzz-links{links}-moving-{seed}-{index}.toml")
}

/// One moving ball (module doc): the ball at its position at `t = 0` and its lines of
/// the file; `None` after [`MAX_DRAWS`] failed draws.
fn draw_ball(rng: &mut SplitMix64, s: &ChainRun, frame: &PathFrame) -> Option<(Obstacle, String)> {
    for _ in 0..MAX_DRAWS {
        let (motion, center, mut lines, waypoints) = draw_path(rng, frame);
        let (center, center_text) = super::point(center);
        let (radius, rs) = fixed(rng.uniform(0.02, 0.06), 4);
        let (appear, vanish) = draw_presence(rng, frame.duration_ms, &mut lines);
        let motion = ObstacleMotion {
            motion,
            appear,
            vanish,
        };
        let at_start = Obstacle::Ball { center, radius }.translated(&motion.motion.offset(0.0));
        let clear = !motion.present(0.0)
            || ChainClearance::new(&s.arm.chain, std::slice::from_ref(&at_start))
                .is_ok_and(|c| c.min_distance(&s.arm.start_q) >= START_CLEARANCE_M);
        if !clear {
            continue;
        }
        let mut text = String::new();
        if !matches!(motion.motion, Motion::Waypoints { .. }) {
            let _ = writeln!(text, "center_m = {center_text}");
        }
        let _ = write!(text, "radius_m = {rs}");
        for l in lines.iter().chain(&waypoints) {
            let _ = write!(text, "\n{l}");
        }
        return Some((at_start, text));
    }
    None
}

/// Scene `index` of `trajred fuzz --links links --moving --seed seed` (module doc);
/// the same arguments give the same text, byte for byte.
pub fn scene(links: usize, seed: u64, index: usize) -> Scene {
    let mut rng =
        SplitMix64::new(scene_seed(seed, index) ^ LINKS_SALT ^ links as u64 ^ MOVING_SALT);
    let info = SceneInfo::unknown(index, scene_seed(seed, index));
    let header = format!(
        "# trajred fuzz --links {links} --moving --seed {seed} --show {index}\n\
         name = \"fuzz-links{links}-moving-{seed}-{index}\"\n\
         description = \"random {links}-link scene {index} of seed {seed} among moving balls\"\n"
    );
    let file = file_name(links, seed, index);
    let Some((mut text, s, motion)) = draw_arm(&mut rng, links, (&file, &header), &draw_task)
    else {
        return Scene {
            info,
            text: format!("# no scene met the conditions in {MAX_DRAWS} draws\n"),
        };
    };
    let hold = HOLDS_S[(rng.next_u64() % 3) as usize];
    let prediction = PREDICTIONS[(rng.next_u64() % 3) as usize];
    // `draw_arm`'s text ends inside its `[controller]` table.
    let _ = writeln!(
        text,
        "obstacle_prediction = \"{prediction}\"\n\n[outcome]\nhold_s = {hold}"
    );
    let frame = PathFrame {
        start: s.start_position(),
        target: s.target,
        duration_ms: (s.duration * 1e3).round() as u64,
    };
    let count = 1 + (rng.next_u64() % 3) as usize;
    let balls = (0..count)
        .filter_map(|_| draw_ball(&mut rng, &s, &frame))
        .collect();
    let end = motion.last().copied().unwrap_or(s.arm.start_q);
    with_balls(Scene { info, text }, &s, balls, &end)
}

/// Obstacle `k`'s braking distance from link `link` of the arm at row `j` of `e`, in
/// m: the two-link rule (the `fuzz --moving` module doc) per link, in joint space from
/// the model. With the pair's gradient `g = ∂d/∂q = −J_pᵀn` (m/rad) at its witness
/// point `p`,
///
/// ```text
/// d_b = d_s + (v_p + v_o)(h + t_s) + v_o² / (2 β q̈̄ ‖g‖₁),   t_s = ‖q̇‖∞ / (β q̈̄),
/// ```
///
/// `v_p = ‖J_p q̇‖` the witness point's speed, `v_o` the ball's, `h` the sample, `t_s`
/// the filter's stop (every joint run down at `β q̈̄`, [`BRAKING_SHARE`] of the
/// joint-acceleration bound) and the last term the ball's gain while the joints, each
/// at most `β q̈̄`, open the pair at their fastest, `β q̈̄ ‖g‖₁` (m/s²). `+∞` when the
/// pair is not there (the ball absent).
pub fn braking_distance(
    s: &ChainRun,
    e: &ChainEpisode,
    (k, link): (usize, usize),
    j: usize,
) -> f64 {
    let r = &e.rows[j];
    let Ok(geometry) = ChainClearance::new(&s.arm.chain, &s.obstacles) else {
        return f64::INFINITY;
    };
    let geometry = geometry.with_motions(&s.motions);
    let accel = BRAKING_SHARE * s.controller.safety.joint_accel_max;
    let v_obs = s.motions[k].motion.velocity(r.t).norm();
    let stop = r.qd.amax() / accel;
    let mut out = f64::INFINITY;
    geometry.for_each_pair_within_at(&r.q, r.t, FAR, |p| {
        if p.obstacle != k || p.link != link {
            return;
        }
        let g = geometry.gradient(p, &r.q);
        let jp = s.arm.chain.point_jacobian(p.link, &p.link_point, &r.q);
        let v_point = (jp * r.qd).norm();
        let open = accel * g.lp_norm(1);
        let escape = if open > 0.0 {
            v_obs * v_obs / (2.0 * open)
        } else {
            f64::INFINITY
        };
        out = s.controller.safety.distance + (v_point + v_obs) * (s.arm.dt + stop) + escape;
    });
    out
}

/// Whose the run's contact was (module doc); `None` without contact.
pub fn contact(s: &ChainRun, e: &ChainEpisode) -> Option<ContactKind> {
    let j = e.rows.iter().position(|r| r.contact)?;
    let r = &e.rows[j];
    let geometry = ChainClearance::new(&s.arm.chain, &s.obstacles)
        .ok()?
        .with_motions(&s.motions);
    let mut closest: Option<(usize, f64)> = None;
    geometry.for_each_pair_within_at(&r.q, r.t, FAR, |p| {
        if closest.is_none_or(|c| p.distance < c.1) {
            closest = Some((p.obstacle, p.distance));
        }
    });
    let Some((k, _)) = closest else {
        return Some(ContactKind::Other);
    };
    let appear = s.motions[k].appear;
    if appear <= 0.0 {
        return Some(ContactKind::Other);
    }
    let ja = ((appear / s.arm.dt).ceil() as usize).min(e.rows.len() - 1);
    let ra = &e.rows[ja];
    let mut on_arm = false;
    geometry.for_each_pair_within_at(&ra.q, ra.t, FAR, |p| {
        on_arm |= p.obstacle == k && p.distance < braking_distance(s, e, (k, p.link), ja);
    });
    Some(if on_arm {
        ContactKind::AppearedOnArm
    } else {
        ContactKind::Other
    })
}

/// Generates, parses and runs scene `index` of `trajred fuzz --links links --moving
/// --seed seed`; a panic in any of it ends the scene as `panicked`.
pub fn run_scene(links: usize, seed: u64, index: usize) -> ChainMovingRun {
    guarded(
        seed,
        index,
        || {
            let scene = scene(links, seed, index);
            let file = file_name(links, seed, index);
            let info = scene.info.clone();
            match ChainRun::from_toml(&file, &scene.text) {
                Err(e) => {
                    FuzzRun::not_run(info, SweepOutcome::Rejected, sweep::rejection(&e)).into()
                }
                Ok(s) => match run_chain(&s) {
                    Err(e) => FuzzRun::not_run(info, SweepOutcome::Failed, e.to_string()).into(),
                    Ok(e) => ChainMovingRun {
                        chain: record(info, &s, &e),
                        contact: contact(&s, &e),
                        appearing: s.motions.iter().any(|m| m.appear > 0.0),
                        prediction: s.obstacle_prediction.name(),
                    },
                },
            }
        },
        || scene(links, seed, index).info,
    )
}

/// Runs `count` scenes of `fuzz --links links --moving --seed seed` in parallel on
/// `threads` workers (`None`: one per core), calling `progress` as each ends; the runs
/// in scene order. The error says why the pool could not start.
pub fn run_with_threads(
    (links, seed, count): (usize, u64, usize),
    threads: Option<usize>,
    progress: &(dyn Fn(&ChainMovingRun) + Sync),
) -> Result<Vec<ChainMovingRun>, String> {
    super::on_threads(threads, || {
        super::each(count, |i| run_scene(links, seed, i), progress)
    })
}
