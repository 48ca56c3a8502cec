"""Single-integrator team stepped exactly (p' = -k (p - s), setpoint held over each step) for the
non-convex tests; observe() is called after every step as the master does."""

import numpy as np


def simulate_single(controller, p0, k=6.0, h=0.02, stop=10.0, outer_every=1, record=False):
    p0 = np.asarray(p0, float)
    n = len(p0)
    poses = np.zeros((n, 5))
    poses[:, :2] = p0
    alive = np.ones(n, bool)
    steps = int(round(stop / h))
    decay = np.exp(-k * h)
    trace, decisions = [poses[:, :2].copy()], []
    t = 0.0
    for s in range(steps + 1):
        if s % outer_every == 0 or s == steps:
            dec = controller.step(t, poses, alive)
            decisions.append(dec)
        if s == steps:
            break
        sp = dec.setpoints
        new = sp + (poses[:, :2] - sp) * decay
        if record:                                   # sub-samples along the straight segment
            for a in np.linspace(0.1, 0.9, 9):
                trace.append(poses[:, :2] + a * (new - poses[:, :2]))
        poses[:, :2] = new
        poses[:, 3:5] = -k * (new - sp)
        t = (s + 1) * h
        controller.observe(t, h, poses, alive)
        trace.append(new.copy())
    return decisions, np.array(trace)


def unit_square_start():
    """The thesis' 'unit square' start: (0.1 (i mod 4), 0.1 floor(i / sqrt 15)), i = 1..15."""
    i = np.arange(1, 16)
    return np.c_[0.1 * (i % 4), 0.1 * np.floor(i / np.sqrt(15))]
