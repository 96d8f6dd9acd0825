// flowput track: preprocessing, recognition and tracking over a recorded scene; flowput eval
// track: the result against the scene's ground truth (§8.2's criterion).
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>

#include "cli/commands.hpp"
#include "cli/progress.hpp"
#include "cli/scene_input.hpp"
#include "core/error.hpp"
#include "io/bop_scene.hpp"
#include "perception/pipeline.hpp"
#include "perception/track_eval.hpp"

namespace flowput::cli {

namespace {

const char* kTrackUsage =
    "usage: flowput track DIR [--model NAME=FILE[:unit] ...] [--out poses.jsonl]\n"
    "                         [--table-model FILE] [--save-table-model FILE]\n"
    "Runs preprocessing, recognition and tracking over the BOP scene in DIR. Without --model, the\n"
    "scene's own models (models/, millimetres) are used. The table is modelled per pixel from the\n"
    "first frames (or loaded with --table-model, a file --save-table-model wrote, e.g. from a\n"
    "recording of the empty table), starting from the scene's T_camera_table when it has one.\n"
    "One JSON line per frame: every object's id, model, state (recognised / tracked / lost),\n"
    "T_camera_object (4x4 row-major, metres), confidence; the clusters deferred (recognition's\n"
    "time budget spent) and turned away (giant or table-like); the table model's state (and what\n"
    "is wrong with it, when anything is); and the stage timings in ms.\n";

std::vector<float> row_major(const Pose& T) {
  std::vector<float> m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.push_back(T.matrix()(r, c));
  return m;
}

Pose from_row_major(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 16) throw InputError(where, "T_camera_object must be 16 numbers");
  Eigen::Matrix4f M;
  for (int k = 0; k < 16; ++k) M(k / 4, k % 4) = j[static_cast<size_t>(k)].get<float>();
  Pose T;
  T.matrix() = M;
  return T;
}

const char* kEvalUsage =
    "usage: flowput eval track DIR poses.jsonl [--model NAME=FILE[:unit] ...]\n"
    "Scores the poses `flowput track` wrote against the ground truth of the BOP scene in DIR with\n"
    "the paper's criterion (§8.2): never lost after recognition, within 3 mm on every axis and 5 deg.\n"
    "A model's rotational symmetry (a square box's quarter turn, a cylinder's any turn) is not an\n"
    "error; it is measured from the models: the scene's own (models/) or those given with --model,\n"
    "as for track.\n";

}  // namespace

int run_track(const std::vector<std::string>& args) {
  std::string dir, out, table_in, table_out;
  std::vector<ModelArg> models;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--model") models.push_back(parse_model_arg(flag_value(args, i)));
    else if (a == "--out") out = flag_value(args, i);
    else if (a == "--table-model") table_in = flag_value(args, i);
    else if (a == "--save-table-model") table_out = flag_value(args, i);
    else if (a == "-h" || a == "--help") {
      std::fputs(kTrackUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kTrackUsage);
    else if (dir.empty()) dir = a;
    else throw UsageError("unexpected argument " + a + "\n" + kTrackUsage);
  }
  if (dir.empty()) throw UsageError(kTrackUsage);
  const BopScene scene = BopScene::open(dir);
  if (scene.num_frames() == 0) throw InputError(dir, "the scene has no frames");
  const perception::ModelDatabase db = load_models(models, scene);
  const std::optional<Pose> recorded = recorded_camera_table(scene);
  const BopFrame first = scene.read_frame(0);
  std::optional<perception::Perception> pipeline;
  if (recorded) pipeline.emplace(db, first.camera, recorded->inverse());
  else pipeline.emplace(db, first.camera);
  perception::Perception& perception = *pipeline;
  if (!table_in.empty()) perception.table_model() = perception::TableModel::load(table_in, first.camera, perception.config().table_model);

  std::ofstream file;
  if (!out.empty()) {
    file.open(out);
    if (!file) throw InputError(out, "cannot write the poses file");
  }
  Progress progress("track " + scene.dir().filename().string(), scene.num_frames());
  std::vector<double> totals;
  long deferred = 0, turned_away = 0, without_table = 0;
  std::string last_table_message;
  for (size_t i = 0; i < scene.num_frames(); ++i) {
    const BopFrame f = scene.read_frame(i);
    const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
    totals.push_back(r.timings.total_ms);
    deferred += r.deferred, turned_away += r.turned_away;
    nlohmann::json line;
    line["frame"] = f.image_id;
    line["time_s"] = f.timestamp_s;
    line["deferred"] = r.deferred;
    line["turned_away"] = r.turned_away;
    line["table"] = {{"state", perception::to_string(r.table.state)}, {"ok", r.table.ok}};
    if (!r.table.message.empty()) line["table"]["message"] = r.table.message, last_table_message = r.table.message;
    if (!r.table.ok) ++without_table;
    line["objects"] = nlohmann::json::array();
    const Pose T_camera_table = perception.T_table_camera() ? perception.T_table_camera()->inverse() : Pose::Identity();
    for (const auto& o : r.objects)
      line["objects"].push_back({{"id", o.id},
                                 {"model", o.model_name},
                                 {"state", perception::to_string(o.status)},
                                 {"T_camera_object", row_major(T_camera_table * o.T_table_object)},
                                 {"confidence", o.confidence},
                                 {"moving", o.moving},
                                 {"ambiguous", o.ambiguous}});
    line["timings_ms"] = {{"preprocess", r.timings.preprocess_ms},
                          {"tracking", r.timings.tracking_ms},
                          {"recognition", r.timings.recognition_ms},
                          {"total", r.timings.total_ms}};
    if (file) file << line.dump() << '\n';
    else std::printf("%s\n", line.dump().c_str());
    progress.update(i + 1);
  }
  std::nth_element(totals.begin(), totals.begin() + static_cast<std::ptrdiff_t>(totals.size() / 2), totals.end());
  std::fprintf(stderr, "track: %zu frames, median %.2f ms a frame, %ld clusters deferred, %ld turned away%s%s\n", scene.num_frames(),
               totals[totals.size() / 2], deferred, turned_away, out.empty() ? "" : ", wrote ", out.c_str());
  if (without_table > 0)
    std::fprintf(stderr, "track: %ld frames without a usable table model; the last said: %s\n", without_table, last_table_message.c_str());
  if (!table_out.empty()) perception.table_model().save(table_out);
  return 0;
}

