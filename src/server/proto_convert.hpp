#pragma once
// flowput.v1 messages ↔ the server's plain values. Internal to the server and client targets:
// it includes the generated protobuf headers (heavy), so only .cpp files include it.
#include "flowput/v1/events.pb.h"
#include "flowput/v1/geometry.pb.h"
#include "flowput/v1/models.pb.h"
#include "flowput/v1/status.pb.h"
#include "server/runtime.hpp"

namespace flowput::server {

// Unit names as io/mesh_io.hpp reads them ("m", "cm", "mm", "inch").
std::string unit_name(flowput::v1::LengthUnit u);
flowput::v1::LengthUnit unit_enum(const std::string& name);

void to_proto(const Eigen::Vector3f& v, flowput::v1::Vec3& out);
void to_proto(const Pose& T, flowput::v1::Pose& out);
// Throw RequestError(invalid_argument) naming `where` for NaN / infinite values or a zero quaternion.
Eigen::Vector3f from_proto(const flowput::v1::Vec3& v, const std::string& where);
Pose from_proto(const flowput::v1::Pose& p, const std::string& where);

// Touch regions: metres, model frame. from_proto throws RequestError(invalid_argument) naming
// `where` for NaN / infinite values (the registry checks the rest).
void to_proto(const touch::TouchRegion& r, flowput::v1::TouchRegion& out);
touch::TouchRegion from_proto(const flowput::v1::TouchRegion& r, const std::string& where);
void to_proto(const TouchInfo& t, flowput::v1::TouchEvent& out);
TouchInfo from_proto(const flowput::v1::TouchEvent& t);

flowput::v1::Model to_proto(const ModelInfo& m);
ModelInfo from_proto(const flowput::v1::Model& m);
void to_proto(const ObjectInfo& o, flowput::v1::ObjectState& out);
ObjectInfo from_proto(const flowput::v1::ObjectState& o);
void to_proto(const Event& e, flowput::v1::Event& out);
Event from_proto(const flowput::v1::Event& e);
void to_proto(const RuntimeStatus& s, flowput::v1::GetStatusResponse& out);
RuntimeStatus from_proto(const flowput::v1::GetStatusResponse& s);

}  // namespace flowput::server
