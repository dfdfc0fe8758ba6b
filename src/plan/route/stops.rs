//! The joints' stops as obstacles of the route's grid ([`RouteGrid::with_joint_limits`]).

use super::{RouteGrid, BLOCKED, OPTIMISTIC};
use std::f64::consts::TAU;

impl RouteGrid {
    /// The grid with the joints' stops `limits` (rad, `[lo, hi]` of `q1` and of `q2`
    /// relative to link 1; `None`: none) as obstacles in `(q1, q2)`: a cell wholly
    /// outside a joint's stops is blocked, one that straddles them is at best
    /// optimistic. `q1`'s stops are kept only when they lie within the strip
    /// (`q1(0) ± π`); the grid then stops wrapping in `q1`, as no motion within them
    /// passes the strip's seam. Stops reaching past the strip are left to the plan
    /// (its joint-angle bound, [`crate::plan::regime`]), so "no route" stays certain.
    /// An endpoint outside its stops has no route (the run judges that first).
    pub fn with_joint_limits(mut self, limits: &[Option<[f64; 2]>; 2]) -> Self {
        let strip = [self.q1_origin, self.q1_origin + TAU];
        self.stops[0] = limits[0].filter(|[lo, hi]| *lo > strip[0] && *hi < strip[1]);
        self.stops[1] = limits[1];
        if self.stops == [None; 2] {
            return self;
        }
        for i in 0..self.n1 {
            for j in 0..self.n2 {
                if let Some(c) = self.stop_class(i, j) {
                    let k = i * self.n2 + j;
                    self.class[k] = self.class[k].min(c);
                }
            }
        }
        self
    }

    /// The best class cell `(i, j)` may have by the joints' stops: blocked wholly
    /// outside them, optimistic across them, `None` wholly inside.
    pub(super) fn stop_class(&self, i: usize, j: usize) -> Option<u8> {
        let q = self.centre(i as f64, j as f64);
        let half = [0.5 * self.c1, 0.5 * self.c2];
        (0..2)
            .filter_map(|k| {
                let [lo, hi] = self.stops[k]?;
                let out = (lo - q[k]).max(q[k] - hi);
                (out > -half[k]).then_some(if out > half[k] { BLOCKED } else { OPTIMISTIC })
            })
            .min()
    }
}
