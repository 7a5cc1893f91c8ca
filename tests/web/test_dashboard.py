#!/usr/bin/python3
"""The dashboard in a real browser (headless Chromium through Selenium) against rigd + rig-sim.

    /usr/bin/python3 tests/web/test_dashboard.py --bin build --screenshot build/dashboard.png

Checks: the page loads without console errors; the axis positions follow a move on rig-sim;
the attitude plot gains points; a capture's result appears when it finishes; Stop stops the
table (the simulator's own state says so) and is recorded with the browser's address; the page
reconnects after rigd restarts; a page of another name that resolves to the rig (DNS rebinding,
through Chromium's --host-resolver-rules) is refused (421) and cannot open the WebSocket (403),
while a name listed in web.hostnames opens the dashboard; bound to a non-loopback address, a
request without the token is refused (HTTP and WebSocket) and one with it is served; a
procedure's prompt is shown with its text and picture's name, read-only ("answer with rigctl
confirm") without a token, where an answer sent over the page's WebSocket anyway is refused and
the header's Abort ends the run as aborted; on the token listener a browser without the token
(or with a wrong one) gets only the login page and cannot open the WebSocket, so the prompt stays
open, while the token's browser clicks Confirm and the run goes on to a pass (the session
records the answer via web), and the prompt's Abort ends the next run as aborted. Every wait has
a deadline. Exit 0 when all pass; the first failure is printed and exits 1.
"""
import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.error
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.options import Options
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

PROCEDURE = """name: dashboard-test
description: the dashboard's browser test (tests/web/test_dashboard.py)
setup:
  - drives: {on: true}
  - power: {on: true}
  - wait_ins: {until: aligned, timeout_s: 60}
main:
  - capture: {name: level, duration_s: 1, max_spread_deg: 1}
  - move: {axes: {inner: 170, middle: 0, outer: 0}, speed_dps: 8, accel_dps2: 20}
  - capture: {name: never, duration_s: 1, max_spread_deg: 1}
"""

PROMPT_PROCEDURE = """name: dashboard-prompt
description: the dashboard's prompt panel (tests/web/test_dashboard.py)
main:
  - prompt:
      text: "Turn the INS 180 deg on the plate, then confirm."
      picture: plate-turn.png
      timeout_s: 120
  - power: {on: true}                  # the run goes on after the answer
  - wait_ins: {until: booted, timeout_s: 30}
teardown:
  - power: {on: false}
"""

# A 1x1 PNG: the prompt's picture, which rigd checks is a PNG or a JPEG.
PNG_1X1 = bytes.fromhex(
    "89504e470d0a1a0a0000000d49484452000000010000000108060000001f15c489"
    "0000000d49444154789c6360000002000001e221bc330000000049454e44ae426082")


class Failure(Exception):
    pass


def check(condition, message):
    if not condition:
        raise Failure(message)


def wait_for(what, predicate, timeout):
    deadline = time.monotonic() + timeout
    last = None
    while time.monotonic() < deadline:
        try:
            last = predicate()
            if last:
                return last
        except Failure:
            raise
        except Exception as e:  # the page or a socket between two states
            last = e
        time.sleep(0.1)
    raise Failure(f"timed out after {timeout} s waiting for {what} (last: {last!r})")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def line_request(path, request):
    """One JSON line on a Unix socket (rigd's API or rig-sim's control), the answer parsed."""
    with socket.socket(socket.AF_UNIX) as s:
        s.settimeout(10)
        s.connect(path)
        s.sendall((json.dumps(request) + "\n").encode())
        data = b""
        while not data.endswith(b"\n"):
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
    return json.loads(data.split(b"\n")[0])


