// Shared by the dashboard and the coach page: REST helpers, the live socket, a small plot.
"use strict";

// The server's token (KINEFIT_TOKEN), asked for once when a request is refused with 401 and
// kept in this browser: sent as a Bearer header; also a same-site cookie, which only lets the
// live stream and reads through on a private server (it never authorises a change).
function token() { return localStorage.getItem("kinefit_token") || ""; }

function setToken(value) {
  localStorage.setItem("kinefit_token", value);
  document.cookie = `kinefit_token=${encodeURIComponent(value)}; path=/; SameSite=Strict`;
}

async function api(path, options = {}, retried = false) {
  const headers = { ...(options.headers || {}) };
  if (token()) headers.Authorization = `Bearer ${token()}`;
  const response = await fetch(path, { ...options, headers });
  if (response.status === 401 && !retried) {
    const entered = window.prompt("This Kinefit server needs its access token (KINEFIT_TOKEN):", "");
    if (entered) { setToken(entered.trim()); return api(path, options, true); }
  }
  if (!response.ok) {
    let message = `${response.status} ${response.statusText}`;
    try { const body = await response.json(); message = body.detail || message; } catch (_) { /* not JSON */ }
    throw new Error(typeof message === "string" ? message : JSON.stringify(message));
  }
  return response.status === 204 ? null : response.json();
}

