//! The viewer page in a real browser: `fig1c.html` from the default run is opened in
//! headless Chromium at a few times (`fig1c.html#t=…`), and the arm it draws must be
//! the CSV's pose at that time: the link capsules' end points equal the forward
//! kinematics of the CSV's `q1, q2` within 1e-6 m.
//!
//! Without a Chromium (`chromium`, `chromium-browser`, `google-chrome`, or the program
//! named by `TRAJRED_CHROMIUM`), the test says why and passes; `.ci/run` installs one.
//!
//! The layout at a 900 px wide window: no sideways scroll, and the whole-arm inset at
//! least 160 px wide (measured by a script the test appends to a copy of the page).
//! A scene with a via point: the page draws it at the scenario's position, and the
//! arm's tip at its time where the CSV has it.
//!
//! An n-link run (`three_link`, and `elbow` with its ball): its page draws three link
//! capsules, `#link1 … #link3`, at the forward kinematics of the CSV's `q1..q3` within
//! 1e-6 m, the last one ending at the CSV's end effector, and its `paths.svg` draws all
//! three links at the start and at the end.
//!
//! With `TRAJRED_SCREENSHOT=FILE.png` set, it also saves a screenshot of the page at
//! t = 0.3 s there (the README's picture was made that way).

use nalgebra::{Point2, Vector2};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common;
use common::{bin, scratch};