class Rig:
    def __init__(self, bindir, tmp):
        self.bin, self.tmp = bindir, tmp
        self.sim = self.rigd = None
        self.port = free_port()

    def start_sim(self):
        self.sim = subprocess.Popen(
            [os.path.join(self.bin, "bin", "rig-sim"), "--config",
             os.path.join(ROOT, "config/sim.yaml"), "--modbus-port", "0", "--can-port", "0",
             "--state-dir", os.path.join(self.tmp, "sim")],
            stdout=subprocess.PIPE, stderr=open(os.path.join(self.tmp, "sim.err"), "w"), text=True)
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            line = self.sim.stdout.readline()
            if line.startswith("rig-sim ready"):
                fields = dict(f.split("=", 1) for f in line.split()[2:])
                self.modbus = int(fields["modbus"].rsplit(":", 1)[1])
                self.can = int(fields["can"].rsplit(":", 1)[1])
                self.control = fields["control"]
                return
            if not line and self.sim.poll() is not None:
                break
        raise Failure("rig-sim did not start: see " + os.path.join(self.tmp, "sim.err"))

    def truth(self):
        reply = line_request(self.control, {"cmd": "state"})
        return reply["result"]["table"]

    def start_rigd(self, web):
        with open(os.path.join(ROOT, "config/rig-sim.yaml")) as f:
            text = f.read()
        text = text.replace("profile: tables/", "profile: " + os.path.join(ROOT, "config/tables/"))
        text = text.replace("port: 1502", f"port: {self.modbus}")
        text = text.replace("port: 29536", f"port: {self.can}")
        text = text.replace("dir: ../sessions", "dir: " + os.path.join(self.tmp, "sessions"))
        text += "web: " + web + "\n"
        text += "procedure_dirs: [" + self.tmp + "]\n"  # the test writes its procedure there
        cfg = os.path.join(self.tmp, "rigd.yaml")
        with open(cfg, "w") as f:
            f.write(text)
        self.socket = os.path.join(self.tmp, "rigd.sock")
        self.rigd_log = os.path.join(self.tmp, "rigd.err")
        self.rigd = subprocess.Popen(
            [os.path.join(self.bin, "bin", "rigd"), "--config", cfg, "--socket",
             self.socket, "--log-level", "info"],
            stdout=subprocess.DEVNULL, stderr=open(self.rigd_log, "a"))

        def up():
            check(self.rigd.poll() is None, "rigd exited: see " + self.rigd_log)
            st = self.api("status")
            return st.get("result", {}).get("table", {}).get("connected")
        wait_for("rigd with the table connected", up, 30)

    def stop_rigd(self):
        if self.rigd and self.rigd.poll() is None:
            self.rigd.send_signal(signal.SIGTERM)
            try:
                self.rigd.wait(15)
            except subprocess.TimeoutExpired:
                self.rigd.kill()
                self.rigd.wait()

    def api(self, method, params=None):
        return line_request(self.socket, {"jsonrpc": "2.0", "id": 1, "method": method,
                                          "params": params or {}})

    def close(self):
        self.stop_rigd()
        if self.sim and self.sim.poll() is None:
            self.sim.terminate()
            try:
                self.sim.wait(10)
            except subprocess.TimeoutExpired:
                self.sim.kill()


def browser(*extra):
    o = Options()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
              "--window-size=1400,1000", "--no-first-run", "--disable-extensions") + extra:
        o.add_argument(a)
    o.binary_location = shutil.which("chromium") or "/usr/bin/chromium"
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service(shutil.which("chromedriver") or
                                            "/usr/bin/chromedriver"), options=o)


def console_errors(driver):
    return [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]


def page_axis(driver, axis):
    # Read in the page in one step: the rows are replaced several times a second.
    return float(driver.execute_script(
        "const c = document.querySelector(`#axes tr[data-axis='${arguments[0]}'] td.position`);"
        "return c ? c.textContent : 'nan';", axis))


def plot_points(driver):
    return int(driver.find_element(By.ID, "plot").get_attribute("data-points"))


def run_prompt(rig, tmp):
    """Starts the prompt procedure; returns its session id."""
    proc = os.path.join(tmp, "dashboard-prompt.yaml")
    with open(proc, "w") as f:
        f.write(PROMPT_PROCEDURE)
    with open(os.path.join(tmp, "plate-turn.png"), "wb") as f:
        f.write(PNG_1X1)
    started = rig.api("procedure.run", {"path": proc})
    check("result" in started, f"procedure.run of the prompt failed: {started}")
    wait_for("the prompt to open", lambda: (rig.api("procedure.prompt").get("result") or {})
             .get("prompt_id"), 30)
    return started["result"]["session"]


