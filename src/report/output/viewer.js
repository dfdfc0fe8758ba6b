// The trajred run viewer: draws one run from the JSON blob #trajred-data. It runs as a
// module script, so its names stay in its own scope; `window.trajred` is its interface.
// World coordinates (m) are used as they are inside a group that flips y, so the
// attributes of the drawn elements are the world positions.
var NS = "http://www.w3.org/2000/svg";
var data = JSON.parse(document.getElementById("trajred-data").textContent);
var s = data.summary, S = data.series;
var n = S.t_s.length;
var dt = s.dt_s;
var robot = s.robot;
var l1 = robot.links[0].length_m, l2 = robot.links[1].length_m;
var base = robot.base_m;

function el(parent, name, attrs) {
  var e = document.createElementNS(NS, name);
  for (var k in attrs) e.setAttribute(k, attrs[k]);
  parent.appendChild(e);
  return e;
}
function pts(list) {
  return list.map(function (p) { return p[0] + "," + p[1]; }).join(" ");
}

// The main view frames the motion (start, target, paths and obstacles, plus 8 cm), as
// the paper's Fig. 1 does; the overview under it holds the whole reach.
var lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
function grow(p, r) {
  r = r || 0;
  lo = [Math.min(lo[0], p[0] - r), Math.min(lo[1], p[1] - r)];
  hi = [Math.max(hi[0], p[0] + r), Math.max(hi[1], p[1] + r)];
}
for (var j = 0; j < n; j++) {
  grow([S.x_m[j], S.y_m[j]]);
  grow([S.x_plan_m[j], S.y_plan_m[j]]);
}
data.initial_plan_m.forEach(function (p) { grow(p); });
grow(s.target_m, 0.02);
data.vias.forEach(function (v) { grow(v.position_m, 0.02); });
var motion = [lo.slice(), hi.slice()];
s.obstacles.forEach(function (o) {
  var r = o.radius_m || (o.half_extents_m ? Math.hypot(o.half_extents_m[0], o.half_extents_m[1]) : 0);
  var near = o.center_m[0] + r > motion[0][0] - 0.1 && o.center_m[0] - r < motion[1][0] + 0.1 &&
    o.center_m[1] + r > motion[0][1] - 0.1 && o.center_m[1] - r < motion[1][1] + 0.1;
  if (near) grow(o.center_m, r);
});
var half = 0.5 * Math.max(hi[0] - lo[0], hi[1] - lo[1]) + 0.08;
var c = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
var world = document.getElementById("world");
var size = +world.getAttribute("width");
world.setAttribute("viewBox", [c[0] - half, -(c[1] + half), 2 * half, 2 * half].join(" "));
var px = 2 * half / size; // metres per pixel

// A grid at a round step, labelled in m along the lower and left edges.
var raw = 2 * half / 6, mag = Math.pow(10, Math.floor(Math.log10(raw)));
var step = [1, 2, 5, 10].map(function (m) { return m * mag; }).find(function (v) { return v >= raw; });
var digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
var grid = el(world, "g", { stroke: "#e6e6e6", "stroke-width": px });
var labels = el(world, "g", { "font-size": 11 * px, fill: "#777" });
var g;
for (g = Math.ceil((c[0] - half) / step); g <= Math.floor((c[0] + half) / step); g++) {
  el(grid, "line", { x1: g * step, y1: -(c[1] - half), x2: g * step, y2: -(c[1] + half) });
  el(labels, "text", { x: g * step + 2 * px, y: -(c[1] - half) - 4 * px }).textContent = (g * step).toFixed(digits);
}
for (g = Math.ceil((c[1] - half) / step); g <= Math.floor((c[1] + half) / step); g++) {
  el(grid, "line", { x1: c[0] - half, y1: -g * step, x2: c[0] + half, y2: -g * step });
  if (g * step < c[1] + half - 14 * px) {
    el(labels, "text", { x: c[0] - half + 3 * px, y: -g * step - 3 * px }).textContent = (g * step).toFixed(digits);
  }
}
el(labels, "text", { x: c[0] + half - 4 * px, y: -(c[1] - half) - 18 * px, "text-anchor": "end" })
  .textContent = "x, y in m (grid " + step.toFixed(digits) + " m)";

