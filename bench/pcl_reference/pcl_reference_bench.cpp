// The paper's perception pipeline (§7: "plane removal, noise removal, Euclidean clustering,
// nearest-neighbour searches (k-d tree), iterative closest point and principal component
// analysis provided by PCL") written with PCL as a careful user would, run on the same simulated
// frames as FlowPut's Perception in the same process, stage by stage:
//   preprocess  PCL: depth → cloud (table frame), PassThrough on height (0.25 cm), RadiusOutlier-
//               Removal (5 neighbours in 0.75 cm), EuclideanClusterExtraction (k-d tree built
//               once per frame, FlowPut's 2 cm tolerance and 30-point minimum, border = body).
//   tracking    PCL: CropBox (model box + 2 cm at the last pose), VoxelGrid 3 mm on the crop,
//               IterativeClosestPoint (2.5 cm cut-off, §4.3) onto the 2 mm model cloud, whose
//               k-d tree is built once per model and reused (setSearchMethodTarget(tree, true)).
//   recognition PCL: PCA of each unclaimed cluster's top view vs the model's (yaw and yaw + π,
//               §4.2), ICP from each, mean distance to the model cloud (k-d tree), accepted
//               under 2 mm (§4.2); the same claim and "rejected recently" rules as FlowPut.
// Accuracy: pose error of every tracked object against the simulator's ground truth.
//
// usage: pcl_reference_bench [SCENARIO [FRAMES [OUT.md]]]   (default cluttered_table 60)
//        pcl_reference_bench --mosd OUT.md                    (the real mOSD scenes, preprocessing only)
#include <pcl/common/pca.h>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/passthrough.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <filesystem>

#include "core/angles.hpp"
#include "core/depth_cloud.hpp"
#include "perception/cloud_frame.hpp"
#include "perception/sensor_scale.hpp"
#include "perception/table_plane.hpp"
#ifdef FLOWPUT_HAVE_PCD
#include "io/pcd_io.hpp"
#endif
#include "perception/pipeline.hpp"
#include "sim/simulator.hpp"

using namespace flowput;
using Cloud = pcl::PointCloud<pcl::PointXYZ>;

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * static_cast<double>(v.size() - 1))];
}

// Pose error against the ground truth; `square` footprints count k·90° about z as no error
// (the model is rotationally symmetric there, both pipelines may pick any of the four).
void pose_error(const Pose& est, const Pose& gt, bool square, double& t_mm, double& r_deg) {
  t_mm = 1e3 * translation_distance(est, gt);
  float best = rotation_distance(est, gt);
  if (square)
    for (int k = 1; k < 4; ++k)
      best = std::min(best, rotation_distance(est, gt * planar_pose(0, 0, 0, static_cast<float>(k) * kPi / 2)));
  r_deg = best * 180.0 / kPi;
}

struct PclModel {
  std::string name;
  Cloud::Ptr cloud{new Cloud};            // 2 mm tracking cloud, object frame
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree{new pcl::search::KdTree<pcl::PointXYZ>};
  Eigen::Vector3f box_min, box_max;
  Eigen::Vector2f mean_xy;
  float yaw = 0;                          // principal axis of the top view
};

struct PclTrack {
  int model;
  Pose T_table_object;
};

struct StageMs {
  std::vector<double> pre, trk, rec, total;
};

struct Accuracy {
  std::vector<double> t_mm, r_deg;
  int frames_tracked = 0, frames_expected = 0, recognised_frame = -1;
};

class PclPipeline {
 public:
  PclPipeline(const perception::ModelDatabase& db, const CameraModel& cam, const Pose& T_table_camera)
      : rays_(pixel_rays(cam)), width_(cam.width), height_(cam.height), T_table_camera_(T_table_camera) {
    for (size_t i = 0; i < db.size(); ++i) {
      PclModel m;
      m.name = db.model(i).name();
      for (const auto& p : db.model(i).tracking().points) m.cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      m.tree->setInputCloud(m.cloud);
      m.box_min = db.model(i).bounds().min, m.box_max = db.model(i).bounds().max;
      Cloud::Ptr top(new Cloud);
      for (const auto& p : *m.cloud)
        if (p.z > 0.0025f) top->push_back(p);
      pcl::PCA<pcl::PointXYZ> pca;
      pca.setInputCloud(top);
      m.mean_xy = pca.getMean().head<2>();
      m.yaw = std::atan2(pca.getEigenVectors()(1, 0), pca.getEigenVectors()(0, 0));
      models_.push_back(std::move(m));
    }
  }

