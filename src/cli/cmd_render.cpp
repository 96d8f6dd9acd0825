// flowput render: the projector's output on the simulated table, and what a seated user sees.
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "core/error.hpp"
#include "io/image_io.hpp"
#include "perception/pipeline.hpp"
#include "render/prediction.hpp"
#include "render/renderer.hpp"
#include "render/uv.hpp"
#include "sim/simulator.hpp"

namespace flowput::cli {

namespace {

const char* kRenderUsage =
    "usage: flowput render SCENARIO --out FILE.png|FILE.mp4 [--texture NAME=IMAGE ...] [--label NAME=IMAGE ...]\n"
    "                      [--halo NAME ...] [--frame I | --frames N] [--track] [--latency S] [--no-predict]\n"
    "                      [--set key=value ...] [--projector-out FILE.png] [--backend egl|egl_device|window]\n"
    "                      [--monitor NAME|INDEX] [--device N]\n"
    "Runs SCENARIO (a shipped name or a YAML file) on the simulated table and renders the projector's\n"
    "frame for it: each object NAME textured with IMAGE (its mesh's UVs, else the image laid over its top\n"
    "view, first row at +y; objects without one are lit white), a --label image as a 8 x 6 cm element beside it with a leader line, a --halo\n"
    "context layer around it clipped by its contour, and a dot at every touch. Poses are the simulator's\n"
    "truth, or with --track what the perception pipeline tracks from the depth frames. The frame is drawn\n"
    "for the moment it is shown (--latency, default 0.155 s; --no-predict draws the measured pose), and the\n"
    "simulated projector shows it then: the output has two panels, the projector frame and the view of a\n"
    "user seated 0.45 m south of the table's edge, eyes 0.45 m above it. A .png is one frame (--frame I,\n"
    "default the middle one); a .mp4 all frames (or the first N). --projector-out writes the bare\n"
    "projector frame (PNG). --backend window shows the frames full-screen on a monitor.\n";

struct ObjectArt {
  render::ImagePtr texture, label;
  bool halo = false;
};

std::pair<std::string, std::string> name_value(const std::string& a, const std::string& flag) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == a.size()) throw UsageError(flag + " expects NAME=IMAGE, got '" + a + "'");
  return {a.substr(0, eq), a.substr(eq + 1)};
}

render::ImagePtr load_rgba(const std::string& file) { return std::make_shared<render::RgbaImage>(render::to_rgba(read_color(file))); }

cv::Mat to_mat(const ColorImage& img) {
  cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<Rgb8*>(img.data.data())), bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

cv::Mat panels(const ColorImage& projector, const ColorImage& user, double t, bool predict) {
  const int h = user.height;
  cv::Mat p;
  cv::resize(to_mat(projector), p, cv::Size(projector.width * h / projector.height, h), 0, 0, cv::INTER_AREA);
  cv::Mat out;
  cv::hconcat(p, to_mat(user), out);
  char text[128];
  std::snprintf(text, sizeof text, "projector frame   t = %.2f s", t);
  cv::putText(out, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {255, 255, 255}, 1, cv::LINE_AA);
  cv::putText(out, predict ? "user's view (pose predicted)" : "user's view (no prediction)", {p.cols + 10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6,
              {255, 255, 255}, 1, cv::LINE_AA);
  return out;
}

}  // namespace

