// flowput touches: touch events over a recorded scene (§4.4); flowput eval touch: those events
// against the scene's contact ground truth (§8.3); flowput regions: touch-region files without a
// GUI, and a picture of them on the model.
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/scene_input.hpp"
#include "core/error.hpp"
#include "io/mesh_io.hpp"
#include "perception/pipeline.hpp"
#include "touch/touch_contacts.hpp"
#include "touch/touch_eval.hpp"
#include "touch/touch_regions.hpp"
#include "touch/touch_tracker.hpp"

namespace flowput::cli {

namespace {

const char* kTouchesUsage =
    "usage: flowput touches DIR [--model NAME=FILE[:unit] ...] [--regions NAME=FILE ...] [--out touches.jsonl]\n"
    "Runs perception and touch detection (§4.4) over the BOP scene in DIR. Without --model, the\n"
    "scene's own models are used. --regions gives a model's touch-region file (docs/TOUCH.md).\n"
    "One JSON line per event: frame, time_s, touch_id, body_id, phase (down / move / up), target\n"
    "(table / object), object_id, model, region, position_table and position_object (metres,\n"
    "smoothed), normal_table, clearance_m, and the finger (tip, base, dir) where it was measured.\n";

const char* kEvalUsage =
    "usage: flowput eval touch DIR touches.jsonl\n"
    "Scores touch events against the scene's contact ground truth (flowput_touch_gt.json): per\n"
    "surface type (table, object top, side (frontal), side (lateral)) the detection rate, latency\n"
    "in frames from contact to down and from lift-off to up, and the position error (mean and σ\n"
    "per axis, table frame); false touches per minute of hand presence; region naming: of the\n"
    "detected touches whose contact lies in a touch region (the ground truth's region, from the\n"
    "scenario's region files) or whose down event named one, how many named the right one.\n";

const char* kRegionsUsage =
    "usage: flowput regions --model FILE[:unit] [--from REGIONS.json] [--box NAME=x0,y0,z0,x1,y1,z1 ...]\n"
    "                       [--sphere NAME=x,y,z,r ...] [--unit m|cm|mm] [--name MODEL] [--out REGIONS.json] [--png FILE.png]\n"
    "Makes a touch-region file (docs/TOUCH.md) from boxes and spheres in model coordinates (in\n"
    "--unit, default m), added to those of --from, and draws the model's 2 mm samples from above,\n"
    "the front and the side, coloured by region, into --png. Without --out the file goes to stdout.\n";

nlohmann::json vec(const Eigen::Vector3f& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string read_text(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw InputError(file, "cannot open");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Eigen::Vector3f json_vec(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 3) throw InputError(where, "expected three numbers");
  return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

// The surface type a contact ground truth belongs to (for eval touch).
std::string surface_type(const TouchContactGt& c) {
  if (c.surface == "table") return "table";
  if (std::abs(c.normal_table.z()) >= 0.7f) return "object top";
  return std::abs(c.normal_table.y()) >= std::abs(c.normal_table.x()) ? "side (frontal)" : "side (lateral)";
}


}  // namespace

int run_touches(const std::vector<std::string>& args) {
  std::string dir, out;
  std::vector<ModelArg> models;
  std::vector<std::pair<std::string, std::string>> region_files;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--model") models.push_back(parse_model_arg(flag_value(args, i)));
    else if (a == "--regions") {
      const std::string& v = flag_value(args, i);
      const auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0) throw UsageError("--regions expects NAME=FILE, got '" + v + "'");
      region_files.emplace_back(v.substr(0, eq), v.substr(eq + 1));
    } else if (a == "--out") out = flag_value(args, i);
    else if (a == "-h" || a == "--help") {
      std::fputs(kTouchesUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kTouchesUsage);
    else if (dir.empty()) dir = a;
    else throw UsageError("unexpected argument " + a + "\n" + kTouchesUsage);
  }
  if (dir.empty()) throw UsageError(kTouchesUsage);
  const BopScene scene = BopScene::open(dir);
  if (scene.num_frames() == 0) throw InputError(dir, "the scene has no frames");
  const perception::ModelDatabase db = load_models(models, scene);
  // Each region file parsed and checked against its model's triangles and 2 mm samples: a bad
  // file is an InputError naming the file, the key and the reason.
  touch::RegionStore regions;
  for (const auto& [name, file] : region_files) {
    const int k = db.find(name);
    if (k < 0) {
      std::string names;
      for (size_t i = 0; i < db.size(); ++i) names += (i ? ", " : "") + db.model(i).name();
      throw UsageError("--regions " + name + "=...: no model of that name (the models: " + names + "; or give it with --model)");
    }
    const perception::ObjectModel& m = db.model(static_cast<size_t>(k));
    regions.load(name, read_text(file), file, m.mesh().num_triangles(), m.tracking().size());
  }
  const Pose T_table_camera = camera_table(scene).inverse();
  const BopFrame first = scene.read_frame(0);
  perception::Perception perception(db, first.camera, T_table_camera);
  const touch::ContactCamera camera = touch::ContactCamera::from(first.camera, T_table_camera);
  touch::TouchTracker tracker;

  std::ofstream file;
  if (!out.empty()) {
    file.open(out);
    if (!file) throw InputError(out, "cannot write the touches file");
  }
  Progress progress("touches " + scene.dir().filename().string(), scene.num_frames());
  size_t downs = 0;
  for (size_t i = 0; i < scene.num_frames(); ++i) {
    const BopFrame f = scene.read_frame(i);
    const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
    const touch::ContactResult contacts = touch::find_contacts(r.bodies, r.objects, db, camera);
    for (touch::TouchEvent& e : tracker.update(contacts.contacts, r.bodies, f.timestamp_s)) {
      const touch::TouchContact& c = e.contact;
      if (c.surface == touch::SurfaceKind::object) {
        e.region = regions.of(c.model_name).region_at(c.point_object, c.sample, c.triangle);
      }
      downs += e.phase == touch::TouchPhase::down;
      nlohmann::json line = {{"frame", f.image_id},
                             {"time_s", f.timestamp_s},
                             {"touch_id", e.touch_id},
                             {"body_id", e.body_id},
                             {"phase", touch::to_string(e.phase)},
                             {"target", touch::to_string(c.surface)},
                             {"object_id", c.object_id},
                             {"model", c.model_name},
                             {"region", e.region},
                             {"position_table", vec(e.position_table)},
                             {"position_object", vec(e.position_object)},
                             {"normal_table", vec(c.normal_table)},
                             {"clearance_m", c.clearance}};
      if (c.has_finger) line["finger"] = {{"tip", vec(c.finger_tip)}, {"base", vec(c.finger_base)}, {"dir", vec(c.finger_dir)}};
      if (file) file << line.dump() << '\n';
      else std::printf("%s\n", line.dump().c_str());
    }
    progress.update(i + 1);
  }
  std::fprintf(stderr, "touches: %zu frames, %zu touches%s%s\n", scene.num_frames(), downs, out.empty() ? "" : ", wrote ", out.c_str());
  return 0;
}

int run_eval_touch(const std::vector<std::string>& args) {
  if (args.size() == 1 && (args[0] == "-h" || args[0] == "--help")) {
    std::fputs(kEvalUsage, stdout);
    return 0;
  }
  if (args.size() != 2) throw UsageError(kEvalUsage);
  const BopScene scene = BopScene::open(args[0]);
  std::vector<touch::GtContactRecord> gt;
  size_t hand_frames = 0;
  for (size_t i = 0; i < scene.num_frames(); ++i) {
    const BopFrame f = scene.read_frame(i);
    const bool hand = !f.hand_mask.empty() ? std::any_of(f.hand_mask.data.begin(), f.hand_mask.data.end(), [](auto v) { return v != 0; })
                                           : !f.contacts.empty();
    hand_frames += hand;
    for (const auto& c : f.contacts) gt.push_back({f.image_id, c.hand, c.touching, surface_type(c), c.point_table, c.region});
  }
  std::ifstream in(args[1]);
  if (!in) throw InputError(args[1], "cannot open the touches file");
  std::vector<touch::EventRecord> events;
  std::string text;
  int line_no = 0;
  while (std::getline(in, text)) {
    ++line_no;
    if (text.empty()) continue;
    const std::string where = args[1] + ":" + std::to_string(line_no);
    try {
      const nlohmann::json j = nlohmann::json::parse(text);
      events.push_back({j.at("frame").get<int>(), j.at("touch_id").get<int>(), j.at("phase").get<std::string>(),
                        json_vec(j.at("position_table"), where), j.value("region", std::string())});
    } catch (const nlohmann::json::exception& e) {
      throw InputError(where, std::string("malformed touches line: ") + e.what());
    }
  }
  const touch::TouchEvalResult r = touch::evaluate_touches(gt, events);
  std::printf("%-16s %7s %8s %9s %9s %22s %22s %8s\n", "surface", "touches", "detected", "down_med", "up_med", "mean error x/y/z mm",
              "sigma x/y/z mm", "regions");
  for (const auto& [type, s] : r.surfaces) {
    const Eigen::Vector3f m = s.mean_error() * 1e3f, sd = s.sigma() * 1e3f;
    const std::string reg = s.region_touches ? std::to_string(s.region_correct) + "/" + std::to_string(s.region_touches) : "-";
    std::printf("%-16s %7d %8d %9.1f %9.1f %8.2f %6.2f %6.2f %8.2f %6.2f %6.2f %8s\n", type.c_str(), s.touches, s.detected,
                touch::median_of(s.latency_down), touch::median_of(s.latency_up), m.x(), m.y(), m.z(), sd.x(), sd.y(), sd.z(), reg.c_str());
  }
  const double minutes = hand_frames / scene.info().frame_rate_hz / 60.0;
  std::printf("%d of %d touches detected; %d false touches in %.2f min of hand presence (%.1f per minute)\n", r.detected, r.touches,
              r.false_touches, minutes, minutes > 0 ? r.false_touches / minutes : 0.0);
  if (r.region_touches)
    std::printf("regions: %d of %d detected touches in or naming a region named right (%.0f %%)\n", r.region_correct, r.region_touches,
                100.0 * r.region_correct / r.region_touches);
  else
    std::printf("regions: no detected touch in or naming a region (the ground truth names none: no region file for its models)\n");
  return 0;
}

namespace {

// The model's samples drawn orthographically from above, the front (-y) and the right (+x),
// coloured by region, with a legend.
void draw_regions(const perception::ObjectModel& model, const touch::RegionSet& set, const std::string& png) {
  static const cv::Scalar palette[] = {{60, 60, 230}, {60, 200, 60}, {230, 120, 40}, {40, 200, 230}, {200, 60, 200},
                                       {230, 200, 40}, {140, 90, 40}, {120, 160, 255}};
  const PointSet& s = model.tracking();
  const Aabb b = model.bounds();
  const float span = std::max({b.size().x(), b.size().y(), b.size().z(), 1e-3f});
  const int panel = 360;
  const float scale = (panel - 40) / span;
  cv::Mat img(panel + 40 + 22 * static_cast<int>(set.regions.size() + 1), 3 * panel, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<int> region(s.size(), -1);
  for (size_t i = 0; i < s.size(); ++i)
    for (size_t r = 0; r < set.regions.size(); ++r)
      if (set.regions[r].contains(s.points[i], static_cast<int>(i), s.triangles.empty() ? -1 : s.triangles[i])) {
        region[i] = static_cast<int>(r);
        break;
      }
  const char* titles[] = {"top (x right, y up)", "front (x right, z up)", "right side (y right, z up)"};
  for (int v = 0; v < 3; ++v) {
    // View axes: u (right), w (up), d (towards the viewer).
    Eigen::Vector3f u, w, d;
    if (v == 0) u = {1, 0, 0}, w = {0, 1, 0}, d = {0, 0, 1};
    else if (v == 1) u = {1, 0, 0}, w = {0, 0, 1}, d = {0, -1, 0};
    else u = {0, 1, 0}, w = {0, 0, 1}, d = {1, 0, 0};
    std::vector<size_t> order(s.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](size_t a, size_t c) { return s.points[a].dot(d) < s.points[c].dot(d); });
    const Eigen::Vector3f c = b.center();
    for (size_t i : order) {
      if (s.normals[i].dot(d) < 0) continue;  // back faces
      const Eigen::Vector3f p = s.points[i] - c;
      const cv::Point px(v * panel + panel / 2 + static_cast<int>(p.dot(u) * scale), 30 + panel / 2 - static_cast<int>(p.dot(w) * scale));
      const float shade = 0.55f + 0.45f * std::max(0.0f, s.normals[i].dot(d));
      const cv::Scalar base = region[i] < 0 ? cv::Scalar(170, 170, 170) : palette[region[i] % 8];
      cv::circle(img, px, 2, base * shade, cv::FILLED);
    }
    cv::putText(img, titles[v], {v * panel + 10, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  }
  int y = panel + 50;
  cv::putText(img, model.name() + ": " + std::to_string(set.regions.size()) + " regions", {10, y}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1,
              cv::LINE_AA);
  for (size_t r = 0; r < set.regions.size(); ++r) {
    y += 22;
    const int n = static_cast<int>(std::count(region.begin(), region.end(), static_cast<int>(r)));
    cv::rectangle(img, {10, y - 12}, {24, y + 2}, palette[r % 8], cv::FILLED);
    cv::putText(img, set.regions[r].name + " (" + std::to_string(n) + " samples)", {32, y}, cv::FONT_HERSHEY_SIMPLEX, 0.5, {0, 0, 0}, 1,
                cv::LINE_AA);
  }
  if (!cv::imwrite(png, img)) throw InputError(png, "cannot write the picture");
}

}  // namespace

int run_regions(const std::vector<std::string>& args) {
  std::string model_file, from, out, png, name, unit = "m";
  std::vector<std::pair<std::string, std::string>> boxes, spheres;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto named = [&](const char* flag) {
      const std::string& v = flag_value(args, i);
      const auto eq = v.find('=');
      if (eq == std::string::npos || eq == 0) throw UsageError(std::string(flag) + " expects NAME=NUMBERS, got '" + v + "'");
      return std::make_pair(v.substr(0, eq), v.substr(eq + 1));
    };
    if (a == "--model") model_file = flag_value(args, i);
    else if (a == "--from") from = flag_value(args, i);
    else if (a == "--out") out = flag_value(args, i);
    else if (a == "--png") png = flag_value(args, i);
    else if (a == "--name") name = flag_value(args, i);
    else if (a == "--unit") unit = flag_value(args, i);
    else if (a == "--box") boxes.push_back(named("--box"));
    else if (a == "--sphere") spheres.push_back(named("--sphere"));
    else if (a == "-h" || a == "--help") {
      std::fputs(kRegionsUsage, stdout);
      return 0;
    } else throw UsageError("unexpected argument " + a + "\n" + kRegionsUsage);
  }
  if (model_file.empty()) throw UsageError(kRegionsUsage);
  float scale = 1;
  if (unit == "cm") scale = 0.01f;
  else if (unit == "mm") scale = 0.001f;
  else if (unit != "m") throw UsageError("--unit expects m, cm or mm");
  ModelArg m = parse_model_arg("model=" + model_file);
  MeshLoadOptions opt;
  opt.unit = parse_length_unit(m.unit);
  touch::RegionSet set;
  if (!from.empty()) set = touch::parse_regions(read_text(from), from);
  if (!name.empty()) set.model = name;
  if (set.model.empty()) set.model = std::filesystem::path(m.file).stem().string();
  const perception::ObjectModel model(set.model, load_mesh(m.file, opt));
  auto region = [&](const std::string& n) -> touch::TouchRegion& {
    for (auto& r : set.regions)
      if (r.name == n) return r;
    set.regions.push_back({});
    set.regions.back().name = n;
    return set.regions.back();
  };
  for (const auto& [n, text] : boxes) {
    const auto v = parse_floats(text, "--box " + n, 6);
    Aabb box;
    box.min = Eigen::Vector3f(v[0], v[1], v[2]) * scale;
    box.max = Eigen::Vector3f(v[3], v[4], v[5]) * scale;
    if (!box.valid()) throw UsageError("--box " + n + ": min must not exceed max");
    region(n).boxes.push_back(box);
  }
  for (const auto& [n, text] : spheres) {
    const auto v = parse_floats(text, "--sphere " + n, 4);
    if (!(v[3] > 0)) throw UsageError("--sphere " + n + ": the radius must be positive");
    region(n).spheres.push_back({Eigen::Vector3f(v[0], v[1], v[2]) * scale, v[3] * scale});
  }
  if (set.regions.empty()) throw UsageError("no regions: give --box, --sphere or --from");
  const std::string json = touch::regions_to_json(set);
  if (out.empty()) std::fputs(json.c_str(), stdout);
  else {
    std::ofstream f(out);
    if (!(f << json)) throw InputError(out, "cannot write the region file");
  }
  for (const auto& r : set.regions) {
    int n = 0;
    for (size_t i = 0; i < model.tracking().size(); ++i)
      n += set.region_at(model.tracking().points[i], static_cast<int>(i),
                         model.tracking().triangles.empty() ? -1 : model.tracking().triangles[i]) == r.name;
    std::fprintf(stderr, "regions: '%s' covers %d of %zu samples%s\n", r.name.c_str(), n, model.tracking().size(), n == 0 ? " (none: check the coordinates)" : "");
  }
  if (!png.empty()) draw_regions(model, set, png);
  return 0;
}

FLOWPUT_COMMAND(touches, "touches", "touches DIR [--model NAME=FILE] [--regions NAME=FILE] [--out F]", "touch events of a scene", 50, run_touches);
FLOWPUT_COMMAND(eval_touch, "eval touch", "eval touch DIR touches.jsonl", "score touch events against the ground truth", 51, run_eval_touch);
FLOWPUT_COMMAND(regions, "regions", "regions --model FILE [--box NAME=...] [--sphere NAME=...] [--out F] [--png F]", "make a touch-region file and its picture", 52, run_regions);

}  // namespace flowput::cli
