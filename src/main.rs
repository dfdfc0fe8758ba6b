//! The `trajred` command line: runs scenarios and writes their outputs.
fn main() {
    let mut runs = Vec::new();
    for (name, _) in trajred::scenario::BUILT_IN {
        let s = trajred::scenario::Scenario::built_in(name)
            .unwrap()
            .unwrap();
        let t = std::time::Instant::now();
        let e = trajred::episode::run(&s).unwrap();
        runs.push((e, t.elapsed().as_secs_f64()));
    }
    for (e, _) in &runs {
        println!(
            "{} pre={} step={:e} plan_min={:.4} peak_track={:.5} goal_err={:.5}",
            e.scenario.name,
            e.pre_iterations,
            e.step_size,
            e.plan_min_clearance,
            e.peak_tracking_error,
            e.goal_error
        );
    }
    print!("{}", trajred::output::table::render(&runs));
}
