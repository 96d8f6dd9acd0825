#pragma once
// The web socket's JSON messages (docs/API.md "Web socket"): events as the proto3 JSON mapping of
// flowput.v1.Event, the client's messages (call, subscribe, unsubscribe, frames, record) parsed and
// checked, and any unary RPC of proto/flowput/v1 turned from JSON into its protobuf request and
// its response back into JSON by the protobuf descriptors (google::protobuf::util's JSON util),
// so there is no second schema to keep: the proto is the schema.
//
// No networking here (web_server.cpp carries the bytes). Thread safety: free functions, safe
// from any thread.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "server/event.hpp"

namespace flowput::web {

// A client message the server refuses, with the gRPC status code name it reports
// ("INVALID_ARGUMENT", "UNIMPLEMENTED", ...) and the message's id when it had one.
class MessageError : public std::runtime_error {
 public:
  MessageError(std::string status, const std::string& message, std::string id = {})
      : std::runtime_error(message), code(std::move(status)), id_json(std::move(id)) {}
  std::string code;
  std::string id_json;  // the id as JSON text ("7", "\"a\""), empty when none
};

// One message from a client.
struct ClientMessage {
  enum class Kind { call, subscribe, unsubscribe, frames, record };
  Kind kind = Kind::call;
  std::string id_json;          // the client's id as JSON text, echoed in the reply; empty: none
  // call: "Service/Method" (e.g. "Elements/PutElement") and the request as JSON text.
  std::string method;
  std::string request_json = "{}";
  // subscribe: flowput.v1.SubscribeRequest's fields.
  bool objects = false, touches = false, layout = false, initial_state = false;
  // frames: which images, at most how many a second (0: none).
  bool depth = false, color = false, ir = false;
  double rate_hz = 0;
  // record: a name starts a recording (recorder.hpp), stop ends it, neither asks how it goes.
  std::string record_name;
  bool record_stop = false;
  double record_max_seconds = 0;   // 0: the server's limit
};

// Parses and checks one text message. Throws MessageError: malformed JSON (with the parser's
// byte position), not an object, no or several of call / subscribe / unsubscribe / frames / record, an
// unknown key, a wrong type.
ClientMessage parse_client_message(std::string_view text);

// A unary RPC the socket serves.
struct CallTarget {
  std::string path;             // "/flowput.v1.Elements/PutElement"
  const void* input = nullptr;  // google::protobuf::Descriptor of the request
  const void* output = nullptr; // and of the response
};
// "Service/Method" → the RPC; MessageError UNIMPLEMENTED for an unknown one or a stream
// (naming the calls there are).
CallTarget find_call(const std::string& method);
// Every unary RPC of flowput.v1 as "Service/Method".
std::vector<std::string> json_calls();
// JSON → the request's protobuf bytes (unknown fields refused); MessageError INVALID_ARGUMENT
// with the parser's reason, `where` first.
std::string request_bytes(const CallTarget& call, const std::string& json, const std::string& where);
// The response's protobuf bytes → JSON.
std::string response_json(const CallTarget& call, const std::string& bytes);

// How every message to a client prints a proto message: the proto's field names, every field
// (zeros and false too), 64-bit integers as strings (proto3's JSON mapping).
std::string event_json(const server::Event& e);                    // one flowput.v1.Event
std::string events_message(const std::vector<const std::string*>& events);  // {"events":[...]}
std::string reply_message(const std::string& id_json, const std::string& response_json);  // {"id":..,"response":..}
std::string error_message(const std::string& id_json, const std::string& code, const std::string& message);  // {"id":..,"error":{code,message}}
// {"hello": {...}}: the protocol version, the calls, the limits.
std::string hello_message(size_t max_message_bytes, double max_frame_rate_hz);
// A binary frame message: 4 bytes little-endian header length, the header JSON, the payload.
std::string binary_message(const std::string& header_json, std::string_view payload);

// gRPC status code number → its name ("OK", "INVALID_ARGUMENT", ...).
std::string status_code_name(int code);

}  // namespace flowput::web
