"""The live page: HTML, CSS and script, kept as strings so the package needs no data files.

The script paints ``/state`` once, then follows ``/events``; every name and sentence goes
into the page through ``textContent``, never as HTML, because names are whatever the tutor
said. The relation samples are drawn as an SVG plot seen from above: each point is a
target's position relative to its landmark (x = right, z = away from the camera), coloured
by relation. Samples of one relation closer than ``MERGE_PX`` on the plot are one dot,
larger, with its count written on it: taught by hand, many samples land on the same spot,
and stacked dots looked like one sample. The knowledge panel lists the relations too (which
pairs, how many samples each).

When the camera is the rendered scene, a camera panel offers its commands as buttons: they
post ``:put cup`` (and so on) to the same ``POST /say`` as the text box; the run loop sends
text with a leading colon to the camera, never to the agent.

Layout: three columns that share the width (no fixed 660 px + 340 px, which left the
transcript about 200 px at 1280 px wide), one column below 1000 px; long words wrap.
tests/test_web_layout.py measures it in Chromium at 1280x800 and 1920x1080.
"""

# The favicon: the page's blue header colour with a white "k"; served as /favicon.svg.
FAVICON_SVG = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 32 32">
<rect width="32" height="32" rx="6" fill="#27384a"/>
<circle cx="24" cy="9" r="4" fill="#9fe59f"/>
<path d="M9 6v20M9 18l9-9M12 15l8 11" stroke="#fff" stroke-width="3.5" fill="none"
 stroke-linecap="round"/>
