"""The live page in real headless Chromium: names and sentences are text, never markup."""

from __future__ import annotations

import shutil

from kille_voice.messages import Event, Stage
from kille_voice.web.hub import LiveHub
from kille_voice.web.server import LiveViewServer

HOSTILE = '<img src=x onerror="window.pwned=1">'


def _chrome():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                "--disable-background-networking", "--no-first-run"):
        options.add_argument(arg)
    return webdriver.Chrome(options=options,
                            service=Service(shutil.which("chromedriver") or "/usr/bin/chromedriver"))


def test_hostile_names_and_sentences_are_shown_as_text():
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import WebDriverWait

    hub = LiveHub()
    hub.publish(Event(Stage.KNOWLEDGE, "knowledge", {
        "objects": [{"name": HOSTILE, "samples": 1}],
        "relation_samples": [{"relation": HOSTILE, "target": "a", "landmark": "b",
                              "vector": [10.0, 0.0, 5.0]}]}))
    with LiveViewServer(hub) as view:
        driver = _chrome()
        try:
            driver.get(view.url)
            wait = WebDriverWait(driver, 20)
            wait.until(lambda d: d.find_element(By.ID, "link").text == "stream: live")
            hub.publish(Event(Stage.DIALOGUE, "reply", {"text": HOSTILE, "act": "learned"}))
            hub.publish(Event(Stage.PERCEPTION, "recognition", {"regions": [
                {"ranked": [{"name": HOSTILE, "score": 0.5}], "verdict": "known"}]}))
            wait.until(lambda d: HOSTILE in d.find_element(By.ID, "transcript").text)
            assert HOSTILE in driver.find_element(By.ID, "objects").text
            assert HOSTILE in driver.find_element(By.ID, "legend").text
            wait.until(lambda d: HOSTILE in d.find_element(By.ID, "labels").text)
            assert driver.find_elements(By.CSS_SELECTOR, "#transcript img, #objects img, "
                                                         "#labels img, #legend img") == []
            assert driver.execute_script("return window.pwned === undefined")
            # The plot drew the sample (one circle) in its own coordinates.
            assert len(driver.find_elements(By.CSS_SELECTOR, "#plot circle")) == 1
        finally:
            driver.quit()
