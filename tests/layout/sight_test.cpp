// Lines of sight (layout/sight.hpp) against a ray march from every cell, the shadow length against
// similar triangles, the hidden share under a rectangle against counting cells, and layouts with a
// viewer against ray casting from the viewer's eye on random scenes.
#include <gtest/gtest.h>

#include <iostream>

#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>
#include <tuple>

#include "core/error.hpp"
#include "layout/layout.hpp"
#include "layout/sight.hpp"
#include "map_edit.hpp"

namespace flowput::layout {
namespace {

surface::TableGrid small_grid() { return surface::TableGrid::covering(-0.3f, -0.2f, 0.3f, 0.2f); }  // 300 x 200 cells

// A box of height h over the table rectangle [x0, x1] × [y0, y1].
void add_box(const surface::TableGrid& g, cv::Mat1f& height, float x0, float y0, float x1, float y1, float h) {
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c) {
      const Eigen::Vector2f p = g.centre(c, r);
      if (p.x() >= x0 && p.x() <= x1 && p.y() >= y0 && p.y() <= y1) height(r, c) = std::max(height(r, c), h);
    }
}

void add_cylinder(const surface::TableGrid& g, cv::Mat1f& height, Eigen::Vector2f at, float radius, float h) {
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.cols; ++c)
      if ((g.centre(c, r) - at).norm() <= radius) height(r, c) = std::max(height(r, c), h);
}

// A random table: 2–4 boxes and cylinders 1–10 cm tall, 3–9 cm across, with NaN holes (unseen).
cv::Mat1f random_scene(const surface::TableGrid& g, std::mt19937& rng) {
  cv::Mat1f height(g.rows, g.cols, 0.0f);
  std::uniform_real_distribution<float> x(g.x_min + 0.06f, g.x_max() - 0.06f), y(g.y_min + 0.06f, g.y_max() - 0.06f);
  std::uniform_real_distribution<float> size(0.015f, 0.045f), tall(0.01f, 0.10f);
  const int n = std::uniform_int_distribution<int>(2, 4)(rng);
  for (int i = 0; i < n; ++i) {
    const float cy = y(rng), cx = x(rng);  // one by one: the sample must not depend on the compiler
    const Eigen::Vector2f c(cx, cy);
    const float s = size(rng), h = tall(rng);
    if (rng() % 2)
      add_box(g, height, c.x() - s, c.y() - s * 0.7f, c.x() + s, c.y() + s * 0.7f, h);
    else
      add_cylinder(g, height, c, s, h);
  }
  for (int k = 0; k < 40; ++k) height(static_cast<int>(rng() % g.rows), static_cast<int>(rng() % g.cols)) = std::nanf("");
  return height;
}

