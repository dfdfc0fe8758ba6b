//! The global route of an n-link arm (n > 2; the two-link arm keeps its complete grid,
//! [`crate::plan::route`]): a seeded RRT-Connect (Kuffner and LaValle 2000) in joint
//! space `q ∈ Rⁿ`, from the start pose to the set of poses whose tip is at the next
//! waypoint (each via point in order, then the target), whose tip path then seeds the
//! n-link planner ([`super::ChainPlanner::seeded`]).
//!
//! **Free configurations.** A configuration is free when every link capsule keeps the
//! route's threshold `δ + r` (the margin `δ`, the room [`ROUTE_ROOM_M`]) from every
//! obstacle (parry's exact distances, [`ChainClearance`]), `σ_min(J) ≥`
//! [`SINGULAR_FLOOR_M`] (the planner's floor), and it lies in the sampling box: each
//! joint within its end stops when it has them, else within one turn `q₀ ± π` (a
//! configuration outside it is taken in by whole turns; the box is convex, so an edge
//! between two of its points stays in it).
//!
//! **Certified edges.** Along the straight edge `q(s) = a + s Δq`, `s ∈ [0, 1]`, a point
//! `p` of link `i` (its axis at `t ∈ [0, l_i]`) has `∂p/∂q_k = ẑ × (p − p_k)` for
//! `k ≤ i` and `|p − p_k| ≤ R_{k,i} = Σ_{j=k..i} l_j` (the triangle inequality along the
//! links), so over a piece of length `Δs` of the edge every point of link `i` moves by
//! at most `Δs · B_i`, `B_i = Σ_{k≤i} R_{k,i} |Δq_k|` (m): the capsule's distance to any
//! obstacle changes by at most that. The columns of `J` are `ẑ × (tip − p_k)`, so `J`
//! changes by at most `Δs · B_J`, `B_J = (Σ_k (B_{n−1} + B_{k−1})²)^½` (spectral norm
//! below Frobenius, `B_{−1} = 0`), and `σ_min` is 1-Lipschitz in it. A piece whose
//! The edge is walked by conservative advancement: at `s`, where link `i` clears
//! `δ + r` by `g_i ≥ 0` and `σ_min` the floor by `g_σ ≥ 0`, the whole stretch up to
//! `s + min_i(g_i/B_i, g_σ/B_J)` is free, and the walk goes on from there to `s = 1`;
//! the edge is refused as soon as a gap is below [`ChainRouteSettings::min_gap_m`], so
//! an edge of length `B` costs at most about `B / min_gap` checks (one or two far from
//! the obstacles). A route of certified edges is certain: every configuration on it
//! clears the threshold (the test suite rechecks this densely with the exact
//! distances).
//!
//! **The goal set** of a leg is the free configurations with the tip at its waypoint:
//! damped least squares (`Δq = Jᵀ(JJᵀ + λ²I)⁻¹ e`, λ = [`IK_DAMPING_M`], its null
//! space pushed down the whole-arm clearance cost, then undamped steps to
//! [`IK_TOLERANCE_M`]) from the hints the caller gives (the least-norm plan's
//! predicted last pose, the leg's start) and seeded random poses of the box, up to
//! [`ChainRouteSettings::goals`] distinct ones. They are the roots of the goal tree.
//!
//! **The search** grows a tree from the leg's start and one from the goals, each
//! iteration extending one tree by at most [`ChainRouteSettings::step_m`] (in the metric
//! `Σ_k R_{k,n−1} |Δq_k|`, the bound on the tip's motion) toward a uniform sample and
//! then connecting the other tree to the new node, the trees swapping roles. Its budget
//! is [`ChainRouteSettings::extensions`] edge certifications over all legs (counted,
//! never timed), so the same scene gives the same route on any machine; when it runs
//! out the answer is "none found within budget", which proves nothing. A leg's path is
//! shortened greedily (from each node, the farthest later node a certified edge
//! reaches), and the route becomes a plan as the two-link one does: each leg timed by a
//! rest-to-rest quintic in tip arc length ([`crate::plan::route::timing`]), smoothed,
//! and its double integrator's input (eq. 6), which the planner projects onto the
//! inputs that meet the targets (eq. 23).

