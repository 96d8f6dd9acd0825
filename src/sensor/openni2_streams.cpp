#include "sensor/openni2_streams.hpp"

#include <stdexcept>

namespace flowput::sensor {

namespace {

OniStreamRequest parse_streams(const std::string& list) {
  OniStreamRequest r{OniWant::no, OniWant::no};
  if (list.empty()) throw std::invalid_argument("streams= needs a list, e.g. streams=depth,ir");
  size_t start = 0;
  while (true) {
    const size_t comma = list.find(',', start);
    const std::string name = list.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    if (name == "color" || name == "colour") r.colour = OniWant::required;
    else if (name == "ir") r.ir = OniWant::required;
    else if (name != "depth")
      throw std::invalid_argument("unknown stream '" + name + "' in streams= (depth, color, ir)");
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return r;
}

}  // namespace

const char* to_string(OniStream s) { return s == OniStream::colour ? "colour" : "IR"; }

OniSpec parse_oni_spec(const std::string& text) {
  OniSpec spec;
  const size_t q = text.rfind('?');
  spec.device = text.substr(0, q);
  if (q == std::string::npos) return spec;
  const std::string options = text.substr(q + 1);
  size_t start = 0;
  while (start < options.size()) {
    const size_t amp = options.find('&', start);
    const std::string item = options.substr(start, amp == std::string::npos ? std::string::npos : amp - start);
    const size_t eq = item.find('=');
    const std::string key = item.substr(0, eq);
    if (key != "streams" || eq == std::string::npos)
      throw std::invalid_argument("unknown option '" + item + "' (the option is streams=depth,color,ir)");
    spec.streams = parse_streams(item.substr(eq + 1));
    if (amp == std::string::npos) break;
    start = amp + 1;
  }
  return spec;
}

std::string to_option(const OniStreamRequest& r) {
  if (r.colour == OniWant::if_offered && r.ir == OniWant::if_offered) return "";
  std::string s = "streams=depth";
  if (r.colour != OniWant::no) s += ",color";
  if (r.ir != OniWant::no) s += ",ir";
  return s;
}

OniStreamsOpened open_optional_streams(OniOptionalStreams& device, const OniStreamRequest& request) {
  OniStreamsOpened out;
  if (request.colour != OniWant::no) {
    const std::string why = device.has(OniStream::colour) ? device.start(OniStream::colour) : "the device has no colour camera";
    out.colour = why.empty();
    if (!out.colour && request.colour == OniWant::required) {
      out.error = "colour was asked for (" + to_option(request) + ") but does not start: " + why;
      return out;
    }
    out.colour_note = why;
  }
  if (request.ir == OniWant::no) return out;
  const bool has_ir = device.has(OniStream::ir);
  const std::string why = has_ir ? device.start(OniStream::ir) : "the device has no IR camera";
  out.ir = why.empty();
  if (out.ir) return out;
  const bool refused_with_colour = has_ir && out.colour;
  if (request.ir == OniWant::required) {
    out.error = refused_with_colour ? "the device does not stream IR while colour streams (" + why +
                                 "): ask for one of them, streams=depth,color or streams=depth,ir"
                           : "IR was asked for (" + to_option(request) + ") but does not start: " + why;
    return out;
  }
  out.ir_note = refused_with_colour ? "the device does not stream IR while colour streams (" + why + "); ?streams=depth,ir delivers IR instead of colour"
                           : why;
  return out;
}

}  // namespace flowput::sensor