TEST(Sight, HiddenCellsContainARayMarchFromEveryCellsCentre) {
  // The mask marks every cell any part of which lies in some column's shadow (the column a box, its
  // shadow the hull of its base and its projected top); the reference marches from each cell's
  // centre to the eye through the same square columns. So every cell the reference hides is in
  // the mask (none missed: a centre hidden is a point of the cell hidden), and the mask's extra
  // cells are the ones a shadow's boundary crosses without reaching their centre: each within one
  // cell of a cell the reference hides or of a column (a shadow is at least a column wide, so a
  // cell it touches has a neighbour whose centre it covers), fewer than 20 % of the hidden area
  // (a one-cell boundary ring of shadows a few cells deep). With SightConfig::cell_factor k (the
  // mask on k-times coarser cells, each the highest of its block: a coarse column covers every
  // fine column of it, so its shadow every fine shadow) the mask still contains the reference; the
  // extras lie within 2k cells and their share is bounded k² times the factor-1 bound.
  const auto g = small_grid();
  for (const int k : {1, 2}) {
    std::mt19937 rng(7);
    SightConfig cfg;
    cfg.cell_factor = k;
    const int window = k == 1 ? 1 : 2 * k;
    for (int scene = 0; scene < 4; ++scene) {
      const cv::Mat1f height = random_scene(g, rng);
      for (const Viewer& v : default_seats(g)) {
        const cv::Mat1b hidden = hidden_from(g, height, v.eye, cfg);
        cv::Mat1b ref(g.rows, g.cols, std::uint8_t{0});
        int tall = 0;
        for (int r = 0; r < g.rows; ++r)
          for (int c = 0; c < g.cols; ++c) {
            const float h = height(r, c);
            if (std::isfinite(h) && h >= cfg.min_height) {
              ++tall;
              continue;  // columns are not table: both leave them 0
            }
            ref(r, c) = visible_from(g, height, g.centre(c, r), v.eye, cfg) ? 0 : 255;
          }
        ASSERT_GT(tall, 0);
        int ref_hidden = 0, missed = 0, extra = 0, far_extra = 0;
        for (int r = 0; r < g.rows; ++r)
          for (int c = 0; c < g.cols; ++c) {
            const float h = height(r, c);
            if (std::isfinite(h) && h >= cfg.min_height) {
              EXPECT_EQ(hidden(r, c), 0) << "a column is not table";
              continue;
            }
            ref_hidden += ref(r, c) != 0;
            if (ref(r, c) != 0 && hidden(r, c) == 0) ++missed;
            if (ref(r, c) != 0 || hidden(r, c) == 0) continue;
            ++extra;
            bool near = false;
            for (int dr = -window; dr <= window && !near; ++dr)
              for (int dc = -window; dc <= window && !near; ++dc) {
                const int rr = r + dr, cc = c + dc;
                if (rr < 0 || cc < 0 || rr >= g.rows || cc >= g.cols) continue;
                const float hh = height(rr, cc);
                near = (std::isfinite(hh) && hh >= cfg.min_height) || ref(rr, cc) != 0;
              }
            far_extra += !near;
          }
        const std::string where = "factor " + std::to_string(k) + " scene " + std::to_string(scene) + " from " + v.name;
        EXPECT_GT(ref_hidden, 0) << where << ": something must be hidden";
        EXPECT_EQ(missed, 0) << where << ": cells whose centre is hidden, not in the mask";
        EXPECT_EQ(far_extra, 0) << where;
        EXPECT_LT(extra, 0.2 * k * k * ref_hidden + 4 * k) << where << ": " << extra << " extra cells of " << ref_hidden << " hidden";
      }
    }
  }
}

// The share of a rectangle's points hidden from `eye` by ray casting n × n points (cell centres of
// an n × n split of the rectangle).
double ray_hidden_share(const surface::TableGrid& g, const cv::Mat1f& height, const RotatedRect& rect, const Eigen::Vector3f& eye, int n) {
  const auto corners = rect.corners();
  const Eigen::Vector2f o = corners[0], ex = corners[1] - corners[0], ey = corners[3] - corners[0];
  int hidden = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) hidden += !visible_from(g, height, o + (i + 0.5f) / n * ex + (j + 0.5f) / n * ey, eye);
  return static_cast<double>(hidden) / (n * n);
}

