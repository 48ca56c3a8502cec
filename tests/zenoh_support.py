"""Shared by the zenoh tests: agent specs on real FMUs, a fixed input sequence, process checks."""

import datetime
import ipaddress
import os
import shlex
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import NameOID

from hetcov.contracts import AgentSpec
from hetcov.transport.inprocess import InProcessTransport

ROOT = Path(__file__).resolve().parents[1]
H = 0.05

KINDS = ("single_integrator", "double_integrator", "unicycle")


@pytest.fixture(scope="session")
def make_specs():
    """make_specs(n) -> AgentSpecs of our FMUs, the kinds in turn."""
    def make(n):
        return [AgentSpec(i, KINDS[i % 3], i % 3, None,
                          {"x0": 1.0 + 0.7 * i, "y0": 2.0 + 0.3 * i, "heading0": 0.1 * i})
                for i in range(n)]
    return make


def setpoints_for(k, n):
    """A fixed, pose-independent input sequence, so that survivors can be compared after a loss."""
    i = np.arange(n)
    return np.column_stack([5 + 3 * np.cos(0.2 * k + i), 5 + 3 * np.sin(0.3 * k - i)]), 0.5 + 0.1 * i


def drive(transport, specs, steps, on_step=None):
    poses = [transport.start(specs, 0.0)]
    results = []
    for k in range(steps):
        if on_step:
            on_step(k, transport)
        sp, m = setpoints_for(k, len(specs))
        result = transport.step(k, k * H, H, sp, m)
        results.append(result)
        poses.append(result.poses)
    return np.array(poses), results


def reference(specs, steps):
    with InProcessTransport() as tr:
        return drive(tr, specs, steps)[0]


def gone(pid):
    try:
        with open(f"/proc/{pid}/status") as f:
            return any(line.startswith("State:") and "Z" in line.split()[1] for line in f)
    except FileNotFoundError:
        return True


def stop(pid, timeout=5.0):
    """SIGSTOP pid and wait until every thread of it has stopped (a loaded machine can let a thread
    that was running finish what it was doing first)."""
    os.kill(pid, signal.SIGSTOP)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        states = []
        for task in os.listdir(f"/proc/{pid}/task"):
            try:
                with open(f"/proc/{pid}/task/{task}/stat") as f:
                    states.append(f.read().rsplit(")", 1)[1].split()[0])
            except FileNotFoundError:
                pass
        if states and all(s in "tT" for s in states):
            return
        time.sleep(0.001)
    raise AssertionError(f"process {pid} did not stop within {timeout} s")


def make_certificates(directory, addresses=("127.0.0.1",)):
    """A CA and a router certificate for localhost and `addresses`: {"ca", "cert", "key"} PEM paths."""
    def name(cn):
        return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])

    now = datetime.datetime.now(datetime.timezone.utc)
    valid = dict(not_valid_before=now - datetime.timedelta(minutes=5),
                 not_valid_after=now + datetime.timedelta(days=1))
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca = (x509.CertificateBuilder(subject_name=name("hetcov test CA"), issuer_name=name("hetcov test CA"),
                                  public_key=ca_key.public_key(), serial_number=x509.random_serial_number(),
                                  **valid)
          .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
          .sign(ca_key, hashes.SHA256()))
    cert = (x509.CertificateBuilder(subject_name=name("localhost"), issuer_name=ca.subject,
                                    public_key=key.public_key(), serial_number=x509.random_serial_number(),
                                    **valid)
            .add_extension(x509.SubjectAlternativeName(
                [x509.DNSName("localhost"), *[x509.IPAddress(ipaddress.ip_address(a)) for a in addresses]]),
                critical=False)
            .sign(ca_key, hashes.SHA256()))
    pem = serialization.Encoding.PEM
    paths = {n: directory / f"{n}.pem" for n in ("ca", "cert", "key")}
    paths["ca"].write_bytes(ca.public_bytes(pem))
    paths["cert"].write_bytes(cert.public_bytes(pem))
    paths["key"].write_bytes(key.private_bytes(pem, serialization.PrivateFormat.PKCS8,
                                               serialization.NoEncryption()))
    return paths


def command_line(pid):
    """A process's arguments as strings: its argv, or (an agent process forked by the launcher, whose
    title is its command line as one string) that string split as a shell would. None: no process."""
    try:
        raw = Path(f"/proc/{pid}/cmdline").read_bytes().rstrip(b"\0")
    except OSError:
        return None
    if b"\0" in raw:
        return [a.decode(errors="replace") for a in raw.split(b"\0")]
    try:
        return shlex.split(raw.decode(errors="replace"))
    except ValueError:
        return [raw.decode(errors="replace")]
