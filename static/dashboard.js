// The training dashboard: live counter, last rep, angle plot, source picker, history.
"use strict";

const $ = (id) => document.getElementById(id);
// Only a changed text is written: each write has the page laid out again.
function setText(id, text) { const el = $(id); if (el.textContent !== text) el.textContent = text; }
const WINDOW = 450; // frames on the plot (15 s at 30 fps)
const trace = { live: [], ghost: [], marks: [], name: "", index: null }; // index: last frame plotted
let exercises = [], currentSession = null, selectedSession = null, latencies = [];
let followLive = true; // the reps panel shows the live session until an older one is clicked
let shownSource = null; // the running source the picker was last filled with (JSON), once ready
let plotDrawn = null; // the canvas size the plot was last drawn at; null: its data changed since

// A live rep that needed correction only where the camera saw nothing (app/worker.py,
// RepResult.judged_without) has a score but no verdict: shown as not judged.
function judged(rep) { return rep.judged !== false; }

function verdictText(rep) {
  if (rep.exercise === "unknown") return "not recognised";
  if (!judged(rep)) return "not judged";
  return rep.standard ? "good form" : "needs correction";
}

function showRep(rep) {
  $("count").textContent = rep.count;
  $("exercise").textContent = prettyName(rep.exercise);
  $("exercise").classList.remove("waiting");
  const score = $("score");
  score.innerHTML = judged(rep) ? `${Math.round(rep.score)}<small>/100</small>` : "–<small></small>";
  score.style.color = judged(rep) ? scoreColour(rep.score, rep.standard) : "var(--muted)";
  const verdict = $("verdict");
  verdict.textContent = verdictText(rep);
  verdict.className = `badge ${!judged(rep) ? "" : rep.standard ? "good" : "fix"}`;
  const cues = rep.cues.length ? rep.cues : ["Good rep — keep it up."];
  $("cues").innerHTML = "";
  cues.slice(0, 3).forEach((cue) => {
    const li = document.createElement("li");
    li.textContent = cue;
    if (!rep.cues.length) li.className = "none";
    else if (rep.standard) li.className = "ok"; // advice on a good rep, not a warning
    $("cues").appendChild(li);
  });
  if (rep.exercise === "unknown") $("cues").appendChild(enrolHint());
  if (rep.unseen && rep.unseen.length) $("cues").appendChild(unseenNote(rep));
  $("tempo").textContent = `${rep.tempo_s.toFixed(1)} s`;
  $("rom").textContent = romText(rep.rom_deg || {}, trace.name);
}

// Parts the camera did not see during the rep (app/worker.py, pipeline/framing.py): the
// rep was judged without them, and its cues say nothing about them; or, when all its
// faults were there, it was not judged.
function unseenNote(rep) {
  const li = document.createElement("li");
  li.className = "hint";
  li.textContent = `${judged(rep) ? "Judged without" : "Not judged: the camera did not see"} your ${rep.unseen.join(", ")}${judged(rep) ? ": out of the camera's view or hidden" : ""}`;
  return li;
}

// A movement no template is like: the way to teach it (the default templates are the
// simulator's forms of eight moves; a camera user's own squat may be none of them).
function enrolHint() {
  const li = document.createElement("li");
  li.className = "hint";
  const link = document.createElement("a");
  link.href = "/coach";
  link.textContent = "record it as a template on the Coach page";
  li.append("New move? ", link, ".");
  return li;
}

// The rep's range of motion for the joint the plot shows, when it is among the rep's most
// moved joints (a squat moves both hips alike: which one leads the list is noise, and the
// plot's "right hip" beside the range's "left hip" reads as a contradiction); else the
// joint that moved most.
function romText(romDeg, plotted) {
  const entries = Object.entries(romDeg);
  const rom = entries.find(([joint]) => joint === plotted.replace(" ", "_")) || entries[0];
  return rom ? `${prettyName(rom[0])} ${Math.round(rom[1])}°` : "–";
}

// The camera's picture (sources with colour images send one with a frame up to 10 times a
// second): shown in the avatar's corner unless hidden, gone when pictures stop coming.
const CAMERA_KEY = "kinefit-camera";
let lastPicture = 0;

