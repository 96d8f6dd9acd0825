#include "cli/preview.hpp"

#include "cli/commands.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <optional>
#include <stdexcept>

#include "core/error.hpp"
#include "io/bop_scene.hpp"

namespace flowput {
namespace {

namespace fs = std::filesystem;

constexpr int kPanelWidth = 320;  // pixels a panel
constexpr int kHeader = 22;       // pixels of the text strip above each row
constexpr int kMaxSheetRows = 12;
const cv::Scalar kWhite(255, 255, 255);

const char* kUsage =
    "usage: flowput preview DIR --out FILE.png [--video FILE.mp4] [--every N]\n"
    "  DIR          a BOP scene folder (scene_camera.json, depth/, rgb/, ...)\n"
    "  --out FILE   contact sheet PNG: a few frames, depth | rgb | ir | ground truth\n"
    "  --video FILE also an MP4 of all frames in the same layout\n"
    "  --every N    use every N-th frame (sheet and video)\n";

struct Options {
  fs::path dir, out, video;
  int every = 0;  // 0 = not given
};

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

Options parse(const std::vector<std::string>& args) {
  Options o;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> const std::string& {
      if (i + 1 >= args.size()) throw UsageError(a + " needs a value");
      return args[++i];
    };
    if (a == "--out") {
      o.out = value();
    } else if (a == "--video") {
      o.video = value();
    } else if (a == "--every") {
      const std::string& v = value();
      try {
        size_t used = 0;
        o.every = std::stoi(v, &used);
        if (used != v.size() || o.every < 1) throw std::invalid_argument(v);
      } catch (const std::exception&) {
        throw UsageError("--every needs a positive integer, got '" + v + "'");
      }
    } else if (!a.empty() && a[0] == '-') {
      throw UsageError("unknown option " + a);
    } else if (o.dir.empty()) {
      o.dir = a;
    } else {
      throw UsageError("more than one DIR given ('" + o.dir.string() + "', '" + a + "')");
    }
  }
  if (o.dir.empty()) throw UsageError("no scene DIR given");
  if (o.out.empty()) throw UsageError("--out FILE.png is required");
  return o;
}

// ---------------------------------------------------------------------------------------------
// FlowPut images → cv::Mat (BGR for display), here at the edge.

cv::Mat to_bgr(const ColorImage& c) {
  cv::Mat m(c.height, c.width, CV_8UC3);
  for (int y = 0; y < c.height; ++y)
    for (int x = 0; x < c.width; ++x) {
      const Rgb8 p = c.at(x, y);
      m.at<cv::Vec3b>(y, x) = {p.b, p.g, p.r};
    }
  return m;
}

// The q-quantile (0..1) of a sample, by partial sort.
template <typename T>
T quantile(std::vector<T> v, double q) {
  if (v.empty()) return T{};
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + static_cast<ptrdiff_t>(k), v.end());
  return v[k];
}

struct DepthRange {
  float lo = 0, hi = 1;  // metres
};

// One fixed range for the whole preview, so that colours mean the same depth in every row.
DepthRange scene_depth_range(const BopScene& scene) {
  std::vector<float> sample;
  const size_t n = scene.num_frames(), frames = std::min<size_t>(n, 8);
  for (size_t k = 0; k < frames; ++k) {
    const BopFrame f = scene.read_frame(frames > 1 ? k * (n - 1) / (frames - 1) : 0);
    for (size_t i = 0; i < f.depth.size(); i += 7)
      if (f.depth.data[i] > 0) sample.push_back(f.depth.data[i]);
  }
  DepthRange r;
  if (sample.empty()) return r;
  // The far end just behind the most common depth (the table, for a tabletop scene), so that the
  // few centimetres of the objects get most of the colour map; farther (the floor) saturates.
  r.lo = quantile(sample, 0.005);
  r.hi = std::min(quantile(sample, 0.995), quantile(sample, 0.5) + 0.03f);
  if (r.hi - r.lo < 0.01f) r.hi = r.lo + 0.01f;
  return r;
}

