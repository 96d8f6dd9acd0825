#include "sensor/openni2_source.hpp"

#include <OpenNI.h>

#include "core/error.hpp"
#include "sensor/openni2_frames.hpp"
#include "sensor/openni2_streams.hpp"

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

// A mode of `kind` for a depth mode: the same size, the same rate where there is one, `preferred`
// among those of that rate.
std::optional<openni::VideoMode> mode_for(const openni::SensorInfo& info, const openni::VideoMode& depth, OniFrameKind kind,
                                          OniPixelFormat preferred) {
  const auto& modes = info.getSupportedVideoModes();
  std::optional<openni::VideoMode> best;
  for (int k = 0; k < modes.getSize(); ++k) {
    const openni::VideoMode& m = modes[k];
    const auto fmt = oni_pixel_format(m.getPixelFormat());
    if (!fmt || kind_of(*fmt) != kind) continue;
    if (m.getResolutionX() != depth.getResolutionX() || m.getResolutionY() != depth.getResolutionY()) continue;
    if (!best || (m.getFps() == depth.getFps() && best->getFps() != depth.getFps()) ||
        (*fmt == preferred && m.getFps() == best->getFps()))
      best = m;
  }
  return best;
}

std::string size_of(const openni::VideoMode& m) { return std::to_string(m.getResolutionX()) + "x" + std::to_string(m.getResolutionY()); }
}  // namespace

namespace {
// OpenNI2's streams behind the assembler's interface.
class OpenNIStreams final : public OniStreams {
 public:
  OpenNIStreams(openni::VideoStream& depth, openni::VideoStream& colour, openni::VideoStream& ir, const bool& has_colour,
                const bool& has_ir)
      : depth_(depth), colour_(colour), ir_(ir), has_colour_(has_colour), has_ir_(has_ir) {}
  std::optional<OniFrameView> next_depth(int timeout_ms) override {
    if (!wait(depth_, timeout_ms)) return std::nullopt;
    if (depth_.readFrame(&depth_frame_) != openni::STATUS_OK || !depth_frame_.isValid())
      throw std::invalid_argument(std::string("a depth frame could not be read: ") + openni::OpenNI::getExtendedError());
    return view_of(depth_frame_);
  }
  std::optional<OniFrameView> next_colour(int timeout_ms) override { return has_colour_ ? next(colour_, colour_frame_, timeout_ms) : std::nullopt; }
  std::optional<OniFrameView> next_ir(int timeout_ms) override { return has_ir_ ? next(ir_, ir_frame_, timeout_ms) : std::nullopt; }
  bool has_colour() const override { return has_colour_; }
  bool has_ir() const override { return has_ir_; }

 private:
  static bool wait(openni::VideoStream& s, int timeout_ms) {
    openni::VideoStream* streams[] = {&s};
    int ready = -1;
    return openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) == openni::STATUS_OK;
  }
  static std::optional<OniFrameView> next(openni::VideoStream& s, openni::VideoFrameRef& f, int timeout_ms) {
    if (!wait(s, timeout_ms)) return std::nullopt;
    if (s.readFrame(&f) != openni::STATUS_OK || !f.isValid()) return std::nullopt;
    return view_of(f);
  }
  openni::VideoStream& depth_;
  openni::VideoStream& colour_;
  openni::VideoStream& ir_;
  const bool& has_colour_;
  const bool& has_ir_;
  openni::VideoFrameRef depth_frame_, colour_frame_, ir_frame_;
};
}  // namespace

struct OpenNI2Source::Device {
  openni::Device device;
  openni::VideoStream depth, colour, ir;
  bool has_colour = false, has_ir = false;
  OpenNIStreams streams{depth, colour, ir, has_colour, has_ir};
  OniFrameAssembler assembler;
  CameraModel camera;
  bool file = false;
  int file_frames = 0;
  ~Device() {
    if (has_ir) {
      ir.stop();
      ir.destroy();
    }
    if (has_colour) {
      colour.stop();
      colour.destroy();
    }
    depth.stop();
    depth.destroy();
    device.close();
  }
};

namespace {
// The device's colour and IR streams behind open_optional_streams' interface, in depth's size.
class OpenNIOptional final : public OniOptionalStreams {
 public:
  OpenNIOptional(openni::Device& device, openni::VideoStream& colour, openni::VideoStream& ir, const openni::VideoMode& depth)
      : device_(device), colour_(colour), ir_(ir), depth_(depth) {}
  bool has(OniStream s) const override { return device_.getSensorInfo(sensor(s)) != nullptr; }
  std::string start(OniStream s) override { return s == OniStream::colour ? start_colour() : start_ir(); }