function showPicture(frame) {
  if (frame.img) {
    lastPicture = Date.now();
    if (localStorage.getItem(CAMERA_KEY) !== "hidden") $("camera").src = `data:image/jpeg;base64,${frame.img}`;
  }
  const coming = Date.now() - lastPicture < 2000;
  $("camera-toggle").classList.toggle("hidden", !coming);
  $("camera").classList.toggle("hidden", !coming || localStorage.getItem(CAMERA_KEY) === "hidden");
}

function setUpCamera() {
  const show = () => { $("camera-toggle").textContent = localStorage.getItem(CAMERA_KEY) === "hidden" ? "show camera" : "hide camera"; };
  $("camera-toggle").onclick = () => {
    localStorage.setItem(CAMERA_KEY, localStorage.getItem(CAMERA_KEY) === "hidden" ? "shown" : "hidden");
    show();
    showPicture({});
  };
  show();
}

// One plot sample per source frame. Frames this page never got (skipped by the server while
// the tab was busy, dropped by a worker that fell behind) are gaps in the line, a few drawn
// across: glued together, one rep's rise ran into the next one's hold and looked like a dip.
const BRIDGE_FRAMES = 5;
function between(a, b, share) { return a == null || b == null ? null : a + (b - a) * share; }

function plotSample(live, ghost) {
  plotDrawn = null;
  trace.live.push(live); trace.ghost.push(ghost);
  if (trace.live.length > WINDOW) {
    trace.live.shift(); trace.ghost.shift();
    trace.marks = trace.marks.map((m) => ({ ...m, at: m.at - 1 })).filter((m) => m.at >= 0);
  }
}

function onFrame(frame) {
  showPicture(frame);
  latencies.push(Date.now() / 1000 - frame.t);
  if (latencies.length > 60) latencies.shift();
  const missed = trace.index == null ? 0 : Math.min(WINDOW, Math.max(0, frame.i - trace.index - 1));
  trace.index = frame.i;
  const [live, ghost] = frame.a, bridge = missed <= BRIDGE_FRAMES;
  const lastLive = trace.live.at(-1), lastGhost = trace.ghost.at(-1);
  for (let k = 1; k <= missed; k++) {
    const share = k / (missed + 1);
    plotSample(bridge ? between(lastLive, live, share) : null, bridge ? between(lastGhost, ghost, share) : null);
  }
  plotSample(live, ghost);
  if (frame.an) trace.name = frame.an;
  if ($("count").textContent !== String(frame.n)) { $("count").textContent = frame.n; showSet(); }
  setText("phase", frame.ex ? `${prettyName(frame.ex)} · phase ${Math.round((frame.ph || 0) * 100)}%` : "");
}

let templateProblems = [];
let enrollingDefaults = false; // a first start's templates, enrolled in the background
// A pitched RGB-D camera: the worker levels the skeleton by the floor its depth image shows
// (the coach measures a lean against the floor's up); the source pill says so on hover.
function cameraTilt(status) {
  const pitch = status.camera_pitch_deg ?? 0, roll = status.camera_roll_deg ?? 0;
  const how = [];
  if (Math.abs(pitch) >= 1) how.push(`pitched ${Math.round(Math.abs(pitch))}° ${pitch > 0 ? "down" : "up"}`);
  if (Math.abs(roll) >= 1) how.push(`tilted ${Math.round(Math.abs(roll))}° to one side`);
  if (!how.length) return status.camera_pitch_deg == null ? "" : "The camera is level (its depth image shows the floor).";
  return `The camera is ${how.join(" and ")}: the skeleton is levelled by the floor its depth image shows.`;
}

