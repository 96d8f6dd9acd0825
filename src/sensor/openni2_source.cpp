#include "sensor/openni2_source.hpp"

#include <OpenNI.h>

#include "core/error.hpp"
#include "sensor/openni2_frames.hpp"

namespace flowput::sensor {

namespace {
// OpenNI2's library is initialised once per process and never shut down while a source may use
// it (shutting it down and initialising again is not supported by all drivers).
bool initialise(std::string& error) {
  static const openni::Status status = openni::OpenNI::initialize();
  if (status != openni::STATUS_OK) {
    error = std::string("OpenNI2 could not be initialised: ") + openni::OpenNI::getExtendedError();
    return false;
  }
  return true;
}

OniFrameView view_of(const openni::VideoFrameRef& f) {
  OniFrameView v;
  v.width = f.getWidth();
  v.height = f.getHeight();
  v.stride_bytes = f.getStrideInBytes();
  v.data = f.getData();
  v.timestamp_us = f.getTimestamp();
  const auto fmt = oni_pixel_format(f.getVideoMode().getPixelFormat());
  if (!fmt) throw std::invalid_argument("OpenNI2 pixel format " + std::to_string(f.getVideoMode().getPixelFormat()) + " is not supported");
  v.format = *fmt;
  return v;
}

// The colour mode for a depth mode: the same size and rate, a format convert_color reads.
std::optional<openni::VideoMode> colour_mode_for(const openni::SensorInfo& info, const openni::VideoMode& depth) {
  const auto& modes = info.getSupportedVideoModes();
  std::optional<openni::VideoMode> best;
  for (int k = 0; k < modes.getSize(); ++k) {
    const openni::VideoMode& m = modes[k];
    const auto fmt = oni_pixel_format(m.getPixelFormat());
    if (!fmt || *fmt == OniPixelFormat::depth_1_mm || *fmt == OniPixelFormat::depth_100_um) continue;
    if (m.getResolutionX() != depth.getResolutionX() || m.getResolutionY() != depth.getResolutionY()) continue;
    if (!best || (m.getFps() == depth.getFps() && best->getFps() != depth.getFps()) ||
        (*fmt == OniPixelFormat::rgb888 && m.getFps() == best->getFps()))
      best = m;
  }
  return best;
}
}  // namespace

namespace {
// OpenNI2's streams behind the assembler's interface.
class OpenNIStreams final : public OniStreams {
 public:
  OpenNIStreams(openni::VideoStream& depth, openni::VideoStream& colour, const bool& has_colour)
      : depth_(depth), colour_(colour), has_colour_(has_colour) {}
  std::optional<OniFrameView> next_depth(int timeout_ms) override {
    if (!wait(depth_, timeout_ms)) return std::nullopt;
    if (depth_.readFrame(&depth_frame_) != openni::STATUS_OK || !depth_frame_.isValid())
      throw std::invalid_argument(std::string("a depth frame could not be read: ") + openni::OpenNI::getExtendedError());
    return view_of(depth_frame_);
  }
  std::optional<OniFrameView> next_colour(int timeout_ms) override {
    if (!has_colour_ || !wait(colour_, timeout_ms)) return std::nullopt;
    if (colour_.readFrame(&colour_frame_) != openni::STATUS_OK || !colour_frame_.isValid()) return std::nullopt;
    return view_of(colour_frame_);
  }
  bool has_colour() const override { return has_colour_; }

 private:
  static bool wait(openni::VideoStream& s, int timeout_ms) {
    openni::VideoStream* streams[] = {&s};
    int ready = -1;
    return openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) == openni::STATUS_OK;
  }
  openni::VideoStream& depth_;
  openni::VideoStream& colour_;
  const bool& has_colour_;
  openni::VideoFrameRef depth_frame_, colour_frame_;
};
}  // namespace

struct OpenNI2Source::Device {
  openni::Device device;
  openni::VideoStream depth, colour;
  bool has_colour = false;
  OpenNIStreams streams{depth, colour, has_colour};
  OniFrameAssembler assembler;
  CameraModel camera;
  bool file = false;
  int file_frames = 0;
  std::int64_t delivered = 0;
  ~Device() {
    if (has_colour) {
      colour.stop();
      colour.destroy();
    }
    depth.stop();
    depth.destroy();
    device.close();
  }
};

OpenNI2Source::OpenNI2Source(std::string uri, OpenNI2SourceConfig cfg) : uri_(std::move(uri)), cfg_(cfg) { open(); }
OpenNI2Source::~OpenNI2Source() = default;

void OpenNI2Source::fail(const std::string& reason) {
  dev_.reset();
  std::lock_guard lock(mutex_);
  status_.state = SourceState::failed;
  status_.reason = reason;
}