TEST(Sight, MaskNeverCountsLessHiddenThanAFineRayCast) {
  // Brute force: rays cast to the eye from 6 × 6 points of every cell (its corners, edges and
  // inside) and from 30 × 30 points of rectangles the size of elements, on random scenes (seeds
  // 101–104; boxes and cylinders 1–10 cm tall, NaN holes) from the four seats and a high corner
  // eye, at the server's 4 mm cells. Cells (those within 2 cells of a shadow or a column, where
  // a partly hidden one can be): a cell with any hidden point must be in the mask — none missed (the mask covers every shadow point exactly; the rays sample the columns at
  // quarter-cell steps, so they can only find less). Elements: the layout's hidden share
  // (CostMap::cover over the mask, what max_hidden is compared with) must not be below the rays'
  // share by more than 0.5 points: the rays' hidden points are all on mask cells, so the only
  // shortfall is cover's integration of the 0/1 mask (each map row's interval taken on its centre
  // line; Sight.HiddenShareUnderARectangleCountsTheHiddenCells), which on these partly shadowed
  // rectangles stays well under that. Rectangles lie on the table (off the columns, which are
  // obstacles in a layout and not table in the mask). A mask that marks a cell only when its centre is hidden
  // misses the cells a shadow's edge crosses short of their centres, and puts such rectangles
  // up to a point or more under the rays (the margin the layout's 5 % max_hidden does not have).
  const surface::TableGrid g = surface::TableGrid::covering(-0.3f, -0.2f, 0.3f, 0.2f, 0.004f);
  std::vector<Viewer> viewers = default_seats(g);
  viewers.push_back({"corner", {g.x_min - 0.1f, g.y_max() + 0.2f, 0.6f}, Hand::left});
  int cells_checked = 0, cells_partly = 0, rects = 0;
  double worst_shortfall = -1;
  for (std::uint32_t seed = 101; seed <= 104; ++seed) {
    std::mt19937 rng(seed);
    const cv::Mat1f height = random_scene(g, rng);
    const cv::Mat1b P(g.rows, g.cols, std::uint8_t{20});
    const cv::Mat1b tall = height >= 0.003f;  // the columns: obstacles, never under an element
    for (const Viewer& v : viewers) {
      const cv::Mat1b hidden = hidden_from(g, height, v.eye);
      // Marked cells and columns grown by 2 cells: where a cell with a hidden point can be at all
      // (a shadow is at least a column wide; one missed whole is ruled out by the centre march).
      cv::Mat1b near;
      cv::dilate(hidden | tall, near, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
      int missed = 0;
      for (int r = 0; r < g.rows; ++r)
        for (int c = 0; c < g.cols; ++c) {
          const float h = height(r, c);
          if ((std::isfinite(h) && h >= 0.003f) || near(r, c) == 0) continue;  // columns; far from every shadow
          if (hidden(r, c) != 0) {  // hidden although its centre is seen: what a centre-only mask misses
            cells_partly += visible_from(g, height, g.centre(c, r), v.eye);
            continue;
          }
          ++cells_checked;
          const Eigen::Vector2f corner = g.centre(c, r) - 0.5f * g.cell * Eigen::Vector2f(1, -1);  // its north-west corner
          bool any = false;
          for (int i = 0; i < 6 && !any; ++i)
            for (int j = 0; j < 6 && !any; ++j) {
              // 0.001 .. 0.999 of the cell: its own points, not its neighbours' edges.
              const Eigen::Vector2f q = corner + g.cell * Eigen::Vector2f(0.001f + 0.998f * i / 5, -(0.001f + 0.998f * j / 5));
              any = !visible_from(g, height, q, v.eye);
            }
          missed += any;
        }
      EXPECT_EQ(missed, 0) << "seed " << seed << " from " << v.name << ": cells partly hidden by the rays, not in the mask";
      CostMap map(g, P, tall);
      map.set_hidden({hidden});
      std::uniform_real_distribution<float> x(g.x_min + 0.05f, g.x_max() - 0.05f), y(g.y_min + 0.05f, g.y_max() - 0.05f);
      std::uniform_real_distribution<float> w(0.015f, 0.05f), a(-1.5f, 1.5f);
      for (int k = 0, found = 0; k < 600 && found < 12; ++k) {
        const float cx = x(rng), cy = y(rng), hw = w(rng), hh = w(rng), al = a(rng);
        const RotatedRect rect{{cx, cy}, hw, hh, al};
        const double mask_share = map.cover(rect, 0).hidden_fraction;
        if (mask_share <= 0 || mask_share >= 0.3) continue;  // partly hidden ones: where the edges decide
        const auto cov = map.cover(rect, -1);
        if (cov.outside_fraction > 0 || cov.obstacle_cells > 0) continue;
        ++found, ++rects;
        const double rays = ray_hidden_share(g, height, rect, v.eye, 30);
        worst_shortfall = std::max(worst_shortfall, rays - mask_share);
        EXPECT_GE(mask_share, rays - 0.005) << "seed " << seed << " from " << v.name << " rectangle " << k;
      }
    }
  }
  EXPECT_GT(cells_checked, 2000);
  EXPECT_GT(cells_partly, 100) << "cells only partly hidden (their centres seen) must be among them";
  EXPECT_GT(rects, 150) << "enough partly hidden rectangles";
  std::cout << "worst shortfall " << worst_shortfall << " over " << rects << " rectangles, partly " << cells_partly << "\n";
}

TEST(Sight, IncrementalMaskIsTheWholeRecomputationBitForBit) {
  // HiddenMask redraws only the shadows of the columns whose height changed and recomputes the mask
  // on the cells whose marks changed; it must equal hidden_from of the same map exactly,
  // whatever changed: objects moved, grown, shrunk, appearing and going, NaN holes, one cell's
  // height nudged, nothing at all, the source moved, the map noisy all over (the redraw-all path),
  // at cell_factor 1 and 2. Random sequences of 12 maps per seed.
  const auto g = small_grid();
  for (const int k : {1, 2})
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
      std::mt19937 rng(seed * 31 + static_cast<std::uint32_t>(k));
      std::uniform_real_distribution<float> U(0, 1);
      SightConfig cfg;
      cfg.cell_factor = k;
      HiddenMask mask(cfg);
      const std::vector<Viewer> seats = default_seats(g);
      Eigen::Vector3f eye = seats[seed % seats.size()].eye;
      cv::Mat1f height = random_scene(g, rng);
      int incremental = 0;
      for (int step = 0; step < 12; ++step) {
        const int what = static_cast<int>(rng() % 7);
        const Eigen::Vector2f at(g.x_min + 0.06f + U(rng) * (g.x_max() - g.x_min - 0.12f), g.y_min + 0.06f + U(rng) * (g.y_max() - g.y_min - 0.12f));
        switch (what) {
          case 0: {  // an object moves (its cells near a random tall cell)
            std::vector<cv::Point> tall;
            for (int r = 0; r < g.rows; ++r)
              for (int c = 0; c < g.cols; ++c)
                if (height(r, c) >= cfg.min_height) tall.emplace_back(c, r);
            if (tall.empty()) break;
            const cv::Point p = tall[rng() % tall.size()];
            const Eigen::Vector2f from = g.centre(p.x, p.y);
            height = move_object(g, height, from, from + Eigen::Vector2f(0.1f * (U(rng) - 0.5f), 0.1f * (U(rng) - 0.5f)), 0.05f);
            break;
          }
          case 1: add_cylinder(g, height, at, 0.01f + 0.03f * U(rng), 0.01f + 0.1f * U(rng)); break;  // a new object
          case 2: add_box(g, height, at.x() - 0.03f, at.y() - 0.03f, at.x() + 0.03f, at.y() + 0.03f, 0.0f); break;  // nothing (max with 0)
          case 3: {  // one column nudged, a hole, a cell just over min_height
            const int r = static_cast<int>(rng() % g.rows), c = static_cast<int>(rng() % g.cols);
            height(r, c) = U(rng) < 0.3f ? std::nanf("") : U(rng) < 0.5f ? cfg.min_height : height(r, c) + 0.004f;
            break;
          }
          case 4: eye = seats[rng() % seats.size()].eye + Eigen::Vector3f(0.1f * (U(rng) - 0.5f), 0.0f, 0.0f); break;  // the viewer moves
          case 5: height.setTo(0.0f, (height > 0.0f) & (height < 0.05f)); break;  // the low objects go
          case 6: {  // noise on every tall cell (a live depth map): too many changes, redraw all
            cv::Mat1f noise(g.rows, g.cols);
            cv::randu(noise, -0.0005f, 0.0005f);
            cv::Mat1f noisy = height + noise;
            noisy.copyTo(height, height >= cfg.min_height);
            break;
          }
        }
        const cv::Mat1b& got = mask.update(g, height, eye);
        const cv::Mat1b want = hidden_from(g, height, eye, cfg);
        ASSERT_EQ(got.size(), want.size());
        EXPECT_EQ(cv::countNonZero(got != want), 0) << "factor " << k << " seed " << seed << " step " << step << " change " << what;
        incremental += !mask.stats().full;
      }
      EXPECT_GT(incremental, 0) << "the sequence must exercise the incremental path";
    }
}