/// The first browser that answers `--version`.
fn chromium() -> Option<String> {
    let mut names: Vec<String> = std::env::var("TRAJRED_CHROMIUM").into_iter().collect();
    names.extend(["chromium", "chromium-browser", "google-chrome"].map(String::from));
    names.into_iter().find(|n| {
        Command::new(n)
            .arg("--version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    })
}

/// Runs headless `browser` with `args` and its own profile folder, killing it after
/// two minutes.
fn headless(browser: &str, profile: &Path, args: &[String]) -> Output {
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--hide-scrollbars",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("start the browser");
    // Read the output while the browser runs: a page's DOM outgrows the pipe's buffer.
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut bytes = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut bytes).map(|_| bytes)
    });
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("{browser} did not finish within 120 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let stdout = reader.join().unwrap().unwrap();
    Output {
        status,
        stdout,
        stderr: Vec::new(),
    }
}

/// The value of attribute `name` of the first element whose start tag begins with
/// `start` in `dom`.
fn attribute(dom: &str, start: &str, name: &str) -> String {
    let at = dom
        .find(start)
        .unwrap_or_else(|| panic!("no {start} in the page"));
    let tag = &dom[at..at + dom[at..].find('>').unwrap()];
    let key = format!(" {name}=\"");
    let from = tag
        .find(&key)
        .unwrap_or_else(|| panic!("{start} has no {name}: {tag}"))
        + key.len();
    tag[from..from + tag[from..].find('"').unwrap()].to_string()
}

fn number(dom: &str, start: &str, name: &str) -> f64 {
    let text = attribute(dom, start, name);
    text.parse()
        .unwrap_or_else(|_| panic!("{start} {name} = {text:?} is not a number"))
}

/// The drawn link axes: (start, end) of `#link1` and `#link2`, in m.
fn drawn_links(dom: &str) -> [(Point2<f64>, Point2<f64>); 2] {
    let [a, b] = drawn_chain(dom, 2)[..] else {
        unreachable!()
    };
    [a, b]
}

/// The drawn link axes of an `n`-link page: (start, end) of `#link1 … #linkn`, in m.
fn drawn_chain(dom: &str, n: usize) -> Vec<(Point2<f64>, Point2<f64>)> {
    (1..=n)
        .map(|k| {
            let tag = format!(r#"<line id="link{k}""#);
            (
                Point2::new(number(dom, &tag, "x1"), number(dom, &tag, "y1")),
                Point2::new(number(dom, &tag, "x2"), number(dom, &tag, "y2")),
            )
        })
        .collect()
}

/// The page's address at `time` (s) and the DOM `browser` makes of it.
fn dom_at(browser: &str, profile: &Path, page: &Path, time: f64) -> (String, String) {
    let url = format!("file://{}#t={time}", page.display());
    let out = headless(browser, profile, &["--dump-dom".into(), url.clone()]);
    (url, String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Self-contained: the only address in the page `html` is the SVG namespace.
fn assert_offline(html: &str) {
    assert_eq!(
        html.matches("http").count(),
        html.matches("http://www.w3.org/2000/svg").count(),
        "the page refers to the network"
    );
}

/// The CSV's rows as numbers, and the index of each named column.
fn csv(text: &str) -> (Vec<Vec<f64>>, impl Fn(&str) -> usize + '_) {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|f| f.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let column = move |name: &str| header.iter().position(|h| *h == name).unwrap();
    (rows, column)
}

#[test]
fn the_page_draws_the_csv_pose_at_the_chosen_time() {
    let Some(browser) = chromium() else {
        println!(
            "skipped: no Chromium found (chromium, chromium-browser, google-chrome or \
             $TRAJRED_CHROMIUM); `apt-get install chromium` to run this test"
        );
        return;
    };
    let dir = scratch("viewer");
    let run = bin()
        .current_dir(&dir)
        .args(["--out", "out"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{run:?}");
    let page = dir.join("out").join("fig1c.html");
    let html = std::fs::read_to_string(&page).unwrap();
    assert_offline(&html);
    let text = std::fs::read_to_string(dir.join("out").join("fig1c.csv")).unwrap();
    let (rows, column) = csv(&text);
    let (t, q1, q2, x, y) = (
        column("t"),
        column("q1"),
        column("q2"),
        column("x"),
        column("y"),
    );
    let robot = common::built_in("fig1c").robot;

    // Times between samples too (the page shows the nearest sample), and the last one.
    for time in [0.0, 0.1234, 0.3, 0.4567, 0.6] {
        let (url, dom) = dom_at(&browser, &dir.join("profile"), &page, time);
        let j = attribute(&dom, r#"<g id="arm""#, "data-sample")
            .parse::<usize>()
            .unwrap();
        let nearest = (0..rows.len())
            .min_by(|a, b| {
                let d = |k: usize| (rows[k][t] - time).abs();
                d(*a).total_cmp(&d(*b))
            })
            .unwrap();
        assert_eq!(j, nearest, "{url}: drawn sample");
        let q = Vector2::new(rows[j][q1], rows[j][q2]);
        let expected = [robot.link_segment(0, &q), robot.link_segment(1, &q)];
        for (k, (drawn, want)) in drawn_links(&dom).iter().zip(expected).enumerate() {
            for (d, w) in [(drawn.0, want.0), (drawn.1, want.1)] {
                assert!(
                    (d - w).norm() < 1e-6,
                    "{url}: link {} drawn at {d}, CSV pose gives {w}",
                    k + 1
                );
            }
        }
        // The tip is also the CSV's end-effector position.
        let tip = drawn_links(&dom)[1].1;
        assert!((tip - Point2::new(rows[j][x], rows[j][y])).norm() < 1e-6);
    }

    if let Ok(png) = std::env::var("TRAJRED_SCREENSHOT") {
        let url = format!("file://{}#t=0.3", page.display());
        let out = headless(
            &browser,
            &dir.join("profile"),
            &[
                format!("--screenshot={png}"),
                "--window-size=1120,800".into(),
                url,
            ],
        );
        assert!(out.status.success() && Path::new(&png).exists(), "{png}");
    }
}

/// The via scene of tests/route.rs (met): a via point at (0.415, 2.30) m at 0.3 s.
const VIA_SCENE: &str = "name = \"via_scene\"\n[target]\noffset_m = [0.25, 0.0]\n\
[[via]]\ntime_s = 0.3\nposition_m = [0.415, 2.30]\nvelocity_mps = [0.5, 0.0]\n\
[[obstacles]]\nshape = \"ball\"\npath_fraction = 0.5\npath_offset_m = 0.0\nradius_m = 0.05\n";

/// A script appended to a copy of the page: it writes the layout's sizes, in px, into
/// `<pre id="layout">` for `--dump-dom` to show.
const MEASURE: &str = r#"<script type="module">
var d = document.documentElement, o = document.getElementById("overview").getBoundingClientRect();
var w = document.getElementById("world").getBoundingClientRect();
var pre = document.createElement("pre"); pre.id = "layout";
pre.textContent = [d.scrollWidth, d.clientWidth, o.width, o.height, w.width].join(" ");
document.body.appendChild(pre);
</script>"#;

#[test]
fn the_page_fits_900_px_and_draws_the_via_points_at_their_times() {
    let Some(browser) = chromium() else {
        println!("skipped: no Chromium found");
        return;
    };
    let dir = scratch("via");
    std::fs::write(dir.join("via_scene.toml"), VIA_SCENE).unwrap();
    let run = bin()
        .current_dir(&dir)
        .args(["run", "via_scene.toml", "--out", "out"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{run:?}");
    let page = dir.join("out").join("via_scene.html");
    let html = std::fs::read_to_string(&page).unwrap();
    let measured = dir.join("out").join("measured.html");
    std::fs::write(
        &measured,
        html.replace("</body>", &format!("{MEASURE}\n</body>")),
    )
    .unwrap();
    let out = headless(
        &browser,
        &dir.join("profile"),
        &[
            "--window-size=900,800".into(),
            "--dump-dom".into(),
            format!("file://{}#t=0.6", measured.display()),
        ],
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    let at = dom
        .find(r#"<pre id="layout">"#)
        .expect("the layout script ran")
        + 17;
    let sizes: Vec<f64> = dom[at..at + dom[at..].find('<').unwrap()]
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let [scroll, client, inset_w, inset_h, world_w] = sizes[..] else {
        panic!("{sizes:?}")
    };
    assert!(
        scroll <= client,
        "sideways scroll at 900 px: {scroll} > {client} px"
    );
    assert!(
        inset_w >= 160.0 && inset_h >= 160.0,
        "inset {inset_w} × {inset_h} px"
    );
    assert!(world_w >= 400.0, "world view {world_w} px");

    // The via point where the scenario has it, its time beside it, and the tip at that
    // time where the CSV has it (shown: t = 0.6 s is past it).
    let via = r#"<circle class="via" data-index="0""#;
    assert_eq!(number(&dom, via, "data-time-s"), 0.3);
    let p = Point2::new(number(&dom, via, "cx"), number(&dom, via, "cy"));
    assert!(
        (p - Point2::new(0.415, 2.30)).norm() < 1e-12,
        "via drawn at {p}"
    );
    assert!(dom.contains("via 0: t = 0.300 s"), "no via time label");
    let text = std::fs::read_to_string(dir.join("out").join("via_scene.csv")).unwrap();
    let (rows, column) = csv(&text);
    let (t, x, y) = (column("t"), column("x"), column("y"));
    let actual = r#"<circle class="via-actual" data-index="0""#;
    let j: usize = attribute(&dom, actual, "data-sample").parse().unwrap();
    assert!(
        (rows[j][t] - 0.3).abs() < 1e-9,
        "sample {j} at {} s",
        rows[j][t]
    );
    let drawn = Point2::new(number(&dom, actual, "cx"), number(&dom, actual, "cy"));
    assert!((drawn - Point2::new(rows[j][x], rows[j][y])).norm() < 1e-9);
    assert_eq!(attribute(&dom, actual, "visibility"), "visible");
}

/// A run with trials (`run --trials 3`): the page shows the error against the trial
/// (`#trials`, the figure of `NAME_trials.svg`, one point per trial) after the time
/// series and still fits 900 px; the same run without trials has no such figure.
#[test]
fn the_page_of_a_run_with_trials_shows_the_error_against_the_trial() {
    let dir = scratch("viewer_trials");
    std::fs::write(dir.join("free.toml"), common::built_in_text("free")).unwrap();
    for (out, trials) in [("once", None), ("learned", Some("3"))] {
        let mut cmd = bin();
        cmd.current_dir(&dir)
            .args(["run", "free.toml", "--mass-scale", "0.8", "--out", out]);
        if let Some(k) = trials {
            cmd.args(["--trials", k]);
        }
        let run = cmd.output().unwrap();
        assert!(run.status.success(), "{run:?}");
    }
    let once = std::fs::read_to_string(dir.join("once").join("free.html")).unwrap();
    assert!(!once.contains(r#"<div id="trials">"#));
    let learned = dir.join("learned");
    let html = std::fs::read_to_string(learned.join("free.html")).unwrap();
    let figure = std::fs::read_to_string(learned.join("free_trials.svg")).unwrap();
    assert!(
        html.contains(&format!("<div id=\"trials\">\n{figure}</div>")),
        "the page lacks the trials figure"
    );
    let Some(browser) = chromium() else {
        println!("skipped the browser half: no Chromium found");
        return;
    };
    let measured = learned.join("measured.html");
    let probe = r##"<script type="module">
var f = document.querySelector("#trials svg"), r = f.getBoundingClientRect();
var pre = document.createElement("pre"); pre.id = "layout";
pre.textContent = [document.documentElement.scrollWidth, document.documentElement.clientWidth,
  r.width, r.height, f.querySelectorAll("polyline").length].join(" ");
document.body.appendChild(pre);
</script>"##;
    std::fs::write(
        &measured,
        html.replace("</body>", &format!("{probe}\n</body>")),
    )
    .unwrap();
    let out = headless(
        &browser,
        &dir.join("profile"),
        &[
            "--window-size=900,800".into(),
            "--dump-dom".into(),
            format!("file://{}#t=0.2", measured.display()),
        ],
    );
    let dom = String::from_utf8_lossy(&out.stdout);
    let at = dom.find(r#"<pre id="layout">"#).expect("the probe ran") + 17;
    let sizes: Vec<f64> = dom[at..at + dom[at..].find('<').unwrap()]
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let [scroll, client, w, h, lines] = sizes[..] else {
        panic!("{sizes:?}")
    };
    assert!(scroll <= client, "sideways scroll: {scroll} > {client} px");
    assert!(w >= 300.0 && h >= 200.0, "trials figure {w} × {h} px");
    assert_eq!(lines, 2.0, "position error and speed");
    // The page still plays the run: the arm is drawn.
    assert!(dom.contains(r#"<g id="arm""#));
}

#[test]
fn the_page_of_an_n_link_run_draws_every_link_at_the_csv_pose() {
    let dir = scratch("viewer_chain");
    for name in ["three_link", "elbow"] {
        let text = trajred::scenario::CHAIN_BUILT_IN
            .iter()
            .find(|(n, _)| *n == name)
            .unwrap()
            .1;
        std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
    }
    let run = bin()
        .current_dir(&dir)
        .args(["run", "three_link.toml", "elbow.toml", "--out", "out"])
        .output()
        .unwrap();
    assert!(run.status.success(), "{run:?}");
    // paths.svg: one panel per run, each with the three links at the start and the end.
    let paths = std::fs::read_to_string(dir.join("out").join("paths.svg")).unwrap();
    assert!(paths.contains("(a) three_link: reached") && paths.contains("(b) elbow: reached"));
    let arm_lines = paths.matches(r#"stroke-opacity="0.35""#).count();
    assert_eq!(arm_lines, 2 * 2 * 3, "two runs, two poses, three links");
    let Some(browser) = chromium() else {
        println!("skipped the browser half: no Chromium found");
        return;
    };
    for name in ["three_link", "elbow"] {
        let page = dir.join("out").join(format!("{name}.html"));
        let html = std::fs::read_to_string(&page).unwrap();
        assert_offline(&html);
        let s = trajred::scenario::ChainRun::from_toml(
            &format!("{name}.toml"),
            &std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap(),
        )
        .unwrap();
        let chain = s.arm.chain;
        let text = std::fs::read_to_string(dir.join("out").join(format!("{name}.csv"))).unwrap();
        let (rows, column) = csv(&text);
        let (t, x, y) = (column("t"), column("x"), column("y"));
        let qs = [column("q1"), column("q2"), column("q3")];
        for time in [0.0, 0.2345, 0.6] {
            let (url, dom) = dom_at(&browser, &dir.join("profile"), &page, time);
            let j: usize = attribute(&dom, r#"<g id="arm""#, "data-sample")
                .parse()
                .unwrap();
            assert!(
                (rows[j][t] - time).abs() <= 0.5 * s.arm.dt + 1e-12,
                "{url}: sample {j}"
            );
            assert!(!dom.contains(r#"<line id="link4""#), "{url}: a fourth link");
            let q = trajred::model::chain::Chain::joint_vector(&qs.map(|c| rows[j][c]));
            let drawn = drawn_chain(&dom, 3);
            for (k, (a, b)) in drawn.iter().enumerate() {
                let (wa, wb) = chain.link_segment(k, &q);
                assert!(
                    (a - wa).norm() < 1e-6 && (b - wb).norm() < 1e-6,
                    "{url}: link {} drawn from {a} to {b}, the CSV pose gives {wa} to {wb}",
                    k + 1
                );
            }
            let tip = drawn[2].1;
            assert!(
                (tip - Point2::new(rows[j][x], rows[j][y])).norm() < 1e-6,
                "{url}: tip {tip}"
            );
            // The joints the page reports: base, two joints between links, tip.
            let joints = attribute(&dom, r#"<g id="arm""#, "data-joints-m");
            assert_eq!(joints.split(' ').count(), 4, "{joints}");
        }
    }
}