var scene = el(world, "g", { id: "scene", transform: "scale(1,-1)" });

// Obstacles, each in a group that a track can move.
var obstacleGroups = s.obstacles.map(function (o, i) {
  var g = el(scene, "g", { "class": "obstacle", "data-index": i });
  var style = { fill: "#555", "fill-opacity": 0.85, stroke: "#222", "stroke-width": px };
  if (o.shape === "ball") {
    style.cx = o.center_m[0]; style.cy = o.center_m[1]; style.r = o.radius_m;
    el(g, "circle", style);
  } else if (o.shape === "capsule") {
    el(g, "line", {
      x1: o.segment_m[0][0], y1: o.segment_m[0][1], x2: o.segment_m[1][0], y2: o.segment_m[1][1],
      stroke: "#555", "stroke-opacity": 0.85, "stroke-width": 2 * o.radius_m, "stroke-linecap": "round"
    });
  } else if (o.shape === "cuboid") {
    var ca = Math.cos(o.angle_rad), sa = Math.sin(o.angle_rad), h = o.half_extents_m;
    style.points = pts([[-1, -1], [1, -1], [1, 1], [-1, 1]].map(function (k) {
      var u = k[0] * h[0], v = k[1] * h[1];
      return [o.center_m[0] + ca * u - sa * v, o.center_m[1] + sa * u + ca * v];
    }));
    el(g, "polygon", style);
  } else if (o.shape === "polygon") {
    style.points = pts(o.vertices_m);
    el(g, "polygon", style);
  }
  return g;
});

// Target, the plan at the start of motion, the plan in use so far, the path so far.
el(scene, "circle", {
  cx: s.target_m[0], cy: s.target_m[1], r: 0.02, fill: "#2ca02c", "fill-opacity": 0.15,
  stroke: "#2ca02c", "stroke-width": 1.5 * px
});
el(scene, "polyline", {
  points: pts(data.initial_plan_m), fill: "none", stroke: "#1f77b4", "stroke-opacity": 0.4,
  "stroke-width": 1.5 * px, "stroke-dasharray": [5 * px, 4 * px].join(",")
});
var planTrace = el(scene, "polyline", {
  id: "plan", fill: "none", stroke: "#1f77b4", "stroke-width": 1.5 * px,
  "stroke-dasharray": [2 * px, 2 * px].join(",")
});
var pathTrace = el(scene, "polyline", {
  id: "path", fill: "none", stroke: "#d62728", "stroke-width": 2 * px
});

// Where the safety filter changed the command: dots on the path, shown once passed.
var filterDots = [];
for (j = 0; j < n; j++) {
  if (S.filter_active[j]) {
    filterDots.push([j, el(scene, "circle", {
      "class": "filter", cx: S.x_m[j], cy: S.y_m[j], r: 3 * px, fill: "#ff7f0e"
    })]);
  }
}

// Via points: a dot at each, its time beside it (labels upright, so outside the flipped
// group), and the executed end-effector at that time, shown once passed.
var viaColor = "#9467bd";
var viaDots = data.vias.map(function (v, i) {
  var p = v.position_m;
  el(scene, "circle", {
    "class": "via", "data-index": i, "data-time-s": v.time_s, cx: p[0], cy: p[1], r: 5 * px,
    fill: viaColor, stroke: "#fff", "stroke-width": px
  });
  el(labels, "text", { "class": "via-label", x: p[0] + 8 * px, y: -p[1] - 8 * px, fill: viaColor })
    .textContent = "via " + i + ": t = " + v.time_s.toFixed(3) + " s";
  var j = sampleAt(v.time_s);
  return [j, el(scene, "circle", {
    "class": "via-actual", "data-index": i, "data-sample": j, cx: S.x_m[j], cy: S.y_m[j],
    r: 7 * px, fill: "none", stroke: viaColor, "stroke-width": 1.5 * px
  })];
});

