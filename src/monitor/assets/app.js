// rig-sim monitor page: live data over a WebSocket (binary sample bins, JSON statistics),
// drawn on canvases of its own (min/max per pixel column: no aliasing at any sample rate).
"use strict";

const $ = (id) => document.getElementById(id);
const state = {
  hello: null, stats: null, paused: false, pausedAt: null, windowS: 10,
  sequence: 0, received: 0, gaps: 0, dropped: 0, flags: 0,
  offsetMs: null, bestRttMs: Infinity, latencies: [], pendingLatencies: [],
  binsDrawn: 0, histogramDrawn: false, updates: 0, lastAnswer: null,
  legends: {}, bands: {}, bandsSeen: {},
};
window.rigsim = state;

// Ring of bins: each BIN_VALUES doubles (docs/monitor.md).
const MAX_BINS = 500 * 60;
let BIN = 18, ring = new Float64Array(MAX_BINS * BIN), head = 0, count = 0;
const V = { t: 0, seq: 1, y: 2, psi: 3 };
const CH = { laser_y_m: 0, y_m: 1, psi_rad: 2, xi_rad: 3, roller_speed_m_s: 4, roller_setpoint_m_s: 5, rotor_rad_s: 6 };
const minOf = (c) => 4 + 2 * c, maxOf = (c) => 5 + 2 * c;

function pushBin(view, off) {
  const base = head * BIN;
  for (let i = 0; i < BIN; i++) ring[base + i] = view.getFloat64(off + 8 * i, true);
  head = (head + 1) % MAX_BINS;
  count = Math.min(count + 1, MAX_BINS);
}
function binAt(k) { return ((head - count + k) % MAX_BINS + MAX_BINS) % MAX_BINS * BIN; } // k-th oldest

// ---- WebSocket ------------------------------------------------------------------------
let ws;
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.binaryType = "arraybuffer";
  ws.onopen = () => { for (let i = 0; i < 8; i++) setTimeout(sync, 100 * i); };
  ws.onmessage = (e) => (typeof e.data === "string" ? onText(JSON.parse(e.data)) : onBinary(e.data));
  ws.onclose = () => { $("info").textContent = "disconnected from the monitor; retrying"; setTimeout(connect, 1000); };
}
function sync() { if (ws.readyState === 1) ws.send(JSON.stringify({ type: "sync", t0: performance.now() })); }
setInterval(sync, 5000);
setInterval(() => {
  if (ws && ws.readyState === 1 && state.pendingLatencies.length) {
    ws.send(JSON.stringify({ type: "latency", us: state.pendingLatencies }));
    state.pendingLatencies = [];
  }
}, 1000);

function onText(m) {
  if (m.type === "hello") {
    state.hello = m;
    BIN = m.bin_values;
    ring = new Float64Array(MAX_BINS * BIN); head = 0; count = 0;
    const access = $("access");
    if (m.controls === "read-only") {
      access.textContent = "read-only: this monitor listens beyond localhost without a control token; the controls are off";
      access.className = "read-only";
    } else if (m.controls === "token") {
      access.textContent = "controls need the token";
      $("token-row").hidden = false;
    } else access.textContent = "controls open (localhost)";
  } else if (m.type === "sync") {
    const t1 = performance.now(), rtt = t1 - m.t0;
    if (rtt <= state.bestRttMs) { state.bestRttMs = rtt; state.offsetMs = m.server_ns / 1e6 - (m.t0 + t1) / 2; }
  } else if (m.type === "stats") {
    state.stats = m; showStats(m); drawHistogram(m);
  } else if (m.type === "rx") {
    showDevice(m);
  } else if (m.type === "restart") {
    head = 0; count = 0;
  } else if (m.type === "dropped") {
    state.dropped = m.dropped; $("dropped").textContent = m.dropped;
  }
}

function onBinary(buf) {
  const view = new DataView(buf), h = (i) => view.getFloat64(8 * i, true);
  const headerValues = state.hello ? state.hello.header_values : 9;
  if (h(0) !== 1) { console.warn("unknown wire version", h(0)); return; }
  state.sequence = h(1); state.received = h(4); state.gaps = h(5); state.flags = h(8);
  const n = h(6), per = h(7);
  for (let k = 0; k < n; k++) pushBin(view, 8 * (headerValues + k * per));
  state.updates++;
  if (state.offsetMs !== null) {
    const us = ((performance.now() + state.offsetMs) * 1e6 - h(2)) / 1000;
    state.pendingLatencies.push(us);
    state.latencies.push(us);
    if (state.latencies.length > 3000) state.latencies.splice(0, 1000);
  }
}

