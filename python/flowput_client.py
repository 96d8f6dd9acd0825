"""A small Python client of the FlowPut API (proto/flowput/v1), over the code grpc_tools.protoc
generates from the same proto into build/python/flowput/v1 (the build copies this file there).

    from flowput_client import FlowPut
    fp = FlowPut("127.0.0.1:50151", token=None)
    fp.register_model_file("car", "/path/car.ply", unit="mm")
    for event in fp.events(touches=True):  # flowput.v1.Event messages
        print(event.WhichOneof("kind"), event.sequence)

Errors are grpc.RpcError with .code() and .details() (the server's reason).
Requires Debian's python3-grpcio and python3-protobuf.
"""
import grpc

from flowput.v1 import events_pb2, events_pb2_grpc, geometry_pb2, models_pb2, models_pb2_grpc
from flowput.v1 import simulation_pb2, simulation_pb2_grpc, status_pb2, status_pb2_grpc

UNITS = {"m": models_pb2.METRE, "cm": models_pb2.CENTIMETRE, "mm": models_pb2.MILLIMETRE, "inch": models_pb2.INCH}


class FlowPut:
    def __init__(self, address="127.0.0.1:50151", token=None, timeout=30.0):
        self.channel = grpc.insecure_channel(address, options=[("grpc.max_send_message_length", 80 << 20)])
        self.metadata = [("authorization", "Bearer " + token)] if token else []
        self.timeout = timeout
        self.models = models_pb2_grpc.ModelsStub(self.channel)
        self.events_stub = events_pb2_grpc.EventsStub(self.channel)
        self.status_stub = status_pb2_grpc.StatusStub(self.channel)
        self.sim = simulation_pb2_grpc.SimulationStub(self.channel)

    def _call(self, rpc, request):
        return rpc(request, metadata=self.metadata, timeout=self.timeout)

    def register_model_file(self, name, path, unit="m", symmetric=False, regions_json=""):
        """regions_json: a touch region file's text (docs/TOUCH.md), "" for none."""
        req = models_pb2.RegisterModelRequest(name=name, mesh_path=path, unit=UNITS[unit], symmetric=symmetric,
                                              regions_json=regions_json)
        return self._call(self.models.RegisterModel, req).model

    def register_model_bytes(self, name, data, fmt, unit="m", symmetric=False, regions_json=""):
        req = models_pb2.RegisterModelRequest(name=name, mesh_data=data, format=fmt, unit=UNITS[unit], symmetric=symmetric,
                                              regions_json=regions_json)
        return self._call(self.models.RegisterModel, req).model

    def list_models(self):
        return list(self._call(self.models.ListModels, models_pb2.ListModelsRequest()).models)

    def status(self):
        return self._call(self.status_stub.GetStatus, status_pb2.GetStatusRequest())

    def restart_source(self):
        return self._call(self.status_stub.RestartSource, status_pb2.RestartSourceRequest()).source

    def events(self, initial_state=True, objects=True, touches=False):
        """The event stream (an iterator of flowput.v1.Event; cancel() it to stop). Touch events have
        kind "touch": e.touch.phase (events_pb2.TouchEvent.DOWN / MOVE / UP), touch_id, object_id
        (0 = the table), region, point_table, point_object, normal_table."""
        req = events_pb2.SubscribeRequest(objects=objects, touches=touches, initial_state=initial_state)
        return self.events_stub.Subscribe(req, metadata=self.metadata)

    def set_object_pose(self, name, x, y, yaw=0.0, z=0.0):
        """Simulation only: the named scenario object stands at (x, y, z) metres, turned by yaw radians."""
        import math
        pose = geometry_pb2.Pose(translation=geometry_pb2.Vec3(x=x, y=y, z=z),
                                 rotation=geometry_pb2.Quaternion(w=math.cos(yaw / 2), z=math.sin(yaw / 2)))
        return self._call(self.sim.SetObjectPose, simulation_pb2.SetObjectPoseRequest(name=name, T_table_object=pose))

    def clear_overrides(self):
        return self._call(self.sim.ClearOverrides, simulation_pb2.ClearOverridesRequest())