// The arm: two capsules of the links' collision radii, joints as dots.
var arm = el(scene, "g", { id: "arm" });
var links = [1, 2].map(function (k) {
  return el(arm, "line", {
    id: "link" + k, stroke: k === 1 ? "#1f77b4" : "#4a98d0", "stroke-opacity": 0.55,
    "stroke-width": 2 * robot.links[k - 1].radius_m, "stroke-linecap": "round"
  });
});
var dots = [0, 1, 2].map(function () {
  return el(arm, "circle", { r: 3 * px, fill: "#123" });
});
var planDot = el(scene, "circle", {
  id: "plan-now", r: 5 * px, fill: "none", stroke: "#1f77b4", "stroke-width": 2 * px
});

// The overview: the same scene, the whole reach, and the main view's frame.
var overview = document.getElementById("overview");
var overviewArm = null;
if (overview) {
  var reach = 1.05 * (l1 + l2) + Math.max(robot.links[0].radius_m, robot.links[1].radius_m);
  var inset = +overview.getAttribute("width");
  overview.setAttribute("viewBox", [base[0] - reach, -(base[1] + reach), 2 * reach, 2 * reach].join(" "));
  el(overview, "rect", {
    x: base[0] - reach, y: -(base[1] + reach), width: 2 * reach, height: 2 * reach, fill: "#fff"
  });
  el(overview, "use", { href: "#scene" });
  // The arm again, at a width the small scale can show.
  overviewArm = el(overview, "polyline", {
    transform: "scale(1,-1)", fill: "none", stroke: "#1f77b4", "stroke-width": 6 * reach / inset,
    "stroke-linecap": "round", "stroke-linejoin": "round", "stroke-opacity": 0.7
  });
  el(overview, "rect", {
    x: c[0] - half, y: -(c[1] + half), width: 2 * half, height: 2 * half, fill: "none",
    stroke: "#d62728", "stroke-width": 2 * reach / inset
  });
}

// The cursor on the time-series figure.
var fig = document.querySelector("#series svg");
var cursor = null;
if (fig) {
  cursor = el(fig, "line", {
    y1: fig.getAttribute("data-top-px"), y2: fig.getAttribute("data-bottom-px"),
    stroke: "#000", "stroke-width": 1
  });
}
function figX(t) {
  var t0 = +fig.getAttribute("data-t0-s"), t1 = +fig.getAttribute("data-t1-s");
  var x0 = +fig.getAttribute("data-x0-px"), x1 = +fig.getAttribute("data-x1-px");
  return x0 + (t - t0) / (t1 - t0) * (x1 - x0);
}

function joints(j) {
  var q1 = S.q1_rad[j], q2 = S.q2_rad[j];
  var e = [base[0] + l1 * Math.cos(q1), base[1] + l1 * Math.sin(q1)];
  var tip = [e[0] + l2 * Math.cos(q1 + q2), e[1] + l2 * Math.sin(q1 + q2)];
  return [base.slice(), e, tip];
}

function trackOffset(i, t) {
  var tr = data.obstacle_tracks[i];
  if (!tr || !tr.t_s.length) return [0, 0];
  var k = 0;
  while (k + 1 < tr.t_s.length && tr.t_s[k + 1] <= t) k++;
  var p = tr.center_m[k];
  if (k + 1 < tr.t_s.length && t > tr.t_s[k]) {
    var a = (t - tr.t_s[k]) / (tr.t_s[k + 1] - tr.t_s[k]), q = tr.center_m[k + 1];
    p = [p[0] + a * (q[0] - p[0]), p[1] + a * (q[1] - p[1])];
  }
  var c0 = s.obstacles[i].center_m;
  return [p[0] - c0[0], p[1] - c0[1]];
}

var slider = document.getElementById("slider");
var label = document.getElementById("time");
var current = 0;