function postJSON(path, body) {
  return api(path, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
}

// The live stream: reconnects by itself; handlers by message type, ``reopen`` once the
// stream is back after a close (the server may have restarted).
function connectLive(handlers) {
  let socket, retry = 500, closed = false;
  const open = () => {
    const scheme = location.protocol === "https:" ? "wss" : "ws";
    socket = new WebSocket(`${scheme}://${location.host}/ws/live`);
    socket.onopen = () => {
      retry = 500;
      if (closed && handlers.reopen) handlers.reopen();
      closed = false;
    };
    let frames = 0;
    socket.onmessage = (event) => {
      const message = JSON.parse(event.data);
      const handler = handlers[message.type];
      if (handler) handler(message);
      // frames handled: the server sends at most a few ahead of this, so a busy tab never lags
      if (message.type === "frame" && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify({ ack: ++frames }));
    };
    socket.onclose = () => { closed = true; (handlers.close || (() => {}))(); setTimeout(open, retry); retry = Math.min(retry * 2, 5000); };
  };
  open();
}

function viserUrl(port) { return `${location.protocol}//${location.hostname}:${port}/`; }

// ``reload``: after the server restarted, whose viser client in the frame stayed on the old
// scene, disconnected, for good.
function embedAvatar(frame, port, { reload = false } = {}) {
  const url = viserUrl(port);
  if (port && (reload || frame.dataset.src !== url)) { frame.dataset.src = url; loadAvatar(frame, url); }
  if (!frame.dataset.fitted) {
    frame.dataset.fitted = "1";
    fitAvatar(frame);
    window.addEventListener("resize", () => fitAvatar(frame));
  }
}

// The avatar is viser's own server on its own port. A browser that cannot reach that port (a
// firewall or a proxy letting only the app's port through) would show an empty frame, so
// the panel says why, and asks again every AVATAR_RETRY_MS until the port answers.
const AVATAR_RETRY_MS = 10000;
async function loadAvatar(frame, url) {
  let notice = frame.parentElement.querySelector(".avatar-missing");
  try {
    await fetch(url, { mode: "no-cors", cache: "no-store" }); // any answer will do
  } catch {
    if (!notice) {
      notice = document.createElement("div");
      notice.className = "avatar-missing";
      notice.setAttribute("role", "status");
      notice.dataset.testid = "avatar-missing";
      frame.parentElement.append(notice);
    }
    notice.textContent = `No 3D view: this browser cannot reach ${url}, the avatar's port. ` +
      "A firewall or proxy may let only this page's port through.";
    setTimeout(() => { if (frame.dataset.src === url) loadAvatar(frame, url); }, AVATAR_RETRY_MS);
    return;
  }
  notice?.remove();
  if (frame.dataset.src === url) frame.src = url;
}

// The avatar again once the live stream is back: a restarted server's viser is new.
async function reloadAvatar(frame) {
  embedAvatar(frame, (await api("/api/status")).viser_port, { reload: true });
}

// Below 576 px (Mantine's xs breakpoint) viser turns its control panel into a bottom sheet,
// open, over the avatar; on a phone the frame is drawn AVATAR_MIN_WIDTH wide and scaled down.
const AVATAR_MIN_WIDTH = 600;
function fitAvatar(frame) {
  const box = frame.parentElement.getBoundingClientRect();
  const scale = Math.min(1, box.width / AVATAR_MIN_WIDTH);
  frame.style.transformOrigin = "0 0";
  frame.style.transform = scale < 1 ? `scale(${scale})` : "";
  frame.style.width = scale < 1 ? `${AVATAR_MIN_WIDTH}px` : "";
  frame.style.height = scale < 1 ? `${box.height / scale}px` : "";
}

// The live pipeline's state as one short phrase and a colour class, for the header pill.
function describeState(status) {
  switch (status.state) {
    case "running":
      return status.person === false ? ["no one in view", "warn"] : ["live", "ok"];
    case "stalled": return [`source stalled ${Math.round(status.stalled_s || 0)} s`, "warn"];
    case "error": return [status.retry_s != null ? `source error · retry in ${Math.ceil(status.retry_s)} s` : "source error", "err"];
    case "restarting": return ["worker restarting", "err"];
    case "starting": return [status.doing ? `${status.doing}…` : "starting…", ""];
    case "offline": return ["server unreachable · reconnecting", "err"];
    default: return [status.state || "–", ""];
  }
}

function prettyName(name) { return (name || "").replaceAll("_", " "); }

// An id such as "standing_shoulder_abduction-0012" that may wrap after its "_" and "-" on
// a narrow screen, not inside a word (<wbr>: nothing added to what is copied).
function breakable(text) {
  const parts = String(text).split(/(?<=[_-])/);
  const fragment = document.createDocumentFragment();
  parts.forEach((part, i) => { fragment.append(part); if (i < parts.length - 1) fragment.append(document.createElement("wbr")); });
  return fragment;
}

// A table cell holding text, never markup: names, file labels and cues come from users.
function cell(text, style = "") {
  const td = document.createElement("td");
  td.textContent = text;
  td.style.cssText = style;
  return td;
}

function scoreColour(score, standard) {
  if (score == null) return "var(--muted)";
  if (standard && score >= 60) return "var(--accent)";
  return score >= 40 ? "var(--warn)" : "var(--bad)";
}

// A colour a canvas can use: "var(--accent)" (as scoreColour gives for the page's text) is
// no colour to a canvas, which ignores it and keeps drawing in its last one.
function canvasColour(colour) {
  const name = /^var\((--[\w-]+)\)$/.exec(colour || "");
  return name ? getComputedStyle(document.documentElement).getPropertyValue(name[1]).trim() : colour;
}

// Lines on a canvas: series = [{values, colour, width, dash}], y range from the data.
function drawPlot(canvas, series, { markers = [], label = "", yUnit = "°" } = {}) {
  const dpr = window.devicePixelRatio || 1;
  const width = canvas.clientWidth, height = canvas.clientHeight;
  if (canvas.width !== width * dpr) { canvas.width = width * dpr; canvas.height = height * dpr; }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, width, height);
  const all = series.flatMap((s) => s.values.filter((v) => v != null));
  const n = Math.max(1, ...series.map((s) => s.values.length));
  let lo = Math.min(0, ...all), hi = Math.max(30, ...all);
  hi += (hi - lo) * 0.08;
  const left = 40, right = 8, top = 8, bottom = 20;
  const x = (i) => left + (i / Math.max(1, n - 1)) * (width - left - right);
  const y = (v) => top + (1 - (v - lo) / (hi - lo)) * (height - top - bottom);
  ctx.font = "12px system-ui, sans-serif"; ctx.fillStyle = "#64748b"; ctx.strokeStyle = "#1e293b"; ctx.lineWidth = 1;
  const step = hi - lo > 120 ? 45 : hi - lo > 60 ? 30 : 15;
  for (let v = Math.ceil(lo / step) * step; v <= hi; v += step) {
    ctx.beginPath(); ctx.moveTo(left, y(v)); ctx.lineTo(width - right, y(v)); ctx.stroke();
    ctx.fillText(`${v}${yUnit}`, 4, y(v) + 4);
  }
  for (const m of markers) {
    const colour = canvasColour(m.colour);
    ctx.strokeStyle = colour || "#334155"; ctx.setLineDash([3, 4]);
    ctx.beginPath(); ctx.moveTo(x(m.at), top); ctx.lineTo(x(m.at), height - bottom); ctx.stroke();
    ctx.setLineDash([]);
    if (m.text) { // beside its line, on the line's left where the right edge would cut it
      const w = ctx.measureText(m.text).width, after = x(m.at) + 4 + w <= width;
      ctx.fillStyle = colour || "#94a3b8"; ctx.fillText(m.text, after ? x(m.at) + 4 : x(m.at) - 4 - w, top + 12);
    }
  }
  for (const s of series) {
    ctx.strokeStyle = s.colour; ctx.lineWidth = s.width || 2.5; ctx.setLineDash(s.dash || []);
    ctx.beginPath();
    let pen = false;
    s.values.forEach((v, i) => {
      if (v == null) { pen = false; return; }
      if (pen) ctx.lineTo(x(i), y(v)); else { ctx.moveTo(x(i), y(v)); pen = true; }
    });
    ctx.stroke(); ctx.setLineDash([]);
  }
  if (label) { ctx.fillStyle = "#94a3b8"; ctx.fillText(label, left + 6, height - 5); }
}

function dateOf(seconds) { return new Date(seconds * 1000).toLocaleString([], { month: "short", day: "numeric", hour: "2-digit", minute: "2-digit" }); }
