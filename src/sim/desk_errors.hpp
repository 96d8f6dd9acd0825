#pragma once
// Systematic depth errors of a real desk seen by a real time-of-flight camera: what does not
// average away over frames. Applied by the simulator to the clean rendered depth before the
// random noise of depth_noise.hpp. Each error is a depth change Δz (metres, + = farther from the
// camera) added to a pixel:
//
//   1. unit bias field: a fixed per-pixel offset of the camera unit, smooth: a radial bowl
//      (bias_radial_m · r², r the normalised radial distance of depth_noise.hpp) plus a
//      low-frequency field (a seeded grid of N(0, bias_lowfreq_m²) values every
//      bias_cell_frac · image width, smoothstep-interpolated). Fixed per seed, never per frame.
//      Corti et al. (2016) and Sarbolandi et al. (2015) measure a systematic per-pixel error of
//      the Kinect v2 of millimetres that grows toward the image corners; the magnitudes here are
//      fitted to the 16 × 16-pixel block statistics of the mosd tables (noise_compare_bench).
//   2. table warp (pixels of the table only): the table top is not a plane but
//      h(x, y) = −warp_sag_m · (1 − (2x/L_x)²)(1 − (2y/L_y)²)   (a sag, centre lowest)
//               + low-frequency field N(0, warp_lowfreq_m²) every warp_cell_m
//               + a step of ±warp_board_step_m between boards warp_board_width_m wide (along x),
//      in table coordinates (metres, table centre at 0). The ray meets z = h instead of z = 0.
//   3. drift over minutes, from calibration (when the recorded table pose was true) to
//      t = drift_elapsed_s + frame time: a warm-up offset drift_warmup_m · (1 − e^(−t/τ)),
//      τ = drift_warmup_tau_s (Tölgyessy et al. 2021: an Azure Kinect needs 40–50 min to settle;
//      Wasenmüller & Stricker 2016 and Corti et al. 2016 report millimetres of temperature drift
//      of the Kinect v2), and a mount tilt growing at drift_tilt_deg_per_hour about an axis in
//      the image plane at drift_tilt_axis_deg from the image x axis, applied as the first-order
//      depth change of a small camera rotation, Δz = z · (ω_y · x̄ − ω_x · ȳ) (x̄, ȳ the
//      normalised image coordinates; the image does not shift).
//   4. multipath at concave corners: light bounced off an object's side and the table arrives
//      late, so depth is pushed back near where objects stand on the table (Corti et al. 2016,
//      Sarbolandi et al. 2015: distortion of concave geometry). Δz = multipath_m · e^(−d/λ),
//      λ = multipath_decay_m; d = the distance from a table pixel to the nearest "standing"
//      pixel lower than multipath_wall_height_m above the table (image distance × z / f), and
//      the height above the table for those standing pixels themselves.
//   5. material: dark surfaces (low near-IR reflectance ρ: print, notebook covers, dark clutter)
//      are measured at an offset, material_offset_m · clamp((ρ_bright − ρ)/(ρ_bright − ρ_dark),
//      0, 1) (Corti et al. 2016, Tölgyessy et al. 2021 with 18 materials: offsets of millimetres
//      that depend on the surface material).
//
// Objects, clutter and table touches rest on the warped top (the simulator, sim/table_rest.hpp).
// Not modelled: the harmonic "wiggling" error over depth (a constant on a table at one depth),
// multipath between objects, the ground truth of a tilted camera (frames keep the calibrated pose).
//
// Thread safety: DeskErrors::apply() is const and may run on several threads at once.
#include <cstdint>
#include <vector>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/pose.hpp"

namespace flowput::sim {

// The defaults are the `real_desk` preset's (depth_noise_preset()); `enabled` is false outside it.
struct DeskErrorConfig {
  bool enabled = false;  // false → DeskErrors::apply copies its input

  // 1. Unit bias field.
  float bias_radial_m = 0.0010f;    // metres from the centre to the farthest corner (r = 0 → 1)
  float bias_lowfreq_m = 0.0013f;   // metres, σ of the low-frequency field
  float bias_cell_frac = 0.15f;     // grid spacing as a fraction of the image width
  std::uint64_t unit = 1;           // which camera unit: another number, another bias field