int run_eval_track(const std::vector<std::string>& args) {
  std::vector<std::string> positional;
  std::vector<ModelArg> models;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--model") models.push_back(parse_model_arg(flag_value(args, i)));
    else if (a == "-h" || a == "--help") {
      std::fputs(kEvalUsage, stdout);
      return 0;
    } else if (!a.empty() && a[0] == '-') throw UsageError("unknown option " + a + "\n" + kEvalUsage);
    else positional.push_back(a);
  }
  if (positional.size() != 2) throw UsageError(kEvalUsage);
  const std::string& poses_file = positional[1];
  const BopScene scene = BopScene::open(positional[0]);
  // The models' rotational symmetry, as recognition measures it: a square box reported a quarter
  // turn from the truth is not wrong.
  perception::TrackEvalCriteria criteria;
  const bool scene_has_models = std::any_of(scene.info().objects.begin(), scene.info().objects.end(),
                                            [](const BopObjectModel& m) { return !m.model_file.empty(); });
  if (!models.empty() || scene_has_models) {
    const perception::ModelDatabase db = load_models(models, scene);
    for (size_t i = 0; i < db.size(); ++i) criteria.symmetry[db.model(i).name()] = {db.symmetry_order(i), db.symmetry_axis(i)};
  } else {
    std::fprintf(stderr, "eval track: the scene names no models (give them with --model): scored without their symmetry\n");
  }
  const Pose T_table_camera = camera_table(scene).inverse();
  std::vector<perception::GtPose> gt;
  for (size_t i = 0; i < scene.num_frames(); ++i) {
    const BopFrame f = scene.read_frame(i);
    for (size_t k = 0; k < f.gt.size(); ++k) {
      const BopObjectModel* m = scene.info().find_object(f.gt[k].obj_id);
      const std::string name = m && !m->name.empty() ? m->name : "obj_" + std::to_string(f.gt[k].obj_id);
      const float visib = k < f.gt_info.size() ? f.gt_info[k].visib_fract : 1.0f;
      gt.push_back({f.image_id, name, T_table_camera * f.gt[k].T_camera_object, visib});
    }
  }
  std::ifstream in(poses_file);
  if (!in) throw InputError(poses_file, "cannot open the poses file");
  std::vector<perception::EstimatedPose> est;
  std::string text;
  int line_no = 0;
  while (std::getline(in, text)) {
    ++line_no;
    if (text.empty()) continue;
    const std::string where = poses_file + ":" + std::to_string(line_no);
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
      for (const auto& o : j.at("objects"))
        est.push_back({j.at("frame").get<int>(), o.at("model").get<std::string>(), o.at("id").get<int>(),
                       T_table_camera * from_row_major(o.at("T_camera_object"), where), o.at("state").get<std::string>() != "lost"});
    } catch (const nlohmann::json::exception& e) {
      throw InputError(where, std::string("malformed poses line: ") + e.what());
    }
  }
  const auto results = perception::evaluate_tracking(gt, est, criteria);
  std::printf("%-14s %9s %8s %8s %6s %9s %9s %9s %9s %9s  %s\n", "model", "latency", "frames", "within", "lost", "t_med_mm", "t_max_mm",
              "r_med_deg", "r_max_deg", "symmetry", "success (3 mm / 5 deg, never lost)");
  int ok = 0;
  for (const auto& r : results) {
    ok += r.success;
    const auto sym = criteria.symmetry.find(r.model);
    const int order = sym == criteria.symmetry.end() ? 1 : sym->second.order;
    const std::string symmetry = order == 0 ? "any yaw" : order == 1 ? "none" : std::to_string(360 / order) + " deg";
    std::printf("%-14s %9d %8d %8d %6d %9.2f %9.2f %9.2f %9.2f %9s  %s\n", r.model.c_str(), r.latency_frames(), r.frames_counted,
                r.frames_within, r.frames_lost, r.translation_median * 1e3, r.translation_max * 1e3, r.rotation_median * 180 / M_PI,
                r.rotation_max * 180 / M_PI, symmetry.c_str(), r.success ? "yes" : "no");
  }
  std::printf("%d of %zu objects tracked successfully\n", ok, results.size());
  return 0;
}

FLOWPUT_COMMAND(track, "track", "track DIR [--model NAME=FILE[:unit]] [--out F]", "recognise and track objects in a scene", 40, run_track);
FLOWPUT_COMMAND(eval_track, "eval track", "eval track DIR poses.jsonl [--model NAME=FILE[:unit]]", "score tracking against the ground truth", 41, run_eval_track);

}  // namespace flowput::cli