 private:
  static openni::SensorType sensor(OniStream s) { return s == OniStream::colour ? openni::SENSOR_COLOR : openni::SENSOR_IR; }
  static std::string start(openni::VideoStream& v, openni::Device& d, openni::SensorType t, const openni::VideoMode& m) {
    if (v.create(d, t) != openni::STATUS_OK || v.setVideoMode(m) != openni::STATUS_OK || v.start() != openni::STATUS_OK) {
      std::string why = openni::OpenNI::getExtendedError();
      v.destroy();
      return why.empty() ? std::string("the device refused to start it") : why;
    }
    return "";
  }
  // Registered to depth by the device (IMAGE_REGISTRATION_DEPTH_TO_COLOR: one camera model
  // serves both); registration is switched off again when colour does not start.
  std::string start_colour() {
    const std::optional<openni::VideoMode> m = mode_for(*device_.getSensorInfo(openni::SENSOR_COLOR), depth_, OniFrameKind::colour, OniPixelFormat::rgb888);
    if (!m) return "no colour mode of the depth's " + size_of(depth_) + " in RGB888, YUV422 or YUYV";
    const bool file = device_.isFile();
    if (!file) {
      if (!device_.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR))
        return "the device cannot register depth to colour (IMAGE_REGISTRATION_DEPTH_TO_COLOR)";
      if (device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) != openni::STATUS_OK)
        return std::string("registering depth to colour failed: ") + openni::OpenNI::getExtendedError();
      device_.setDepthColorSyncEnabled(true);  // best effort: the pairer matches timestamps either way
    }
    const std::string why = start(colour_, device_, openni::SENSOR_COLOR, *m);
    if (why.empty()) return "";
    if (!file) device_.setImageRegistrationMode(openni::IMAGE_REGISTRATION_OFF);  // depth in its own pixels again, as IR's
    return "the colour stream does not start: " + why;
  }
  // The depth sensor's own image: in depth's pixels without registration.
  std::string start_ir() {
    const std::optional<openni::VideoMode> m = mode_for(*device_.getSensorInfo(openni::SENSOR_IR), depth_, OniFrameKind::ir, OniPixelFormat::gray16);
    if (!m) return "no IR mode of the depth's " + size_of(depth_) + " in GRAY16 or GRAY8";
    const std::string why = start(ir_, device_, openni::SENSOR_IR, *m);
    return why.empty() ? "" : "the IR stream does not start: " + why;
  }
  openni::Device& device_;
  openni::VideoStream& colour_;
  openni::VideoStream& ir_;
  const openni::VideoMode& depth_;
};
}  // namespace

OpenNI2Source::OpenNI2Source(std::string uri, OpenNI2SourceConfig cfg) : uri_(std::move(uri)), cfg_(cfg) {
  try {
    spec_ = parse_oni_spec(uri_);
  } catch (const std::invalid_argument& e) {
    throw InputError("openni2:" + uri_, e.what());
  }
  open();
}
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
  const std::string& device = spec_.device;
  const char* uri = device.empty() || device == "any" ? openni::ANY_DEVICE : device.c_str();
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
  OniAssemblerConfig ac;
  ac.fps_hz = fps_;
  ac.startup_s = cfg_.startup_s;
  d->assembler = OniFrameAssembler(ac);
  OpenNIOptional optional(d->device, d->colour, d->ir, mode);
  const OniStreamsOpened opened = open_optional_streams(optional, spec_.streams);
  d->has_colour = opened.colour;
  d->has_ir = opened.ir;
  {
    std::lock_guard lock(mutex_);
    colour_note_ = opened.colour_note;
    ir_note_ = opened.ir_note;
  }
  if (!opened.error.empty()) return fail(where + ": " + opened.error);
  d->file = d->device.isFile();
  if (d->file) {
    openni::PlaybackControl* pb = d->device.getPlaybackControl();
    pb->setRepeatEnabled(cfg_.loop);
    d->file_frames = pb->getNumberOfFrames(d->depth);
  }
  dev_ = std::move(d);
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

std::string OpenNI2Source::ir_note() const {
  std::lock_guard lock(mutex_);
  return ir_note_;
}

void OpenNI2Source::restart() {
  open();
  const SourceStatus s = status();
  if (s.state == SourceState::failed) throw InputError("openni2:" + uri_, s.reason);
}

bool OpenNI2Source::next(SensorFrame& out) {
  if (status().state != SourceState::running || !dev_) return false;
  Device& d = *dev_;
  if (d.file && !cfg_.loop && d.file_frames > 0 && d.assembler.depth_frames() >= d.file_frames) {
    const int frames = d.file_frames;  // d is gone after the reset
    dev_.reset();
    std::lock_guard lock(mutex_);
    status_.state = SourceState::ended;
    status_.reason = "the recording " + uri_ + " ended after its " + std::to_string(frames) + " frames";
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
  if (!d.assembler.ir_error().empty()) {
    std::lock_guard lock(mutex_);
    status_.last_error = "openni2:" + uri_ + ": IR: " + d.assembler.ir_error();
  }
  const int w = out.depth.width, h = out.depth.height;
  out.camera = d.camera;
  if (out.camera.width != w || out.camera.height != h) out.camera = CameraModel::from_fov(w, h, d.depth.getHorizontalFieldOfView());
  out.T_table_camera.reset();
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
