"""The viewer's local web server: the page (package data in static/), the run as JSON, and live
updates as Server-Sent Events. Standard library only; one thread per request.

    /                      the page
    /static/<file>         its script and style sheet
    /api/scene             region, holes, kinds, flags
    /api/run               every frame and cost row so far, and whether the run is live
    /api/events?k=&t=&epoch=   live updates after frame step k and cost time t
    /api/cells?g=G         the cell outlines drawn from the positions of step G
    /api/density.png       the density as a heat map
    /api/estimate.png?agent=I&k=K   adaptive runs: agent I's estimated density at step K (I = -1: the
                           true one), on its own colour scale; its peak in the X-Hetcov-Peak header
"""

import json
import sys
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from urllib.parse import parse_qs, urlsplit

from hetcov.errors import HetcovError

KEEPALIVE_S = 10.0
_TYPES = {".html": "text/html; charset=utf-8", ".js": "text/javascript; charset=utf-8",
          ".css": "text/css; charset=utf-8"}


def parse_listen(text, default_port):
    """'HOST:PORT', 'HOST' or ':PORT' -> (host, port); one-line error otherwise."""
    host, sep, port = str(text).rpartition(":")
    if not sep:
        host, port = str(text), str(default_port)
    host = host.strip("[]") or "127.0.0.1"
    try:
        number = int(port)
        if not 0 <= number <= 65535:
            raise ValueError
    except ValueError:
        raise HetcovError(f"--listen: expected HOST:PORT with a port 0..65535, got {text!r}") from None
    return host, number


class _Server(ThreadingHTTPServer):
    daemon_threads = True

    def handle_error(self, request, client_address):
        """A browser that goes away mid-request is normal; anything else is a bug worth showing."""
        if isinstance(sys.exc_info()[1], (ConnectionError, TimeoutError)):
            return
        super().handle_error(request, client_address)


