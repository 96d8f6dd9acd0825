#pragma once
// Which of a device's streams the OpenNI2 source (openni2_source.hpp) delivers besides depth:
// the request written after the URI, and the order and fallbacks of starting colour and IR.
// Kept apart from OpenNI2 so that it is tested against a fake device.
//
//   openni2:URI                       depth, colour where offered, IR where offered alongside;
//   openni2:URI?streams=depth,ir      exactly these (any of depth, color|colour, ir; depth is
//                                     always streamed): each listed stream must start or the
//                                     source fails naming it, unlisted ones are not opened.
//
// Starting: colour first, then IR. A device that has an IR sensor but refuses to start it while
// colour streams (the PS1080 of the Xtion and Carmine, the Orbbec Astra: one image pipe for
// colour and IR) is the combination refused. Without streams= that
// leaves colour and depth, and the note names the refusal and `?streams=depth,ir`; with
// streams=depth,color,ir it fails the source with both choices named. Nothing is dropped without
// a note.
//
// Thread safety: pure functions; the device is the caller's.
#include <string>

namespace flowput::sensor {

enum class OniStream { colour, ir };
const char* to_string(OniStream s);  // "colour", "IR"

enum class OniWant { no, if_offered, required };

struct OniStreamRequest {
  OniWant colour = OniWant::if_offered;
  OniWant ir = OniWant::if_offered;
};

// A device URI (or .oni file) and the streams asked of it.
struct OniSpec {
  std::string device;  // "" or "any": the first device
  OniStreamRequest streams;
};

// "URI[?streams=LIST]" → OniSpec. Everything after the last '?' is options, `key=value` joined
// by '&'; streams= is the only key. Throws std::invalid_argument naming an unknown key or stream
// (the caller names the source).
OniSpec parse_oni_spec(const std::string& text);
// "streams=depth,color,ir" (the request as the option would say it; "" for the default).
std::string to_option(const OniStreamRequest& r);

// What starting the optional streams needs of a device: OpenNI2's (openni2_source.cpp) or a fake.
class OniOptionalStreams {
 public:
  virtual ~OniOptionalStreams() = default;
  // Whether the device has the sensor at all.
  virtual bool has(OniStream s) const = 0;
  // Create and start the stream in the depth's size: "" when it runs, else why not. A stream
  // that did not start is left closed.
  virtual std::string start(OniStream s) = 0;
};

struct OniStreamsOpened {
  bool colour = false, ir = false;  // running
  std::string colour_note;          // why colour is not delivered ("" when it is, or was not asked)
  std::string ir_note;              // why IR is not delivered ("" when it is, or was not asked)
  std::string error;                // a required stream did not start: the source fails with this
};

// Start colour then IR as `request` asks (see the header comment).
OniStreamsOpened open_optional_streams(OniOptionalStreams& device, const OniStreamRequest& request);

}  // namespace flowput::sensor
