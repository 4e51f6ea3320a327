"""The live page: HTML, CSS and script, kept as strings so the package needs no data files.

The script paints ``/state`` once, then follows ``/events``; every name and sentence goes
into the page through ``textContent``, never as HTML, because names are whatever the tutor
said. The relation samples are drawn as an SVG plot seen from above: each point is a
target's position relative to its landmark (x = right, z = away from the camera), coloured
by relation.
"""

PAGE_HTML = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>kille-voice live</title>
<link rel="stylesheet" href="/app.css">
</head>
<body>
<header>
  <h1>kille-voice</h1>
  <span id="status">connecting…</span>
  <span id="hearing"></span>
  <span id="link" class="off">stream: waiting</span>
</header>
<main>
  <section id="camera">
    <h2>Camera</h2>
    <img id="frame" alt="current camera frame with depth mask, keypoints and labels">
    <p id="noframe">No frame yet.</p>
    <ol id="labels"></ol>
  </section>
  <section id="talk">
    <h2>Transcript</h2>
    <ol id="transcript"></ol>
    <form id="say">
      <input id="text" autocomplete="off" placeholder="type to the agent, e.g. what is this">
      <button type="submit">Say</button>
    </form>
  </section>
  <section id="knowledge">
    <h2>Knowledge <span id="count"></span></h2>
    <ul id="objects"></ul>
    <h2>Relation samples</h2>
    <svg id="plot" viewBox="-160 -160 320 320" role="img"
         aria-label="relation samples seen from above"></svg>
    <ul id="legend"></ul>
  </section>