// ---- strip charts ---------------------------------------------------------------------
function setup(canvas) {
  const r = canvas.getBoundingClientRect(), dpr = window.devicePixelRatio || 1;
  if (canvas.width !== Math.round(r.width * dpr)) { canvas.width = Math.round(r.width * dpr); canvas.height = Math.round(r.height * dpr); }
  const g = canvas.getContext("2d");
  g.setTransform(dpr, 0, 0, dpr, 0, 0);
  g.clearRect(0, 0, r.width, r.height);
  g.font = "11px system-ui"; g.fillStyle = "#333";
  g.fillText(canvas.dataset.title, 6, 12);
  return { g, w: r.width, h: r.height };
}

const LEFT = 56, TOP = 18, BOTTOM = 14;
// The window's time span and the first bin in it (bins are in time order: binary search).
function visible() {
  if (!count) return null;
  const tEnd = state.paused ? state.pausedAt : ring[binAt(count - 1) + V.t], tStart = tEnd - state.windowS;
  let lo = 0, hi = count;
  while (lo < hi) { const mid = (lo + hi) >> 1; if (ring[binAt(mid) + V.t] < tStart) lo = mid + 1; else hi = mid; }
  return { tEnd, tStart, first: lo };
}

// Each series: [channel, scale, colour, label]; a chart of two or more draws a legend of
// their labels. Each band: [value, label, colour], drawn at +/- value where it lies in view
// (an end stop, the flange clearance, the laser's range). One pixel column = min and max of
// every bin in it.
function strip(id, series, bands = []) {
  const c = $(id), { g, w, h } = setup(c), win = visible();
  if (!win) return 0;
  const cols = Math.max(1, Math.floor(w - LEFT - 4));
  const lo = series.map(() => new Float64Array(cols).fill(Infinity));
  const hi = series.map(() => new Float64Array(cols).fill(-Infinity));
  let ymin = Infinity, ymax = -Infinity, drawn = 0;
  for (let k = win.first; k < count; k++) {
    const b = binAt(k), t = ring[b + V.t];
    if (t > win.tEnd) break;
    const col = Math.min(cols - 1, Math.floor(((t - win.tStart) / state.windowS) * cols));
    series.forEach(([ch, scale], s) => {
      const a = ring[b + minOf(ch)] * scale, z = ring[b + maxOf(ch)] * scale;
      if (a < lo[s][col]) lo[s][col] = a;
      if (z > hi[s][col]) hi[s][col] = z;
      if (a < ymin) ymin = a;
      if (z > ymax) ymax = z;
    });
    drawn++;
  }
  if (!drawn) return 0;
  if (ymax - ymin < 1e-9) { ymin -= 0.5; ymax += 0.5; }
  const pad = 0.05 * (ymax - ymin); ymin -= pad; ymax += pad;
  const py = (v) => TOP + (h - TOP - BOTTOM) * (1 - (v - ymin) / (ymax - ymin));
  g.fillText(ymax.toPrecision(3), 2, TOP + 8); g.fillText(ymin.toPrecision(3), 2, h - BOTTOM);
  g.fillText(`-${state.windowS} s`, LEFT, h - 2); g.fillText("now", w - 26, h - 2);
  const shown = [];
  bands.forEach(([v, label, colour]) => {
    [v, -v].forEach((b) => {
      if (b < ymin || b > ymax) return;
      g.save(); g.setLineDash([5, 4]); g.strokeStyle = colour; g.beginPath();
      g.moveTo(LEFT, py(b)); g.lineTo(w - 4, py(b)); g.stroke(); g.restore();
      g.fillStyle = colour; g.fillText(label, LEFT + 4, py(b) - 2); g.fillStyle = "#333";
      if (!shown.includes(label)) shown.push(label);
    });
  });
  state.bands[id] = shown;
  const seen = (state.bandsSeen[id] = state.bandsSeen[id] || []);
  shown.forEach((label) => { if (!seen.includes(label)) seen.push(label); });
  if (series.length > 1) {
    let x = w - 8;
    [...series].reverse().forEach(([, , colour, label]) => {
      const tw = g.measureText(label).width;
      x -= tw + 22;
      g.fillStyle = colour; g.fillRect(x, 5, 14, 3); g.fillStyle = "#333"; g.fillText(label, x + 18, 12);
    });
    state.legends[id] = series.map((s) => s[3]);
  }
  series.forEach(([, , colour], s) => {
    g.strokeStyle = colour; g.lineWidth = 1; g.beginPath();
    let pLo = null, pHi = null;
    for (let x = 0; x < cols; x++) {
      if (lo[s][x] === Infinity) { pLo = pHi = null; continue; }
      // Join to the previous column so the trace is continuous.
      const a = pHi === null ? lo[s][x] : Math.min(lo[s][x], pHi), z = pLo === null ? hi[s][x] : Math.max(hi[s][x], pLo);
      g.moveTo(LEFT + x + 0.5, py(a)); g.lineTo(LEFT + x + 0.5, py(z) - 0.5);
      pLo = lo[s][x]; pHi = hi[s][x];
    }
    g.stroke();
  });
  return drawn;
}

