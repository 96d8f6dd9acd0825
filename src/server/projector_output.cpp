#include "server/projector_output.hpp"
#include "server/thread_priority.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <chrono>
#include <filesystem>
#include <future>

#include "core/error.hpp"
#include "sensor/sim_source.hpp"
#include "server/runtime.hpp"

namespace flowput::server {

namespace fs = std::filesystem;

namespace {
cv::Mat to_bgr(const ColorImage& img) {
  cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<Rgb8*>(img.data.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}
bool is_video(const std::string& t) {
  const std::string ext = fs::path(t).extension().string();
  return ext == ".mp4" || ext == ".avi" || ext == ".mkv";
}
}  // namespace

ProjectorOutput::ProjectorOutput(Runtime& rt, const CameraModel& projector, const Pose& T_table_projector, ProjectorOutputConfig cfg)
    : rt_(rt), cfg_(std::move(cfg)) {
  const std::string where = "--render " + cfg_.target;
  if (cfg_.target.empty()) throw InputError(where, "no target: give out.mp4, a directory or window:NAME");
  if (!(cfg_.fps > 0 && cfg_.fps <= 240)) throw InputError(where, "the frame rate must be 0..240 frames/s");
  if (cfg_.target.rfind("window:", 0) != 0 && !is_video(cfg_.target)) {
    std::error_code ec;
    fs::create_directories(cfg_.target, ec);
    if (!fs::is_directory(cfg_.target)) throw InputError(where, "cannot create the directory (" + ec.message() + ")");
  }
  std::promise<std::string> ready;
  auto started = ready.get_future();
  thread_ = std::thread([this, projector, T_table_projector, p = std::move(ready)]() mutable {
    (void)set_this_thread_nice(cfg_.nice);  // best effort: without it the thread runs as the others
    render::RendererConfig rc;
    const bool window = cfg_.target.rfind("window:", 0) == 0;
    rc.backend = window ? "window" : cfg_.backend;
    if (window) rc.monitor = cfg_.target.substr(7);
    rc.latency_s = cfg_.latency_s;
    rc.predict = cfg_.latency_s > 0;
    render::Renderer::Created made;
    try {
      made = render::Renderer::create(projector, T_table_projector, rc);
    } catch (const std::exception& e) {
      made.error = e.what();
    }
    if (!made) {
      p.set_value("the renderer cannot start: " + made.error);
      return;
    }
    std::unique_ptr<render::Renderer> renderer = std::move(made.renderer);
    cv::VideoWriter writer;
    if (is_video(cfg_.target)) {
      const cv::Size size(projector.width, projector.height);
      for (const char* cc : {"mp4v", "avc1", "MJPG"}) {
        writer.open(cfg_.target, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(cc[0], cc[1], cc[2], cc[3]), cfg_.fps, size);
        if (writer.isOpened()) break;
      }
      if (!writer.isOpened()) {
        p.set_value("cannot open an FFmpeg video writer (mp4v, avc1 or MJPG) for it");
        return;
      }
    }
    description_ = renderer->description();
    p.set_value("");
    const auto period = std::chrono::duration<double>(1.0 / cfg_.fps);
    auto next = std::chrono::steady_clock::now();
    sensor::SimSource* sim = cfg_.feed_sim ? rt_.sim_source() : nullptr;
    while (!stop_) {
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      renderer->render(rt_.render_scene());
      if (writer.isOpened() || !window || sim) {
        const ColorImage img = renderer->read_rgb();
        if (sim) sim->set_projector_image(img);
        if (writer.isOpened()) writer.write(to_bgr(img));
        else if (!window) {
          char name[32];
          std::snprintf(name, sizeof name, "frame_%06ld.png", frames_.load());
          cv::imwrite((fs::path(cfg_.target) / name).string(), to_bgr(img));
        }
      }
      ++frames_;
      std::this_thread::sleep_until(next);
      if (std::chrono::steady_clock::now() > next + period * 4) next = std::chrono::steady_clock::now();  // fell behind: do not race
    }
    if (sim) sim->set_projector_image(ColorImage());
  });
  const std::string error = started.get();
  if (!error.empty()) {
    thread_.join();
    throw InputError(where, error);
  }
}

ProjectorOutput::~ProjectorOutput() { stop(); }

void ProjectorOutput::stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

}  // namespace flowput::server
