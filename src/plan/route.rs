//! The global route: a complete search of the arm's configuration space, before the
//! local learning.
//!
//! A two-link arm's configuration space is the torus `(q1, q2)`; the planner plans the
//! end-effector and maps it to the arm on the start's elbow branch (the half where
//! `sin q2` keeps its sign, [`ElbowBranch`]), so a route lives on the strip
//! `q1 ∈ [q1(0) − π, q1(0) + π)` (wrapping around), `q2 ∈ (0, π)` or `(−π, 0)`.
//! This module covers the strip with a grid, classifies every cell by the exact
//! whole-arm clearance ([`ArmClearance`]) at its centre, and finds a route through
//! the cells (Dijkstra, 8-connected, wrapping in `q1`) from the start through every
//! via point, in order, to the target. It is one module behind [`RouteGrid::search`],
//! so that a longer arm could swap in a sampling planner.
//!
//! **Exactness.** Moving the joints by `|Δq1| ≤ a`, `|Δq2| ≤ b` moves a point of link 1
//! by at most `l₁ a` and a point of link 2 by at most `(l₁ + l₂) a + l₂ b`, so each
//! link's clearance `d_i` is Lipschitz with these bounds `B_i`. With the half cell
//! `(a, b)`, a cell whose centre has `d_i − B_i ≥ δ` for both links is *certain*: every
//! configuration in it clears the margin `δ`. A cell with `d_i + B_i < δ` for some link
//! has no configuration that clears the margin: *blocked*. The others are *nominal*
//! (`d ≥ δ` at the centre) or *optimistic* (only the bound allows the margin). The
//! search passes every cell but the blocked ones, so
//!
//! - **no route** is certain: no continuous motion on the branch clears every obstacle
//!   by the margin (two configurations in 8-adjacent cells join through them);
//! - a route through certain cells is certain; through nominal or optimistic cells it
//!   clears the margin to within `2 max B_i` ([`RouteGrid::resolution_m`]), and the
//!   search avoids such cells where it can (they cost 3 and 10 times as much as a
//!   certain cell).
//!
//! Whole blocks of cells are classified from their centre with the block's bound
//! before any of their cells is looked at, so far from the obstacles a block costs one
//! clearance query.
//!
//! Cells within [`RouteSettings::singular_band_rad`] of `q2 = 0` or `±π` (the arm
//! stretched or folded, where operational space control is singular) are not part of
//! the strip: the route keeps off the workspace edge.
//!
//! With the scenario's joint limits, the cells outside a joint's stops are obstacles
//! too ([`RouteGrid::with_joint_limits`]), and a no-route block names those stops.
//!
//! An endpoint (start, via point, target) whose own clearance is below the margin plus
//! the cells' bound would sit in a cell that is not passable; the cells within
//! [`ENDPOINT_BOX_CELLS`] of it whose centre clears half its own clearance are made
//! passable, so the route can leave it.
//!
//! **The route as a plan** ([`Route::reference_input`]): the cells' path is shortened
//! (a straight joint-space segment replaces a run of cells when every cell it crosses
//! is at least as good as the worst of the run), each leg between two targets is timed
//! by a quintic (rest-to-rest in arc length) plus a cubic Hermite term for the via
//! velocities, the sampled tip path is smoothed over [`SMOOTHING_S`], and its input is
//! the double integrator's (eq. 6). [`crate::plan::planner::Planner::seed_null_space`]
//! projects it onto the inputs that meet the targets (eq. 23).

use crate::geometry::clearance::{ArmClearance, ArmPoints};
use crate::model::arm::{ElbowBranch, Robot};
use nalgebra::{Point2, Vector2};
use std::f64::consts::{PI, TAU};

mod stops;
pub mod timing;

/// Cells around an endpoint (each way) that may be made passable for it.
pub const ENDPOINT_BOX_CELLS: usize = 12;

/// Time constant of the route's smoothing (a triangular filter of this half-width), in s.
pub const SMOOTHING_S: f64 = 0.03;

/// The grid of a search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RouteSettings {
    /// Cells along `q1` over the full turn (count; rounded up to a multiple of
    /// `block_cells`, at least one block).
    pub cells_q1: usize,
    /// Cells along `q2` over the branch (count; rounded up likewise).
    pub cells_q2: usize,
    /// Cells per side of a block classified at once (count).
    pub block_cells: usize,
    /// Band of `q2` kept off at each end of the branch, in rad.
    pub singular_band_rad: f64,
}