  // One frame; returns the tracked poses (model index, T_table_object) and adds the stage times.
  std::vector<PclTrack> process(const DepthImage& depth, double time_s, StageMs& ms) {
    const auto t_frame = std::chrono::steady_clock::now();
    // --- preprocess
    auto t0 = std::chrono::steady_clock::now();
    Cloud::Ptr cloud(new Cloud);
    std::vector<int> pixel;  // pixel of each cloud point
    cloud->reserve(depth.size());
    for (size_t i = 0; i < depth.size(); ++i)
      if (depth.data[i] > 0) {
        const Eigen::Vector3f p = T_table_camera_ * (rays_[i] * depth.data[i]);
        cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
        pixel.push_back(static_cast<int>(i));
      }
    pcl::PassThrough<pcl::PointXYZ> pass;
    pass.setInputCloud(cloud);
    pass.setFilterFieldName("z");
    pass.setFilterLimits(0.0025f, 1.0f);  // §4.1.2: 0.25 cm above the table
    pcl::Indices above_idx;
    pass.filter(above_idx);
    // The outlier filter must see only what survived the height threshold (given the whole cloud
    // and indices, PCL counts table points as neighbours too, and its tree spans the whole frame).
    Cloud::Ptr above(new Cloud);
    pcl::copyPointCloud(*cloud, above_idx, *above);
    pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
    ror.setInputCloud(above);
    ror.setRadiusSearch(0.0075);  // §4.1.2: 5 neighbours within 0.75 cm
    ror.setMinNeighborsInRadius(5);
    pcl::Indices ror_idx;
    ror.filter(ror_idx);
    pcl::Indices kept(ror_idx.size());  // into `cloud` (and `pixel`)
    for (size_t k = 0; k < ror_idx.size(); ++k) kept[k] = above_idx[static_cast<size_t>(ror_idx[k])];
    Cloud::Ptr filtered(new Cloud);
    pcl::copyPointCloud(*above, ror_idx, *filtered);
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    tree->setInputCloud(filtered);
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(0.02);  // FlowPut's PreprocessConfig::cluster_tolerance (see there why not 5 cm)
    ec.setMinClusterSize(30);
    ec.setSearchMethod(tree);
    ec.setInputCloud(filtered);
    std::vector<pcl::PointIndices> clusters;
    ec.extract(clusters);
    ms.pre.push_back(ms_since(t0));

    // --- tracking
    t0 = std::chrono::steady_clock::now();
    std::vector<PclTrack> kept_tracks;
    for (PclTrack& t : tracks_) {
      const PclModel& m = models_[static_cast<size_t>(t.model)];
      pcl::CropBox<pcl::PointXYZ> crop;
      crop.setInputCloud(filtered);
      crop.setMin(Eigen::Vector4f(m.box_min.x() - 0.02f, m.box_min.y() - 0.02f, m.box_min.z() - 0.02f, 1));
      crop.setMax(Eigen::Vector4f(m.box_max.x() + 0.02f, m.box_max.y() + 0.02f, m.box_max.z() + 0.02f, 1));
      crop.setTransform(Eigen::Affine3f(t.T_table_object.inverse().matrix()));  // points → object frame
      Cloud::Ptr box(new Cloud);
      crop.filter(*box);
      Cloud::Ptr src(new Cloud);
      pcl::VoxelGrid<pcl::PointXYZ> vg;
      vg.setInputCloud(box);
      vg.setLeafSize(0.003f, 0.003f, 0.003f);
      vg.filter(*src);
      if (src->size() < 20) continue;  // lost
      pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
      icp.setInputSource(src);
      icp.setInputTarget(m.cloud);
      icp.setSearchMethodTarget(m.tree, true);  // the model's tree, built once
      icp.setMaxCorrespondenceDistance(0.025);  // §4.3: 2.5 cm
      icp.setMaximumIterations(30);
      icp.setTransformationEpsilon(1e-9);
      icp.setEuclideanFitnessEpsilon(1e-9);
      Cloud aligned;
      icp.align(aligned, t.T_table_object.inverse().matrix());  // source (table) → target (object)
      Pose T_object_table;
      T_object_table.matrix() = icp.getFinalTransformation();
      const double fitness = icp.getFitnessScore(0.01);
      if (!icp.hasConverged() || fitness > 0.004 * 0.004) {
        lost_.push_back({t.model, t.T_table_object});
        continue;
      }
      t.T_table_object = T_object_table.inverse();
      // Re-orthonormalise (float drift over many frames).
      t.T_table_object.linear() = Eigen::Quaternionf(t.T_table_object.linear()).normalized().toRotationMatrix();
      kept_tracks.push_back(t);
    }
    tracks_ = kept_tracks;
    ms.trk.push_back(ms_since(t0));

    // --- recognition
    t0 = std::chrono::steady_clock::now();
    rejected_.erase(std::remove_if(rejected_.begin(), rejected_.end(), [&](const Rejected& r) { return time_s - r.time_s > 0.5; }),
                    rejected_.end());
    for (const auto& c : clusters) {
      bool border = false;
      Eigen::Vector3f lo = Eigen::Vector3f::Constant(1e9f), hi = -lo;
      for (const int k : c.indices) {
        const int px = pixel[static_cast<size_t>(kept[static_cast<size_t>(k)])];
        const int x = px % width_, y = px / width_;
        border |= x < 3 || y < 3 || x >= width_ - 3 || y >= height_ - 3;
        const auto& p = (*filtered)[static_cast<size_t>(k)];
        lo = lo.cwiseMin(p.getVector3fMap()), hi = hi.cwiseMax(p.getVector3fMap());
      }
      if (border) continue;
      if (claimed(*filtered, c)) continue;
      const Eigen::Vector3f centre = (lo + hi) / 2;
      const int n = static_cast<int>(c.indices.size());
      if (std::any_of(rejected_.begin(), rejected_.end(),
                      [&](const Rejected& r) { return (r.centre - centre).norm() < 0.01f && std::abs(r.points - n) < n / 5; }))
        continue;
      if (!recognise(filtered, c)) rejected_.push_back({centre, n, time_s});
    }
    ms.rec.push_back(ms_since(t0));
    ms.total.push_back(ms_since(t_frame));
    return tracks_;
  }

