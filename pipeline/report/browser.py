"""Opening report pages in headless Chromium, as the tests and bench/bench_report.py do (selenium + chromedriver;
Debian packages chromium and chromium-driver). WebGL without a GPU runs on SwiftShader."""
from __future__ import annotations

import shutil
import time

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--window-size=1400,1800")


class NoBrowser(RuntimeError):
    """selenium, Chromium or chromedriver is missing (the message says which and how to install it)."""


def headless_chromium(profile_dir: str, page_load_timeout_s: float = 300.0):
    """A selenium driver of a fresh headless Chromium profile in profile_dir, logging the console and the network."""
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError as err:
        raise NoBrowser(f"selenium is not installed (pip install -e '.[test]'): {err}") from err
    chromium, driver = shutil.which("chromium"), shutil.which("chromedriver")
    if not (chromium and driver):
        raise NoBrowser("Chromium is not installed (Debian: apt-get install chromium chromium-driver; "
                        "scripts/install.sh --test does it)")
    options = webdriver.ChromeOptions()
    options.binary_location = chromium
    for flag in (*CHROMIUM_FLAGS, f"--user-data-dir={profile_dir}"):
        options.add_argument(flag)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    browser = webdriver.Chrome(service=Service(driver), options=options)
    browser.set_page_load_timeout(page_load_timeout_s)
    return browser


def wait_plotted(browser, timeout_s: float = 300.0) -> str | None:
    """Wait until the loaded page has drawn its plots; returns 'yes', 'failed', or None (no plots, or timed out)."""
    deadline = time.time() + timeout_s
    while browser.find_elements("css selector", "script.ocmg-figure") and time.time() < deadline:
        state = browser.execute_script("return document.body.dataset.plotted || null")
        if state is not None:
            return state
        time.sleep(0.1)
    return None