impl Default for RouteSettings {
    /// 2048 × 1024 cells (3.1 mrad by 3.0 mrad: a bound of 7.6 mm per half cell on the
    /// Table I arm, 5–8 ms for `fig1c` in `trajred bench`, against 15.2 mm at 1024 × 512),
    /// blocks of 16 × 16, a 0.02 rad band off the workspace edge.
    fn default() -> Self {
        Self {
            cells_q1: 2048,
            cells_q2: 1024,
            block_cells: 16,
            singular_band_rad: 0.02,
        }
    }
}

/// A point the route must pass: a via point or the target, at a sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// Sample index (time `sample · h`).
    pub sample: usize,
    /// End-effector position, in m.
    pub position: Point2<f64>,
    /// End-effector velocity, in m/s.
    pub velocity: Vector2<f64>,
}

/// Why no route exists.
#[derive(Clone, Debug, PartialEq)]
pub struct NoRoute {
    /// The leg that is closed: 0 from the start to the first waypoint, `k` from
    /// waypoint `k − 1` to waypoint `k`.
    pub leg: usize,
    /// The obstacles that bound the region the leg cannot leave, in order.
    pub obstacles: Vec<usize>,
    /// The workspace edge (the singular band) bounds it too.
    pub workspace_edge: bool,
    /// Per joint, its stops bound it too ([`RouteGrid::with_joint_limits`]).
    pub joint_limits: [bool; 2],
}

/// A route found: joint-space polylines per leg (`q1` unwrapped, continuous).
#[derive(Clone, Debug, PartialEq)]
pub struct Route {
    /// One polyline per leg, from its start to its waypoint, in rad.
    pub legs: Vec<Vec<Vector2<f64>>>,
    /// Every cell the route passes is certain (see the module doc).
    pub certain: bool,
    /// Cells passed by the route before shortening (count).
    pub cells: usize,
}

/// Cell classes, from worst to best.
const BLOCKED: u8 = 0;
const OPTIMISTIC: u8 = 1;
const NOMINAL: u8 = 2;
const CERTAIN: u8 = 3;
/// Certain, with [`ROOM_M`] to spare: the cells a route prefers.
const ROOMY: u8 = 4;

/// Clearance beyond the margin that a route prefers to keep, in m: the smoothing of
/// [`Route::tip_path`] cuts corners, and the learning then starts clear.
pub const ROOM_M: f64 = 0.02;

/// The classified grid over the start's branch.
#[derive(Clone, Debug)]
pub struct RouteGrid {
    robot: Robot,
    margin: f64,
    branch: ElbowBranch,
    n1: usize,
    n2: usize,
    q1_origin: f64,
    q2_low: f64,
    c1: f64,
    c2: f64,
    class: Vec<u8>,
    /// Per joint, the stops the grid keeps (rad; [`RouteGrid::with_joint_limits`]).
    stops: [Option<[f64; 2]>; 2],
    /// Clearance queries made to classify the grid (count).
    pub queries: usize,
}

