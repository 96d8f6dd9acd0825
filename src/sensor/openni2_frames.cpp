#include "sensor/openni2_frames.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace flowput::sensor {

namespace {

int bytes_per_pixel(OniPixelFormat f) {
  switch (f) {
    case OniPixelFormat::gray8: return 1;
    case OniPixelFormat::depth_1_mm:
    case OniPixelFormat::depth_100_um:
    case OniPixelFormat::yuv422:
    case OniPixelFormat::yuyv:
    case OniPixelFormat::gray16: return 2;
    case OniPixelFormat::rgb888: return 3;
  }
  return 0;
}

const char* kind_name(OniFrameKind k) {
  switch (k) {
    case OniFrameKind::depth: return "a depth";
    case OniFrameKind::colour: return "a colour";
    case OniFrameKind::ir: return "an IR";
  }
  return "?";
}

std::string describe(const OniFrameView& f) {
  return std::string("OpenNI2 ") + to_string(f.format) + " frame of " + std::to_string(f.width) + "x" + std::to_string(f.height);
}

void check(const OniFrameView& f, OniFrameKind kind) {
  const std::string what = describe(f);
  if (kind_of(f.format) != kind) throw std::invalid_argument(what + ": not " + kind_name(kind) + " format");
  if (f.width <= 0 || f.height <= 0 || !f.data) throw std::invalid_argument(what + ": empty");
  if ((f.format == OniPixelFormat::yuv422 || f.format == OniPixelFormat::yuyv) && f.width % 2 != 0)
    throw std::invalid_argument(what + ": a YUV 4:2:2 row needs an even width");
  if (f.stride_bytes < f.width * bytes_per_pixel(f.format))
    throw std::invalid_argument(what + ": stride " + std::to_string(f.stride_bytes) + " bytes is shorter than a row (" +
                                std::to_string(f.width * bytes_per_pixel(f.format)) + ")");
}

// BT.601 limited range (Y 16-235, U V 16-240) to sRGB, in integers (the ITU's coefficients × 256).
Rgb8 yuv_to_rgb(int y, int u, int v) {
  const int c = y - 16, d = u - 128, e = v - 128;
  auto clamp = [](int x) { return static_cast<std::uint8_t>(std::clamp((x + 128) >> 8, 0, 255)); };
  return Rgb8{clamp(298 * c + 409 * e), clamp(298 * c - 100 * d - 208 * e), clamp(298 * c + 516 * d)};
}

}  // namespace

const char* to_string(OniPixelFormat f) {
  switch (f) {
    case OniPixelFormat::depth_1_mm: return "DEPTH_1_MM";
    case OniPixelFormat::depth_100_um: return "DEPTH_100_UM";
    case OniPixelFormat::rgb888: return "RGB888";
    case OniPixelFormat::yuv422: return "YUV422";
    case OniPixelFormat::yuyv: return "YUYV";
    case OniPixelFormat::gray8: return "GRAY8";
    case OniPixelFormat::gray16: return "GRAY16";
  }
  return "?";
}

OniFrameKind kind_of(OniPixelFormat f) {
  switch (f) {
    case OniPixelFormat::depth_1_mm:
    case OniPixelFormat::depth_100_um: return OniFrameKind::depth;
    case OniPixelFormat::rgb888:
    case OniPixelFormat::yuv422:
    case OniPixelFormat::yuyv: return OniFrameKind::colour;
    case OniPixelFormat::gray8:
    case OniPixelFormat::gray16: return OniFrameKind::ir;
  }
  return OniFrameKind::depth;
}

std::optional<OniPixelFormat> oni_pixel_format(int v) {
  switch (v) {
    case 100: return OniPixelFormat::depth_1_mm;
    case 101: return OniPixelFormat::depth_100_um;
    case 200: return OniPixelFormat::rgb888;
    case 202: return OniPixelFormat::gray8;
    case 203: return OniPixelFormat::gray16;
    case 205: return OniPixelFormat::yuv422;
    case 210: return OniPixelFormat::yuyv;
    default: return std::nullopt;
  }
}

