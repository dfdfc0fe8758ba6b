//! The per-scenario CSV: one row per control sample `j = 0..N`, SI units.
//!
//! Columns: `t` (s); `q1,q2` (rad); `dq1,dq2` (rad/s); `tau1,tau2` (N·m, applied over the
//! step that starts at the row); `x,y` (m) and `vx,vy` (m/s) of the end-effector;
//! `x_plan,y_plan,vx_plan,vy_plan` the feed-forward sample in use; `ax_cmd,ay_cmd` the
//! task-space command `ν` (m/s²); `clearance` the exact minimum arm–obstacle distance of
//! the engine state (m, `inf` without obstacles); `contact` 1 when Rapier's narrow phase
//! held an arm–obstacle contact point with distance ≤ 0; `filter_active` 1 when the
//! safety filter changed the learned command at this sample, and `filter_dnu` how much,
//! `‖ν − ν_cmd‖` (m/s², 0 when inactive; `ax_cmd,ay_cmd` are the command after it).
//! When the scenario sets some limit (`robot.links[i]`: `torque_limit_nm`,
//! `joint_limits_rad` or `velocity_limit_radps`), `tau1,tau2` are the commanded torque
//! and `tau1_applied,tau2_applied` (N·m) follow `filter_dnu`: what the motors applied,
//! the command saturated at the torque limits (without any limit the columns are left
//! out and `tau1,tau2` are both).
//! Rows after `T` (the scenario's `hold_s`) hold the final planned state. Then, for every
//! obstacle `i` (0-based, in file order, static ones too): `o{i}_x,o{i}_y` its centre as
//! the file describes it (`center_m`, the path placement or the waypoints; for a polygon
//! the point its `vertices_m` are offsets from, not their mean) moved by its motion to
//! the row's time (m), and `o{i}_present` 1 while it exists, else 0.

use super::{csv_text, num};
use crate::run::Episode;

/// The header line of the columns every run has (the obstacle columns follow,
/// [`header`]).
pub const HEADER: &str = "t,q1,q2,dq1,dq2,tau1,tau2,x,y,vx,vy,x_plan,y_plan,vx_plan,vy_plan,ax_cmd,ay_cmd,clearance,contact,filter_active,filter_dnu";

/// The whole header of a run with `obstacles` obstacles: [`HEADER`], then
/// `o{i}_x,o{i}_y,o{i}_present` per obstacle.
pub fn header(obstacles: usize) -> String {
    let mut h = HEADER.to_string();
    for i in 0..obstacles {
        h.push_str(&format!(",o{i}_x,o{i}_y,o{i}_present"));
    }
    h
}

/// The CSV text of one run.
pub fn render(episode: &Episode) -> String {
    let scenario = &episode.scenario;
    let count = scenario.obstacles.len();
    let limits = scenario.has_limits();
    let mut head = header(count);
    if limits {
        head = head.replacen("filter_dnu", "filter_dnu,tau1_applied,tau2_applied", 1);
    }
    csv_text(&mut ::csv::WriterBuilder::new(), |w| {
        w.write_record(head.split(','))?;
        for r in &episode.rows {
            let numbers = [
                r.t,
                r.q[0],
                r.q[1],
                r.qd[0],
                r.qd[1],
                r.tau[0],
                r.tau[1],
                r.x.x,
                r.x.y,
                r.v.x,
                r.v.y,
                r.x_plan.x,
                r.x_plan.y,
                r.v_plan.x,
                r.v_plan.y,
                r.a_cmd.x,
                r.a_cmd.y,
                r.clearance,
            ];
            for x in numbers {
                w.write_field(num(x))?;
            }
            w.write_field(u8::from(r.contact).to_string())?;
            w.write_field(u8::from(r.filter_active).to_string())?;
            w.write_field(num(r.filter_dnu))?;
            if limits {
                w.write_field(num(r.tau_applied[0]))?;
                w.write_field(num(r.tau_applied[1]))?;
            }
            for (k, o) in scenario.obstacle_states(r.t).iter().enumerate() {
                let c = scenario.described_position(k, r.t);
                w.write_field(num(c.x))?;
                w.write_field(num(c.y))?;
                w.write_field(u8::from(o.present).to_string())?;
            }
            w.write_record(None::<&[u8]>)?;
        }
        Ok(())
    })
}