 private:
  struct Rejected {
    Eigen::Vector3f centre;
    int points;
    double time_s;
  };

  bool claimed(const Cloud& cloud, const pcl::PointIndices& c) const {
    for (const PclTrack& t : tracks_) {
      const PclModel& m = models_[static_cast<size_t>(t.model)];
      const Pose T = t.T_table_object.inverse();
      int inside = 0;
      for (const int k : c.indices) {
        const Eigen::Vector3f o = T * cloud[static_cast<size_t>(k)].getVector3fMap();
        inside += (o.array() >= m.box_min.array() - 0.01f).all() && (o.array() <= m.box_max.array() + 0.01f).all();
      }
      if (inside >= 0.3 * static_cast<double>(c.indices.size())) return true;
    }
    return false;
  }

 public:
  int attempts() const { return attempts_; }

  // One recognition attempt on a cluster: the model found (-1: none) and its pose. The pipeline's
  // recognition stage calls it for every unclaimed, not recently rejected cluster; the bench's
  // per-attempt comparison calls it on FlowPut's clusters.
  int recognise_cluster(const Cloud::Ptr& cloud, const pcl::PointIndices& c, Pose& best_T) const {
    pcl::PCA<pcl::PointXYZ> pca;
    pca.setInputCloud(cloud);
    pcl::IndicesPtr idx(new pcl::Indices(c.indices));
    pca.setIndices(idx);
    const Eigen::Vector2f mean = pca.getMean().head<2>();
    const float yaw = std::atan2(pca.getEigenVectors()(1, 0), pca.getEigenVectors()(0, 0));
    Cloud::Ptr pts(new Cloud);
    pcl::copyPointCloud(*cloud, c.indices, *pts);
    Cloud::Ptr src(new Cloud);
    pcl::VoxelGrid<pcl::PointXYZ> vg;
    vg.setInputCloud(pts);
    vg.setLeafSize(0.003f, 0.003f, 0.003f);
    vg.filter(*src);
    // The cluster's extent along and across its principal axis, and its height: a model is tried
    // only when its top view can hold the cluster and the cluster covers most of it (as FlowPut's
    // gate; without it a 30-point patch of table noise fits any flat part of any model).
    const Eigen::Vector2f ax(std::cos(yaw), std::sin(yaw));
    float a_lo = 1e9f, a_hi = -1e9f, b_lo = 1e9f, b_hi = -1e9f, top = 0;
    for (const auto& p : *pts) {
      const Eigen::Vector2f q = p.getVector3fMap().head<2>() - mean;
      a_lo = std::min(a_lo, q.dot(ax)), a_hi = std::max(a_hi, q.dot(ax));
      b_lo = std::min(b_lo, q.x() * -ax.y() + q.y() * ax.x()), b_hi = std::max(b_hi, q.x() * -ax.y() + q.y() * ax.x());
      top = std::max(top, p.z);
    }
    int best_model = -1;
    double best_score = 0.002;  // §4.2: accepted under 2 mm mean distance
    for (size_t mi = 0; mi < models_.size(); ++mi) {
      const PclModel& m = models_[mi];
      const Eigen::Vector3f ext = m.box_max - m.box_min;
      const float major = std::max(ext.x(), ext.y()), minor = std::min(ext.x(), ext.y());
      if (a_hi - a_lo > major + 0.015f || b_hi - b_lo > minor + 0.015f || top > ext.z() + 0.008f || a_hi - a_lo < 0.6f * major) continue;
      for (const float flip : {0.0f, kPi}) {
        const float a = yaw - m.yaw + flip;
        const Eigen::Vector2f t = mean - Eigen::Rotation2Df(a) * m.mean_xy;
        const Pose guess = planar_pose(t.x(), t.y(), 0, a);
        pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
        icp.setInputSource(src);
        icp.setInputTarget(m.cloud);
        icp.setSearchMethodTarget(m.tree, true);
        icp.setMaxCorrespondenceDistance(0.025);
        icp.setMaximumIterations(30);
        icp.setTransformationEpsilon(1e-9);
        Cloud aligned;
        icp.align(aligned, guess.inverse().matrix());
        // Mean distance of the cluster to the model (its k-d tree).
        double sum = 0;
        pcl::Indices nn(1);
        std::vector<float> d2(1);
        for (const auto& p : aligned) {
          m.tree->nearestKSearch(p, 1, nn, d2);
          sum += std::min(std::sqrt(static_cast<double>(d2[0])), 0.01);
        }
        const double score = aligned.empty() ? 1 : sum / static_cast<double>(aligned.size());
        if (score < best_score) {
          best_score = score, best_model = static_cast<int>(mi);
          best_T.matrix() = icp.getFinalTransformation();
          best_T = best_T.inverse();
        }
      }
    }
    return best_model;
  }

