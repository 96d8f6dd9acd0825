#pragma once
// The checks touch's check_config functions apply to each field of a config (touch_contacts.cpp,
// touch_tracker.cpp): InputError naming `where: key`, the unit and the value.
#include <cmath>
#include <string>

#include "core/error.hpp"

namespace flowput::touch::config_check {

inline void positive(float v, const std::string& where, const char* key, const char* unit) {
  if (!(v > 0) || !std::isfinite(v))
    throw InputError(where + ": " + key, std::string("must be a positive number of ") + unit + ", got " + std::to_string(v));
}

inline void non_negative(float v, const std::string& where, const char* key, const char* unit) {
  if (!(v >= 0) || !std::isfinite(v))
    throw InputError(where + ": " + key, std::string("must be zero or a positive number of ") + unit + ", got " + std::to_string(v));
}

}  // namespace flowput::touch::config_check