class ViewServer:
    def __init__(self, timeline, host="127.0.0.1", port=0):
        self.timeline = timeline
        self.stopping = threading.Event()
        try:
            self.httpd = _Server((host, port), _Handler)
        except OSError as exc:
            raise HetcovError(f"viewer: cannot listen on {host}:{port} ({exc.strerror})") from None
        self.httpd.view = self
        self._thread = threading.Thread(target=self.httpd.serve_forever, kwargs={"poll_interval": 0.2},
                                        daemon=True, name="hetcov-view-http")
        self._thread.start()

    @property
    def url(self):
        host, port = self.httpd.server_address[:2]
        shown = "127.0.0.1" if host in ("0.0.0.0", "") else host
        return f"http://{'[' + shown + ']' if ':' in shown else shown}:{port}/"

    def close(self):
        self.stopping.set()
        with self.timeline.cond:
            self.timeline.cond.notify_all()
        self.httpd.shutdown()
        self.httpd.server_close()
        self._thread.join(2.0)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class _Handler(BaseHTTPRequestHandler):
    protocol_version = "HTTP/1.1"
    server_version = "hetcov-view"

    def log_message(self, *args):
        pass

    @property
    def view(self):
        return self.server.view

    def do_GET(self):
        url = urlsplit(self.path)
        query = {k: v[-1] for k, v in parse_qs(url.query).items()}
        try:
            route = _ROUTES.get(url.path)
            if route is None and url.path.startswith("/static/"):
                return self._static(url.path[len("/static/"):])
            if route is None:
                return self._error(HTTPStatus.NOT_FOUND, "no such page")
            return route(self, query)
        except (BrokenPipeError, ConnectionResetError):
            return None
        except (ValueError, KeyError) as exc:
            return self._error(HTTPStatus.BAD_REQUEST, f"bad request: {exc}")

    # ---- responses ----------------------------------------------------------------------------
    def _send(self, body, ctype, status=HTTPStatus.OK, headers=()):
        self.send_response(status)
        for name, value in headers:
            self.send_header(name, value)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, data):
        self._send(json.dumps(data, separators=(",", ":"), allow_nan=False).encode(), "application/json")

    def _error(self, status, text):
        self._send(text.encode(), "text/plain; charset=utf-8", status)

    def _static(self, name):
        if "/" in name or name.startswith(".") or not name:
            return self._error(HTTPStatus.NOT_FOUND, "no such file")
        item = resources.files("hetcov.view") / "static" / name
        if not item.is_file():
            return self._error(HTTPStatus.NOT_FOUND, "no such file")
        suffix = "." + name.rsplit(".", 1)[-1]
        self._send(item.read_bytes(), _TYPES.get(suffix, "application/octet-stream"))

    # ---- routes -------------------------------------------------------------------------------
    def page(self, query):
        self._static("index.html")

    def favicon(self, query):
        self.send_response(HTTPStatus.NO_CONTENT)
        self.send_header("Content-Length", "0")
        self.end_headers()

    def scene(self, query):
        self._json(self.view.timeline.scene.as_json())

    def run(self, query):
        self._json(self.view.timeline.snapshot())

    def cells(self, query):
        g = int(query["g"])
        lines = self.view.timeline.cells(g)
        if lines is None:
            return self._error(HTTPStatus.NOT_FOUND, f"no frame drawn from step {g}")
        self._json({"g": g, "lines": lines})

    def density(self, query):
        self._send(self.view.timeline.scene.density_png(), "image/png")

    def estimate(self, query):
        tl = self.view.timeline
        scene = tl.scene
        agent = int(query.get("agent", -1))
        if scene.basis is None:
            return self._error(HTTPStatus.NOT_FOUND, "not an adaptive run")
        if agent < 0:
            png, peak = scene.estimate_png(None)
        else:
            frame = tl.frame_at_k(int(query["k"])) if "k" in query else tl.frame(len(tl.frames) - 1)
            if frame is None or frame.a_hat is None or not 0 <= agent < len(frame.a_hat):
                return self._error(HTTPStatus.NOT_FOUND, "no estimate for that agent and step")
            png, peak = scene.estimate_png(frame.a_hat[agent])
        self._send(png, "image/png", headers=[("X-Hetcov-Peak", repr(peak))])

    def events(self, query):
        tl = self.view.timeline
        after_k = int(query.get("k", -1))
        after_t = float(query.get("t", "-inf"))
        epoch = int(query.get("epoch", tl.epoch))
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("Connection", "close")
        self.end_headers()
        self.close_connection = True
        version, sent_gen, status, quiet = -1, None, None, 0.0
        while not self.view.stopping.is_set():
            if tl.epoch != epoch:
                self.wfile.write(b"event: reload\ndata: {}\n\n")
                self.wfile.flush()
                return
            u = tl.updates(after_k, after_t)
            message = {"epoch": u["epoch"], "frames": u["frames"],
                       "series": u["series"] if u["series"]["t"] else {}}
            if u["status"] != status:
                message["status"] = status = u["status"]
            g = u["gen_key"]
            if g is not None and g != sent_gen:
                lines = tl.cells(g, budget=True)
                if lines is not None:
                    message["cells"] = {"g": g, "lines": lines}
                    sent_gen = g
            if u["frames"] or message.get("series") or "status" in message or "cells" in message:
                data = json.dumps(message, separators=(",", ":"), allow_nan=False)
                self.wfile.write(b"data: " + data.encode() + b"\n\n")
                self.wfile.flush()
                if u["frames"]:
                    after_k = u["frames"][-1]["k"]
                if u["series"]["t"]:
                    after_t = u["series"]["t"][-1]
                quiet = 0.0
            elif quiet >= KEEPALIVE_S:
                self.wfile.write(b": keepalive\n\n")
                self.wfile.flush()
                quiet = 0.0
            new = tl.wait(version, 0.5)
            quiet += 0.5 if new == version else 0.0
            version = new


_ROUTES = {"/": _Handler.page, "/index.html": _Handler.page, "/api/scene": _Handler.scene,
           "/api/run": _Handler.run, "/api/cells": _Handler.cells, "/api/density.png": _Handler.density,
           "/api/estimate.png": _Handler.estimate, "/api/events": _Handler.events,
           "/favicon.ico": _Handler.favicon}
