// north-finder status page: follows the service's snapshots (server-sent events at api/events, read with
// fetch so that a token holder can present the control token and so that any error, HTTP 503 included, is
// retried here with back-off; EventSource gives up after an HTTP error) and sends start / cancel (api/start,
// api/cancel) with the control token in an Authorization header. Every URL is relative, so the page works at
// / and behind BlueOS's proxy. No library: the two plots are drawn here.
//
// The page never shows an old figure as if it were live: STALE_AFTER_MS after the last snapshot (or at once
// when the stream is lost) every live figure is marked stale and the banner says that the service is not
// answering and since when (the wall clock of the last snapshot received) the autopilot's yaw may be unaided.
"use strict";

const $ = (id) => document.getElementById(id);
const COLORS = { x: "#4ea1ff", y: "#f0883e", grid: "#2a3744", axis: "#8b9bab", text: "#e6edf3", target: "#3fb950", band: "rgba(78,161,255,0.18)" };
const STALE_AFTER_MS = 3000;   // no snapshot for this long: the figures are stale (the service publishes 4 per second)
const SILENT_AFTER_MS = 6000;  // no byte at all for this long (keepalives come every 2 s): the stream is dead, reconnect
const RETRY_MIN_MS = 500, RETRY_MAX_MS = 4000;
let last = null;
let lastUpdateMs = null;       // Date.now() when the last snapshot arrived
let reply = null;              // the last start / cancel answer and the state it was given in
const link = { up: false, why: "connecting", refused: false, retryAt: null, retryMs: RETRY_MIN_MS, ctl: null, gen: 0, lastByteMs: 0,
               withToken: false, abortWhy: "", tokenRefused: "" };

function num(x, digits) { return x === null || x === undefined ? "-" : Number(x).toFixed(digits); }
function duration(s) {
  if (s === null || s === undefined) return "-";
  s = Math.max(0, Math.round(s));
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), sec = s % 60;
  return h > 0 ? `${h} h ${String(m).padStart(2, "0")} min` : m > 0 ? `${m} min ${String(sec).padStart(2, "0")} s` : `${sec} s`;
}
function text(id, value) { $(id).textContent = value; }
function yesNo(v) { return v === null || v === undefined ? "unknown" : v ? "yes" : "no"; }
function plural(n, one, many) { return `${n} ${n === 1 ? one : many}`; }
function clock(ms) { return new Date(ms).toLocaleTimeString("en-GB", { hour12: false }); }
// whether the autopilot took the heading: one text for the heading card and the run's row
// ("-" when there was no heading to take)
function tookIt(confirming, accepted, heading) {
  return confirming ? "checking..." : (accepted === null || accepted === undefined) && (heading === null || heading === undefined) ? "-" : yesNo(accepted);
}

// what the autopilot is given: the heading with its sigma and which kind it is (anytime injection,
// service.inject_below_sigma_deg: "provisional" while a run still refines it, "final" once its stop rule ended it)
function injectedText(inj) {
  if (inj.heading_deg === null || inj.heading_deg === undefined) return inj.lost_reason ? `none (${inj.lost_reason})` : "none";
  const kind = inj.heading_kind === "provisional" ? ", provisional: a run is still refining it"
    : inj.heading_kind === "final" ? " (final)" : "";
  return `${num(inj.heading_deg, 2)} ± ${num(inj.sigma_deg, 2)} deg${kind}${inj.enabled ? "" : " (injection off: NF_INJECT = 0)"}`;
}

const HINTS = {
  idle: "waiting for a start command (automatic alignment is off)",
  idle_auto: "waiting: starts by itself when disarmed and still (automatic alignment), or on a start command",
  leveling: "leveling the turntable",
  acquiring: "measuring: do not arm or move the vehicle",
  paused: "paused: waiting for the vehicle to be disarmed, still and heard",
  injecting: "the heading goes to the autopilot",
  failed: "the last run ended without a heading",
  homing: "homing the yaw stage with its switch",
  stage_unknown: "the yaw stage position is unknown: home it (north-finder home --at-mark, or MAV_CMD_NORTH_FINDER_HOMED)",
};

