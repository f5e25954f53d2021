#!/usr/bin/env python3
"""Writes a DBC file describing MIT-mode (mini-cheetah / CubeMars AK) command
and reply frames, so that cantools, SavvyCAN or any DBC-aware tool decodes a
recorded hexforce bus.

  mit_dbc.py --out FILE [--ids 1-18] [--master 0] [--model NAME p_min p_max
             v_min v_max kp_max kd_max t_min t_max]

Command frames (id = motor id): position 16 bit, velocity 12, Kp 12, Kd 12,
torque 12, big-endian (Motorola) as in drivers/driver_mit.c. Reply (id =
master id, 6 bytes): motor id, position 16, velocity 12, torque 12. Scale is
(max - min) / (2^bits - 1), offset min: the drivers' own quantisation."""
import argparse

AK80_9 = ("AK80-9", -12.5, 12.5, -50.0, 50.0, 500.0, 5.0, -18.0, 18.0)


def sig(name, start, bits, lo, hi, unit, receiver):
    scale = (hi - lo) / (2 ** bits - 1)
    return ' SG_ %s : %d|%d@0+ (%.17g,%.17g) [%.17g|%.17g] "%s" %s\n' % (
        name, start, bits, scale, lo, lo, hi, unit, receiver)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--ids", default="1-18", help="motor ids, e.g. 1-18 or 1,2,3")
    ap.add_argument("--master", type=int, default=0, help="id of the replies")
    ap.add_argument("--model", nargs=9, metavar="X", help="name and ranges (default AK80-9)")
    a = ap.parse_args()
    name, pmin, pmax, vmin, vmax, kpmax, kdmax, tmin, tmax = a.model or AK80_9
    pmin, pmax, vmin, vmax, kpmax, kdmax, tmin, tmax = map(float, (pmin, pmax, vmin, vmax, kpmax, kdmax, tmin, tmax))
    ids = []
    for part in a.ids.split(","):
        lo, _, hi = part.partition("-")
        ids.extend(range(int(lo), int(hi or lo) + 1))
    if a.master in ids:
        raise SystemExit("mit_dbc: the master id %d is also a motor id" % a.master)
    out = ['VERSION "hexforce MIT mode, %s"\n\nNS_ :\n\nBS_:\n\nBU_: HOST MOTOR\n\n' % name]
    for i in ids:
        out.append("BO_ %d MIT_CMD_%d: 8 HOST\n" % (i, i))
        out.append(sig("position", 7, 16, pmin, pmax, "rad", "MOTOR"))
        out.append(sig("velocity", 23, 12, vmin, vmax, "rad/s", "MOTOR"))
        out.append(sig("kp", 27, 12, 0.0, kpmax, "Nm/rad", "MOTOR"))
        out.append(sig("kd", 47, 12, 0.0, kdmax, "Nms/rad", "MOTOR"))
        out.append(sig("torque", 51, 12, tmin, tmax, "Nm", "MOTOR"))
        out.append("\n")
    out.append("BO_ %d MIT_REPLY: 6 MOTOR\n" % a.master)
    out.append(' SG_ motor_id : 7|8@0+ (1,0) [0|255] "" HOST\n')
    out.append(sig("position", 15, 16, pmin, pmax, "rad", "HOST"))
    out.append(sig("velocity", 31, 12, vmin, vmax, "rad/s", "HOST"))
    out.append(sig("torque", 35, 12, tmin, tmax, "Nm", "HOST"))
    out.append('\nCM_ BO_ %d "Reply of motor motor_id; 8-byte firmware appends temperature and an error code.";\n' % a.master)
    with open(a.out, "w") as f:
        f.write("".join(out))


if __name__ == "__main__":
    main()