impl RouteGrid {
    /// Classifies the grid of `settings` on the branch of `start_q`, centred on its
    /// `q1`, against the obstacles of `clearance` at the margin `margin` (m).
    ///
    /// ```
    /// use nalgebra::{Point2, Vector2};
    /// use trajred::geometry::{clearance::ArmClearance, obstacle::Obstacle};
    /// use trajred::model::arm::Robot;
    /// use trajred::plan::route::{RouteGrid, RouteSettings, Waypoint};
    /// let robot = Robot::default();
    /// let start = Vector2::new(0.785, 1.571);
    /// let target = robot.tip(&start) + Vector2::new(0.25, 0.0);
    /// // A ball dead centre on the straight path (fig1c): a way round exists.
    /// let ball = Obstacle::Ball { center: robot.tip(&start) + Vector2::new(0.125, 0.0), radius: 0.05 };
    /// let clearance = ArmClearance::new(&robot, &[ball]).unwrap();
    /// let mut grid = RouteGrid::new(&clearance, 0.01, &start, &RouteSettings::default());
    /// let end = Waypoint { sample: 600, position: target, velocity: Vector2::zeros() };
    /// let route = grid.search(&clearance, &start, &[end]).unwrap();
    /// assert!(route.certain);
    /// let last = *route.legs[0].last().unwrap();
    /// assert!((robot.tip(&last) - target).norm() < 1e-9);
    /// ```
    pub fn new(
        clearance: &ArmClearance,
        margin: f64,
        start_q: &Vector2<f64>,
        settings: &RouteSettings,
    ) -> Self {
        let branch = ElbowBranch::of(start_q);
        let band = settings.singular_band_rad;
        let q2_low = match branch {
            ElbowBranch::Positive => band,
            ElbowBranch::Negative => -PI + band,
        };
        let b = settings.block_cells.max(1);
        // At least one block each way: an empty grid has no cell to search.
        let n1 = settings.cells_q1.max(1).div_ceil(b) * b;
        let n2 = settings.cells_q2.max(1).div_ceil(b) * b;
        let mut grid = Self {
            robot: *clearance.robot(),
            margin,
            branch,
            n1,
            n2,
            q1_origin: start_q[0] - PI,
            q2_low,
            c1: 2.0 * PI / n1 as f64,
            c2: (PI - 2.0 * band) / n2 as f64,
            class: vec![BLOCKED; n1 * n2],
            stops: [None; 2],
            queries: 0,
        };
        grid.classify(clearance, b);
        grid
    }

    /// The largest of the two links' Lipschitz bounds over half a cell, in m: a route
    /// clears the margin to within twice this (see the module doc).
    pub fn resolution_m(&self) -> f64 {
        let b = self.bounds(0.5 * self.c1, 0.5 * self.c2);
        b[0].max(b[1])
    }

    /// Cells along `q1` and `q2`.
    pub fn cells(&self) -> (usize, usize) {
        (self.n1, self.n2)
    }

    /// Cells that are not blocked (count).
    pub fn passable_cells(&self) -> usize {
        self.class.iter().filter(|&&c| c != BLOCKED).count()
    }

    /// Per-link bounds on the clearance change over `|Δq1| ≤ a`, `|Δq2| ≤ b`, in m.
    fn bounds(&self, a: f64, b: f64) -> [f64; 2] {
        let [l1, l2] = [self.robot.links[0].length, self.robot.links[1].length];
        [l1 * a, (l1 + l2) * a + l2 * b]
    }

    fn centre(&self, i: f64, j: f64) -> Vector2<f64> {
        Vector2::new(
            self.q1_origin + (i + 0.5) * self.c1,
            self.q2_low + (j + 0.5) * self.c2,
        )
    }

    /// Per-link clearance at `q` where it is at most `within`, else `+∞`, in m.
    fn link_distances(clearance: &ArmClearance, q: &Vector2<f64>, within: f64) -> [f64; 2] {
        let arm = ArmPoints::at(clearance.robot(), q);
        let mut d = [f64::INFINITY; 2];
        clearance.for_each_pair_within_at(&arm, within, |p| {
            d[p.link] = d[p.link].min(p.distance);
        });
        d
    }

    fn classify(&mut self, clearance: &ArmClearance, b: usize) {
        let m = self.margin;
        let fine = self.bounds(0.5 * self.c1, 0.5 * self.c2);
        let half_block = (0.5 * b as f64 * self.c1, 0.5 * b as f64 * self.c2);
        let block = self.bounds(half_block.0, half_block.1);
        let within_block = m + ROOM_M + block[0].max(block[1]);
        let within_fine = m + ROOM_M + fine[0].max(fine[1]);
        for bi in 0..self.n1 / b {
            for bj in 0..self.n2 / b {
                let q = self.centre((bi * b) as f64 + 0.5 * b as f64 - 0.5, {
                    (bj * b) as f64 + 0.5 * b as f64 - 0.5
                });
                let d = Self::link_distances(clearance, &q, within_block);
                self.queries += 1;
                let uniform = if d[0] - block[0] >= m + ROOM_M && d[1] - block[1] >= m + ROOM_M {
                    Some(ROOMY)
                } else if d[0] + block[0] < m || d[1] + block[1] < m {
                    Some(BLOCKED)
                } else {
                    None
                };
                for i in bi * b..(bi + 1) * b {
                    for j in bj * b..(bj + 1) * b {
                        let c = match uniform {
                            Some(c) => c,
                            None => {
                                self.queries += 1;
                                let q = self.centre(i as f64, j as f64);
                                let d = Self::link_distances(clearance, &q, within_fine);
                                Self::class_of(d, fine, m)
                            }
                        };
                        self.class[i * self.n2 + j] = c;
                    }
                }
            }
        }
    }