function render(s) {
  last = s;
  if (s.version) text("version", `v${s.version}`);
  if (s.snapshot_error) {
    text("state-hint", `the status page could not read the service: ${s.snapshot_error}`);
    return;
  }
  text("clock", `service time ${duration(s.service_time_s)}`);
  const st = $("state");
  st.textContent = (s.state || "-").replace("_", " ");
  st.className = `state ${s.state}`;
  const hint = HINTS[s.state === "idle" && s.auto_align ? "idle_auto" : s.state] || "";
  text("state-hint", (s.stage && !s.stage.known && s.stage.reason) ? `${hint} (${s.stage.reason})` : hint);
  renderProgress(s.progress);
  renderEstimate(s.estimate);
  const l = s.link || {};
  text("link", !l.heard ? "not heard yet" : l.alive ? `heard (system ${l.autopilot_system})` : "LOST (no heartbeat)");
  text("armed", l.heard ? yesNo(l.armed) : "-");
  text("still", l.still_for_s === null || l.still_for_s === undefined ? "-" : duration(l.still_for_s));
  text("tilt", s.tilt_deg ? `${num(s.tilt_deg[0], 3)} deg, ${num(s.tilt_deg[1], 3)} deg (${s.tilt_of})` : "-");
  text("temp", s.temp_c === null || s.temp_c === undefined ? "-" : `${num(s.temp_c, 1)} degC`);
  text("stage", s.stage ? (s.stage.known ? "known" : `UNKNOWN: ${s.stage.reason}`) : "-");
  const inj = s.injection || {};
  text("inj", injectedText(inj));
  text("accepted", tookIt(inj.confirming, inj.accepted, inj.heading_deg));
  text("accepted-detail", inj.detail || "");
  text("ekf", inj.ekf_error_deg === null || inj.ekf_error_deg === undefined ? "-" : `${num(inj.ekf_error_deg, 2)} deg`);
  renderControl(s);
  renderRuns(s.runs || [], inj, s.control && s.control.enabled);
  drawHeading($("plot-heading"), s.history || [], s.progress);
  drawRates($("plot-rates"), s.rates);
}

function renderProgress(p) {
  if (!p) {
    $("bar-fill").style.width = "0%";
    text("progress-text", "no run");
    text("progress-detail", ""); text("eta", ""); text("eta-basis", "");
    return;
  }
  $("bar-fill").style.width = `${Math.min(100, p.percent)}%`;
  text("progress-text", `${p.percent} %`);
  text("progress-detail", `lap ${p.laps_done} of at most ${p.laps_max}, ${p.dwells} of ${p.dwells_max} dwells; ${p.method}; ${p.source}`);
  const target = p.target_sigma_deg === null ? "" : ` to ${p.target_sigma_deg} deg`;
  text("eta", p.remaining_s === null ? "time to target: unknown" : `time${target}: about ${duration(p.remaining_s)} more (${duration(p.elapsed_s)} so far)`);
  text("eta-basis", p.basis ? `from ${p.basis}` : "");
}

function renderEstimate(e) {
  const q = $("quality");
  const ul = $("reasons");
  ul.replaceChildren();
  if (!e) { text("heading", "-"); text("heading-of", ""); q.textContent = "no estimate yet"; q.className = "verdict"; return; }
  text("heading", e.heading_deg === null ? "no heading" : `${num(e.heading_deg, 2)} ± ${num(e.sigma_deg, 2)} deg`);
  text("heading-of", `of ${e.of}; turntable x axis at the lap start, clockwise from true north`);
  q.textContent = !e.quality || e.quality === "none" ? "no verdict" : e.quality;
  q.className = `verdict ${e.quality}`;
  for (const r of e.reasons || []) { const li = document.createElement("li"); li.textContent = r; ul.appendChild(li); }
}

function renderControl(s) {
  const enabled = s.control && s.control.enabled;
  $("control-off").classList.toggle("hidden", !!enabled);
  $("control").classList.toggle("hidden", !enabled);
  const hint = $("start-hint");
  hint.textContent = s.start_refusal ? `A start now would be refused: ${s.start_refusal}` : "";
  $("cancel").disabled = !s.running;
  // an answer stays only while the state it was given in lasts (a refusal must not outlive the run it names)
  if (reply && reply.refused && reply.state !== s.state) { reply = null; const r = $("reply"); r.className = "reply"; r.textContent = ""; }
}

const RUN_COLUMNS = ["run", "state", "heading", "sigma", "verdict", "autopilot", "why it ended", "download"];
const FINISHED = ["done", "failed", "abandoned"];