def shown_prompt(driver):
    panel = driver.find_element(By.ID, "prompt-panel")
    return panel.is_displayed() and "Turn the INS 180 deg" in panel.text


def open_prompt_id(rig):
    return (rig.api("procedure.prompt").get("result") or {}).get("prompt_id")


def ended(rig, session):
    """The session's result once its run has ended (None while it runs)."""
    if rig.api("procedure.status")["result"].get("running"):
        return None
    return rig.api("sessions.show", {"id": session}).get("result")


def check_prompt_shown(driver):
    wait_for("the prompt in the page", lambda: shown_prompt(driver), 10)
    text = driver.find_element(By.ID, "prompt-text").text
    check(text == "Turn the INS 180 deg on the plate, then confirm.",
          f"the prompt's text in the page: {text!r}")
    picture = driver.find_element(By.ID, "prompt-picture")
    check(picture.is_displayed() and "plate-turn.png" in picture.text,
          f"the prompt's picture is not named: {picture.text!r}")


# An answer sent over a WebSocket the page opens itself: what a page without the buttons, or a
# script on the rig's computer, would try. Resolves with the reply, or "error".
ANSWER_FROM_PAGE = """
    const done = arguments[arguments.length - 1];
    const ws = new WebSocket("ws://" + location.host + "/ws");
    ws.onopen = () => ws.send(JSON.stringify({jsonrpc: "2.0", id: 1, method: "procedure.answer",
                                              params: {prompt_id: arguments[0],
                                                       answer: "confirm"}}));
    ws.onmessage = (e) => { const m = JSON.parse(e.data); if (m.id === 1) { done(e.data);
                                                                            ws.close(); } };
    ws.onerror = () => done("error");"""