int run_render(const std::vector<std::string>& args) {
  std::string scenario_name, out, projector_out;
  std::vector<std::string> overrides;
  std::map<std::string, ObjectArt> art;
  render::RendererConfig cfg;
  int frame = -1, frames = -1;
  bool track = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--out") out = flag_value(args, i);
    else if (a == "--projector-out") projector_out = flag_value(args, i);
    else if (a == "--set") overrides.push_back(flag_value(args, i));
    else if (a == "--texture") {
      const auto [n, f] = name_value(flag_value(args, i), "--texture");
      art[n].texture = load_rgba(f);
    } else if (a == "--label") {
      const auto [n, f] = name_value(flag_value(args, i), "--label");
      art[n].label = load_rgba(f);
    } else if (a == "--halo") art[flag_value(args, i)].halo = true;
    else if (a == "--frame") frame = parse_int(flag_value(args, i), "--frame", 0, 1000000);
    else if (a == "--frames") frames = parse_int(flag_value(args, i), "--frames", 1, 1000000);
    else if (a == "--track") track = true;
    else if (a == "--latency") {
      const std::string& v = flag_value(args, i);
      try {
        cfg.latency_s = std::stod(v);
      } catch (const std::exception&) {
        throw UsageError("--latency expects seconds, got '" + v + "'");
      }
      if (!(cfg.latency_s >= 0 && cfg.latency_s < 5)) throw UsageError("--latency must be in [0, 5) seconds");
    } else if (a == "--no-predict") cfg.predict = false;
    else if (a == "--backend") cfg.backend = flag_value(args, i);
    else if (a == "--monitor") cfg.monitor = flag_value(args, i);
    else if (a == "--device") cfg.egl_device = parse_int(flag_value(args, i), "--device", 0, 1000);
    else if (a == "-h" || a == "--help") {
      std::fputs(kRenderUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kRenderUsage);
    else if (scenario_name.empty()) scenario_name = a;
    else throw UsageError("unexpected argument " + a + "\n" + kRenderUsage);
  }
  if (scenario_name.empty() || out.empty()) throw UsageError(kRenderUsage);
  const std::string ext = std::filesystem::path(out).extension().string();
  if (ext != ".png" && ext != ".mp4") throw UsageError("--out must end in .png or .mp4, got '" + out + "'");

  sim::Simulator sim(sim::load_scenario(sim::resolve_scenario(scenario_name), overrides));
  const sim::Scenario& sc = sim.scenario();
  if (!sc.projector.enabled) throw InputError(scenario_name, "the scenario's projector is disabled (projector: {enabled: false})");
  std::map<std::string, size_t> index;
  for (size_t k = 0; k < sc.objects.size(); ++k) index[sc.objects[k].name] = k;
  for (const auto& [n, a] : art)
    if (!index.count(n)) {
      std::string known;
      for (const auto& o : sc.objects) known += (known.empty() ? "" : ", ") + o.name;
      throw InputError(scenario_name, "no object '" + n + "' in the scenario (objects: " + (known.empty() ? "none" : known) + ")");
    }

  auto created = render::Renderer::create(sim.projector_camera(), sim.T_table_projector(), cfg);
  if (!created) throw InputError("render", created.error);
  render::Renderer& renderer = *created.renderer;
  std::fprintf(stderr, "render: %s\n", renderer.description().c_str());

  const std::vector<TriangleMesh>& meshes = sim.object_models();
  std::vector<std::vector<Eigen::Vector2f>> uvs;
  for (const auto& m : meshes) uvs.push_back(m.uv.size() == m.vertices.size() ? std::vector<Eigen::Vector2f>{} : render::top_view_uv(m));
  perception::ModelDatabase db;
  std::unique_ptr<perception::Perception> perception;
  if (track) {
    for (size_t k = 0; k < meshes.size(); ++k)
      if (db.find(sc.objects[k].model) < 0) db.add(perception::ObjectModel(sc.objects[k].model, meshes[k]));
    perception = std::make_unique<perception::Perception>(db, sim.depth_camera(), sim.T_table_camera());
  }
  std::vector<render::MotionEstimator> motion(meshes.size());

  // The user's eyes (DESIGN: the user sits at the south edge).
  const CameraModel eye = CameraModel::from_fov(960, 600, 42.0 * M_PI / 180);
  const Pose T_table_eye = look_at({0, -sc.table.texture.size_y / 2 - 0.45f, 0.45f}, {0, 0, 0}, -Eigen::Vector3f::UnitZ());

  const int n = sim.num_frames();
  const int first = 0;
  const int last = ext == ".png" ? (frame >= 0 ? frame : n / 2) : (frames > 0 ? std::min(frames, n) : n) - 1;
  if (last >= n) throw UsageError("--frame " + std::to_string(last) + " is past the scenario's " + std::to_string(n) + " frames");
  cv::VideoWriter writer;
  Progress progress("render " + sc.name, static_cast<size_t>(last - first + 1));
  BopFrame f;
  for (int i = first; i <= last; ++i) {
    const double t = i / static_cast<double>(sc.fps);
    const sim::SceneState st = sim.state_at(t);
    std::vector<std::optional<Pose>> poses(meshes.size());
    if (perception) {
      sim.frame(i, f);
      // A track is matched to its scenario object (for its texture) by model and nearness to the
      // truth; the pose drawn is the tracked one.
      for (const auto& o : perception->process(f.depth, t).objects) {
        if (o.status == perception::TrackStatus::lost) continue;
        for (size_t k = 0; k < meshes.size(); ++k)
          if (sc.objects[k].model == o.model_name && !poses[k] &&
              translation_distance(o.T_table_object, st.T_table_object[k]) < 0.1f)
            poses[k] = o.T_table_object;
      }
    } else {
      for (size_t k = 0; k < meshes.size(); ++k) poses[k] = st.T_table_object[k];
    }
    render::RenderScene scene;
    scene.time_s = t;
    for (size_t k = 0; k < meshes.size(); ++k) {
      if (!poses[k]) continue;
      motion[k].add(*poses[k], t);
      const render::Motion m = motion[k].motion();
      render::RenderObject o;
      o.mesh = &meshes[k];
      o.T_table_object = *poses[k];
      o.velocity = m.velocity;
      o.yaw_rate = m.yaw_rate;
      const auto it = art.find(sc.objects[k].name);
      if (it != art.end() && it->second.texture) {
        o.texture = it->second.texture;
        o.uv = uvs[k];
      }
      scene.objects.push_back(o);
      if (it == art.end()) continue;
      // Elements follow the drawn (predicted) pose, like the texture.
      const Pose T = renderer.drawn_pose(o);
      const Aabb b = meshes[k].bounds();
      const Eigen::Vector2f c = (T * b.center()).head<2>();
      const float r = 0.5f * b.size().head<2>().norm();
      if (it->second.halo) {
        render::RenderLayer l;
        l.placement.centre = c;
        l.placement.size_m = Eigen::Vector2f::Constant(4 * r);
        l.placement.colour = {60, 120, 255, 110};
        for (int s = 0; s < 96; ++s) {
          const float a = 2 * static_cast<float>(M_PI) * s / 96;
          l.clip.push_back(c + (1.6f * r + 0.015f * std::sin(4 * a)) * Eigen::Vector2f(std::cos(a), std::sin(a)));
        }
        scene.layers.push_back(l);
      }
      if (it->second.label) {
        render::RenderQuad q;
        q.size_m = {0.08f, 0.06f};
        q.centre = c + Eigen::Vector2f(r + 0.08f, -0.02f);
        q.image = it->second.label;
        q.leader = render::RenderLine{{q.centre.x(), q.centre.y(), 0}, T * Eigen::Vector3f(b.center().x(), b.center().y(), b.max.z()), 0.002f, {255, 255, 255, 255}};
        scene.quads.push_back(q);
      }
    }
    for (const auto& c : st.contacts)
      if (c.touching) scene.dots.push_back({c.point_table, 0.006f, {255, 255, 255, 255}});
    renderer.render(scene);
    // A PNG needs only its frame (the ones before feed the motion estimate).
    if (ext == ".png" && i != last) {
      progress.update(static_cast<size_t>(i - first + 1));
      continue;
    }
    const ColorImage projector_frame = renderer.read_rgb();
    // The light reaches the table `latency` after the pose was measured: the user sees it then.
    sim.set_projector_image(projector_frame);
    const ColorImage user = sim.view(eye, T_table_eye, t + cfg.latency_s);
    const cv::Mat row = panels(projector_frame, user, t, cfg.predict);
    if (ext == ".png") {
      if (i == last) {
        if (!cv::imwrite(out, row)) throw InputError(out, "cannot write the image");
        if (!projector_out.empty()) write_color_png(projector_out, projector_frame);
      }
    } else {
      if (!writer.isOpened()) {
        for (const char* cc : {"mp4v", "avc1"}) {
          writer.open(out, cv::CAP_FFMPEG, cv::VideoWriter::fourcc(cc[0], cc[1], cc[2], cc[3]), sc.fps, row.size());
          if (writer.isOpened()) break;
        }
        if (!writer.isOpened()) throw InputError(out, "cannot open an FFmpeg video writer (mp4v or avc1)");
      }
      writer.write(row);
      if (!projector_out.empty() && i == last) write_color_png(projector_out, projector_frame);
    }
    progress.update(static_cast<size_t>(i - first + 1));
  }
  return 0;
}

FLOWPUT_COMMAND(render, "render", "render SCENARIO --out F.png|F.mp4 [--texture NAME=IMG ...] [--track] [--no-predict]",
                "the projector's frames on the simulated table and the user's view", 60, run_render);

}  // namespace flowput::cli
