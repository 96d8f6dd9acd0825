// The device-independent half of the OpenNI2 source (sensor/openni2_frames.hpp), without a
// camera: OpenNI2's depth, colour and IR layouts (padded rows, both depth units, RGB888 and the
// two YUV 4:2:2 orders, GRAY16 and GRAY8) against values written into them by hand, the BT.601
// conversion against its defining formula in floating point, the pairing of depth with colour by
// device timestamps, the frames assembled from a fake device's streams (OniStreams) as the
// OpenNI2 source does, and those frames' IR through a recording (BopSceneWriter, ReplaySource).
// What needs OpenNI2 and a camera (opening the streams, hardware registration, auto-exposure,
// the real streams' timing) is not here.
#include "sensor/openni2_frames.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <filesystem>
#include <random>
#include <vector>

#include "io/bop_scene.hpp"
#include "sensor/replay_source.hpp"

namespace flowput::sensor {
namespace {

// A frame buffer of `w` × `h` pixels of `bpp` bytes with `pad` bytes after each row.
struct Buffer {
  int w, h, bpp, pad;
  std::vector<std::uint8_t> bytes;
  Buffer(int w_, int h_, int bpp_, int pad_) : w(w_), h(h_), bpp(bpp_), pad(pad_), bytes(static_cast<size_t>((w_ * bpp_ + pad_) * h_), 0xEE) {}
  int stride() const { return w * bpp + pad; }
  std::uint8_t* px(int x, int y) { return bytes.data() + static_cast<size_t>(y * stride() + x * bpp); }
  OniFrameView view(OniPixelFormat f) const { return OniFrameView{w, h, stride(), f, bytes.data(), 0}; }
};

TEST(OpenNI2Frames, DepthInBothUnitsFromPaddedRows) {
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> raw(0, 65535);
  for (const OniPixelFormat f : {OniPixelFormat::depth_1_mm, OniPixelFormat::depth_100_um}) {
    Buffer b(7, 5, 2, 3);  // an odd pad: rows that are not 2-byte aligned
    std::vector<std::uint16_t> want(35);
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7; ++x) {
        const auto v = static_cast<std::uint16_t>(raw(rng));
        want[static_cast<size_t>(y * 7 + x)] = v;
        std::memcpy(b.px(x, y), &v, 2);
      }
    DepthImage out;
    convert_depth(b.view(f), out);
    ASSERT_EQ(out.width, 7);
    ASSERT_EQ(out.height, 5);
    const double unit = f == OniPixelFormat::depth_100_um ? 1e-4 : 1e-3;
    for (int y = 0; y < 5; ++y)
      for (int x = 0; x < 7; ++x)  // the value in metres to float precision (4 ulps: 65 m ± 4 µm)
        EXPECT_FLOAT_EQ(out.at(x, y), static_cast<float>(want[static_cast<size_t>(y * 7 + x)] * unit)) << x << "," << y;
  }
}

TEST(OpenNI2Frames, Rgb888IsCopiedPixelForPixel) {
  Buffer b(4, 3, 3, 2);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) {
      std::uint8_t* p = b.px(x, y);
      p[0] = static_cast<std::uint8_t>(10 * x), p[1] = static_cast<std::uint8_t>(50 + 20 * y), p[2] = static_cast<std::uint8_t>(200 + x + y);
    }
  ColorImage out;
  convert_color(b.view(OniPixelFormat::rgb888), out);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) {
      EXPECT_EQ(out.at(x, y).r, 10 * x);
      EXPECT_EQ(out.at(x, y).g, 50 + 20 * y);
      EXPECT_EQ(out.at(x, y).b, 200 + x + y);
    }
}

