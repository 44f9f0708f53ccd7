#!/usr/bin/env python3
"""Writes the seed corpus for proto_fuzzer (valid messages of every type and a few broken ones).

Run from the repository root: python3 proto/fuzz/make_seed_corpus.py
"""
import os
import struct

MAGIC, VERSION = 0x52564F46, 2
out = os.path.join(os.path.dirname(__file__), "corpus")
os.makedirs(out, exist_ok=True)


def s(text):
    b = text.encode()
    return struct.pack("<H", len(b)) + b


def msg(mtype, payload, version=VERSION, magic=MAGIC, length=None):
    n = len(payload) if length is None else length
    return struct.pack("<IHHI", magic, version, mtype, n) + payload


ident = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
seeds = {
    "hello": msg(1, s("client") + struct.pack("<H", 2) + s("F2") + bytes([0, 0]) + s("") + s("")),
    "hello_parallel": msg(1, s("c") + struct.pack("<H", 2) + s("5,8,18") + bytes([1, 4]) + s("tok") + s("")),
    "hello_objects": msg(1, s("c") + struct.pack("<H", 2) + s("SEMA_FOV") + bytes([0, 0]) + s("") + s("drop:background")),
    "welcome": msg(2, struct.pack("<Q", 7) + s("srv") + struct.pack("<qII4f", 5, 640, 480, 525, 525, 319.5, 239.5)
                   + struct.pack("<16f", *ident) + s("F2") + bytes([1]) + struct.pack("<H", 1) + s("F1") + bytes([3]) + struct.pack("<3f", 5, 8, 18)),
    "gaze": msg(3, struct.pack("<qI3f3f16fB", 1, 2, 0, 0, 0, 0, 0, 1, *ident, 0)),
    "set_condition": msg(4, s("continuous")),
    "chunk": msg(5, struct.pack("<QHHqq5f3fBI", 1, 0, 2, 10, 11, 1, 2, 3, 4, 5, 0.01, 0, 5, 1, 0)
                 + struct.pack("<IBhf4H", 0, 0, -1, 0, 0, 0, 0, 0) + s("")),
    "chunk_object": msg(5, struct.pack("<QHHqq5f3fBI", 1, 0, 2, 10, 11, 1, 2, 3, 4, 5, 0.01, 0, 5, 1, 0)
                        + struct.pack("<IBhf4H", 7, 1, 56, 0.75, 10, 20, 30, 40) + s("chair")),
    "object_filter": msg(10, bytes([2]) + struct.pack("<HI", 1, 7) + struct.pack("<H", 1) + s("background")),
    "ping": msg(6, struct.pack("<qI", 1, 1)),
    "pong": msg(7, struct.pack("<qIqq", 1, 1, 2, 3)),
    "bye": msg(8, s("done")),
    "join": msg(9, struct.pack("<QB", 7, 1) + s("")),
    "bad_magic": msg(8, s("x"), magic=0x12345678),
    "bad_version": msg(8, s("x"), version=9),
    "oversize": msg(5, b"", length=0x7FFFFFFF),
    "truncated": msg(3, struct.pack("<qI", 1, 2)),
    "two_messages": msg(6, struct.pack("<qI", 1, 1)) + msg(8, s("bye")),
}
for name, data in seeds.items():
    with open(os.path.join(out, name), "wb") as f:
        f.write(data)
print(f"wrote {len(seeds)} seeds to {out}")