function showBanner(status) {
  const lines = [];
  if (["error", "restarting"].includes(status.state) && status.error) lines.push(status.error);
  if (status.state === "stalled") lines.push(`No frame from ${status.label || "the source"} for ${Math.round(status.stalled_s || 0)} s; waiting for it (it is reopened after 15 s).`);
  if (status.state === "offline") lines.push("The server does not answer; the page reconnects by itself.");
  if (templateProblems.length) lines.push(`${templateProblems.length} template file(s) skipped: ${templateProblems[0]}`);
  if (enrollingDefaults) lines.push("First start: enrolling the simulator's exercises as templates (10-20 s); reps are counted and scored once they are in.");
  else if (status.state === "running" && status.templates === "updating") lines.push("The templates changed: the coach is taking them in (seconds; longer on a busy computer); until then reps are judged against them as they were.");
  $("banner").textContent = lines.join(" — ");
  $("banner").className = `banner ${lines.length ? "" : "hidden"} ${["error", "restarting", "offline"].includes(status.state) ? "err" : ""}`;
}

// Where the person stands (pipeline/framing.py): "Step back: your hands leave the top of
// the view", large over the avatar, and spoken once when it first appears if cues are on.
let lastAdvice = null;
function showFraming(framing) {
  const advice = framing ? framing.advice : null;
  $("framing").textContent = advice || "";
  $("framing").classList.toggle("hidden", !advice);
  const newKind = advice && advice.split(":")[0] !== (lastAdvice || "").split(":")[0];
  if (newKind) say(`${advice}.`, { interrupt: false }); // after the rep being said, not over it
  lastAdvice = advice;
}

// A camera faster than this computer: the worker takes only some of its frames (the rest
// are "missed"). The coach still times reps by the camera's clock, but the user should know.
function showFps(status) {
  const pill = $("fps");
  const behind = status.missed > 0 && status.source_fps > 0 && status.fps < 0.9 * status.source_fps;
  pill.textContent = behind ? `${status.fps} of ${status.source_fps} fps` : `${status.fps} fps`;
  pill.title = behind
    ? `This computer keeps up with ${status.fps} of the camera's ${status.source_fps} frames a second; the rest are skipped, and reps are still timed by the camera's clock.`
    : "";
  pill.classList.toggle("warn", behind);
}

let lastStatus = { state: "starting" };
function onStatus(status) {
  lastStatus = status;
  const [text, colour] = describeState(status);
  $("state").textContent = text;
  $("state").className = `pill ${colour}`;
  if (status.label) $("source-label").textContent = status.label;
  $("source-label").title = cameraTilt(status);
  if (status.fps != null && status.state === "running") showFps(status);
  showBanner(status);
  showFraming(status.state === "running" ? status.framing : null);
  const running = status.source ? JSON.stringify(status.source) : null;
  if (shownSource != null && running != null && running !== shownSource) {
    shownSource = running; // another page, a restart or this one switched: show what runs
    showSource(status.source);
  }
  if (status.state !== "running") { // no frames: no phase, no frame rate, no delay
    $("phase").textContent = "";
    $("fps").textContent = "– fps"; $("fps").classList.remove("warn"); $("fps").title = "";
    latencies = []; $("latency").textContent = "– ms";
  }
  if (status.session != null) enterSession(status.session);
}

// A switch (here, elsewhere) or a restart: a new session, whichever tells first — the
// switch's answer or the next status. The old source's count and rep are not this one's.
function enterSession(session) {
  if (session === currentSession) return;
  if (currentSession != null) clearLastRep();
  currentSession = session;
  if (followLive) { selectedSession = currentSession; loadReps(currentSession); }
  loadSessions();
}

async function pollHealth() {
  try {
    const health = await api("/api/health");
    templateProblems = health.template_problems || [];
    enrollingDefaults = Boolean(health.enrolling_defaults);
    if (lastStatus.state === "offline") onStatus(await api("/api/status"));
    else showBanner(lastStatus);
  } catch (_) { onStatus({ ...lastStatus, state: "offline" }); }
}

// Every 5 s; every second while the defaults are enrolled, so their note goes when they do.
async function watchHealth() {
  await pollHealth();
  setTimeout(watchHealth, enrollingDefaults ? 1000 : 5000);
}

// Spoken cues: a person mid-squat three metres from the screen cannot read it. Off until
// asked (browsers speak only after a click), remembered; only reps done while the page is
// open are spoken, not the last one the server repeats on connect.
const SPEAK_KEY = "kinefit-speak";

