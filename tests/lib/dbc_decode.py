#!/usr/bin/env python3
"""Decodes every frame of a candump log with a DBC (cantools: run it with
the venv's python that test_dbc.py makes) and prints what it found, one
KIND=COUNT a word (the message's name less its node or motor number),
then bad=N and the first frames that did not decode. MIT's special frames
(enter and exit motor mode, zero; Damiao's the same) share the commands'
ids and are told by their bytes first, as MIT_SPECIAL; an MIT or Damiao command whose torque sits on its
field's rail (code 0 or 4095: where a NaN or an unclamped torque would
encode, tau_max being the whole range) counts as bad. first_sdo=INDEX.SUB=VALUE names node 1's first SDO
request. --mask M looks messages up by the identifier masked by M (RobStride:
0x1F0000FF, its bits 23..8 carry data of their own; robstride_dbc.py).

  dbc_decode.py [--mask M] DBC CANDUMP"""
import sys

import cantools

SPECIAL = ("FFFFFFFFFFFFFFFC", "FFFFFFFFFFFFFFFD", "FFFFFFFFFFFFFFFE")


def main():
    args = sys.argv[1:]
    mask = None
    if args[:1] == ["--mask"]:
        mask, args = int(args[1], 0), args[2:]
    db = cantools.database.load_file(args[0], frame_id_mask=mask)
    counts, bad, first_sdo = {}, [], None
    for line in open(args[1]):
        p = line.split()
        if len(p) < 3:
            continue
        ident, data = p[2].split("#")
        if data in SPECIAL:
            counts["MIT_SPECIAL"] = counts.get("MIT_SPECIAL", 0) + 1
            continue
        try:
            m = db.get_message_by_frame_id(int(ident, 16))
            sig = m.decode(bytes.fromhex(data), decode_choices=False)
        except Exception as e:   # noqa: BLE001 (any decode failure is a finding)
            bad.append("%s: %s" % (p[2], e))
            continue
        kind = m.name.rstrip("0123456789").rstrip("_")
        counts[kind] = counts.get(kind, 0) + 1
        if m.name == "SDO_RX_1" and first_sdo is None:
            first_sdo = "%04X.%d=%d" % (sig["index"], sig["subindex"], sig["data"])
        raw = bytes.fromhex(data)
        if kind in ("MIT_CMD", "DM_CMD") and (((raw[6] & 0xF) << 8) | raw[7]) in (0, 4095):
            bad.append("%s: torque on the rail (%g)" % (p[2], sig["torque"]))
    print(" ".join("%s=%d" % kv for kv in sorted(counts.items())), "bad=%d" % len(bad),
          "first_sdo=%s" % first_sdo if first_sdo else "", *bad[:3])


main()
