// flowput follow: a partial (one-view) model recognised in the first of a list of unorganised
// clouds and followed through the rest (perception/cloud_recognition.hpp).
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/scene_input.hpp"
#include "core/error.hpp"
#include "io/cloud_io.hpp"
#include "io/mesh_io.hpp"
#include "perception/cloud_recognition.hpp"

namespace flowput::cli {

namespace {

const char* kUsage =
    "usage: flowput follow CLOUD... --model NAME=FILE[:unit] [--out poses.jsonl] [--image top.png]\n"
    "Recognises a one-view model (a mesh of the side of an object one camera saw, e.g. TrackingExpert+'s\n"
    "stanford_bunny_cam.obj) in the first cloud and follows it through the others: desk plane, Euclidean\n"
    "clusters, model -> scene 6-DoF ICP from candidate orientations (recognition) or from the previous\n"
    "pose (tracking, recognition again when that fails).\n"
    "  CLOUD          PLY point clouds (unorganised is fine, normals used when present), camera frame, metres\n"
    "  --model        the model mesh (PLY, STL, OBJ); unit m (default), cm, mm or inch\n"
    "  --out F        one JSON line per cloud (default: stdout): state (recognised / tracked / lost),\n"
    "                 T_camera_object (4x4 row-major, metres, the mesh file's frame), centre_camera,\n"
    "                 inlier_share, inlier_rms_m, unexplained_share, time_ms\n"
    "  --image F      a PNG: each cloud's top view around the object (desk grey, the rest by height)\n"
    "                 with the fitted model's camera-facing samples in red\n";

std::vector<float> row_major(const Pose& T) {
  std::vector<float> m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(r, c));
  return m;
}

// One panel: the cloud seen from above the desk, `half` metres either side of `centre` (camera frame).
cv::Mat top_view_panel(const PointSet& cloud, const perception::CloudScene& scene, const perception::PartialModel& model,
                       const perception::PartialFit* fit, const Eigen::Vector3f& centre, const std::string& title) {
  constexpr int kSize = 400;
  constexpr float kHalf = 0.2f;  // metres
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(255, 255, 255));
  const Pose T_table_camera = scene.T_camera_table.inverse();
  const Eigen::Vector3f c = T_table_camera * centre;
  const auto pixel = [&](const Eigen::Vector3f& q) {
    return cv::Point(static_cast<int>((q.x() - c.x() + kHalf) / (2 * kHalf) * kSize), static_cast<int>((c.y() + kHalf - q.y()) / (2 * kHalf) * kSize));
  };
  // Lowest first, so that the top surfaces are drawn over what lies under them.
  std::vector<Eigen::Vector3f> pts;
  for (const auto& p : cloud.points)
    if (p.allFinite()) pts.push_back(T_table_camera * p);
  std::sort(pts.begin(), pts.end(), [](const auto& a, const auto& b) { return a.z() < b.z(); });
  for (const auto& q : pts) {
    const cv::Point px = pixel(q);
    if (px.x < 0 || px.y < 0 || px.x >= kSize || px.y >= kSize) continue;
    cv::Scalar colour(200, 200, 200);
    if (q.z() > scene.min_height) {
      cv::Mat v(1, 1, CV_8UC1, cv::Scalar(static_cast<int>(std::clamp(q.z() / 0.2f, 0.0f, 1.0f) * 255)));
      cv::Mat rgb;
      cv::applyColorMap(v, rgb, cv::COLORMAP_VIRIDIS);
      const cv::Vec3b b = rgb.at<cv::Vec3b>(0, 0);
      colour = cv::Scalar(b[0], b[1], b[2]);
    }
    cv::circle(img, px, 2, colour, cv::FILLED);
  }
  if (fit && fit->found) {
    const Pose T_table_object = T_table_camera * fit->T_camera_object;
    for (size_t i = 0; i < model.score_points.size(); i += 2) {
      const Eigen::Vector3f p = fit->T_camera_object * model.score_points[i];
      const Eigen::Vector3f n = fit->T_camera_object.linear() * model.score_normals[i];
      if (n.dot(-p) < 0.2f * p.norm()) continue;
      const cv::Point px = pixel(T_table_object * model.score_points[i]);
      cv::circle(img, px, 1, cv::Scalar(0, 0, 230), cv::FILLED);
    }
  }
  cv::rectangle(img, cv::Rect(0, 0, kSize, 24), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::putText(img, title, cv::Point(6, 17), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // 10 cm scale bar.
  cv::rectangle(img, cv::Rect(0, kSize - 34, kSize / 4 + 24, 34), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::line(img, cv::Point(10, kSize - 12), cv::Point(10 + kSize / 4, kSize - 12), cv::Scalar(0, 0, 0), 2);
  cv::putText(img, "10 cm", cv::Point(14, kSize - 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return img;
}

}  // namespace

int run_follow(const std::vector<std::string>& args) {
  std::vector<std::string> clouds;
  std::string out, image;
  std::vector<ModelArg> models;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--model") models.push_back(parse_model_arg(flag_value(args, i)));
    else if (a == "--out") out = flag_value(args, i);
    else if (a == "--image") image = flag_value(args, i);
    else if (a == "-h" || a == "--help") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kUsage);
    else clouds.push_back(a);
  }
  if (clouds.empty()) throw UsageError(std::string("at least one CLOUD is required\n") + kUsage);
  if (models.size() != 1) throw UsageError(std::string("exactly one --model is required\n") + kUsage);
  const perception::PartialModel model(
      perception::ObjectModel(models[0].name, load_mesh(models[0].file, {parse_length_unit(models[0].unit)})));

  std::ofstream file;
  if (!out.empty()) {
    file.open(out);
    if (!file) throw InputError(out, "cannot write the poses file");
  }
  std::vector<cv::Mat> panels;
  Pose previous = Pose::Identity();
  bool have = false;
  Progress progress("follow", clouds.size());
  for (size_t k = 0; k < clouds.size(); ++k) {
    const PlyCloud cloud = load_ply_cloud(clouds[k]);
    if (cloud.faces > 0) throw InputError(clouds[k], "a mesh (the PLY has faces), not a captured cloud");
    const auto t0 = std::chrono::steady_clock::now();
    const perception::CloudScene scene = perception::segment_cloud(cloud.points);
    if (!scene.ok) throw InputError(clouds[k], scene.reason);
    const perception::FollowStep step = perception::follow_partial(scene, model, have ? &previous : nullptr);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    nlohmann::json j;
    j["cloud"] = clouds[k];
    j["model"] = model.model.name();
    j["state"] = step.tracked ? "tracked" : step.recognised ? "recognised" : "lost";
    j["time_ms"] = ms;
    if (step.fit.found) {
      const Eigen::Vector3f c = step.fit.T_camera_object * model.centre;
      j["T_camera_object"] = row_major(step.fit.T_camera_object);
      j["centre_camera"] = {c.x(), c.y(), c.z()};
      j["inlier_share"] = step.fit.inlier_share;
      j["inlier_rms_m"] = step.fit.inlier_rms;
      j["unexplained_share"] = step.fit.unexplained_share;
      previous = step.fit.T_camera_object;
      have = true;
    } else {
      j["reason"] = step.fit.reason;
    }
    const std::string line = j.dump();
    if (out.empty()) std::printf("%s\n", line.c_str());
    else file << line << '\n';
    if (!image.empty()) {
      char title[160];
      std::snprintf(title, sizeof title, "%s %s: %.0f%% within 5 mm, RMS %.1f mm", std::filesystem::path(clouds[k]).stem().string().substr(0, 8).c_str(),
                    j["state"].get<std::string>().c_str(), 100 * step.fit.inlier_share, 1000 * step.fit.inlier_rms);
      const Eigen::Vector3f centre = have ? Eigen::Vector3f(previous * model.centre)
                                          : (scene.clusters.empty() ? Eigen::Vector3f(0, 0, 1) : scene.clusters[0].centroid);
      panels.push_back(top_view_panel(cloud.points, scene, model, &step.fit, centre, title));
    }
    progress.update(k + 1);
  }
  if (!image.empty()) {
    const int cols = std::min<int>(3, static_cast<int>(panels.size()));
    const int rows = (static_cast<int>(panels.size()) + cols - 1) / cols;
    cv::Mat sheet(rows * panels[0].rows, cols * panels[0].cols, CV_8UC3, cv::Scalar(255, 255, 255));
    for (size_t k = 0; k < panels.size(); ++k) {
      const int r = static_cast<int>(k) / cols, c = static_cast<int>(k) % cols;
      panels[k].copyTo(sheet(cv::Rect(c * panels[k].cols, r * panels[k].rows, panels[k].cols, panels[k].rows)));
      cv::rectangle(sheet, cv::Rect(c * panels[k].cols, r * panels[k].rows, panels[k].cols, panels[k].rows), cv::Scalar(120, 120, 120), 1);
    }
    if (!cv::imwrite(image, sheet)) throw InputError(image, "cannot write the image");
  }
  return 0;
}

FLOWPUT_COMMAND(follow, "follow", "follow CLOUD... --model NAME=FILE[:unit] [--out F] [--image F]",
                "recognise a one-view model in unorganised clouds and follow it", 44, run_follow);

}  // namespace flowput::cli
