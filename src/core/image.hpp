#pragma once
// Images: a plain row-major buffer with its size. Depth is float metres (0 = no measurement),
// colour is 8-bit RGB, IR and label images are 16-bit. Thread safety: a value type; concurrent
// reads are safe, writes need the caller's own synchronisation.
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace flowput {

struct Rgb8 {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb8&, const Rgb8&) = default;
};

template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  std::vector<T> data;  // row-major, width * height

  Image() = default;
  Image(int w, int h, T fill = T{}) : width(w), height(h), data(static_cast<size_t>(w) * h, fill) {}
  Image(const Image&) = default;
  Image& operator=(const Image&) = default;
  // A moved-from image is empty (0 × 0), not a size without pixels: contains() and at() on it
  // must not claim pixels that are gone.
  Image(Image&& o) noexcept : width(o.width), height(o.height), data(std::move(o.data)) { o.clear_size(); }
  Image& operator=(Image&& o) noexcept {
    if (this != &o) {
      width = o.width;
      height = o.height;
      data = std::move(o.data);
      o.clear_size();
    }
    return *this;
  }
  ~Image() = default;

  bool empty() const { return data.empty(); }
  size_t size() const { return data.size(); }
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  T& at(int x, int y) {
    assert(contains(x, y));
    return data[static_cast<size_t>(y) * width + x];
  }
  const T& at(int x, int y) const {
    assert(contains(x, y));
    return data[static_cast<size_t>(y) * width + x];
  }
  friend bool operator==(const Image&, const Image&) = default;

 private:
  void clear_size() {
    width = 0;
    height = 0;
    data.clear();
  }
};

using DepthImage = Image<float>;          // metres along the optical axis (z), 0 = invalid
using ColorImage = Image<Rgb8>;           // sRGB
using IrImage = Image<std::uint16_t>;     // active IR amplitude, arbitrary linear units
using LabelImage = Image<std::uint16_t>;  // instance ids, 0 = none

}  // namespace flowput