void convert_depth(const OniFrameView& f, DepthImage& out) {
  check(f, OniFrameKind::depth);
  const double scale = f.format == OniPixelFormat::depth_100_um ? 1e-4 : 1e-3;
  if (out.width != f.width || out.height != f.height) out = DepthImage(f.width, f.height);
  const auto* base = static_cast<const std::uint8_t*>(f.data);
  for (int y = 0; y < f.height; ++y) {
    const std::uint8_t* row = base + static_cast<size_t>(y) * static_cast<size_t>(f.stride_bytes);
    for (int x = 0; x < f.width; ++x) {
      std::uint16_t d = 0;
      std::memcpy(&d, row + 2 * x, 2);  // rows need not be 2-byte aligned
      out.at(x, y) = static_cast<float>(d * scale);
    }
  }
}

void convert_color(const OniFrameView& f, ColorImage& out) {
  check(f, OniFrameKind::colour);
  if (out.width != f.width || out.height != f.height) out = ColorImage(f.width, f.height);
  const auto* base = static_cast<const std::uint8_t*>(f.data);
  for (int y = 0; y < f.height; ++y) {
    const std::uint8_t* row = base + static_cast<size_t>(y) * static_cast<size_t>(f.stride_bytes);
    if (f.format == OniPixelFormat::rgb888) {
      for (int x = 0; x < f.width; ++x) out.at(x, y) = Rgb8{row[3 * x], row[3 * x + 1], row[3 * x + 2]};
      continue;
    }
    const bool uyvy = f.format == OniPixelFormat::yuv422;  // U Y0 V Y1; YUYV is Y0 U Y1 V
    for (int x = 0; x < f.width; x += 2) {
      const std::uint8_t* p = row + 2 * x;
      const int y0 = uyvy ? p[1] : p[0], y1 = uyvy ? p[3] : p[2], u = uyvy ? p[0] : p[1], v = uyvy ? p[2] : p[3];
      out.at(x, y) = yuv_to_rgb(y0, u, v);
      out.at(x + 1, y) = yuv_to_rgb(y1, u, v);
    }
  }
}

void convert_ir(const OniFrameView& f, IrImage& out) {
  check(f, OniFrameKind::ir);
  if (out.width != f.width || out.height != f.height) out = IrImage(f.width, f.height);
  const auto* base = static_cast<const std::uint8_t*>(f.data);
  for (int y = 0; y < f.height; ++y) {
    const std::uint8_t* row = base + static_cast<size_t>(y) * static_cast<size_t>(f.stride_bytes);
    if (f.format == OniPixelFormat::gray8) {
      for (int x = 0; x < f.width; ++x) out.at(x, y) = row[x];
      continue;
    }
    for (int x = 0; x < f.width; ++x) {
      std::uint16_t v = 0;
      std::memcpy(&v, row + 2 * x, 2);  // rows need not be 2-byte aligned
      out.at(x, y) = v;
    }
  }
}

template <class Image>
void NearestPairer<Image>::add(Image image, std::uint64_t timestamp_us) {
  frames_.push_back({std::move(image), timestamp_us});
  while (frames_.size() > std::max<size_t>(cfg_.keep, 1)) frames_.pop_front();
}

template <class Image>
const Image* NearestPairer<Image>::take(std::uint64_t t) {
  auto skew = [t](std::uint64_t c) { return c > t ? c - t : t - c; };
  auto best = frames_.end();
  for (auto it = frames_.begin(); it != frames_.end(); ++it)
    if (skew(it->t) <= cfg_.max_skew_us && (best == frames_.end() || skew(it->t) < skew(best->t))) best = it;
  if (best == frames_.end()) {
    while (!frames_.empty() && frames_.front().t + cfg_.max_skew_us < t) frames_.pop_front();  // too old for any later depth
    return nullptr;
  }
  taken_ = std::move(best->image);
  frames_.erase(frames_.begin(), best + 1);
  return &taken_;
}

