// docs/EXTENDING.md's frame source (a folder of depth PNGs) and model reader (OFF files), used as
// an extender would: perception runs on the source's frames with the model read from OFF, and
// finds the object where the simulator put it.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <unistd.h>

#include "../../docs/examples/extending/depth_folder_source.hpp"
#include "../../docs/examples/extending/off_model.hpp"
#include "io/image_io.hpp"
#include "perception/pipeline.hpp"
#include "sim/shapes.hpp"
#include "sim/simulator.hpp"

namespace {
using namespace flowput;
namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("flowput_extending_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// The mesh as an OFF file in millimetres, polygons as triangles (full float precision).
void write_off_mm(const fs::path& path, const TriangleMesh& m) {
  std::ofstream out(path);
  out << "OFF\n" << m.vertices.size() << " " << m.triangles.size() << " 0\n" << std::setprecision(9);
  for (const auto& v : m.vertices) out << 1e3f * v.x() << " " << 1e3f * v.y() << " " << 1e3f * v.z() << "\n";
  for (const auto& t : m.triangles) out << "3 " << t.x() << " " << t.y() << " " << t.z() << "\n";
}

TEST(ExtendingOffModel, ReadsTheMeshBackInMetresAndNamesTheFileWhenBroken) {
  const TriangleMesh car = sim::make_shape("toy_car");
  const fs::path dir = temp_dir("off");
  write_off_mm(dir / "car.off", car);
  const TriangleMesh back = example::read_off((dir / "car.off").string(), LengthUnit::mm);
  ASSERT_EQ(back.vertices.size(), car.vertices.size());
  ASSERT_EQ(back.triangles, car.triangles);
  // 9 significant digits of millimetres, times 1e-3 in float: within a few float ulps of 0.1 m.
  for (size_t k = 0; k < car.vertices.size(); ++k) EXPECT_LT((back.vertices[k] - car.vertices[k]).norm(), 1e-6f) << k;
  EXPECT_EQ(back.name, "car");
  // A quad becomes two triangles of a fan.
  std::ofstream(dir / "quad.off") << "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n";
  EXPECT_EQ(example::read_off((dir / "quad.off").string()).triangles.size(), 2u);
  // Broken files: an InputError whose where() is the file.
  std::ofstream(dir / "bad.off") << "OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 7\n";
  try {
    example::read_off((dir / "bad.off").string());
    ADD_FAILURE() << "a corner index past the vertices was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where(), (dir / "bad.off").string());
    EXPECT_NE(std::string(e.what()).find("face 0"), std::string::npos) << e.what();
  }
  EXPECT_THROW(example::read_off((dir / "missing.off").string()), InputError);
  fs::remove_all(dir);
}

// Places and yaws varied: perception on the folder's frames finds the car within the paper's
// 3 mm and 5° (§8.2) of the simulator's pose in every frame after the first (the 1 mm depth steps
// of the PNGs are below the sensor noise the simulator adds).
TEST(ExtendingDepthFolderSource, PerceptionOnItsFramesFindsTheObjectWhereTheSimulatorPutIt) {
  const std::vector<std::array<float, 3>> poses = {{0.05f, 0.02f, 20}, {-0.12f, 0.08f, 135}, {0.15f, -0.1f, -70}};
  for (size_t p = 0; p < poses.size(); ++p) {
    const auto [x, y, yaw] = poses[p];
    const std::string yaml = "frames: 6\nobjects:\n  - {name: car, model: toy_car, pose: [" + std::to_string(x) + ", " +
                             std::to_string(y) + ", " + std::to_string(yaw) + "]}\n";
    const sim::Simulator sim(sim::parse_scenario(yaml, "car.yaml"));
    const fs::path dir = temp_dir("source" + std::to_string(p));
    for (int i = 0; i < sim.scenario().frames; ++i) {
      char name[16];
      std::snprintf(name, sizeof name, "%04d.png", i + 1);
      write_depth_png((dir / name).string(), sim.frame(i).depth, 1.0);
    }
    write_off_mm(dir / "toy_car.off", sim.object_models()[0]);

    perception::ModelDatabase db;
    db.add(example::load_off_model("toy_car", (dir / "toy_car.off").string(), LengthUnit::mm));
    example::DepthFolderSource source(dir, sim.depth_camera(), sim.T_table_camera(), 30);
    perception::Perception perception(db, sim.depth_camera(), sim.T_table_camera());
    sensor::SensorFrame f;
    int frames = 0;
    while (source.next(f)) {
      ASSERT_TRUE(f.T_table_camera.has_value());
      const perception::FrameResult r = perception.process(f.depth, f.timestamp_s);
      const Pose truth = sim.state_at(f.timestamp_s).T_table_object[0];
      ASSERT_EQ(r.objects.size(), 1u) << "pose " << p << " frame " << f.index;
      EXPECT_EQ(r.objects[0].model_name, "toy_car");
      EXPECT_LT(translation_distance(r.objects[0].T_table_object, truth), 0.003f) << "pose " << p << " frame " << f.index;
      EXPECT_LT(rotation_distance(r.objects[0].T_table_object, truth), 5 * static_cast<float>(M_PI) / 180) << "pose " << p;
      ++frames;
    }
    EXPECT_EQ(frames, sim.scenario().frames);
    EXPECT_EQ(source.status().state, sensor::SourceState::ended);
    fs::remove_all(dir);
  }
}

TEST(ExtendingDepthFolderSource, ABadImageIsSkippedWithItsNameAndTheNextOneIsRead) {
  const fs::path dir = temp_dir("bad");
  write_depth_png((dir / "0001.png").string(), DepthImage(8, 6, 0.8f), 1.0);
  std::ofstream(dir / "0002.png") << "not a png";
  write_depth_png((dir / "0003.png").string(), DepthImage(8, 6, 0.9f), 1.0);
  example::DepthFolderSource source(dir, CameraModel{}, Pose::Identity(), 30);
  sensor::SensorFrame f;
  ASSERT_TRUE(source.next(f));
  EXPECT_FLOAT_EQ(f.depth.at(3, 3), 0.8f);
  try {
    source.next(f);
    ADD_FAILURE() << "a file that is no PNG was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("0002.png"), std::string::npos) << e.what();
  }
  EXPECT_EQ(source.status().state, sensor::SourceState::running);
  EXPECT_EQ(source.status().bad_frames, 1);
  ASSERT_TRUE(source.next(f));
  EXPECT_FLOAT_EQ(f.depth.at(3, 3), 0.9f);
  EXPECT_EQ(f.index, 1);
  EXPECT_FALSE(source.next(f));
  EXPECT_EQ(source.status().state, sensor::SourceState::ended);
  source.restart();
  EXPECT_TRUE(source.next(f));
  EXPECT_EQ(f.index, 0);
  EXPECT_THROW(example::DepthFolderSource(dir / "none", CameraModel{}, Pose::Identity(), 30), InputError);
  fs::remove_all(dir);
}

}  // namespace
