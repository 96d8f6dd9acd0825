#pragma once
// The TUIO output's settings (tuio_output.hpp) and `--tuio HOST:PORT[,x0,y0,x1,y1]`: the target
// and, optionally, the table area (metres, table frame) that TUIO's 0..1 covers. Compiled with
// or without liblo (the config file and the command line are read either way).
#include <string>

namespace flowput::server {

struct TuioConfig {
  std::string target = "127.0.0.1:3333";  // host:port of the TUIO client (UDP); 3333 is TUIO's usual port
  // The table area mapped onto TUIO's 0..1 (metres, table frame): the table map's default extent.
  float x_min = -0.8f, x_max = 0.8f, y_min = -0.5f, y_max = 0.5f;
  double keepalive_s = 1.0;               // seconds between keep-alive bundles when nothing changes
  std::string source = "flowput";         // the TUIO 1.1 source message's name
};

// "HOST:PORT" or "HOST:PORT,x0,y0,x1,y1" (the area's corners, metres: x0 < x1, y0 < y1, each
// within ±10 m) onto `base` (its other fields are kept; without an area, base's area stays).
// Throws InputError("--tuio SPEC", why) for a malformed spec or an empty area; the host:port
// itself is checked by TuioOutput (it needs liblo).
TuioConfig parse_tuio_spec(const std::string& spec, TuioConfig base = {});

// Throws InputError(where, why) unless x_min < x_max, y_min < y_max, all finite within ±10 m.
void check_tuio_area(const TuioConfig& c, const std::string& where);

}  // namespace flowput::server