template <class Image>
bool NearestPairer<Image>::complete_for(std::uint64_t t) const {
  return std::any_of(frames_.begin(), frames_.end(), [&](const Entry& e) { return e.t >= t; });
}

template class NearestPairer<ColorImage>;
template class NearestPairer<IrImage>;

OniFrameAssembler::OniFrameAssembler(OniAssemblerConfig cfg)
    : fps_(cfg.fps_hz > 0 ? cfg.fps_hz : 30), startup_frames_(static_cast<int>(std::ceil(std::max(cfg.startup_s, 0.0) * fps_))) {
  const PairerConfig pc{static_cast<std::uint64_t>(0.5e6 / fps_), 3};
  colour_.pairer = ColorPairer(pc);
  ir_.pairer = IrPairer(pc);
}

// The partner stream's frames that have come (waiting up to a frame period when none at or after
// the depth frame has), converted into the pairer, and the one nearest the depth frame into `out`
// when it has the depth's size. A frame that cannot be converted or is of another size is left
// out with its reason in p.error.
template <class Image, class Next, class Convert>
void OniFrameAssembler::pair(Next next, Convert convert, const OniFrameView& depth, Partner<Image>& p, Image& out) {
  auto read = [&](int wait_ms) {
    while (const std::optional<OniFrameView> v = next(wait_ms)) {
      wait_ms = 0;  // after the first, only what is already there
      Image img;
      try {
        convert(*v, img);
      } catch (const std::invalid_argument& e) {
        p.error = e.what();
        continue;
      }
      p.error.clear();
      p.pairer.add(std::move(img), v->timestamp_us);
    }
  };
  out = {};
  read(0);
  if (!p.pairer.complete_for(depth.timestamp_us)) read(static_cast<int>(1000 / fps_) + 1);
  const Image* m = p.pairer.take(depth.timestamp_us);
  if (!m) return;
  if (m->width != depth.width || m->height != depth.height) {
    p.error = "a " + std::to_string(m->width) + "x" + std::to_string(m->height) + " frame for the depth's " + std::to_string(depth.width) +
              "x" + std::to_string(depth.height) + " (left out: the frame's pixels must be the depth's)";
    return;
  }
  out = *m;
}

bool OniFrameAssembler::complete(const OniStreams& streams, const SensorFrame& f) const {
  return (!streams.has_colour() || !f.color.empty()) && (!streams.has_ir() || !f.ir.empty());
}

bool OniFrameAssembler::next(OniStreams& streams, int timeout_ms, SensorFrame& out) {
  for (;;) {
    const std::optional<OniFrameView> d = streams.next_depth(timeout_ms);
    if (!d) return false;
    convert_depth(*d, out.depth);
    out.color = {};
    out.ir = {};
    if (streams.has_colour())
      pair([&](int ms) { return streams.next_colour(ms); }, [](const OniFrameView& v, ColorImage& i) { convert_color(v, i); }, *d, colour_, out.color);
    if (streams.has_ir())
      pair([&](int ms) { return streams.next_ir(ms); }, [](const OniFrameView& v, IrImage& i) { convert_ir(v, i); }, *d, ir_, out.ir);
    if (delivered_ == 0 && !complete(streams, out)) {
      if (held_ < startup_frames_) {
        ++held_;
        continue;  // a partner stream has not started yet
      }
      const std::string none = "none paired with the first " + std::to_string(held_ + 1) + " depth frames; going on without it";
      if (streams.has_colour() && out.color.empty() && colour_.error.empty()) colour_.error = none;
      if (streams.has_ir() && out.ir.empty() && ir_.error.empty()) ir_.error = none;
    }
    if (delivered_ == 0) first_timestamp_us_ = d->timestamp_us;
    out.index = delivered_++;
    out.timestamp_s = static_cast<double>(static_cast<std::int64_t>(d->timestamp_us - first_timestamp_us_)) * 1e-6;
    return true;
  }
}

}  // namespace flowput::sensor