function renderRuns(runs, inj, control) {
  const body = $("runs").querySelector("tbody");
  body.replaceChildren();
  if (!runs.length) {
    const tr = document.createElement("tr"); const td = document.createElement("td");
    td.colSpan = RUN_COLUMNS.length; td.textContent = "no runs recorded yet"; td.className = "muted"; tr.appendChild(td); body.appendChild(tr);
    return;
  }
  for (const r of runs) {
    const tr = document.createElement("tr");
    const cells = [r.name, r.state, r.heading_deg === undefined || r.heading_deg === null ? "-" : `${num(r.heading_deg, 2)} deg`,
      r.sigma_deg === undefined || r.sigma_deg === null ? "-" : `${num(r.sigma_deg, 2)} deg`, r.quality || "-",
      r.accepted === undefined ? "-" : tookIt(r.name === inj.run && inj.confirming, r.accepted, r.heading_deg), r.outcome || r.reason || ""];
    cells.forEach((c, i) => { const td = document.createElement("td"); td.textContent = c; td.dataset.label = RUN_COLUMNS[i]; tr.appendChild(td); });
    const td = document.createElement("td"); td.dataset.label = RUN_COLUMNS[7];
    if (control && FINISHED.includes(r.state)) {
      const a = document.createElement("a"); a.href = `api/runs/${encodeURIComponent(r.name)}/archive`; a.textContent = "tar.gz";
      a.className = "download"; a.dataset.run = r.name;
      a.addEventListener("click", (ev) => { ev.preventDefault(); download(r.name, a.href); });
      td.appendChild(a);
    } else td.textContent = "-";
    tr.appendChild(td);
    body.appendChild(tr);
  }
}

// ---- plots -------------------------------------------------------------------------------------
function setup(canvas) {
  const ratio = window.devicePixelRatio || 1;
  const w = canvas.clientWidth || canvas.width, h = Math.round(w * 300 / 560);
  if (canvas.width !== Math.round(w * ratio)) { canvas.width = Math.round(w * ratio); canvas.height = Math.round(h * ratio); }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = "11px system-ui, sans-serif";
  return { ctx, w, h };
}

function ticks(lo, hi, n) {
  const span = hi - lo || 1, raw = span / n, mag = Math.pow(10, Math.floor(Math.log10(raw)));
  const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => span / s <= n) || 10 * mag;
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) out.push(Number(v.toPrecision(12)));
  return out;
}

function logTicks(lo, hi) {
  // decade values 1-2-5 (or 1..9 when few) between 10^lo and 10^hi, as their logarithms
  for (const steps of [[1, 2, 5], [1, 1.5, 2, 3, 5, 7]]) {
    const out = [];
    for (let k = Math.floor(lo) - 1; k <= Math.ceil(hi); k++) {
      for (const m of steps) { const v = Math.log10(m) + k; if (v >= lo && v <= hi) out.push(v); }
    }
    if (out.length >= 3) return out;
  }
  return ticks(lo, hi, 4);
}

function frame(ctx, box, xr, yr, xlabel, ylabel, yfmt, xticks, yticks) {
  const X = (v) => box.x + (v - xr[0]) / (xr[1] - xr[0]) * box.w;
  const Y = (v) => box.y + box.h - (v - yr[0]) / (yr[1] - yr[0]) * box.h;
  ctx.strokeStyle = COLORS.grid; ctx.fillStyle = COLORS.axis; ctx.lineWidth = 1;
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (const t of yticks || ticks(yr[0], yr[1], 5)) {
    ctx.beginPath(); ctx.moveTo(box.x, Y(t)); ctx.lineTo(box.x + box.w, Y(t)); ctx.stroke();
    ctx.fillText(yfmt(t), box.x - 4, Y(t));
  }
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (const t of xticks || ticks(xr[0], xr[1], 6)) {
    ctx.beginPath(); ctx.moveTo(X(t), box.y); ctx.lineTo(X(t), box.y + box.h); ctx.stroke();
    ctx.fillText(String(t), X(t), box.y + box.h + 3);
  }
  ctx.fillText(xlabel, box.x + box.w / 2, box.y + box.h + 16);
  ctx.save(); ctx.translate(12, box.y + box.h / 2); ctx.rotate(-Math.PI / 2); ctx.textBaseline = "middle"; ctx.fillText(ylabel, 0, 0); ctx.restore();
  return { X, Y };
}

function message(ctx, w, h, msg) {
  ctx.fillStyle = COLORS.axis; ctx.textAlign = "center"; ctx.textBaseline = "middle"; ctx.fillText(msg, w / 2, h / 2);
}

