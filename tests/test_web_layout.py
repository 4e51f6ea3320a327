"""The live page's layout in real headless Chromium at 1280x800 and 1920x1080 (issue 15):
the whole transcript column and its Say button without a horizontal scrollbar, readable act
tags, relations in the knowledge panel, overlapping relation samples counted, a favicon, and
the rendered camera's buttons driving the scene through POST /say."""

from __future__ import annotations

import io
import json
import os
import shutil
import time
import urllib.request

import pytest

from kille_voice.messages import Event, Stage
from kille_voice.sources.synthetic import CATALOG, SceneObject, render_scene
from kille_voice.web.annotate import to_jpeg
from kille_voice.web.hub import LiveHub
from kille_voice.web.server import LiveViewServer

LONG = ("the wooden shoebox with the red and yellow stripes is to the left of the paint can "
        "on the table nearest the window, isn't it? " * 2)
ACTS = ["learned", "recognized", "ask_more_samples", "unknown", "relation_learned",
        "described", "goodbye"]


def _chrome():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--no-first-run", "--hide-scrollbars"):
        options.add_argument(arg)
    return webdriver.Chrome(options=options,
                            service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"))


def _busy_hub() -> LiveHub:
    """A hub as after an afternoon of teaching: long sentences, every act, relations with
    samples that land on one spot, a drivable rendered camera."""
    hub = LiveHub()
    frame = render_scene([SceneObject("book", (-150.0, 0.0, 850.0)),
                          SceneObject("cup", (150.0, 65.0, 850.0))], seed=1)
    hub.set_frame(to_jpeg(frame.rgb), {"regions": 2})
    hub.publish(Event(Stage.DIALOGUE, "status", {
        "camera": "synthetic (rendered; type :help to change it)",
        "database": "/home/someone/.local/share/kille-voice/knowledge-with-a-long-name.sqlite3",
        "speaker": "printed", "listening": "typing only", "engine": "none"}))
    for i, act in enumerate(ACTS * 3):
        hub.publish(Event(Stage.ASR, "utterance", {"text": LONG if i % 3 == 0 else "what is this",
                                                   "engine": "sphinx", "confidence": 0.71,
                                                   "source": "microphone"}))
        hub.publish(Event(Stage.DIALOGUE, "reply", {"text": f"Reply {i}: " + LONG[:90 + i],
                                                    "act": act}))
    hub.publish(Event(Stage.CAMERA, "camera", {"command": ":put cup", "ok": True,
                                               "text": "Put the cup in view 180 mm to the right."}))
    hub.publish(Event(Stage.CAMERA, "camera", {"command": ":put hat", "ok": False,
                                               "text": "'hat' is not in the catalogue."}))
    samples = ([{"relation": "left of", "target": "cup", "landmark": "book",
                 "vector": [-300.0, 0.0, 10.0]}] * 4 +
               [{"relation": "left of", "target": "apple", "landmark": "box",
                 "vector": [-120.0, 0.0, -40.0]}] +
               [{"relation": "behind", "target": "bear", "landmark": "car",
                 "vector": [5.0, 0.0, 250.0]}] * 2)
    hub.publish(Event(Stage.KNOWLEDGE, "knowledge", {
        "objects": [{"name": n, "samples": 3} for n in ("book", "cup", "paint can", "shoebox")],
        "relation_samples": samples}))
    hub.publish(Event(Stage.PERCEPTION, "recognition", {"regions": [
        {"ranked": [{"name": "book", "score": 0.8}, {"name": "shoebox", "score": 0.1}],
         "verdict": "known"},
        {"ranked": [{"name": "cup", "score": 0.6}], "verdict": "known"}]}))
    hub.publish(Event(Stage.CAMERA, "scene", {
        "drivable": True, "catalogue": list(CATALOG),
        "objects": [SceneObject("book", (-150.0, 0.0, 850.0)).to_dict(),
                    SceneObject("cup", (150.0, 65.0, 850.0)).to_dict()]}))
    return hub


MEASURE = """
const r = (e) => e.getBoundingClientRect();
const talk = document.getElementById('talk');
const button = document.querySelector('#say button');
const input = document.getElementById('text');
const items = [...document.querySelectorAll('#transcript li')];
const tags = [...document.querySelectorAll('#transcript .tag')];
return {
  innerWidth: window.innerWidth,
  scrollWidth: document.documentElement.scrollWidth,
  bodyScrollWidth: document.body.scrollWidth,
  talk: [r(talk).left, r(talk).right, r(talk).width],
  button: [r(button).left, r(button).right, r(button).width, r(button).bottom],
  input: r(input).width,
  overflowingItems: items.filter((li) => li.scrollWidth > li.clientWidth + 1).length,
  transcriptOverflowX: document.getElementById('transcript').scrollWidth
                       - document.getElementById('transcript').clientWidth,
  tags: tags.length,
  tagFontPx: Math.min(...tags.map((t) => parseFloat(getComputedStyle(t).fontSize))),
  tagsInside: tags.every((t) => r(t).right <= r(t.parentElement).right + 1),
  frameWidth: r(document.getElementById('frame')).width,
  innerHeight: window.innerHeight,
};
"""


@pytest.mark.parametrize("width,height", [(1280, 800), (1920, 1080)])
def test_live_page_layout_at_desktop_sizes(width, height, tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    hub = _busy_hub()
    with LiveViewServer(hub) as view:
        driver = _chrome()
        try:
            driver.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
                "width": width, "height": height, "deviceScaleFactor": 1, "mobile": False})
            driver.get(view.url)
            wait = WebDriverWait(driver, 20)
            wait.until(lambda d: d.find_element(By.ID, "link").text == "stream: live")
            wait.until(lambda d: d.execute_script(
                "const i = document.getElementById('frame'); return i.complete && i.naturalWidth"))
            m = driver.execute_script(MEASURE)
            png = tmp_path / f"live-{width}x{height}.png"
            driver.save_screenshot(str(png))
            if os.environ.get("KILLE_SCREENSHOT_DIR"):
                shutil.copy(png, os.environ["KILLE_SCREENSHOT_DIR"])

            assert m["innerWidth"] == width
            # No horizontal scrollbar anywhere: the page and the transcript fit.
            assert m["scrollWidth"] <= width and m["bodyScrollWidth"] <= width, m
            assert m["transcriptOverflowX"] <= 0 and m["overflowingItems"] == 0, m
            # The whole transcript column, wide enough to read, and its Say button in it.
            left, right, talk_width = m["talk"]
            assert left >= 0 and right <= width and talk_width >= 0.3 * width - 40, m
            b_left, b_right, b_width, b_bottom = m["button"]
            assert b_width >= 40 and left < b_left and b_right <= right and b_bottom <= height, m
            assert m["input"] >= 200, m
            # Act tags readable: every reply has one, at least 11 px, inside its line.
            assert m["tags"] == len(ACTS) * 3 and m["tagFontPx"] >= 11 and m["tagsInside"], m
            assert "ask more samples" in driver.find_element(By.ID, "transcript").text
            assert m["frameWidth"] >= 380, m

            # Relations in the knowledge panel, with their counts and pairs.
            relations = driver.find_element(By.ID, "relations").text
            assert "left of (5 samples): cup left of book ×4; apple left of box ×1" in relations
            assert "behind (2 samples)" in relations
            # Samples on one spot are one dot with their count, not stacked dots.
            counts = sorted(int(c.get_attribute("data-count"))
                            for c in driver.find_elements(By.CSS_SELECTOR, "#plot circle"))
            assert counts == [1, 2, 4]
            assert sorted(t.text for t in driver.find_elements(By.CSS_SELECTOR,
                                                                "#plot text.count")) == ["2", "4"]
            # The favicon is declared and served.
            assert driver.find_element(By.CSS_SELECTOR, 'link[rel="icon"]').get_attribute(
                "href").endswith("/favicon.svg")
        finally:
            driver.quit()
        with urllib.request.urlopen(view.url + "favicon.svg", timeout=10) as answer:
            assert answer.headers["Content-Type"] == "image/svg+xml"
            assert answer.read().startswith(b"<svg")


