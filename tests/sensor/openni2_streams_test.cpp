// Which streams the OpenNI2 source opens (sensor/openni2_streams.hpp), against fake devices that
// behave as the real families do: a PS1080 / Astra (colour and IR, not both at once), a Kinect
// v2 through libfreenect2 (all three), a depth camera without IR, one whose colour does not
// register. The option's parsing and its errors; the order of starting and every note and error
// a user would see. The OpenNI2 library itself is not used here.
#include "sensor/openni2_streams.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <stdexcept>
#include <vector>

#include "core/error.hpp"
#include "sensor/make_source.hpp"

namespace flowput::sensor {
namespace {

std::string parse_error(const std::string& text) {
  try {
    parse_oni_spec(text);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(OniSpec, DeviceAndStreams) {
  struct Case {
    std::string text, device;
    OniWant colour, ir;
  };
  const std::vector<Case> cases = {
      {"any", "any", OniWant::if_offered, OniWant::if_offered},
      {"", "", OniWant::if_offered, OniWant::if_offered},
      {"any?", "any", OniWant::if_offered, OniWant::if_offered},
      {"any?streams=depth,ir", "any", OniWant::no, OniWant::required},
      {"1d27/0601@2/3?streams=depth", "1d27/0601@2/3", OniWant::no, OniWant::no},
      {"/data/desk.oni?streams=ir,colour,depth", "/data/desk.oni", OniWant::required, OniWant::required},
      {"any?streams=color", "any", OniWant::required, OniWant::no},
  };
  for (const Case& c : cases) {
    const OniSpec s = parse_oni_spec(c.text);
    EXPECT_EQ(s.device, c.device) << c.text;
    EXPECT_EQ(s.streams.colour, c.colour) << c.text;
    EXPECT_EQ(s.streams.ir, c.ir) << c.text;
  }
  EXPECT_EQ(to_option(parse_oni_spec("any?streams=ir").streams), "streams=depth,ir");
  EXPECT_EQ(to_option(parse_oni_spec("any").streams), "");
}

TEST(OniSpec, UnknownOptionsAndStreamsAreNamed) {
  EXPECT_NE(parse_error("any?fps=30").find("unknown option 'fps=30'"), std::string::npos) << parse_error("any?fps=30");
  EXPECT_NE(parse_error("any?streams=depth&fps=30").find("unknown option 'fps=30'"), std::string::npos);
  EXPECT_NE(parse_error("any?ir").find("unknown option 'ir'"), std::string::npos);
  EXPECT_NE(parse_error("any?streams=depth,thermal").find("unknown stream 'thermal'"), std::string::npos);
  EXPECT_NE(parse_error("any?streams=").find("streams= needs a list"), std::string::npos);
}

TEST(OniSpec, TheSourceNamesTheBadOption) {
  // make_source reaches the OpenNI2 source, which refuses the option before it opens a device;
  // a build without OpenNI2 refuses the kind.
  try {
    make_source("openni2:any?streams=depth,sonar");
    ADD_FAILURE() << "a bad option was accepted";
  } catch (const InputError& e) {
    const std::string want = have_openni2() ? "openni2:any?streams=depth,sonar: unknown stream 'sonar'" : "no OpenNI2";
    EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
  }
}

// A device family's behaviour: which sensors it has, and whether IR starts while colour runs.
class FakeDevice final : public OniOptionalStreams {
 public:
  bool colour_sensor = true, ir_sensor = true;
  bool ir_with_colour = true;     // false: the PS1080 / Astra refusal
  std::string colour_refusal;     // non-empty: colour does not start (e.g. no registration)
  std::vector<OniStream> started;  // in the order they started
  std::vector<OniStream> asked;    // every start() call

  bool has(OniStream s) const override { return s == OniStream::colour ? colour_sensor : ir_sensor; }
  std::string start(OniStream s) override {
    asked.push_back(s);
    if (s == OniStream::colour && !colour_refusal.empty()) return colour_refusal;
    if (s == OniStream::ir && !ir_with_colour && running(OniStream::colour)) return "Failed to set property: IR while image streams";
    started.push_back(s);
    return "";
  }
  bool running(OniStream s) const { return std::find(started.begin(), started.end(), s) != started.end(); }
};

FakeDevice ps1080() {
  FakeDevice d;
  d.ir_with_colour = false;
  return d;
}

TEST(OpenOptionalStreams, ByDefaultAllThatTheDeviceGivesTogether) {
  FakeDevice kinect2;  // libfreenect2: depth, colour and IR at once
  const OniStreamsOpened all = open_optional_streams(kinect2, {});
  EXPECT_TRUE(all.colour);
  EXPECT_TRUE(all.ir);
  EXPECT_EQ(all.colour_note + all.ir_note + all.error, "");
  EXPECT_EQ(kinect2.started, (std::vector<OniStream>{OniStream::colour, OniStream::ir})) << "colour first";
}

TEST(OpenOptionalStreams, ColourAndIrRefusedTogetherKeepsColourAndSaysHowToGetIr) {
  FakeDevice d = ps1080();
  const OniStreamsOpened o = open_optional_streams(d, {});
  EXPECT_TRUE(o.colour);
  EXPECT_FALSE(o.ir);
  EXPECT_TRUE(o.error.empty()) << "the default falls back, it does not fail: " << o.error;
  EXPECT_TRUE(o.colour_note.empty());
  EXPECT_NE(o.ir_note.find("does not stream IR while colour streams"), std::string::npos) << o.ir_note;
  EXPECT_NE(o.ir_note.find("IR while image streams"), std::string::npos) << "the device's own message: " << o.ir_note;
  EXPECT_NE(o.ir_note.find("?streams=depth,ir"), std::string::npos) << o.ir_note;
  EXPECT_EQ(d.asked, (std::vector<OniStream>{OniStream::colour, OniStream::ir}));
}

TEST(OpenOptionalStreams, DepthAndIrWhenAskedForOnARefusingDevice) {
  FakeDevice d = ps1080();
  const OniStreamsOpened o = open_optional_streams(d, parse_oni_spec("any?streams=depth,ir").streams);
  EXPECT_FALSE(o.colour);
  EXPECT_TRUE(o.ir);
  EXPECT_EQ(o.colour_note + o.ir_note + o.error, "");
  EXPECT_EQ(d.asked, (std::vector<OniStream>{OniStream::ir})) << "colour, not asked for, is never started";
}

TEST(OpenOptionalStreams, AllThreeAskedOfARefusingDeviceFailsNamingBothChoices) {
  FakeDevice d = ps1080();
  const OniStreamsOpened o = open_optional_streams(d, parse_oni_spec("any?streams=depth,color,ir").streams);
  EXPECT_NE(o.error.find("does not stream IR while colour streams"), std::string::npos) << o.error;
  EXPECT_NE(o.error.find("streams=depth,color or streams=depth,ir"), std::string::npos) << o.error;
  // The same request of a device that streams all three is met.
  FakeDevice kinect2;
  const OniStreamsOpened ok = open_optional_streams(kinect2, parse_oni_spec("any?streams=depth,color,ir").streams);
  EXPECT_TRUE(ok.colour && ok.ir && ok.error.empty()) << ok.error;
}

TEST(OpenOptionalStreams, NoColourFallsBackToIrAndNoIrIsNotCalledARefusal) {
  FakeDevice unregistered;  // colour that the device cannot register to depth
  unregistered.colour_refusal = "the device cannot register depth to colour (IMAGE_REGISTRATION_DEPTH_TO_COLOR)";
  const OniStreamsOpened a = open_optional_streams(unregistered, {});
  EXPECT_FALSE(a.colour);
  EXPECT_TRUE(a.ir) << "IR instead";
  EXPECT_EQ(a.colour_note, unregistered.colour_refusal);
  EXPECT_TRUE(a.ir_note.empty() && a.error.empty());

  FakeDevice no_ir;
  no_ir.ir_sensor = false;
  const OniStreamsOpened b = open_optional_streams(no_ir, {});
  EXPECT_TRUE(b.colour);
  EXPECT_FALSE(b.ir);
  EXPECT_EQ(b.ir_note, "the device has no IR camera") << "not the colour-and-IR refusal";
  EXPECT_EQ(no_ir.asked, (std::vector<OniStream>{OniStream::colour})) << "a sensor the device lacks is not started";
  const OniStreamsOpened c = open_optional_streams(no_ir, parse_oni_spec("any?streams=depth,ir").streams);
  EXPECT_EQ(c.error, "IR was asked for (streams=depth,ir) but does not start: the device has no IR camera");

  FakeDevice depth_only;
  depth_only.colour_sensor = depth_only.ir_sensor = false;
  const OniStreamsOpened d = open_optional_streams(depth_only, {});
  EXPECT_FALSE(d.colour || d.ir);
  EXPECT_EQ(d.colour_note, "the device has no colour camera");
  EXPECT_EQ(d.ir_note, "the device has no IR camera");
  EXPECT_TRUE(d.error.empty()) << "depth alone is a working source";
  const OniStreamsOpened e = open_optional_streams(depth_only, parse_oni_spec("any?streams=depth,color").streams);
  EXPECT_EQ(e.error, "colour was asked for (streams=depth,color) but does not start: the device has no colour camera");
  FakeDevice all;
  const OniStreamsOpened f = open_optional_streams(all, parse_oni_spec("any?streams=depth").streams);
  EXPECT_FALSE(f.colour || f.ir);
  EXPECT_TRUE(all.asked.empty()) << "streams=depth starts nothing more";
}

}  // namespace
}  // namespace flowput::sensor