function speechText(rep) {
  if (rep.exercise === "unknown") return `Rep ${rep.count}: not recognised.`;
  if (!judged(rep)) return `Rep ${rep.count}: not judged. ${rep.cues[0]}.`;
  const cue = rep.cues.length ? rep.cues[0] : "good rep";
  return `Rep ${rep.count}, ${Math.round(rep.score)}. ${cue}.`;
}

function speak(rep) {
  if (rep.earlier || localStorage.getItem(SPEAK_KEY) !== "on") return;
  if (navigator.userActivation && !navigator.userActivation.hasBeenActive) {
    $("spoken").textContent = "click the page once: browsers speak only after a click";
    return; // remembered "on" after a reload, but nothing clicked yet
  }
  say(speechText(rep));
}

// A cue's words as a voice should read them: "35-45°" is "35 to 45 degrees", not minus.
function spokenForm(text) {
  return text.replace(/(\d+)-(\d+)°/g, "$1 to $2°").replaceAll("°", " degrees");
}

// A rep interrupts what is still being said (the newest rep, not a queue of old ones);
// where-to-stand advice waits its turn, so it does not cut off the rep it came with.
function say(text, { interrupt = true } = {}) {
  if (localStorage.getItem(SPEAK_KEY) !== "on") return;
  if (navigator.userActivation && !navigator.userActivation.hasBeenActive) return;
  const spoken = spokenForm(text);
  $("spoken").textContent = `said: “${spoken}”`;
  if (interrupt) window.speechSynthesis.cancel();
  window.speechSynthesis.speak(new SpeechSynthesisUtterance(spoken));
}

function setUpSpeech() {
  const button = $("speak");
  if (!("speechSynthesis" in window)) {
    button.disabled = true;
    button.title = "this browser cannot speak";
    return;
  }
  const show = () => {
    const on = localStorage.getItem(SPEAK_KEY) === "on";
    button.setAttribute("aria-pressed", String(on));
    button.textContent = on ? "Speak cues: on" : "Speak cues: off";
    if (!on) $("spoken").textContent = "";
  };
  button.onclick = () => {
    localStorage.setItem(SPEAK_KEY, localStorage.getItem(SPEAK_KEY) === "on" ? "off" : "on");
    show();
  };
  show();
}

// Sets: reps per set, remembered with the session and count it was set at; empty for none.
// Sets count from the next rep after the target is set (or from a new session's start): set
// n holds reps (n−1)·size+1 … n·size of those, so it rolls over by itself — nobody walks to
// the screen between sets — and reads the same after a reload.
const SET_KEY = "kinefit-sets"; // {size, session, base}
let restSince = null; // when the rep that finished a set came, for the rest clock

function setPlan() {
  try { return JSON.parse(localStorage.getItem(SET_KEY)) || {}; } catch (_) { return {}; }
}

function setSize() {
  const size = Math.round(Number(setPlan().size || 0));
  return size >= 1 && size <= 100 ? size : 0;
}

function setBase(session = currentSession) {
  const plan = setPlan();
  return plan.session === session ? Number(plan.base) || 0 : 0;
}

function setProgress(count, size) {
  if (!size) return null;
  const number = Math.max(1, Math.ceil(count / size));
  const done = Math.max(0, count - (number - 1) * size);
  return { number, done, finished: count > 0 && done === size };
}

function clock(seconds) {
  const s = Math.max(0, Math.floor(seconds));
  return `${Math.floor(s / 60)}:${String(s % 60).padStart(2, "0")}`;
}

function showSet() {
  const count = (Number($("count").textContent) || 0) - setBase(), size = setSize();
  const set = setProgress(count, size), label = $("set-progress"), bar = $("set-bar");
  bar.classList.toggle("hidden", !set);
  if (!set) { label.textContent = ""; return; }
  const rest = set.finished && restSince != null ? ` — rest ${clock((Date.now() - restSince) / 1000)}` : "";
  label.textContent = set.finished ? `set ${set.number} done${rest}` : `set ${set.number} · ${set.done} of ${size}`;
  label.classList.toggle("done", set.finished);
  bar.firstElementChild.style.width = `${(100 * set.done) / size}%`;
}