function unwrap(values) {
  const out = []; let prev = null;
  for (const v of values) {
    if (v === null) { out.push(null); continue; }
    let u = v;
    if (prev !== null) { while (u - prev > 180) u -= 360; while (u - prev < -180) u += 360; }
    out.push(u); prev = u;
  }
  return out;
}

function drawHeading(canvas, history, progress) {
  const { ctx, w, h } = setup(canvas);
  const pts = history.filter((p) => p.heading_deg !== null && p.sigma_deg !== null);
  if (!pts.length) { text("heading-note", ""); message(ctx, w, h, history.length ? "no usable estimate yet" : "the estimate appears after the first lap"); return; }
  const laps = pts.map((p) => p.lap), hd = unwrap(pts.map((p) => p.heading_deg)), sg = pts.map((p) => p.sigma_deg);
  const xr = [Math.min(0, ...laps), Math.max(...laps) + 1];
  // top: heading with its 1-sigma band
  const top = { x: 56, y: 8, w: w - 70, h: h * 0.5 - 26 };
  const final = hd[hd.length - 1], sFinal = sg[sg.length - 1];
  let half = Math.max(3 * sFinal, 0.5);
  for (let i = 0; i < hd.length; i++) half = Math.max(half, Math.min(Math.abs(hd[i] - final) + sg[i], 20));
  const yr = [final - half * 1.1, final + half * 1.1];
  const f = frame(ctx, top, xr, yr, "", "heading (deg)", (v) => (((v % 360) + 360) % 360).toFixed(1));
  ctx.save(); ctx.beginPath(); ctx.rect(top.x, top.y, top.w, top.h); ctx.clip();
  ctx.fillStyle = COLORS.band; ctx.beginPath();
  hd.forEach((v, i) => { const x = f.X(laps[i]), y = f.Y(v + sg[i]); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); });
  for (let i = hd.length - 1; i >= 0; i--) ctx.lineTo(f.X(laps[i]), f.Y(hd[i] - sg[i]));
  ctx.closePath(); ctx.fill();
  ctx.strokeStyle = COLORS.x; ctx.lineWidth = 2; ctx.beginPath();
  hd.forEach((v, i) => { const x = f.X(laps[i]), y = f.Y(v); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); }); ctx.stroke();
  ctx.fillStyle = COLORS.x; hd.forEach((v, i) => { ctx.beginPath(); ctx.arc(f.X(laps[i]), f.Y(v), 3, 0, 2 * Math.PI); ctx.fill(); });
  ctx.restore();
  // bottom: sigma on a log scale with the target
  const bot = { x: 56, y: h * 0.5 + 4, w: w - 70, h: h * 0.5 - 36 };
  const target = progress && progress.target_sigma_deg;
  const all = sg.concat(target ? [target] : []);
  const lo = Math.log10(Math.min(...all) * 0.7), hi = Math.log10(Math.max(...all) * 1.4);
  const g = frame(ctx, bot, xr, [lo, hi], "laps done", "sigma (deg)", (v) => Number(Math.pow(10, v).toPrecision(2)).toString(), null, logTicks(lo, hi));
  if (target) {
    ctx.strokeStyle = COLORS.target; ctx.setLineDash([6, 4]); ctx.beginPath();
    ctx.moveTo(bot.x, g.Y(Math.log10(target))); ctx.lineTo(bot.x + bot.w, g.Y(Math.log10(target))); ctx.stroke(); ctx.setLineDash([]);
  }
  text("heading-note", target ? `dashed green line: the target sigma, ${target} deg` : "");
  ctx.strokeStyle = COLORS.y; ctx.lineWidth = 2; ctx.beginPath();
  sg.forEach((v, i) => { const x = g.X(laps[i]), y = g.Y(Math.log10(v)); i ? ctx.lineTo(x, y) : ctx.moveTo(x, y); }); ctx.stroke();
  ctx.fillStyle = COLORS.y; sg.forEach((v, i) => { ctx.beginPath(); ctx.arc(g.X(laps[i]), g.Y(Math.log10(v)), 3, 0, 2 * Math.PI); ctx.fill(); });
}

