"""What the Python tests build and decode alike: the paper robot's hips and
a standing stance (docs/design.md section 2), body_state_t messages, and
MIT-mode frames in the AK80-9's ranges (config/paper-hexapod-ak80.yaml;
the layout of docs/design.md section 5). Import it after lcm_netns.enter(),
which puts the generated LCM types on the path."""
import math
import time

A, B = 0.25, 0.61   # body half-width and length (m)
HIPS = [(0, A), (B / 2, -A), (-B / 2, -A), (0, -A), (B / 2, A), (-B / 2, A)]
AK = dict(p=12.5, v=50.0, kp=500.0, kd=5.0, t=18.0)   # MIT ranges: +-p, +-v, 0..kp, 0..kd, +-t


def standing_feet(reach=0.2, z=-0.35, pos=(0.0, 0.0, 0.35)):
    """Each foot `reach` out from its hip, `z` below the body at `pos`
    (world frame)."""
    feet = []
    for hx, hy in HIPS:
        ang = math.atan2(hy, hx)
        feet.append([pos[0] + hx + reach * math.cos(ang), pos[1] + hy + reach * math.sin(ang), pos[2] + z])
    return feet


def body_state(seq, feet=None, mode=None, quat=(1.0, 0.0, 0.0, 0.0), load=None):
    """A body_state_t standing at 0.35 m, all six legs in stance, the
    paper's 250 N of weight, unless told otherwise."""
    import hexforce
    m = hexforce.body_state_t()
    m.utime = int(time.time() * 1e6)
    m.seq = seq
    m.position = [0.0, 0.0, 0.35]
    m.orientation = list(quat)
    m.feet = feet if feet is not None else standing_feet()
    m.mode = mode if mode is not None else [1] * 6
    m.delta = 1.0
    m.load = load if load is not None else [0.0, 0.0, -250.0, 0.0, 0.0, 0.0]
    return m


def mit_fields(d):
    """An MIT command's five raw fields (p 16 bits, v, kp, kd, tau 12)."""
    return [(d[0] << 8) | d[1], (d[2] << 4) | (d[3] >> 4), ((d[3] & 0xF) << 8) | d[4],
            (d[5] << 4) | (d[6] >> 4), ((d[6] & 0xF) << 8) | d[7]]


def mit_decode(hexdata, ranges=AK):
    """An MIT command frame's data (hex) as {p, v, kp, kd, t} in SI, or
    {"special": byte} for enter, exit and zero, or None if not 8 bytes."""
    d = bytes.fromhex(hexdata)
    if len(d) != 8:
        return None
    if d[:7] == b"\xff" * 7:
        return {"special": d[7]}
    p, v, kp, kd, t = mit_fields(d)
    f = lambda u, lo, hi, bits: u * (hi - lo) / ((1 << bits) - 1) + lo  # noqa: E731
    return {"p": f(p, -ranges["p"], ranges["p"], 16), "v": f(v, -ranges["v"], ranges["v"], 12),
            "kp": f(kp, 0, ranges["kp"], 12), "kd": f(kd, 0, ranges["kd"], 12),
            "t": f(t, -ranges["t"], ranges["t"], 12)}
