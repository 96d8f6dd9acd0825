#!/usr/bin/env python3
"""An app over gRPC: a button beside the model's object that counts the taps on it.

    flowput serve --source sim:toy_car &
    python3 tap_counter.py --model /path/on/the/server/toy_car.ply [--address 127.0.0.1:50151]
"""
import argparse
import os
import struct
import sys
import zlib

import grpc
from flowput.v1 import events_pb2
from flowput_client import FlowPut  # build/python, on PYTHONPATH


def card(taps, width=160, height=100):
    """A white PNG with a blue bar per tap (any PNG will do: text, a photo, a toolkit's output)."""
    rows = b""
    for y in range(height):
        row = bytearray(b"\xff" * 3 * width)
        for k in range(min(taps, 10)):
            if 20 <= y < 80:
                row[3 * (10 + 15 * k):3 * (20 + 15 * k)] = bytes((30, 90, 200)) * 10
        rows += b"\x00" + bytes(row)
    chunk = lambda kind, data: struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--address", default="127.0.0.1:50151")
    ap.add_argument("--model", required=True, help="a PLY, STL or OBJ file on the server's machine, in metres")
    args = ap.parse_args()
    fp = FlowPut(args.address)
    name = os.path.splitext(os.path.basename(args.model))[0]
    fp.register_model_file(name, args.model, "m")
    taps, button, object_id = 0, None, 0
    try:
        for e in fp.events(objects=True, touches=True):  # blocks; the tracked objects come first
            kind = e.WhichOneof("kind")
            if kind == "object_recognised" and not button and e.object_recognised.object.model_name == name:
                object_id = e.object_recognised.object.object_id
                button = "taps-%d" % object_id
                fp.put_element(button, card(0), 0.08, 0.05, object_id=object_id, draw_line=True)  # 8 x 5 cm
                print("ready", button, flush=True)
            elif kind == "touch" and e.touch.phase == events_pb2.TouchEvent.DOWN and button and e.touch.element_id == button:
                taps += 1
                fp.put_element(button, card(taps), 0.08, 0.05, object_id=object_id, draw_line=True)  # replaces it
                print("tapped", taps, flush=True)
    except grpc.RpcError as err:
        print("tap_counter.py: %s: %s" % (err.code().name, err.details()), file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