TEST(OpenNI2Frames, IrInBothFormatsIsBitExactFromPaddedRows) {
  std::mt19937 rng(11);
  for (const OniPixelFormat f : {OniPixelFormat::gray16, OniPixelFormat::gray8}) {
    const int bpp = f == OniPixelFormat::gray8 ? 1 : 2;
    std::uniform_int_distribution<int> raw(0, bpp == 1 ? 255 : 65535);
    for (const int pad : {0, 1, 5}) {  // odd pads: GRAY16 rows that are not 2-byte aligned
      Buffer b(9, 4, bpp, pad);
      std::vector<std::uint16_t> want(36);
      for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 9; ++x) {
          const auto v = static_cast<std::uint16_t>(raw(rng));
          want[static_cast<size_t>(y * 9 + x)] = v;
          if (bpp == 1) *b.px(x, y) = static_cast<std::uint8_t>(v);
          else std::memcpy(b.px(x, y), &v, 2);
        }
      IrImage out;
      convert_ir(b.view(f), out);
      ASSERT_EQ(out.width, 9);
      ASSERT_EQ(out.height, 4);
      for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 9; ++x)  // the device's value, unscaled
          EXPECT_EQ(out.at(x, y), want[static_cast<size_t>(y * 9 + x)]) << to_string(f) << " pad " << pad << " " << x << "," << y;
    }
  }
  EXPECT_EQ(oni_pixel_format(202), OniPixelFormat::gray8);
  EXPECT_EQ(oni_pixel_format(203), OniPixelFormat::gray16);
  EXPECT_EQ(kind_of(OniPixelFormat::gray8), OniFrameKind::ir);
  EXPECT_EQ(kind_of(OniPixelFormat::yuyv), OniFrameKind::colour);
}

// The message of the std::invalid_argument `fn` throws, "(no error)" when it throws none.
template <typename F>
std::string message(F&& fn) {
  try {
    fn();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(OpenNI2Frames, BadIrFramesAreRefusedNamingFormatAndSize) {
  Buffer b(6, 2, 2, 0);
  IrImage ir;
  DepthImage d;
  for (const OniPixelFormat f : {OniPixelFormat::depth_1_mm, OniPixelFormat::depth_100_um, OniPixelFormat::rgb888, OniPixelFormat::yuyv})
    EXPECT_NE(message([&] { convert_ir(b.view(f), ir); }).find(std::string(to_string(f)) + " frame of 6x2: not an IR format"),
              std::string::npos)
        << to_string(f);
  EXPECT_NE(message([&] { convert_depth(b.view(OniPixelFormat::gray16), d); }).find("GRAY16 frame of 6x2: not a depth format"),
            std::string::npos);
  Buffer narrow(6, 2, 1, 0);  // 6 bytes a row: GRAY8's, half of GRAY16's
  EXPECT_NE(message([&] { convert_ir(narrow.view(OniPixelFormat::gray16), ir); }).find("GRAY16 frame of 6x2: stride 6 bytes is shorter than a row (12)"),
            std::string::npos);
  OniFrameView empty = b.view(OniPixelFormat::gray8);
  empty.height = 0;
  EXPECT_NE(message([&] { convert_ir(empty, ir); }).find("GRAY8 frame of 6x0: empty"), std::string::npos);
  EXPECT_TRUE(ir.empty()) << "nothing converted";
}

// BT.601, limited range, in floating point: the reference the integer conversion must meet.
std::array<double, 3> bt601(double y, double u, double v) {
  const double c = (y - 16) * 255.0 / 219.0, d = (u - 128) * 255.0 / 224.0, e = (v - 128) * 255.0 / 224.0;
  auto cl = [](double x) { return std::clamp(x, 0.0, 255.0); };
  return {cl(c + 1.402 * e), cl(c - 0.344136 * d - 0.714136 * e), cl(c + 1.772 * d)};
}

TEST(OpenNI2Frames, YuvInBothOrdersMeetsBt601) {
  std::mt19937 rng(9);
  std::uniform_int_distribution<int> luma(16, 235), chroma(16, 240);
  for (const OniPixelFormat f : {OniPixelFormat::yuv422, OniPixelFormat::yuyv}) {
    Buffer b(8, 4, 2, 4);
    struct Pair {
      int y0, y1, u, v;
    };
    std::vector<Pair> pairs;
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 8; x += 2) {
        const Pair p{luma(rng), luma(rng), chroma(rng), chroma(rng)};
        pairs.push_back(p);
        std::uint8_t* q = b.px(x, y);
        if (f == OniPixelFormat::yuv422) q[0] = p.u, q[1] = p.y0, q[2] = p.v, q[3] = p.y1;  // U Y0 V Y1
        else q[0] = p.y0, q[1] = p.u, q[2] = p.y1, q[3] = p.v;                              // Y0 U Y1 V
      }
    ColorImage out;
    convert_color(b.view(f), out);
    size_t k = 0;
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 8; x += 2, ++k)
        for (int i = 0; i < 2; ++i) {
          const auto want = bt601(i ? pairs[k].y1 : pairs[k].y0, pairs[k].u, pairs[k].v);
          const Rgb8 got = out.at(x + i, y);
          // The integer coefficients (× 256, rounded) are within 1 grey level of the formula.
          EXPECT_NEAR(got.r, want[0], 1.0) << to_string(f) << " " << x + i << "," << y;
          EXPECT_NEAR(got.g, want[1], 1.0) << to_string(f) << " " << x + i << "," << y;
          EXPECT_NEAR(got.b, want[2], 1.0) << to_string(f) << " " << x + i << "," << y;
        }
  }
}