    fn class_of(d: [f64; 2], bound: [f64; 2], m: f64) -> u8 {
        if d[0] - bound[0] >= m + ROOM_M && d[1] - bound[1] >= m + ROOM_M {
            ROOMY
        } else if d[0] - bound[0] >= m && d[1] - bound[1] >= m {
            CERTAIN
        } else if d[0].min(d[1]) >= m {
            NOMINAL
        } else if d[0] + bound[0] >= m && d[1] + bound[1] >= m {
            OPTIMISTIC
        } else {
            BLOCKED
        }
    }

    /// The cell of joint angles `q` on this grid's branch, or `None` off the strip.
    fn cell_of(&self, q: &Vector2<f64>) -> Option<(usize, usize)> {
        let q = &on_strip(q);
        let u = (q[0] - self.q1_origin) / self.c1;
        let i = u.floor().rem_euclid(self.n1 as f64) as usize % self.n1;
        let v = ((q[1] - self.q2_low) / self.c2).floor();
        if ElbowBranch::of(q) != self.branch {
            return None;
        }
        let j = v.clamp(0.0, (self.n2 - 1) as f64) as usize;
        Some((i, j))
    }

    /// Makes the cells around the endpoint `q` passable where their centre clears half
    /// of the endpoint's own clearance (see the module doc).
    fn open_endpoint(&mut self, clearance: &ArmClearance, q: &Vector2<f64>) {
        let Some((ci, cj)) = self.cell_of(q) else {
            return;
        };
        if self.class[ci * self.n2 + cj] >= NOMINAL {
            return;
        }
        let own = clearance.min_distance(q).min(self.margin);
        let r = ENDPOINT_BOX_CELLS as isize;
        for di in -r..=r {
            for dj in -r..=r {
                let j = cj as isize + dj;
                if j < 0 || j >= self.n2 as isize {
                    continue;
                }
                let i = (ci as isize + di).rem_euclid(self.n1 as isize) as usize;
                let k = i * self.n2 + j as usize;
                if self.class[k] != BLOCKED || self.stop_class(i, j.unsigned_abs()) == Some(BLOCKED)
                {
                    continue;
                }
                let qc = self.centre(i as f64, j as f64);
                if clearance.min_distance(&qc) >= 0.5 * own {
                    self.class[k] = OPTIMISTIC;
                }
            }
        }
        self.class[ci * self.n2 + cj] = self.class[ci * self.n2 + cj].max(OPTIMISTIC);
    }

    /// Searches a route from `start_q` through the waypoints' arm poses (inverse
    /// kinematics on the start's branch), in order. `Err` names the obstacles that close
    /// the first leg without a route.
    pub fn search(
        &mut self,
        clearance: &ArmClearance,
        start_q: &Vector2<f64>,
        waypoints: &[Waypoint],
    ) -> Result<Route, NoRoute> {
        let mut ends = vec![on_strip(start_q)];
        for w in waypoints {
            let q = self
                .robot
                .inverse_kinematics(&w.position, self.branch, start_q[0])
                .ok_or(NoRoute {
                    leg: ends.len() - 1,
                    obstacles: Vec::new(),
                    workspace_edge: true,
                    joint_limits: [false; 2],
                })?;
            ends.push(q);
        }
        for q in &ends {
            self.open_endpoint(clearance, q);
        }
        let mut legs = Vec::new();
        let mut certain = true;
        let mut cells = 0;
        for (leg, pair) in ends.windows(2).enumerate() {
            let (from, to) = (
                self.cell_of(&pair[0]).ok_or_else(|| self.edge(leg))?,
                self.cell_of(&pair[1]).ok_or_else(|| self.edge(leg))?,
            );
            let (dist, parent) = self.dijkstra(from, Some(to));
            if dist[to.0 * self.n2 + to.1] == u32::MAX {
                return Err(self.blame(clearance, leg, &dist, to));
            }
            let path = self.path(&parent, from, to);
            cells += path.len();
            certain &= interior(&path)
                .iter()
                .all(|&(i, j)| self.class[i * self.n2 + j] >= CERTAIN);
            let start = legs
                .last()
                .and_then(|l: &Vec<Vector2<f64>>| l.last().copied());
            legs.push(self.polyline(&path, start.unwrap_or(pair[0]), &pair[1]));
        }
        Ok(Route {
            legs,
            certain,
            cells,
        })
    }

