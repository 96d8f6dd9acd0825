#pragma once
// §6.2's car configurator: touching a part of the toy car (a touch region: roof, tire, bonnet)
// opens a colour palette beside it; touching a swatch on the palette paints that region of the
// car (a colour per region, projected per triangle); an info card beside the car lists the
// configuration. Plain logic (app.hpp); not thread-safe.
#include <map>
#include <string>
#include <vector>

#include "apps/app.hpp"
#include "core/mesh.hpp"
#include "touch/touch_regions.hpp"

namespace flowput::apps {

struct CarConfiguratorConfig {
  std::string model = "toy_car";
  std::vector<std::pair<std::string, render::Rgba8>> palette = {
      {"red", {220, 40, 40, 255}}, {"blue", {40, 90, 230, 255}}, {"yellow", {240, 210, 40, 255}}, {"green", {40, 190, 80, 255}}};
  render::Rgba8 base{255, 255, 255, 255};  // unpainted parts (white light)
  Eigen::Vector2f palette_size = Eigen::Vector2f(0.12f, 0.045f);  // metres
  Eigen::Vector2f info_size = Eigen::Vector2f(0.10f, 0.0625f);    // metres
  double settle_s = 0.6;            // seconds after the palette opens before a swatch touch counts
};

class CarConfigurator : public App {
 public:
  // `mesh` as the renderer draws it (triangle colours are per its triangles).
  CarConfigurator(const TriangleMesh& mesh, touch::RegionSet regions, CarConfiguratorConfig cfg = {});

  std::string name() const override { return "car configurator"; }
  AppOutput update(const AppFrame& frame) override;
  // "select REGION" opens the palette for a region, "paint COLOUR" paints the selected one.
  bool act(const std::string& action, double time_s) override;

  const std::string& selected() const { return selected_; }  // "" = palette closed
  // The colour name of a region ("" = unpainted).
  std::string colour_of(const std::string& region) const;
  // Triangle colours for the current configuration.
  std::vector<render::Rgba8> triangle_colours() const;

 private:
  void select(const std::string& region, const Eigen::Vector3f& anchor, double t, std::vector<AppEvent>& ev);
  void paint(size_t swatch, double t, std::vector<AppEvent>& ev);
  void refresh_info();
  touch::RegionSet regions_;
  CarConfiguratorConfig cfg_;
  std::vector<int> triangle_region_;  // per triangle, -1 none
  std::map<std::string, std::string> painted_;
  std::string selected_;
  Eigen::Vector3f palette_anchor_ = Eigen::Vector3f::Zero();
  double opened_at_ = -1e9;
  render::ImagePtr palette_image_, info_image_;
  std::vector<render::Rgba8> colours_cache_;
  std::vector<AppEvent> pending_;
  int car_id_ = 0;
  bool seen_ = false;
  Eigen::Vector3f info_anchor_ = Eigen::Vector3f::Zero();
};

}  // namespace flowput::apps
