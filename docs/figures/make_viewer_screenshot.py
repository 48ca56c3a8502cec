"""Make docs/figures/viewer.png: the viewer's page of a real run, in Debian's chromium.

    .venv/bin/python docs/figures/make_viewer_screenshot.py [--scenario S] [--at SECONDS] [--out FILE]

Runs the scenario (default: the thesis' adaptive experiment, configs/thesis/ch4_adaptive_random.yaml,
300 s) into a temporary run directory, serves it as `hetcov view` does, scrubs the page to --at
seconds (default 8), shows agent 11's estimate and saves a screenshot. Needs chromium (apt-get install chromium)
and playwright (the test extra).
"""

import argparse
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", type=Path, default=ROOT / "configs/thesis/ch4_adaptive_random.yaml")
    ap.add_argument("--stop-time", type=float, default=300.0)
    ap.add_argument("--at", type=float, default=8.0, help="time shown (s)")
    ap.add_argument("--agent", type=int, default=10, help="whose estimate is shown (0-based)")
    ap.add_argument("--out", type=Path, default=ROOT / "docs/figures/viewer.png")
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    args = ap.parse_args(argv)

    from playwright.sync_api import sync_playwright

    from hetcov.cosim.master import run
    from hetcov.scenario import load_scenario
    from hetcov.view.server import ViewServer
    from hetcov.view.sources import finished_timeline

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        scenario = load_scenario(args.scenario, [f"timing.stop_time={args.stop_time}"])
        summary = run(scenario, out_dir=run_dir)
        print(f"{summary['name']}: {summary['status']}, H {summary['cost_initial']:.6g} -> "
              f"{summary['cost_final']:.6g}", file=sys.stderr)
        with ViewServer(finished_timeline(run_dir), "127.0.0.1", 0) as server, sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, args=[
                "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run", "--disable-quic"])
            page = browser.new_page(viewport={"width": 1280, "height": 860})
            page.goto(server.url)
            page.wait_for_function("window.__hetcov && window.__hetcov.ready")
            index = page.evaluate(f"""() => {{
                const h = window.__hetcov, target = {args.at};
                let lo = 0, hi = h.count - 1;
                while (lo < hi) {{ const m = (lo + hi + 1) >> 1; h.scrubTo(m);
                                   if (h.t <= target) lo = m; else hi = m - 1; }}
                h.scrubTo(lo); return lo; }}""")
            if page.is_visible("#agent"):
                page.select_option("#agent", str(args.agent))
            time.sleep(1.5)                          # cells and the estimate image arrive
            args.out.parent.mkdir(parents=True, exist_ok=True)
            page.screenshot(path=str(args.out))
            browser.close()
    print(f"{args.out} (frame {index})", file=sys.stderr)


if __name__ == "__main__":
    main()