</main>
<script src="/app.js"></script>
</body>
</html>
"""

APP_CSS = """
body { font-family: system-ui, sans-serif; margin: 0; background: #f4f4f1; color: #222; }
header { display: flex; gap: 1.5em; align-items: baseline; padding: .6em 1em;
         background: #27384a; color: #fff; }
header h1 { font-size: 1.3em; margin: 0; }
#link.on { color: #9fe59f; } #link.off { color: #f5b3a3; }
#hearing { color: #ffd479; font-weight: bold; }
main { display: grid; grid-template-columns: minmax(320px, 660px) 1fr 340px; gap: 1em;
       padding: 1em; }
@media (max-width: 1100px) { main { grid-template-columns: 1fr; } }
section { background: #fff; border-radius: 6px; padding: .6em 1em;
          box-shadow: 0 1px 3px rgba(0,0,0,.15); min-width: 0; }
h2 { font-size: 1em; margin: .3em 0 .5em; color: #27384a; }
#frame { width: 100%; display: none; border-radius: 4px; }
#frame.live { display: block; }
#labels { padding-left: 1.2em; }
#labels li { margin: .2em 0; }
.bar { display: inline-block; height: .7em; background: #3d8bd9; margin-left: .4em;
       vertical-align: middle; border-radius: 2px; }
#transcript { list-style: none; padding: 0; margin: 0; max-height: 60vh; overflow-y: auto; }
#transcript li { margin: .3em 0; padding: .3em .5em; border-radius: 4px; }
#transcript li.tutor { background: #e6eef7; }
#transcript li.kille { background: #e9f5e4; }
#transcript li.notice { background: #fbf1dc; font-style: italic; }
#transcript .who { font-weight: bold; margin-right: .4em; }
#transcript .meta { color: #777; font-size: .8em; margin-left: .4em; }
#say { display: flex; gap: .5em; margin-top: .8em; }
#say input { flex: 1; padding: .4em; }
#objects { columns: 2; padding-left: 1.2em; }
#plot { width: 100%; max-width: 420px; background: #fafafa; border: 1px solid #ddd; }
#legend { list-style: none; padding: 0; display: flex; flex-wrap: wrap; gap: .8em; }
.swatch { display: inline-block; width: .8em; height: .8em; border-radius: 50%;
          margin-right: .3em; }
"""

APP_JS = r"""
"use strict";
const COLOURS = ["#d9534f", "#3d8bd9", "#5cb85c", "#f0ad4e", "#9b59b6", "#1abc9c",
                 "#e67e22", "#34495e"];
const SVG = "http://www.w3.org/2000/svg";
const $ = (id) => document.getElementById(id);

function el(tag, text, cls) {
  const node = document.createElement(tag);
  if (text !== undefined && text !== null) node.textContent = String(text);
  if (cls) node.className = cls;
  return node;
}

function addLine(entry) {
  const li = el("li", null, entry.who);
  li.appendChild(el("span", entry.who === "kille" ? "kille:" :
                            entry.who === "tutor" ? "you:" : "note:", "who"));
  li.appendChild(el("span", entry.text, "text"));
  const meta = [];
  if (entry.engine) meta.push(entry.engine);
  if (typeof entry.confidence === "number" && entry.engine && !entry.engine.startsWith("typed"))
    meta.push("conf " + entry.confidence.toFixed(2));
  if (entry.act) meta.push(entry.act);
  if (meta.length) li.appendChild(el("span", meta.join(", "), "meta"));
  const list = $("transcript");
  list.appendChild(li);
  while (list.children.length > 200) list.removeChild(list.firstChild);
  list.scrollTop = list.scrollHeight;
}

function showLabels(regions) {
  const list = $("labels");
  list.replaceChildren();
  for (const region of regions || []) {
    const li = el("li");
    const ranked = region.ranked || [];
    const best = ranked.length ? ranked[0] : null;
    const verdict = region.verdict === "known" && best ? best.name : "unknown";
    li.appendChild(el("strong", verdict));
    for (const score of ranked.slice(0, 3)) {
      const span = el("span", " " + score.name + " " + Number(score.score).toFixed(2));
      const bar = el("span", null, "bar");
      bar.style.width = Math.max(2, Math.min(80, 80 * Number(score.score))) + "px";
      span.appendChild(bar);
      li.appendChild(span);
    }
    list.appendChild(li);
  }
}

function showKnowledge(objects, samples) {
  const list = $("objects");
  list.replaceChildren();
  for (const obj of objects || []) list.appendChild(el("li", obj.name + " (" + obj.samples + ")"));
  const n = (objects || []).length;
  $("count").textContent = "(" + n + (n === 1 ? " object)" : " objects)");
  plot(samples || []);
}

function plot(samples) {
  const svg = $("plot");
  svg.replaceChildren();
  const axis = (x1, y1, x2, y2) => {
    const l = document.createElementNS(SVG, "line");
    l.setAttribute("x1", x1); l.setAttribute("y1", y1);
    l.setAttribute("x2", x2); l.setAttribute("y2", y2);
    l.setAttribute("stroke", "#bbb"); l.setAttribute("stroke-width", "1");
    svg.appendChild(l);
  };
  axis(-150, 0, 150, 0); axis(0, -150, 0, 150);
  const label = (x, y, text) => {
    const t = document.createElementNS(SVG, "text");
    t.setAttribute("x", x); t.setAttribute("y", y); t.setAttribute("font-size", "10");
    t.setAttribute("fill", "#888"); t.textContent = text; svg.appendChild(t);
  };
  label(108, -4, "right"); label(4, -144, "behind"); label(4, 154, "front");
  label(-150, -4, "left");
  let scale = 1;
  for (const s of samples) {
    const v = s.vector || [0, 0, 0];
    scale = Math.max(scale, Math.abs(v[0]), Math.abs(v[2]));
  }
  const relations = [...new Set(samples.map((s) => s.relation))].sort();
  const legend = $("legend");
  legend.replaceChildren();
  relations.forEach((name, i) => {
    const li = el("li");
    const sw = el("span", null, "swatch");
    sw.style.background = COLOURS[i % COLOURS.length];
    li.appendChild(sw); li.appendChild(el("span", name));
    legend.appendChild(li);
  });
  for (const s of samples) {
    const v = s.vector || [0, 0, 0];
    const c = document.createElementNS(SVG, "circle");
    c.setAttribute("cx", (140 * v[0] / scale).toFixed(1));
    c.setAttribute("cy", (-140 * v[2] / scale).toFixed(1));
    c.setAttribute("r", "5");
    c.setAttribute("fill", COLOURS[relations.indexOf(s.relation) % COLOURS.length]);
    const title = document.createElementNS(SVG, "title");
    title.textContent = s.target + " " + s.relation + " " + s.landmark;
    c.appendChild(title);
    svg.appendChild(c);
  }
  if (!samples.length) label(-62, 40, "no relation taught yet");
  const origin = document.createElementNS(SVG, "rect");
  origin.setAttribute("x", "-4"); origin.setAttribute("y", "-4");
  origin.setAttribute("width", "8"); origin.setAttribute("height", "8");
  origin.setAttribute("fill", "#222");
  svg.appendChild(origin);
}

function showStatus(status) {
  const parts = [];
  for (const key of ["camera", "engine", "speaker", "listening", "database"])
    if (status[key]) parts.push(key + ": " + status[key]);
  $("status").textContent = parts.join(" · ") || "running";
}

function showFrame(seq) {
  if (!seq) return;
  const img = $("frame");
  img.src = "/frame.jpg?seq=" + seq;
  img.className = "live";
  $("noframe").style.display = "none";
}

let status = {};
function handle(event) {
  const p = event.payload || {};
  if (event.type === "utterance") {
    const engine = p.engine === "typed" && p.source && p.source !== "typed"
      ? "typed (" + p.source + ")" : p.engine;
    addLine({who: "tutor", text: p.text, engine: engine, confidence: p.confidence});
  }
  else if (event.type === "reply") addLine({who: "kille", text: p.text, act: p.act});
  else if (event.type === "notice") addLine({who: "notice", text: p.text});
  else if (event.type === "recognition") showLabels(p.regions);
  else if (event.type === "knowledge") showKnowledge(p.objects, p.relation_samples);
  else if (event.type === "frame") showFrame(p.seq);
  else if (event.type === "listening") $("hearing").textContent = p.active ? "● hearing you" : "";
  else if (event.type === "status") { Object.assign(status, p); showStatus(status); }
}

async function start() {
  let lastId = 0;
  try {
    const state = await (await fetch("/state")).json();
    for (const entry of state.transcript) addLine(entry);
    showLabels(state.recognitions);
    showKnowledge(state.knowledge, state.relation_samples);
    status = state.status; showStatus(status);
    showFrame(state.frame_seq);
    lastId = state.last_id;
  } catch (err) {
    $("status").textContent = "cannot reach the agent";
  }
  const stream = new EventSource("/events?after=" + lastId);
  stream.onopen = () => { $("link").textContent = "stream: live"; $("link").className = "on"; };
  stream.onerror = () => { $("link").textContent = "stream: reconnecting";
                           $("link").className = "off"; };
  stream.onmessage = (message) => {
    const event = JSON.parse(message.data);
    if (event.id <= lastId) return;       // already painted from /state
    lastId = event.id;
    handle(event);
  };
}

$("say").addEventListener("submit", async (e) => {
  e.preventDefault();
  const text = $("text").value.trim();
  if (!text) return;
  $("text").value = "";
  await fetch("/say", {method: "POST", headers: {"Content-Type": "application/json"},
                       body: JSON.stringify({text})});
});

start();
"""