void OpenNI2Source::open() {
  dev_.reset();
  {
    std::lock_guard lock(mutex_);
    status_ = {};
  }
  const std::string where = "openni2:" + (uri_.empty() ? std::string("any") : uri_);
  std::string error;
  if (!initialise(error)) return fail(where + ": " + error);
  auto d = std::make_unique<Device>();
  const char* uri = uri_.empty() || uri_ == "any" ? openni::ANY_DEVICE : uri_.c_str();
  if (d->device.open(uri) != openni::STATUS_OK) {
    openni::Array<openni::DeviceInfo> list;
    openni::OpenNI::enumerateDevices(&list);
    return fail(where + ": cannot open the device (" + openni::OpenNI::getExtendedError() + "); " + std::to_string(list.getSize()) +
                " OpenNI2 device(s) connected");
  }
  if (d->depth.create(d->device, openni::SENSOR_DEPTH) != openni::STATUS_OK || d->depth.start() != openni::STATUS_OK)
    return fail(where + ": the device has no depth stream that starts (" + openni::OpenNI::getExtendedError() + ")");
  const openni::VideoMode mode = d->depth.getVideoMode();
  if (mode.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM && mode.getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_100_UM)
    return fail(where + ": unsupported depth pixel format " + std::to_string(mode.getPixelFormat()));
  d->camera = CameraModel::from_fov(mode.getResolutionX(), mode.getResolutionY(), d->depth.getHorizontalFieldOfView());
  fps_ = mode.getFps() > 0 ? mode.getFps() : 30;
  d->assembler = OniFrameAssembler(fps_);
  open_colour(*d, mode);
  d->file = d->device.isFile();
  if (d->file) {
    openni::PlaybackControl* pb = d->device.getPlaybackControl();
    pb->setRepeatEnabled(cfg_.loop);
    d->file_frames = pb->getNumberOfFrames(d->depth);
  }
  dev_ = std::move(d);
}

// The colour stream, registered to depth by the device (IMAGE_REGISTRATION_DEPTH_TO_COLOR: the
// depth image is warped into the colour camera, so one camera model serves both), in depth's size
// and rate. Without it (no colour sensor, no mode of depth's size, no hardware registration) the
// source delivers depth alone and colour_note() says why.
void OpenNI2Source::open_colour(Device& d, const openni::VideoMode& depth_mode) {
  const openni::SensorInfo* info = d.device.getSensorInfo(openni::SENSOR_COLOR);
  auto none = [&](const std::string& why) {
    std::lock_guard lock(mutex_);
    colour_note_ = why;
  };
  if (!info) return none("the device has no colour camera");
  const std::optional<openni::VideoMode> m = colour_mode_for(*info, depth_mode);
  if (!m)
    return none("no colour mode of the depth's " + std::to_string(depth_mode.getResolutionX()) + "x" +
                std::to_string(depth_mode.getResolutionY()) + " in RGB888, YUV422 or YUYV");
  if (!d.device.isFile()) {
    if (!d.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR))
      return none("the device cannot register depth to colour (IMAGE_REGISTRATION_DEPTH_TO_COLOR)");
    if (d.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) != openni::STATUS_OK)
      return none(std::string("registering depth to colour failed: ") + openni::OpenNI::getExtendedError());
    d.device.setDepthColorSyncEnabled(true);  // best effort: the pairer matches timestamps either way
  }
  if (d.colour.create(d.device, openni::SENSOR_COLOR) != openni::STATUS_OK || d.colour.setVideoMode(*m) != openni::STATUS_OK ||
      d.colour.start() != openni::STATUS_OK)
    return none(std::string("the colour stream does not start: ") + openni::OpenNI::getExtendedError());
  d.has_colour = true;
  none("");
}

bool OpenNI2Source::set_auto_exposure(bool enabled) {
  if (!dev_ || !dev_->has_colour) return false;
  openni::CameraSettings* cs = dev_->colour.getCameraSettings();
  return cs && cs->setAutoExposureEnabled(enabled) == openni::STATUS_OK && cs->setAutoWhiteBalanceEnabled(enabled) == openni::STATUS_OK;
}

std::string OpenNI2Source::colour_note() const {
  std::lock_guard lock(mutex_);
  return colour_note_;
}

void OpenNI2Source::restart() {
  open();
  const SourceStatus s = status();
  if (s.state == SourceState::failed) throw InputError("openni2:" + uri_, s.reason);
}

bool OpenNI2Source::next(SensorFrame& out) {
  if (status().state != SourceState::running || !dev_) return false;
  Device& d = *dev_;
  if (d.file && !cfg_.loop && d.file_frames > 0 && d.delivered >= d.file_frames) {
    dev_.reset();
    std::lock_guard lock(mutex_);
    status_.state = SourceState::ended;
    status_.reason = "the recording " + uri_ + " ended after its " + std::to_string(d.file_frames) + " frames";
    return false;
  }
  const int timeout_ms = static_cast<int>(cfg_.frame_timeout_s * 1000);
  bool got = false;
  try {
    got = d.assembler.next(d.streams, timeout_ms, out);
  } catch (const std::invalid_argument& e) {
    std::lock_guard lock(mutex_);
    status_.last_error = "openni2:" + uri_ + ": " + e.what();
    ++status_.bad_frames;
    throw InputError("openni2:" + uri_, e.what());
  }
  if (!got) {
    fail("openni2:" + uri_ + ": no depth frame for " + std::to_string(cfg_.frame_timeout_s) + " s (unplugged?)");
    return false;
  }
  if (!d.assembler.colour_error().empty()) {
    std::lock_guard lock(mutex_);
    status_.last_error = "openni2:" + uri_ + ": colour: " + d.assembler.colour_error();
  }
  ++d.delivered;
  const int w = out.depth.width, h = out.depth.height;
  out.camera = d.camera;
  if (out.camera.width != w || out.camera.height != h) out.camera = CameraModel::from_fov(w, h, d.depth.getHorizontalFieldOfView());
  out.T_table_camera.reset();
  out.ir = {};
  std::lock_guard lock(mutex_);
  ++status_.frames;
  return true;
}

SourceStatus OpenNI2Source::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

double OpenNI2Source::frame_rate_hz() const { return fps_; }

}  // namespace flowput::sensor