TEST(Sight, IncrementalMaskRedrawsOnlyTheMovedObjectsShadow) {
  // Two objects, a large one and a small one; the small one moves: only its columns (old and new places) are redrawn and the mask is
  // recomputed only around its old and new shadows, not over the other object's.
  const auto g = small_grid();
  cv::Mat1f height(g.rows, g.cols, 0.0f);
  add_cylinder(g, height, {-0.2f, 0.1f}, 0.04f, 0.08f);
  add_box(g, height, 0.165f, 0.015f, 0.185f, 0.035f, 0.05f);
  const Eigen::Vector3f eye = seat(g, "south").eye;
  HiddenMask mask;
  mask.update(g, height, eye);
  EXPECT_TRUE(mask.stats().full);
  mask.update(g, height, eye);
  EXPECT_FALSE(mask.stats().full);
  EXPECT_EQ(mask.stats().columns, 0);
  EXPECT_TRUE(mask.stats().closed.empty());
  const int box_cells = cv::countNonZero((height >= 0.04f) & (height <= 0.06f));
  const cv::Mat1f moved = move_object(g, height, {0.175f, 0.025f}, {0.195f, 0.025f}, 0.05f);
  mask.update(g, moved, eye);
  EXPECT_FALSE(mask.stats().full);
  EXPECT_LE(mask.stats().columns, 2 * box_cells);  // the box's old and new columns at most
  EXPECT_GT(mask.stats().columns, 0);
  const Eigen::Vector2f mug = g.to_cell({-0.2f, 0.1f});
  EXPECT_FALSE(mask.stats().closed.contains(cv::Point(static_cast<int>(mug.x()), static_cast<int>(mug.y()))));
  EXPECT_EQ(cv::countNonZero(mask.mask() != hidden_from(g, moved, eye)), 0);
}