</svg>
"""

PAGE_HTML = """<!doctype html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>kille-voice live</title>
<link rel="icon" type="image/svg+xml" href="/favicon.svg">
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
    <div id="scene" hidden>
      <h2>Rendered camera</h2>
      <div class="row">
        <select id="catalogue" aria-label="object to put in view"></select>
        <button type="button" data-command="put">Put in view</button>
        <button type="button" data-command="clear">Clear view</button>
      </div>
      <ul id="inview"></ul>
    </div>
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
    <h2>Relations <span id="relcount"></span></h2>
    <ul id="relations"></ul>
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
* { box-sizing: border-box; }
html, body { overflow-x: hidden; }
body { font-family: system-ui, sans-serif; margin: 0; background: #f4f4f1; color: #222; }
header { display: flex; flex-wrap: wrap; gap: .4em 1.5em; align-items: baseline;
         padding: .6em 1em; background: #27384a; color: #fff; }
header h1 { font-size: 1.3em; margin: 0; }
#status { overflow-wrap: anywhere; min-width: 0; }
#link.on { color: #9fe59f; } #link.off { color: #f5b3a3; }
#hearing { color: #ffd479; font-weight: bold; }
main { display: grid; grid-template-columns: minmax(0, 1.15fr) minmax(0, 1fr) minmax(0, .8fr);
       gap: 1em; padding: 1em; }
@media (max-width: 1000px) { main { grid-template-columns: minmax(0, 1fr); } }
section { background: #fff; border-radius: 6px; padding: .6em 1em;
          box-shadow: 0 1px 3px rgba(0,0,0,.15); min-width: 0; }
h2 { font-size: 1em; margin: .3em 0 .5em; color: #27384a; }
#frame { width: 100%; max-width: 640px; display: none; border-radius: 4px; }
#frame.live { display: block; }
#labels { padding-left: 1.2em; }
#labels li { margin: .2em 0; overflow-wrap: anywhere; }
.bar { display: inline-block; height: .7em; background: #3d8bd9; margin-left: .4em;
       vertical-align: middle; border-radius: 2px; }
#transcript { list-style: none; padding: 0; margin: 0; max-height: 62vh; overflow-y: auto;
              overflow-x: hidden; }
#transcript li { margin: .3em 0; padding: .3em .5em; border-radius: 4px;
                 overflow-wrap: anywhere; line-height: 1.4; }
#transcript li.tutor { background: #e6eef7; }
#transcript li.kille { background: #e9f5e4; }
#transcript li.notice { background: #fbf1dc; font-style: italic; }
#transcript li.camera { background: #efeaf7; font-size: .92em; }
#transcript li.camera.refused { background: #f7e4e4; }
#transcript .who { font-weight: bold; margin-right: .4em; }
#transcript .meta { color: #555; font-size: .85em; margin-left: .4em; }
.tag { display: inline-block; font-size: .8em; line-height: 1.3; padding: 0 .45em;
       margin-left: .4em; border-radius: 3px; background: #27384a; color: #fff;
       white-space: nowrap; font-style: normal; }
#say { display: flex; gap: .5em; margin-top: .8em; }
#say input { flex: 1 1 auto; min-width: 0; padding: .4em; }
#say button { flex: 0 0 auto; padding: .4em 1em; }
#scene .row { display: flex; flex-wrap: wrap; gap: .4em; align-items: center; }
#inview { list-style: none; padding: 0; margin: .5em 0 0; }
#inview li { display: flex; flex-wrap: wrap; gap: .3em; align-items: center; margin: .3em 0; }
#inview li strong { min-width: 5.5em; }
#inview button, #scene button { padding: .15em .5em; }
#objects { columns: 2; padding-left: 1.2em; overflow-wrap: anywhere; }
#relations { padding-left: 1.2em; overflow-wrap: anywhere; }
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

const WHO = {kille: "kille:", tutor: "you:", camera: "camera:", notice: "note:"};

function addLine(entry) {
  const li = el("li", null, entry.who + (entry.who === "camera" && !entry.ok ? " refused" : ""));
  li.appendChild(el("span", WHO[entry.who] || "note:", "who"));
  li.appendChild(el("span", entry.text, "text"));
  const meta = [];
  if (entry.engine) meta.push(entry.engine);
  if (typeof entry.confidence === "number" && entry.engine && !entry.engine.startsWith("typed"))
    meta.push("conf " + entry.confidence.toFixed(2));
  if (meta.length) li.appendChild(el("span", meta.join(", "), "meta"));
  if (entry.act) li.appendChild(el("span", entry.act.replace(/_/g, " "), "tag"));
  if (entry.who === "camera" && entry.command) li.title = entry.command;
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
  showRelations(samples || []);
  plot(samples || []);
}

function showRelations(samples) {
  // One line per relation: how many samples, and between which objects.
  const byRelation = new Map();
  for (const s of samples) {
    if (!byRelation.has(s.relation)) byRelation.set(s.relation, new Map());
    const pair = s.target + " " + s.relation + " " + s.landmark;
    const pairs = byRelation.get(s.relation);
    pairs.set(pair, (pairs.get(pair) || 0) + 1);
  }
  const list = $("relations");
  list.replaceChildren();
  for (const name of [...byRelation.keys()].sort()) {
    const pairs = byRelation.get(name);
    let total = 0;
    const parts = [];
    for (const [pair, count] of pairs) { total += count; parts.push(pair + " ×" + count); }
    const li = el("li");
    li.appendChild(el("strong", name));
    li.appendChild(el("span", " (" + total + (total === 1 ? " sample): " : " samples): ")
                              + parts.join("; ")));
    list.appendChild(li);
  }
  if (!byRelation.size) list.appendChild(el("li", "none taught yet"));
  const n = byRelation.size;
  $("relcount").textContent = "(" + n + (n === 1 ? " relation)" : " relations)");
}

const MERGE_PX = 8;      // samples of one relation closer than this on the plot are one dot

function groupSamples(samples, scale) {
  const groups = [];
  for (const s of samples) {
    const v = s.vector || [0, 0, 0];
    const x = 125 * v[0] / scale, y = -125 * v[2] / scale;     // clear of the axis labels
    const near = groups.find((g) => g.relation === s.relation &&
                                    Math.hypot(g.x - x, g.y - y) < MERGE_PX);
    if (near) {
      near.x = (near.x * near.count + x) / (near.count + 1);
      near.y = (near.y * near.count + y) / (near.count + 1);
      near.count += 1;
      near.names.push(s.target + " " + s.relation + " " + s.landmark);
    } else {
      groups.push({relation: s.relation, x: x, y: y, count: 1,
                   names: [s.target + " " + s.relation + " " + s.landmark]});
    }
  }
  return groups;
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
  for (const g of groupSamples(samples, scale)) {
    const c = document.createElementNS(SVG, "circle");
    c.setAttribute("cx", g.x.toFixed(1));
    c.setAttribute("cy", g.y.toFixed(1));
    c.setAttribute("r", g.count > 1 ? "8" : "5");
    c.setAttribute("fill", COLOURS[relations.indexOf(g.relation) % COLOURS.length]);
    c.setAttribute("data-count", String(g.count));
    const title = document.createElementNS(SVG, "title");
    title.textContent = g.count > 1 ? g.count + " samples: " + g.names.join(", ") : g.names[0];
    c.appendChild(title);
    svg.appendChild(c);
    if (g.count > 1) {
      const t = document.createElementNS(SVG, "text");
      t.setAttribute("x", g.x.toFixed(1)); t.setAttribute("y", (g.y + 3.5).toFixed(1));
      t.setAttribute("font-size", "10"); t.setAttribute("text-anchor", "middle");
      t.setAttribute("fill", "#fff"); t.setAttribute("class", "count");
      t.textContent = String(g.count);
      svg.appendChild(t);
    }
  }
  if (!samples.length) label(-62, 40, "no relation taught yet");
  const origin = document.createElementNS(SVG, "rect");
  origin.setAttribute("x", "-4"); origin.setAttribute("y", "-4");
  origin.setAttribute("width", "8"); origin.setAttribute("height", "8");
  origin.setAttribute("fill", "#222");
  svg.appendChild(origin);
}

async function send(text) {
  await fetch("/say", {method: "POST", headers: {"Content-Type": "application/json"},
                       body: JSON.stringify({text})});
}

function button(label, command, title) {
  const b = el("button", label);
  b.type = "button";
  b.title = title || command;
  b.addEventListener("click", () => send(command));
  return b;
}

function showScene(scene) {
  // The rendered camera's controls: each button posts a camera command (":move cup left").
  const box = $("scene");
  box.hidden = !(scene && scene.drivable);
  if (box.hidden) return;
  const select = $("catalogue");
  const chosen = select.value;
  const inView = new Set((scene.objects || []).map((o) => o.name));
  select.replaceChildren();
  for (const name of scene.catalogue || []) {
    if (inView.has(name)) continue;
    const option = el("option", name);
    option.value = name;
    select.appendChild(option);
  }
  if (chosen && !inView.has(chosen)) select.value = chosen;
  const list = $("inview");
  list.replaceChildren();
  const objects = [...(scene.objects || [])].sort((a, b) => a.position_mm[0] - b.position_mm[0]);
  for (const obj of objects) {
    const li = el("li");
    li.appendChild(el("strong", obj.name));
    li.appendChild(button("◀", ":move " + obj.name + " left", "move left"));
    li.appendChild(button("▶", ":move " + obj.name + " right", "move right"));
    li.appendChild(button("nearer", ":move " + obj.name + " nearer"));
    li.appendChild(button("farther", ":move " + obj.name + " farther"));
    li.appendChild(button("⟲ 30°", ":turn " + obj.name + " -30", "turn left by 30 degrees"));
    li.appendChild(button("⟳ 30°", ":turn " + obj.name + " 30", "turn right by 30 degrees"));
    li.appendChild(button("take", ":take " + obj.name, "take it away"));
    list.appendChild(li);
  }
  if (!objects.length) list.appendChild(el("li", "The view is empty: put something in it."));
}

document.querySelector('#scene [data-command="put"]').addEventListener("click", () => {
  const name = $("catalogue").value;
  if (name) send(":put " + name);
});
document.querySelector('#scene [data-command="clear"]').addEventListener("click",
                                                                          () => send(":clear"));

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
  else if (event.type === "camera")
    addLine({who: "camera", text: p.text, command: p.command, ok: p.ok});
  else if (event.type === "scene") showScene(p);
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
    showScene(state.scene);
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
  await send(text);
});

start();
"""
