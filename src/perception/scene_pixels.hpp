#pragma once
// A frame's above-table points by their pixels: which of them can lie in one object's box, or on
// the rays through its confidence grid, without a pass over the whole frame.
//
// Every point of a frame lies on its pixel's ray from the camera centre. The points inside a
// convex region (an object's box) therefore lie on rays through the region, whose directions
// project into the image inside the bounding rectangle of the region's projected corners (a
// pinhole maps convex sets to convex sets: the hull of the corners' images). RayBounds turns such
// a rectangle in normalised image coordinates (x / z, y / z) into a pixel rectangle from the
// rays themselves (per row the range of its rays' y, per column the range of x), so lens
// distortion, or rays fitted to a cloud, are covered too: a pixel outside the rectangle has no
// ray into the region. The points of a frame are in image order (row-major, ascending pixels:
// PreprocessResult::above_pixels), so a pixel rectangle's rows are contiguous runs of them found
// by binary search.
//
// The rectangles are supersets (a small slack in normalised coordinates covers float rounding);
// callers apply their exact test to the points in them, so results are those of a whole-frame
// pass, in the same order. Where a rectangle cannot be bounded (a corner at or behind the camera
// plane) it is the whole image.
//
// Frames: rays in the camera frame (OpenCV: z forward), points and regions in the table frame,
// metres. Lifetimes: ScenePixels holds pointers; the vectors and the RayBounds must outlive it.
// Thread safety: const methods may be called concurrently.
#include <algorithm>
#include <cstddef>
#include <vector>

#include "core/mesh.hpp"
#include "core/pose.hpp"

namespace flowput::perception {

// Rows row0..row1 and columns col0..col1 of the image (inclusive); empty when row0 > row1.
struct PixelRect {
  int row0 = 0, row1 = -1, col0 = 0, col1 = -1;
  bool empty() const { return row0 > row1 || col0 > col1; }
};

class RayBounds {
 public:
  RayBounds() = default;
  // `rays`: one per pixel, row-major, camera frame (core::pixel_rays: z = 1); rays with z ≤ 0 or
  // not finite reach nothing. Throws std::invalid_argument when rays.size() != width × height.
  RayBounds(const std::vector<Eigen::Vector3f>& rays, int width, int height, const Pose& T_table_camera);

  int width() const { return width_; }
  int height() const { return height_; }
  const Eigen::Vector3f& camera_position_table() const { return camera_table_; }
  const Pose& T_camera_table() const { return T_camera_table_; }

  // The pixels whose rays can meet the convex hull of these table-frame points.
  PixelRect rect_of_hull(const Eigen::Vector3f* points_table, int n) const;
  // The pixels whose rays can lie in the cone from the camera centre spanned by these table-frame
  // directions (positive combinations of them).
  PixelRect rect_of_cone(const Eigen::Vector3f* directions_table, int n) const;
  // rect_of_hull of the box `box_object` grown by `margin` on every side, at T_table_object.
  PixelRect rect_of_box(const Aabb& box_object, const Pose& T_table_object, float margin) const;
  PixelRect whole() const { return {0, height_ - 1, 0, width_ - 1}; }

  // Normalised image coordinates this far outside a rectangle still count as inside it: float
  // rounding of a point's table-frame coordinates and back moves its direction by ≈ 1e-7;
  // 1e-4 is ≈ 0.05 pixels of a 500-pixel focal length.
  static constexpr float kSlack = 1e-4f;

 private:
  PixelRect rect_of_normalised(float x0, float x1, float y0, float y1) const;

  int width_ = 0, height_ = 0;
  Pose T_camera_table_ = Pose::Identity();
  Eigen::Vector3f camera_table_ = Eigen::Vector3f::Zero();
  // Monotone envelopes of the rays' normalised coordinates: row_max_y_[r] the largest y of rows
  // 0..r, row_min_y_[r] the smallest y of rows r..h−1 (both ascending in r); the same for columns
  // and x. The first row that can reach y ≥ y0 and the last that can reach y ≤ y1 are binary
  // searches.
  std::vector<float> row_max_y_, row_min_y_, col_max_x_, col_min_x_;
};

// The points of one frame with their pixels, for per-object passes.
struct ScenePixels {
  const std::vector<Eigen::Vector3f>* points = nullptr;  // table frame (PreprocessResult::above_points_table)
  const std::vector<int>* pixels = nullptr;              // the same length, ascending (::above_pixels)
  const RayBounds* rays = nullptr;

