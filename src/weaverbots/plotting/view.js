// weaverbots animated trial view. Inlined into one standalone HTML file by
// weaverbots.plotting.html; reads its data from <script id="weaverbots-data">.
// Row t of every array is the situation at the end of step t (as in a trace).
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("weaverbots-data").textContent);
  const T = D.steps, R = D.robots, N = D.objects;
  const LETTERS = "-SFWB";

  function bytes(b64) {
    const s = atob(b64), out = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) out[i] = s.charCodeAt(i);
    return out;
  }
  // Typed arrays were written little-endian by numpy, the byte order of every browser.
  const state = bytes(D.state);                                  // uint8 (T, R)
  // Integer arrays come in the smallest type that holds them: {dtype, b64}.
  function ints(p) {
    const b = bytes(p.b64).buffer;
    return p.dtype === "i1" ? new Int8Array(b) : p.dtype === "i2" ? new Int16Array(b) : new Int32Array(b);
  }
  const target = ints(D.target);                                 // (T, R), -1 none
  const timer = ints(D.timer);                                   // (T, R)
  const slot = ints(D.slot);                                     // (T, R), -1 unless W
  const value = new Float32Array(bytes(D.value).buffer);         // float32 (T, N)
  const occupancy = ints(D.occupancy);                           // (T, N)
  // A rule with memory: its numbers per robot (e.g. each robot's current Ke), float32 (T, R, M).
  const memNames = D.memory ? D.memory.names : [], M = memNames.length;
  const memory = M ? new Float32Array(bytes(D.memory.values).buffer) : null;

  // Geometry: the same rules as weaverbots.plotting.trace_view.robot_positions.
  const G = D.geometry;
  const objAngle = new Float64Array(N);
  for (let i = 0; i < N; i++) objAngle[i] = -Math.PI / 2 + 2 * Math.PI * i / Math.max(N, 1);
  const lane = G.lane_offset * Math.PI / Math.max(N, 1);
  // An embodied trial (weaverbots.plotting.embodied_view) brings its robots' real positions,
  // its leaf's outline and where its sectors are; the model's trials are laid out here.
  const E = D.embodied || null;
  const X = E ? new Float32Array(bytes(E.x).buffer) : new Float32Array(T * R);
  const Y = E ? new Float32Array(bytes(E.y).buffer) : new Float32Array(T * R);
  const EH = E ? new Float32Array(bytes(E.heading).buffer) : null;
  const objX = new Float64Array(N), objY = new Float64Array(N);
  for (let i = 0; i < N; i++) {
    objX[i] = E ? E.objects[i][0] : Math.cos(objAngle[i]);
    objY[i] = E ? E.objects[i][1] : Math.sin(objAngle[i]);
  }
  // Frame t's name: its step, or (embodied) its time in seconds.
  const when = function (t) { return E ? "t = " + E.times[t].toFixed(1) + " s" : "step " + t; };
  for (let k = 0; !E && k < T * R; k++) {
    const s = state[k], r = k % R, g = target[k];
    let rad = NaN, th = 0;
    if (s === 1) { rad = G.scan_radius; th = 2 * Math.PI * r / Math.max(R, 1); }
    else if (s === 2) { rad = G.wait_radius * (timer[k] + 1) / (D.f_time + 1); th = objAngle[g] + lane; }
    else if (s === 3) { rad = G.wait_radius - G.spacing * slot[k]; th = objAngle[g]; }
    else if (s === 4) { rad = G.wait_radius * (1 - (timer[k] + 1) / (D.b_time + 1)); th = objAngle[g] - lane; }
    X[k] = rad * Math.cos(th); Y[k] = rad * Math.sin(th);
  }
  let vmax = 0;
  for (let k = 0; k < value.length; k++) if (value[k] > vmax) vmax = value[k];
  const umax = Math.max(...D.units);
  // Bars and curves scale to the largest value reached; the completion
  // threshold n0 * max U joins the scale only when it is in reach (a huge n0
  // would flatten everything).
  const thr = D.n0 * umax;
  const vscale = Math.max(thr <= 1.5 * vmax || vmax === 0 ? Math.max(thr, vmax) : vmax, 1e-9);
  const isBest = new Array(N).fill(false);
  D.best.forEach(function (i) { isBest[i] = true; });
  const done = D.completion;  // {step, time, target, robots} or null

  // ---- elements -------------------------------------------------------------
  const $ = function (id) { return document.getElementById(id); };
  const zone = $("zone"), tl = $("timeline"), scrub = $("scrubber"), playBtn = $("play");
  const speedSel = $("speed"), stepLabel = $("step-label"), doneLabel = $("completion-label");
  $("params").textContent = D.meta.params;
  const oc = $("outcome");
  oc.textContent = D.meta.outcome;
  oc.classList.add(done ? "ok" : "fail");
  scrub.max = String(Math.max(T - 1, 0));

  function fitCanvas(c) {
    // Draw at device resolution so lines stay sharp on high-DPI screens.
    const dpr = window.devicePixelRatio || 1, w = c.clientWidth || c.width, h = c.clientHeight || c.height;
    c.width = Math.round(w * dpr); c.height = Math.round(h * dpr);
    const ctx = c.getContext("2d");
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { ctx: ctx, w: w, h: h };
  }
  let Z = fitCanvas(zone), TL = fitCanvas(tl);

  // Robot table: one row per robot, state readable from data attributes.
  const tbody = $("robot-rows"), rows = [];
  const headRow = document.querySelector("#robots thead tr");
  memNames.forEach(function (name) {
    const th = document.createElement("th");
    th.textContent = name;
    th.className = "mem";
    headRow.appendChild(th);
  });
  const frag = document.createDocumentFragment();
  for (let r = 0; r < R; r++) {
    const tr = document.createElement("tr");
    tr.dataset.robot = String(r);
    tr.innerHTML = '<td class="sw"><i></i></td><td>' + r + '</td><td class="st"></td><td class="ob"></td><td class="tm"></td>';
    tr.querySelector("i").style.background = D.robot_colors[r];
    const mem = [];
    for (let j = 0; j < M; j++) {
      const td = document.createElement("td");
      td.className = "mem";
      tr.appendChild(td);
      mem.push(td);
    }
    frag.appendChild(tr);
    rows.push({ tr: tr, st: tr.children[2], ob: tr.children[3], tm: tr.children[4], mem: mem });
  }
  tbody.appendChild(frag);
  const finishers = new Set(done ? done.robots : []);

  // ---- timeline (values over time), drawn once, cursor per frame -------------
  const tlBase = document.createElement("canvas");
  function drawTimelineBase() {
    tlBase.width = tl.width; tlBase.height = tl.height;
    const c = tlBase.getContext("2d"), dpr = tl.width / TL.w, w = TL.w, h = TL.h;
    c.setTransform(dpr, 0, 0, dpr, 0, 0);
    c.fillStyle = "#fff"; c.fillRect(0, 0, w, h);
    const pad = 4, xs = function (t) { return (w - 2 * pad) * t / Math.max(T - 1, 1) + pad; };
    const ys = function (v) { return h - pad - (h - 2 * pad) * v / vscale; };
    if (thr <= vscale) {
      c.strokeStyle = D.best_color; c.setLineDash([2, 3]); c.lineWidth = 1;
      c.beginPath(); c.moveTo(pad, ys(thr)); c.lineTo(w - pad, ys(thr)); c.stroke(); c.setLineDash([]);
    }
    const order = [];
    for (let i = 0; i < N; i++) order.push(i);
    order.sort(function (a, b) { return (isBest[a] - isBest[b]) || (D.units[a] - D.units[b]); });
    for (const i of order) {
      let any = false;
      for (let t = 0; t < T && !any; t++) if (value[t * N + i] > 0) any = true;
      if (!any) continue;
      c.strokeStyle = isBest[i] ? D.best_color : D.unit_colors[i];
      c.lineWidth = isBest[i] ? 2 : 1;
      c.beginPath();
      for (let t = 0; t < T; t++) {
        const y = ys(value[t * N + i]);
        if (t === 0) c.moveTo(xs(0), y); else { c.lineTo(xs(t), ys(value[(t - 1) * N + i])); c.lineTo(xs(t), y); }
      }
      c.stroke();
    }
    if (done) {
      c.strokeStyle = D.complete_color; c.setLineDash([4, 3]); c.lineWidth = 1.5;
      c.beginPath(); c.moveTo(xs(done.step), 0); c.lineTo(xs(done.step), h); c.stroke(); c.setLineDash([]);
    }
    c.fillStyle = "#888"; c.font = "10px sans-serif"; c.textBaseline = "top";
    c.fillText("V_i over time (gold: best; dotted line: n0 x max U)", pad + 2, 2);
  }

  // ---- the zone ----------------------------------------------------------------
  function drawZone(tf) {
    const ctx = Z.ctx, w = Z.w, h = Z.h;
    const t0 = Math.min(Math.floor(tf), T - 1), t1 = Math.min(t0 + 1, T - 1), a = tf - t0;
    // Room outside the zone for the value bars and, beyond them, the labels.
    const cx = w / 2, cy = h / 2, rz = Math.min(w, h) * 0.32;
    const px = function (x) { return cx + rz * x; }, py = function (y) { return cy - rz * y; };
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "#fff"; ctx.fillRect(0, 0, w, h);
    // working zone (embodied: the leaf's outline, with its sectors' boundaries)
    ctx.beginPath();
    if (E) { E.outline.forEach(function (q, k) { if (k) ctx.lineTo(px(q[0]), py(q[1])); else ctx.moveTo(px(q[0]), py(q[1])); }); ctx.closePath(); }
    else ctx.arc(cx, cy, rz, 0, 2 * Math.PI);
    ctx.fillStyle = "#f4f7fb"; ctx.fill(); ctx.strokeStyle = "#b8c4d6"; ctx.lineWidth = 1.5; ctx.stroke();
    if (E) {
      ctx.strokeStyle = "#b8c4d6"; ctx.lineWidth = 1;
      E.boundaries.forEach(function (q) { ctx.beginPath(); ctx.moveTo(px(0.93 * q[0]), py(0.93 * q[1])); ctx.lineTo(px(q[0]), py(q[1])); ctx.stroke(); });
    }
    ctx.beginPath(); ctx.arc(cx, cy, rz * G.scan_radius * 1.6, 0, 2 * Math.PI);
    ctx.strokeStyle = "#d5dde8"; ctx.lineWidth = 1; ctx.stroke();
    // objects, their lifted value (radial bar) and labels
    const barMax = rz * 0.26, objMax = Math.max(6, Math.min(16, rz * Math.PI / Math.max(N, 1) * 0.55));
    for (let i = 0; i < N; i++) {
      const c = objX[i], s = objY[i];
      const v = value[t0 * N + i];
      const ro = objMax * Math.sqrt(D.units[i] / umax);
      if (v > 0) {
        const len = barMax * v / vscale;
        ctx.strokeStyle = isBest[i] ? D.best_color : D.unit_colors[i];
        ctx.lineWidth = Math.max(4, objMax * 0.8); ctx.lineCap = "butt";
        ctx.beginPath(); ctx.moveTo(px(c) + c * ro, py(s) - s * ro);
        ctx.lineTo(px(c) + c * (ro + len), py(s) - s * (ro + len)); ctx.stroke();
      }
      ctx.beginPath(); ctx.arc(px(c), py(s), ro, 0, 2 * Math.PI);
      ctx.fillStyle = D.unit_colors[i]; ctx.fill();
      if (isBest[i]) { ctx.strokeStyle = D.best_color; ctx.lineWidth = 3; ctx.stroke(); }
      // label beyond the longest bar: index and unit, and the value when lifted
      const lr = objMax + barMax + 20, lx = px(c) + c * lr, ly = py(s) - s * lr;
      ctx.textAlign = "center"; ctx.textBaseline = "middle";
      ctx.fillStyle = isBest[i] ? "#8a6a00" : "#555"; ctx.font = (isBest[i] ? "bold " : "") + "10px sans-serif";
      ctx.fillText(i + " (U" + D.unit_labels[i] + ")", lx, v > 0 ? ly - 6 : ly);
      if (v > 0) {
        ctx.fillStyle = "#222"; ctx.font = "bold 10px sans-serif";
        ctx.fillText("V " + String(Math.round(v * 100) / 100), lx, ly + 6);
      }
    }
    // robots, interpolated between the end of step t0 and the end of step t0 + 1
    const big = R <= 40, rr = E ? Math.max(3, rz * E.robot_radius) : big ? 7 : 4.5;
    ctx.font = "bold 9px sans-serif"; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    for (let r = 0; r < R; r++) {
      const k0 = t0 * R + r, k1 = t1 * R + r;
      let x = X[k0], y = Y[k0];
      if (Number.isNaN(x)) continue;  // not yet released
      if (a > 0 && !Number.isNaN(X[k1])) { x += (X[k1] - x) * a; y += (Y[k1] - y) * a; }
      const s = state[k0];
      ctx.beginPath(); ctx.arc(px(x), py(y), rr, 0, 2 * Math.PI);
      ctx.fillStyle = D.robot_colors[r]; ctx.fill();
      ctx.lineWidth = s === 3 ? 2 : 1; ctx.strokeStyle = s === 3 ? "#222" : "#fff"; ctx.stroke();
      if (E) {  // its heading: a tick from the centre to the rim
        const h = EH[k0];
        ctx.beginPath(); ctx.moveTo(px(x), py(y)); ctx.lineTo(px(x) + rr * Math.cos(h), py(y) - rr * Math.sin(h));
        ctx.strokeStyle = "#222"; ctx.lineWidth = 1.5; ctx.stroke();
      } else if (big) { ctx.fillStyle = D.robot_text[r]; ctx.fillText(LETTERS[s], px(x), py(y) + 0.5); }
    }
    // head-up text
    ctx.textAlign = "left"; ctx.textBaseline = "top"; ctx.fillStyle = "#333"; ctx.font = "13px sans-serif";
    ctx.fillText(when(t0) + " / " + when(T - 1).replace("t = ", "").replace("step ", ""), 10, 10);
    let waiting = 0;
    for (let r = 0; r < R; r++) if (state[t0 * R + r] === 0) waiting++;
    if (waiting) { ctx.fillStyle = "#888"; ctx.fillText(waiting + " robot(s) not yet released", 10, 28); }
    if (done && t0 >= done.step) {
      ctx.fillStyle = D.complete_color; ctx.font = "bold 14px sans-serif"; ctx.textAlign = "right";
      ctx.fillText("complete at " + when(done.step) + " (time " + done.time + ")", w - 10, 10);
    }
  }

  function drawTimeline(tf) {
    const c = TL.ctx, w = TL.w, h = TL.h, pad = 4;
    c.setTransform(1, 0, 0, 1, 0, 0); c.drawImage(tlBase, 0, 0);
    c.setTransform(tl.width / w, 0, 0, tl.width / w, 0, 0);
    const x = (w - 2 * pad) * tf / Math.max(T - 1, 1) + pad;
    c.strokeStyle = "#222"; c.lineWidth = 1.5;
    c.beginPath(); c.moveTo(x, 0); c.lineTo(x, h); c.stroke();
  }

  // ---- state and controls --------------------------------------------------------
  let cur = 0, shown = -1, playing = false, last = null;

  function updateDom(t) {
    if (t === shown) return;
    shown = t;
    scrub.value = String(t);
    stepLabel.textContent = when(t) + " of " + when(T - 1).replace("t = ", "").replace("step ", "");
    const counts = { "-": 0, S: 0, F: 0, W: 0, B: 0 };
    const fin = done && t >= done.step;
    for (let r = 0; r < R; r++) {
      const k = t * R + r, L = LETTERS[state[k]], row = rows[r];
      counts[L]++;
      if (row.tr.dataset.state !== L) { row.tr.dataset.state = L; row.st.textContent = L === "-" ? "off" : L; }
      const g = String(target[k]);
      if (row.tr.dataset.target !== g) { row.tr.dataset.target = g; row.ob.textContent = target[k] >= 0 ? g : ""; }
      const tm = L === "-" ? "" : String(timer[k]);
      if (row.tm.textContent !== tm) row.tm.textContent = tm;
      for (let j = 0; j < M; j++) {
        const v = memory[k * M + j];
        const txt = L === "-" ? "" : (Number.isFinite(v) ? String(Math.round(v * 100) / 100) : "");
        if (row.mem[j].textContent !== txt) row.mem[j].textContent = txt;
      }
      row.tr.classList.toggle("finisher", Boolean(fin && finishers.has(r)));
    }
    $("counts").textContent = "S " + counts.S + " \u00b7 F " + counts.F + " \u00b7 W " + counts.W +
      " \u00b7 B " + counts.B + (counts["-"] ? " \u00b7 off " + counts["-"] : "");
    if (!done) { doneLabel.textContent = "not completed within " + D.time_limit + " steps"; }
    else if (t >= done.step) {
      doneLabel.className = "";
      doneLabel.textContent = "complete at " + when(done.step) + " (time " + done.time + "): robots " +
        done.robots.join(", ") + " at object " + done.target;
    } else { doneLabel.className = "pending"; doneLabel.textContent = "completes at " + when(done.step); }
  }

  function render() {
    drawZone(cur);
    drawTimeline(cur);
    updateDom(Math.min(Math.floor(cur), T - 1));
  }

  function frame(now) {
    if (!playing) return;
    if (last !== null) cur += (now - last) / 1000 * Number(speedSel.value);
    last = now;
    if (cur >= T - 1) { cur = T - 1; setPlaying(false); }
    render();
    if (playing) requestAnimationFrame(frame);
  }

  function setPlaying(p) {
    playing = p && T > 1;
    playBtn.textContent = playing ? "Pause" : "Play";
    last = null;
    if (playing) {
      if (cur >= T - 1) cur = 0;
      requestAnimationFrame(frame);
    }
  }

  function setStep(t) {
    setPlaying(false);
    t = Math.round(Number(t));
    cur = Math.max(0, Math.min(T - 1, Number.isFinite(t) ? t : 0));
    render();
    return cur;
  }

  playBtn.addEventListener("click", function () { setPlaying(!playing); });
  $("step-back").addEventListener("click", function () { setStep(Math.floor(cur) - 1); });
  $("step-fwd").addEventListener("click", function () { setStep(Math.floor(cur) + 1); });
  scrub.addEventListener("input", function () { setStep(scrub.value); });
  tl.addEventListener("click", function (e) {
    const b = tl.getBoundingClientRect();
    setStep((e.clientX - b.left - 4) / Math.max(b.width - 8, 1) * (T - 1));
  });
  document.addEventListener("keydown", function (e) {
    if (e.target && (e.target.tagName === "SELECT" || e.target.tagName === "INPUT")) return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    else if (e.key === "ArrowRight") setStep(Math.floor(cur) + 1);
    else if (e.key === "ArrowLeft") setStep(Math.floor(cur) - 1);
  });
  window.addEventListener("resize", function () { Z = fitCanvas(zone); TL = fitCanvas(tl); drawTimelineBase(); render(); });

  drawTimelineBase();
  render();

  // A small API for tests and for scripting the view from the console.
  window.weaverbotsView = {
    steps: T, robots: R, objects: N,
    setStep: setStep,
    getStep: function () { return Math.min(Math.floor(cur), T - 1); },
    play: function () { setPlaying(true); },
    pause: function () { setPlaying(false); },
    isPlaying: function () { return playing; },
    robotStates: function () {
      const t = this.getStep(), out = [];
      for (let r = 0; r < R; r++) out.push(LETTERS[state[t * R + r]]);
      return out;
    },
    memoryNames: function () { return memNames.slice(); },
    robotMemory: function () {
      const t = this.getStep(), out = [];
      for (let r = 0; r < R; r++) out.push(Array.from(memory ? memory.subarray((t * R + r) * M, (t * R + r + 1) * M) : []));
      return out;
    },
    robotTargets: function () {
      const t = this.getStep(), out = [];
      for (let r = 0; r < R; r++) out.push(target[t * R + r]);
      return out;
    },
    robotPositions: function () {
      const t = this.getStep(), out = [];
      for (let r = 0; r < R; r++) {
        const k = t * R + r;
        out.push(Number.isNaN(X[k]) ? null : [X[k], Y[k]]);
      }
      return out;
    },
    values: function () { return Array.from(value.subarray(this.getStep() * N, this.getStep() * N + N)); },
    occupancy: function () { return Array.from(occupancy.subarray(this.getStep() * N, this.getStep() * N + N)); },
    completion: done,
    ready: true
  };
})();