// After the rep's own words: "Set 2 done. Rest." when a new rep finishes a set (a rep like
// no exercise is not counted, so it finishes nothing).
function onSetRep(rep) {
  if (rep.exercise === "unknown") return;
  const set = setProgress(rep.count - setBase(rep.session), setSize());
  restSince = set && set.finished && !rep.earlier ? Date.now() : null;
  if (restSince != null) say(`Set ${set.number} done. Rest.`, { interrupt: false });
  showSet();
}

function setUpSets() {
  const input = $("set-size");
  input.value = setSize() || "";
  input.onchange = () => {
    const size = Number(input.value);
    if (input.value === "") localStorage.removeItem(SET_KEY);
    else if (Number.isInteger(size) && size >= 1 && size <= 100) {
      const base = Number($("count").textContent) || 0;
      localStorage.setItem(SET_KEY, JSON.stringify({ size, session: currentSession, base }));
    } else { input.value = setSize() || ""; return; } // 2.5 or 500 is no target: the last stays
    restSince = null;
    showSet();
  };
  setInterval(showSet, 1000); // the rest clock
  showSet();
}

// A dashed line at the frame the rep ended (it is cut a little later, once the movement has
// come to rest), or where the trace was when it came; not for the rep the server repeats on
// connect, which ended before this page's trace began.
function markRep(rep) {
  if (rep.earlier) return;
  if (rep.withdraws) trace.marks.pop(); // the rep shown last was this one's set-up
  const ago = rep.end_index == null || trace.index == null ? 0 : Math.max(0, trace.index - rep.end_index);
  const at = trace.live.length - 1 - ago;
  const text = judged(rep) ? `${Math.round(rep.score)}` : "–";
  plotDrawn = null;
  if (at >= 0) trace.marks.push({ at, text, colour: judged(rep) ? scoreColour(rep.score, rep.standard) : "var(--muted)" });
}

function onRep(rep) {
  showRep(rep);
  speak(rep);
  onSetRep(rep);
  markRep(rep);
  if (followLive) selectedSession = rep.session;
  if (selectedSession === rep.session) loadReps(rep.session);
  loadSessions();
}

// Drawn only when a sample or a mark came or the canvas changed size, and texts written only
// when they change: redrawn on every animation frame (60 a second, samples come at 30 or
// none), the page kept a core busy where the browser draws in software (measured with the
// avatar's frame refused: 0.97 of a core, 68 layouts a second).
function render() {
  const canvas = $("plot"), size = `${canvas.clientWidth}x${canvas.clientHeight}`;
  if (plotDrawn !== size) {
    drawPlot(canvas, [
      { values: trace.ghost, colour: "#94a3b8", width: 2, dash: [6, 4] },
      { values: trace.live, colour: "#7dd3fc", width: 3 },
    ], { markers: trace.marks });
    plotDrawn = size;
  }
  setText("plot-title", trace.name ? `Main joint angle — ${trace.name}` : "Main joint angle");
  if (latencies.length) {
    const sorted = [...latencies].sort((a, b) => a - b);
    setText("latency", `${Math.max(0, Math.round(sorted[Math.floor(sorted.length / 2)] * 1000))} ms`);
  }
  requestAnimationFrame(render);
}

async function loadSessions() {
  const sessions = await api("/api/sessions?limit=30");
  const body = $("sessions").querySelector("tbody");
  body.innerHTML = "";
  for (const s of sessions) {
    const tr = document.createElement("tr");
    tr.className = `clickable ${s.id === selectedSession ? "selected" : ""}`;
    // the source's label holds a file name, which may hold markup: text only, never HTML
    tr.append(cell(s.id), cell(dateOf(s.started_at)), cell(s.source.label || s.source.kind),
      cell(s.n_reps), cell(s.mean_score ?? "–"));
    const links = document.createElement("td");
    links.innerHTML = `<a href="/api/sessions/${Number(s.id)}/export?format=csv">CSV</a> · ` +
      `<a href="/api/sessions/${Number(s.id)}/export">JSON</a>`;
    tr.append(links);
    tr.onclick = () => { selectedSession = s.id; followLive = s.id === currentSession; loadReps(s.id); loadSessions(); };
    body.appendChild(tr);
  }
}