    fn edge(&self, leg: usize) -> NoRoute {
        NoRoute {
            leg,
            obstacles: Vec::new(),
            workspace_edge: true,
            joint_limits: [false; 2],
        }
    }

    /// The passable-or-not neighbours of cell `(i, j)`: direction, cell, step cost.
    fn neighbours(&self, i: usize, j: usize) -> impl Iterator<Item = (u8, usize, usize, u32)> + '_ {
        const STEPS: [(isize, isize, u32); 8] = [
            (1, 0, 2),
            (-1, 0, 2),
            (0, 1, 2),
            (0, -1, 2),
            (1, 1, 3),
            (1, -1, 3),
            (-1, 1, 3),
            (-1, -1, 3),
        ];
        let (n1, n2) = (self.n1 as isize, self.n2 as isize);
        STEPS
            .iter()
            .enumerate()
            .filter_map(move |(dir, &(di, dj, w))| {
                let jj = j as isize + dj;
                if jj < 0 || jj >= n2 {
                    return None;
                }
                let ii = i as isize + di;
                if self.stops[0].is_some() && (ii < 0 || ii >= n1) {
                    return None;
                }
                let ii = ii.rem_euclid(n1);
                Some((dir as u8, ii as usize, jj as usize, w))
            })
    }

    /// A* over the passable cells, or Dijkstra over all reachable ones without a goal
    /// (Dial's buckets: small integer edge costs, 2 straight and 3 diagonal, times 1, 3
    /// 1, 2, 6 or 20 for a roomy, certain, nominal or optimistic cell entered; the octile heuristic
    /// `2·max + min` of the cell offsets, wrapping in `q1`, is consistent with them).
    /// Returns the costs from `from` (`u32::MAX`: unreached) and each cell's parent
    /// direction; with a goal, it stops once the goal's cost is final.
    fn dijkstra(&self, from: (usize, usize), goal: Option<(usize, usize)>) -> (Vec<u32>, Vec<u8>) {
        const WIDTH: usize = 128;
        let (n1, n2) = (self.n1, self.n2);
        let h = |k: usize| -> u32 {
            goal.map_or(0, |(gi, gj)| {
                let di = (k / n2).abs_diff(gi);
                let di = di.min(n1 - di) as u32;
                let dj = (k % n2).abs_diff(gj) as u32;
                2 * di.max(dj) + di.min(dj)
            })
        };
        let target = goal.map(|(i, j)| i * n2 + j);
        let mut dist = vec![u32::MAX; n1 * n2];
        let mut parent = vec![u8::MAX; n1 * n2];
        let mut buckets: Vec<Vec<(u32, u32)>> = vec![Vec::new(); WIDTH];
        let start = from.0 * n2 + from.1;
        dist[start] = 0;
        let mut f = h(start);
        buckets[f as usize % WIDTH].push((start as u32, 0));
        let mut pending = 1usize;
        while pending > 0 {
            let slot = f as usize % WIDTH;
            while let Some((k, g)) = buckets[slot].pop() {
                pending -= 1;
                let k = k as usize;
                if g != dist[k] {
                    continue;
                }
                if Some(k) == target {
                    return (dist, parent);
                }
                for (dir, ii, jj, w) in self.neighbours(k / n2, k % n2) {
                    let kk = ii * n2 + jj;
                    let weight = match self.class[kk] {
                        BLOCKED => continue,
                        OPTIMISTIC => 20,
                        NOMINAL => 6,
                        CERTAIN => 2,
                        _ => 1,
                    };
                    let nd = g + w * weight;
                    if nd < dist[kk] {
                        dist[kk] = nd;
                        parent[kk] = dir;
                        buckets[(nd + h(kk)) as usize % WIDTH].push((kk as u32, nd));
                        pending += 1;
                    }
                }
            }
            f += 1;
        }
        (dist, parent)
    }

    /// The cells from `from` to `to` following the parents back.
    fn path(&self, parent: &[u8], from: (usize, usize), to: (usize, usize)) -> Vec<(usize, usize)> {
        const BACK: [(isize, isize); 8] = [
            (-1, 0),
            (1, 0),
            (0, -1),
            (0, 1),
            (-1, -1),
            (-1, 1),
            (1, -1),
            (1, 1),
        ];
        let mut out = vec![to];
        let mut c = to;
        while c != from {
            let p = parent[c.0 * self.n2 + c.1];
            let (di, dj) = BACK[p as usize];
            let i = (c.0 as isize + di).rem_euclid(self.n1 as isize) as usize;
            let j = (c.1 as isize + dj) as usize;
            c = (i, j);
            out.push(c);
        }
        out.reverse();
        out
    }

    /// The joint-space polyline of a path: `start`, the centres of the path's interior
    /// cells (none when the leg's ends share a cell or lie in adjacent ones), then
    /// `end`; `q1` unwrapped from `start`, `end` to the turn of the path's last cell.
    /// Each point carries its cell's class for the shortening (`start` and `end` those
    /// of the first and last cells, one cell for both ends of a one-cell path).
    fn polyline(
        &self,
        path: &[(usize, usize)],
        start: Vector2<f64>,
        end: &Vector2<f64>,
    ) -> Vec<Vector2<f64>> {
        let class = |&(i, j): &(usize, usize)| self.class[i * self.n2 + j];
        let (first, last) = match (path.first(), path.last()) {
            (Some(f), Some(l)) => (*f, *l),
            _ => return vec![start, *end],
        };
        let mut pts = Vec::with_capacity(path.len() + 1);
        let mut floor = Vec::with_capacity(path.len() + 1);
        pts.push(start);
        floor.push(class(&first));
        let mut q1 = start[0];
        let n1 = self.n1 as isize;
        for (k, pair) in path.windows(2).enumerate() {
            // The nearest turn of the step between 8-adjacent cells (wrapping in q1).
            let di = (pair[1].0 as isize - pair[0].0 as isize + n1 / 2).rem_euclid(n1) - n1 / 2;
            q1 += di as f64 * self.c1;
            if k + 2 < path.len() {
                let (i, j) = pair[1];
                pts.push(Vector2::new(q1, self.centre(i as f64, j as f64)[1]));
                floor.push(class(&pair[1]));
            }
        }
        let mut e = *end;
        e[0] -= TAU * ((e[0] - q1) / TAU).round();
        pts.push(e);
        floor.push(class(&last));
        self.shorten(&pts, &floor)
    }

    /// Greedy shortening: from each kept point, the farthest later point whose straight
    /// segment crosses only cells at least as good as the worst cell between them.
    fn shorten(&self, pts: &[Vector2<f64>], class: &[u8]) -> Vec<Vector2<f64>> {
        let mut out = vec![pts[0]];
        let mut a = 0;
        while a + 1 < pts.len() {
            let mut best = a + 1;
            let mut worst = class[a + 1];
            for k in a + 2..pts.len() {
                worst = worst.min(class[k]).min(class[k - 1]);
                if self.segment_ok(&pts[a], &pts[k], worst.max(OPTIMISTIC)) {
                    best = k;
                } else if k > best + 40 {
                    break;
                }
            }
            out.push(pts[best]);
            a = best;
        }
        out
    }

    /// Every cell that the segment `a`–`b` (unwrapped) crosses, sampled at a quarter
    /// cell, is at least `floor`.
    fn segment_ok(&self, a: &Vector2<f64>, b: &Vector2<f64>, floor: u8) -> bool {
        let d = b - a;
        let steps = ((d[0].abs() / self.c1).max(d[1].abs() / self.c2) * 4.0).ceil() as usize;
        (0..=steps.max(1)).all(|s| {
            let q = a + d * (s as f64 / steps.max(1) as f64);
            self.cell_of(&q)
                .is_some_and(|(i, j)| self.class[i * self.n2 + j] >= floor)
        })
    }

    /// The obstacles bounding the cells reached from the leg's start, or from its end
    /// when that region names fewer.
    fn blame(
        &self,
        clearance: &ArmClearance,
        leg: usize,
        dist: &[u32],
        to: (usize, usize),
    ) -> NoRoute {
        let from_start = self.boundary(clearance, leg, dist);
        let (dist_end, _) = self.dijkstra(to, None);
        let from_end = self.boundary(clearance, leg, &dist_end);
        if from_end.obstacles.len() < from_start.obstacles.len() && !from_end.obstacles.is_empty() {
            from_end
        } else {
            from_start
        }
    }

    fn boundary(&self, clearance: &ArmClearance, leg: usize, dist: &[u32]) -> NoRoute {
        let n2 = self.n2;
        let mut hit = vec![false; clearance.obstacle_count()];
        let mut edge = false;
        let (mut stops, mut edge_q1) = ([false; 2], false);
        let fine = self.bounds(0.5 * self.c1, 0.5 * self.c2);
        let within = self.margin + fine[0].max(fine[1]);
        for (k, &dk) in dist.iter().enumerate() {
            if dk == u32::MAX {
                continue;
            }
            let (i, j) = (k / n2, k % n2);
            if j == 0 || j + 1 == n2 {
                edge = true;
            }
            for (_, ii, jj, _) in self.neighbours(i, j) {
                if self.class[ii * n2 + jj] != BLOCKED {
                    continue;
                }
                let q = self.centre(ii as f64, jj as f64);
                clearance.for_each_pair_within(&q, within, |p| hit[p.obstacle] = true);
                for (k, stop) in stops.iter_mut().enumerate() {
                    *stop |= self.stops[k].is_some_and(|[lo, hi]| q[k] < lo || q[k] > hi);
                }
            }
            // Without its wrap, the strip's seam in q1 bounds the region too: only the
            // q1 stops removed it.
            edge_q1 |= self.stops[0].is_some() && (i == 0 || i + 1 == self.n1);
        }
        stops[0] |= edge_q1;
        NoRoute {
            leg,
            obstacles: (0..hit.len()).filter(|&k| hit[k]).collect(),
            workspace_edge: edge,
            joint_limits: stops,
        }
    }
}

