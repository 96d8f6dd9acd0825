#pragma once
// An app: a button beside each recognised model ("taps-toy_car") that counts the taps on it.
#include <map>
#include <memory>
#include <string>

#include "apps/app.hpp"

namespace example {
using namespace flowput;

class TapCounterApp final : public apps::App {
 public:
  std::string name() const override { return "tap counter"; }

  apps::AppOutput update(const apps::AppFrame& frame) override {
    apps::AppOutput out;
    for (const apps::AppTouch& t : frame.touches) {  // this frame's touches
      if (t.phase != touch::TouchPhase::down || t.on_object) continue;
      for (const apps::ShownElement& s : frame.shown)  // where the layout put my buttons
        if (s.local(t.position_table.head<2>()).x() >= 0) {
          ++taps_[s.id];
          out.events.push_back({frame.time_s, "tapped", s.id});
        }
    }
    for (const apps::AppObject& o : frame.objects) {
      apps::AppElement button;
      button.id = "taps-" + o.model;                    // one per model name
      button.size = {0.08f, 0.05f};                     // metres
      button.object_id = o.id;                          // follows the object
      button.anchor = {0, 0, 0};                        // its origin, object frame
      button.image = image(taps_[button.id]);
      // Pinned once shown, while the object stands still: a button must not move away from the
      // finger coming for it (an arm reaching in makes the surface under it look bad).
      for (const apps::ShownElement& s : frame.shown) button.pinned |= s.id == button.id && !o.moving;
      out.elements.push_back(button);
    }
    return out;
  }

  bool act(const std::string&, double) override { return false; }  // no scripted actions
  int taps(const std::string& button) const { return taps_.count(button) ? taps_.at(button) : 0; }

 private:
  // A bar per tap on a white card (any RGBA image will do: text, a photo, a UI toolkit's output).
  render::ImagePtr image(int taps) {
    auto& cached = images_[taps];
    if (cached) return cached;
    auto img = std::make_shared<render::RgbaImage>(160, 100, render::Rgba8{255, 255, 255, 255});
    for (int k = 0; k < taps && k < 10; ++k)
      for (int y = 20; y < 80; ++y)
        for (int x = 10 + 15 * k; x < 20 + 15 * k; ++x) img->at(x, y) = render::Rgba8{30, 90, 200, 255};
    return cached = img;
  }
  std::map<std::string, int> taps_;
  std::map<int, render::ImagePtr> images_;
};

}  // namespace example
