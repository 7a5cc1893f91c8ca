#!/usr/bin/python3
"""Opens a certificate in Debian's Chromium (Selenium + chromedriver) and checks it.

  /usr/bin/python3 check_certificate.py CERT.html CERT.pdf SESSION_DIR

Checks: the page loads with no console error; every capture of result.json has its three plots
(roll, pitch, heading), and the line of each holds as many points as the capture's CSV has
samples (counted in the rendered SVG path, not in the page's data); the method and verification
plots hold one point per method or check observing the axis; the page has every item of the
certificate; the PDF has one page per sheet of the page (pdfinfo). Exit 0 when all hold; each
failure is printed.

  /usr/bin/python3 check_certificate.py --drift DRIFT.html HISTORY.json DRIFT.json

The drift page of `rigctl history SERIAL --drift --html` (HISTORY.json: `rigctl history SERIAL
--json`, DRIFT.json: `rigctl history SERIAL --drift --json`): loads with no console error, one
plot per axis holding one as-found point per record with a result on that axis, one as-left
point per record that left a set, and a red ring per calibration whose drift on that axis is
beyond its bound (counted in the rendered SVG).
"""
import csv
import json
import os
import re
import subprocess
import sys

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

failures = []


def check(cond, what):
    if not cond:
        failures.append(what)


def open_page(html):
    """Chromium with the page loaded, its console checked and its plots drawn."""
    options = webdriver.ChromeOptions()
    options.binary_location = os.environ.get("RIG_CHROMIUM", "/usr/bin/chromium")
    for arg in ["--headless", "--disable-gpu", "--no-first-run"] + (
            ["--no-sandbox"] if os.geteuid() == 0 else []):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=options)
    driver.get("file://" + os.path.abspath(html))
    errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    check(not errors, "console errors: %s" % errors)
    check(driver.execute_script("return document.body.dataset.plotted") == "true",
          "the plotting script did not finish")
    return driver


def check_drift(html, history_json, drift_json):
    with open(history_json) as f:
        history = json.load(f)
    with open(drift_json) as f:
        drifts = json.load(f)
    driver = open_page(html)
    try:
        plots = driver.execute_script("""
          return [...document.querySelectorAll('div.plot[data-kind="drift"]')].map(div => ({
            axis: div.dataset.axis,
            found: div.querySelectorAll('g.as-found circle').length,
            left: div.querySelectorAll('g.as-left circle').length,
            flagged: div.querySelectorAll('g.flagged circle').length,
            bound: div.querySelectorAll('g.drift-bound line').length}));""")
    finally:
        driver.quit()
    for axis in ["roll", "pitch", "yaw"]:
        found = sum(1 for r in history if r["misalignment_deg"].get(axis) is not None)
        left = sum(1 for r in history if (r["as_left"] or {}).get(axis) is not None)
        compared = [d for d in drifts if d["drift_deg"].get(axis) is not None]
        flagged = sum(1 for d in compared if abs(d["drift_deg"][axis]) > d["bound_deg"][axis])
        mine = [p for p in plots if p["axis"] == axis]
        want = {"axis": axis, "found": found, "left": left, "flagged": flagged,
                "bound": len(compared)}
        check(mine == ([want] if found or left else []),
              "drift plot %s: %s, expected %s" % (axis, mine, want))
    check(len(history) > 0 and any(d["flagged"] for d in drifts) == any(
        p["flagged"] for p in plots), "flagged points: %s against %s" % (plots, drifts))
    for f in failures:
        print("FAIL:", f)
    print("%d drift plots, %d records, %d failures" % (len(plots), len(history), len(failures)))
    sys.exit(1 if failures else 0)


if sys.argv[1] == "--drift":
    check_drift(*sys.argv[2:5])

