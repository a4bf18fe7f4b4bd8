// artrack view: a tracking run in 3-D, drawn on a 2-D canvas (no WebGL, no library, no network).
//
// The scene is a few dozen bones and a few hundred points a frame, so a
// painter's algorithm is enough: every primitive (a point, a bone's skin
// cylinder, a recorded bone) is projected with a pinhole camera orbiting a
// target, sorted far to near and drawn. A skin cylinder is drawn exactly as
// its outline: the quad between the two silhouette lines (the lines of the
// surface whose normal is perpendicular to the line of sight) plus the end
// disk that faces the eye, shaded across its width.
//
// The page reports on its <body>: data-status="ready" once the first frame is
// drawn, data-frame the frame on screen, data-error on any script error and
// data-csp-violation if anything tried to load from outside the file.
(function () {
  "use strict";
  var body = document.body;

  function fail(message) {
    var text = String(message);
    body.dataset.error = text;
    body.dataset.status = "error";
    var box = document.getElementById("error");
    if (box) { box.textContent = "error: " + text; box.hidden = false; }
  }
  window.addEventListener("error", function (ev) {
    fail((ev.message || "script error") + (ev.lineno ? " (line " + ev.lineno + ")" : ""));
  });
  window.addEventListener("unhandledrejection", function (ev) {
    fail(ev.reason && ev.reason.message ? ev.reason.message : ev.reason);
  });
  document.addEventListener("securitypolicyviolation", function (ev) {
    body.dataset.cspViolation = (ev.blockedURI || "") + " " + ev.violatedDirective;
    fail("blocked a request: " + (ev.blockedURI || ev.violatedDirective));
  });

  // ------------------------------------------------------------------ data
  function inflate(b64) {
    var bin = atob(b64), bytes = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
    if (typeof DecompressionStream === "undefined") {
      return Promise.reject(new Error("this browser cannot inflate the page's data (no DecompressionStream)"));
    }
    var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer();
  }

  function view(buffer, entry) {
    var n = entry.shape.reduce(function (a, b) { return a * b; }, 1);
    var T = { int16: Int16Array, uint32: Uint32Array, float32: Float32Array }[entry.dtype];
    return new T(buffer, entry.offset, n);
  }

  function decode(meta, buffer) {
    var A = meta.arrays, o = meta.origin, q = meta.quantum;
    function coords(entry) {            // int16 units -> metres, Float32Array (n·3)
      var raw = view(buffer, entry), out = new Float32Array(raw.length);
      for (var i = 0; i < raw.length; i++) out[i] = o[i % 3] + q * raw[i];
      return out;
    }
    var d = { T: meta.frames, J: meta.joint_names.length, positions: coords(A.positions) };
    d.truth = A.truth ? coords(A.truth) : null;
    d.L = A.truth ? A.truth.shape[1] : 0;
    d.truthFull = A.truth_positions ? coords(A.truth_positions) : null;
    var counts = view(buffer, A.counts), deltas = view(buffer, A.points);
    d.start = new Uint32Array(d.T + 1);
    for (var t = 0; t < d.T; t++) d.start[t + 1] = d.start[t] + counts[t];
    d.points = new Float32Array(deltas.length);
    for (t = 0; t < d.T; t++) {            // per-frame running sums, in int16 arithmetic (they wrap)
      var x = 0, y = 0, z = 0;
      for (var k = d.start[t]; k < d.start[t + 1]; k++) {
        x = (x + deltas[3 * k]) << 16 >> 16;
        y = (y + deltas[3 * k + 1]) << 16 >> 16;
        z = (z + deltas[3 * k + 2]) << 16 >> 16;
        d.points[3 * k] = o[0] + q * x; d.points[3 * k + 1] = o[1] + q * y; d.points[3 * k + 2] = o[2] + q * z;
      }
    }
    d.error = view(buffer, A.error);
    d.fitShare = A.fit_share ? view(buffer, A.fit_share) : null;      // share of points near the skin, per frame
    d.fitDistance = A.fit_distance ? view(buffer, A.fit_distance) : null;  // their mean distance, metres
    return d;
  }

  // ------------------------------------------------------------------ vectors
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function mul(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { return Math.sqrt(dot(a, a)); }
  function unit(a) { var n = norm(a); return n > 1e-12 ? mul(a, 1 / n) : [0, 0, 0]; }
  function at(arr, i) { return [arr[3 * i], arr[3 * i + 1], arr[3 * i + 2]]; }

  // ------------------------------------------------------------------ the viewer
  function start(meta, d) {
    var canvas = document.getElementById("view"), g = canvas.getContext("2d");
    var curve = document.getElementById("curve"), gc = curve.getContext("2d");
    var slider = document.getElementById("slider"), label = document.getElementById("label");
    var playBtn = document.getElementById("play");
    var show = {};
    ["points", "skin", "estimate", "truth"].forEach(function (k) {
      var box = document.getElementById("show-" + k);
      show[k] = box.checked;
      box.addEventListener("change", function () { show[k] = box.checked; redraw(); });
    });
    if (!d.truth) document.getElementById("show-truth").parentNode.style.display = "none";
    var bones = meta.bones, radii = meta.radii, ee = meta.end_effectors;
    // the recorded skeleton: every bone when the recording of every model point is there,
    // else the bones between two end-effectors (the truth is given at the end-effectors only)
    var truthBones = [];
    if (d.truthFull) truthBones = bones.map(function (b) { return [b[0], b[1]]; });
    else if (d.truth) {
      var slot = {}; ee.forEach(function (p, i) { slot[p] = i; });
      bones.forEach(function (b) { if (b[0] in slot && b[1] in slot) truthBones.push([slot[b[0]], slot[b[1]]]); });
    }

    // the scene's extent over the whole run: the orbit's target, the floor, the point colours
    var lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    function grow(arr) {
      for (var i = 0; i < arr.length; i++) {
        var c = i % 3; if (arr[i] < lo[c]) lo[c] = arr[i]; if (arr[i] > hi[c]) hi[c] = arr[i];
      }
    }
    grow(d.positions); if (d.truth) grow(d.truth);
    var centre = mul(add(lo, hi), 0.5), extent = Math.max(0.5, 0.5 * norm(sub(hi, lo)));
    var floorY = lo[1];
    var plo = Infinity, phi = -Infinity;
    for (var i = 1; i < d.points.length; i += 3) { if (d.points[i] < plo) plo = d.points[i]; if (d.points[i] > phi) phi = d.points[i]; }
    if (!(phi > plo)) { plo = lo[1]; phi = hi[1] + 1e-3; }

    var FOV = 40 * Math.PI / 180, cam;
    function home() {
      var toCam = sub(meta.camera_centre, centre);
      var yaw = norm(toCam) > 1e-6 ? Math.atan2(toCam[0], toCam[2]) : 0;
      // far enough that the whole motion fits the canvas, whatever its aspect
      var aspect = Math.max(0.2, canvas.clientWidth / Math.max(1, canvas.clientHeight));
      var halfH = 0.5 * (hi[1] - lo[1]), halfW = 0.5 * Math.max(hi[0] - lo[0], hi[2] - lo[2]);
      var dist = 1.15 * Math.max(halfH, halfW / aspect, 0.3) / Math.tan(FOV / 2) + halfW;
      cam = { target: centre.slice(), yaw: yaw + 0.6, pitch: 0.2, dist: dist };
    }
    home();
    var W = 1, H = 1, eye, R, U, F, focal;
    function setCamera() {
      var cp = Math.cos(cam.pitch);
      eye = add(cam.target, mul([cp * Math.sin(cam.yaw), Math.sin(cam.pitch), cp * Math.cos(cam.yaw)], cam.dist));
      F = unit(sub(cam.target, eye)); R = unit(cross(F, [0, 1, 0])); U = cross(R, F);
      focal = 0.5 * H / Math.tan(FOV / 2);
    }
    var NEAR = 0.05;
    function project(p) {       // [x px, y px, depth m] or null behind the near plane
      var v = sub(p, eye), z = dot(v, F);
      if (z < NEAR) return null;
      return [W / 2 + focal * dot(v, R) / z, H / 2 - focal * dot(v, U) / z, z];
    }

    var PALETTE = ["#3b528b", "#2c728e", "#21918c", "#28ae80", "#5ec962", "#addc30", "#fde725"];
    var frame = 0;

    function drawFloor() {
      var step = 0.5, n = Math.ceil((extent + 1.5) / step);
      var cx = Math.round(centre[0] / step) * step, cz = Math.round(centre[2] / step) * step;
      g.strokeStyle = "rgba(140,150,165,0.25)"; g.lineWidth = 1;
      for (var s = -n; s <= n; s++) {
        for (var axis = 0; axis < 2; axis++) {
          g.beginPath();
          var moved = false;
          for (var k = -n; k <= n; k++) {
            var p = axis ? [cx + s * step, floorY, cz + k * step] : [cx + k * step, floorY, cz + s * step];
            var sp = project(p);
            if (!sp) { moved = false; continue; }
            if (moved) g.lineTo(sp[0], sp[1]); else g.moveTo(sp[0], sp[1]);
            moved = true;
          }
          g.stroke();
        }
      }
    }

    function skin(a, e, r, prims) {
      var axis = sub(e, a), len = norm(axis);
      if (len < 1e-6 || r <= 0) return;
      var u = mul(axis, 1 / len);
      function side(p) {       // unit normal of the silhouette at p: perpendicular to the axis and the sight line
        var n = cross(u, sub(p, eye));
        if (norm(n) < 1e-9) n = cross(u, Math.abs(u[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0]);
        return unit(n);
      }
      var na = side(a), ne = side(e);
      var c = [project(add(a, mul(na, r))), project(add(e, mul(ne, r))), project(sub(e, mul(ne, r))),
               project(sub(a, mul(na, r)))];
      if (!c[0] || !c[1] || !c[2] || !c[3]) return;
      var mid = mul(add(a, e), 0.5), nm = side(mid);
      var g0 = project(add(mid, mul(nm, r))), g1 = project(sub(mid, mul(nm, r)));
      // the end disk that faces the eye (at most one of the two can)
      var capAt = dot(u, sub(eye, e)) > 0 ? e : (dot(u, sub(eye, a)) < 0 ? a : null), cap = null;
      if (capAt) {
        var v1 = side(capAt), v2 = cross(u, v1);
        cap = [];
        for (var k = 0; k < 20; k++) {
          var phi = 2 * Math.PI * k / 20;
          var sp = project(add(capAt, add(mul(v1, r * Math.cos(phi)), mul(v2, r * Math.sin(phi)))));
          if (!sp) { cap = null; break; }
          cap.push(sp);
        }
      }
      prims.push({ z: project(mid)[2], draw: function () {
        g.globalAlpha = 0.6;
        var grad = g.createLinearGradient(g0[0], g0[1], g1[0], g1[1]);
        grad.addColorStop(0, "#1f4e8c"); grad.addColorStop(0.35, "#7fb2f0"); grad.addColorStop(1, "#18345e");
        g.fillStyle = grad;
        g.beginPath(); g.moveTo(c[0][0], c[0][1]);
        for (var k = 1; k < 4; k++) g.lineTo(c[k][0], c[k][1]);
        g.closePath(); g.fill();
        if (cap) {
          g.fillStyle = "#5d93d6"; g.beginPath(); g.moveTo(cap[0][0], cap[0][1]);
          for (k = 1; k < cap.length; k++) g.lineTo(cap[k][0], cap[k][1]);
          g.closePath(); g.fill();
        }
        g.globalAlpha = 1;
      } });
    }

    function segment(pa, pb, colour, width, dash, prims) {
      var sa = project(pa), sb = project(pb);
      if (!sa || !sb) return;
      prims.push({ z: 0.5 * (sa[2] + sb[2]) - 1e-3, draw: function () {
        g.strokeStyle = colour; g.lineWidth = width; g.setLineDash(dash); g.lineCap = "round";
        g.beginPath(); g.moveTo(sa[0], sa[1]); g.lineTo(sb[0], sb[1]); g.stroke(); g.setLineDash([]);
      } });
    }

    function dotAt(p, colour, size, prims) {
      var s = project(p);
      if (!s) return;
      prims.push({ z: s[2] - 2e-3, draw: function () {
        g.fillStyle = colour; g.beginPath(); g.arc(s[0], s[1], size, 0, 2 * Math.PI); g.fill();
      } });
    }

    function draw() {
      setCamera();
      g.setTransform(1, 0, 0, 1, 0, 0);
      g.fillStyle = "#1d2026"; g.fillRect(0, 0, W, H);
      drawFloor();
      var prims = [], t = frame, J = d.J;
      if (show.points) {
        for (var k = d.start[t]; k < d.start[t + 1]; k++) {
          var p = [d.points[3 * k], d.points[3 * k + 1], d.points[3 * k + 2]], s = project(p);
          if (!s) continue;
          var ci = Math.max(0, Math.min(PALETTE.length - 1, Math.floor(PALETTE.length * (p[1] - plo) / (phi - plo))));
          prims.push({ z: s[2], x: s[0], y: s[1], c: PALETTE[ci], r: Math.max(1, Math.min(4, 2.2 * cam.dist / s[2])) });
        }
      }
      var base = 3 * J * t;
      function joint(j) { return [d.positions[base + 3 * j], d.positions[base + 3 * j + 1], d.positions[base + 3 * j + 2]]; }
      bones.forEach(function (b, i) {
        var a = joint(b[0]), e = joint(b[1]);
        if (show.skin) skin(a, e, radii[i], prims);
        if (show.estimate) segment(a, e, "#cfe3ff", 2, [], prims);
      });
      if (show.estimate) for (var j = 0; j < J; j++) dotAt(joint(j), "#cfe3ff", 2.5, prims);
      if (show.truth && d.truth) {
        var tsrc = d.truthFull || d.truth, n = d.truthFull ? J : d.L, tb = 3 * n * t;
        var tj = function (i) { return [tsrc[tb + 3 * i], tsrc[tb + 3 * i + 1], tsrc[tb + 3 * i + 2]]; };
        truthBones.forEach(function (b) { segment(tj(b[0]), tj(b[1]), "#ff6b5e", 2, [6, 4], prims); });
        for (var m = 0; m < d.L; m++) dotAt(at(d.truth, d.L * t + m), "#ff6b5e", 3.5, prims);
      }
      prims.sort(function (p, q) { return q.z - p.z; });
      for (k = 0; k < prims.length; k++) {
        var pr = prims[k];
        if (pr.draw) pr.draw();
        else { g.fillStyle = pr.c; g.fillRect(pr.x - pr.r / 2, pr.y - pr.r / 2, pr.r, pr.r); }
      }
      drawText();
      drawCurve();
      slider.value = String(frame);
      var err = d.error[frame], fs = d.fitShare ? d.fitShare[frame] : NaN;
      label.textContent = "frame " + frame + " / " + (d.T - 1) + "  (" + (frame * meta.frame_time).toFixed(2) + " s)" +
        (isFinite(err) ? "  error " + (100 * err).toFixed(1) + " cm" : "") +
        (!isFinite(err) && isFinite(fs) ? "  fit " + (100 * fs).toFixed(0) + " % near the skin, " +
          (100 * d.fitDistance[frame]).toFixed(1) + " cm" + (lostAt[frame] ? "  LOST" : "") : "");
      body.dataset.frame = String(frame);
    }

    function drawText() {
      var r = meta.run, lines = [r.clip + ": " + r.prior + " prior, " + r.particles + " particles"];
      if (r.error_m != null) lines.push("E " + (100 * r.error_m).toFixed(2) + " cm, S " + (100 * r.smoothness_m).toFixed(3) + " cm");
      g.font = "13px system-ui, sans-serif"; g.fillStyle = "#d8dde6";
      lines.forEach(function (s, i) { g.fillText(s, 12, 22 + 17 * i); });
      var legend = [["#7fb2f0", "estimate (skin: the model's radii)"], ["#ff6b5e", "recorded"], ["#28ae80", "points (by height)"]];
      if (!d.truth) legend.splice(1, 1);
      legend.forEach(function (l, i) {
        g.fillStyle = l[0]; g.fillRect(12, H - 18 - 17 * (legend.length - 1 - i) - 8, 10, 10);
        g.fillStyle = "#aeb6c2"; g.fillText(l[1], 28, H - 18 - 17 * (legend.length - 1 - i) + 1);
      });
    }

    // the error curve, with the frame on screen as a cursor; without a recording, the fit measure
    // (share of points near the skin, 0-100 %, and their mean distance) with the lost frames marked
    var curveBox = { left: 46, right: 12, top: 10, bottom: 22 };
    var emax = 0, dmax = 0, lostAt = {};
    for (i = 0; i < d.T; i++) if (isFinite(d.error[i]) && d.error[i] > emax) emax = d.error[i];
    if (d.fitDistance) for (i = 0; i < d.T; i++) if (isFinite(d.fitDistance[i]) && d.fitDistance[i] > dmax) dmax = d.fitDistance[i];
    ((meta.fit && meta.fit.lost_frames) || []).forEach(function (f) { lostAt[f] = true; });
    var curveKind = emax > 0 ? "error" : (d.fitShare ? "fit" : "none");
    body.dataset.curve = curveKind;
    function polyline(values, yOf, colour) {
      gc.strokeStyle = colour; gc.lineWidth = 1.5; gc.beginPath();
      var started = false;
      for (var t = 0; t < d.T; t++) {
        if (!isFinite(values[t])) { started = false; continue; }
        var x = curveX(t), y = yOf(values[t]);
        if (started) gc.lineTo(x, y); else gc.moveTo(x, y);
        started = true;
      }
      gc.stroke();
    }
    function drawFit(w, h, b) {
      var span = h - b.top - b.bottom, yShare = function (v) { return h - b.bottom - span * v; };
      var near = meta.fit && meta.fit.near_m ? (100 * meta.fit.near_m).toFixed(0) : "3";
      gc.fillStyle = "rgba(255, 90, 80, 0.35)";  // the lost frames: a band each
      var step = (w - b.left - b.right) / Math.max(1, d.T - 1);
      Object.keys(lostAt).forEach(function (f) { gc.fillRect(curveX(+f) - Math.max(1, step / 2), b.top, Math.max(2, step), span); });
      gc.strokeStyle = "#3a404b"; gc.lineWidth = 1; gc.fillStyle = "#8a93a3";
      [0, 0.5, 1].forEach(function (f) {
        var y = yShare(f); gc.beginPath(); gc.moveTo(b.left, y); gc.lineTo(w - b.right, y); gc.stroke();
        gc.fillText((100 * f).toFixed(0) + " %", 4, y + 4);
      });
      polyline(d.fitShare, yShare, "#5ec8ff");
      if (dmax > 0) {
        var top = Math.max(1, Math.ceil(100 * dmax));
        polyline(d.fitDistance, function (v) { return h - b.bottom - span * (100 * v) / top; }, "#ffb35e");
      }
      gc.fillStyle = "#5ec8ff"; gc.fillText("points within " + near + " cm of the skin (no recording: no error curve)", b.left + 6, b.top + 10);
      gc.fillStyle = "#ffb35e"; gc.fillText("mean distance, 0-" + Math.max(1, Math.ceil(100 * dmax)) + " cm", b.left + 6, b.top + 23);
      if (Object.keys(lostAt).length) { gc.fillStyle = "#ff6b5e"; gc.fillText("lost frames", b.left + 6, b.top + 36); }
    }
    function curveX(t) { return curveBox.left + (curve.width - curveBox.left - curveBox.right) * (d.T > 1 ? t / (d.T - 1) : 0); }
    function drawCurve() {
      var w = curve.width, h = curve.height, b = curveBox;
      gc.setTransform(1, 0, 0, 1, 0, 0);
      gc.fillStyle = "#20242b"; gc.fillRect(0, 0, w, h);
      gc.font = "11px system-ui, sans-serif"; gc.fillStyle = "#8a93a3";
      if (curveKind === "fit") {
        drawFit(w, h, b);
      } else if (!(emax > 0)) {
        gc.fillText("no recorded skeleton in this run: no error curve", b.left, h / 2);
      } else {
        var top = Math.max(1, Math.ceil(100 * emax)), yOf = function (e) { return h - b.bottom - (h - b.top - b.bottom) * (100 * e) / top; };
        gc.strokeStyle = "#3a404b"; gc.lineWidth = 1;
        [0, 0.5, 1].forEach(function (f) {
          var y = yOf(f * top / 100); gc.beginPath(); gc.moveTo(b.left, y); gc.lineTo(w - b.right, y); gc.stroke();
          gc.fillText((f * top).toFixed(f === 0.5 && top % 2 ? 1 : 0) + " cm", 4, y + 4);
        });
        gc.strokeStyle = "#ffb35e"; gc.lineWidth = 1.5; gc.beginPath();
        var started = false;
        for (var t = 0; t < d.T; t++) {
          if (!isFinite(d.error[t])) continue;
          var x = curveX(t), y = yOf(d.error[t]);
          if (started) gc.lineTo(x, y); else gc.moveTo(x, y);
          started = true;
        }
        gc.stroke();
      }
      gc.fillStyle = "#8a93a3"; gc.fillText("frame", w - b.right - 30, h - 6); gc.fillText("0", b.left, h - 6);
      gc.fillText(String(d.T - 1), w - b.right - 60, h - 6);
      var cx = curveX(frame);
      gc.strokeStyle = "#e8ecf2"; gc.lineWidth = 1.5; gc.beginPath(); gc.moveTo(cx, b.top - 4); gc.lineTo(cx, h - b.bottom); gc.stroke();
    }

    function resize() {
      var dpr = window.devicePixelRatio || 1;
      W = Math.max(1, Math.round(canvas.clientWidth * dpr)); H = Math.max(1, Math.round(canvas.clientHeight * dpr));
      canvas.width = W; canvas.height = H;
      curve.width = Math.max(1, Math.round(curve.clientWidth * dpr)); curve.height = Math.max(1, Math.round(curve.clientHeight * dpr));
      g.scale(1, 1);
    }
    var pending = false;
    function redraw() {
      if (pending) return;
      pending = true;
      requestAnimationFrame(function () { pending = false; draw(); });
    }
    function seek(t) { frame = Math.max(0, Math.min(d.T - 1, Math.round(t))); draw(); }

    // playing at the clip's own rate
    var playing = false, last = 0, acc = 0;
    function tick(now) {
      if (!playing) return;
      acc += (now - last) / 1000; last = now;
      var steps = Math.floor(acc / meta.frame_time);
      if (steps > 0) { acc -= steps * meta.frame_time; frame = (frame + steps) % d.T; draw(); }
      requestAnimationFrame(tick);
    }
    function setPlaying(on) {
      playing = on; playBtn.innerHTML = on ? "&#10074;&#10074;" : "&#9654;";
      if (on) { last = performance.now(); acc = 0; requestAnimationFrame(tick); }
    }
    playBtn.addEventListener("click", function () { setPlaying(!playing); });
    slider.max = String(d.T - 1);
    slider.addEventListener("input", function () { setPlaying(false); seek(+slider.value); });
    document.getElementById("reset").addEventListener("click", function () { home(); draw(); });
    window.addEventListener("keydown", function (ev) {
      if (ev.target && ev.target.tagName === "INPUT" && ev.target.type === "range" && ev.key !== " ") return;
      if (ev.key === " ") { ev.preventDefault(); setPlaying(!playing); }
      else if (ev.key === "ArrowRight") { setPlaying(false); seek(frame + 1); }
      else if (ev.key === "ArrowLeft") { setPlaying(false); seek(frame - 1); }
      else if (ev.key === "r") { home(); draw(); }
    });

    // orbit (drag), pan (shift- or right-drag), zoom (wheel)
    var drag = null;
    canvas.addEventListener("contextmenu", function (ev) { ev.preventDefault(); });
    canvas.addEventListener("pointerdown", function (ev) {
      drag = { x: ev.clientX, y: ev.clientY, pan: ev.shiftKey || ev.button === 2 };
      canvas.setPointerCapture(ev.pointerId);
    });
    canvas.addEventListener("pointermove", function (ev) {
      if (!drag) return;
      var dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
      drag.x = ev.clientX; drag.y = ev.clientY;
      if (drag.pan) {
        var s = cam.dist * 2 * Math.tan(FOV / 2) / canvas.clientHeight;
        cam.target = add(cam.target, add(mul(R, -dx * s), mul(U, dy * s)));
      } else {
        cam.yaw -= 0.008 * dx;
        cam.pitch = Math.max(-1.5, Math.min(1.5, cam.pitch + 0.008 * dy));
      }
      redraw();
    });
    canvas.addEventListener("pointerup", function () { drag = null; });
    canvas.addEventListener("wheel", function (ev) {
      ev.preventDefault();
      cam.dist = Math.max(0.2, Math.min(200, cam.dist * Math.exp(0.0015 * ev.deltaY)));
      redraw();
    }, { passive: false });
    function seekCurve(ev) {
      var rect = curve.getBoundingClientRect(), dpr = curve.width / Math.max(1, rect.width);
      var x = (ev.clientX - rect.left) * dpr, span = curve.width - curveBox.left - curveBox.right;
      setPlaying(false); seek((d.T - 1) * (x - curveBox.left) / Math.max(1, span));
    }
    var scrubbing = false;
    curve.addEventListener("pointerdown", function (ev) { scrubbing = true; curve.setPointerCapture(ev.pointerId); seekCurve(ev); });
    curve.addEventListener("pointermove", function (ev) { if (scrubbing) seekCurve(ev); });
    curve.addEventListener("pointerup", function () { scrubbing = false; });
    window.addEventListener("resize", function () { resize(); draw(); });

    // view.html?frame=N (or #frame=N) opens at frame N
    var asked = new URLSearchParams(location.search).get("frame");
    if (asked === null) asked = new URLSearchParams(location.hash.replace(/^#/, "")).get("frame");
    if (asked !== null && isFinite(parseInt(asked, 10))) frame = Math.max(0, Math.min(d.T - 1, parseInt(asked, 10)));
    resize();
    draw();
    body.dataset.status = "ready";
  }

  try {
    var meta = JSON.parse(document.getElementById("artrack-meta").textContent);
    var blob = document.getElementById("artrack-blob").textContent.trim();
    inflate(blob).then(function (buffer) { start(meta, decode(meta, buffer)); }).catch(function (e) { fail(e && e.message ? e.message : e); });
  } catch (e) {
    fail(e && e.message ? e.message : e);
  }
})();