mod space;

pub use space::{RouteSpace, IK_DAMPING_M, IK_ITERATIONS, IK_TOLERANCE_M};

use super::planner::SINGULAR_FLOOR_M;
use crate::geometry::chain::ChainClearance;
use crate::model::chain::{Chain, JointVector, MAX_LINKS};
use crate::plan::route::{timing, Waypoint};
use crate::rng::{mix, SplitMix64};
use nalgebra::{Point2, Vector2};
use std::f64::consts::PI;

/// Clearance beyond the margin every configuration of the route keeps, in m: the
/// smoothing of the tip path cuts corners and the controller's arm is not the route's.
pub const ROUTE_ROOM_M: f64 = 0.01;

/// What a route search may spend and how it steps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainRouteSettings {
    /// The most edge certifications over all legs (count, default 3000).
    pub extensions: usize,
    /// The longest extension, in m of the tip-motion bound (default 0.05 m).
    pub step_m: f64,
    /// IK starts tried per leg (count, default 12), the hints first.
    pub ik_starts: usize,
    /// Distinct goal configurations kept per leg (count, default 6).
    pub goals: usize,
    /// Edge checks the shortening may spend per leg (count, default 400).
    pub shortcut_checks: usize,
    /// An edge is refused where the route's threshold or floor is kept by less than
    /// this, in m (default 0.5 mm): it bounds an edge's checks by about
    /// `step_m / min_gap_m`.
    pub min_gap_m: f64,
    /// The seed of the samples (default 19).
    pub seed: u64,
}

impl Default for ChainRouteSettings {
    fn default() -> Self {
        ChainRouteSettings {
            extensions: 3000,
            step_m: 0.05,
            ik_starts: 12,
            goals: 6,
            shortcut_checks: 400,
            min_gap_m: 5e-4,
            seed: 19,
        }
    }
}

/// Why a search gave no route: none found within its budget (it proves nothing).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainRouteFailure {
    /// The start pose is not free (within the threshold of an obstacle or the floor).
    Start,
    /// No free goal configuration was found at this leg's waypoint.
    Goal(usize),
    /// The budget ran out during this leg.
    Budget(usize),
}

/// A route found: per leg, a joint-space polyline of certified edges (rad).
#[derive(Clone, Debug, PartialEq)]
pub struct ChainRoute {
    /// One polyline per leg, from its start to its goal configuration.
    pub legs: Vec<Vec<JointVector>>,
    /// Edge certifications spent (count).
    pub extensions: usize,
    /// Configurations checked (count).
    pub checks: usize,
}

/// One tree of the search: nodes and their parents (`usize::MAX` at a root).
#[derive(Clone, Debug, Default)]
struct Tree {
    nodes: Vec<JointVector>,
    parent: Vec<usize>,
}

/// An extension's outcome.
enum Step {
    Reached(usize),
    Advanced(usize),
    Trapped,
}

impl Tree {
    fn add(&mut self, q: JointVector, parent: usize) -> usize {
        self.nodes.push(q);
        self.parent.push(parent);
        self.nodes.len() - 1
    }

    /// The path from node `i` to its root.
    fn to_root(&self, mut i: usize) -> Vec<JointVector> {
        let mut out = vec![self.nodes[i]];
        while self.parent[i] != usize::MAX {
            i = self.parent[i];
            out.push(self.nodes[i]);
        }
        out
    }
}

/// A seeded RRT-Connect search of one scene (module doc).
#[derive(Debug)]
pub struct ChainRouteSearch<'a> {
    space: RouteSpace<'a>,
    settings: ChainRouteSettings,
    spent: usize,
}

