#!/usr/bin/env python3
"""Writes a DBC file describing Damiao DM-J frames in MIT mode, so that
cantools, SavvyCAN or any DBC-aware tool decodes a recorded hexforce bus.

  damiao_dbc.py --out FILE [--ids 1-3] [--master-offset 16] [--model NAME
                pmax vmax tmax]

Commands (id = the drive's CAN id): the MIT layout of mit_dbc.py (position
16 bit, velocity 12, Kp 12 over 0..500, Kd 12 over 0..5, torque 12,
big-endian); the specials (enable, disable, zero, clear error) share the
id and are told by their bytes. Feedback (id = its master id, 8 bytes,
drivers/damiao_frame.h): state 4 bits, the CAN id's low nibble, position
16, velocity 12, torque 12, MOSFET and rotor temperatures. Register
requests (id 0x7FF) and their answers (on the master id, told from a
feedback by the bytes, as the driver does: not by a DBC): CAN id (16 bit,
little-endian), op, register, value (32 bit, little-endian)."""
import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from mit_dbc import sig  # noqa: E402  (one scaling, the drivers' own)

DM_J8009 = ("DM-J8009", 12.5, 45.0, 54.0)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--ids", default="1-3", help="CAN ids, e.g. 1-3 or 1,2,3")
    ap.add_argument("--master-offset", type=int, default=16, help="master id = CAN id + this")
    ap.add_argument("--model", nargs=4, metavar="X", help="name, PMAX, VMAX, TMAX (default DM-J8009)")
    a = ap.parse_args()
    name, pmax, vmax, tmax = a.model or DM_J8009
    pmax, vmax, tmax = float(pmax), float(vmax), float(tmax)
    ids = []
    for part in a.ids.split(","):
        lo, _, hi = part.partition("-")
        ids.extend(range(int(lo), int(hi or lo) + 1))
    masters = [i + a.master_offset for i in ids]
    if set(masters) & set(ids) or any(not 1 <= i < 0x7FF for i in ids + masters):
        raise SystemExit("damiao_dbc: CAN and master ids are 1..2046, none of them both")
    out = ['VERSION "hexforce Damiao MIT mode, %s"\n\nNS_ :\n\nBS_:\n\nBU_: HOST MOTOR\n\n' % name]
    for i, m in zip(ids, masters):
        out.append("BO_ %d DM_CMD_%d: 8 HOST\n" % (i, i))
        out.append(sig("position", 7, 16, -pmax, pmax, "rad", "MOTOR"))
        out.append(sig("velocity", 23, 12, -vmax, vmax, "rad/s", "MOTOR"))
        out.append(sig("kp", 27, 12, 0.0, 500.0, "Nm/rad", "MOTOR"))
        out.append(sig("kd", 47, 12, 0.0, 5.0, "Nms/rad", "MOTOR"))
        out.append(sig("torque", 51, 12, -tmax, tmax, "Nm", "MOTOR"))
        out.append("\nBO_ %d DM_FEEDBACK_%d: 8 MOTOR\n" % (m, i))
        out.append(' SG_ state : 7|4@0+ (1,0) [0|15] "" HOST\n')
        out.append(' SG_ motor_id : 3|4@0+ (1,0) [0|15] "" HOST\n')
        out.append(sig("position", 15, 16, -pmax, pmax, "rad", "HOST"))
        out.append(sig("velocity", 31, 12, -vmax, vmax, "rad/s", "HOST"))
        out.append(sig("torque", 35, 12, -tmax, tmax, "Nm", "HOST"))
        out.append(' SG_ t_mos : 55|8@0+ (1,0) [0|255] "degC" HOST\n')
        out.append(' SG_ t_rotor : 63|8@0+ (1,0) [0|255] "degC" HOST\n\n')
    out.append("BO_ 2047 DM_REGISTER: 8 HOST\n")
    out.append(' SG_ can_id : 0|16@1+ (1,0) [0|2047] "" MOTOR\n')
    out.append(' SG_ op : 16|8@1+ (1,0) [0|255] "" MOTOR\n')
    out.append(' SG_ register : 24|8@1+ (1,0) [0|255] "" MOTOR\n')
    out.append(' SG_ value : 32|32@1+ (1,0) [0|4294967295] "" MOTOR\n')
    out.append('\nCM_ BO_ 2047 "Register request: op 0x33 read, 0x55 write, 0xAA save, 0xCC refresh; '
               'value a u32 or a float\'s bits.";\n')
    for m in masters:
        out.append('CM_ BO_ %d "Feedback: state 0 disabled, 1 enabled, 8..14 faults. A register answer '
                   'shares this id (the request\'s bytes).";\n' % m)
    out.append('VAL_ 2047 op 51 "read" 85 "write" 170 "save" 204 "refresh" ;\n')
    for m in masters:
        out.append('VAL_ %d state 0 "disabled" 1 "enabled" 8 "over-voltage" 9 "under-voltage" 10 "over-current" '
                   '11 "MOS over-temperature" 12 "rotor over-temperature" 13 "communication lost" 14 "overload" ;\n' % m)
    with open(a.out, "w") as f:
        f.write("".join(out))


if __name__ == "__main__":
    main()