function drawRates(canvas, r) {
  const { ctx, w, h } = setup(canvas);
  if (!r || (!r.mean.length && !r.current_lap.length)) { message(ctx, w, h, "the rates appear after the first dwells of a run"); text("rates-note", ""); return; }
  const k = 1000; // deg/s -> mdeg/s
  const vals = [];
  for (const p of r.mean.concat(r.current_lap)) vals.push(p[1] * k, p[2] * k);
  const A = r.amplitude_dps === null ? null : r.amplitude_dps * k;
  if (A !== null) vals.push(A, -A);
  const m = Math.max(...vals.map(Math.abs)) * 1.15 || 1;
  const box = { x: 56, y: 8, w: w - 70, h: h - 44 };
  const f = frame(ctx, box, [0, 360], [-m, m], "yaw from the lap start (deg)", "rate (mdeg/s)", (v) => v.toFixed(1), [0, 45, 90, 135, 180, 225, 270, 315, 360]);
  if (A !== null && r.heading_deg !== null) {
    const H = r.heading_deg * Math.PI / 180;
    for (const [axis, fn] of [["x", (a) => A * Math.cos(H + a)], ["y", (a) => -A * Math.sin(H + a)]]) {
      ctx.strokeStyle = COLORS[axis]; ctx.lineWidth = 1.5; ctx.beginPath();
      for (let d = 0; d <= 360; d += 3) { const x = f.X(d), y = f.Y(fn(d * Math.PI / 180)); d ? ctx.lineTo(x, y) : ctx.moveTo(x, y); }
      ctx.stroke();
    }
  }
  for (const [axis, i] of [["x", 1], ["y", 2]]) {
    ctx.fillStyle = COLORS[axis];
    for (const p of r.mean) { ctx.beginPath(); ctx.arc(f.X(p[0]), f.Y(p[i] * k), 4, 0, 2 * Math.PI); ctx.fill(); }
    ctx.strokeStyle = COLORS[axis]; ctx.lineWidth = 1;
    for (const p of r.current_lap) { ctx.beginPath(); ctx.arc(f.X(p[0]), f.Y(p[i] * k), 4, 0, 2 * Math.PI); ctx.stroke(); }
  }
  text("rates-note", `${plural(r.laps_averaged, "completed lap", "completed laps")}; lines: ${r.model}` + (r.heading_deg === null ? " (no heading yet: no fit drawn)" : `, H = ${num(r.heading_deg, 2)} deg`));
}

// ---- control -----------------------------------------------------------------------------------
async function send(path, body) {
  const out = $("reply");
  const token = $("token").value.trim();
  reply = null;
  out.className = "reply"; out.textContent = "sending...";
  try {
    const r = await fetch(path, { method: "POST", headers: { "Content-Type": "application/json", "Authorization": `Bearer ${token}` },
      body: JSON.stringify(body), credentials: "omit", cache: "no-store" });
    const j = await r.json();
    const verb = path.replace("api/", "");
    // the service's reasons may end with "; start refused" themselves: say it once
    const reason = String(j.reason || "").replace(new RegExp(`;\\s*${verb} refused$`), "");
    out.className = j.taken ? "reply ok" : "reply bad";
    out.textContent = j.taken ? `${verb}: taken (${j.result})` : `${verb} refused: ${reason}`;
  } catch (err) {
    out.className = "reply bad"; out.textContent = `no answer from the service (${err})`;
  }
  reply = { state: last ? last.state : null, refused: out.className !== "reply ok" };
}

async function download(name, href) {
  const out = $("reply");
  out.className = "reply"; out.textContent = `downloading ${name}...`;
  try {
    const r = await fetch(href, { headers: { "Authorization": `Bearer ${$("token").value.trim()}` }, credentials: "omit", cache: "no-store" });
    if (!r.ok) { const j = await r.json().catch(() => ({})); throw new Error(j.reason || `HTTP ${r.status}`); }
    const url = URL.createObjectURL(await r.blob());
    const a = document.createElement("a"); a.href = url; a.download = `${name}.tar.gz`; document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 60000);
    out.className = "reply ok"; out.textContent = `${name}.tar.gz downloaded`;
  } catch (err) {
    out.className = "reply bad"; out.textContent = `download of ${name} refused: ${err.message || err}`;
  }
}

function startBody() {
  const n = (id) => Number($(id).value || 0);
  return { laps: n("laps"), target_sigma_deg: n("target"), method: $("method").value, time_limit_s: n("limit") };
}

// ---- the event stream --------------------------------------------------------------------------
function streamToken() {
  const t = $("token").value.trim();
  return t && t !== link.tokenRefused ? t : "";
}