cv::Mat blank_panel(cv::Size size, const std::string& text) {
  cv::Mat m(size, CV_8UC3, cv::Scalar(40, 40, 40));
  cv::putText(m, text, {10, size.height / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(160, 160, 160), 1, cv::LINE_AA);
  return m;
}

void title(cv::Mat& panel, const std::string& text) {
  cv::putText(panel, text, {5, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(panel, text, {5, 15}, cv::FONT_HERSHEY_SIMPLEX, 0.45, kWhite, 1, cv::LINE_AA);
}

std::string metres(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f m", static_cast<double>(v));
  return buf;
}

cv::Mat depth_panel(const DepthImage& d, DepthRange r, cv::Size size) {
  if (d.empty()) return blank_panel(size, "no depth");
  cv::Mat u8(d.height, d.width, CV_8UC1), valid(d.height, d.width, CV_8UC1);
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) {
      const float z = d.at(x, y);
      const float t = std::clamp((z - r.lo) / (r.hi - r.lo), 0.0f, 1.0f);
      u8.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::lround(t * 255));
      valid.at<std::uint8_t>(y, x) = z > 0 ? 255 : 0;
    }
  cv::Mat colour;
  cv::applyColorMap(u8, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), valid == 0);  // invalid depth is black
  cv::Mat panel;
  cv::resize(colour, panel, size, 0, 0, cv::INTER_NEAREST);
  // Scale bar: the colour map from lo to hi, labelled.
  const int bw = std::min(120, size.width - 20), bh = 8, bx = 10, by = size.height - 22;
  cv::Mat ramp(1, bw, CV_8UC1);
  for (int x = 0; x < bw; ++x) ramp.at<std::uint8_t>(0, x) = static_cast<std::uint8_t>(x * 255 / std::max(1, bw - 1));
  cv::Mat ramp_colour;
  cv::applyColorMap(ramp, ramp_colour, cv::COLORMAP_TURBO);
  cv::resize(ramp_colour, ramp_colour, {bw, bh}, 0, 0, cv::INTER_NEAREST);
  ramp_colour.copyTo(panel(cv::Rect(bx, by, bw, bh)));
  cv::rectangle(panel, cv::Rect(bx - 1, by - 1, bw + 2, bh + 2), kWhite, 1);
  const std::string label = metres(r.lo) + " .. " + metres(r.hi);
  cv::putText(panel, label, {bx, by + bh + 11}, cv::FONT_HERSHEY_SIMPLEX, 0.38, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(panel, label, {bx, by + bh + 11}, cv::FONT_HERSHEY_SIMPLEX, 0.38, kWhite, 1, cv::LINE_AA);
  return panel;
}

// IR normalised per frame to its 1st–99th percentile (IR amplitude has no absolute meaning).
cv::Mat ir_grey(const IrImage& ir) {
  std::vector<std::uint16_t> sample;
  for (size_t i = 0; i < ir.size(); i += 5) sample.push_back(ir.data[i]);
  const double lo = quantile(sample, 0.01), hi = std::max(lo + 1, static_cast<double>(quantile(sample, 0.99)));
  cv::Mat m(ir.height, ir.width, CV_8UC1);
  for (int y = 0; y < ir.height; ++y)
    for (int x = 0; x < ir.width; ++x)
      m.at<std::uint8_t>(y, x) = cv::saturate_cast<std::uint8_t>((ir.at(x, y) - lo) * 255.0 / (hi - lo));
  cv::Mat bgr;
  cv::cvtColor(m, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

cv::Mat fit(const cv::Mat& m, cv::Size size) {
  cv::Mat out;
  cv::resize(m, out, size, 0, 0, m.cols > size.width ? cv::INTER_AREA : cv::INTER_NEAREST);
  return out;
}

cv::Scalar instance_colour(int id) {
  // A fixed, well-spread hue per id (golden-angle steps), full saturation.
  cv::Mat hsv(1, 1, CV_8UC3, cv::Scalar((id * 137) % 180, 220, 255)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  const cv::Vec3b c = bgr.at<cv::Vec3b>(0, 0);
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}

std::string object_name(const BopSceneInfo& info, int obj_id) {
  const BopObjectModel* o = info.find_object(obj_id);
  if (o && !o->name.empty()) return o->name;
  return "obj " + std::to_string(obj_id);
}

void label(cv::Mat& panel, const std::string& text, cv::Point at, const cv::Scalar& colour) {
  at.x = std::clamp(at.x, 2, std::max(2, panel.cols - 60));
  at.y = std::clamp(at.y, 12, panel.rows - 4);
  cv::putText(panel, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
  cv::putText(panel, text, at, cv::FONT_HERSHEY_SIMPLEX, 0.42, colour, 1, cv::LINE_AA);
}

cv::Mat gt_panel(const BopFrame& f, const BopSceneInfo& info, cv::Size size) {
  const CameraModel& cam = f.camera;
  if (cam.width <= 0) return blank_panel(size, "no camera");
  // Base at the depth camera's resolution: the ground truth lives in its pixels.
  cv::Mat base;
  if (!f.rgb.empty() && !info.color_camera)
    base = to_bgr(f.rgb);
  else if (!f.ir.empty())
    base = ir_grey(f.ir);
  else
    base = cv::Mat(cam.height, cam.width, CV_8UC3, cv::Scalar(60, 60, 60));
  if (!f.hand_mask.empty()) {
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x)
        if (f.hand_mask.at(x, y)) {
          cv::Vec3b& p = base.at<cv::Vec3b>(y, x);
          p = cv::Vec3b(static_cast<std::uint8_t>((p[0] + 255) / 2), static_cast<std::uint8_t>(p[1] / 2),
                        static_cast<std::uint8_t>((p[2] + 255) / 2));  // magenta tint
        }
  }
  cv::Mat panel = fit(base, size);
  const double sx = static_cast<double>(size.width) / cam.width, sy = static_cast<double>(size.height) / cam.height;
  auto to_panel = [&](const Eigen::Vector2d& uv) {
    return cv::Point(static_cast<int>(std::lround((uv.x() + 0.5) * sx - 0.5)), static_cast<int>(std::lround((uv.y() + 0.5) * sy - 0.5)));
  };

  std::map<int, const BopObjectGt*> by_instance;
  for (const BopObjectGt& g : f.gt)
    if (g.instance_id) by_instance[g.instance_id] = &g;

  if (!f.instances.empty()) {
    std::map<int, int> ids;
    for (auto v : f.instances.data)
      if (v) ++ids[v];
    const cv::Mat labels(f.instances.height, f.instances.width, CV_16UC1, const_cast<std::uint16_t*>(f.instances.data.data()));
    for (const auto& [id, count] : ids) {
      std::vector<std::vector<cv::Point>> contours;
      cv::Mat mask = labels == id;
      cv::findContours(mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
      cv::Point top(panel.cols, panel.rows);
      for (auto& c : contours)
        for (cv::Point& p : c) {
          p = to_panel({p.x, p.y});
          if (p.y < top.y) top = p;
        }
      const cv::Scalar colour = instance_colour(id);
      cv::polylines(panel, contours, true, colour, 2, cv::LINE_AA);
      const auto it = by_instance.find(id);
      label(panel, it != by_instance.end() ? object_name(info, it->second->obj_id) : "#" + std::to_string(id), top + cv::Point(0, -4),
            colour);
    }
  } else {
    for (size_t k = 0; k < f.gt_info.size() && k < f.gt.size(); ++k) {
      const BopObjectInfo& oi = f.gt_info[k];
      const std::array<int, 4>& b = oi.bbox_visib[2] > 0 ? oi.bbox_visib : oi.bbox_obj;
      if (b[2] <= 0 || b[3] <= 0) continue;
      const cv::Scalar colour = instance_colour(f.gt[k].instance_id ? f.gt[k].instance_id : f.gt[k].obj_id);
      const cv::Point p0 = to_panel({b[0], b[1]}), p1 = to_panel({b[0] + b[2] - 1, b[1] + b[3] - 1});
      cv::rectangle(panel, p0, p1, colour, 2, cv::LINE_AA);
      label(panel, object_name(info, f.gt[k].obj_id), p0 + cv::Point(0, -4), colour);
    }
  }
  // Object axes (3 cm): x red, y green, z blue, from the annotated pose.
  for (const BopObjectGt& g : f.gt) {
    const auto o = cam.project(g.T_camera_object.translation().cast<double>());
    if (!o) continue;
    const cv::Scalar axis_colour[3] = {{0, 0, 255}, {0, 255, 0}, {255, 0, 0}};
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3f tip = g.T_camera_object * (0.03f * Eigen::Vector3f::Unit(a));
      if (const auto t = cam.project(tip.cast<double>())) cv::line(panel, to_panel(*o), to_panel(*t), axis_colour[a], 1, cv::LINE_AA);
    }
  }
  // Touch contacts: the table-frame point through the depth camera.
  for (const TouchContactGt& c : f.contacts) {
    const Eigen::Vector3f p = info.T_camera_table * c.point_table;
    const auto uv = cam.project(p.cast<double>());
    if (!uv) continue;
    const cv::Point q = to_panel(*uv);
    if (c.touching) {
      cv::circle(panel, q, 6, cv::Scalar(0, 0, 0), -1, cv::LINE_AA);
      cv::circle(panel, q, 5, cv::Scalar(40, 40, 255), -1, cv::LINE_AA);
    } else {
      cv::circle(panel, q, 6, cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
      cv::circle(panel, q, 6, cv::Scalar(0, 230, 255), 1, cv::LINE_AA);
    }
  }
  return panel;
}

// One frame: a text strip, then depth | rgb | ir | gt.
cv::Mat frame_row(const BopFrame& f, const BopSceneInfo& info, DepthRange range, cv::Size panel) {
  std::vector<cv::Mat> panels;
  panels.push_back(depth_panel(f.depth, range, panel));
  panels.push_back(f.rgb.empty() ? blank_panel(panel, "no rgb") : fit(to_bgr(f.rgb), panel));
  panels.push_back(f.ir.empty() ? blank_panel(panel, "no ir") : fit(ir_grey(f.ir), panel));
  panels.push_back(gt_panel(f, info, panel));
  const char* titles[4] = {"depth", "rgb", "ir", "ground truth"};
  for (int i = 0; i < 4; ++i) title(panels[static_cast<size_t>(i)], titles[i]);
  cv::Mat row;
  cv::hconcat(panels, row);
  cv::Mat header(kHeader, row.cols, CV_8UC3, cv::Scalar(25, 25, 25));
  int touching = 0;
  for (const TouchContactGt& c : f.contacts) touching += c.touching;
  char text[160];
  std::snprintf(text, sizeof text, "frame %06d   t = %.3f s   %zu objects   %zu contacts (%d touching)", f.image_id, f.timestamp_s,
                f.gt.size(), f.contacts.size(), touching);
  cv::putText(header, text, {6, 16}, cv::FONT_HERSHEY_SIMPLEX, 0.5, kWhite, 1, cv::LINE_AA);
  cv::Mat out;
  cv::vconcat(header, row, out);
  return out;
}

cv::Size panel_size(const BopSceneInfo& info) {
  const CameraModel& c = info.depth_camera;
  if (c.width <= 0 || c.height <= 0) return {kPanelWidth, kPanelWidth * 3 / 4};
  const int h = static_cast<int>(std::lround(static_cast<double>(kPanelWidth) * c.height / c.width));
  return {kPanelWidth, std::max(2, h + (h % 2))};  // even: some video codecs need it
}

std::vector<size_t> sheet_frames(size_t n, int every) {
  std::vector<size_t> candidates;
  if (every > 0) {
    for (size_t i = 0; i < n; i += static_cast<size_t>(every)) candidates.push_back(i);
  } else {
    for (size_t i = 0; i < n; ++i) candidates.push_back(i);
  }
  const size_t rows = std::min(candidates.size(), every > 0 ? static_cast<size_t>(kMaxSheetRows) : size_t{4});
  std::vector<size_t> out;
  for (size_t r = 0; r < rows; ++r)
    out.push_back(candidates[rows > 1 ? r * (candidates.size() - 1) / (rows - 1) : 0]);
  return out;
}

void write_video(const BopScene& scene, const Options& o, DepthRange range, cv::Size panel) {
  if (!o.video.parent_path().empty() && !fs::is_directory(o.video.parent_path()))
    throw InputError(o.video.string(), "the folder " + o.video.parent_path().string() + " does not exist");
  const int every = std::max(1, o.every);
  const size_t n = scene.num_frames();
  const double fps = scene.info().frame_rate_hz / every;
  cv::Size frame_size(4 * panel.width, panel.height + kHeader);
  cv::VideoWriter writer;
  for (const char* fourcc : {"mp4v", "avc1"}) {
    writer.open(o.video.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]), fps,
                frame_size);
    if (writer.isOpened()) break;
  }
  if (!writer.isOpened())
    throw InputError(o.video.string(), "cannot open an FFmpeg video writer with codec mp4v or avc1 (is the extension .mp4? is OpenCV built with FFmpeg?)");
  const size_t total = (n + static_cast<size_t>(every) - 1) / static_cast<size_t>(every);
  size_t done = 0;
  for (size_t i = 0; i < n; i += static_cast<size_t>(every)) {
    const cv::Mat row = frame_row(scene.read_frame(i), scene.info(), range, panel);
    writer.write(row);
    ++done;
    if (done % 10 == 0 || done == total) std::cerr << "preview: frame " << done << "/" << total << "\n";
  }
  writer.release();
  if (!fs::exists(o.video) || fs::file_size(o.video) == 0) throw InputError(o.video.string(), "the video writer produced no file");
}

}  // namespace

int run_preview(const std::vector<std::string>& args) {
  if (std::find(args.begin(), args.end(), "--help") != args.end() || std::find(args.begin(), args.end(), "-h") != args.end()) {
    std::cout << kUsage;
    return 0;
  }
  Options o;
  try {
    o = parse(args);
  } catch (const UsageError& e) {
    std::cerr << "flowput preview: " << e.what() << "\n" << kUsage;
    return 2;
  }
  try {
    const BopScene scene = BopScene::open(o.dir);
    if (scene.num_frames() == 0) throw InputError(o.dir.string(), "the scene has no frames");
    const cv::Size panel = panel_size(scene.info());
    const DepthRange range = scene_depth_range(scene);

    std::vector<cv::Mat> rows;
    char title_text[256];
    const std::string scenario = scene.info().scenario.empty() ? "(none)" : "'" + scene.info().scenario + "'";
    std::snprintf(title_text, sizeof title_text, "%s   scenario %s   %zu frames at %.1f Hz   depth %.2f..%.2f m",
                  o.dir.filename().string().c_str(), scenario.c_str(), scene.num_frames(), scene.info().frame_rate_hz,
                  static_cast<double>(range.lo), static_cast<double>(range.hi));
    cv::Mat title_strip(28, 4 * panel.width, CV_8UC3, cv::Scalar(0, 0, 0));
    cv::putText(title_strip, title_text, {6, 19}, cv::FONT_HERSHEY_SIMPLEX, 0.55, kWhite, 1, cv::LINE_AA);
    rows.push_back(title_strip);
    for (size_t i : sheet_frames(scene.num_frames(), o.every)) rows.push_back(frame_row(scene.read_frame(i), scene.info(), range, panel));
    cv::Mat sheet;
    cv::vconcat(rows, sheet);
    bool ok = false;
    try {
      ok = cv::imwrite(o.out.string(), sheet);
    } catch (const cv::Exception& e) {
      throw InputError(o.out.string(), std::string("cannot write the contact sheet: ") + e.what());
    }
    if (!ok) throw InputError(o.out.string(), "cannot write the contact sheet (does the folder exist? is the extension an image format?)");
    std::cerr << "preview: wrote " << o.out.string() << " (" << rows.size() - 1 << " frames)\n";

    if (!o.video.empty()) {
      write_video(scene, o, range, panel);
      std::cerr << "preview: wrote " << o.video.string() << "\n";
    }
    return 0;
  } catch (const InputError& e) {
    std::cerr << "flowput preview: " << e.what() << "\n";
  } catch (const std::exception& e) {
    std::cerr << "flowput preview: " << e.what() << "\n";
  }
  return 1;
}

namespace cli {
FLOWPUT_COMMAND(preview, "preview", "preview DIR --out FILE.png [--video FILE.mp4]", "contact sheet (and video) of a scene", 20,
                run_preview);
}  // namespace cli

}  // namespace flowput
