#!/usr/bin/env python3
"""Writes a DBC file describing the CANopen CiA 402 frames hexforce's
driver (drivers/driver_cia402.c) exchanges with its drives, so that
cantools, SavvyCAN or any DBC-aware tool decodes a recorded bus.

  cia402_dbc.py --out FILE [--nodes 1-3]

Per node n: RPDO1 (0x200 + n: controlword, target torque in per-mille of
the rated torque), TPDO1 (0x180 + n: statusword, position in counts),
TPDO2 (0x280 + n: velocity, torque in per-mille), SDO requests (0x600 + n)
and answers (0x580 + n: command specifier, index, subindex, data), and the
heartbeat (0x700 + n: the NMT state); for the bus, NMT (0x000: command,
node) and SYNC (0x080, empty). CANopen data is little-endian (Intel). The
PDO mapping is the one the driver's bring-up writes over SDO."""
import argparse

NMT_COMMANDS = {1: "start", 2: "stop", 128: "enter pre-operational", 129: "reset node",
                130: "reset communication"}
NMT_STATES = {0: "boot-up", 4: "stopped", 5: "operational", 127: "pre-operational"}
SDO_COMMANDS = {0x23: "write 4 bytes", 0x27: "write 3 bytes", 0x2B: "write 2 bytes", 0x2F: "write 1 byte",
                0x40: "read", 0x60: "write confirmed", 0x80: "abort"}


def sig(name, start, bits, signed, unit, receiver, scale=1, lo=None, hi=None):
    if lo is None:
        lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2 ** bits - 1)
    return ' SG_ %s : %d|%d@1%s (%g,0) [%d|%d] "%s" %s\n' % (
        name, start, bits, "-" if signed else "+", scale, lo, hi, unit, receiver)


def values(msg_id, signal, table):
    return "VAL_ %d %s %s ;\n" % (msg_id, signal, " ".join('%d "%s"' % kv for kv in sorted(table.items())))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--nodes", default="1-3", help="node ids, e.g. 1-3 or 1,2,5 (1..127)")
    a = ap.parse_args()
    nodes = []
    for part in a.nodes.split(","):
        lo, _, hi = part.partition("-")
        nodes.extend(range(int(lo), int(hi or lo) + 1))
    if not nodes or min(nodes) < 1 or max(nodes) > 127:
        raise SystemExit("cia402_dbc: node ids are 1..127")
    out = ['VERSION "hexforce CiA 402, cyclic synchronous torque"\n\nNS_ :\n\nBS_:\n\nBU_: HOST DRIVE\n\n']
    vals, comments = [], []
    out.append("BO_ 0 NMT: 2 HOST\n" + sig("command", 0, 8, False, "", "DRIVE") + sig("node", 8, 8, False, "", "DRIVE")
               + "\n")
    vals.append(values(0, "command", NMT_COMMANDS))
    out.append("BO_ 128 SYNC: 0 HOST\n\n")
    comments.append('CM_ BO_ 128 "One a bus a cycle: RPDO1 applies at it, and the TPDOs answer it.";\n')
    for n in nodes:
        out.append("BO_ %d RPDO1_%d: 4 HOST\n" % (0x200 + n, n))
        out.append(sig("controlword", 0, 16, False, "", "DRIVE"))
        out.append(sig("target_torque", 16, 16, True, "permille", "DRIVE"))
        out.append("\nBO_ %d TPDO1_%d: 6 DRIVE\n" % (0x180 + n, n))
        out.append(sig("statusword", 0, 16, False, "", "HOST"))
        out.append(sig("position", 16, 32, True, "counts", "HOST"))
        out.append("\nBO_ %d TPDO2_%d: 6 DRIVE\n" % (0x280 + n, n))
        out.append(sig("velocity", 0, 32, True, "counts/s", "HOST"))
        out.append(sig("torque", 32, 16, True, "permille", "HOST"))
        for cob, name, sender, receiver in ((0x600, "SDO_RX", "HOST", "DRIVE"), (0x580, "SDO_TX", "DRIVE", "HOST")):
            out.append("\nBO_ %d %s_%d: 8 %s\n" % (cob + n, name, n, sender))
            out.append(sig("command", 0, 8, False, "", receiver))
            out.append(sig("index", 8, 16, False, "", receiver))
            out.append(sig("subindex", 24, 8, False, "", receiver))
            out.append(sig("data", 32, 32, False, "", receiver))
            vals.append(values(cob + n, "command", SDO_COMMANDS))
        out.append("\nBO_ %d HEARTBEAT_%d: 1 DRIVE\n" % (0x700 + n, n))
        out.append(sig("state", 0, 8, False, "", "HOST"))
        out.append("\n")
        vals.append(values(0x700 + n, "state", NMT_STATES))
        comments.append('CM_ BO_ %d "Node %d: 0x6040 controlword, 0x6071 target torque (per-mille of 0x6076, '
                        'the rated torque).";\n' % (0x200 + n, n))
        comments.append('CM_ BO_ %d "Node %d: 0x6041 statusword, 0x6064 position actual.";\n' % (0x180 + n, n))
        comments.append('CM_ BO_ %d "Node %d: 0x606C velocity actual, 0x6077 torque actual (per-mille).";\n'
                        % (0x280 + n, n))
    with open(a.out, "w") as f:
        f.write("".join(out) + "\n" + "".join(comments) + "".join(vals))


if __name__ == "__main__":
    main()