  // 2. Table warp (table frame; the size comes from the scenario's table).
  float warp_sag_m = 0.0030f;          // metres, centre below the edges
  float warp_lowfreq_m = 0.0004f;      // metres, σ of the low-frequency part
  float warp_cell_m = 0.30f;           // metres between its grid nodes
  float warp_board_width_m = 0.60f;    // metres; boards run along y, side by side in x; 0 = one board
  float warp_board_step_m = 0.0005f;   // metres, each board at a uniform height in ±this

  // 3. Drift from calibration.
  float drift_elapsed_s = 1800.0f;        // seconds from calibration to frame 0
  float drift_warmup_m = 0.0020f;         // metres, the offset once warm (+ = farther)
  float drift_warmup_tau_s = 900.0f;      // seconds, time constant of the warm-up
  float drift_tilt_deg_per_hour = 0.2f;   // degrees per hour of mount tilt (0.1° over 30 min)
  float drift_tilt_axis_deg = 0.0f;       // degrees from the image x axis to the tilt axis

  // 4. Multipath at concave corners.
  float multipath_m = 0.0030f;            // metres at the corner
  float multipath_decay_m = 0.015f;       // metres, e-folding distance from the corner
  float multipath_wall_height_m = 0.05f;  // metres: standing pixels lower than this make corners

  // 5. Material (near-IR reflectance ρ, 0..1).
  float material_offset_m = 0.0020f;  // metres at ρ <= material_dark (+ = farther)
  float material_bright = 0.60f;      // ρ at and above which there is no offset
  float material_dark = 0.15f;        // ρ at and below which the offset is full
};

// What a pixel shows, for DeskErrors::apply (the simulator's instance image, reduced).
enum class DeskSurface : std::uint8_t {
  kNone = 0,      // nothing (invalid) or something the desk errors leave alone but bias and drift
  kTable = 1,     // the table top: warp, multipath, material
  kStanding = 2,  // an object or clutter standing on the table: makes concave corners
  kOther = 3,     // hands, occluders, floor: bias, drift and material only
};

// The table warp h(x, y) (metres above z = 0) of a table size_x × size_y metres.
class TableWarp {
 public:
  TableWarp(const DeskErrorConfig& cfg, float size_x_m, float size_y_m, std::uint64_t seed);
  float height(float x_m, float y_m) const;

 private:
  DeskErrorConfig cfg_;
  float size_x_, size_y_;
  int nx_, ny_;
  std::vector<float> nodes_, boards_;
};

// The drift at one time: depth offset and tilt.
struct DeskDrift {
  float offset_m = 0;              // metres, + = farther
  Eigen::Vector2f omega_rad{0, 0};  // small rotation of the camera about its x and y axes, radians
};
DeskDrift desk_drift(const DeskErrorConfig& cfg, double time_s);

class DeskErrors {
 public:
  // `camera` and T_table_camera: where the table is (z = 0 of the table frame); table size in
  // metres; `seed`: the unit bias field and the warp (use one per scenario seed and unit).
  DeskErrors(const DeskErrorConfig& cfg, const CameraModel& camera, const Pose& T_table_camera, float table_size_x_m,
             float table_size_y_m, std::uint64_t seed);

  const DeskErrorConfig& config() const { return cfg_; }
  // The fixed per-pixel bias field of the unit (metres), row-major like the depth image.
  const std::vector<float>& bias_field() const { return bias_; }
  // Per pixel: the depth change (metres) of the table warp where the pixel sees the table.
  const std::vector<float>& warp_dz() const { return warp_dz_; }
  const TableWarp& warp() const { return warp_; }

  // `clean` with the errors at time_s into `out` (resized; must not be `clean`). `surface`:
  // what each pixel shows (same size); `ir_reflectance`: near-IR reflectance 0..1 per pixel, or
  // empty (no material offset). Throws std::invalid_argument when the sizes do not match.
  void apply(const DepthImage& clean, const Image<DeskSurface>& surface, const Image<float>& ir_reflectance, double time_s,
             DepthImage& out) const;

 private:
  void add_multipath(const DepthImage& clean, const Image<DeskSurface>& surface, DepthImage& out) const;

  DeskErrorConfig cfg_;
  CameraModel camera_;
  Pose T_table_camera_;
  TableWarp warp_;
  std::vector<Eigen::Vector3f> rays_;   // camera frame, z = 1
  std::vector<float> bias_, warp_dz_;
};

}  // namespace flowput::sim
