#!/usr/bin/env python3
"""End-to-end test of `retex volume serve` in headless Chromium (Debian chromium +
chromium-driver, driven by python3-selenium).

Starts the server on a free loopback port on a copy of docs/examples/volume/fruit, loads the
page, draws cut strokes on the 3D view with pointer actions, waits for the finest
cross-section and compares it pixel for pixel with `retex volume cut` for the same stroke,
view and seed (tolerance: 0 levels on every channel), then edits a region in the page (picks
it on the cross-section, draws a new reference rectangle, makes it layered with two bound
strokes, applies), saves, and reloads the saved model file (`retex volume cut` on it and a
fresh page). Prints the times from the stroke's release to the first paint, the first coarse
pyramid level and the finest image (no timing assertions).

Exit 77 (CTest SKIP_RETURN_CODE) when chromium, chromedriver or selenium is absent.
"""
import argparse
import base64
import json
import os
import shutil
import signal
import subprocess
import sys
import time

SKIP = 77
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"


def skip(why):
    print(f"SKIPPED: {why}", flush=True)
    sys.exit(SKIP)


def log(msg):
    print(f"[browser_test {time.strftime('%H:%M:%S')}] {msg}", flush=True)


def wait_for(driver, script, timeout, what):
    """Polls a JS expression until it is truthy; returns its value."""
    end = time.time() + timeout
    while time.time() < end:
        v = driver.execute_script("return " + script)
        if v:
            return v
        time.sleep(0.05)
    errors = driver.execute_script("return window.retexState ? window.retexState.errors : null")
    status = driver.execute_script("return document.getElementById('status').textContent")
    raise AssertionError(f"timed out after {timeout} s waiting for {what} (status: {status!r}, errors: {errors})")


def drag(driver, element, points, button=0):
    """Drag (button 0 left, 2 right) through element-relative CSS pixel points (top-left origin)."""
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    from selenium.webdriver.common.actions.pointer_input import PointerInput
    from selenium.webdriver.common.actions import interaction
    rect = driver.execute_script("const r = arguments[0].getBoundingClientRect(); return [r.left, r.top];", element)
    mouse = PointerInput(interaction.POINTER_MOUSE, "mouse")
    ab = ActionBuilder(driver, mouse=mouse, duration=10)
    x0, y0 = points[0]
    ab.pointer_action.move_to_location(int(rect[0] + x0), int(rect[1] + y0))
    ab.pointer_action.pointer_down(button=button)
    for x, y in points[1:]:
        ab.pointer_action.move_to_location(int(rect[0] + x), int(rect[1] + y))
    ab.pointer_action.pointer_up(button=button)
    ab.perform()