TEST(OpenNI2Frames, BadFramesAreRefusedNamingFormatAndSize) {
  Buffer b(6, 2, 2, 0);
  DepthImage d;
  ColorImage c;
  EXPECT_NE(message([&] { convert_depth(b.view(OniPixelFormat::rgb888), d); }).find("RGB888 frame of 6x2: not a depth format"),
            std::string::npos);
  EXPECT_NE(message([&] { convert_color(b.view(OniPixelFormat::depth_1_mm), c); }).find("DEPTH_1_MM frame of 6x2: not a colour format"),
            std::string::npos);
  OniFrameView short_rows = b.view(OniPixelFormat::rgb888);  // 12 bytes a row for 18 of RGB888
  EXPECT_NE(message([&] { convert_color(short_rows, c); }).find("stride 12 bytes is shorter than a row (18)"), std::string::npos);
  OniFrameView odd = b.view(OniPixelFormat::yuyv);
  odd.width = 5;
  EXPECT_NE(message([&] { convert_color(odd, c); }).find("even width"), std::string::npos);
  EXPECT_NE(message([&] { convert_color(b.view(OniPixelFormat::gray16), c); }).find("GRAY16 frame of 6x2: not a colour format"),
            std::string::npos)
      << "an IR mode is not taken for colour";
  EXPECT_FALSE(oni_pixel_format(300));  // JPEG: not read
  EXPECT_EQ(oni_pixel_format(200), OniPixelFormat::rgb888);
  EXPECT_EQ(oni_pixel_format(101), OniPixelFormat::depth_100_um);
}

ColorImage tagged(std::uint8_t tag) { return ColorImage(2, 2, Rgb8{tag, 0, 0}); }

TEST(ColorPairer, EachDepthFrameGetsTheNearestColourWithinTheSkew) {
  // 30 Hz: colour every 33 333 µs, offset from depth by a phase; a colour frame lost now and then.
  for (const std::int64_t phase : {-12000, -3000, 0, 5000, 15000}) {
    ColorPairer p(PairerConfig{16667, 3});
    int paired = 0, missing = 0;
    for (int k = 0; k < 30; ++k) {
      const std::uint64_t depth_t = 1000000 + static_cast<std::uint64_t>(k) * 33333;
      if (k % 7 != 3) p.add(tagged(static_cast<std::uint8_t>(k)), static_cast<std::uint64_t>(static_cast<std::int64_t>(depth_t) + phase));
      const ColorImage* c = p.take(depth_t);
      if (k % 7 == 3) {
        // Its own colour is lost: the neighbours are 33 ms ± phase away, beyond the skew unless
        // the phase brings the previous one within it (it was taken already).
        EXPECT_EQ(c, nullptr) << "phase " << phase << " frame " << k;
        ++missing;
      } else {
        ASSERT_NE(c, nullptr) << "phase " << phase << " frame " << k;
        EXPECT_EQ(c->at(0, 0).r, k) << "the colour taken with this depth frame, not a neighbour";
        ++paired;
      }
    }
    EXPECT_EQ(paired + missing, 30);
  }
}

TEST(ColorPairer, TooFarApartIsNoColourAndCompletenessFollowsTimestamps) {
  ColorPairer p(PairerConfig{10000, 3});
  p.add(tagged(1), 100000);
  EXPECT_FALSE(p.complete_for(120000)) << "a later colour frame may still come";
  EXPECT_EQ(p.take(120000), nullptr) << "20 ms apart with a 10 ms skew";
  EXPECT_EQ(p.take(100000), nullptr) << "the frame too old for 120 ms was dropped";
  p.add(tagged(2), 130000);
  p.add(tagged(3), 160000);
  EXPECT_TRUE(p.complete_for(150000));
  const ColorImage* c = p.take(158000);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(c->at(0, 0).r, 3) << "the nearer of two";
  EXPECT_EQ(p.take(131000), nullptr) << "older frames than the one taken are gone";
}