async function loadReps(sessionId) {
  if (sessionId == null) return;
  const session = await api(`/api/sessions/${sessionId}`);
  $("reps-title").textContent = `Reps — session ${sessionId}`;
  showSummary(session.summary);
  const body = $("reps").querySelector("tbody");
  body.innerHTML = "";
  for (const r of [...session.reps].reverse()) {
    const tr = document.createElement("tr");
    tr.className = "clickable";
    tr.dataset.number = r.number;
    tr.append(cell(r.number), cell(prettyName(r.exercise)),
      judged(r) ? cell(Math.round(r.score), `color:${scoreColour(r.score, r.standard)}`) : cell("–", "color:var(--muted)"),
      cell(r.cues[0] || ""));
    const key = `${sessionId}:${r.number}`;
    tr.onclick = () => { openReps.has(key) ? openReps.delete(key) : openReps.add(key); toggleRepDetail(tr, r); };
    body.appendChild(tr);
    if (openReps.has(key)) toggleRepDetail(tr, r); // stays open as new reps redraw the list
  }
}

function repsText(n) { return n === 1 ? "1 rep" : `${n} reps`; }

// A line per exercise above the reps: how the session went, and the fix said most often.
function summaryLines(summary) {
  const lines = summary.exercises.map((e) => {
    const fix = e.work_on.length ? ` · work on: ${e.work_on.map((w) => `${w.advice} (${w.reps} of ${e.reps})`).join("; ")}` : "";
    const unjudged = e.not_judged ? `, ${e.not_judged} not judged (out of view)` : "";
    const mean = e.mean_score == null ? "" : `, mean score ${Math.round(e.mean_score)}`;
    return `${prettyName(e.exercise)}: ${repsText(e.reps)}, ${e.standard} in good form${unjudged}${mean}${fix}`;
  });
  if (summary.unrecognised) lines.push(`${repsText(summary.unrecognised)} not recognised`);
  return lines;
}

function showSummary(summary) {
  $("summary").replaceChildren(...summaryLines(summary).map((text) => {
    const li = document.createElement("li");
    li.textContent = text;
    return li;
  }));
}

const openReps = new Set(); // "session:number" of the reps whose details are shown

const SIDES = { as_template: "as the template", mirrored: "the other limb than the template", both: "both sides" };

// Everything the coach said of one rep, under its row: a session's review needs more than
// the first cue (the rest of them, the tempo, every main joint's range, the side used).
function toggleRepDetail(row, rep) {
  const open = row.nextElementSibling;
  if (open && open.classList.contains("rep-detail")) { open.remove(); return; }
  const detail = document.createElement("tr");
  detail.className = "rep-detail";
  const td = document.createElement("td");
  td.colSpan = 4;
  const cues = document.createElement("ul");
  for (const cue of rep.cues.length ? rep.cues : ["good rep"]) {
    const li = document.createElement("li");
    li.textContent = cue;
    cues.appendChild(li);
  }
  const ranges = Object.entries(rep.rom_deg || {}).map(([joint, deg]) => `${prettyName(joint)} ${Math.round(deg)}°`);
  const facts = [
    `${verdictText(rep)} · tempo ${rep.tempo_s.toFixed(1)} s`,
    `range: ${ranges.join(", ") || "–"}`,
    `side: ${SIDES[rep.side] || rep.side} · nearest template ${rep.template || "–"} (DTW ${rep.distance < 0 ? "–" : rep.distance.toFixed(3)})`,
    `frames ${rep.start_frame}–${rep.end_frame}`,
  ];
  if (rep.unseen && rep.unseen.length) facts.push(`not seen: ${rep.unseen.join(", ")}`);
  td.append(cues, ...facts.map((text) => Object.assign(document.createElement("div"), { textContent: text, className: "muted" })));
  detail.appendChild(td);
  row.after(detail);
}