async function connect() {
  const gen = ++link.gen;
  const ctl = new AbortController();
  link.ctl = ctl; link.retryAt = null;
  const token = streamToken();
  const headers = { "Accept": "text/event-stream" };
  if (token) headers.Authorization = `Bearer ${token}`;
  let r;
  try {
    r = await fetch("api/events", { headers, credentials: "omit", cache: "no-store", signal: ctl.signal });
  } catch (err) {
    return lost(gen, "no answer");
  }
  if (!r.ok) {
    const why = (await r.text().catch(() => "")).trim().slice(0, 200);
    if (r.status === 401) link.tokenRefused = token;   // the stream is retried without it (said on the page)
    if (r.status === 503) $("control").classList.remove("hidden");   // the token field: a reserved stream
    return lost(gen, `HTTP ${r.status}${why ? `: ${why}` : ""}`, true);
  }
  link.up = true; link.why = ""; link.retryMs = RETRY_MIN_MS; link.lastByteMs = Date.now();
  link.withToken = !!token;
  showLink();
  const reader = r.body.getReader();
  const decoder = new TextDecoder();
  let buf = "";
  try {
    for (;;) {
      const { value, done } = await reader.read();
      if (done) break;
      link.lastByteMs = Date.now();
      buf += decoder.decode(value, { stream: true });
      let i;
      while ((i = buf.indexOf("\n\n")) >= 0) {
        const event = buf.slice(0, i); buf = buf.slice(i + 2);
        for (const line of event.split("\n")) {
          if (line.startsWith("data: ")) { lastUpdateMs = Date.now(); render(JSON.parse(line.slice(6))); showLink(); }
        }
      }
    }
  } catch (err) {
    return lost(gen, ctl.signal.aborted ? link.abortWhy || "the stream went silent" : "the stream broke");
  }
  lost(gen, "the service closed the stream");
}

function lost(gen, why, refused = false) {
  if (gen !== link.gen) return;   // an older stream (replaced on purpose): nothing to do
  link.up = false; link.why = why; link.refused = refused;
  const wait = link.retryMs;
  link.retryMs = Math.min(RETRY_MAX_MS, link.retryMs * 2);
  link.retryAt = Date.now() + wait;
  setTimeout(() => { if (gen === link.gen) connect(); }, wait);
  showLink();
}

function reconnect(why) {
  link.abortWhy = why;
  if (link.ctl) link.ctl.abort();
  link.up = false;
  link.retryMs = RETRY_MIN_MS;
  connect();
}

function showLink() {
  const now = Date.now();
  if (link.up && now - link.lastByteMs > SILENT_AFTER_MS) { link.abortWhy = "the stream went silent"; link.ctl.abort(); }
  const stale = !link.up || lastUpdateMs === null || now - lastUpdateMs > STALE_AFTER_MS;
  document.body.classList.toggle("stale", stale);
  const pill = $("live");
  const retry = link.retryAt === null ? "" : ` in ${Math.max(0, Math.ceil((link.retryAt - now) / 1000))} s`;
  pill.textContent = link.up ? (stale ? "no news" : "live") : `reconnecting${retry}`;
  pill.className = link.up && !stale ? "pill on" : "pill off";
  text("updated", lastUpdateMs === null ? "no update yet" : `last update ${clock(lastUpdateMs)}`);
  const banner = $("banner");
  banner.classList.toggle("hidden", !stale);
  if (!stale) return;
  const since = lastUpdateMs === null ? "" : `; the autopilot's yaw may be unaided since ${clock(lastUpdateMs)}`;
  const what = link.up ? `the service sent no news for ${Math.round((now - lastUpdateMs) / 1000)} s`
    : link.refused ? "the page gets no updates" : "service not answering";
  const how = link.up ? "" : ` (${link.why}); reconnecting${retry}`;
  const tokenNote = link.tokenRefused ? "; the event stream refused the token, so the page follows without it" : "";
  const figures = lastUpdateMs === null ? " No update received yet." : " The figures below are from the last update.";
  text("banner-text", `${what}${since}${how}${tokenNote}.${figures}`);
}

if (typeof window !== "undefined") window.addEventListener("DOMContentLoaded", () => {
  $("start").addEventListener("click", () => send("api/start", startBody()));
  $("cancel").addEventListener("click", () => send("api/cancel", {}));
  // a token typed in: follow with it (a reserved stream, never refused for want of a slot)
  $("token").addEventListener("change", () => { if (streamToken() && !(link.up && link.withToken)) reconnect("the token was given"); });
  window.addEventListener("resize", () => { if (last) render(last); });
  setInterval(showLink, 500);
  connect();
});
// node (tests/service/web/test_web_page_text.py) reads the page's pure text functions from here
if (typeof module !== "undefined") module.exports = { injectedText, tookIt, duration };