// A device's two streams on a simulated clock: a frame is there once the clock has reached its
// arrival time; waiting for one moves the clock (up to the timeout). Each depth frame's pixels
// hold its number (millimetres), each colour frame's red its number.
class FakeStreams final : public OniStreams {
 public:
  struct Frame {
    std::uint64_t timestamp_us, arrival_us;
    int tag;
    OniPixelFormat format = OniPixelFormat::rgb888;
    int height = 2;  // pixels (4 wide)
  };
  std::deque<Frame> depth, colour, ir;  // ir frames: give them GRAY16 or GRAY8
  bool colour_stream = true, ir_stream = false;
  std::uint64_t now_us = 0;

  std::optional<OniFrameView> next_depth(int timeout_ms) override { return take(depth, timeout_ms, depth_bytes_, true); }
  std::optional<OniFrameView> next_colour(int timeout_ms) override {
    if (!colour_stream) return std::nullopt;
    return take(colour, timeout_ms, colour_bytes_, false);
  }
  std::optional<OniFrameView> next_ir(int timeout_ms) override {
    if (!ir_stream) return std::nullopt;
    return take(ir, timeout_ms, ir_bytes_, false);
  }
  bool has_colour() const override { return colour_stream; }
  bool has_ir() const override { return ir_stream; }
  // IR frame number `tag`'s pixel (x, y): every pixel differs, within GRAY8's range.
  static int ir_value(int tag, int x, int y) { return (tag * 8 + y * 4 + x) % 256; }

 private:
  std::optional<OniFrameView> take(std::deque<Frame>& q, int timeout_ms, std::vector<std::uint8_t>& bytes, bool is_depth) {
    if (q.empty() || q.front().arrival_us > now_us + static_cast<std::uint64_t>(timeout_ms) * 1000) {
      now_us += static_cast<std::uint64_t>(timeout_ms) * 1000;
      return std::nullopt;
    }
    const Frame f = q.front();
    q.pop_front();
    now_us = std::max(now_us, f.arrival_us);
    const int w = 4, h = f.height;
    OniFrameView v{w, h, 0, is_depth ? OniPixelFormat::depth_1_mm : f.format, nullptr, f.timestamp_us};
    if (kind_of(v.format) == OniFrameKind::ir && !is_depth) {
      const int bpp = v.format == OniPixelFormat::gray8 ? 1 : 2;
      bytes.assign(static_cast<size_t>(w * h * bpp), 0);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
          const auto value = static_cast<std::uint16_t>(ir_value(f.tag, x, y));
          if (bpp == 1) bytes[static_cast<size_t>(y * w + x)] = static_cast<std::uint8_t>(value);
          else std::memcpy(bytes.data() + 2 * (y * w + x), &value, 2);
        }
      v.stride_bytes = bpp * w;
    } else if (is_depth) {
      bytes.assign(w * h * 2, 0);
      for (int i = 0; i < w * h; ++i) {
        const auto d = static_cast<std::uint16_t>(1000 + f.tag);
        std::memcpy(bytes.data() + 2 * i, &d, 2);
      }
      v.stride_bytes = 2 * w;
    } else {
      bytes.assign(w * h * 3, 0);
      for (int i = 0; i < w * h; ++i) bytes[static_cast<size_t>(3 * i)] = static_cast<std::uint8_t>(f.tag);
      v.stride_bytes = 3 * w;
    }
    v.data = bytes.data();
    return v;
  }
  std::vector<std::uint8_t> depth_bytes_, colour_bytes_, ir_bytes_;
};