impl<'a> ChainRouteSearch<'a> {
    /// The search for `chain` among `obstacles` at the margin `margin` (m), with the
    /// joint stops `limits` (rad, per joint, `None`: none) around the start `q0`.
    pub fn new(
        chain: &'a Chain,
        obstacles: &'a ChainClearance,
        margin: f64,
        (q0, limits): (&JointVector, &[Option<[f64; 2]>]),
        settings: ChainRouteSettings,
    ) -> Self {
        let mut bounds = [[0.0; 2]; MAX_LINKS];
        let mut stops = [false; MAX_LINKS];
        for k in 0..chain.n() {
            match limits.get(k).copied().flatten() {
                Some(b) => (bounds[k], stops[k]) = (b, true),
                None => bounds[k] = [q0[k] - PI, q0[k] + PI],
            }
        }
        let threshold = margin + ROUTE_ROOM_M;
        let space = RouteSpace::new(
            chain,
            obstacles,
            (threshold, SINGULAR_FLOOR_M),
            (bounds, stops),
        );
        ChainRouteSearch {
            space,
            settings,
            spent: 0,
        }
    }

    /// The route from `q0` through every waypoint in order, `hints` (rad) tried first
    /// as IK starts of the last leg (module doc).
    pub fn search(
        mut self,
        q0: &JointVector,
        waypoints: &[Waypoint],
        hints: &[JointVector],
    ) -> Result<ChainRoute, ChainRouteFailure> {
        let start = self.space.in_box(q0).ok_or(ChainRouteFailure::Start)?;
        if !self.space.free(&start) {
            return Err(ChainRouteFailure::Start);
        }
        let mut legs = Vec::with_capacity(waypoints.len());
        let mut from = start;
        for (leg, w) in waypoints.iter().enumerate() {
            let last = leg + 1 == waypoints.len();
            let mut starts = vec![from];
            if last {
                starts.extend_from_slice(hints);
            }
            let seed = mix(self.settings.seed ^ mix(leg as u64 + 1));
            let mut rng = SplitMix64::new(seed);
            let goals = self.goals(&w.position, &starts, &mut rng);
            if goals.is_empty() {
                return Err(ChainRouteFailure::Goal(leg));
            }
            let path = self
                .connect(&from, &goals, &mut rng)
                .ok_or(ChainRouteFailure::Budget(leg))?;
            let path = self.shorten(path);
            from = *path.last().expect("a path has its ends");
            legs.push(path);
        }
        Ok(ChainRoute {
            legs,
            extensions: self.spent,
            checks: self.space.checks,
        })
    }

    /// Distinct free goal configurations at `target`, IK from `starts` then from
    /// random poses of the box.
    fn goals(
        &mut self,
        target: &Point2<f64>,
        starts: &[JointVector],
        rng: &mut SplitMix64,
    ) -> Vec<JointVector> {
        let mut goals: Vec<JointVector> = Vec::new();
        for attempt in 0..self.settings.ik_starts.max(starts.len()) {
            if goals.len() >= self.settings.goals {
                break;
            }
            let from = starts
                .get(attempt)
                .copied()
                .unwrap_or_else(|| self.space.sample(rng));
            if let Some(q) = self.space.solve(target, &from) {
                let step = self.settings.step_m;
                if goals.iter().all(|g| self.space.metric(g, &q) > step) {
                    goals.push(q);
                }
            }
        }
        goals
    }