function phase() {
  const { g, w, h } = setup($("phase")), win = visible();
  if (!win) return;
  let m = 1e-9;
  const pts = [];
  for (let k = win.first; k < count; k++) {
    const b = binAt(k), t = ring[b + V.t];
    if (t > win.tEnd) break;
    const y = ring[b + V.y] * 1e3, p = ring[b + V.psi] * 1e3;
    pts.push([p, y]); m = Math.max(m, Math.abs(y), Math.abs(p));
  }
  const cx = w / 2, cy = (h + TOP) / 2, s = (Math.min(w, h - TOP) / 2 - 10) / m;
  g.strokeStyle = "#ccc"; g.beginPath(); g.moveTo(10, cy); g.lineTo(w - 10, cy); g.moveTo(cx, TOP); g.lineTo(cx, h - 4); g.stroke();
  g.fillText(`±${m.toPrecision(3)}`, w - 60, h - 4);
  g.strokeStyle = "#1d3557"; g.beginPath();
  pts.forEach(([p, y], i) => (i ? g.lineTo(cx + p * s, cy - y * s) : g.moveTo(cx + p * s, cy - y * s)));
  g.stroke();
}

// ---- histogram, counters, faults ------------------------------------------------------
function drawHistogram(m) {
  const { g, w, h } = setup($("histogram")), b = m.wakeup_buckets;
  let first = b.findIndex((v) => v > 0), last = b.length - 1 - [...b].reverse().findIndex((v) => v > 0);
  if (first < 0) return;
  first = Math.max(0, first - 2); last = Math.min(b.length - 1, last + 2);
  const n = last - first + 1, top = Math.log10(Math.max(...b) + 1), bw = (w - LEFT - 4) / n;
  const x = (ns) => LEFT + ((4 * Math.log2(Math.max(ns, 1)) - first) / n) * (w - LEFT - 4);
  g.fillStyle = "#457b9d";
  for (let k = first; k <= last; k++) {
    const hh = (Math.log10(b[k] + 1) / top) * (h - TOP - BOTTOM);
    g.fillRect(LEFT + (k - first) * bw, h - BOTTOM - hh, Math.max(1, bw - 1), hh);
  }
  g.fillStyle = "#333";
  const us = (ns) => (ns >= 1e6 ? `${(ns / 1e6).toFixed(1)} ms` : `${(ns / 1e3).toFixed(0)} us`);
  g.fillText(us(2 ** (first / 4)), LEFT, h - 2); g.fillText(us(2 ** ((last + 1) / 4)), w - 50, h - 2);
  const wl = m.since_start.wakeup_latency;
  [["p50", wl.p50_us, "#2a9d8f"], ["p99", wl.p99_us, "#e9c46a"], ["p99.9", wl.p999_us, "#f4a261"], ["max", wl.max_us, "#e63946"]].forEach(([label, v, colour], i) => {
    const px = x(v * 1000);
    g.strokeStyle = colour; g.beginPath(); g.moveTo(px, TOP); g.lineTo(px, h - BOTTOM); g.stroke();
    g.fillStyle = colour; g.fillText(label, px + 2, TOP + 10 + 11 * i);
  });
  m.budgets.filter((bd) => bd.histogram === "wakeup_latency").forEach((bd) => {
    const px = x(bd.limit_us * 1000);
    g.setLineDash([4, 3]); g.strokeStyle = "#000"; g.beginPath(); g.moveTo(px, TOP); g.lineTo(px, h - BOTTOM); g.stroke(); g.setLineDash([]);
    g.fillStyle = "#000"; g.fillText(`budget ${bd.quantile === null ? "max" : "p" + bd.quantile * 100}`, px + 2, h - BOTTOM - 4);
  });
  state.histogramDrawn = true;
}

