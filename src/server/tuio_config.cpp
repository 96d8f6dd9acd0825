#include "server/tuio_config.hpp"

#include <cmath>
#include <cstdlib>
#include <vector>

#include "core/error.hpp"

namespace flowput::server {

void check_tuio_area(const TuioConfig& c, const std::string& where) {
  for (const float v : {c.x_min, c.y_min, c.x_max, c.y_max})
    if (!std::isfinite(v) || std::abs(v) > 10) throw InputError(where, "the TUIO area's corners must be finite, within ±10 m");
  if (!(c.x_max > c.x_min) || !(c.y_max > c.y_min))
    throw InputError(where, "the TUIO area is empty (it needs x0 < x1 and y0 < y1)");
}

TuioConfig parse_tuio_spec(const std::string& spec, TuioConfig base) {
  const std::string where = "--tuio " + spec;
  std::vector<std::string> parts;
  size_t start = 0;
  while (true) {
    const size_t comma = spec.find(',', start);
    parts.push_back(spec.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (parts.size() != 1 && parts.size() != 5)
    throw InputError(where, "expected HOST:PORT or HOST:PORT,x0,y0,x1,y1 (the table area in metres), got " + std::to_string(parts.size()) +
                                " comma-separated parts");
  if (parts[0].empty()) throw InputError(where, "the HOST:PORT is missing");
  base.target = parts[0];
  if (parts.size() == 5) {
    float v[4];
    for (int k = 0; k < 4; ++k) {
      const std::string& s = parts[static_cast<size_t>(k) + 1];
      char* end = nullptr;
      v[k] = s.empty() ? NAN : std::strtof(s.c_str(), &end);
      if (s.empty() || end != s.c_str() + s.size()) throw InputError(where, "area value '" + s + "' is not a number (metres)");
    }
    base.x_min = v[0], base.y_min = v[1], base.x_max = v[2], base.y_max = v[3];
  }
  check_tuio_area(base, where);
  return base;
}

}  // namespace flowput::server
