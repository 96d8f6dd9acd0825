// `--tuio HOST:PORT[,x0,y0,x1,y1]` and the config file's `tuio` key (without liblo too).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "core/error.hpp"
#include "server/server_config.hpp"
#include "server/tuio_config.hpp"

namespace fs = std::filesystem;
using namespace flowput;
using namespace flowput::server;

TEST(TuioSpec, TargetAloneKeepsTheBaseArea) {
  TuioConfig base;
  base.x_min = -0.3f, base.keepalive_s = 2;
  const TuioConfig c = parse_tuio_spec("10.0.0.2:3334", base);
  EXPECT_EQ(c.target, "10.0.0.2:3334");
  EXPECT_EQ(c.x_min, -0.3f);
  EXPECT_EQ(c.x_max, base.x_max);
  EXPECT_EQ(c.keepalive_s, 2);
}

TEST(TuioSpec, TheAreaIsX0Y0X1Y1) {
  const TuioConfig c = parse_tuio_spec("127.0.0.1:3333,-0.4,-0.25,0.6,0.35");
  EXPECT_EQ(c.target, "127.0.0.1:3333");
  EXPECT_FLOAT_EQ(c.x_min, -0.4f);
  EXPECT_FLOAT_EQ(c.y_min, -0.25f);
  EXPECT_FLOAT_EQ(c.x_max, 0.6f);
  EXPECT_FLOAT_EQ(c.y_max, 0.35f);
}

TEST(TuioSpec, MalformedSpecsAreInputErrorsNamingTheFlag) {
  for (const std::string s : {"", ",0,0,1,1", "h:1,0,0,1", "h:1,0,0,1,1,2", "h:1,a,0,1,1", "h:1,0,0,1,", "h:1,0.5,0,0.5,1", "h:1,0,1,1,0",
                              "h:1,0,0,nan,1", "h:1,0,0,20,1"}) {
    try {
      parse_tuio_spec(s);
      ADD_FAILURE() << "'" << s << "' accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("--tuio " + s), std::string::npos) << e.what();
    }
  }
}

namespace {
fs::path write_config(const std::string& text) {
  const fs::path p = fs::temp_directory_path() / ("flowput_tuio_config_" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(p) << text;
  return p;
}
}  // namespace

TEST(TuioSpec, TheConfigFileKey) {
  const fs::path p = write_config("tuio: {target: \"127.0.0.1:4444\", area: [-0.5, -0.3, 0.5, 0.3], keepalive_s: 0.5}\n");
  const ServerConfig c = load_server_config(p);
  ASSERT_TRUE(c.tuio.has_value());
  EXPECT_EQ(c.tuio->target, "127.0.0.1:4444");
  EXPECT_FLOAT_EQ(c.tuio->x_min, -0.5f);
  EXPECT_FLOAT_EQ(c.tuio->y_max, 0.3f);
  EXPECT_DOUBLE_EQ(c.tuio->keepalive_s, 0.5);
  EXPECT_FALSE(load_server_config(write_config("move_threshold: 0.003\n")).tuio.has_value()) << "off unless the key is there";
  for (const std::string bad : {"tuio: {area: [0, 0, 1]}\n", "tuio: {area: [1, 0, 0, 1]}\n", "tuio: {port: 3}\n", "tuio: {target: \"\"}\n"}) {
    try {
      load_server_config(write_config(bad));
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(p.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("tuio"), std::string::npos) << e.what();
    }
  }
  fs::remove(p);
}
