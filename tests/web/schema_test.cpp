// web/schema/flowput-ws.schema.json (the documented JSON of the socket) against the proto: every
// field of flowput.v1.Event and of the messages in it is in the schema with its JSON type, the
// schema has no field the proto lacks, and what the server prints for events of every kind
// (json_api.cpp, protobuf's MessageToJsonString) uses only what the schema lists.
#include <gtest/gtest.h>

#include <google/protobuf/descriptor.h>

#include <nlohmann/json.hpp>

#include <fstream>
#include <set>

#include "flowput/v1/events.pb.h"
#include "flowput/v1/surface.pb.h"
#include "web/json_api.hpp"

namespace pb = google::protobuf;
using nlohmann::json;
using namespace flowput;

namespace {

json load_schema() {
  std::ifstream in(std::string(FLOWPUT_SOURCE_DIR) + "/web/schema/flowput-ws.schema.json");
  return json::parse(in);
}

// What proto3's JSON mapping makes of a field: the schema entry it must match (a repeated
// field: an array whose items match).
void expect_field_matches(const pb::FieldDescriptor* f, const json& field_entry, std::set<const pb::Descriptor*>& todo, const std::string& where) {
  if (f->is_map()) {
    FAIL() << where << ": map fields are not in the checked trees (update this test)";
  }
  if (f->is_repeated()) {
    EXPECT_EQ(field_entry.value("type", ""), "array") << where << ": a repeated field is an array";
  }
  const json& entry = f->is_repeated() ? field_entry.value("items", json::object()) : field_entry;
  switch (f->cpp_type()) {
    case pb::FieldDescriptor::CPPTYPE_DOUBLE:
    case pb::FieldDescriptor::CPPTYPE_FLOAT: EXPECT_EQ(entry.value("type", ""), "number") << where; break;
    case pb::FieldDescriptor::CPPTYPE_INT32:
    case pb::FieldDescriptor::CPPTYPE_UINT32: EXPECT_EQ(entry.value("type", ""), "integer") << where; break;
    case pb::FieldDescriptor::CPPTYPE_INT64:
    case pb::FieldDescriptor::CPPTYPE_UINT64: EXPECT_EQ(entry.value("type", ""), "string") << where << ": 64-bit integers are strings in proto3 JSON"; break;
    case pb::FieldDescriptor::CPPTYPE_BOOL: EXPECT_EQ(entry.value("type", ""), "boolean") << where; break;
    case pb::FieldDescriptor::CPPTYPE_STRING: EXPECT_EQ(entry.value("type", ""), "string") << where; break;
    case pb::FieldDescriptor::CPPTYPE_ENUM: {
      EXPECT_EQ(entry.value("type", ""), "string") << where;
      std::vector<std::string> names;
      for (int i = 0; i < f->enum_type()->value_count(); ++i) names.push_back(f->enum_type()->value(i)->name());
      EXPECT_EQ(entry.value("enum", json::array()).get<std::vector<std::string>>(), names) << where;
      break;
    }
    case pb::FieldDescriptor::CPPTYPE_MESSAGE:
      EXPECT_EQ(entry.value("$ref", ""), "#/$defs/" + f->message_type()->name()) << where;
      todo.insert(f->message_type());
      break;
  }
}

// Every key of `value` (printed as the message `type`) is a property of the schema's definition,
// recursively.
void expect_keys_in_schema(const json& value, const std::string& type, const json& defs, const std::string& where) {
  ASSERT_TRUE(defs.contains(type)) << where;
  const json& props = defs[type]["properties"];
  for (const auto& [key, v] : value.items()) {
    ASSERT_TRUE(props.contains(key)) << where << "." << key << " is printed but not in the schema's " << type;
    if (v.is_object()) {
      const std::string ref = props[key].value("$ref", "");
      ASSERT_FALSE(ref.empty()) << where << "." << key;
      expect_keys_in_schema(v, ref.substr(ref.rfind('/') + 1), defs, where + "." + key);
    }
  }
  if (defs[type].contains("required")) {
    for (const auto& r : defs[type]["required"]) EXPECT_TRUE(value.contains(r.get<std::string>())) << where << ": required " << r << " not printed";
  }
}

// Every message reachable from `root` is in the schema's $defs with every field and its JSON type,
// and nothing more; returns the messages checked.
size_t expect_tree_in_schema(const pb::Descriptor* root, const json& defs) {
  std::set<const pb::Descriptor*> todo{root}, done;
  while (!todo.empty()) {
    const pb::Descriptor* d = *todo.begin();
    todo.erase(todo.begin());
    if (!done.insert(d).second) continue;
    EXPECT_TRUE(defs.contains(d->name())) << d->full_name() << " is not in the schema's $defs";
    if (!defs.contains(d->name())) continue;
    const json& props = defs[d->name()]["properties"];
    std::set<std::string> proto_names;
    for (int i = 0; i < d->field_count(); ++i) {
      const pb::FieldDescriptor* f = d->field(i);
      proto_names.insert(f->name());
      EXPECT_TRUE(props.contains(f->name())) << d->name() << "." << f->name() << " is in the proto but not in the schema";
      if (props.contains(f->name())) expect_field_matches(f, props[f->name()], todo, d->name() + "." + f->name());
    }
    for (const auto& [key, v] : props.items()) EXPECT_TRUE(proto_names.count(key)) << d->name() << "." << key << " is in the schema but not in the proto";
  }
  return done.size();
}

}  // namespace

TEST(WebSchema, EveryProtoFieldOfAnEventIsInTheSchemaWithItsJsonType) {
  const json defs = load_schema()["$defs"];
  EXPECT_GE(expect_tree_in_schema(flowput::v1::Event::descriptor(), defs), 10u);  // Event, its five kinds' messages, ObjectState, Pose, Vec3, Vec2, Quaternion
}

TEST(WebSchema, EveryProtoFieldOfTheTableResponseIsInTheSchemaWithItsJsonType) {
  const json defs = load_schema()["$defs"];
  EXPECT_GE(expect_tree_in_schema(flowput::v1::GetTableResponse::descriptor(), defs), 5u);  // it, TableModelHealth, MaxSpaceContour, Vec2, Vec3
}

TEST(WebSchema, WhatTheServerPrintsForEveryKindOfEventIsInTheSchema) {
  const json defs = load_schema()["$defs"];
  using K = server::EventKind;
  for (const K kind : {K::object_recognised, K::object_moved, K::object_lost, K::touch, K::element_layout}) {
    server::Event e;
    e.sequence = 1234567890123ull;
    e.frame = 42;
    e.kind = kind;
    e.object.object_id = 3;
    e.object.model_name = "car";
    e.reason = "lost";
    e.touch.element_id = "photo";
    e.touch.element_pixel = Eigen::Vector2f(3, 4);
    e.touch.has_finger = true;
    e.touch.object_id = 3;
    e.layout.element_id = "photo";
    const json j = json::parse(web::event_json(e));
    expect_keys_in_schema(j, "Event", defs, std::string("Event(") + server::to_string(kind) + ")");
    EXPECT_EQ(j["sequence"], "1234567890123");  // 64-bit as a string, exactly
    int kinds = 0;
    for (const char* k : {"object_recognised", "object_moved", "object_lost", "touch", "element_layout"}) kinds += j.contains(k);
    EXPECT_EQ(kinds, 1);
  }
}