def test_camera_buttons_post_camera_commands_to_say(tmp_path):
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    hub = _busy_hub()
    with LiveViewServer(hub) as view:
        driver = _chrome()
        try:
            driver.get(view.url)
            wait = WebDriverWait(driver, 20)
            wait.until(lambda d: d.find_element(By.ID, "scene").is_displayed())
            options = [o.text for o in Select(driver.find_element(By.ID, "catalogue")).options]
            assert "book" not in options and "cup" not in options and "paint can" in options
            Select(driver.find_element(By.ID, "catalogue")).select_by_visible_text("bottle")
            driver.find_element(By.CSS_SELECTOR, '#scene [data-command="put"]').click()
            rows = driver.find_elements(By.CSS_SELECTOR, "#inview li")
            assert [r.find_element(By.TAG_NAME, "strong").text for r in rows] == ["book", "cup"]
            rows[1].find_element(By.CSS_SELECTOR, 'button[title="move left"]').click()
            rows[0].find_element(By.CSS_SELECTOR, 'button[title="turn right by 30 degrees"]').click()
            rows[1].find_element(By.CSS_SELECTOR, 'button[title="take it away"]').click()
            driver.find_element(By.CSS_SELECTOR, '#scene [data-command="clear"]').click()
            got = []
            deadline = time.monotonic() + 10
            while len(got) < 5 and time.monotonic() < deadline:
                try:
                    got.append(hub.inbox.get(timeout=0.5))
                except Exception:
                    pass
            assert got == [":put bottle", ":move cup left", ":turn book 30", ":take cup", ":clear"]
            # Once the camera reports the new scene, the buttons follow it.
            hub.publish(Event(Stage.CAMERA, "scene", {"drivable": True, "catalogue": list(CATALOG),
                                                      "objects": []}))
            wait.until(lambda d: "The view is empty" in d.find_element(By.ID, "inview").text)
            hub.publish(Event(Stage.CAMERA, "scene", {"drivable": False, "catalogue": [],
                                                      "objects": []}))
            wait.until(lambda d: not d.find_element(By.ID, "scene").is_displayed())
        finally:
            driver.quit()
    assert json.loads(json.dumps(hub.snapshot()["scene"]))["drivable"] is False


