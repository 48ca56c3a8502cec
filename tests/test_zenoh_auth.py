"""`hetcov router` with user/password and TLS: sessions without valid credentials are refused."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hetcov.agents import bus
from hetcov.errors import HetcovError
from hetcov.scenario.schema import Transport
from hetcov.transport.zenoh import ZenohTransport
from zenoh_support import drive, make_certificates, make_specs, reference  # noqa: F401 (fixture)

ROOT = Path(__file__).resolve().parents[1]


def start_router(*args):
    proc = subprocess.Popen([sys.executable, "-m", "hetcov.cli", "router", *args],
                            stdin=subprocess.DEVNULL,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if "listening" not in line:
        proc.kill()
        raise AssertionError(f"router did not start: {line} {proc.stderr.read()}")
    return proc


def stop_router(proc):
    proc.terminate()
    assert proc.wait(5) == 0


def client_config(path, endpoint, **usrpwd):
    config = {"transport": {"auth": {"usrpwd": usrpwd}}} if usrpwd else {}
    path.write_text(json.dumps(config))
    return bus.make_config("client", connect=endpoint, config_file=path)


@pytest.fixture
def auth_router(tmp_path):
    creds = tmp_path / "credentials.txt"
    creds.write_text("# user:password\nalice:correct-horse\nbob:battery-staple\n")
    endpoint = bus.free_endpoint()
    proc = start_router("--listen", endpoint, "--auth", str(creds))
    yield endpoint
    stop_router(proc)


def test_wrong_or_missing_password_is_refused(auth_router, tmp_path):
    with pytest.raises(HetcovError, match="Unable to connect"):
        bus.open_session(client_config(tmp_path / "bad.json5", auth_router, user="alice", password="wrong"))
    with pytest.raises(HetcovError, match="Unable to connect"):
        bus.open_session(client_config(tmp_path / "none.json5", auth_router))
    bus.open_session(client_config(tmp_path / "good.json5", auth_router,
                                   user="bob", password="battery-staple")).close()


@pytest.mark.slow
def test_a_run_through_an_authenticating_router(auth_router, tmp_path, make_specs):
    specs = make_specs(3)
    ref = reference(specs, 10)
    conf = tmp_path / "alice.json5"
    conf.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": "alice", "password": "correct-horse"}}}}))
    tr = ZenohTransport(Transport.parse({"connect": auth_router, "config": str(conf)}), run_dir=tmp_path / "run")
    try:
        got, _ = drive(tr, specs, 10)
    finally:
        tr.close()
    assert np.abs(got - ref).max() < 1e-9
    bad = tmp_path / "mallory.json5"
    bad.write_text(json.dumps({"transport": {"auth": {"usrpwd": {"user": "alice", "password": "guess"}}}}))
    with pytest.raises(HetcovError, match="Unable to connect"):
        ZenohTransport(Transport.parse({"connect": auth_router, "config": str(bad)})).start(specs, 0.0)


def test_bad_credentials_file_is_a_one_line_error(tmp_path):
    creds = tmp_path / "creds.txt"
    creds.write_text("alice\n")
    proc = subprocess.run([sys.executable, "-m", "hetcov.cli", "router", "--listen", bus.free_endpoint(),
                           "--auth", str(creds)],
                          capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "user:password" in proc.stderr


def test_tls_router_accepts_only_clients_trusting_its_ca(tmp_path):
    pems = make_certificates(tmp_path)
    router_conf = tmp_path / "router.json5"
    router_conf.write_text(json.dumps({"transport": {"link": {"tls": {
        "listen_certificate": str(pems["cert"]), "listen_private_key": str(pems["key"])}}}}))
    endpoint = bus.free_endpoint().replace("tcp/", "tls/")
    proc = start_router("--listen", endpoint, "--zenoh-config", str(router_conf))
    try:
        trusting = tmp_path / "client.json5"
        trusting.write_text(json.dumps({"transport": {"link": {"tls": {"root_ca_certificate": str(pems["ca"])}}}}))
        bus.open_session(bus.make_config("client", connect=endpoint, config_file=trusting)).close()
        with pytest.raises(HetcovError):
            bus.open_session(bus.make_config("client", connect=endpoint))              # unknown CA
        with pytest.raises(HetcovError):
            bus.open_session(bus.make_config("client", connect=endpoint.replace("tls/", "tcp/")))  # plain
    finally:
        stop_router(proc)
