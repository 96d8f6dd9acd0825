#!/usr/bin/env python3
"""client_example.py: a FlowPut application in Python.

    flowput serve --source sim:toy_car &
    python3 build/python/client_example.py [--address A] [--token T] [--model NAME=FILE[:unit]]
                                           [--regions FILE] [--touches] [--events N]

Registers the model (a path on the server's machine; --regions: its touch region file), prints
the server's status and then N events (default 10) as they arrive: object events, and with
--touches touch events too.
"""
import argparse
import sys

import grpc

from flowput.v1 import events_pb2
from flowput_client import FlowPut


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--address", default="127.0.0.1:50151")
    ap.add_argument("--token")
    ap.add_argument("--model", help="NAME=FILE[:unit], a mesh file on the server's machine")
    ap.add_argument("--regions", help="a touch region file (JSON, docs/TOUCH.md) for --model")
    ap.add_argument("--touches", action="store_true", help="touch events too")
    ap.add_argument("--events", type=int, default=10)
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
