/* flockform report viewer: a small canvas player for recorded trajectories.
 * Vanilla JS, no network. Each <div class="ff-viewer" data-payload="ID"> reads the
 * JSON in <script type="application/json" id="ID"> (built by
 * flockform.report.viewer.viewer_payload) and gets play/pause, a time slider,
 * a speed menu, layer toggles and a timeline with the recorded events.
 * window.flockformViewers lists the players (used by the browser test).
 */
(function () {
  "use strict";
  var KIND_COLOURS = {fail: "#d62728", detect: "#ff7f0e", expand: "#1f77b4", shrink: "#9467bd", restore: "#2ca02c", "ring-switch": "#8c564b"};
  var SPEEDS = [0.5, 1, 2, 4, 8, 16];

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
      var q = d.q[f];
      for (var i = 0; i < d.n; i++) { grow(q[2 * i], q[2 * i + 1], 0); }
      grow(d.leader[f][0], d.leader[f][1], this.maxCircle(f));
    }
    (d.obstacles || []).forEach(function (o) { grow(o.x, o.y, o.range); });
    return {lo: lo, hi: hi};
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
      var half = 1.5 * this.maxCircle(f) + d.r[f];
      lo = [d.leader[f][0] - half, d.leader[f][1] - half];
      hi = [d.leader[f][0] + half, d.leader[f][1] + half];
    }
    var w = hi[0] - lo[0], h = hi[1] - lo[1];
    var s = 0.94 * Math.min(c.width / w, c.height / h);
    var cx = (lo[0] + hi[0]) / 2, cy = (lo[1] + hi[1]) / 2;
    return {s: s, x: function (x) { return c.width / 2 + (x - cx) * s; }, y: function (y) { return c.height / 2 - (y - cy) * s; }};
  };

  Viewer.prototype.draw = function () {
    var d = this.data, f = this.frame, ctx = this.canvas.getContext("2d"), T = this.transform();
    var q = d.q[f], alive = d.alive[f], i, j;
    ctx.clearRect(0, 0, this.canvas.width, this.canvas.height);
    ctx.fillStyle = "#fff";
    ctx.fillRect(0, 0, this.canvas.width, this.canvas.height);
    (d.obstacles || []).forEach(function (o) {
      ctx.beginPath(); ctx.arc(T.x(o.x), T.y(o.y), o.R * T.s, 0, 2 * Math.PI);
      ctx.fillStyle = "#888"; ctx.fill();
    });
    if (this.layers.obstacles) {
      ctx.setLineDash([4, 4]); ctx.strokeStyle = "#999";
      (d.obstacles || []).forEach(function (o) {
        ctx.beginPath(); ctx.arc(T.x(o.x), T.y(o.y), o.range * T.s, 0, 2 * Math.PI); ctx.stroke();
      });
      ctx.setLineDash([]);
    }
    var lx = d.leader[f][0], ly = d.leader[f][1];
    if (this.layers.circles) {
      ctx.strokeStyle = "#2ca02c"; ctx.setLineDash([6, 3]);
      this.circlesAt(f).forEach(function (rad) {
        ctx.beginPath(); ctx.arc(T.x(lx), T.y(ly), rad * T.s, 0, 2 * Math.PI); ctx.stroke();
      });
      ctx.setLineDash([]);
    }
    if (this.layers.trails) {
      ctx.strokeStyle = "rgba(31,119,180,0.25)";
      var start = Math.max(0, f - 60);
      for (i = 0; i < d.n; i++) {
        ctx.beginPath();
        ctx.moveTo(T.x(d.q[start][2 * i]), T.y(d.q[start][2 * i + 1]));
        for (var g = start + 1; g <= f; g++) { ctx.lineTo(T.x(d.q[g][2 * i]), T.y(d.q[g][2 * i + 1])); }
        ctx.stroke();
      }
    }
    if (this.layers.edges) {
      var r2 = d.r[f] * d.r[f];
      ctx.strokeStyle = "#1f77b4"; ctx.lineWidth = 1;
      for (i = 0; i < d.n; i++) {
        if (alive[i] !== "1") { continue; }
        for (j = i + 1; j < d.n; j++) {
          if (alive[j] !== "1") { continue; }
          var dx = q[2 * i] - q[2 * j], dy = q[2 * i + 1] - q[2 * j + 1];
          if (dx * dx + dy * dy < r2) {
            ctx.beginPath(); ctx.moveTo(T.x(q[2 * i]), T.y(q[2 * i + 1])); ctx.lineTo(T.x(q[2 * j]), T.y(q[2 * j + 1])); ctx.stroke();
          }
        }
      }
    }
    for (i = 0; i < d.n; i++) {
      var x = T.x(q[2 * i]), y = T.y(q[2 * i + 1]);
      if (alive[i] === "1") {
        ctx.beginPath(); ctx.arc(x, y, 4, 0, 2 * Math.PI); ctx.fillStyle = "#1f77b4"; ctx.fill();
      } else {
        ctx.strokeStyle = "#d62728"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.moveTo(x - 4, y - 4); ctx.lineTo(x + 4, y + 4); ctx.moveTo(x + 4, y - 4); ctx.lineTo(x - 4, y + 4); ctx.stroke();
        ctx.lineWidth = 1;
      }
    }
    ctx.beginPath(); ctx.arc(T.x(lx), T.y(ly), 5, 0, 2 * Math.PI); ctx.fillStyle = "#000"; ctx.fill();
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
      var x = (e.t - t0) / span * (c.width - 2) + 1;
      ctx.fillStyle = KIND_COLOURS[e.kind] || "#333";
      ctx.fillRect(x - 1, 2, 3, 22);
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