TEST(Sight, OutsideTheProjectorIsWhatItsImageDoesNotReach) {
  // A projector 1 m above the table looking down at a part of the map: a cell is outside when any of
  // its corners projects outside the image. Brute force: every cell's 4 × 4 sample points projected
  // one by one; a cell all of whose samples are inside, and 1 cell (2 mm) from the image's edge,
  // must be in; one with a sample outside must be out. The map's far corner is out, its centre in.
  const auto g = small_grid();
  const CameraModel pc = CameraModel::from_fov(320, 200, 30 * std::numbers::pi / 180);
  for (const Eigen::Vector3f& at : {Eigen::Vector3f(0, 0, 1), Eigen::Vector3f(0.05f, -0.03f, 0.8f)}) {
    const Pose T = look_at(at, Eigen::Vector3f(at.x(), at.y(), 0), Eigen::Vector3f::UnitY());
    const cv::Mat1b out = outside_projector(g, pc, T);
    const Pose Tinv = T.inverse();
    auto inside = [&](const Eigen::Vector2f& q) {
      const auto uv = pc.project((Tinv * Eigen::Vector3f(q.x(), q.y(), 0)).cast<double>());
      return uv && uv->x() >= -0.5 && uv->y() >= -0.5 && uv->x() <= pc.width - 0.5 && uv->y() <= pc.height - 0.5;
    };
    int in = 0;
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) {
        bool all = true;
        for (int i = 0; i < 4; ++i)
          for (int j = 0; j < 4; ++j)
            all = all && inside(g.centre(c, r) + g.cell * Eigen::Vector2f((i - 1.5f) / 3, (j - 1.5f) / 3));
        in += out(r, c) == 0;
        if (!all) {
          EXPECT_EQ(out(r, c), 255) << c << ", " << r;
        }
      }
    EXPECT_EQ(out(g.rows / 2, g.cols / 2), 0);
    EXPECT_EQ(out(0, 0), 255);
    EXPECT_GT(in, g.rows * g.cols / 10);
    EXPECT_LT(in, g.rows * g.cols);
  }
}

TEST(Sight, ShadowLengthIsSimilarTriangles) {
  // A thin post of height h at horizontal distance d from an eye at height H hides the table out to
  // h·d / (H − h) behind it; the mask's shadow along the line away from the eye ends there to
  // within one cell (2 mm).
  const auto g = small_grid();
  for (float h : {0.02f, 0.05f, 0.095f}) {
    for (float H : {0.45f, 1.0f}) {
      cv::Mat1f height(g.rows, g.cols, 0.0f);
      const Eigen::Vector2f post(0.0f, -0.1f);
      add_cylinder(g, height, post, 0.003f, h);
      const Eigen::Vector3f eye(0.0f, -0.75f, H);
      const cv::Mat1b hidden = hidden_from(g, height, eye);
      const float d = (post - eye.head<2>()).norm();
      const float expected = h * d / (H - h);
      float last = 0;
      for (float t = 0.004f; t < 0.3f; t += 0.001f) {
        const Eigen::Vector2f c = g.to_cell(post + Eigen::Vector2f(0, t));
        if (hidden(static_cast<int>(c.y()), static_cast<int>(c.x()))) last = t;
      }
      EXPECT_NEAR(last, expected + 0.003f, g.cell + 0.001f) << "h " << h << " H " << H;  // + the post's radius
    }
  }
}

