#pragma once
// A real depth camera (Kinect, Xtion, Orbbec Astra; Kinect v2 through its OpenNI2 driver) or an
// .oni recording, through OpenNI2. Built when libopenni2 is found (FLOWPUT_WITH_OPENNI2,
// FLOWPUT_HAVE_OPENNI2 defined for users of the sensor target).
//
// Depth in metres; colour and IR as the URI's streams= option asks (openni2_streams.hpp):
//   openni2:URI                   depth, colour where offered, IR where offered alongside colour;
//   openni2:URI?streams=depth,ir  exactly the listed streams, each required (the source fails
//                                 naming the one that does not start).
// Colour is delivered where the device registers depth to colour in its hardware
// (IMAGE_REGISTRATION_DEPTH_TO_COLOR, e.g. the PS1080 of the Xtion PRO Live and Carmine; the
// Kinect v1 through libfreenect's driver; the Kinect v2 through libfreenect2's, which maps colour
// into depth), as the colour image of depth's size taken with each depth frame (nearest device
// timestamp within half a frame; openni2_frames.hpp). IR is the depth sensor's own image
// (GRAY16 or GRAY8, the device's values) of depth's size, paired the same way. The PS1080 and
// the Orbbec Astra do not stream IR while colour streams: by default they deliver depth and
// colour and ir_note() names the refusal; streams=depth,ir gives depth and IR. What is not
// delivered has its reason in colour_note() / ir_note() (there is no software registration: the
// calibration file holds one camera model, the depth camera's). The intrinsics come from the
// device's field of view (an undistorted pinhole; use a calibration for better), the table's pose
// is not known (the caller fits the table plane). A device that cannot be opened does not throw: the source is `failed`
// with a reason naming the URI and OpenNI's own message, so a server can keep serving and retry
// with restart(). Frames that stop for longer than frame_timeout_s fail the source the same way.
// An .oni file ends after its last frame (or loops). The first frame delivered is the first with
// every stream that is open (up to startup_s of depth frames are held back for it), so that a
// recording's first frame says which streams it has.
//
// Thread safety: next() and restart() from one thread; status() from any.
#include <memory>
#include <mutex>
#include <string>

#include "sensor/frame_source.hpp"
#include "sensor/openni2_streams.hpp"

namespace flowput::sensor {

struct OpenNI2SourceConfig {
  double frame_timeout_s = 2.0;  // seconds without a frame before the source is failed
  bool loop = false;             // .oni files: start over after the last frame
  double startup_s = 2.0;        // seconds of depth frames held back at the start until colour and IR have come
};

class OpenNI2Source final : public FrameSource {
 public:
  // uri: a device URI as OpenNI2 lists it, "" or "any" for the first device, or an .oni file,
  // with ?streams=LIST after it or not. Throws InputError for an option it does not know.
  explicit OpenNI2Source(std::string uri, OpenNI2SourceConfig cfg = {});
  ~OpenNI2Source() override;

  bool next(SensorFrame& out) override;
  void restart() override;
  SourceStatus status() const override;
  std::string describe() const override { return "openni2:" + uri_; }
  double frame_rate_hz() const override;
  // The colour camera's auto-exposure and auto white balance (OpenNI2's CameraSettings); false
  // when there is no colour stream or the device refuses.
  bool set_auto_exposure(bool enabled);
  // Why there is no colour / no IR ("" when there is, or it was not asked for).
  std::string colour_note() const;
  std::string ir_note() const;

 private:
  struct Device;
  void open();  // sets status_; never throws
  void fail(const std::string& reason);
  std::string uri_;
  OniSpec spec_;  // uri_ parsed: the device and the streams asked for
  OpenNI2SourceConfig cfg_;
  std::unique_ptr<Device> dev_;
  mutable std::mutex mutex_;  // guards status_
  SourceStatus status_;
  std::string colour_note_, ir_note_;  // guarded by mutex_
  double fps_ = 30;
};

}  // namespace flowput::sensor