TEST(OniFrameAssembler, EachDepthFrameWithItsColourAndTimestampsFromTheFirst) {
  // 30 Hz from a device clock at 5 s; colour exposed `phase` from depth and arriving `lag` after
  // its depth frame (up to most of a frame late: the assembler waits for it).
  for (const std::int64_t phase : {-9000, 0, 7000}) {
    for (const std::int64_t lag : {-20000, 0, 25000}) {
      SCOPED_TRACE("phase " + std::to_string(phase) + " µs, lag " + std::to_string(lag) + " µs");
      FakeStreams s;
      const std::uint64_t t0 = 5000000;
      s.now_us = t0 - 40000;
      for (int k = 0; k < 12; ++k) {
        const std::uint64_t t = t0 + static_cast<std::uint64_t>(k) * 33333;
        s.depth.push_back({t, t + 2000, k});
        s.colour.push_back({static_cast<std::uint64_t>(static_cast<std::int64_t>(t) + phase),
                            static_cast<std::uint64_t>(static_cast<std::int64_t>(t) + 2000 + lag), k});
      }
      OniFrameAssembler a;  // 30 Hz
      SensorFrame f;
      for (int k = 0; k < 12; ++k) {
        ASSERT_TRUE(a.next(s, 2000, f));
        EXPECT_EQ(f.index, k);
        EXPECT_DOUBLE_EQ(f.timestamp_s, k * 0.033333);
        EXPECT_FLOAT_EQ(f.depth.at(3, 1), static_cast<float>((1000 + k) * 1e-3));
        ASSERT_FALSE(f.color.empty()) << "frame " << k;
        EXPECT_EQ(f.color.at(0, 0).r, k) << "the colour taken with depth frame " << k;
      }
      EXPECT_FALSE(a.next(s, 2000, f)) << "no depth frame left: the source fails on this";
    }
  }
}

TEST(OniFrameAssembler, DepthGoesOnWhenColourStopsOrCannotBeRead) {
  FakeStreams s;
  for (int k = 0; k < 6; ++k) {
    const std::uint64_t t = static_cast<std::uint64_t>(k) * 33333;
    s.depth.push_back({t, t, k});
    // Colour for frames 0, 1 (in a format that is not colour) and 4 only.
    if (k <= 1 || k == 4) s.colour.push_back({t, t, k, k == 1 ? OniPixelFormat::depth_1_mm : OniPixelFormat::rgb888});
  }
  OniFrameAssembler a;  // 30 Hz
  SensorFrame f;
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_FALSE(f.color.empty());
  EXPECT_TRUE(a.colour_error().empty());
  for (int k = 1; k <= 2; ++k) {
    ASSERT_TRUE(a.next(s, 100, f));
    EXPECT_TRUE(f.color.empty()) << "frame " << k << ": its colour could not be converted, or there is none";
    EXPECT_NE(a.colour_error().find("DEPTH_1_MM frame of 4x2: not a colour format"), std::string::npos) << a.colour_error();
  }
  // Frame 3 waits up to a frame for its colour and gets frame 4's (33 ms away: not its own).
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_TRUE(f.color.empty());
  EXPECT_TRUE(a.colour_error().empty()) << "a good colour frame clears it";
  ASSERT_TRUE(a.next(s, 100, f));
  ASSERT_FALSE(f.color.empty());
  EXPECT_EQ(f.color.at(0, 0).r, 4);
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_TRUE(f.color.empty()) << "the colour stream has stopped; depth goes on";
  EXPECT_EQ(f.index, 5);
  // A device without a colour stream: depth alone, never waited for colour.
  FakeStreams d;
  d.colour_stream = false;
  d.depth.push_back({0, 0, 0});
  OniFrameAssembler b;
  ASSERT_TRUE(b.next(d, 100, f));
  EXPECT_TRUE(f.color.empty());
  EXPECT_EQ(d.now_us, 0u);
}

// 30 Hz depth, IR at 60 Hz (two IR frames within the skew of each depth frame, one nearer) and
// colour at 30 Hz, as a Kinect v2 streams all three. IR frame j's pixels hold ir_value(j, x, y).
FakeStreams three_streams(std::int64_t ir_phase_us, OniPixelFormat ir_format, int frames) {
  FakeStreams s;
  s.ir_stream = true;
  const std::uint64_t t0 = 2000000;
  s.now_us = t0 - 40000;
  for (int k = 0; k < frames; ++k) {
    const std::uint64_t t = t0 + static_cast<std::uint64_t>(k) * 33333;
    s.depth.push_back({t, t + 2000, k});
    s.colour.push_back({t, t + 3000, k});
  }
  for (int j = -1; j < 2 * frames + 1; ++j) {
    const auto t = static_cast<std::uint64_t>(static_cast<std::int64_t>(t0) + j * 16667 + ir_phase_us);
    s.ir.push_back({t, t + 1000, j + 1, ir_format});  // tag j + 1: never negative
  }
  return s;
}