function rows(table, data) { $(table).innerHTML = data.map((r) => `<tr>${r.map((c) => `<td>${c}</td>`).join("")}</tr>`).join(""); }
function showStats(m) {
  const s = m.setup, yes = (v) => (v ? "yes" : "no");
  $("info").textContent = `instance ${state.hello ? state.hello.instance : "?"} | ${m.rate_hz} Hz | clock ${s.clock} | ` +
    `pinned ${s.pinned_cpu === null ? "no" : "CPU " + s.pinned_cpu} | FIFO ${yes(s.sched_fifo)} | memory locked ${yes(s.memory_locked)} | ` +
    `gimbal ${s.gimbal_locked ? "clamped" : "free"}, rotor ${s.rotor_driven ? "driven" : "passive"} | t = ${m.sim_time_s.toFixed(1)} s` +
    (s.plant_fault ? " | PLANT FAULT: the guard tripped, the roller comes to rest (reset to clear)" : "") +
    (s.flange_climb_risk ? " | FLANGE-CLIMB RISK: Y/Q above Nadal's limit" : "");
  const f = (v) => v.toFixed(1);
  rows("percentiles", [["histogram [us]", "p50", "p99", "p99.9", "max", "last s p99", "last s max"],
    ...Object.entries(m.since_start).map(([k, v]) => [k, f(v.p50_us), f(v.p99_us), f(v.p999_us), f(v.max_us), f(m.last_interval[k].p99_us), f(m.last_interval[k].max_us)])]);
  const c = m.counters, r = c.commands_rejected_can;
  rows("counters", [["ticks", m.ticks], ["overruns", c.overruns], ["catch-up steps", c.catch_up_steps], ["skipped periods", c.skipped_periods],
    ["commands applied", c.commands_applied], ["rejected (iceoryx2)", c.commands_rejected_ipc],
    ["rejected (CAN: id / dlc / range / counter)", `${r.unknown_id} / ${r.wrong_dlc} / ${r.out_of_range} / ${r.stale_counter}`],
    ["samples published", c.samples_published], ["CAN sent / received", `${m.can.sent} / ${m.can.received}`],
    ["CAN dropped", m.can.dropped_queue_full + m.can.dropped_no_buffer + m.can.dropped_interface_down + m.can.dropped_other + m.can.dropped_unencodable]]);
  rows("faults", m.faults.length ? m.faults.map((x) => [x.id, x.label, x.remaining_s < 0 ? "until cleared" : `${x.remaining_s.toFixed(1)} s left`]) : [["none"]]);
}

// The device under test's timing: each supervised received message and each reaction.
function showDevice(m) {
  $("device").hidden = false;
  const ms = (us) => (us / 1000).toFixed(2), n = (v) => v.toString();
  rows("rx-messages", [["received", "cycle [ms]", "intervals", "p50 [ms]", "p99 [ms]", "max [ms]", "misses", "timeouts", "state", "E2E ok / rep / seq / err"],
    ...m.messages.map((r) => [r.message, r.cycle_ms === null ? "event" : r.cycle_ms, n(r.period.count), ms(r.period.p50_us), ms(r.period.p99_us), ms(r.period.max_us),
      n(r.misses), n(r.timeouts), r.timed_out ? "TIMED OUT" : "ok",
      r.e2e === null ? "-" : `${r.e2e.ok} / ${r.e2e.repeated} / ${r.e2e.wrong_sequence} / ${r.e2e.error}`])]);
  rows("rx-reactions", m.reactions.length ? [["reaction", "within [ms]", "triggers", "answered", "unanswered", "p50 [ms]", "p99 [ms]", "max [ms]", "state"],
    ...m.reactions.map((r) => [r.name, r.within_ms, n(r.triggers), n(r.answered), n(r.unanswered), ms(r.latency.p50_us), ms(r.latency.p99_us), ms(r.latency.max_us),
      r.waiting ? "waiting" : "-"])] : []);
}

