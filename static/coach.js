// The coach page: record a take from the live source, trim, save; upload; delete templates.
"use strict";

const $ = (id) => document.getElementById(id);
let take = null, recording = false;
let listedIds = new Set(); // the library's template ids, as last listed
const savedTakes = new Map(); // what was saved of a take (its request, as JSON) → template id

// One line per exercise in the filter, with how many references and mistakes it holds:
// a library soon holds dozens of templates, and a coach looks for one exercise's.
function fillFilter(templates) {
  const filter = $("template-filter"), chosen = filter.value;
  const counts = new Map();
  for (const t of templates) {
    const count = counts.get(t.exercise) || { references: 0, mistakes: 0 };
    count[t.correct ? "references" : "mistakes"] += 1;
    counts.set(t.exercise, count);
  }
  filter.replaceChildren(new Option(`every exercise (${templates.length})`, ""));
  for (const [exercise, count] of [...counts].sort(([a], [b]) => a.localeCompare(b))) {
    const mistakes = count.mistakes ? `, ${count.mistakes} mistake${count.mistakes > 1 ? "s" : ""}` : "";
    filter.add(new Option(`${prettyName(exercise)} (${count.references} ref.${mistakes})`, exercise));
  }
  filter.value = counts.has(chosen) ? chosen : "";
  // the names enrolled, offered as the exercise fields are typed in: another spelling of
  // one ("Deep Squat" for deep_squat) is refused, as it would split the exercise in two
  $("known-exercises").replaceChildren(...[...counts.keys()].sort().map((name) => new Option(name)));
}

function templateRow(t) {
  const tr = document.createElement("tr");
  tr.dataset.id = t.id;
  const name = cell(prettyName(t.exercise));
  const id = document.createElement("small");
  id.append(breakable(t.id));
  name.appendChild(id);
  const kind = t.correct ? cell("reference", "color:var(--accent)") : cell(t.error || "mistake", "color:var(--warn)");
  const source = cell(t.source);
  source.className = "muted source";
  if (t.group.startsWith("person-")) {
    const person = document.createElement("small");
    person.textContent = t.group.slice("person-".length);
    source.appendChild(person);
  }
  tr.append(name, kind, cell(t.n_frames), source);
  const actions = document.createElement("td");
  const button = document.createElement("button");
  button.className = "danger"; button.textContent = "Delete";
  button.onclick = async () => {
    if (!confirm(`Delete template ${t.id}?`)) return;
    try {
      await api(`/api/templates/${t.id}`, { method: "DELETE" });
    } catch (e) { $("upload-error").textContent = `delete ${t.id}: ${e.message}`; }
    loadTemplates();
  };
  actions.appendChild(button); tr.appendChild(actions);
  return tr;
}

async function loadTemplates() {
  const templates = await api("/api/templates");
  listedIds = new Set(templates.map((t) => t.id));
  fillFilter(templates);
  const shown = $("template-filter").value;
  $("templates").querySelector("tbody").replaceChildren(
    ...templates.filter((t) => !shown || t.exercise === shown).map(templateRow),
  );
}

// A first start enrols the simulator's exercises in the background: say so, and list them
// when they are in.
async function watchDefaults(wasEnrolling = false) {
  let enrolling = wasEnrolling; // offline for a moment: as it was
  try { enrolling = (await api("/api/health")).enrolling_defaults; } catch (_) { /* offline */ }
  $("enrolling").classList.toggle("hidden", !enrolling);
  if (enrolling) setTimeout(() => watchDefaults(true), 1000);
  else if (wasEnrolling) loadTemplates();
}

// A mistake's name means something only for an example of a mistake.
function linkKind(kind, mistake, isMistake) {
  const update = () => { mistake.disabled = !isMistake(kind.value); };
  kind.onchange = update;
  update();
}

// The slider being moved stops at the other: a start past the end saved nothing.
function drawTrim(event) {
  if (!take) return;
  let start = Number($("trim-start").value), end = Number($("trim-end").value);
  if (start > end) {
    if (event && event.target.id === "trim-end") end = start; else start = end;
    $("trim-start").value = start; $("trim-end").value = end;
  }
  drawPlot($("trim-plot"), [{ values: take.angle, colour: "#7dd3fc", width: 2.5 }], {
    markers: [{ at: start, text: "start", colour: "#34d399" }, { at: end, text: "end", colour: "#f87171" }],
  });
  $("trim-info").textContent = `${take.angle_name}: frames ${start}–${end} (${((end - start + 1) / take.fps).toFixed(1)} s of ${(take.frames / take.fps).toFixed(1)} s)`;
}

function showRecording() {
  recording = true; take = null;
  $("trim").classList.add("hidden");
  $("record-start").disabled = true; $("record-stop").disabled = false;
  $("rec-indicator").classList.remove("hidden");
}

async function startRecording() {
  $("record-error").textContent = "";
  try {
    await postJSON("/api/templates/record", { action: "start" });
  } catch (error) {
    $("record-error").textContent = error.message; // e.g. another page's take under way
    const status = await api("/api/status");
    if (!status.recording) return;
  }
  showRecording();
}