TEST(OniFrameAssembler, IrIsTheNearestFrameBitExactInBothFormats) {
  // IR exposed `phase` from the 60 Hz grid: depth frame k is nearest IR frame 2k (tag 2k + 1),
  // and IR frame 2k - 1 or 2k + 1 is within the skew as well (16.7 ms - |phase|): a pairer that
  // took the first or the last in reach would take the wrong one.
  for (const OniPixelFormat fmt : {OniPixelFormat::gray16, OniPixelFormat::gray8}) {
    for (const std::int64_t phase : {-6000, -2500, 3000, 7000}) {
      SCOPED_TRACE(std::string(to_string(fmt)) + ", phase " + std::to_string(phase) + " µs");
      FakeStreams s = three_streams(phase, fmt, 10);
      OniFrameAssembler a;  // 30 Hz
      SensorFrame f;
      for (int k = 0; k < 10; ++k) {
        ASSERT_TRUE(a.next(s, 2000, f));
        ASSERT_FALSE(f.ir.empty()) << "frame " << k;
        ASSERT_EQ(f.ir.width, 4);
        ASSERT_EQ(f.ir.height, 2);
        for (int y = 0; y < 2; ++y)
          for (int x = 0; x < 4; ++x)
            ASSERT_EQ(f.ir.at(x, y), FakeStreams::ir_value(2 * k + 1, x, y)) << "frame " << k << " pixel " << x << "," << y;
        ASSERT_FALSE(f.color.empty());
        EXPECT_EQ(f.color.at(0, 0).r, k) << "colour is paired on its own";
        EXPECT_TRUE(a.ir_error().empty()) << a.ir_error();
      }
    }
  }
}

TEST(OniFrameAssembler, IrOfAnotherSizeOrFormatIsLeftOutNamingIt) {
  FakeStreams s;
  s.colour_stream = false;
  s.ir_stream = true;
  // Frames 100 ms apart: the good frame does not come while the assembler waits for the bad
  // one's partner (it would clear the error, as it should).
  for (int k = 0; k < 4; ++k) {
    const std::uint64_t t = static_cast<std::uint64_t>(k) * 100000;
    s.depth.push_back({t, t, k});
  }
  s.ir.push_back({0, 0, 0, OniPixelFormat::gray16});                   // good
  s.ir.push_back({100000, 100000, 1, OniPixelFormat::gray16, 3});      // 4x3 for the depth's 4x2
  s.ir.push_back({200000, 200000, 2, OniPixelFormat::rgb888});         // a colour format on the IR stream
  s.ir.push_back({300000, 300000, 3, OniPixelFormat::gray8});          // good
  OniFrameAssembler a;
  SensorFrame f;
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_FALSE(f.ir.empty());
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_TRUE(f.ir.empty());
  EXPECT_NE(a.ir_error().find("a 4x3 frame for the depth's 4x2"), std::string::npos) << a.ir_error();
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_TRUE(f.ir.empty());
  EXPECT_NE(a.ir_error().find("RGB888 frame of 4x2: not an IR format"), std::string::npos) << a.ir_error();
  ASSERT_TRUE(a.next(s, 100, f));
  ASSERT_FALSE(f.ir.empty()) << "depth and IR go on after bad frames";
  EXPECT_EQ(f.index, 3);
  EXPECT_EQ(f.ir.at(3, 1), FakeStreams::ir_value(3, 3, 1));
  EXPECT_TRUE(a.ir_error().empty());
  EXPECT_TRUE(f.color.empty());
}