function percentile(a, q) { if (!a.length) return NaN; const s = [...a].sort((x, y) => x - y); return s[Math.min(s.length - 1, Math.floor(q * s.length))]; }

setInterval(() => {
  if (state.latencies.length) {
    $("lat50").textContent = `${(percentile(state.latencies, 0.5) / 1000).toFixed(1)} ms`;
    $("lat99").textContent = `${(percentile(state.latencies, 0.99) / 1000).toFixed(1)} ms`;
  }
}, 1000);

function frame() {
  $("sequence").textContent = state.sequence; $("received").textContent = state.received; $("gaps").textContent = state.gaps;
  const e = (state.hello && state.hello.envelope) || {};
  const band = (v, label, colour) => (v ? [[v, label, colour]] : []);
  state.binsDrawn = strip("chart-y", [[CH.y_m, 1e3, "#f4a261", "true y"], [CH.laser_y_m, 1e3, "#1d3557", "laser y (DAQ)"]],
    [...band(e.flange_clearance_mm, "flange", "#8d99ae"), ...band(e.lateral_stop_mm, "stop", "#e63946"),
      ...band(e.laser_range_mm, "laser range", "#2a9d8f")]);
  strip("chart-psi", [[CH.psi_rad, 1e3, "#1d3557", "psi"]], band(e.yaw_stop_mrad, "stop", "#e63946"));
  strip("chart-xi", [[CH.xi_rad, 1e3, "#1d3557", "xi"]], band(e.gimbal_stop_mrad, "stop", "#e63946"));
  strip("chart-speed", [[CH.roller_setpoint_m_s, 1, "#e63946", "setpoint"], [CH.roller_speed_m_s, 1, "#1d3557", "roller speed"]]);
  strip("chart-rotor", [[CH.rotor_rad_s, 1, "#1d3557", "rotor"]]);
  phase();
  requestAnimationFrame(frame);
}

// ---- controls -------------------------------------------------------------------------
async function ctl(words) {
  if (state.hello && state.hello.controls === "read-only") {
    // The monitor refuses these too (HTTP 403); the page does not even ask.
    state.lastAnswer = { status: 1, text: "read-only" };
    $("answer").textContent = `refused: read-only: this monitor listens beyond localhost without --control-token (${words})`;
    return;
  }
  $("answer").textContent = `${words} ...`;
  try {
    const r = await fetch("/api/ctl", { method: "POST", headers: { "content-type": "application/json" }, body: JSON.stringify({ words, token: $("token").value }) });
    const a = await r.json();
    state.lastAnswer = a;
    $("answer").textContent = `${["done", "refused", "not understood"][a.status] || a.status}: ${a.text}`;
  } catch (e) { $("answer").textContent = `no answer: ${e}`; }
}
const on = (id, f) => $(id).addEventListener("click", f);
on("set-speed", () => ctl(`set speed ${$("speed").value}`));
on("set-ramp", () => ctl(`set ramp ${$("speed").value} ${$("ramp").value}`));
on("clamp", () => ctl("set gimbal locked"));
on("release", () => ctl("set gimbal free"));
on("rotor-passive", () => ctl("set rotor passive"));
on("rotor-driven", () => ctl(`set rotor driven ${$("omega").value}`));
on("do-kick", () => ctl(`kick ${$("kick").value}`));
on("reset", () => ctl("reset"));
on("inject", () => {
  const p = $("fault-param").value.trim(), s = Number($("fault-for").value);
  ctl(`fault ${$("fault-target").value} ${$("fault-kind").value}${p ? " " + p : ""}${s > 0 ? " for " + s : ""}`);
});
on("clear", () => ctl("clear"));
on("pause", () => {
  state.paused = !state.paused;
  state.pausedAt = count ? ring[binAt(count - 1) + V.t] : 0;
  $("pause").textContent = state.paused ? "resume" : "pause";
});
$("window").addEventListener("change", (e) => { state.windowS = Number(e.target.value); });
$("csv-seconds").addEventListener("input", (e) => { $("csv").href = `/api/samples.csv?seconds=${e.target.value}`; });

connect();
requestAnimationFrame(frame);
