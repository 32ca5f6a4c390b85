/* flockform report viewer: a small canvas player for recorded trajectories.
 * Vanilla JS, no network. Each <div class="ff-viewer" data-payload="ID"> reads the
 * JSON in <script type="application/json" id="ID"> (built by
 * flockform.report.viewer.viewer_payload) and gets play/pause, a time slider,
 * a speed menu, layer toggles and a timeline with the recorded events.
 * 3-D data (dim = 3) are drawn as an orthographic projection that the mouse
 * turns (drag on the picture: orbit; the "view" menu: top, front, side).
 * window.flockformViewers lists the players (used by the browser test).
 */
(function () {
  "use strict";
  var KIND_COLOURS = {fail: "#d62728", detect: "#ff7f0e", expand: "#1f77b4", shrink: "#9467bd", restore: "#2ca02c", "ring-switch": "#8c564b"};
  var SPEEDS = [0.5, 1, 2, 4, 8, 16];
  /* Timeline rows: failures on the upper half, detections on the lower half, so that a detection
   * at the moment of the failure does not hide it; everything else spans the whole bar. */
  var TICK_ROWS = {fail: [2, 11], detect: [13, 11]};
  var VIEWS = {orbit: null, top: [0, Math.PI / 2], front: [0, 0], side: [Math.PI / 2, 0]};

  function el(tag, attrs, parent) {
    var e = document.createElement(tag);
    Object.keys(attrs || {}).forEach(function (k) {
      if (k === "text") { e.textContent = attrs[k]; } else { e.setAttribute(k, attrs[k]); }
    });
    if (parent) { parent.appendChild(e); }
    return e;
  }

  function Viewer(root, data) {
    this.root = root;
    this.data = data;
    this.nFrames = data.t.length;
    this.frame = 0;
    this.simTime = data.t[0];
    this.speed = 4;
    this.playing = false;
    this.timer = null;
    this.layers = {edges: true, circles: true, obstacles: true, trails: true, follow: Boolean(data.follow)};
    this.dim = data.dim === 3 ? 3 : 2;
    this.yaw = 0.6;
    this.pitch = 0.5;
    this.bounds = this.computeBounds();
    this.build();
    this.draw();
  }

  Viewer.prototype.computeBounds = function () {
    var d = this.data, lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    function grow(x, y, pad) {
      lo[0] = Math.min(lo[0], x - pad); lo[1] = Math.min(lo[1], y - pad);
      hi[0] = Math.max(hi[0], x + pad); hi[1] = Math.max(hi[1], y + pad);
    }
    for (var f = 0; f < this.nFrames; f++) {
      for (var i = 0; i < d.n; i++) { var a = this.agent(f, i); grow(a[0], a[1], 0); }
      var l = this.leaderAt(f);
      grow(l[0], l[1], this.maxCircle(f));
    }
    var self = this;
    (d.obstacles || []).forEach(function (o) { var c = self.project(o.x, o.y, o.z || 0); grow(c[0], c[1], o.range); });
    if (this.dim === 2) {
      /* a wall within one span of the picture's centre grows the box to its nearest point */
      var span = Math.max(hi[0] - lo[0], hi[1] - lo[1]), cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
      (d.walls || []).forEach(function (w) {
        var off = (cx - w.x) * w.nx + (cy - w.y) * w.ny;
        if (Math.abs(off) <= span) { grow(cx - off * w.nx, cy - off * w.ny, 0.5); }
      });
    }
    return {lo: lo, hi: hi};
  };

  /* The orthographic projection of a point: the identity in 2-D; in 3-D a turn by yaw about z,
   * then by pitch about the screen's horizontal axis (pitch = π/2 looks from above). */
  Viewer.prototype.project = function (x, y, z) {
    if (this.dim === 2) { return [x, y]; }
    var cy = Math.cos(this.yaw), sy = Math.sin(this.yaw), cp = Math.cos(this.pitch), sp = Math.sin(this.pitch);
    var u = cy * x + sy * y, w = -sy * x + cy * y;
    return [u, cp * z + sp * w, -sp * z + cp * w];
  };

  Viewer.prototype.agent = function (f, i) {
    var q = this.data.q[f], k = this.dim * i;
    return this.dim === 2 ? [q[k], q[k + 1]] : this.project(q[k], q[k + 1], q[k + 2]);
  };

  Viewer.prototype.leaderAt = function (f) {
    var l = this.data.leader[f];
    return this.dim === 2 ? [l[0], l[1]] : this.project(l[0], l[1], l[2]);
  };

  /* Points of a desired circle of radius rad around the leader, in its plane (normal data.normal). */
  Viewer.prototype.circlePoints = function (f, rad) {
    var l = this.data.leader[f], n = this.data.normal || [0, 0, 1], pts = [], k;
    var a = Math.abs(n[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0];
    var e1 = [n[1] * a[2] - n[2] * a[1], n[2] * a[0] - n[0] * a[2], n[0] * a[1] - n[1] * a[0]];
    var m = Math.hypot(e1[0], e1[1], e1[2]);
    e1 = [e1[0] / m, e1[1] / m, e1[2] / m];
    var e2 = [n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2], n[0] * e1[1] - n[1] * e1[0]];
    for (k = 0; k <= 64; k++) {
      var c = Math.cos(2 * Math.PI * k / 64) * rad, s = Math.sin(2 * Math.PI * k / 64) * rad;
      pts.push(this.project(l[0] + c * e1[0] + s * e2[0], l[1] + c * e1[1] + s * e2[1], l[2] + c * e1[2] + s * e2[2]));
    }
    return pts;
  };

  Viewer.prototype.circlesAt = function (f) {
    var d = this.data;
    return d.circles ? d.circles : [d.dL[f]];
  };

  Viewer.prototype.maxCircle = function (f) {
    return Math.max.apply(null, this.circlesAt(f));
  };

  Viewer.prototype.build = function () {
    var self = this, d = this.data;
    this.canvas = el("canvas", {width: 560, height: 420, "class": "ff-canvas"}, this.root);
    var bar = el("div", {"class": "ff-controls"}, this.root);
    this.playButton = el("button", {type: "button", "class": "ff-play", text: "Play"}, bar);
    this.playButton.addEventListener("click", function () { if (self.playing) { self.pause(); } else { self.play(); } });
    this.slider = el("input", {type: "range", min: 0, max: this.nFrames - 1, value: 0, step: 1, "class": "ff-slider", "aria-label": "time"}, bar);
    this.slider.addEventListener("input", function () { self.pause(); self.setFrame(parseInt(self.slider.value, 10)); });
    this.clock = el("span", {"class": "ff-clock"}, bar);
    var speedLabel = el("label", {text: " speed "}, bar);
    this.speedSelect = el("select", {"class": "ff-speed"}, speedLabel);
    SPEEDS.forEach(function (s) {
      var o = el("option", {value: s, text: s + "\u00d7"}, self.speedSelect);
      if (s === self.speed) { o.selected = true; }
    });
    this.speedSelect.addEventListener("change", function () { self.speed = parseFloat(self.speedSelect.value); });
    if (this.dim === 3) {
      var viewLabel = el("label", {text: " view "}, bar);
      this.viewSelect = el("select", {"class": "ff-view"}, viewLabel);
      Object.keys(VIEWS).forEach(function (v) { el("option", {value: v, text: v}, self.viewSelect); });
      this.viewSelect.addEventListener("change", function () { self.setView(self.viewSelect.value); });
      var dragging = null;
      this.canvas.style.cursor = "grab";
      this.canvas.addEventListener("pointerdown", function (ev) { dragging = [ev.clientX, ev.clientY]; });
      window.addEventListener("pointerup", function () { dragging = null; });
      this.canvas.addEventListener("pointermove", function (ev) {
        if (!dragging) { return; }
        self.orbit((ev.clientX - dragging[0]) * 0.01, (ev.clientY - dragging[1]) * 0.01);
        dragging = [ev.clientX, ev.clientY];
      });
    }
    var toggles = el("div", {"class": "ff-toggles"}, this.root);
    var names = [["edges", "\u03b1-edges"], ["circles", "desired circles"], ["obstacles", "obstacle influence range"], ["trails", "trails"], ["follow", "follow leader"]];
    names.forEach(function (pair) {
      if (pair[0] === "obstacles" && !(d.obstacles && d.obstacles.length)) { return; }
      var lab = el("label", {}, toggles);
      var box = el("input", {type: "checkbox", "data-layer": pair[0]}, lab);
      box.checked = self.layers[pair[0]];
      lab.appendChild(document.createTextNode(" " + pair[1] + " "));
      box.addEventListener("change", function () { self.layers[pair[0]] = box.checked; self.draw(); });
    });
    this.timeline = el("canvas", {width: 560, height: 26, "class": "ff-timeline"}, this.root);
    this.timeline.addEventListener("click", function (ev) {
      var rect = self.timeline.getBoundingClientRect();
      var frac = (ev.clientX - rect.left) / rect.width;
      self.pause();
      self.setFrame(Math.round(frac * (self.nFrames - 1)));
    });
    this.timeline.addEventListener("mousemove", function (ev) {
      var rect = self.timeline.getBoundingClientRect(), t0 = d.t[0], span = Math.max(d.t[self.nFrames - 1] - t0, 1e-9);
      var x = (ev.clientX - rect.left) / rect.width, near = (d.events || []).filter(function (e) { return Math.abs((e.t - t0) / span - x) < 0.01; });
      self.timeline.title = near.map(function (e) { return e.label; }).join("\n");
    });
    var legend = el("div", {"class": "ff-legend"}, this.root);
    var kinds = {};
    (d.events || []).forEach(function (e) { kinds[e.kind] = true; });
    Object.keys(kinds).forEach(function (k) {
      var s = el("span", {"class": "ff-key"}, legend);
      s.style.borderColor = KIND_COLOURS[k] || "#333";
      s.textContent = k;
    });
    this.drawTimeline();
  };

  /* Turn the 3-D view by (dyaw, dpitch) radians; the pitch stays within [-π/2, π/2]. */
  Viewer.prototype.orbit = function (dyaw, dpitch) {
    this.yaw += dyaw;
    this.pitch = Math.max(-Math.PI / 2, Math.min(Math.PI / 2, this.pitch + dpitch));
    if (this.viewSelect) { this.viewSelect.value = "orbit"; }
    this.bounds = this.computeBounds();
    this.draw();
  };

  Viewer.prototype.setView = function (name) {
    var v = VIEWS[name];
    if (v) { this.yaw = v[0]; this.pitch = v[1]; }
    if (this.viewSelect) { this.viewSelect.value = name; }
    this.bounds = this.computeBounds();
    this.draw();
  };

  Viewer.prototype.setFrame = function (f) {
    f = Math.max(0, Math.min(this.nFrames - 1, f | 0));
    this.frame = f;
    this.simTime = this.data.t[f];
    this.slider.value = f;
    this.draw();
  };

  Viewer.prototype.play = function () {
    var self = this, last = Date.now();
    if (this.playing) { return; }
    if (this.frame >= this.nFrames - 1) { this.setFrame(0); }
    this.playing = true;
    this.playButton.textContent = "Pause";
    this.timer = window.setInterval(function () {
      var now = Date.now(), t = self.data.t;
      self.simTime += (now - last) / 1000 * self.speed;
      last = now;
      var f = self.frame;
      while (f < self.nFrames - 1 && t[f + 1] <= self.simTime) { f++; }
      if (f !== self.frame) { self.frame = f; self.slider.value = f; self.draw(); }
      if (f >= self.nFrames - 1) { self.pause(); }
    }, 30);
  };

  Viewer.prototype.pause = function () {
    if (this.timer !== null) { window.clearInterval(this.timer); this.timer = null; }
    this.playing = false;
    this.playButton.textContent = "Play";
  };

  Viewer.prototype.transform = function () {
    var c = this.canvas, b = this.bounds, d = this.data, f = this.frame;
    var lo = b.lo, hi = b.hi;
    if (this.layers.follow) {
      var half = 1.5 * this.maxCircle(f) + d.r[f], lf = this.leaderAt(f);
      lo = [lf[0] - half, lf[1] - half];
      hi = [lf[0] + half, lf[1] + half];
    }
    var w = hi[0] - lo[0], h = hi[1] - lo[1];
    var s = 0.94 * Math.min(c.width / w, c.height / h);
    var cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
    return {s: s, x: function (x) { return c.width / 2 + (x - cx) * s; }, y: function (y) { return c.height / 2 - (y - cy) * s; }};
  };

  Viewer.prototype.draw = function () {
    var d = this.data, f = this.frame, ctx = this.canvas.getContext("2d"), T = this.transform(), self = this;
    var q = d.q[f], alive = d.alive[f], D = this.dim, i, j;
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    if (D === 2) {
      /* walls: their trace through the picture (the canvas clips the long segment) */
      ctx.strokeStyle = "#555"; ctx.lineWidth = 4;
      (d.walls || []).forEach(function (w) {
        var L = 1e4;
        ctx.beginPath(); ctx.moveTo(T.x(w.x - L * w.ny), T.y(w.y + L * w.nx)); ctx.lineTo(T.x(w.x + L * w.ny), T.y(w.y - L * w.nx)); ctx.stroke();
      });
      ctx.lineWidth = 1;
    }
    (d.obstacles || []).forEach(function (o) {
      var c = self.project(o.x, o.y, o.z || 0);
      ctx.beginPath(); ctx.arc(T.x(c[0]), T.y(c[1]), o.R * T.s, 0, 2 * Math.PI);
      ctx.fillStyle = D === 3 ? "rgba(136,136,136,0.6)" : "#888"; ctx.fill();
    });
    if (this.layers.obstacles) {
      ctx.setLineDash([4, 4]); ctx.strokeStyle = "#999";
      (d.obstacles || []).forEach(function (o) {
        var c = self.project(o.x, o.y, o.z || 0);
        ctx.beginPath(); ctx.arc(T.x(c[0]), T.y(c[1]), o.range * T.s, 0, 2 * Math.PI); ctx.stroke();
      });
      ctx.setLineDash([]);
    }
    var lp = this.leaderAt(f);
    if (this.layers.circles) {
      ctx.strokeStyle = "#2ca02c"; ctx.setLineDash([6, 3]);
      this.circlesAt(f).forEach(function (rad) {
        ctx.beginPath();
        if (D === 2) {
          ctx.arc(T.x(lp[0]), T.y(lp[1]), rad * T.s, 0, 2 * Math.PI);
        } else {
          self.circlePoints(f, rad).forEach(function (p, k) { if (k === 0) { ctx.moveTo(T.x(p[0]), T.y(p[1])); } else { ctx.lineTo(T.x(p[0]), T.y(p[1])); } });
        }
        ctx.stroke();
      });
      ctx.setLineDash([]);
    }
    if (this.layers.trails) {
      ctx.strokeStyle = "rgba(31,119,180,0.25)";
      var start = Math.max(0, f - 60);
      for (i = 0; i < d.n; i++) {
        ctx.beginPath();
        var a0 = this.agent(start, i);
        ctx.moveTo(T.x(a0[0]), T.y(a0[1]));
        for (var g = start + 1; g <= f; g++) { var ag = this.agent(g, i); ctx.lineTo(T.x(ag[0]), T.y(ag[1])); }
        ctx.stroke();
      }
    }
    var P = [];
    for (i = 0; i < d.n; i++) { P.push(this.agent(f, i)); }
    if (this.layers.edges) {
      var r2 = d.r[f] * d.r[f];
      ctx.strokeStyle = "#1f77b4"; ctx.lineWidth = 1;
      for (i = 0; i < d.n; i++) {
        if (alive[i] !== "1") { continue; }
        for (j = i + 1; j < d.n; j++) {
          if (alive[j] !== "1") { continue; }
          var dist2 = 0;
          for (var c = 0; c < D; c++) { var dc = q[D * i + c] - q[D * j + c]; dist2 += dc * dc; }
          if (dist2 < r2) {
            ctx.beginPath(); ctx.moveTo(T.x(P[i][0]), T.y(P[i][1])); ctx.lineTo(T.x(P[j][0]), T.y(P[j][1])); ctx.stroke();
          }
        }
      }
    }
    for (i = 0; i < d.n; i++) {
      var x = T.x(P[i][0]), y = T.y(P[i][1]);
      if (alive[i] === "1") {
        ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fillStyle = "#1f77b4"; ctx.fill();
      } else {
        ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x + 4, y - 4); ctx.lineTo(x - 4, y + 4); ctx.stroke();
        ctx.lineWidth = 1;
      }
    }
    ctx.beginPath(); ctx.arc(T.x(lp[0]), T.y(lp[1]), 5, 0, 2 * Math.PI); ctx.fillStyle = "#000"; ctx.fill();
    var nAlive = 0;
    for (i = 0; i < d.n; i++) { if (alive[i] === "1") { nAlive++; } }
    this.clock.textContent = " t = " + d.t[f].toFixed(1) + " s  N = " + nAlive + "  d = " + d.d[f].toFixed(3) + "  d_L = " + d.dL[f].toFixed(2);
    this.root.setAttribute("data-frame", String(f));
    this.drawTimeline();
  };

  Viewer.prototype.drawTimeline = function () {
    var c = this.timeline, ctx = c.getContext("2d"), d = this.data;
    var t0 = d.t[0], t1 = d.t[this.nFrames - 1], span = Math.max(t1 - t0, 1e-9);
    ctx.clearRect(0, 0, c.width, c.height);
    ctx.fillStyle = "#eee"; ctx.fillRect(0, 8, c.width, 10);
    (d.events || []).forEach(function (e) {
      var x = (e.t - t0) / span * (c.width - 2) + 1, row = TICK_ROWS[e.kind] || [2, 22];
      ctx.fillStyle = KIND_COLOURS[e.kind] || "#333";
      ctx.fillRect(x - 1, row[0], 3, row[1]);
    });
    var xf = (d.t[this.frame] - t0) / span * (c.width - 2) + 1;
    ctx.fillStyle = "#000"; ctx.fillRect(xf - 1, 0, 2, c.height);
  };

  function init() {
    var roots = document.querySelectorAll(".ff-viewer");
    window.flockformViewers = [];
    for (var k = 0; k < roots.length; k++) {
      var src = document.getElementById(roots[k].getAttribute("data-payload"));
      window.flockformViewers.push(new Viewer(roots[k], JSON.parse(src.textContent)));
    }
  }

  if (document.readyState === "loading") { document.addEventListener("DOMContentLoaded", init); } else { init(); }
}());
