#!/usr/bin/python3
"""twinguard serve in a real browser: Debian's headless Chromium through python3-selenium.

Starts `twinguard serve SCENE --port 0` (a free port), opens the page, moves the kp_a slider
with the keyboard and checks that the running episode's controller took the value (on the page
and through /api/status), starts a 2 x 2 sweep from the Sweep tab and waits for its 4 heatmap
cells, loads a cell into the live run, opens the sweep's run folder in the Runs tab, takes
screenshots, and stops the server with Ctrl-C (exit 0).

  python3 tests/app/dashboard_browser_test.py BINARY [--scene SCENE] [--screenshots DIR] [--seconds S]

Exit 0 passed, 1 failed, 77 skipped (no Chromium, chromedriver or selenium here).
"""
import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

SKIP = 77


def fail(message):
    print("FAIL: " + message, flush=True)
    sys.exit(1)


def wait_for(what, predicate, limit_s=60.0, every_s=0.1):
    end = time.time() + limit_s
    while time.time() < end:
        value = predicate()
        if value:
            return value
        time.sleep(every_s)
    fail("timed out waiting for " + what)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--scene", default=None)
    ap.add_argument("--screenshots", default=None, help="folder for the screenshots (default: a temporary one)")
    ap.add_argument("--seconds", type=float, default=4.0, help="how long the live view is watched for its frame rate")
    ap.add_argument("--set", action="append", default=[], help="extra --set for the scene")
    args = ap.parse_args()

    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.options import Options
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.by import By
        from selenium.webdriver.common.keys import Keys
        from selenium.webdriver.support.ui import Select
    except ImportError as e:
        print("SKIP: python3-selenium is not installed (%s); bash scripts/quickstart.sh setup installs it" % e)
        return SKIP
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver_path = shutil.which("chromedriver")
    if not chromium or not driver_path:
        print("SKIP: chromium and chromium-driver are not installed; bash scripts/quickstart.sh setup installs them")
        return SKIP

    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    scene = args.scene or os.path.join(root, "scenes", "step_pole.lua")
    work = tempfile.mkdtemp(prefix="tg_dashboard_")
    shots = args.screenshots or work
    os.makedirs(shots, exist_ok=True)
    runs = os.path.join(work, "runs")
    cmd = [args.binary, "serve", scene, "--port", "0", "--runs", runs]
    if args.scene is None:
        cmd += ["--set", "duration=60"]
    for s in args.set:
        cmd += ["--set", s]
    log = open(os.path.join(work, "serve.log"), "w+")
    server = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)

    def server_log():
        log.flush()
        with open(log.name) as f:
            return f.read()

    def url_line():
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", server_log())
        if server.poll() is not None:
            fail("twinguard serve ended (exit %s):\n%s" % (server.returncode, server_log()))
        return m and m.group(0)

    base = wait_for("the server's address", url_line, 120.0)
    print("server at " + base, flush=True)

    def api(path, body=None):
        req = urllib.request.Request(base.rstrip("/") + path, data=None if body is None else json.dumps(body).encode(),
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=30) as r:
            return json.loads(r.read())

    opts = Options()
    opts.binary_location = chromium
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1500,1250",
              "--no-first-run", "--disable-extensions", "--disable-background-networking"):
        opts.add_argument(a)
    driver = webdriver.Chrome(service=Service(driver_path), options=opts)
    figures = {}
    try:
        driver.set_page_load_timeout(60)
        driver.get(base)
        status_el = driver.find_element(By.ID, "status")
        wait_for("the live run on the page", lambda: "state running" in status_el.text, 120.0)

        # The live view: frames shown by the page per second, with the run's own figures.
        rendered = api("/api/status")["render"] == "on"
        if rendered:
            wait_for("the first cell images", lambda: driver.execute_script("return window.tgStats.framesShown") >= 3, 60.0)
            n0 = driver.execute_script("return window.tgStats.framesShown")
            t0 = time.time()
            time.sleep(args.seconds)
            n1 = driver.execute_script("return window.tgStats.framesShown")
            figures["page_frames_per_s"] = (n1 - n0) / (time.time() - t0)
        st = api("/api/status")
        figures["server_view_fps"] = st.get("view_fps")
        figures["achieved_speed"] = st.get("achieved_speed")
        figures["frame_ms"] = st.get("frame_ms")

        # The kp_a slider, moved with the keyboard (End: its largest value), as a user would.
        episode = st["episode"]
        slider = driver.find_element(By.ID, "param-kp_a")
        slider.click()
        slider.send_keys(Keys.END)
        change = driver.find_element(By.ID, "change")
        wait_for("the page to show the change applied", lambda: "kp_a -> live" in change.text and "reached the controller" in change.text, 30.0)
        page_ms = wait_for("the page's own latency", lambda: driver.execute_script("return window.tgStats.lastLatencyMs"), 30.0)
        st = api("/api/status")
        kp = st["controller"]["tasks"]
        avoid = [t for name, t in kp.items() if name.startswith("avoid")]
        if not avoid:
            fail("no avoidance task in the running controller: %s" % kp)
        for t in avoid:
            if abs(t["kp"] - 2.0) > 1e-12:
                fail("the running controller's avoidance gain is %s, not 2 (the slider's end)" % t["kp"])
        if st["controller"]["episode"] != episode or st["last_change"]["applied"] != "live":
            fail("the change did not reach the same running episode: %s" % st["last_change"])
        figures["slider_to_controller_ms (server)"] = st["last_change"]["latency_ms"]
        figures["slider_to_page_ms (page, round trip)"] = page_ms
        if st.get("cameras", 0) > 0:
            # A camera's depth image beside the cell.
            driver.find_element(By.ID, "camera-on").click()
            wait_for("a camera's depth image", lambda: driver.execute_script(
                "const i = document.getElementById('camera'); return i.complete && i.naturalWidth > 0"), 30.0)
        time.sleep(1.0)  # a second of plots with the new gain
        driver.save_screenshot(os.path.join(shots, "dashboard_live.png"))

        # A 2 x 2 sweep from the Sweep tab.
        driver.find_element(By.ID, "tab-sweep").click()
        Select(driver.find_element(By.ID, "sw-name-0")).select_by_value("kp_a")
        Select(driver.find_element(By.ID, "sw-name-1")).select_by_value("d0_a")
        for field, value in (("sw-lo-0", "0.05"), ("sw-hi-0", "0.5"), ("sw-n-0", "2"), ("sw-lo-1", "0.3"), ("sw-hi-1", "0.6"),
                             ("sw-n-1", "2"), ("sw-threads", "2")):
            el = driver.find_element(By.ID, field)
            el.clear()
            el.send_keys(value)
        driver.find_element(By.ID, "sweep-start").click()
        t0 = time.time()
        wait_for("4 heatmap cells", lambda: len(driver.find_elements(By.CSS_SELECTOR, "#sweep-grid .cell.done")) == 4, 600.0, 0.25)
        figures["sweep_2x2_s"] = time.time() - t0
        wait_for("the sweep to finish", lambda: "finished" in driver.find_element(By.ID, "sweep-status").text, 60.0)
        driver.save_screenshot(os.path.join(shots, "dashboard_sweep.png"))
        sweep = api("/api/sweep")
        if sweep["state"] != "finished" or len(sweep["results"]) != 4:
            fail("the sweep: %s" % sweep)
        # A cell into the live run: the server applies it, then the page, once the change is
        # answered, shows the Live tab (the test waits for both before it goes to Runs).
        driver.find_elements(By.CSS_SELECTOR, "#sweep-grid .cell.done")[0].click()
        wait_for("the cell's parameters in the live run",
                 lambda: sorted(api("/api/status")["last_change"].get("names", [])) == ["d0_a", "kp_a"], 30.0)
        wait_for("the page back on the Live tab",
                 lambda: driver.execute_script("return document.getElementById('live').classList.contains('active')"), 30.0)
        # The sweep's folder in the Runs tab.
        driver.find_element(By.ID, "tab-runs").click()
        wait_for("the sweep's run folder", lambda: sweep["name"] in driver.find_element(By.ID, "run-a").text, 30.0)
        Select(driver.find_element(By.ID, "run-a")).select_by_value(sweep["name"])
        wait_for("the run folder's files", lambda: "sweep.csv" in driver.find_element(By.ID, "run-pane-a").text, 30.0)
        driver.save_screenshot(os.path.join(shots, "dashboard_runs.png"))
    finally:
        driver.quit()
        server.send_signal(signal.SIGINT)
        try:
            code = server.wait(timeout=60)
        except subprocess.TimeoutExpired:
            server.kill()
            fail("twinguard serve did not stop within 60 s of Ctrl-C")
    if code != 0:
        fail("twinguard serve exited %d after Ctrl-C:\n%s" % (code, server_log()))
    if "dashboard stopped" not in server_log():
        fail("no 'dashboard stopped' line:\n" + server_log())
    print("figures: " + json.dumps(figures), flush=True)
    print("screenshots in " + shots, flush=True)
    if not args.screenshots:
        shutil.rmtree(work, ignore_errors=True)
    print("PASS", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