def test_page_buttons_drive_the_rendered_camera_of_a_running_agent(tmp_path):
    """End to end: a button on the page, POST /say, the run loop, the scene, the next frame's
    labels on the page, and the agent never hearing the command."""
    import threading

    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    from kille_voice.live.session import LiveSession, RunSettings

    read_end, write_end = os.pipe()
    stdin, typed = os.fdopen(read_end, "r"), os.fdopen(write_end, "w")
    out = io.StringIO()
    session = LiveSession(RunSettings(camera="synthetic", db=tmp_path / "k.sqlite3", port=0,
                                      demo="never", speech=False), stdin=stdin, out=out)
    result = {}
    runner = threading.Thread(target=lambda: result.setdefault("rc", session.run()))
    runner.start()
    driver = None
    try:
        deadline = time.monotonic() + 60
        while session.web_url is None or session.camera is None or not session.camera.frames:
            assert time.monotonic() < deadline, "the live agent did not start"
            time.sleep(0.1)
        driver = _chrome()
        driver.get(session.web_url)
        wait = WebDriverWait(driver, 30)
        wait.until(lambda d: d.find_element(By.ID, "scene").is_displayed())
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#labels li")) == 1)
        Select(driver.find_element(By.ID, "catalogue")).select_by_visible_text("cup")
        driver.find_element(By.CSS_SELECTOR, '#scene [data-command="put"]').click()
        wait.until(lambda d: "Put the cup in view" in d.find_element(By.ID, "transcript").text)
        wait.until(lambda d: len(d.find_elements(By.CSS_SELECTOR, "#labels li")) == 2)
        wait.until(lambda d: [r.text for r in d.find_elements(By.CSS_SELECTOR, "#inview strong")]
                   == ["cup", "book"])
        typed.write("goodbye\n")
        typed.flush()
        runner.join(timeout=30)
        assert result.get("rc") == 0
    finally:
        if driver is not None:
            driver.quit()
        session.stop.set()
        typed.close()
        runner.join(timeout=30)
    assert sorted(o.name for o in session.scene.objects) == ["book", "cup"]
    said = [t.utterance.text for t in session.agent.history if hasattr(t, "utterance")]
    assert said == ["goodbye"]