TEST(Sight, AFlatTableHidesNothing) {
  const auto g = small_grid();
  cv::Mat1f height(g.rows, g.cols, 0.002f);  // below min_height: the table's noise
  height(10, 10) = std::nanf("");
  for (const Viewer& v : default_seats(g)) EXPECT_EQ(cv::countNonZero(hidden_from(g, height, v.eye)), 0) << v.name;
}

TEST(Sight, FacingTurnsAnElementsBottomEdgeToTheEye) {
  // Identity: at α = facing_towards(at, eye), the element's bottom edge's outward normal
  // (sin α, −cos α) points from `at` to the eye.
  const auto g = small_grid();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-0.2f, 0.2f);
  for (const Viewer& v : default_seats(g)) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector2f at(u(rng), u(rng));
      const float a = facing_towards(at, v.eye);
      EXPECT_LE(std::abs(a), std::numbers::pi_v<float> + 1e-5f);
      const Eigen::Vector2f n(std::sin(a), -std::cos(a)), to_eye = (v.eye.head<2>() - at).normalized();
      EXPECT_NEAR(n.dot(to_eye), 1.0f, 1e-5f) << v.name;
    }
  }
  EXPECT_NEAR(facing_towards({0, 0}, seat(g, "south").eye), 0.0f, 1e-6f);
  EXPECT_NEAR(facing_towards({0, 0}, seat(g, "east").eye), std::numbers::pi_v<float> / 2, 1e-6f);
}

TEST(Sight, ViewersOutsideTheRoomOrUnderTheTableAreRefused) {
  const auto g = small_grid();
  Viewer far{"far", {0, -6.0f, 0.45f}, Hand::right};
  try {
    check_viewer(g, far);
    FAIL() << "a viewer 6 m away must be refused";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("outside the room"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("far"), std::string::npos) << e.what();
  }
  EXPECT_THROW(check_viewer(g, {"low", {0, -0.5f, -0.1f}, Hand::left}), InputError);
  EXPECT_THROW(seat(g, "up"), InputError);
  EXPECT_NO_THROW(check_viewer(g, seat(g, "west")));
}

TEST(Sight, HiddenShareUnderARectangleCountsTheHiddenCells) {
  // Reference: the share of 8 × 8 sub-samples of the rectangle that fall on hidden cells. The
  // integral-image sum treats partial cells linearly, so the two agree to about a cell's width of
  // the rectangle's perimeter (≤ 0.04 here for 4–10 cm rectangles).
  const auto g = small_grid();
  std::mt19937 rng(11);
  const cv::Mat1f height = random_scene(g, rng);
  const cv::Mat1b hidden = hidden_from(g, height, seat(g, "south").eye);
  const cv::Mat1b P(g.rows, g.cols, std::uint8_t{20});
  CostMap map(g, P, cv::Mat());
  map.set_hidden({hidden});
  ASSERT_EQ(map.viewer_count(), 1);
  std::uniform_real_distribution<float> x(-0.22f, 0.22f), y(-0.13f, 0.13f), s(0.02f, 0.05f), a(-1.0f, 1.0f);
  int with_shadow = 0;
  for (int k = 0; k < 300; ++k) {
    RotatedRect r{{x(rng), y(rng)}, s(rng), s(rng), a(rng)};
    const auto corners = r.corners();
    const Eigen::Vector2f o = corners[0], ex = corners[1] - corners[0], ey = corners[3] - corners[0];
    int in = 0, n = 0;
    for (int i = 0; i < 8; ++i)
      for (int j = 0; j < 8; ++j) {
        const Eigen::Vector2f q = o + (i + 0.5f) / 8 * ex + (j + 0.5f) / 8 * ey;
        const Eigen::Vector2f c = g.to_cell(q);
        ++n;
        in += hidden(static_cast<int>(c.y()), static_cast<int>(c.x())) != 0;
      }
    const double ref = static_cast<double>(in) / n;
    with_shadow += ref > 0.1;
    EXPECT_NEAR(map.cover(r, 0).hidden_fraction, ref, 0.06) << k;
    EXPECT_NEAR(map.cover_exact(r, 0).hidden_fraction, ref, 0.06) << k;
    EXPECT_EQ(map.cover(r, -1).hidden_fraction, 0.0);
  }
  EXPECT_GT(with_shadow, 10);  // the sample must actually cross shadows
}

