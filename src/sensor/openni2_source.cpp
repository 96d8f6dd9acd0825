#include "sensor/openni2_source.hpp"

#include <OpenNI.h>

#include "core/error.hpp"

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
}  // namespace

struct OpenNI2Source::Device {
  openni::Device device;
  openni::VideoStream depth;
  openni::VideoFrameRef frame;
  CameraModel camera;
  bool file = false;
  int file_frames = 0;
  std::int64_t delivered = 0;
  std::uint64_t first_timestamp_us = 0;
  ~Device() {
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
  d->file = d->device.isFile();
  if (d->file) {
    openni::PlaybackControl* pb = d->device.getPlaybackControl();
    pb->setRepeatEnabled(cfg_.loop);
    d->file_frames = pb->getNumberOfFrames(d->depth);
  }
  dev_ = std::move(d);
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
  openni::VideoStream* streams[] = {&d.depth};
  int ready = -1;
  const int timeout_ms = static_cast<int>(cfg_.frame_timeout_s * 1000);
  if (openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms) != openni::STATUS_OK) {
    fail("openni2:" + uri_ + ": no depth frame for " + std::to_string(cfg_.frame_timeout_s) + " s (unplugged?)");
    return false;
  }
  if (d.depth.readFrame(&d.frame) != openni::STATUS_OK || !d.frame.isValid()) {
    const std::string what = std::string("a depth frame could not be read: ") + openni::OpenNI::getExtendedError();
    std::lock_guard lock(mutex_);
    status_.last_error = "openni2:" + uri_ + ": " + what;
    ++status_.bad_frames;
    throw InputError("openni2:" + uri_, what);
  }
  const int w = d.frame.getWidth(), h = d.frame.getHeight();
  const double scale = d.frame.getVideoMode().getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM ? 1e-4 : 1e-3;
  if (out.depth.width != w || out.depth.height != h) out.depth = DepthImage(w, h);
  const auto* base = static_cast<const std::uint8_t*>(d.frame.getData());
  for (int y = 0; y < h; ++y) {
    const auto* row = reinterpret_cast<const openni::DepthPixel*>(base + static_cast<size_t>(y) * d.frame.getStrideInBytes());
    for (int x = 0; x < w; ++x) out.depth.at(x, y) = static_cast<float>(row[x] * scale);
  }
  if (d.delivered == 0) d.first_timestamp_us = d.frame.getTimestamp();
  out.index = d.delivered++;
  out.timestamp_s = static_cast<double>(d.frame.getTimestamp() - d.first_timestamp_us) * 1e-6;
  out.camera = d.camera;
  if (out.camera.width != w || out.camera.height != h) out.camera = CameraModel::from_fov(w, h, d.depth.getHorizontalFieldOfView());
  out.T_table_camera.reset();
  out.color = {};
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