function updatePicker() {
  const kind = $("kind").value;
  document.querySelectorAll(".sim-only").forEach((e) => e.classList.toggle("hidden", kind !== "sim"));
  document.querySelectorAll(".file-only").forEach((e) => e.classList.toggle("hidden", !["replay", "video", "realsense"].includes(kind)));
  $("path").placeholder = kind === "realsense" ? "empty: the camera, or take.bag" : "/path/to/session.npz";
  document.querySelectorAll(".cam-only").forEach((e) => e.classList.toggle("hidden", kind !== "webcam"));
  const chosen = exercises.find((e) => e.name === $("exercise-select").value);
  const errors = $("form-error");
  errors.innerHTML = '<option value="">none — good form</option>';
  (chosen ? chosen.form_errors : []).forEach((name) => errors.add(new Option(prettyName(name), name)));
}

// The picker starts as the running source, so a reload does not show "Simulator, person 0"
// for a replay or another simulated person.
function showSource(source) {
  const picker = $("picker");
  if (source) {
    picker.elements.kind.value = source.kind;
    if (source.kind === "sim") $("exercise-select").value = source.exercise;
  }
  updatePicker();
  if (!source) return;
  if (source.kind === "sim") {
    picker.elements.form_error.value = source.form_error || "";
    picker.elements.seed.value = source.seed;
    picker.elements.side.value = source.side || "right";
    picker.elements.distance.value = source.distance ?? 2.5;
    picker.elements.yaw.value = source.yaw ?? 0;
  } else if (source.kind === "webcam") picker.elements.device.value = source.device;
  else picker.elements.path.value = source.path || "";
}

async function switchSource(event) {
  event.preventDefault();
  const form = new FormData($("picker"));
  const spec = { kind: form.get("kind") };
  if (spec.kind === "sim") {
    Object.assign(spec, { exercise: form.get("exercise"), seed: Number(form.get("seed") || 0), form_error: form.get("form_error") || null, side: form.get("side") || "right", distance: Number(form.get("distance") || 2.5), yaw: Number(form.get("yaw") || 0) });
  } else if (spec.kind === "webcam") spec.device = Number(form.get("device") || 0);
  else spec.path = form.get("path") || null;  // realsense without a file: the camera
  $("picker-error").textContent = "";
  try {
    enterSession((await postJSON("/api/source", spec)).session);
  } catch (error) { $("picker-error").textContent = error.message; }
}

// A new session (a switch here or elsewhere, a worker restart): the count, the last rep,
// the phase and the plot were the old source's, and stayed on screen when the new one
// sent nothing (a webcam that is not there).
function clearLastRep() {
  Object.assign(trace, { live: [], ghost: [], marks: [], index: null, name: "" });
  plotDrawn = null;
  latencies = []; $("latency").textContent = "– ms";
  $("count").textContent = "0"; $("phase").textContent = "";
  $("exercise").textContent = "waiting for the first rep"; $("exercise").classList.add("waiting");
  $("score").innerHTML = "–<small></small>"; $("score").style.color = "";
  $("verdict").textContent = "–"; $("verdict").className = "badge";
  const none = Object.assign(document.createElement("li"), { className: "none", textContent: "Cues appear here after each rep." });
  $("cues").replaceChildren(none);
  $("tempo").textContent = "–"; $("rom").textContent = "–";
  restSince = null; showSet();
}

async function start() {
  const status = await api("/api/status");
  embedAvatar($("avatar"), status.viser_port);
  onStatus(status);
  if (status.last_rep) showRep(status.last_rep);
  exercises = (await api("/api/exercises")).filter((e) => e.simulated);
  exercises.forEach((e) => $("exercise-select").add(new Option(prettyName(e.name), e.name)));
  showSource(status.source);
  shownSource = JSON.stringify(status.source ?? null);
  $("kind").onchange = updatePicker;
  $("exercise-select").onchange = updatePicker;
  $("picker").onsubmit = switchSource;
  selectedSession = status.session;
  loadSessions(); loadReps(status.session);
  setUpSpeech();
  setUpSets();
  setUpCamera();
  connectLive({ frame: onFrame, status: onStatus, rep: onRep, close: () => { lastPicture = 0; showPicture({}); onStatus({ ...lastStatus, state: "offline" }); }, reopen: () => reloadAvatar($("avatar")) });
  watchHealth();
  requestAnimationFrame(render);
}

start();