 private:
  bool recognise(const Cloud::Ptr& cloud, const pcl::PointIndices& c) {
    ++attempts_;
    Pose T;
    const int model = recognise_cluster(cloud, c, T);
    if (model < 0) return false;
    tracks_.push_back({model, T});
    return true;
  }

  std::vector<Eigen::Vector3f> rays_;
  int width_, height_;
  Pose T_table_camera_;
  std::vector<PclModel> models_;
  std::vector<PclTrack> tracks_;
  std::vector<PclTrack> lost_;
  std::vector<Rejected> rejected_;
  int attempts_ = 0;
};

#ifdef FLOWPUT_HAVE_PCD
// The real mOSD scenes (shared/data/mosd, Kinect v1): preprocessing only (there is nothing to
// track and no model), PCL's filters against FlowPut's preprocess with the same thresholds (the
// noise-scaled ones of perception/sensor_scale.hpp), scored per object against the labels as in
// bench/perception_real/mosd_bench.
struct PrScore {
  double precision = 0, recall = 0;
  int objects = 0;
};

PrScore score_labels(const PointSet& cloud, const std::vector<int>& cluster_of_pixel, const std::vector<float>& height, float threshold) {
  std::map<int, std::map<int, int>> by_object;
  std::map<int, int> size, all;
  for (size_t i = 0; i < cloud.size(); ++i) {
    const int c = cluster_of_pixel[i];
    if (c >= 0) ++size[c];
    const int l = static_cast<int>(cloud.labels[i]);
    if (l < 20 || !cloud.points[i].allFinite()) continue;
    ++all[l / 10];
    if (height[i] > threshold) ++by_object[l / 10][c];
  }
  PrScore s;
  for (const auto& [o, m] : by_object) {
    if (all[o] < 100) continue;
    int total = 0, best = 0, best_c = -1;
    for (const auto& [c, k] : m) {
      total += k;
      if (c >= 0 && k > best) best = k, best_c = c;
    }
    ++s.objects;
    s.recall += total ? static_cast<double>(best) / total : 0;
    s.precision += best_c >= 0 ? static_cast<double>(best) / size[best_c] : 0;
  }
  if (s.objects) s.precision /= s.objects, s.recall /= s.objects;
  return s;
}