  bool usable() const { return points && pixels && rays && points->size() == pixels->size(); }

  // Calls f(i) for the index of every point whose pixel is in `r`, ascending.
  template <class F>
  void for_each_in(const PixelRect& r, F&& f) const {
    if (r.empty()) return;
    const int* P = pixels->data();
    const int* end = P + pixels->size();
    const int w = rays->width();
    const int* it = std::lower_bound(P, end, r.row0 * w + r.col0);
    if (r.col0 == 0 && r.col1 == w - 1) {  // whole rows: one run
      for (const int* stop = std::lower_bound(it, end, (r.row1 + 1) * w); it < stop; ++it) f(static_cast<size_t>(it - P));
      return;
    }
    for (int row = r.row0; row <= r.row1 && it < end; ++row) {
      it = std::lower_bound(it, end, row * w + r.col0);
      for (const int last = row * w + r.col1; it < end && *it <= last; ++it) f(static_cast<size_t>(it - P));
    }
  }
};

// A pixel index's column and row without a division per pixel, for indices that come in image
// order (a cluster's pixels, as preprocess fills them): the row rarely changes from one to the
// next and is divided out only when it does. Any order gives the right answer.
struct RowCursor {
  int width, row = 0, start = 0;
  explicit RowCursor(int w) : width(w) {}
  void locate(int pixel, int& x, int& y) {
    if (pixel < start || pixel - start >= width) {
      row = pixel / width;
      start = row * width;
    }
    x = pixel - start, y = row;
  }
};

// Inside an object's box grown by `margin` at T_table_object: the test points_in_box makes
// (preprocess.hpp), the same float operations in the same order, so the same points pass.
struct PosedBoxTest {
  Pose T_object_table = Pose::Identity();
  Eigen::Vector3f lo = Eigen::Vector3f::Zero(), hi = Eigen::Vector3f::Zero();
  Aabb outer;  // the grown box's table-frame bounds: most points are settled by them alone
  Aabb box;    // the box itself, object frame (not grown)
  bool valid = false;

  PosedBoxTest(const Aabb& box_object, const Pose& T_table_object, float margin);
  bool contains(const Eigen::Vector3f& p) const {
    Eigen::Vector3f q;
    return contains(p, q);
  }
  // The same test; q is p in the object frame when p passes the table-frame bounds (the point
  // the second test was made on), unset otherwise.
  bool contains(const Eigen::Vector3f& p, Eigen::Vector3f& q) const {
    if (p.x() < outer.min.x() || p.x() > outer.max.x() || p.y() < outer.min.y() || p.y() > outer.max.y() || p.z() < outer.min.z() ||
        p.z() > outer.max.z())
      return false;
    q = T_object_table * p;
    return (q.array() >= lo.array()).all() && (q.array() <= hi.array()).all();
  }
  // Whether q (object frame) lies farther than `distance` from the box itself (not grown by the
  // margin): the squared distance to its nearest box point against distance².
  bool farther_than(const Eigen::Vector3f& q, float distance) const {
    const Eigen::Vector3f e = (box.min - q).cwiseMax(q - box.max).cwiseMax(0.0f);
    return e.squaredNorm() > distance * distance;
  }
};

// points_in_box(*scene.points, box_object, T_table_object, margin), visiting only the pixels under
// the box: the same points in the same order. A whole-frame pass when `scene` is not usable.
void points_in_box(const ScenePixels& scene, const Aabb& box_object, const Pose& T_table_object, float margin,
                   std::vector<Eigen::Vector3f>& out);

}  // namespace flowput::perception
