#!/usr/bin/env python3
"""Opens a run's report.html in headless Chromium through the DevTools protocol and checks it
as a reader would use it: the page loads from disk with no console error or exception, the
first tree's root expands on a click into exactly the children the page embeds for it, one of
those expands in turn, and a screenshot of the explorer is written.

usage: check_report.py REPORT.html SCREENSHOT.png   (exit 0: all checks held)
"""
import base64, json, os, shutil, signal, subprocess, sys, tempfile, time, urllib.request
from pathlib import Path

import websocket  # websocket-client


def chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    sys.exit("check_report: no chromium on PATH (.ci/run installs Debian's `chromium`)")


class Page:
    """One tab, spoken to over its DevTools websocket; events are kept as they arrive."""

    def __init__(self, ws_url):
        self.ws = websocket.create_connection(ws_url, timeout=60)
        self.next_id = 0
        self.events = []

    def call(self, method, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            message = json.loads(self.ws.recv())
            if message.get("id") == self.next_id:
                if "error" in message:
                    sys.exit(f"check_report: {method}: {message['error']}")
                return message.get("result", {})
            self.events.append(message)

    def wait_for(self, method, seconds=60):
        deadline = time.time() + seconds
        while time.time() < deadline:
            if any(e.get("method") == method for e in self.events):
                return
            self.events.append(json.loads(self.ws.recv()))
        sys.exit(f"check_report: no {method} within {seconds} s")

    def evaluate(self, expression):
        result = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in result:
            sys.exit(f"check_report: script failed: {result['exceptionDetails']}")
        return result["result"].get("value")

    def errors(self):
        found = []
        for e in self.events:
            method, params = e.get("method"), e.get("params", {})
            if method == "Runtime.exceptionThrown":
                found.append("exception: " + json.dumps(params["exceptionDetails"])[:400])
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                found.append("console.error: " + json.dumps(params.get("args"))[:400])
            elif method == "Log.entryAdded" and params["entry"].get("level") == "error":
                found.append("log: " + params["entry"].get("text", "")[:400])
        return found


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    report, screenshot = Path(sys.argv[1]).resolve(), Path(sys.argv[2])
    if not report.is_file():
        sys.exit(f"check_report: {report}: no such file")
    profile = tempfile.mkdtemp(prefix="tenon-chromium-")
    browser = subprocess.Popen(
        [chromium(), "--headless=new", "--no-sandbox", "--disable-gpu", "--no-first-run", "--no-default-browser-check",
         "--remote-debugging-port=0", "--remote-allow-origins=*", f"--user-data-dir={profile}", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        port_file = Path(profile) / "DevToolsActivePort"
        for _ in range(600):
            if port_file.exists() and port_file.read_text().count("\n") >= 1:
                break
            time.sleep(0.1)
        else:
            sys.exit("check_report: chromium did not open its DevTools port within 60 s")
        port = port_file.read_text().split("\n")[0]
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
        tab = next(t for t in targets if t.get("type") == "page")
        page = Page(tab["webSocketDebuggerUrl"])
        for domain in ("Page", "Runtime", "Log"):
            page.call(f"{domain}.enable")
        page.call("Emulation.setDeviceMetricsOverride", width=1400, height=1100, deviceScaleFactor=1, mobile=False)
        page.call("Page.navigate", url=report.as_uri())
        page.wait_for("Page.loadEventFired")

        facts = page.evaluate("""(() => {
            const data = JSON.parse(document.getElementById('tree-data').textContent);
            const host = document.querySelector('.explorer');
            if (!host) return {trees: data.length};
            const tree = data[Number(host.dataset.tree)];
            const root = tree.nodes.find(n => n.parent === null);
            const expected = tree.nodes.filter(n => n.parent === root.id).length;
            const before = host.querySelectorAll('.node').length;
            host.querySelector(':scope > .node > .head > .toggle').click();
            const kids = host.querySelectorAll(':scope > .node > .children > .node');
            const first = kids[0];
            let grandchildren = 0;
            if (first) {
                first.querySelector(':scope > .head > .toggle').click();
                grandchildren = first.querySelectorAll(':scope > .children > .node').length;
            }
            host.closest('section').scrollIntoView();
            return {trees: data.length, tree: tree.name, nodes: tree.nodes.length, total: tree.total, before, expected,
                    shown: kids.length, grandchildren, tables: document.querySelectorAll('table').length,
                    figures: document.querySelectorAll('figure svg').length,
                    open: host.querySelectorAll('.node.open').length,
                    external: [...document.querySelectorAll('[src],[href]')].map(e => e.getAttribute('src') || e.getAttribute('href'))
                              .filter(u => /^(https?:)?\\/\\//.test(u))};
        })()""")
        time.sleep(0.3)
        shot = page.call("Page.captureScreenshot", format="png")
        screenshot.write_bytes(base64.b64decode(shot["data"]))
        errors = page.errors()
        problems = list(errors)
        if facts.get("trees", 0) == 0 or "tree" not in facts:
            problems.append("the page has no tree explorer")
        else:
            if facts["before"] != 1:
                problems.append(f"before any click the explorer shows {facts['before']} nodes, not the root alone")
            if facts["expected"] == 0:
                problems.append("the root has no embedded children to expand")
            if facts["shown"] != facts["expected"]:
                problems.append(f"the click showed {facts['shown']} children of the root, the page embeds {facts['expected']}")
            if facts["open"] < 1:
                problems.append("no node is open after the clicks")
        if facts.get("tables", 0) < 1:
            problems.append("no table on the page")
        if facts.get("external"):
            problems.append(f"the page loads from the network: {facts['external']}")
        print(f"report.html: {json.dumps({k: v for k, v in facts.items() if k != 'external'})}")
        print(f"console errors and exceptions: {len(errors)}; screenshot: {screenshot}")
        if problems:
            for p in problems:
                print(f"FAIL: {p}", file=sys.stderr)
            sys.exit(1)
        print("ok")
    finally:
        os.killpg(browser.pid, signal.SIGTERM)
        try:
            browser.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(browser.pid, signal.SIGKILL)
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    main()