int run_mosd(const std::string& out) {
  const std::filesystem::path dir = std::filesystem::path(FLOWPUT_SHARED_DATA_DIR) / "mosd";
  if (!std::filesystem::exists(dir)) {
    std::fprintf(stderr, "pcl_reference_bench: %s absent (shared/data is absent)\n", dir.c_str());
    return 2;
  }
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir))
    if (e.path().extension() == ".pcd") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::ostringstream md;
  md << "| scene | PCL P / R | FlowPut P / R | PCL ms | FlowPut ms | PCL / FlowPut |\n|---|---|---|---|---|---|\n";
  char buf[256];
  std::vector<double> ratios;
  for (const auto& f : files) {
    const PointSet cloud = load_pcd(f.string());
    const perception::CloudFrame frame = perception::frame_from_cloud(cloud);
    const perception::TablePlaneFit plane = perception::fit_table_plane(perception::valid_points(frame));
    if (!plane.ok) continue;
    const Pose T_table_camera = plane.T_camera_table.inverse();
    perception::SensorScale sc;
    sc.depth_m = frame.median_depth, sc.pixel_m = frame.pixel_at_median_depth, sc.noise_sigma_m = perception::kinect_v1_sigma(frame.median_depth);
    const perception::PreprocessConfig cfg = perception::scaled_preprocess_config(sc);
    std::vector<double> t_fp, t_pcl;
    perception::PreprocessResult r;
    std::vector<int> pcl_label(cloud.size(), -1);
    std::vector<float> height(cloud.size(), NAN);
    for (int rep = 0; rep < 3; ++rep) {
      auto t0 = std::chrono::steady_clock::now();
      r = perception::preprocess(frame.depth, frame.rays, T_table_camera, cfg);
      t_fp.push_back(ms_since(t0));
      t0 = std::chrono::steady_clock::now();
      Cloud::Ptr c(new Cloud);
      std::vector<int> pixel;
      for (size_t i = 0; i < frame.depth.size(); ++i)
        if (frame.depth.data[i] > 0) {
          const Eigen::Vector3f p = T_table_camera * (frame.rays[i] * frame.depth.data[i]);
          c->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
          pixel.push_back(static_cast<int>(i));
        }
      pcl::PassThrough<pcl::PointXYZ> pass;
      pass.setInputCloud(c);
      pass.setFilterFieldName("z");
      pass.setFilterLimits(cfg.height_threshold, 1.0f);
      pcl::Indices above_idx;
      pass.filter(above_idx);
      Cloud::Ptr above(new Cloud);
      pcl::copyPointCloud(*c, above_idx, *above);
      pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
      ror.setInputCloud(above);
      ror.setRadiusSearch(cfg.neighbour_radius);
      ror.setMinNeighborsInRadius(cfg.min_neighbours);
      pcl::Indices ror_idx;
      ror.filter(ror_idx);
      Cloud::Ptr filtered(new Cloud);
      pcl::copyPointCloud(*above, ror_idx, *filtered);
      pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
      tree->setInputCloud(filtered);
      pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
      ec.setClusterTolerance(cfg.cluster_tolerance);
      ec.setMinClusterSize(cfg.min_cluster_points);
      ec.setSearchMethod(tree);
      ec.setInputCloud(filtered);
      std::vector<pcl::PointIndices> clusters;
      ec.extract(clusters);
      t_pcl.push_back(ms_since(t0));
      std::fill(pcl_label.begin(), pcl_label.end(), -1);
      for (size_t k = 0; k < clusters.size(); ++k)
        for (const int j : clusters[k].indices)
          pcl_label[static_cast<size_t>(pixel[static_cast<size_t>(above_idx[static_cast<size_t>(ror_idx[static_cast<size_t>(j)])])])] = static_cast<int>(k);
    }
    for (size_t i = 0; i < cloud.size(); ++i) height[i] = r.height.data[i];
    const PrScore a = score_labels(cloud, pcl_label, height, cfg.height_threshold), b = score_labels(cloud, r.labels.data, height, cfg.height_threshold);
    const double ratio = median(t_pcl) / median(t_fp);
    ratios.push_back(ratio);
    std::snprintf(buf, sizeof buf, "| %s | %.0f %% / %.0f %% | %.0f %% / %.0f %% | %.1f | %.1f | %.1f× |\n", f.stem().c_str(), 100 * a.precision, 100 * a.recall,
                  100 * b.precision, 100 * b.recall, median(t_pcl), median(t_fp), ratio);
    md << buf;
  }
  std::snprintf(buf, sizeof buf, "\nMedian ratio over the scenes: %.1f×.\n", median(ratios));
  md << buf;
  std::ofstream(out) << md.str();
  return 0;
}
#endif

}  // namespace

