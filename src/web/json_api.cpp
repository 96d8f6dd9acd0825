#include "web/json_api.hpp"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/message.h>
#include <google/protobuf/util/json_util.h>

#include <nlohmann/json.hpp>

#include <memory>

#include "flowput/v1/content.pb.h"
#include "flowput/v1/elements.pb.h"
#include "flowput/v1/events.pb.h"
#include "flowput/v1/models.pb.h"
#include "flowput/v1/simulation.pb.h"
#include "flowput/v1/status.pb.h"
#include "flowput/v1/surface.pb.h"
#include "server/proto_convert.hpp"

namespace flowput::web {

namespace pb = google::protobuf;
namespace v1 = ::flowput::v1;
using nlohmann::json;

namespace {

const char* const kServices[] = {"Models", "Elements", "ObjectContent", "Surface", "Status", "Simulation", "Events"};

// The generated descriptors of every service: named here, so the linker keeps their files and
// their descriptors are in the generated pool.
const pb::FileDescriptor* const kFiles[] = {
    v1::Model::descriptor()->file(),          v1::Element::descriptor()->file(), v1::SetObjectTextureRequest::descriptor()->file(),
    v1::GetMapRequest::descriptor()->file(),  v1::GetStatusRequest::descriptor()->file(), v1::SimState::descriptor()->file(),
    v1::Event::descriptor()->file()};

const pb::ServiceDescriptor* service(const std::string& name) {
  (void)kFiles;
  return pb::DescriptorPool::generated_pool()->FindServiceByName("flowput.v1." + name);
}

pb::util::JsonPrintOptions print_options() {
  pb::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  return o;
}

std::string print(const pb::Message& m) {
  std::string out;
  const auto st = pb::util::MessageToJsonString(m, &out, print_options());
  if (!st.ok()) throw MessageError("INTERNAL", "cannot print " + m.GetTypeName() + " as JSON: " + std::string(st.message()));
  return out;
}

std::unique_ptr<pb::Message> make(const void* descriptor) {
  const pb::Message* proto = pb::MessageFactory::generated_factory()->GetPrototype(static_cast<const pb::Descriptor*>(descriptor));
  return std::unique_ptr<pb::Message>(proto->New());
}

std::string type_name(const json& j) {
  return j.type_name();
}

bool get_bool(const json& obj, const char* key, const std::string& where, const std::string& id) {
  const auto it = obj.find(key);
  if (it == obj.end()) return false;
  if (!it->is_boolean()) throw MessageError("INVALID_ARGUMENT", where + "." + key + " must be true or false, not " + type_name(*it), id);
  return it->get<bool>();
}

}  // namespace

ClientMessage parse_client_message(std::string_view text) {
  json j;
  try {
    j = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    throw MessageError("INVALID_ARGUMENT", std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) throw MessageError("INVALID_ARGUMENT", "a message is a JSON object, not " + type_name(j));
  ClientMessage m;
  if (const auto it = j.find("id"); it != j.end()) {
    if (!it->is_number_integer() && !it->is_string()) throw MessageError("INVALID_ARGUMENT", "id must be an integer or a string, not " + type_name(*it));
    m.id_json = it->dump();
  }
  const std::string& id = m.id_json;
  const char* kinds[] = {"call", "subscribe", "unsubscribe", "frames", "record"};
  int found = -1;
  for (const auto& [key, value] : j.items()) {
    if (key == "id" || key == "request") continue;
    int k = -1;
    for (int i = 0; i < 5; ++i)
      if (key == kinds[i]) k = i;
    if (k < 0) throw MessageError("INVALID_ARGUMENT", "unknown message key '" + key + "': a message has an id and one of call, subscribe, unsubscribe, frames, record", id);
    if (found >= 0) throw MessageError("INVALID_ARGUMENT", std::string("a message is one of call, subscribe, unsubscribe, frames, record, not both ") + kinds[found] + " and " + key, id);
    found = k;
  }
  if (found < 0) throw MessageError("INVALID_ARGUMENT", "unknown message: give one of call, subscribe, unsubscribe, frames, record", id);
  m.kind = static_cast<ClientMessage::Kind>(found);
  if (j.contains("request") && m.kind != ClientMessage::Kind::call) throw MessageError("INVALID_ARGUMENT", "request goes with call only", id);
  const json& body = j[kinds[found]];
  switch (m.kind) {
    case ClientMessage::Kind::call: {
      if (!body.is_string()) throw MessageError("INVALID_ARGUMENT", "call must be \"Service/Method\", not " + type_name(body), id);
      m.method = body.get<std::string>();
      if (const auto it = j.find("request"); it != j.end()) {
        if (!it->is_object()) throw MessageError("INVALID_ARGUMENT", "request must be an object (the RPC's request message), not " + type_name(*it), id);
        m.request_json = it->dump();
      }
      break;
    }
    case ClientMessage::Kind::subscribe: {
      if (!body.is_object()) throw MessageError("INVALID_ARGUMENT", "subscribe must be an object (flowput.v1.SubscribeRequest), not " + type_name(body), id);
      for (const auto& [key, value] : body.items())
        if (key != "objects" && key != "touches" && key != "layout" && key != "initial_state")
          throw MessageError("INVALID_ARGUMENT", "subscribe." + key + ": unknown field (objects, touches, layout, initial_state)", id);
      m.objects = get_bool(body, "objects", "subscribe", id);
      m.touches = get_bool(body, "touches", "subscribe", id);
      m.layout = get_bool(body, "layout", "subscribe", id);
      m.initial_state = get_bool(body, "initial_state", "subscribe", id);
      if (!m.objects && !m.touches && !m.layout)
        throw MessageError("INVALID_ARGUMENT", "subscribe to something: set objects, touches, layout or several", id);
      break;
    }
    case ClientMessage::Kind::unsubscribe:
      if (!body.is_object() || !body.empty()) throw MessageError("INVALID_ARGUMENT", "unsubscribe takes an empty object {}", id);
      break;
    case ClientMessage::Kind::frames: {
      if (!body.is_object()) throw MessageError("INVALID_ARGUMENT", "frames must be an object {depth, color, ir, rate_hz}, not " + type_name(body), id);
      for (const auto& [key, value] : body.items())
        if (key != "depth" && key != "color" && key != "ir" && key != "rate_hz") throw MessageError("INVALID_ARGUMENT", "frames." + key + ": unknown field (depth, color, ir, rate_hz)", id);
      m.depth = get_bool(body, "depth", "frames", id);
      m.color = get_bool(body, "color", "frames", id);
      m.ir = get_bool(body, "ir", "frames", id);
      if (const auto it = body.find("rate_hz"); it != body.end()) {
        if (!it->is_number() || !(it->get<double>() >= 0) || it->get<double>() > 1000)
          throw MessageError("INVALID_ARGUMENT", "frames.rate_hz must be a number 0..1000", id);
        m.rate_hz = it->get<double>();
      } else {
        m.rate_hz = m.depth || m.color || m.ir ? 1e9 : 0;  // as often as the server sends them
      }
      break;
    }
    case ClientMessage::Kind::record: {
      if (!body.is_object()) throw MessageError("INVALID_ARGUMENT", "record must be an object {name, max_seconds} or {stop: true} or {}, not " + type_name(body), id);
      for (const auto& [key, value] : body.items())
        if (key != "name" && key != "max_seconds" && key != "stop") throw MessageError("INVALID_ARGUMENT", "record." + key + ": unknown field (name, max_seconds, stop)", id);
      m.record_stop = get_bool(body, "stop", "record", id);
      if (const auto it = body.find("name"); it != body.end()) {
        if (!it->is_string()) throw MessageError("INVALID_ARGUMENT", "record.name must be a string, not " + type_name(*it), id);
        m.record_name = it->get<std::string>();
        if (m.record_name.empty()) throw MessageError("INVALID_ARGUMENT", "record.name must not be empty", id);
      }
      if (const auto it = body.find("max_seconds"); it != body.end()) {
        if (!it->is_number() || !(it->get<double>() > 0)) throw MessageError("INVALID_ARGUMENT", "record.max_seconds must be a number > 0", id);
        m.record_max_seconds = it->get<double>();
      }
      if (m.record_stop && !m.record_name.empty()) throw MessageError("INVALID_ARGUMENT", "record: name starts a recording, stop ends one: not both", id);
      if (m.record_name.empty() && m.record_max_seconds > 0) throw MessageError("INVALID_ARGUMENT", "record.max_seconds goes with name", id);
      break;
    }
  }
  return m;
}

std::vector<std::string> json_calls() {
  std::vector<std::string> out;
  for (const char* s : kServices) {
    const pb::ServiceDescriptor* sd = service(s);
    if (!sd) continue;
    for (int i = 0; i < sd->method_count(); ++i) {
      const pb::MethodDescriptor* md = sd->method(i);
      if (!md->client_streaming() && !md->server_streaming()) out.push_back(std::string(s) + "/" + md->name());
    }
  }
  return out;
}

CallTarget find_call(const std::string& method) {
  const auto slash = method.find('/');
  const pb::ServiceDescriptor* sd = slash == std::string::npos ? nullptr : service(method.substr(0, slash));
  const pb::MethodDescriptor* md = sd ? sd->FindMethodByName(method.substr(slash + 1)) : nullptr;
  if (md && (md->client_streaming() || md->server_streaming()))
    throw MessageError("UNIMPLEMENTED", "call " + method + " is a stream: on the socket, send {\"subscribe\": {...}} for events");
  if (!md) {
    std::string names;
    for (const std::string& c : json_calls()) names += (names.empty() ? "" : ", ") + c;
    throw MessageError("UNIMPLEMENTED", "unknown call '" + method + "' (the calls: " + names + ")");
  }
  return CallTarget{"/" + sd->full_name() + "/" + md->name(), md->input_type(), md->output_type()};
}

std::string request_bytes(const CallTarget& call, const std::string& json_text, const std::string& where) {
  std::unique_ptr<pb::Message> m = make(call.input);
  pb::util::JsonParseOptions o;
  o.ignore_unknown_fields = false;
  const auto st = pb::util::JsonStringToMessage(json_text, m.get(), o);
  if (!st.ok()) throw MessageError("INVALID_ARGUMENT", where + ": not a " + m->GetTypeName() + ": " + std::string(st.message()));
  std::string bytes;
  m->SerializeToString(&bytes);
  return bytes;
}

std::string response_json(const CallTarget& call, const std::string& bytes) {
  std::unique_ptr<pb::Message> m = make(call.output);
  if (!m->ParseFromString(bytes)) throw MessageError("INTERNAL", "the server's response is not a " + m->GetTypeName());
  return print(*m);
}

std::string event_json(const server::Event& e) {
  v1::Event msg;
  server::to_proto(e, msg);
  return print(msg);
}

std::string events_message(const std::vector<const std::string*>& events) {
  size_t n = 12;
  for (const std::string* e : events) n += e->size() + 1;
  std::string out;
  out.reserve(n);
  out += "{\"events\":[";
  for (size_t i = 0; i < events.size(); ++i) {
    if (i) out += ',';
    out += *events[i];
  }
  out += "]}";
  return out;
}

std::string reply_message(const std::string& id_json, const std::string& response) {
  return "{\"id\":" + (id_json.empty() ? std::string("null") : id_json) + ",\"response\":" + response + "}";
}

std::string error_message(const std::string& id_json, const std::string& code, const std::string& message) {
  json j;
  j["id"] = id_json.empty() ? json(nullptr) : json::parse(id_json);
  j["error"] = {{"code", code}, {"message", message}};
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string hello_message(size_t max_message_bytes, double max_frame_rate_hz) {
  json j;
  j["hello"] = {{"server", "flowput"},
                {"protocol", 1},
                {"calls", json_calls()},
                {"max_message_bytes", max_message_bytes},
                {"max_frame_rate_hz", max_frame_rate_hz}};
  return j.dump();
}

std::string binary_message(const std::string& header_json, std::string_view payload) {
  std::string out;
  out.reserve(4 + header_json.size() + payload.size());
  const auto n = static_cast<std::uint32_t>(header_json.size());
  for (int i = 0; i < 4; ++i) out += static_cast<char>((n >> (8 * i)) & 0xFF);
  out += header_json;
  out.append(payload.data(), payload.size());
  return out;
}

std::string status_code_name(int code) {
  static const char* const names[] = {"OK", "CANCELLED", "UNKNOWN", "INVALID_ARGUMENT", "DEADLINE_EXCEEDED", "NOT_FOUND", "ALREADY_EXISTS",
                                      "PERMISSION_DENIED", "RESOURCE_EXHAUSTED", "FAILED_PRECONDITION", "ABORTED", "OUT_OF_RANGE",
                                      "UNIMPLEMENTED", "INTERNAL", "UNAVAILABLE", "DATA_LOSS", "UNAUTHENTICATED"};
  return code >= 0 && code <= 16 ? names[code] : "UNKNOWN";
}

}  // namespace flowput::web