def run(args):
    tmp = tempfile.mkdtemp(prefix="rig-web-test.")
    rig = Rig(os.path.abspath(args.bin), tmp)
    driver = None
    try:
        rig.start_sim()
        rig.start_rigd(f"{{listen: 127.0.0.1:{rig.port}}}")
        url = f"http://127.0.0.1:{rig.port}/"
        driver = browser()
        driver.get(url)
        wait_for("the page's WebSocket", lambda: driver.find_element(By.TAG_NAME, "body")
                 .get_attribute("data-connected") == "true", 15)
        wait_for("the axes in the page", lambda: driver.find_elements(By.CSS_SELECTOR,
                                                                       "#axes tbody tr"), 10)
        time.sleep(1.0)  # a few status rounds: errors of the running page show up too
        errors = console_errors(driver)
        check(not errors, f"console errors on load: {errors}")
        print("ok: the page loads without console errors")

        proc = os.path.join(tmp, "dashboard-test.yaml")
        with open(proc, "w") as f:
            f.write(PROCEDURE)
        started = rig.api("procedure.run", {"path": proc})
        check("result" in started, f"procedure.run failed: {started}")

        wait_for("a capture's result in the page", lambda: "level" in
                 driver.find_element(By.ID, "captures").text, 90)
        print("ok: the capture's result appears when it finishes")
        n0 = plot_points(driver)
        wait_for("the plot to gain points", lambda: plot_points(driver) > n0 + 10, 10)
        print(f"ok: the attitude plot gains points ({n0} -> {plot_points(driver)})")

        def follows():
            truth = next(a for a in rig.truth()["axes"] if a["axis"] == "inner")["position_deg"]
            shown = page_axis(driver, "inner")
            return truth > 10 and abs(shown - truth) < 3 and shown > 10
        wait_for("the page's inner axis to follow the move", follows, 40)
        first = page_axis(driver, "inner")
        wait_for("the page's inner axis to keep following", lambda: page_axis(driver, "inner") >
                 first + 2, 10)
        print(f"ok: the axis positions follow the move ({first:.1f} -> "
              f"{page_axis(driver, 'inner'):.1f} deg)")
        text = driver.find_element(By.ID, "procedure").text
        check("dashboard-test" in text and "left" in text, f"no procedure progress shown: {text}")
        if args.screenshot:
            os.makedirs(os.path.dirname(os.path.abspath(args.screenshot)), exist_ok=True)
            driver.save_screenshot(args.screenshot)
            print("ok: screenshot " + args.screenshot)

        driver.find_element(By.ID, "stop").click()
        wait_for("the simulator's table to stop", lambda: rig.truth()["all_stopped"], 15)
        stopped_at = next(a for a in rig.truth()["axes"] if a["axis"] == "inner")["position_deg"]
        check(stopped_at < 160, f"the table reached {stopped_at} deg: Stop did not stop it")
        time.sleep(0.5)
        still = next(a for a in rig.truth()["axes"] if a["axis"] == "inner")["position_deg"]
        check(abs(still - stopped_at) < 0.05, f"the table moves on after Stop ({stopped_at} -> "
              f"{still})")
        reason = rig.api("status")["result"]["supervisor"]["last_stop_reason"] or ""
        check("web 127.0.0.1:" in reason, f"the stop is not recorded with the browser's address: "
              f"{reason!r}")
        wait_for("the run to end aborted", lambda: not rig.api("procedure.status")["result"]
                 .get("running"), 30)
        print(f"ok: Stop stops the table at {stopped_at:.2f} deg ({reason})")
        session = started["result"]["session"]
        wait_for("the session in the sessions table", lambda: session in
                 driver.find_element(By.ID, "sessions").text and "aborted" in
                 driver.find_element(By.ID, "sessions").text, 10)
        print("ok: the sessions table (the latest 50, sessions.list's page) shows the run")

        refused = driver.execute_async_script("""
            const done = arguments[arguments.length - 1];
            const ws = new WebSocket("ws://" + location.host + "/ws");
            ws.onopen = () => ws.send(JSON.stringify({jsonrpc: "2.0", id: 1, method: "table.move",
                                                      params: {axes: {inner: 1, outer: 0}}}));
            ws.onmessage = (e) => { done(e.data); ws.close(); };
            ws.onerror = () => done("error");""")
        check('"error"' in refused and "read-only" in refused,
              f"a motion method over the dashboard's WebSocket was not refused: {refused}")
        print("ok: motion methods are refused on the dashboard's WebSocket")

        rig.stop_rigd()
        wait_for("the page to notice rigd went away", lambda: driver.find_element(
            By.TAG_NAME, "body").get_attribute("data-connected") == "false", 10)
        rig.start_rigd(f"{{listen: 127.0.0.1:{rig.port}}}")
        wait_for("the page to reconnect", lambda: driver.find_element(
            By.TAG_NAME, "body").get_attribute("data-connected") == "true", 20)
        n1 = plot_points(driver)
        wait_for("status after the reconnect", lambda: driver.find_element(
            By.ID, "verdict").text != "–", 5)
        print(f"ok: the page reconnects after rigd restarts (plot kept {n1} points)")

        session = run_prompt(rig, tmp)
        check_prompt_shown(driver)
        panel = driver.find_element(By.ID, "prompt-panel").text
        check("answer with rigctl confirm" in panel, f"no read-only note without a token: {panel!r}")
        check(not driver.find_element(By.ID, "prompt-confirm").is_enabled(),
              "Confirm is enabled on a dashboard without a token")
        check(not driver.find_element(By.ID, "prompt-abort").is_enabled(),
              "the prompt's Abort is enabled on a dashboard without a token")
        prompt_id = open_prompt_id(rig)
        said = driver.execute_async_script(ANSWER_FROM_PAGE, prompt_id)
        check('"error"' in said and "answer with rigctl confirm on the rig's computer" in said,
              f"an answer over the page's WebSocket without a token was not refused: {said}")
        check(open_prompt_id(rig) == prompt_id, "the refused answer closed the prompt")
        print("ok: without a token the prompt is shown read-only (answer with rigctl confirm), "
              "and an answer sent anyway is refused")
        driver.find_element(By.ID, "abort").click()
        wait_for("the prompt to close in the page", lambda: not driver.find_element(
            By.ID, "prompt-panel").is_displayed(), 10)
        result = wait_for("the prompt's run to end", lambda: ended(rig, session), 30)
        check(result["outcome"] == "aborted" and not result.get("prompts"),
              f"the header's Abort during a prompt: outcome {result['outcome']}, prompts "
              f"{result.get('prompts')}")
        print("ok: the header's Abort during a prompt ends the run as aborted")
        driver.quit()
        driver = None

        # DNS rebinding: rebind.localtest resolves to 127.0.0.1 in this browser, as an attacker's
        # name would after its DNS answer changed. Its page reaches the listener with its own
        # Host and Origin; rig-pc.localtest is a name the rig is told about (web.hostnames).
        driver = browser("--host-resolver-rules=MAP rebind.localtest 127.0.0.1, "
                         "MAP rig-pc.localtest 127.0.0.1")
        ws_from_page = """
            const done = arguments[arguments.length - 1];
            const ws = new WebSocket(arguments[0]);
            ws.onopen = () => { done("open"); ws.close(); };
            ws.onerror = () => done("error");"""
        driver.get(f"http://rebind.localtest:{rig.port}/")
        body = driver.find_element(By.TAG_NAME, "body").text
        check("this dashboard answers to Host" in body and "rebind.localtest" in body,
              f"the rebinding page was served: {body[:200]!r}")
        for target in (f"ws://rebind.localtest:{rig.port}/ws", f"ws://127.0.0.1:{rig.port}/ws"):
            said = driver.execute_async_script(ws_from_page, target)
            check(said == "error", f"a WebSocket from the rebinding page to {target}: {said}")
        print("ok: a rebinding page gets 421 and cannot open the WebSocket (Host and Origin)")
        rig.stop_rigd()
        rig.start_rigd(f"{{listen: 127.0.0.1:{rig.port}, hostnames: [rig-pc.localtest]}}")
        driver.get(f"http://rig-pc.localtest:{rig.port}/")
        wait_for("the page's WebSocket by the listed name", lambda: driver.find_element(
            By.TAG_NAME, "body").get_attribute("data-connected") == "true", 15)
        driver.get(f"http://rebind.localtest:{rig.port}/")
        said = driver.execute_async_script(ws_from_page, f"ws://rig-pc.localtest:{rig.port}/ws")
        check(said == "error", f"the rebinding page opened the listed name's WebSocket: {said}")
        print("ok: a name in web.hostnames opens the dashboard; other pages still may not")
        driver.quit()
        driver = None

        rig.stop_rigd()
        token = "0123456789abcdef-dashboard-token"
        token_file = os.path.join(tmp, "web-token")
        with open(token_file, "w") as f:
            f.write(token + "\n")
        os.chmod(token_file, 0o640)
        rig.start_rigd(f"{{listen: 0.0.0.0:{rig.port}, token_file: {token_file}}}")
        for path in ("/", "/dashboard.js", "/ws"):
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{rig.port}{path}", timeout=5)
                raise Failure(f"{path} was served without the token on 0.0.0.0")
            except urllib.error.HTTPError as e:
                check(e.code == 401, f"{path} without the token: HTTP {e.code}, wanted 401")
        req = urllib.request.Request(f"http://127.0.0.1:{rig.port}/",
                                     headers={"Authorization": "Bearer " + token})
        with urllib.request.urlopen(req, timeout=5) as r:
            check(r.status == 200 and b"rig dashboard" in r.read(), "the token did not open /")
        req = urllib.request.Request(f"http://127.0.0.1:{rig.port}/",
                                     headers={"Cookie": "rig_token=" + token})
        with urllib.request.urlopen(req, timeout=5) as r:
            check(r.status == 200, "the token cookie did not open /")
        print("ok: on 0.0.0.0 a request without the token is refused (401), with it served")

        driver = browser()
        driver.get(f"http://127.0.0.1:{rig.port}/login")
        driver.find_element(By.NAME, "token").send_keys(token)
        driver.find_element(By.CSS_SELECTOR, "button[type=submit]").click()
        wait_for("the page's WebSocket with the token (the /login form's cookie)",
                 lambda: driver.find_element(By.TAG_NAME, "body")
                 .get_attribute("data-connected") == "true", 15)
        console_errors(driver)  # the log so far (the login page's): only the dashboard's count
        session = run_prompt(rig, tmp)
        check_prompt_shown(driver)
        wait_for("Confirm to be enabled", lambda: driver.find_element(
            By.ID, "prompt-confirm").is_enabled(), 5)

        # A second browser without the token, then with a wrong one: the login page only.
        prompt_id = open_prompt_id(rig)
        stranger = browser()
        try:
            stranger.get(f"http://127.0.0.1:{rig.port}/")
            body = stranger.find_element(By.TAG_NAME, "body").text
            check("needs the token" in body and not stranger.find_elements(By.ID, "prompt-panel"),
                  f"a browser without the token was served more than the login page: {body!r}")
            said = stranger.execute_async_script(ANSWER_FROM_PAGE, prompt_id)
            check(said == "error", f"a browser without the token opened the WebSocket: {said}")
            stranger.get(f"http://127.0.0.1:{rig.port}/login")
            stranger.find_element(By.NAME, "token").send_keys("not-the-token")
            stranger.find_element(By.CSS_SELECTOR, "button[type=submit]").click()
            wait_for("the login page again after a wrong token", lambda: "needs the token" in
                     stranger.find_element(By.TAG_NAME, "body").text, 10)
            said = stranger.execute_async_script(ANSWER_FROM_PAGE, prompt_id)
            check(said == "error", f"a browser with a wrong token opened the WebSocket: {said}")
        finally:
            stranger.quit()
        check(open_prompt_id(rig) == prompt_id, "the prompt closed without the token's answer")
        print("ok: on the token listener a browser without the token (or a wrong one) gets the "
              "login page and cannot answer; the prompt stays open")
        driver.find_element(By.ID, "prompt-note").send_keys("turned by the browser test")
        driver.find_element(By.ID, "prompt-confirm").click()
        result = wait_for("the prompt's run to end", lambda: ended(rig, session), 60)
        check(result["outcome"] == "pass", f"the run after the browser's confirm: "
              f"{result['outcome']} ({result.get('reason')})")
        steps = [(s["name"], s["outcome"]) for s in result["steps"]]
        after = steps[[n.startswith("prompt") for n, _ in steps].index(True) + 1:]
        check(("power on", "pass") in after and all(o == "pass" for _, o in after),
              f"the steps after the prompt: {after}")
        answer = result["prompts"][0]
        check(answer["answer"] == "confirm" and answer["via"] == "web" and
              "dashboard, web 127.0.0.1:" in answer["by"] and
              answer["note"] == "turned by the browser test",
              f"the session's answer is not the browser's confirm: {answer}")
        wait_for("the prompt to close in the page", lambda: not driver.find_element(
            By.ID, "prompt-panel").is_displayed(), 10)
        check(not console_errors(driver), f"console errors: {console_errors(driver)}")
        print(f"ok: on the token listener Confirm confirms the prompt ({answer['by']}, via web) "
              f"and the run goes on to a pass ({len(after)} steps)")

        session = run_prompt(rig, tmp)
        check_prompt_shown(driver)
        wait_for("the prompt's Abort to be enabled", lambda: driver.find_element(
            By.ID, "prompt-abort").is_enabled(), 5)
        driver.find_element(By.ID, "prompt-abort").click()
        result = wait_for("the prompt's run to end", lambda: ended(rig, session), 30)
        answer = (result.get("prompts") or [{}])[0]
        check(result["outcome"] == "aborted" and answer.get("answer") == "abort" and
              answer.get("via") == "web", f"the prompt's Abort in the browser: outcome "
              f"{result['outcome']}, answer {answer}")
        print("ok: the prompt's Abort in the browser ends the run as aborted (answer recorded)")
        return 0
    except Failure as e:
        print("FAIL: " + str(e))
        for name in ("rigd.err", "sim.err"):
            p = os.path.join(tmp, name)
            if os.path.exists(p):
                print(f"--- last lines of {name}:")
                with open(p) as f:
                    print("".join(f.readlines()[-25:]))
        return 1
    finally:
        if driver:
            driver.quit()
        rig.close()
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", required=True, help="the build directory (rig-sim, rigd)")
    ap.add_argument("--screenshot", help="write a PNG of the page during the move here")
    ap.add_argument("--keep", action="store_true", help="keep the temporary directory")
    sys.exit(run(ap.parse_args()))


if __name__ == "__main__":
    main()
