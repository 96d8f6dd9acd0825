#include "sensor/ir_saturation.hpp"

#include <algorithm>
#include <cstddef>

namespace flowput::sensor {

float ir_saturation(const IrImage& ir, const IrSaturationConfig& cfg) {
  if (ir.empty()) return 0;
  const std::uint16_t top = *std::max_element(ir.data.begin(), ir.data.end());
  if (top == 0) return 0;
  const auto at_top = static_cast<std::size_t>(std::count(ir.data.begin(), ir.data.end(), top));
  const float share = static_cast<float>(at_top) / static_cast<float>(ir.data.size());
  return share >= cfg.min_pile ? share : 0.0f;
}

}  // namespace flowput::sensor