TEST(OniFrameAssembler, TheFirstFrameHasEveryStreamThatHasStarted) {
  // IR starts `late` depth frames after depth, colour one frame after: the first frame delivered
  // is depth frame `late`, as index 0 at time 0, with both partners.
  for (const int late : {1, 4, 9}) {
    SCOPED_TRACE("IR " + std::to_string(late) + " frames late");
    FakeStreams s;
    s.ir_stream = true;
    s.now_us = 990000;
    for (int k = 0; k < 14; ++k) {
      const std::uint64_t t = 1000000 + static_cast<std::uint64_t>(k) * 33333;
      s.depth.push_back({t, t + 1000, k});
      if (k >= 1) s.colour.push_back({t, t + 2000, k});
      if (k >= late) s.ir.push_back({t, t + 3000, k, OniPixelFormat::gray16});
    }
    OniFrameAssembler a;  // 30 Hz, 2 s of start-up: 60 frames may be held back
    SensorFrame f;
    ASSERT_TRUE(a.next(s, 100, f));
    EXPECT_EQ(f.index, 0);
    EXPECT_DOUBLE_EQ(f.timestamp_s, 0);
    EXPECT_FLOAT_EQ(f.depth.at(0, 0), static_cast<float>((1000 + late) * 1e-3)) << "depth frame " << late << " comes first";
    ASSERT_FALSE(f.color.empty());
    EXPECT_EQ(f.color.at(0, 0).r, late);
    ASSERT_FALSE(f.ir.empty());
    EXPECT_EQ(f.ir.at(1, 1), FakeStreams::ir_value(late, 1, 1));
    EXPECT_EQ(a.depth_frames(), late + 1) << "the frames held back count as read (the end of an .oni file)";
    ASSERT_TRUE(a.next(s, 100, f));
    EXPECT_EQ(f.index, 1);
    EXPECT_NEAR(f.timestamp_s, 0.033333, 1e-9);
  }
  // An IR stream that never delivers: after the start-up (0.1 s: 3 frames at 30 Hz) frames go
  // out without IR, and the IR error says so.
  FakeStreams s;
  s.ir_stream = true;
  for (int k = 0; k < 8; ++k) {
    const std::uint64_t t = static_cast<std::uint64_t>(k) * 33333;
    s.depth.push_back({t, t, k});
    s.colour.push_back({t, t, k});
  }
  OniFrameAssembler a(OniAssemblerConfig{30, 0.1});
  SensorFrame f;
  ASSERT_TRUE(a.next(s, 100, f));
  EXPECT_FLOAT_EQ(f.depth.at(0, 0), 1.003f) << "frames 0-2 held back, frame 3 delivered";
  EXPECT_FALSE(f.color.empty());
  EXPECT_TRUE(f.ir.empty());
  EXPECT_NE(a.ir_error().find("none paired with the first 4 depth frames"), std::string::npos) << a.ir_error();
  EXPECT_TRUE(a.colour_error().empty()) << a.colour_error();
}

// The record path: the OpenNI2 source's frames written as `flowput record` writes them (a
// BopFrame of the SensorFrame's images, BopSceneWriter) and read back by ReplaySource carry the
// same IR, bit for bit (16-bit PNG, lossless), in both IR formats.
TEST(OniFrameAssembler, IrSurvivesARecordingAndItsReplay) {
  namespace fs = std::filesystem;
  for (const OniPixelFormat fmt : {OniPixelFormat::gray16, OniPixelFormat::gray8}) {
    const fs::path dir = fs::temp_directory_path() / ("flowput_oni_ir_" + std::string(to_string(fmt)) + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    FakeStreams s = three_streams(3000, fmt, 4);
    OniFrameAssembler a;  // 30 Hz
    std::vector<SensorFrame> sent;
    {
      BopSceneInfo info;
      info.frame_rate_hz = 30;
      BopSceneWriter w(dir, info);
      SensorFrame f;
      for (int k = 0; k < 4; ++k) {
        ASSERT_TRUE(a.next(s, 2000, f));
        f.camera = CameraModel::from_fov(f.depth.width, f.depth.height, 1.0);
        BopFrame bf;
        bf.image_id = k;
        bf.timestamp_s = f.timestamp_s;
        bf.camera = f.camera;
        bf.depth = f.depth;
        bf.rgb = f.color;
        bf.ir = f.ir;
        w.write(bf);
        sent.push_back(f);
      }
      w.finish();
    }
    ReplaySourceConfig rc;
    rc.real_time = false;
    ReplaySource replay(dir, rc);
    SensorFrame got;
    for (const SensorFrame& want : sent) {
      ASSERT_TRUE(replay.next(got));
      ASSERT_FALSE(want.ir.empty());
      EXPECT_TRUE(got.ir == want.ir) << to_string(fmt) << " frame " << want.index;
      EXPECT_TRUE(got.color == want.color);
    }
    fs::remove_all(dir);
  }
}

}  // namespace
}  // namespace flowput::sensor