impl Route {
    /// The tip path of the route sampled at the plan's samples `0..=N`: each leg timed
    /// from its start sample to its waypoint's (a quintic in tip arc length, plus a
    /// cubic Hermite term that gives the start and waypoint velocities), then smoothed
    /// over [`SMOOTHING_S`]. `v0` is the start velocity (m/s).
    pub fn tip_path(
        &self,
        robot: &Robot,
        h: f64,
        v0: Vector2<f64>,
        waypoints: &[Waypoint],
    ) -> Vec<Point2<f64>> {
        timing::route_tip_path(&self.legs, |q| robot.tip(q), (h, v0), waypoints)
    }

    /// The double integrator's input (eq. 6) that follows [`Route::tip_path`]: with
    /// `v(j)` the central difference of the path (`v0` at the start, the target's
    /// velocity at the end), `ν(j) = (v(j+1) − v(j))/h`, in m/s², laid out as the
    /// planner's `ν`.
    pub fn reference_input(
        &self,
        robot: &Robot,
        h: f64,
        v0: Vector2<f64>,
        waypoints: &[Waypoint],
    ) -> Vec<f64> {
        timing::route_input(&self.tip_path(robot, h, v0, waypoints), h, v0, waypoints)
    }
}

/// The cells of a leg's path strictly between its ends: none when the ends share a cell
/// (a one-cell path) or lie in adjacent cells.
fn interior(path: &[(usize, usize)]) -> &[(usize, usize)] {
    path.get(1..path.len().saturating_sub(1)).unwrap_or(&[])
}

/// `q` with `q2` taken into `(−π, π]` (the strip's range; the same arm pose), unchanged
/// when it is there already.
fn on_strip(q: &Vector2<f64>) -> Vector2<f64> {
    let mut q = *q;
    if q[1] <= -PI || q[1] > PI {
        q[1] = q[1].rem_euclid(TAU);
        if q[1] > PI {
            q[1] -= TAU;
        }
    }
    q
}
