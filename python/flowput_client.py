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
from flowput.v1 import content_pb2, content_pb2_grpc, elements_pb2, elements_pb2_grpc, surface_pb2, surface_pb2_grpc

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
        self.elements = elements_pb2_grpc.ElementsStub(self.channel)
        self.surface = surface_pb2_grpc.SurfaceStub(self.channel)
        self.content = content_pb2_grpc.ObjectContentStub(self.channel)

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

    def set_model_regions(self, name, regions_json=""):
        """Replaces a registered model's touch regions (a region file's text; empty clears them)."""
        req = models_pb2.SetModelRegionsRequest(name=name, regions_json=regions_json)
        return self._call(self.models.SetModelRegions, req).model

    def list_models(self):
        return list(self._call(self.models.ListModels, models_pb2.ListModelsRequest()).models)

    def status(self):
        return self._call(self.status_stub.GetStatus, status_pb2.GetStatusRequest())

    def restart_source(self):
        return self._call(self.status_stub.RestartSource, status_pb2.RestartSourceRequest()).source

    def events(self, initial_state=True, objects=True, touches=False, layout=False):
        """The event stream (an iterator of flowput.v1.Event; cancel() it to stop). Touch events have
        kind "touch": e.touch.phase (events_pb2.TouchEvent.DOWN / MOVE / UP), touch_id, object_id
        (0 = the table), region, point_table, point_object, normal_table. With layout=True also
        kind "element_layout" whenever an element's place changed: e.element_layout.element_id,
        centre_table (x, y metres), angle, scale, visible, status, reason (see element_layouts)."""
        req = events_pb2.SubscribeRequest(objects=objects, touches=touches, layout=layout, initial_state=initial_state)
        return self.events_stub.Subscribe(req, metadata=self.metadata)

    @staticmethod
    def element_layout(event):
        """An element_layout event as a dict (None for other kinds): id, x, y (metres, table frame),
        angle (radians), scale, visible, status, reason."""
        if event.WhichOneof("kind") != "element_layout":
            return None
        l = event.element_layout
        return {"id": l.element_id, "x": l.centre_table.x, "y": l.centre_table.y, "angle": l.angle, "scale": l.scale,
                "visible": l.visible, "status": l.status, "reason": l.reason}

    def set_object_pose(self, name, x, y, yaw=0.0, z=0.0):
        """Simulation only: the named scenario object stands at (x, y, z) metres, turned by yaw radians."""
        import math
        pose = geometry_pb2.Pose(translation=geometry_pb2.Vec3(x=x, y=y, z=z),
                                 rotation=geometry_pb2.Quaternion(w=math.cos(yaw / 2), z=math.sin(yaw / 2)))
        return self._call(self.sim.SetObjectPose, simulation_pb2.SetObjectPoseRequest(name=name, T_table_object=pose))

    def clear_overrides(self):
        return self._call(self.sim.ClearOverrides, simulation_pb2.ClearOverridesRequest())

    # Elements (docs/API.md "Elements"). `png` is the content as PNG bytes.
    @staticmethod
    def _anchor(table_point=None, object_id=0, point_object=(0.0, 0.0, 0.0)):
        if object_id:
            x, y, z = point_object
            return elements_pb2.Anchor(object_point=elements_pb2.ObjectPoint(object_id=object_id, point_object=geometry_pb2.Vec3(x=x, y=y, z=z)))
        x, y = table_point
        return elements_pb2.Anchor(table_point=geometry_pb2.Vec3(x=x, y=y))

    def put_element(self, element_id, png, width, height, table_point=None, object_id=0, point_object=(0.0, 0.0, 0.0),
                    draw_line=False, facing=0.0, pinned=False, priority=0, **weights):
        """Adds or replaces an element; returns its Placement (status "pending" until laid out).
        weights: max_distance, weight_distance, weight_projectability, weight_facing, weight_stability, min_scale."""
        c = elements_pb2.LayoutConstraints(draw_line=draw_line, **weights)
        e = elements_pb2.Element(element_id=element_id, content=geometry_pb2.Image(encoding=geometry_pb2.Image.PNG, data=png),
                                 size=geometry_pb2.Vec2(x=width, y=height), anchor=self._anchor(table_point, object_id, point_object),
                                 constraints=c, user_facing_angle=facing, pinned=pinned, priority=priority)
        return self._call(self.elements.PutElement, elements_pb2.PutElementRequest(element=e)).placement

    def update_element(self, element, fields):
        """element: a flowput.v1.Element with the fields named in `fields` set."""
        return self._call(self.elements.UpdateElement, elements_pb2.UpdateElementRequest(element=element, fields=fields)).placement

    def move_element(self, element_id, table_point=None, object_id=0, point_object=(0.0, 0.0, 0.0)):
        req = elements_pb2.MoveElementRequest(element_id=element_id, anchor=self._anchor(table_point, object_id, point_object))
        return self._call(self.elements.MoveElement, req).placement

    def remove_element(self, element_id):
        return self._call(self.elements.RemoveElement, elements_pb2.RemoveElementRequest(element_id=element_id)).placement

    def layout(self):
        """GetLayoutResponse: placements (centre_table, angle, scale, visible, reason, status), layout_update, status."""
        return self._call(self.elements.GetLayout, elements_pb2.GetLayoutRequest())

    # Surface.
    def set_weights(self, colour_edges=1.0, darkness=1.0, depth_edges=1.0, user_mask=1.0):
        w = surface_pb2.ProjectabilityWeights(colour_edges=colour_edges, darkness=darkness, depth_edges=depth_edges, user_mask=user_mask)
        return self._call(self.surface.SetWeights, surface_pb2.SetWeightsRequest(weights=w))

    def set_user_mask(self, gray_bytes=None, width=0, height=0):
        """RAW_GRAY8 bytes (0 fine .. 255 do not project) over the table map; None clears it."""
        req = surface_pb2.SetUserMaskRequest()
        if gray_bytes is not None:
            req.mask.CopyFrom(geometry_pb2.Image(encoding=geometry_pb2.Image.RAW_GRAY8, width=width, height=height, data=gray_bytes))
        return self._call(self.surface.SetUserMask, req)

    def get_map(self):
        """GetMapResponse: map (PNG of P, 0 ideal .. 255 unusable), origin_table, cell."""
        return self._call(self.surface.GetMap, surface_pb2.GetMapRequest(encoding=geometry_pb2.Image.PNG))

    # Object content.
    def set_region_colours(self, object_id, colours, model_id=0):
        """colours: {region name: 0xRRGGBBAA}."""
        rc = content_pb2.RegionColors(colors=[content_pb2.RegionColor(region=k, rgba=v) for k, v in colours.items()])
        req = content_pb2.SetObjectTextureRequest(object_id=object_id, model_id=model_id, region_colors=rc)
        return self._call(self.content.SetObjectTexture, req)

    def set_object_texture(self, object_id, png, model_id=0):
        req = content_pb2.SetObjectTextureRequest(object_id=object_id, model_id=model_id,
                                                  uv_image=geometry_pb2.Image(encoding=geometry_pb2.Image.PNG, data=png))
        return self._call(self.content.SetObjectTexture, req)

    def set_context_layer(self, object_id, png, metres_per_pixel, yaw=0.0):
        req = content_pb2.SetContextLayerRequest(object_id=object_id, image=geometry_pb2.Image(encoding=geometry_pb2.Image.PNG, data=png),
                                                 metres_per_pixel=metres_per_pixel, yaw=yaw)
        return self._call(self.content.SetContextLayer, req)

    def clear_object_content(self, object_id):
        return self._call(self.content.ClearObjectContent, content_pb2.ClearObjectContentRequest(object_id=object_id))

