// The replay of a dss run: draws the run of the JSON element #data on the canvas #map at the
// tick of the slider, seen from above, metres at one scale on both axes. After each drawing
// while paused it writes what it drew into #status (JSON: the tick, the agents drawn, the plan
// shown, the pixels not white and the pixels of each agent's colour read back from the
// canvas), which a test reads from the page.
"use strict";
(function () {
  const run = JSON.parse(document.getElementById("data").textContent);
  const n = run.xy.length;
  const W = 960, H = 720;
  const M = { left: 64, right: 16, top: 14, bottom: 46 };
  const canvas = document.getElementById("map");
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(W * dpr);
  canvas.height = Math.round(H * dpr);
  canvas.style.width = W + "px";
  canvas.style.height = H + "px";
  const ctx = canvas.getContext("2d", { willReadFrequently: true });
  ctx.scale(dpr, dpr);

  const $ = (id) => document.getElementById(id);
  $("title").textContent = run.title;
  $("outcome").textContent = run.outcome + " · " + n + " agents, " + run.ticks +
    " ticks of " + run.dt + " s, agent radius " + run.radius + " m, goal tolerance " +
    run.tolerance + " m";

  // Agent i's position at tick t (its last one after its samples end).
  function at(i, t) {
    const p = run.xy[i];
    const k = Math.max(0, Math.min(t, p.length / 2 - 1));
    return p.length ? [p[2 * k], p[2 * k + 1]] : null;
  }

  // The view: everything drawn (paths, plans, goals with their tolerance, obstacles), 8 % more.
  const lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
  function grow(x, y, r) {
    lo[0] = Math.min(lo[0], x - r); hi[0] = Math.max(hi[0], x + r);
    lo[1] = Math.min(lo[1], y - r); hi[1] = Math.max(hi[1], y + r);
  }
  function growPath(p) {
    for (let k = 0; k + 1 < p.length; k += 2) grow(p[k], p[k + 1], 0);
  }
  run.xy.forEach(growPath);
  run.plans.forEach((plan) => plan.xy.forEach(growPath));
  run.goals.forEach((g) => grow(g[0], g[1], run.tolerance));
  run.obstacles.forEach((o) => grow(o.c[0], o.c[1], o.r));
  if (!isFinite(lo[0])) { lo[0] = lo[1] = -1; hi[0] = hi[1] = 1; }
  const pw = W - M.left - M.right, ph = H - M.top - M.bottom;
  const span = [Math.max(hi[0] - lo[0], 1e-6), Math.max(hi[1] - lo[1], 1e-6)];
  const scale = Math.min(pw / span[0], ph / span[1]) / 1.08; // pixels per metre
  const mid = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2];
  const X = (x) => M.left + pw / 2 + (x - mid[0]) * scale;
  const Y = (y) => M.top + ph / 2 - (y - mid[1]) * scale;

  // A round step giving about 8 ticks over `extent` metres, and a value printed at that step.
  function niceStep(extent) {
    const raw = extent / 8, e = Math.pow(10, Math.floor(Math.log10(raw))), f = raw / e;
    return (f < 1.5 ? 1 : f < 3.5 ? 2 : f < 7.5 ? 5 : 10) * e;
  }
  function fmt(v, step) {
    const digits = Math.max(0, -Math.floor(Math.log10(step) + 1e-9));
    return (Math.abs(v) < step / 2 ? 0 : v).toFixed(digits);
  }

  function axes() {
    ctx.fillStyle = "#ffffff";
    ctx.fillRect(0, 0, W, H);
    const x0 = mid[0] - pw / 2 / scale, x1 = mid[0] + pw / 2 / scale;
    const y0 = mid[1] - ph / 2 / scale, y1 = mid[1] + ph / 2 / scale;
    const step = niceStep(Math.max(x1 - x0, y1 - y0));
    ctx.font = "12px sans-serif";
    ctx.fillStyle = "#000000";
    ctx.strokeStyle = "#e8e8e8";
    ctx.lineWidth = 1;
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (let v = Math.ceil(x0 / step) * step; v <= x1; v += step) {
      ctx.beginPath(); ctx.moveTo(X(v), M.top); ctx.lineTo(X(v), M.top + ph); ctx.stroke();
      ctx.fillText(fmt(v, step), X(v), M.top + ph + 5);
    }
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (let v = Math.ceil(y0 / step) * step; v <= y1; v += step) {
      ctx.beginPath(); ctx.moveTo(M.left, Y(v)); ctx.lineTo(M.left + pw, Y(v)); ctx.stroke();
      ctx.fillText(fmt(v, step), M.left - 6, Y(v));
    }
    ctx.strokeStyle = "#000000";
    ctx.strokeRect(M.left, M.top, pw, ph);
    ctx.font = "14px sans-serif";
    ctx.textAlign = "center";
    ctx.textBaseline = "bottom";
    ctx.fillText("x (m)", M.left + pw / 2, H - 4);
    ctx.save();
    ctx.translate(16, M.top + ph / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.textBaseline = "middle";
    ctx.fillText("y (m)", 0, 0);
    ctx.restore();
  }

  function polyline(p, from, to) {
    ctx.beginPath();
    for (let k = from; k <= to && 2 * k + 1 < p.length; k++) {
      const x = X(p[2 * k]), y = Y(p[2 * k + 1]);
      if (k === from) ctx.moveTo(x, y); else ctx.lineTo(x, y);
    }
    ctx.stroke();
  }

  function circle(x, y, r) {
    ctx.beginPath();
    ctx.arc(x, y, r, 0, 2 * Math.PI);
  }

  function obstacles() {
    ctx.lineWidth = 2;
    for (const o of run.obstacles) {
      circle(X(o.c[0]), Y(o.c[1]), o.r * scale);
      ctx.fillStyle = "#bfbfbf";
      ctx.fill();
      ctx.strokeStyle = "#000000";
      ctx.stroke();
      if (o.z) {
        ctx.fillStyle = "#000000";
        ctx.font = "12px sans-serif";
        ctx.textAlign = "center";
        ctx.textBaseline = "top";
        const label = "z " + o.z[0].toFixed(1) + "–" + o.z[1].toFixed(1) + " m";
        ctx.fillText(label, X(o.c[0]), Y(o.c[1]) + o.r * scale + 4);
      }
    }
  }

  function goals() {
    ctx.lineWidth = 1;
    run.goals.forEach((g, i) => {
      ctx.globalAlpha = 0.5;
      ctx.strokeStyle = run.colours[i];
      circle(X(g[0]), Y(g[1]), Math.max(run.tolerance * scale, 1));
      ctx.stroke();
      ctx.globalAlpha = 1;
    });
  }

  function crosses() {
    run.goals.forEach((g, i) => {
      const x = X(g[0]), y = Y(g[1]), a = 9;
      for (const [colour, width] of [["#ffffff", 5], [run.colours[i], 2]]) {
        ctx.strokeStyle = colour;
        ctx.lineWidth = width;
        ctx.beginPath();
        ctx.moveTo(x - a, y - a); ctx.lineTo(x + a, y + a);
        ctx.moveTo(x - a, y + a); ctx.lineTo(x + a, y - a);
        ctx.stroke();
      }
    });
  }

  // The most recent plan at or before tick t, or null.
  function planAt(t) {
    let found = null;
    for (const plan of run.plans) if (plan.tick <= t) found = plan;
    return found;
  }

  // The chosen agent's plan (or every agent's: -2; none: -1); returns the points drawn.
  function plans(plan, chosen) {
    if (!plan || chosen === -1) return 0;
    let points = 0;
    ctx.setLineDash([6, 4]);
    ctx.lineWidth = 2;
    plan.xy.forEach((p, i) => {
      if ((chosen === -2 || chosen === i) && p.length >= 4) {
        ctx.strokeStyle = run.colours[i];
        polyline(p, 0, p.length / 2 - 1);
        points += p.length / 2;
      }
    });
    ctx.setLineDash([]);
    return points;
  }

  function paths(t, whole) {
    ctx.lineWidth = 2;
    ctx.lineJoin = "round";
    run.xy.forEach((p, i) => {
      ctx.strokeStyle = run.colours[i];
      if (whole) {
        ctx.globalAlpha = 0.18;
        polyline(p, t, p.length / 2 - 1);
        ctx.globalAlpha = 1;
      }
      polyline(p, 0, t);
    });
  }

  // Red rings where contact began by tick t (between the two agents, or at the agent for an
  // obstacle), black triangles where an agent went down by tick t; returns their counts.
  function events(t) {
    let rings = 0, marks = 0;
    ctx.strokeStyle = run.contact_colour;
    ctx.lineWidth = 2;
    for (const c of run.contacts) {
      if (c.tick + 1 > t) continue;
      const p = at(c.a, c.tick + 1);
      const q = c.b === undefined ? p : at(c.b, c.tick + 1);
      circle(X((p[0] + q[0]) / 2), Y((p[1] + q[1]) / 2), 10);
      ctx.stroke();
      rings++;
    }
    ctx.fillStyle = "#000000";
    ctx.font = "12px sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "bottom";
    for (const f of run.faults) {
      if (f.tick > t) continue;
      const p = at(f.agent, f.tick);
      const x = X(p[0]), y = Y(p[1]);
      ctx.beginPath();
      ctx.moveTo(x, y - 8); ctx.lineTo(x + 7, y + 5); ctx.lineTo(x - 7, y + 5);
      ctx.closePath();
      ctx.fill();
      ctx.fillText(String(f.kind).toLowerCase(), x + 8, y - 8);
      marks++;
    }
    return [rings, marks];
  }

  // The agents at tick t as discs of their radius (at least 4 pixels), numbered where the
  // discs are large enough or few; returns how many were drawn.
  function agents(t) {
    const r = Math.max(run.radius * scale, 4);
    const numbered = n <= 16 || r >= 6;
    let drawn = 0;
    ctx.font = "12px sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "bottom";
    for (let i = 0; i < n; i++) {
      const p = at(i, t);
      if (!p) continue;
      circle(X(p[0]), Y(p[1]), r);
      ctx.fillStyle = run.colours[i];
      ctx.fill();
      ctx.lineWidth = 1;
      ctx.strokeStyle = "#000000";
      ctx.stroke();
      if (numbered) ctx.fillText(String(i), X(p[0]) + r * 0.75 + 2, Y(p[1]) - r * 0.75 - 1);
      drawn++;
    }
    return drawn;
  }

  const slider = $("slider"), play = $("play"), select = $("agent"), ahead = $("ahead");
  slider.max = String(run.ticks);
  if (run.plans.length) {
    select.add(new Option("none", "-1"));
    select.add(new Option("every agent", "-2"));
    for (let i = 0; i < n; i++) select.add(new Option("agent " + i, String(i)));
    select.value = "0";
  } else {
    select.add(new Option("no plans recorded", "-1"));
    select.disabled = true;
  }

  // The start tick and the chosen agent from the address: ?tick=N&agent=K, or #tick=N&agent=K
  // (the fragment wins).
  const asked = new URLSearchParams(location.search);
  new URLSearchParams(location.hash.slice(1)).forEach((v, k) => asked.set(k, v));
  let tick = 0;
  if (asked.has("tick")) tick = Math.max(0, Math.min(run.ticks, parseInt(asked.get("tick"), 10) || 0));
  if (asked.has("agent") && run.plans.length) {
    select.value = asked.get("agent");
    if (select.value === "") select.value = "0"; // not an agent of the run
  }
  slider.value = String(tick);

  let playing = false, last = 0, due = 0;

  function draw() {
    const chosen = parseInt(select.value, 10);
    const plan = planAt(tick);
    ctx.save();
    axes();
    ctx.beginPath();
    ctx.rect(M.left + 1, M.top + 1, pw - 2, ph - 2);
    ctx.clip();
    obstacles();
    goals();
    const planPoints = plans(plan, chosen);
    paths(tick, ahead.checked);
    crosses();
    const [rings, marks] = events(tick);
    const drawn = agents(tick);
    ctx.restore();
    $("clock").textContent = "tick " + tick + " / " + run.ticks + " · t = " +
      (tick * run.dt).toFixed(2) + " s" + (plan && chosen !== -1 ? " · plan of tick " + plan.tick : "");
    if (!playing) {
      report({
        tick: tick,
        time_s: tick * run.dt,
        agents: n,
        agents_drawn: drawn,
        plan_agent: chosen,
        plan_tick: plan ? plan.tick : null,
        plan_points: planPoints,
        contacts_drawn: rings,
        faults_drawn: marks,
        obstacles_drawn: run.obstacles.length,
        positions: run.xy.map((_, i) => at(i, tick)),
      });
    }
  }

  // Reads the canvas back: pixels not white, and per agent the pixels of exactly its colour.
  function report(status) {
    const img = ctx.getImageData(0, 0, canvas.width, canvas.height).data;
    const index = new Map(run.colours.map((c, i) => [parseInt(c.slice(1), 16), i]));
    const counts = new Array(n).fill(0);
    let inked = 0;
    for (let k = 0; k < img.length; k += 4) {
      const v = (img[k] << 16) | (img[k + 1] << 8) | img[k + 2];
      if (v !== 0xffffff) inked++;
      const i = index.get(v);
      if (i !== undefined) counts[i]++;
    }
    status.pixels = canvas.width * canvas.height;
    status.inked = inked;
    status.colour_pixels = counts;
    status.colours_seen = run.colours.filter((_, i) => counts[i] > 0);
    $("status").textContent = JSON.stringify(status);
  }

  function setTick(t) {
    tick = Math.max(0, Math.min(run.ticks, t));
    slider.value = String(tick);
    if (!playing) history.replaceState(null, "", "#tick=" + tick);
    draw();
  }

  function setPlaying(on) {
    playing = on;
    play.textContent = on ? "pause" : "play";
    if (on) {
      if (tick >= run.ticks) tick = 0;
      last = performance.now();
      due = 0;
      requestAnimationFrame(frame);
    } else {
      history.replaceState(null, "", "#tick=" + tick);
      draw();
    }
  }

  // Advances by the ticks due at the chosen speed since the last frame.
  function frame(now) {
    if (!playing) return;
    due += ((now - last) / 1000) * parseFloat($("speed").value) / run.dt;
    last = now;
    const steps = Math.floor(due);
    if (steps > 0) {
      due -= steps;
      setTick(tick + steps);
      if (tick >= run.ticks) { setPlaying(false); return; }
    }
    requestAnimationFrame(frame);
  }

  play.addEventListener("click", () => setPlaying(!playing));
  slider.addEventListener("input", () => {
    if (playing) setPlaying(false);
    setTick(parseInt(slider.value, 10));
  });
  select.addEventListener("change", draw);
  ahead.addEventListener("change", draw);
  document.addEventListener("keydown", (e) => {
    if (e.target.tagName === "SELECT") return;
    if (e.key === " ") { e.preventDefault(); setPlaying(!playing); }
    else if (e.key === "ArrowRight" || e.key === "ArrowLeft") {
      e.preventDefault();
      if (playing) setPlaying(false);
      setTick(tick + (e.key === "ArrowRight" ? 1 : -1));
    }
  });
  draw();
})();
