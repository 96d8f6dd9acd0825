#pragma once
// The device-independent part of the OpenNI2 source (openni2_source.hpp): OpenNI2's frames as
// FlowPut images, and the pairing of each depth frame with the colour and IR frames taken with
// it. Kept apart from OpenNI2 itself so that it is built and tested without the library or a
// camera.
//
//   depth:  DEPTH_1_MM or DEPTH_100_UM (16 bits a pixel, 0 = no measurement) → metres;
//   colour: RGB888, YUV422 (U Y0 V Y1, OpenNI2's PIXEL_FORMAT_YUV422) or YUYV (Y0 U Y1 V) → sRGB
//           (BT.601, full range for RGB888; YUV limited range as the PS1080 sends it);
//   IR:     GRAY16 or GRAY8 → IrImage, each pixel's value as the device sends it (the device's
//           linear units: 10 bits on the PS1080, 16 on a Kinect v2; 0–255 from GRAY8);
//   pairing: a depth frame gets the colour (IR) frame whose device timestamp is nearest to its
//           own, when within max_skew_us (half a frame at 30 Hz) and of the depth's size;
//           otherwise no colour (IR) that frame.
//
//   assembly: OniFrameAssembler makes SensorFrames from a device's streams behind the small
//           interface OniStreams (OpenNI2's in openni2_source.cpp, a fake in the tests).
//
// Thread safety: the functions are pure; NearestPairer and OniFrameAssembler are one thread's (the
// capture thread's).
#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "core/image.hpp"
#include "sensor/frame_source.hpp"

namespace flowput::sensor {

enum class OniPixelFormat { depth_1_mm, depth_100_um, rgb888, yuv422, yuyv, gray8, gray16 };
const char* to_string(OniPixelFormat f);
// OpenNI2's openni::PixelFormat value (100, 101, 200, 202, 203, 205, 210) → ours; nullopt for
// the others.
std::optional<OniPixelFormat> oni_pixel_format(int openni_pixel_format);
// Which stream a format belongs to: depth (DEPTH_*), colour (RGB888, YUV422, YUYV) or IR (GRAY*).
enum class OniFrameKind { depth, colour, ir };
OniFrameKind kind_of(OniPixelFormat f);

// One frame as a device delivers it: rows of stride_bytes (≥ width × bytes per pixel).
struct OniFrameView {
  int width = 0, height = 0, stride_bytes = 0;
  OniPixelFormat format = OniPixelFormat::depth_1_mm;
  const void* data = nullptr;
  std::uint64_t timestamp_us = 0;  // the device's clock
};

// Throw std::invalid_argument naming the format and the size when the frame is not of their
// kind (depth for depth, colour for colour, IR for IR), is empty, or its stride is shorter than
// a row.
void convert_depth(const OniFrameView& f, DepthImage& out);
void convert_color(const OniFrameView& f, ColorImage& out);
void convert_ir(const OniFrameView& f, IrImage& out);

struct PairerConfig {
  std::uint64_t max_skew_us = 16667;  // microseconds between a depth frame and its partner (half of 30 Hz)
  size_t keep = 3;                    // frames kept for pairing
};

// The frames of one stream (colour or IR) waiting for the depth frame taken with them.
template <class Image>
class NearestPairer {
 public:
  explicit NearestPairer(PairerConfig cfg = {}) : cfg_(cfg) {}
  // A converted frame and its device timestamp.
  void add(Image image, std::uint64_t timestamp_us);
  // The frame for a depth frame at `depth_timestamp_us` (nearest, within max_skew_us), or
  // nullptr. The frames older than it are dropped.
  const Image* take(std::uint64_t depth_timestamp_us);
  // Whether a frame at or after `depth_timestamp_us` has arrived: then no later one can be
  // nearer to it (before that, the caller may wait for the stream's next frame).
  bool complete_for(std::uint64_t depth_timestamp_us) const;
  void clear() { frames_.clear(); }

 private:
  struct Entry {
    Image image;
    std::uint64_t t = 0;
  };
  PairerConfig cfg_;
  std::deque<Entry> frames_;
  Image taken_;
};
using ColorPairer = NearestPairer<ColorImage>;
using IrPairer = NearestPairer<IrImage>;
extern template class NearestPairer<ColorImage>;
extern template class NearestPairer<IrImage>;

// What the assembler needs of a device: OpenNI2's streams (openni2_source.cpp) or a fake (tests).
// A view stays valid until the next call for the same stream.
class OniStreams {
 public:
  virtual ~OniStreams() = default;
  // The next depth frame, waiting up to timeout_ms; nullopt when none came. Throws
  // std::invalid_argument naming why for a frame that arrived but cannot be read.
  virtual std::optional<OniFrameView> next_depth(int timeout_ms) = 0;
  // The next colour (IR) frame when one comes within timeout_ms (0: one already there), else
  // nullopt.
  virtual std::optional<OniFrameView> next_colour(int timeout_ms) = 0;
  virtual std::optional<OniFrameView> next_ir(int timeout_ms) = 0;
  virtual bool has_colour() const = 0;
  virtual bool has_ir() const = 0;
};

struct OniAssemblerConfig {
  double fps_hz = 30;     // the depth stream's frame rate (frames a second; ≤ 0: 30)
  double startup_s = 2;   // seconds of depth frames held back at the start until colour and IR have come
};

// SensorFrames from a device's streams: the depth frame in metres, the colour and IR frames
// taken with it (NearestPairer; waiting at most one frame period for each when it has not come
// yet), the index and the timestamp in seconds from the first delivered depth frame (the
// device's clock). The camera model and the table pose are the caller's.
//
// Start-up: streams start at different moments, and a recording holds colour (IR) in every frame
// or in none (BopSceneWriter), so the first frames delivered are the first that have every
// streamed partner; depth frames before are read and dropped, for at most startup_s worth. A
// partner that has not come by then is named in its error and the frames go out without it.
class OniFrameAssembler {
 public:
  explicit OniFrameAssembler(OniAssemblerConfig cfg = {});
  // false when no depth frame came within timeout_ms (`out` untouched). Throws
  // std::invalid_argument for a depth frame that cannot be read or converted (the next call
  // goes on with the next frame). A colour (IR) frame that cannot be converted, or is not of the
  // depth's size, is left out; its reason is in colour_error() (ir_error()) until the next good
  // one.
  bool next(OniStreams& streams, int timeout_ms, SensorFrame& out);
  const std::string& colour_error() const { return colour_.error; }
  const std::string& ir_error() const { return ir_.error; }
  // Depth frames read: delivered or held back at the start.
  std::int64_t depth_frames() const { return delivered_ + held_; }

 private:
  template <class Image>
  struct Partner {
    NearestPairer<Image> pairer;
    std::string error;  // why the last frame was left out ("" after a good one)
  };
  template <class Image, class Next, class Convert>
  void pair(Next next, Convert convert, const OniFrameView& depth, Partner<Image>& p, Image& out);
  bool complete(const OniStreams& streams, const SensorFrame& f) const;
  double fps_;
  int startup_frames_;   // depth frames that may be held back at the start
  int held_ = 0;         // depth frames held back so far
  Partner<ColorImage> colour_;
  Partner<IrImage> ir_;
  std::int64_t delivered_ = 0;
  std::uint64_t first_timestamp_us_ = 0;
};

}  // namespace flowput::sensor