function draw(j) {
  current = j;
  var J = joints(j), t = S.t_s[j];
  for (var k = 0; k < 2; k++) {
    links[k].setAttribute("x1", J[k][0]); links[k].setAttribute("y1", J[k][1]);
    links[k].setAttribute("x2", J[k + 1][0]); links[k].setAttribute("y2", J[k + 1][1]);
  }
  for (k = 0; k < 3; k++) {
    dots[k].setAttribute("cx", J[k][0]); dots[k].setAttribute("cy", J[k][1]);
  }
  arm.setAttribute("data-sample", j);
  arm.setAttribute("data-t-s", t);
  arm.setAttribute("data-joints-m", J.map(function (p) { return p[0] + "," + p[1]; }).join(" "));
  if (overviewArm) overviewArm.setAttribute("points", pts(J));
  planDot.setAttribute("cx", S.x_plan_m[j]); planDot.setAttribute("cy", S.y_plan_m[j]);
  var plan = [], path = [];
  for (k = 0; k <= j; k++) {
    plan.push(S.x_plan_m[k] + "," + S.y_plan_m[k]);
    path.push(S.x_m[k] + "," + S.y_m[k]);
  }
  planTrace.setAttribute("points", plan.join(" "));
  filterDots.forEach(function (d) { d[1].setAttribute("visibility", d[0] <= j ? "visible" : "hidden"); });
  viaDots.forEach(function (d) { d[1].setAttribute("visibility", d[0] <= j ? "visible" : "hidden"); });
  pathTrace.setAttribute("points", path.join(" "));
  obstacleGroups.forEach(function (g, i) {
    var d = trackOffset(i, t);
    g.setAttribute("transform", "translate(" + d[0] + "," + d[1] + ")");
    // An obstacle exists for appear_s <= t <= vanish_s (summary.json; null: never vanishes).
    var ob = s.obstacles[i];
    var on = !(ob.appear_s > t) && !(ob.vanish_s != null && t > ob.vanish_s);
    g.setAttribute("visibility", on ? "visible" : "hidden");
  });
  if (cursor) {
    var x = figX(t);
    cursor.setAttribute("x1", x); cursor.setAttribute("x2", x);
  }
  slider.value = j;
  var cl = S.clearance_m[j];
  label.textContent = "t = " + t.toFixed(3) + " s · clearance " +
    (cl === null ? "∞" : (1e3 * cl).toFixed(1) + " mm") +
    (S.filter_active[j] ? " · safety filter acting" : "");
}

// The sample nearest to time t.
function sampleAt(t) {
  var j = Math.floor((t - S.t_s[0]) / dt + 0.5);
  return Math.max(0, Math.min(n - 1, isFinite(j) ? j : 0));
}

var playing = false, clock = 0, last = null;
var button = document.getElementById("play");
var speed = document.getElementById("speed");
function frame(now) {
  if (!playing) return;
  if (last !== null) clock += (now - last) / 1000 * (+speed.value);
  last = now;
  var j = sampleAt(clock);
  draw(j);
  if (j >= n - 1) { pause(); return; }
  requestAnimationFrame(frame);
}
function play() {
  if (current >= n - 1) current = 0;
  clock = S.t_s[current]; last = null; playing = true;
  button.textContent = "pause";
  requestAnimationFrame(frame);
}
function pause() { playing = false; button.textContent = "play"; }
button.addEventListener("click", function () { if (playing) pause(); else play(); });
slider.addEventListener("input", function () { pause(); draw(+slider.value); });
if (fig) {
  fig.addEventListener("click", function (ev) {
    var r = fig.getBoundingClientRect();
    var x = (ev.clientX - r.left) * (+fig.getAttribute("width")) / r.width;
    var t0 = +fig.getAttribute("data-t0-s"), t1 = +fig.getAttribute("data-t1-s");
    var x0 = +fig.getAttribute("data-x0-px"), x1 = +fig.getAttribute("data-x1-px");
    pause(); draw(sampleAt(t0 + (x - x0) / (x1 - x0) * (t1 - t0)));
  });
}

// A time in the address (#t=0.3) shows that sample, paused.
function fromHash() {
  var m = /(?:^#|&)t=([-+0-9.eE]+)/.exec(location.hash);
  if (m) { pause(); draw(sampleAt(parseFloat(m[1]))); }
}
window.addEventListener("hashchange", fromHash);
draw(0);
fromHash();

window.trajred = {
  data: data,
  /** The drawn joint positions [base, elbow, tip], each [x, y] in m. */
  pose: function () { return joints(current); },
  /** Shows the sample nearest to time t (s). */
  setTime: function (t) { pause(); draw(sampleAt(t)); },
  play: play,
  pause: pause
};
