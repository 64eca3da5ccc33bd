#!/usr/bin/env python3
"""The monitor's device-timing tables in a real browser (headless Chromium through selenium,
as tests/browser does), read from the page as the user sees them.

  monitor_page.py URL OUT.json

Waits until the page has drawn the received-message table (the monitor sends the newest
device timing to a page when it connects), then writes the cells of both tables, row by
row, and any console error.
"""
import json
import sys

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.support.ui import WebDriverWait

url, out = sys.argv[1:3]
o = Options()
o.binary_location = "/usr/bin/chromium"
for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"):
    o.add_argument(a)
o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)
try:
    driver.set_page_load_timeout(300)
    driver.get(url)
    WebDriverWait(driver, 300, poll_frequency=0.5).until(
        lambda d: d.execute_script(
            "return !document.getElementById('device').hidden"
            " && document.querySelectorAll('#rx-messages tr').length > 1"),
        message="the device timing table")
    cells = driver.execute_script("""
        const t = (id) => [...document.querySelectorAll(`#${id} tr`)].map(
            (r) => [...r.children].map((c) => c.textContent));
        return {messages: t('rx-messages'), reactions: t('rx-reactions')};""")
    cells["errors"] = [e["message"] for e in driver.get_log("browser") if e["level"] == "SEVERE"]
finally:
    driver.quit()
with open(out, "w") as f:
    json.dump(cells, f)
print(f"monitor_page: {len(cells['messages']) - 1} message row(s), {len(cells['reactions'])} reaction row(s)")
