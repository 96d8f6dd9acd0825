#pragma once
// §6.1's photo browser: a 3D-printed relief map is lit with its map, a context map grows around
// it on free surface, and touching a landmark (a touch region of the model) shows that landmark's
// photo beside it, joined to it by a leader line. A touch chooses on release (a tap: down and up on
// the region while the relief stands still). Photos follow the relief when it moves; a
// pinned photo stays where it is. At most `max_photos` are shown: a new one replaces the oldest
// unpinned one. A touch during which the relief moves is the hand carrying it, not a choice.
// Plain logic (app.hpp); not thread-safe.
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "apps/app.hpp"
#include "core/mesh.hpp"
#include "touch/touch_regions.hpp"

namespace flowput::apps {

struct Landmark {
  std::string region;                  // touch region name on the model
  std::string title;                   // shown on the photo
  Eigen::Vector3f anchor = Eigen::Vector3f::Zero();  // object frame: where the leader line ends
  render::ImagePtr photo;
};

struct PhotoBrowserConfig {
  std::string model = "relief_map";    // the model name of the relief
  Eigen::Vector2f photo_size = Eigen::Vector2f(0.12f, 0.09f);   // metres at scale 1
  int max_photos = 3;
  Eigen::Vector2f context_size = Eigen::Vector2f(0.62f, 0.62f); // metres
};

class PhotoBrowser : public App {
 public:
  PhotoBrowser(std::vector<Landmark> landmarks, render::ImagePtr map_texture, render::ImagePtr context, PhotoBrowserConfig cfg = {});

  std::string name() const override { return "photo browser"; }
  AppOutput update(const AppFrame& frame) override;
  // "pin REGION" pins that landmark's photo where it is now shown, "unpin REGION" frees it.
  bool act(const std::string& action, double time_s) override;

  // Regions whose photos are shown, oldest first.
  std::vector<std::string> shown() const;
  bool pinned(const std::string& region) const;
  const std::vector<Landmark>& landmarks() const { return landmarks_; }

 private:
  struct Shown {
    std::string region;
    bool pinned = false;
  };
  std::vector<Landmark> landmarks_;
  render::ImagePtr texture_, context_;
  PhotoBrowserConfig cfg_;
  std::vector<Shown> shown_;
  std::vector<AppEvent> pending_;  // from act(), reported by the next update
  std::map<int, std::string> taps_;  // touch id -> region, between down and up
  int relief_id_ = 0;
  bool recognised_ = false;
};

// One landmark per region of `regions` (e.g. scenarios/regions/relief_map.regions.json), anchored
// at the highest vertex of `mesh` inside it (the region's volumes), with a generated photo
// captioned with its title (known names: peak, second_peak, east_hill, west_hill; else the name).
std::vector<Landmark> relief_landmarks(const TriangleMesh& mesh, const touch::RegionSet& regions);

}  // namespace flowput::apps