def click(driver, element, x, y):
    drag(driver, element, [(x, y)])


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--retex", required=True)
    ap.add_argument("--source", required=True)
    ap.add_argument("--work", required=True)
    args = ap.parse_args()
    if not os.path.exists(CHROMIUM) or not os.access(CHROMIUM, os.X_OK):
        skip(f"chromium is not installed ({CHROMIUM}; Debian package chromium)")
    if not os.path.exists(CHROMEDRIVER):
        skip(f"chromedriver is not installed ({CHROMEDRIVER}; Debian package chromium-driver)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.support.ui import Select
    except ImportError:
        skip(f"python3-selenium is not importable by {sys.executable}")
    if not os.path.exists(args.retex):
        raise SystemExit(f"error: the retex binary is missing ({args.retex})")

    work = args.work
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    model_dir = os.path.join(work, "fruit")
    shutil.copytree(os.path.join(args.source, "docs", "examples", "volume", "fruit"), model_dir)
    for f in os.listdir(model_dir):  # only the model (json, meshes, images), not the docs' cut
        if f.startswith("cut"):
            os.remove(os.path.join(model_dir, f))
    model = os.path.join(model_dir, "model.json")
    seed, pixel_size = 5, "1/200"
    env = dict(os.environ)
    env.setdefault("POCL_MAX_PTHREAD_COUNT", str(os.cpu_count() or 2))

    server = subprocess.Popen([args.retex, "volume", "serve", model, "--port", "0", "--seed", str(seed),
                               "--pixel-size", pixel_size, "--json", "--quiet"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                              start_new_session=True)
    driver = None
    try:
        line = server.stdout.readline()
        if not line:
            raise AssertionError("the server exited: " + server.stderr.read())
        info = json.loads(line)
        url = info["url"]
        assert url.startswith("http://127.0.0.1:"), url
        log(f"server at {url}")

        opts = webdriver.ChromeOptions()
        opts.binary_location = CHROMIUM
        for a in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                  "--window-size=1400,1000", "--no-first-run", "--disable-extensions",
                  "--enable-unsafe-swiftshader", f"--user-data-dir={os.path.join(work, 'chromium-profile')}"]:
            opts.add_argument(a)
        driver = webdriver.Chrome(service=Service(executable_path=CHROMEDRIVER,
                                                  log_path=os.path.join(work, "chromedriver.log")), options=opts)
        driver.set_script_timeout(120)
        driver.get(url)
        wait_for(driver, "window.retexState && window.retexState.ready", 60, "the page")
        webgl = driver.execute_script("return window.retexState.webgl")
        log(f"page ready (WebGL: {webgl})")
        overlay = driver.find_element("id", "overlay")

        timings = []

        def stroke_cut(points, what):
            n = driver.execute_script("return window.retexState.cuts.length")
            drag(driver, overlay, points)
            wait_for(driver, f"window.retexState.cuts.length > {n} && window.retexState.cuts[{n}].done", 180,
                     f"the finest image of {what}")
            c = driver.execute_script(f"const c = window.retexState.cuts[{n}]; return {{id: c.id, stroke: c.stroke, "
                                      "view: c.view, width: c.width, height: c.height, frames: c.frames, error: c.error, marks: c.marks};")
            assert not c["error"], c["error"]
            assert c["frames"][-1]["final"], c["frames"]
            first = c["frames"][0]
            coarse = next((f for f in c["frames"] if f["level"] > 0), None)
            # The first synthesized frame painted: a coarse level, or the final image when the
            # synthesis finished before the page's first poll came back.
            synth = next((f for f in c["frames"] if f["level"] >= 0 or f["final"]), None)
            covered = next((f for f in c["frames"] if f.get("covered")), None)
            fin = c["frames"][-1]
            load = os.getloadavg()

            def ms(f, key="ms"):
                return f"{f[key]:.0f} ms" if f else "-"
            t = {"what": what, "size": f"{c['width']}x{c['height']}", "frames": len(c["frames"]),
                 "answer_ms": (c["marks"] or {}).get("answered"), "first_paint_ms": first["ms"],
                 "first_coarse_ms": coarse["ms"] if coarse else None,
                 "first_coarse_level": coarse["level"] if coarse else None,
                 "first_synth_ms": synth["ms"] if synth else None,
                 "first_synth_server_ms": synth["server_ms"] if synth else None,
                 "first_synth_level": (synth["level"] if synth and not synth["final"] else "final") if synth else None,
                 "first_coarse_server_ms": coarse["server_ms"] if coarse else None,
                 "whole_cut_coarse_ms": covered["ms"] if covered else None,
                 "whole_cut_coarse_server_ms": covered["server_ms"] if covered else None,
                 "finest_ms": fin["ms"], "finest_server_ms": fin["server_ms"],
                 "load_average": [round(v, 2) for v in load]}
            timings.append(t)
            log(f"{what}: {c['width']}x{c['height']}, {len(c['frames'])} frames painted (load average "
                f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}); from the stroke's release: first paint {first['ms']:.0f} ms "
                f"(the label preview, with the cut's answer), first coarse level {ms(coarse)} (level "
                f"{coarse['level'] if coarse else '-'}; server {ms(coarse, 'server_ms')} after the request), whole cut "
                f"coarse {ms(covered)} (server {ms(covered, 'server_ms')}), finest {fin['ms']:.0f} ms (server: "
                f"{fin['server_ms']:.0f} ms); first frame's steps (ms): "
                + ", ".join(f"{k} {v:.0f}" for k, v in (c["marks"] or {}).items()))
            return c

        # Right-drag on the model rotates it, off it translates the view.
        drag(driver, overlay, [(256, 256), (276, 266), (296, 276)], button=2)
        view = driver.execute_script("return window.retexState.view")
        assert view["yaw"] != 0 and view["pitch"] != 0, view
        drag(driver, overlay, [(8, 8), (18, 12), (28, 16)], button=2)
        pan = driver.execute_script("return window.retexState.pan")
        assert pan[0] != 0 and pan[1] != 0, pan
        log(f"rotated to yaw {view['yaw']}, pitch {view['pitch']}; moved by {pan}")

        # A warm-up cut (kernel builds), then the measured one compared with the CLI.
        stroke_cut([(120, 200), (200, 260), (300, 280), (400, 240)], "cut 1 (warm-up)")
        # Cut 2 (the plans kept from cut 1), then cut 3, the one compared with the CLI.
        stroke_cut([(80, 180), (180, 250), (256, 300), (340, 280), (440, 230)], "cut 2")
        c = stroke_cut([(60, 170), (160, 240), (256, 295), (350, 275), (450, 225)], "cut 3")
        stroke_arg = ",".join(repr(float(v)) for p in c["stroke"] for v in p)
        view_arg = ",".join(repr(float(v)) for v in c["view"])
        cli_png = os.path.join(work, "cli_cut.png")
        t0 = time.time()
        r = subprocess.run([args.retex, "volume", "cut", model, "--stroke", stroke_arg, "--view", view_arg,
                            "--pixel-size", pixel_size, "--seed", str(seed), "-o", cli_png, "--quiet"],
                           capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        cli_s = time.time() - t0
        log(f"retex volume cut, same stroke/view/seed: {cli_s:.2f} s as a whole process")
        with open(cli_png, "rb") as f:
            b64 = base64.b64encode(f.read()).decode()
        cmp = driver.execute_async_script("""
          const [b64, done] = arguments;
          const bytes = Uint8Array.from(atob(b64), (ch) => ch.charCodeAt(0));
          createImageBitmap(new Blob([bytes], {type: 'image/png'}), {premultiplyAlpha: 'none', colorSpaceConversion: 'none'})
            .then((bmp) => {
              const sec = document.getElementById('section');
              const a = sec.getContext('2d').getImageData(0, 0, sec.width, sec.height).data;
              const cv = document.createElement('canvas'); cv.width = bmp.width; cv.height = bmp.height;
              const g = cv.getContext('2d'); g.drawImage(bmp, 0, 0);
              const b = g.getImageData(0, 0, bmp.width, bmp.height).data;
              let max = 0, n = 0, opaque = 0;
              if (a.length === b.length) for (let i = 0; i < a.length; ++i) {
                const d = Math.abs(a[i] - b[i]); if (d > max) max = d; if (d) ++n;
                if (i % 4 === 3 && a[i] === 255) ++opaque;
              }
              done({w: sec.width, h: sec.height, cw: bmp.width, ch: bmp.height, max, n, opaque});
            }).catch((e) => done({error: String(e)}));
        """, b64)
        log(f"page vs CLI: {cmp}")
        assert "error" not in cmp, cmp
        assert (cmp["w"], cmp["h"]) == (cmp["cw"], cmp["ch"]), cmp
        assert cmp["opaque"] > 1000, cmp  # the cut shows the model
        assert cmp["max"] == 0, f"the page's finest image differs from retex volume cut's: {cmp}"

        # Edit a region: pick "flesh" on the cross-section.
        names = driver.execute_script("return window.retexState.model.model.regions.map((r) => r.name)")
        flesh = names.index("flesh")
        wait_for(driver, "window.retexState.current.labels", 30, "the labels")
        pos = driver.execute_script(f"""
          const c = window.retexState.current, L = c.labels, sec = document.getElementById('section');
          const r = sec.getBoundingClientRect(), sx = r.width / L.width, sy = r.height / L.height;
          for (let y = 2; y < L.height - 2; y += 3) for (let x = 2; x < L.width - 2; x += 3) {{
            let ok = true;
            for (let dy = -2; dy <= 2 && ok; ++dy) for (let dx = -2; dx <= 2 && ok; ++dx)
              ok = L.data[((y + dy) * L.width + x + dx) * 4] === {flesh + 1};
            if (ok) return [(x + 0.5) * sx, (y + 0.5) * sy];
          }}
          return null;""")
        assert pos, "no flesh pixel on the cut"
        click(driver, driver.find_element("id", "section"), pos[0], pos[1])
        wait_for(driver, f"window.retexState.selected === {flesh}", 20, "the region selection")
        wait_for(driver, "document.getElementById('ref').width > 1", 20, "the reference image")
        ref = driver.find_element("id", "ref")
        scale = driver.execute_script("const c = arguments[0]; return c.getBoundingClientRect().width / c.width;", ref)
        driver.find_element("css selector", "input[name=tool][value=rect]").click()
        drag(driver, ref, [(8 * scale, 6 * scale), (40 * scale, 40 * scale), (72 * scale, 70 * scale)])
        rect = driver.execute_script("return window.retexState.edit.rect")
        log(f"new reference rectangle {rect}")
        assert rect and rect[2] >= 60 and rect[3] >= 60, rect
        Select(driver.find_element("id", "region-type")).select_by_value("layered")
        driver.find_element("css selector", "input[name=tool][value=stroke0]").click()
        drag(driver, ref, [(rect[0] * scale + 1, (rect[1] + 3) * scale), ((rect[0] + rect[2] / 2) * scale, (rect[1] + 5) * scale),
                           ((rect[0] + rect[2]) * scale - 1, (rect[1] + 3) * scale)])
        driver.find_element("css selector", "input[name=tool][value=stroke1]").click()
        drag(driver, ref, [(rect[0] * scale + 1, (rect[1] + rect[3] - 4) * scale),
                           ((rect[0] + rect[2]) * scale - 1, (rect[1] + rect[3] - 4) * scale)])
        edit = driver.execute_script("return window.retexState.edit")
        n_cuts = driver.execute_script("return window.retexState.cuts.length")
        driver.find_element("id", "apply").click()
        wait_for(driver, "document.getElementById('region-msg').textContent === 'applied'", 60, "the region edit")
        wait_for(driver, f"window.retexState.cuts.length > {n_cuts} && window.retexState.cuts[{n_cuts}].done", 180,
                 "the re-cut with the layered region")
        driver.find_element("id", "save").click()
        wait_for(driver, "window.retexState.saved", 30, "the save")
        with open(model) as f:
            saved = json.load(f)
        region = next(r for r in saved["regions"] if r["name"] == "flesh")
        assert region["type"] == "layered", region
        assert region["rect"] == edit["rect"], (region["rect"], edit["rect"])
        assert len(region["layered"]["strokes"][0]) >= 2 and len(region["layered"]["strokes"][1]) >= 2, region
        log(f"saved: flesh is layered, rect {region['rect']}, bounds {region['layered']['bounds']}")
        # Reload the saved file: the CLI cuts it, a fresh page shows the edit.
        r = subprocess.run([args.retex, "volume", "cut", model, "--stroke", stroke_arg, "--view", view_arg,
                            "--pixel-size", pixel_size, "--seed", str(seed), "-o", os.path.join(work, "cli_saved.png"),
                            "--quiet"], capture_output=True, text=True, env=env, timeout=300)
        assert r.returncode == 0, r.stderr
        driver.refresh()
        wait_for(driver, "window.retexState && window.retexState.ready", 60, "the reloaded page")
        t = driver.execute_script(f"return window.retexState.model.model.regions[{flesh}].type")
        assert t == "layered", t
        # The figures (bench/README.md "In the browser"), one line per cut; goals (issue 24 item 8):
        # first coarse level < 150 ms, finest < 1 s after the stroke's release, CLI <= 1.5 s. Cut 1
        # builds the regions' plans (and the kernels); cuts 2 and 3 reuse them.
        def f(v):
            return "-" if v is None else f"{v:.0f}"
        print("TIMINGS (ms from the stroke's release; server = from the cut request; load = 1/5/15-min load average)",
              flush=True)
        for t in timings:
            print(f"TIMINGS {t['what']}: {t['size']} answer {f(t['answer_ms'])} first-paint {f(t['first_paint_ms'])} "
                  f"first-coarse {f(t['first_coarse_ms'])} (level {t['first_coarse_level']}, server "
                  f"{f(t['first_coarse_server_ms'])}) first-synthesized {f(t['first_synth_ms'])} ({t['first_synth_level']}, server "
                  f"{f(t['first_synth_server_ms'])}) whole-cut-coarse {f(t['whole_cut_coarse_ms'])} (server "
                  f"{f(t['whole_cut_coarse_server_ms'])}) finest {f(t['finest_ms'])} (server {f(t['finest_server_ms'])}) "
                  f"load {' '.join(str(v) for v in t['load_average'])}", flush=True)
        print(f"TIMINGS retex volume cut (cut 3, whole process): {cli_s * 1000:.0f} ms", flush=True)
        log("PASSED")
        return 0
    finally:
        if driver is not None:
            try:
                driver.quit()
            except Exception as e:  # noqa: BLE001
                log(f"driver.quit: {e}")
        if server.poll() is None:
            server.send_signal(signal.SIGTERM)
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(server.pid, signal.SIGKILL)
                server.wait()
        err = server.stderr.read() if server.stderr else ""
        if err.strip():
            log("server stderr:\n" + err[-4000:])


if __name__ == "__main__":
    sys.exit(main())
