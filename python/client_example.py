#!/usr/bin/env python3
"""client_example.py: a FlowPut application in Python.

    flowput serve --source sim:toy_car &
    python3 build/python/client_example.py [--address A] [--token T] [--model NAME=FILE[:unit]]
                                           [--regions FILE] [--touches] [--events N] [--element ID] [--layout]

Registers the model (a path on the server's machine; --regions: its touch region file), prints
the server's status and then N events (default 10) as they arrive: object events, and with
--touches touch events too. --element puts an 8 x 6 cm element (a PNG made here) on the table at
(0.3, -0.2) m and prints where the server's layout placed it; with --layout it hears that from
the event stream (an ElementLayout event) instead of polling GetLayout.
"""
import argparse
import struct
import sys
import time
import zlib

import grpc

from flowput.v1 import events_pb2
from flowput_client import FlowPut


def png_bytes(width, height, rgb):
    """A plain RGB PNG of one colour (the standard library only)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    row = b"\x00" + bytes(rgb) * width
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(row * height)) + chunk(b"IEND", b""))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--address", default="127.0.0.1:50151")
    ap.add_argument("--token")
    ap.add_argument("--model", help="NAME=FILE[:unit], a mesh file on the server's machine")
    ap.add_argument("--regions", help="a touch region file (JSON, docs/TOUCH.md) for --model")
    ap.add_argument("--touches", action="store_true", help="touch events too")
    ap.add_argument("--events", type=int, default=10)
    ap.add_argument("--element", help="put an element with this id and print its placement")
    ap.add_argument("--layout", action="store_true", help="with --element: wait for its ElementLayout event, not GetLayout")
    ap.add_argument("--wait", type=float, default=10, help="with --element: seconds to wait for its placement")
    args = ap.parse_args()
    fp = FlowPut(args.address, args.token)
    try:
        if args.model:
            name, _, file = args.model.partition("=")
            unit = "m"
            if ":" in file and "/" not in file.rsplit(":", 1)[1]:
                file, unit = file.rsplit(":", 1)
            regions = open(args.regions).read() if args.regions else ""
            m = fp.register_model_file(name, file, unit, regions_json=regions)
            print(f"registered model {m.id} '{m.name}': {m.triangles} triangles, {len(m.regions)} touch regions")
        s = fp.status()
        print(f"server: source {s.source.description}, {s.frame_rate_hz:.1f} frames/s, "
              f"pipeline {s.median.total_ms:.2f} ms median, {s.models} models, {len(s.objects)} objects tracked")
        if args.element and args.layout:
            before = fp.status().subscribers
            stream = fp.events(initial_state=False, objects=False, layout=True)
            for _ in range(200):  # the server has the subscription before the element goes in
                if fp.status().subscribers > before:
                    break
                time.sleep(0.02)
            fp.put_element(args.element, png_bytes(160, 120, (40, 160, 220)), 0.08, 0.06, table_point=(0.3, -0.2), draw_line=True)
            for e in stream:
                el = FlowPut.element_layout(e)
                if el and el["id"] == args.element:
                    print(f"#{e.sequence} element_layout {el['id']} {el['status']} at x {el['x']:.3f} y {el['y']:.3f} m, "
                          f"angle {el['angle']:.2f} rad, scale {el['scale']:.2f}, visible {el['visible']}", flush=True)
                    stream.cancel()
                    break
        elif args.element:
            p = fp.put_element(args.element, png_bytes(160, 120, (40, 160, 220)), 0.08, 0.06, table_point=(0.3, -0.2), draw_line=True)
            for _ in range(max(1, round(args.wait / 0.05))):
                p = next(q for q in fp.layout().placements if q.element_id == args.element)
                if p.status != "pending":
                    break
                time.sleep(0.05)
            print(f"element {p.element_id} {p.status} at x {p.centre_table.x:.3f} y {p.centre_table.y:.3f} m, "
                  f"angle {p.angle:.2f} rad, scale {p.scale:.2f}", flush=True)
        if args.events <= 0:
            return 0
        stream = fp.events(touches=args.touches)
        for n, e in enumerate(stream):
            kind = e.WhichOneof("kind")
            if kind == "touch":
                t = e.touch
                phase = events_pb2.TouchEvent.Phase.Name(t.phase)
                where = f"object {t.object_id} ({t.model_name})" if t.object_id else "the table"
                print(f"#{e.sequence} touch {phase:4s} id {t.touch_id} on {where} region '{t.region}' at "
                      f"x {t.point_table.x:.3f} y {t.point_table.y:.3f} z {t.point_table.z:.3f} m", flush=True)
                if n + 1 >= args.events:
                    stream.cancel()
                    break
                continue
            o = getattr(e, kind).object
            t = o.T_table_object.translation
            print(f"#{e.sequence} {kind:17s} object {o.object_id} ({o.model_name}) at x {t.x:.3f} y {t.y:.3f} m, "
                  f"confidence {o.confidence:.2f}", flush=True)
            if n + 1 >= args.events:
                stream.cancel()
                break
    except grpc.RpcError as e:
        if e.code() != grpc.StatusCode.CANCELLED:
            print(f"client_example.py: {e.code().name}: {e.details()}", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