int main(int argc, char** argv) {
  if (argc > 1 && std::string(argv[1]) == "--mosd") {
#ifdef FLOWPUT_HAVE_PCD
    return run_mosd(argc > 2 ? argv[2] : "/dev/stdout");
#else
    std::fprintf(stderr, "pcl_reference_bench: built without the PCD reader\n");
    return 2;
#endif
  }
  // Profiling: FlowPut's Perception alone over the frames (for callgrind), no PCL, no output.
  const bool flowput_only = argc > 1 && std::string(argv[1]) == "--flowput-only";
  if (flowput_only) ++argv, --argc;
  const std::string scenario = argc > 1 ? argv[1] : "cluttered_table";
  sim::Simulator sim{sim::load_scenario(sim::resolve_scenario(scenario))};
  const int frames = argc > 2 ? std::stoi(argv[2]) : sim.num_frames();
  perception::ModelDatabase db;
  for (size_t k = 0; k < sim.object_models().size(); ++k) db.add(perception::ObjectModel(sim.scenario().objects[k].name, sim.object_models()[k]));
  std::vector<bool> square(db.size());
  for (size_t i = 0; i < db.size(); ++i) square[i] = db.candidate_yaws(i).size() == 4;

  perception::Perception flowput(db, sim.depth_camera(), sim.T_table_camera());
  if (flowput_only) {
    BopFrame f;
    int attempts = 0;
    for (int i = 0; i < frames; ++i) {
      sim.frame(i, f);
      attempts += flowput.process(f.depth, f.timestamp_s).recognition_attempts;
    }
    std::printf("%d frames, %d recognition attempts\n", frames, attempts);
    return 0;
  }
  PclPipeline pcl_pipe(db, sim.depth_camera(), sim.T_table_camera());
  StageMs fp_ms, pcl_ms;
  int fp_attempts = 0;
  std::vector<Accuracy> fp_acc(db.size()), pcl_acc(db.size());
  BopFrame f;
  for (int i = 0; i < frames; ++i) {
    sim.frame(i, f);
    const sim::SceneState gt = sim.state_at(f.timestamp_s);
    // Alternate which pipeline runs first, so neither always finds a warm cache.
    std::vector<PclTrack> pcl_tracks;
    perception::FrameResult r;
    if (i % 2) {
      pcl_tracks = pcl_pipe.process(f.depth, f.timestamp_s, pcl_ms);
      r = flowput.process(f.depth, f.timestamp_s);
    } else {
      r = flowput.process(f.depth, f.timestamp_s);
      pcl_tracks = pcl_pipe.process(f.depth, f.timestamp_s, pcl_ms);
    }
    fp_ms.pre.push_back(r.timings.preprocess_ms), fp_ms.trk.push_back(r.timings.tracking_ms);
    fp_ms.rec.push_back(r.timings.recognition_ms), fp_ms.total.push_back(r.timings.total_ms);
    fp_attempts += r.recognition_attempts;
    for (size_t k = 0; k < db.size(); ++k) {
      ++fp_acc[k].frames_expected, ++pcl_acc[k].frames_expected;
      for (const auto& o : r.objects)
        if (o.model == static_cast<int>(k) && o.status != perception::TrackStatus::lost) {
          double t, a;
          pose_error(o.T_table_object, gt.T_table_object[k], square[k], t, a);
          fp_acc[k].t_mm.push_back(t), fp_acc[k].r_deg.push_back(a), ++fp_acc[k].frames_tracked;
          if (fp_acc[k].recognised_frame < 0) fp_acc[k].recognised_frame = i;
          break;
        }
      for (const auto& o : pcl_tracks)
        if (o.model == static_cast<int>(k)) {
          double t, a;
          pose_error(o.T_table_object, gt.T_table_object[k], square[k], t, a);
          pcl_acc[k].t_mm.push_back(t), pcl_acc[k].r_deg.push_back(a), ++pcl_acc[k].frames_tracked;
          if (pcl_acc[k].recognised_frame < 0) pcl_acc[k].recognised_frame = i;
          break;
        }
    }
  }

  std::ostringstream md;
  char buf[512];
  md << "| stage | paper (§8.1) | PCL pipeline, median (p90) | FlowPut, median (p90) | PCL / FlowPut (medians) | target ≥ 10× |\n"
        "|---|---|---|---|---|---|\n";
  const auto row = [&](const char* name, const char* paper, const std::vector<double>& p, const std::vector<double>& q) {
    const double ratio = median(q) > 0 ? median(p) / median(q) : 0;
    std::snprintf(buf, sizeof buf, "| %s | %s | %.2f ms (%.2f) | %.2f ms (%.2f) | %.1f× | %s |\n", name, paper, median(p), percentile(p, 0.9), median(q),
                  percentile(q, 0.9), ratio, ratio >= 10 ? "met" : "not met");
    md << buf;
  };
  row("preprocessing", "15.6 ms", pcl_ms.pre, fp_ms.pre);
  row("tracking", "4.3 ms", pcl_ms.trk, fp_ms.trk);
  row("recognition", "1.2 ms", pcl_ms.rec, fp_ms.rec);
  row("**whole frame**", "19.9 ms", pcl_ms.total, fp_ms.total);
  // Recognition happens in the first frames only; its cost there is what a new object costs.
  // Frame 0 again on fresh pipelines (the same models and databases, whose search structures —
  // PCL's k-d trees, FlowPut's distance grids — are built before the first frame on both sides),
  // three times each, alternating which runs first.
  std::vector<double> pcl_scratch{pcl_ms.rec[0]}, fp_scratch{fp_ms.rec[0]};
  {
    sim.frame(0, f);
    for (int rep = 0; rep < 2; ++rep) {
      StageMs a;
      perception::FrameResult r;
      PclPipeline pp(db, sim.depth_camera(), sim.T_table_camera());
      perception::Perception fp(db, sim.depth_camera(), sim.T_table_camera());
      if (rep % 2 == 0) {
        r = fp.process(f.depth, f.timestamp_s);
        (void)pp.process(f.depth, f.timestamp_s, a);
      } else {
        (void)pp.process(f.depth, f.timestamp_s, a);
        r = fp.process(f.depth, f.timestamp_s);
      }
      pcl_scratch.push_back(a.rec[0]), fp_scratch.push_back(r.timings.recognition_ms);
    }
  }
  row("recognition from scratch (frame 0, 3 runs)", "–", pcl_scratch, fp_scratch);
  // Per attempt, like with like: the same clusters (FlowPut's preprocessing of frame 0, those off
  // the border) given to each pipeline's recognition of one cluster, three times each.
  struct Attempt {
    int points;
    double pcl_ms, fp_ms;
    int pcl_model, fp_model;
    double pcl_t_mm, fp_t_mm;
  };
  std::vector<Attempt> attempts;
  {
    sim.frame(0, f);
    const sim::SceneState gt = sim.state_at(f.timestamp_s);
    const perception::PreprocessResult pre = perception::preprocess(f.depth, pixel_rays(sim.depth_camera()), sim.T_table_camera(), {});
    const PclPipeline pp(db, sim.depth_camera(), sim.T_table_camera());
    const perception::RecognitionConfig rc;
    const auto truth_error = [&](int model, const Pose& T) {
      return model < 0 ? 0.0 : 1e3 * static_cast<double>(translation_distance(T, gt.T_table_object[static_cast<size_t>(model)]));
    };
    for (const perception::Cluster& c : pre.clusters) {
      if (c.touches_border) continue;
      Cloud::Ptr cloud(new Cloud);
      pcl::PointIndices all;
      for (const auto& p : c.points_table) {
        all.indices.push_back(static_cast<int>(cloud->size()));
        cloud->push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
      }
      std::vector<double> tp, tf;
      Attempt a{static_cast<int>(c.points_table.size()), 0, 0, -1, -1, 0, 0};
      for (int rep = 0; rep < 3; ++rep) {
        Pose T;
        auto t0 = std::chrono::steady_clock::now();
        a.pcl_model = pp.recognise_cluster(cloud, all, T);
        tp.push_back(ms_since(t0));
        a.pcl_t_mm = truth_error(a.pcl_model, T);
        t0 = std::chrono::steady_clock::now();
        const perception::RecognitionResult rr = perception::recognize(c.points_table, db, rc);
        tf.push_back(ms_since(t0));
        a.fp_model = rr.found ? rr.model : -1;
        a.fp_t_mm = truth_error(a.fp_model, rr.T_table_object);
      }
      a.pcl_ms = median(tp), a.fp_ms = median(tf);
      attempts.push_back(a);
    }
  }
  {
    std::vector<double> p, q;
    for (const auto& a : attempts) p.push_back(a.pcl_ms), q.push_back(a.fp_ms);
    row("recognition per cluster attempt (same clusters)", "–", p, q);
  }
  std::snprintf(buf, sizeof buf,
                "\nRecognition attempts over the %d frames (clusters neither claimed by a track nor rejected in the last 0.5 s): PCL %d, "
                "FlowPut %d.\n",
                frames, pcl_pipe.attempts(), fp_attempts);
  md << buf;
  md << "\nPer attempt, frame 0's clusters off the border (FlowPut's preprocessing), each recognised by both (medians of 3 runs; "
        "the translation error of what was found against the truth):\n\n"
        "| cluster | points | PCL: found | PCL ms | FlowPut: found | FlowPut ms | PCL / FlowPut |\n|---|---|---|---|---|---|---|\n";
  for (size_t k = 0; k < attempts.size(); ++k) {
    const Attempt& a = attempts[k];
    const auto found = [&](int model, double t_mm) {
      if (model < 0) return std::string("nothing");
      char b[128];
      std::snprintf(b, sizeof b, "%s (%.2f mm)", db.model(static_cast<size_t>(model)).name().c_str(), t_mm);
      return std::string(b);
    };
    std::snprintf(buf, sizeof buf, "| %zu | %d | %s | %.2f | %s | %.2f | %.1f× |\n", k, a.points, found(a.pcl_model, a.pcl_t_mm).c_str(), a.pcl_ms,
                  found(a.fp_model, a.fp_t_mm).c_str(), a.fp_ms, a.fp_ms > 0 ? a.pcl_ms / a.fp_ms : 0.0);
    md << buf;
  }
  std::snprintf(buf, sizeof buf, "\nFrame 0 of the run (everything recognised from scratch): PCL %.1f ms, FlowPut %.1f ms of recognition.\n",
                pcl_ms.rec[0], fp_ms.rec[0]);
  md << buf;
  md << "\n| object | pipeline | recognised in frame | frames tracked | translation median / max | rotation median / max |\n"
        "|---|---|---|---|---|---|\n";
  for (size_t k = 0; k < db.size(); ++k)
    for (int which = 0; which < 2; ++which) {
      const Accuracy& a = which ? fp_acc[k] : pcl_acc[k];
      std::snprintf(buf, sizeof buf, "| %s%s | %s | %d | %d / %d | %.2f / %.2f mm | %.2f / %.2f° |\n", db.model(k).name().c_str(), square[k] ? " (square)" : "",
                    which ? "FlowPut" : "PCL", a.recognised_frame, a.frames_tracked, a.frames_expected, median(a.t_mm),
                    a.t_mm.empty() ? 0 : *std::max_element(a.t_mm.begin(), a.t_mm.end()), median(a.r_deg),
                    a.r_deg.empty() ? 0 : *std::max_element(a.r_deg.begin(), a.r_deg.end()));
      md << buf;
    }
  if (argc > 3) std::ofstream(argv[3]) << md.str();
  else std::fputs(md.str().c_str(), stdout);
  return 0;
}
