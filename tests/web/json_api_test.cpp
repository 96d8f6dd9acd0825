// The socket's client messages (json_api.hpp): what is accepted, what is refused and how.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "flowput/v1/elements.pb.h"
#include "web/json_api.hpp"

using namespace flowput::web;
using nlohmann::json;

namespace {
std::string refusal(const std::string& text, std::string* code = nullptr) {
  try {
    parse_client_message(text);
  } catch (const MessageError& e) {
    if (code) *code = e.code;
    return e.what();
  }
  return "(accepted)";
}
}  // namespace

TEST(WebJson, ClientMessagesParse) {
  ClientMessage m = parse_client_message(R"({"id": 7, "call": "Elements/GetLayout", "request": {}})");
  EXPECT_EQ(m.kind, ClientMessage::Kind::call);
  EXPECT_EQ(m.id_json, "7");
  EXPECT_EQ(m.method, "Elements/GetLayout");
  m = parse_client_message(R"({"id": "a", "subscribe": {"touches": true, "initial_state": true}})");
  EXPECT_EQ(m.kind, ClientMessage::Kind::subscribe);
  EXPECT_EQ(m.id_json, "\"a\"");
  EXPECT_TRUE(m.touches && m.initial_state && !m.objects && !m.layout);
  m = parse_client_message(R"({"frames": {"depth": true, "rate_hz": 4}})");
  EXPECT_EQ(m.kind, ClientMessage::Kind::frames);
  EXPECT_TRUE(m.depth && !m.color);
  EXPECT_EQ(m.rate_hz, 4);
  EXPECT_EQ(parse_client_message(R"({"unsubscribe": {}})").kind, ClientMessage::Kind::unsubscribe);
  m = parse_client_message(R"({"frames": {"ir": true}})");
  EXPECT_TRUE(m.ir && !m.depth && !m.color);
  EXPECT_GT(m.rate_hz, 0);  // as often as the server sends them
  m = parse_client_message(R"({"id": 3, "record": {"name": "clip_1", "max_seconds": 20}})");
  EXPECT_EQ(m.kind, ClientMessage::Kind::record);
  EXPECT_EQ(m.record_name, "clip_1");
  EXPECT_EQ(m.record_max_seconds, 20);
  EXPECT_FALSE(m.record_stop);
  m = parse_client_message(R"({"record": {"stop": true}})");
  EXPECT_TRUE(m.record_stop && m.record_name.empty());
  m = parse_client_message(R"({"record": {}})");
  EXPECT_TRUE(!m.record_stop && m.record_name.empty());
}

TEST(WebJson, BadRecordMessagesAreRefusedNamingWhat) {
  EXPECT_NE(refusal(R"({"record": 1})").find("record must be an object"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"file": "x"}})").find("record.file: unknown field"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"name": 5}})").find("record.name must be a string"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"name": ""}})").find("record.name must not be empty"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"name": "a", "max_seconds": 0}})").find("max_seconds must be a number > 0"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"name": "a", "stop": true}})").find("not both"), std::string::npos);
  EXPECT_NE(refusal(R"({"record": {"max_seconds": 3}})").find("max_seconds goes with name"), std::string::npos);
  EXPECT_NE(refusal(R"({"frames": {"infrared": true}})").find("frames.infrared: unknown field (depth, color, ir, rate_hz)"), std::string::npos);
}

TEST(WebJson, BadClientMessagesAreRefusedNamingWhat) {
  std::string code;
  EXPECT_NE(refusal("{\"call\": ", &code).find("malformed JSON"), std::string::npos);
  EXPECT_EQ(code, "INVALID_ARGUMENT");
  EXPECT_NE(refusal("[1, 2]").find("not array"), std::string::npos);
  EXPECT_NE(refusal(R"({"id": 1})").find("give one of call"), std::string::npos);
  EXPECT_NE(refusal(R"({"id": 1, "call": "A/B", "subscribe": {}})").find("not both"), std::string::npos);
  EXPECT_NE(refusal(R"({"id": [1], "call": "A/B"})").find("id must be"), std::string::npos);
  EXPECT_NE(refusal(R"({"call": 5})").find("Service/Method"), std::string::npos);
  EXPECT_NE(refusal(R"({"subscribe": {}})").find("subscribe to something"), std::string::npos);
  EXPECT_NE(refusal(R"({"subscribe": {"touches": "yes"}})").find("subscribe.touches must be true or false"), std::string::npos);
  EXPECT_NE(refusal(R"({"subscribe": {"everything": true}})").find("subscribe.everything: unknown field"), std::string::npos);
  EXPECT_NE(refusal(R"({"frames": {"rate_hz": -1}})").find("rate_hz"), std::string::npos);
  EXPECT_NE(refusal(R"({"subscribe": {"touches": true}, "request": {}})").find("request goes with call"), std::string::npos);
  // The id is kept for the reply even when the message is refused.
  try {
    parse_client_message(R"({"id": 9, "frames": 3})");
    FAIL();
  } catch (const MessageError& e) {
    EXPECT_EQ(e.id_json, "9");
  }
}

TEST(WebJson, CallsAreTheProtosUnaryRpcsWithTheirRequestTypes) {
  const std::vector<std::string> calls = json_calls();
  for (const char* c : {"Models/RegisterModel", "Elements/PutElement", "ObjectContent/SetObjectTexture", "Surface/GetMap", "Status/GetStatus", "Simulation/SetHandPose"})
    EXPECT_NE(std::find(calls.begin(), calls.end(), c), calls.end()) << c;
  EXPECT_EQ(std::find(calls.begin(), calls.end(), "Events/Subscribe"), calls.end());  // a stream: the socket's subscribe
  const CallTarget t = find_call("Elements/PutElement");
  EXPECT_EQ(t.path, "/flowput.v1.Elements/PutElement");
  // JSON → protobuf bytes is the proto's own mapping: a round trip through the generated message.
  const std::string bytes = request_bytes(t, R"({"element": {"element_id": "e1", "size": {"x": 0.1, "y": 0.05}, "content": {"encoding": "PNG", "data": "AAEC"}}})", "test");
  flowput::v1::PutElementRequest req;
  ASSERT_TRUE(req.ParseFromString(bytes));
  EXPECT_EQ(req.element().element_id(), "e1");
  EXPECT_DOUBLE_EQ(req.element().size().y(), 0.05);
  EXPECT_EQ(req.element().content().data(), std::string("\x00\x01\x02", 3));  // base64 "AAEC"
  try {
    request_bytes(t, R"({"element": {"element_idd": "e1"}})", "call Elements/PutElement: request");
    FAIL();
  } catch (const MessageError& e) {
    EXPECT_EQ(e.code, "INVALID_ARGUMENT");
    EXPECT_NE(std::string(e.what()).find("element_idd"), std::string::npos) << e.what();
  }
  try {
    find_call("Nope/Nope");
    FAIL();
  } catch (const MessageError& e) {
    EXPECT_EQ(e.code, "UNIMPLEMENTED");
  }
}