async function stopRecording() {
  recording = false;
  $("record-start").disabled = false; $("record-stop").disabled = true;
  $("rec-indicator").classList.add("hidden");
  try {
    take = await postJSON("/api/templates/record", { action: "stop" });
  } catch (error) { $("record-error").textContent = error.message; return; }
  $("rec-frames").textContent = take.frames;
  for (const id of ["trim-start", "trim-end"]) $(id).max = take.frames - 1;
  $("trim-start").value = 0; $("trim-end").value = take.frames - 1;
  $("trim").classList.remove("hidden");
  drawTrim();
}

async function saveTake() {
  $("save-error").textContent = "";
  const error = $("rec-kind").value === "error";
  const body = {
    exercise: $("rec-exercise").value.trim(),
    correct: !error,
    error: error ? ($("rec-error").value.trim() || null) : null,
    person: $("rec-person").value.trim() || null,
    recording: { recording_id: take.recording_id, start: Number($("trim-start").value), end: Number($("trim-end").value) },
  };
  // the same part of the same take saved again (a second click) would be a second,
  // identical template, counted twice in every score; once it is deleted, it may be again
  const key = JSON.stringify(body), earlier = savedTakes.get(key);
  if (earlier && listedIds.has(earlier)) {
    $("save-error").textContent = `already saved as ${earlier}: trim it otherwise to save another`;
    return;
  }
  $("save-take").disabled = true; // a double click while the first is on its way
  try {
    const template = await postJSON("/api/templates", body);
    savedTakes.set(key, template.id); listedIds.add(template.id);
    const saved = Object.assign(document.createElement("span"), { textContent: `saved as ${template.id}` });
    saved.style.color = "var(--accent)";
    $("save-error").replaceChildren(saved);
    loadTemplates();
  } catch (e) { $("save-error").textContent = e.message; }
  finally { $("save-take").disabled = false; }
}

async function upload(event) {
  event.preventDefault();
  $("upload-error").textContent = "";
  const button = $("upload").querySelector("button[type=submit]");
  if (button.disabled) return; // a double click: the same file twice, counted twice in every score
  button.disabled = true;
  try {
    const added = await api("/api/templates/upload", { method: "POST", body: new FormData($("upload")) });
    const done = Object.assign(document.createElement("span"), { textContent: `added ${added.length} template${added.length === 1 ? "" : "s"}` });
    done.style.color = "var(--accent)";
    $("upload-error").replaceChildren(done);
    loadTemplates();
  } catch (e) { $("upload-error").textContent = e.message; }
  finally { button.disabled = false; }
}

// What `kinefit score` says of a file, on the page: a coach checks a client's recorded set
// (or a take before saving it as a template) against the library as it is now.
async function scoreFile(event) {
  event.preventDefault();
  $("score-error").textContent = "";
  const body = $("scored").querySelector("tbody");
  body.replaceChildren(); // the last file's reps are not this file's: gone, whatever comes
  $("scored").classList.add("hidden");
  try {
    const whole = $("score-whole").value === "true";
    const result = await api(`/api/score?whole=${whole}`, { method: "POST", body: new FormData($("score")) });
    body.replaceChildren(...result.reps.map((rep) => {
      const tr = document.createElement("tr");
      const score = cell(Math.round(rep.score), `color:${scoreColour(rep.score, rep.standard)}`);
      tr.append(cell(`${rep.start_frame}–${rep.end_frame}`), cell(prettyName(rep.exercise)), score, cell(rep.cues.join("; ")));
      return tr;
    }));
    $("scored").classList.remove("hidden");
    if (!result.reps.length) $("score-error").textContent = `${result.file}: no rep of an enrolled exercise found`;
  } catch (e) { $("score-error").textContent = e.message; }
}

function showState(status) {
  const [text, colour] = describeState(status);
  $("state").textContent = text; $("state").className = `pill ${colour}`;
  if (status.label) $("source-label").textContent = status.label;
}

async function start() {
  const status = await api("/api/status");
  embedAvatar($("avatar"), status.viser_port);
  showState(status);
  $("record-start").onclick = startRecording;
  $("record-stop").onclick = stopRecording;
  $("save-take").onclick = saveTake;
  $("trim-start").oninput = drawTrim; $("trim-end").oninput = drawTrim;
  $("upload").onsubmit = upload;
  $("score").onsubmit = scoreFile;
  $("template-filter").onchange = loadTemplates;
  linkKind($("rec-kind"), $("rec-error"), (value) => value === "error");
  linkKind($("upload-kind"), $("upload-error-name"), (value) => value === "false");
  let frames = 0;
  if (status.recording) { // a take under way when the page was (re)loaded: it goes on
    frames = status.recorded_frames || 0;
    $("rec-frames").textContent = frames;
    showRecording();
  }
  connectLive({
    frame: () => { if (recording) $("rec-frames").textContent = ++frames; },
    status: showState,
    close: () => showState({ state: "offline" }),
    reopen: () => reloadAvatar($("avatar")),
  });
  $("record-start").addEventListener("click", () => { frames = 0; });
  loadTemplates();
  watchDefaults();
}

start();