html, pdf, session = sys.argv[1:4]
driver = open_page(html)
try:
    # Points of every plot, from the rendered SVG: the vertices of the line path, or the dots.
    plots = driver.execute_script("""
      return [...document.querySelectorAll('div.plot')].map(div => {
        const line = div.querySelector('g[aria-label="line"] path');
        const dots = div.querySelectorAll('g[aria-label="dot"] circle');
        const d = line ? line.getAttribute('d') : '';
        return {kind: div.dataset.kind, capture: div.dataset.capture || null, axis: div.dataset.axis,
                vertices: (d.match(/[ML]/g) || []).length, dots: dots.length,
                svg: div.querySelector('svg') !== null};
      });""")
    text = driver.execute_script("return document.body.innerText")
    sheets = driver.execute_script("return document.querySelectorAll('section.sheet').length")
finally:
    driver.quit()

with open(os.path.join(session, "result.json")) as f:
    result = json.load(f)
for capture in result["captures"]:
    name = capture["name"]
    with open(os.path.join(session, "captures", name + ".csv")) as f:
        rows = sum(1 for _ in csv.DictReader(f))
    mine = [p for p in plots if p["kind"] == "capture" and p["capture"] == name]
    check(sorted(p["axis"] for p in mine) == ["heading", "pitch", "roll"],
          "capture %s: plots %s" % (name, [p["axis"] for p in mine]))
    for p in mine:
        check(p["svg"] and p["vertices"] == rows,
              "capture %s %s: %d points plotted, the CSV has %d samples"
              % (name, p["axis"], p["vertices"], rows))
for axis in ["roll", "pitch", "yaw"]:
    methods = [m for m in result["methods"].values() if m["misalignment_deg"].get(axis) is not None]
    plotted = [p for p in plots if p["kind"] == "methods" and p["axis"] == axis]
    check(len(plotted) == (1 if methods else 0) and all(p["dots"] == len(methods) for p in plotted),
          "method plot %s: %s, %d methods" % (axis, plotted, len(methods)))
    checks = (result.get("verify") or {}).get("checks", [])
    plotted = [p for p in plots if p["kind"] == "verify" and p["axis"] == axis]
    check(len(plotted) == (1 if checks else 0) and all(p["dots"] == len(checks) for p in plotted),
          "verify plot %s: %s, %d checks" % (axis, plotted, len(checks)))

for item in ["Certificate id", "CAL-" + os.path.basename(os.path.normpath(session)),
             "Serial number", str(result["ins"]["serial"]), "Rig id", "Rate table (reference)",
             "Its calibration due", "Procedure SHA-256", "Started (UTC)", "Finished (UTC)",
             "Operator", "Expanded uncertainty U (k = 2)", "Uncertainty budget",
             "accelerometer bias", "gyro bias", "noise", "table pose", "As found", "As left",
             "Decision rule: simple acceptance", "tolerance", "Software version",
             "Manifest (MANIFEST.sha256) SHA-256"]:
    check(item in text, "the page lacks '%s'" % item)
digest = re.search(r"Manifest \(MANIFEST.sha256\) SHA-256\s+([0-9a-f]{64})", text)
if digest:
    import hashlib
    with open(os.path.join(session, "MANIFEST.sha256"), "rb") as f:
        check(digest.group(1) == hashlib.sha256(f.read()).hexdigest(), "manifest digest differs")
else:
    check(False, "no manifest digest on the page")

check(os.path.getsize(pdf) > 0, "the PDF is empty")
info = subprocess.run(["pdfinfo", pdf], capture_output=True, text=True)
pages = re.search(r"^Pages:\s+(\d+)", info.stdout, re.M)
check(pages and int(pages.group(1)) == sheets,
      "the PDF has %s pages, the page %d sheets (a sheet overflows its A4 page?)"
      % (pages.group(1) if pages else "no", sheets))

for f in failures:
    print("FAIL:", f)
print("%d plots, %d sheets, %d failures" % (len(plots), sheets, len(failures)))
sys.exit(1 if failures else 0)