// Share of an element's rectangle its viewer sees, by ray casting 10 × 10 points from the eye.
double visible_share(const surface::TableGrid& g, const cv::Mat1f& height, const Element& e, const ElementPose& v,
                     const Eigen::Vector3f& eye) {
  const auto corners = element_rect(e, v).corners();
  const Eigen::Vector2f o = corners[0], ex = corners[1] - corners[0], ey = corners[3] - corners[0];
  int seen = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) seen += visible_from(g, height, o + (i + 0.5f) / 10 * ex + (j + 0.5f) / 10 * ey, eye);
  return seen / 100.0;
}

TEST(Sight, ElementsAreLaidOutWhereTheirViewerSeesThem) {
  // Random scenes: a tall object (6–10 cm) with 2–3 elements anchored just behind it as seen from
  // the viewer (the spot the layout takes without a viewer). With the viewer's mask every shown
  // element is ≥ 95 % visible by ray casting (CostConfig::max_hidden 5 %, less a 3 % margin for
  // the 10 × 10 rays, 1 % each, and c_vis summed row by row); without it, some must be hidden (the test has teeth).
  const auto g = small_grid();
  std::mt19937 rng(21);
  int worst_without = 100, shown = 0;
  double worst_with = 1;
  for (int scene = 0; scene < 6; ++scene) {
    const Viewer v = default_seats(g)[static_cast<size_t>(scene % 4)];
    cv::Mat1f height(g.rows, g.cols, 0.0f);
    std::uniform_real_distribution<float> u(-0.08f, 0.08f), tall(0.06f, 0.10f);
    const Eigen::Vector2f obj(u(rng), u(rng));
    const float h = tall(rng), half = 0.03f;
    add_box(g, height, obj.x() - half, obj.y() - half, obj.x() + half, obj.y() + half, h);
    cv::Mat1b obstacles(g.rows, g.cols, std::uint8_t{0});
    for (int r = 0; r < g.rows; ++r)
      for (int c = 0; c < g.cols; ++c) obstacles(r, c) = height(r, c) > 0.003f ? 255 : 0;
    const cv::Mat1b P(g.rows, g.cols, std::uint8_t{30});
    CostMap map(g, P, obstacles);
    const Eigen::Vector2f away = (obj - v.eye.head<2>()).normalized();
    std::vector<Element> es;
    const int n = 2 + scene % 2;
    for (int k = 0; k < n; ++k) {
      Element e;
      e.id = "e" + std::to_string(k);
      e.width = 0.06f, e.height = 0.045f;
      const Eigen::Vector2f side(-away.y(), away.x());
      e.anchor = obj + away * (half + 0.01f) + side * (0.03f * (k - 0.5f * (n - 1)));
      e.facing = facing_towards(e.anchor, v.eye);
      e.alpha_min = e.facing - 0.8f, e.alpha_max = e.facing + 0.8f;
      e.viewer = 0;
      es.push_back(e);
    }
    LayoutConfig cfg;
    cfg.time_budget_ms = 10000;
    cfg.smoothing = 1.0;
    {
      Layout blind(cfg);
      const LayoutResult r = blind.update(map, es);  // no masks: the viewer index names nothing
      for (size_t k = 0; k < es.size(); ++k)
        if (r.elements[k].visible())
          worst_without = std::min(worst_without, static_cast<int>(100 * visible_share(g, height, es[k], r.elements[k].pose, v.eye)));
    }
    map.set_hidden({hidden_from(g, height, v.eye)});
    Layout seeing(cfg);
    const LayoutResult r = seeing.update(map, es);
    for (size_t k = 0; k < es.size(); ++k) {
      ASSERT_TRUE(r.elements[k].visible()) << "scene " << scene << " " << es[k].id << ": " << r.elements[k].reason;
      ++shown;
      const double share = visible_share(g, height, es[k], r.elements[k].pose, v.eye);
      worst_with = std::min(worst_with, share);
      EXPECT_GE(share, 0.92) << "scene " << scene << " viewer " << v.name << " " << es[k].id;
      EXPECT_LE(r.elements[k].costs.c_vis, 0.05 + 1e-9);
    }
  }
  EXPECT_GT(shown, 10);
  EXPECT_LT(worst_without, 80) << "without the viewer some element should sit in the shadow";
  EXPECT_GE(worst_with, 0.92);
}

}  // namespace
}  // namespace flowput::layout