    /// RRT-Connect from `start` to any of `goals`: the joint path, `None` when the
    /// budget runs out.
    fn connect(
        &mut self,
        start: &JointVector,
        goals: &[JointVector],
        rng: &mut SplitMix64,
    ) -> Option<Vec<JointVector>> {
        let mut a = Tree::default();
        a.add(*start, usize::MAX);
        let mut b = Tree::default();
        for g in goals {
            b.add(*g, usize::MAX);
        }
        // `a` grows from the start while `swapped` is false.
        let mut swapped = false;
        while self.spent < self.settings.extensions {
            let target = self.space.sample(rng);
            let grown = match self.extend(&mut a, &target) {
                Step::Trapped => None,
                Step::Reached(i) | Step::Advanced(i) => Some(i),
            };
            if let Some(i) = grown {
                let q = a.nodes[i];
                if let Some(j) = self.reach(&mut b, &q) {
                    let (from_start, to_goal) = if swapped { (&b, &a) } else { (&a, &b) };
                    let (i, j) = if swapped { (j, i) } else { (i, j) };
                    let mut path = from_start.to_root(i);
                    path.reverse();
                    path.extend(to_goal.to_root(j).into_iter().skip(1));
                    return Some(path);
                }
            }
            std::mem::swap(&mut a, &mut b);
            swapped = !swapped;
        }
        None
    }

    /// Extends `tree` from its node nearest `target` by at most a step toward it.
    fn extend(&mut self, tree: &mut Tree, target: &JointVector) -> Step {
        if self.spent >= self.settings.extensions {
            return Step::Trapped;
        }
        let (near, dist) = tree
            .nodes
            .iter()
            .enumerate()
            .map(|(i, q)| (i, self.space.metric(q, target)))
            .fold((0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b });
        let from = tree.nodes[near];
        let reached = dist <= self.settings.step_m;
        let q = if reached {
            *target
        } else {
            from + (target - from) * (self.settings.step_m / dist)
        };
        self.spent += 1;
        if !self.space.edge_free(&from, &q, self.settings.min_gap_m) {
            return Step::Trapped;
        }
        let i = tree.add(q, near);
        if reached {
            Step::Reached(i)
        } else {
            Step::Advanced(i)
        }
    }

    /// Extends `tree` toward `target` until it reaches it (its node there) or is
    /// trapped (`None`).
    fn reach(&mut self, tree: &mut Tree, target: &JointVector) -> Option<usize> {
        loop {
            match self.extend(tree, target) {
                Step::Reached(i) => return Some(i),
                Step::Advanced(_) => {}
                Step::Trapped => return None,
            }
        }
    }

    /// The path with each node joined to the farthest later node a certified edge
    /// reaches (within [`ChainRouteSettings::shortcut_checks`]).
    fn shorten(&mut self, path: Vec<JointVector>) -> Vec<JointVector> {
        let mut out = vec![path[0]];
        let (mut i, mut checks) = (0, 0);
        while i + 1 < path.len() {
            let mut next = i + 1;
            for j in (i + 2..path.len()).rev() {
                if checks >= self.settings.shortcut_checks {
                    break;
                }
                checks += 1;
                if self
                    .space
                    .edge_free(&path[i], &path[j], self.settings.min_gap_m)
                {
                    next = j;
                    break;
                }
            }
            out.push(path[next]);
            i = next;
        }
        out
    }
}

impl ChainRoute {
    /// The route's tip path at the plan's samples `0..=N` of `h` (s): each leg's
    /// forward kinematics timed as the two-link route's ([`timing::tip_path`], from the
    /// start velocity `v0`, m/s), smoothed over [`crate::plan::route::SMOOTHING_S`].
    pub fn tip_path(
        &self,
        chain: &Chain,
        h: f64,
        v0: Vector2<f64>,
        waypoints: &[Waypoint],
    ) -> Vec<Point2<f64>> {
        timing::route_tip_path(&self.legs, |q| chain.tip(q), (h, v0), waypoints)
    }

    /// The double integrator's input (eq. 6) that follows [`ChainRoute::tip_path`], in
    /// m/s², laid out as the planner's `ν`.
    pub fn reference_input(
        &self,
        chain: &Chain,
        h: f64,
        v0: Vector2<f64>,
        waypoints: &[Waypoint],
    ) -> Vec<f64> {
        timing::route_input(&self.tip_path(chain, h, v0, waypoints), h, v0, waypoints)
    }
}
