#include "apps/content.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace flowput::apps {

namespace {

render::ImagePtr from_mat(const cv::Mat3b& rgb) {
  auto img = std::make_shared<render::RgbaImage>(rgb.cols, rgb.rows);
  for (int y = 0; y < rgb.rows; ++y)
    for (int x = 0; x < rgb.cols; ++x) {
      const cv::Vec3b& p = rgb(y, x);
      img->at(x, y) = {p[0], p[1], p[2], 255};
    }
  return img;
}

// Hypsometric colours (RGB) for a height share h in 0..1.
cv::Vec3b hypsometric(float h) {
  struct Stop {
    float h;
    cv::Vec3f c;
  };
  static const Stop stops[] = {{0.00f, {40, 110, 210}},  {0.10f, {60, 150, 225}}, {0.11f, {70, 165, 80}},
                               {0.35f, {150, 190, 80}},  {0.55f, {215, 170, 80}}, {0.78f, {170, 110, 60}},
                               {0.90f, {235, 235, 235}}, {1.00f, {255, 255, 255}}};
  h = std::clamp(h, 0.0f, 1.0f);
  for (size_t i = 1; i < std::size(stops); ++i)
    if (h <= stops[i].h) {
      const float t = (h - stops[i - 1].h) / std::max(1e-6f, stops[i].h - stops[i - 1].h);
      const cv::Vec3f c = stops[i - 1].c * (1 - t) + stops[i].c * t;
      return {cv::saturate_cast<uchar>(c[0]), cv::saturate_cast<uchar>(c[1]), cv::saturate_cast<uchar>(c[2])};
    }
  return {255, 255, 255};
}

}  // namespace

render::ImagePtr relief_texture(const TriangleMesh& mesh, int width, float contour_m) {
  const Aabb b = mesh.bounds();
  const int w = std::max(8, width);
  const int h = std::max(8, static_cast<int>(std::lround(w * b.size().y() / b.size().x())));
  // The top surface: the highest vertex per texel, holes filled by dilation, then smoothed.
  cv::Mat1f z(h, w, -1.0f);
  for (const auto& v : mesh.vertices) {
    const int x = std::clamp(static_cast<int>((v.x() - b.min.x()) / b.size().x() * w), 0, w - 1);
    const int y = std::clamp(static_cast<int>((b.max.y() - v.y()) / b.size().y() * h), 0, h - 1);
    z(y, x) = std::max(z(y, x), v.z());
  }
  for (int it = 0; it < 8; ++it) {
    cv::Mat1f d;
    cv::dilate(z, d, cv::Mat());
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        if (z(y, x) < 0) z(y, x) = d(y, x);
  }
  z.setTo(0, z < 0);
  cv::GaussianBlur(z, z, cv::Size(0, 0), 1.2);
  double lo = 0, hi = 0;
  cv::minMaxLoc(z, &lo, &hi);
  cv::Mat3b rgb(h, w);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const float s = static_cast<float>((z(y, x) - lo) / std::max(1e-6, hi - lo));
      cv::Vec3b c = hypsometric(s);
      // Contour lines: where the height crosses a multiple of contour_m between neighbours.
      if (x + 1 < w && y + 1 < h) {
        const int k0 = static_cast<int>(std::floor(z(y, x) / contour_m));
        if (k0 != static_cast<int>(std::floor(z(y, x + 1) / contour_m)) || k0 != static_cast<int>(std::floor(z(y + 1, x) / contour_m)))
          c = c * 0.55;
      }
      rgb(y, x) = c;
    }
  cv::rectangle(rgb, {0, 0}, {w - 1, h - 1}, {40, 40, 40}, 2);
  return from_mat(rgb);
}

render::ImagePtr context_map(int size_px, unsigned seed) {
  const int n = std::max(16, size_px);
  cv::Mat3b rgb(n, n);
  const float f = static_cast<float>(seed) * 0.37f;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const float u = static_cast<float>(x) / n, v = static_cast<float>(y) / n;
      float h = 0.35f + 0.18f * std::sin(7.1f * u + f) * std::cos(5.3f * v - f) + 0.10f * std::sin(17.0f * (u + v) + 2 * f) +
                0.06f * std::cos(23.0f * u - 13.0f * v);
      // A river winding north to south through the middle, and lakes.
      const float river = u - 0.5f - 0.08f * std::sin(9.0f * v + f);
      h -= 0.35f * std::exp(-river * river / (2 * 0.012f * 0.012f));
      rgb(y, x) = hypsometric(std::clamp(h, 0.0f, 0.7f));
      if (static_cast<int>(std::floor(h / 0.06f)) != static_cast<int>(std::floor((h + 0.004f) / 0.06f))) rgb(y, x) = rgb(y, x) * 0.7;
    }
  // Roads and a grid.
  const cv::Scalar road(250, 235, 140);
  cv::line(rgb, {0, n * 3 / 10}, {n, n * 4 / 10}, road, std::max(2, n / 120), cv::LINE_AA);
  cv::line(rgb, {n * 2 / 10, n}, {n * 7 / 10, 0}, road, std::max(2, n / 120), cv::LINE_AA);
  cv::line(rgb, {0, n * 8 / 10}, {n, n * 7 / 10}, road, std::max(2, n / 160), cv::LINE_AA);
  for (int k = 1; k < 8; ++k) {
    cv::line(rgb, {k * n / 8, 0}, {k * n / 8, n}, {255, 255, 255}, 1);
    cv::line(rgb, {0, k * n / 8}, {n, k * n / 8}, {255, 255, 255}, 1);
  }
  return from_mat(rgb);
}

render::ImagePtr photo(const std::string& caption, int variant, int width, int height) {
  cv::Mat3b rgb(height, width);
  const int bar = height / 5;
  for (int y = 0; y < height; ++y) {
    const float t = static_cast<float>(y) / height;
    rgb.row(y).setTo(cv::Vec3b(static_cast<uchar>(90 + 100 * t), static_cast<uchar>(150 + 70 * t), 250));
  }
  // The landmark's silhouette: one or two peaks (variant), snow caps, a meadow.
  const int base = height - bar;
  std::vector<cv::Point> ridge{{0, base}};
  const float p1 = 0.3f + 0.15f * static_cast<float>(variant % 3), height1 = (variant % 2 ? 0.45f : 0.7f);
  for (int x = 0; x <= width; x += 4) {
    const float u = static_cast<float>(x) / width;
    float hh = height1 * std::exp(-std::pow((u - p1) / 0.16f, 2.0f)) + 0.35f * std::exp(-std::pow((u - p1 - 0.4f) / 0.12f, 2.0f)) * (variant == 1 ? 1.4f : 1.0f);
    hh += 0.02f * std::sin(40.0f * u + static_cast<float>(variant));
    ridge.push_back({x, base - static_cast<int>(hh * (base - 10))});
  }
  ridge.push_back({width, base});
  cv::fillPoly(rgb, std::vector<std::vector<cv::Point>>{ridge}, cv::Scalar(110, 95, 80), cv::LINE_AA);
  for (size_t i = 1; i + 1 < ridge.size(); ++i)
    if (ridge[i].y < base - (base - 10) * 0.5) cv::circle(rgb, ridge[i], 3, {245, 245, 250}, cv::FILLED, cv::LINE_AA);
  cv::rectangle(rgb, {0, base - 12}, {width, base}, {80, 150, 60}, cv::FILLED);
  cv::rectangle(rgb, {0, base}, {width, height}, {30, 30, 35}, cv::FILLED);
  cv::putText(rgb, caption, {8, height - bar / 3}, cv::FONT_HERSHEY_SIMPLEX, 0.03 * bar, {255, 255, 255}, 2, cv::LINE_AA);
  cv::rectangle(rgb, {0, 0}, {width - 1, height - 1}, {255, 255, 255}, 3);
  return from_mat(rgb);
}

render::ImagePtr text_card(const std::string& title, const std::vector<std::string>& lines, int width, int height) {
  cv::Mat3b rgb(height, width, cv::Vec3b(25, 30, 45));
  cv::rectangle(rgb, {0, 0}, {width - 1, height - 1}, {255, 255, 255}, 3);
  const double s = height / 200.0;
  cv::putText(rgb, title, {12, static_cast<int>(38 * s)}, cv::FONT_HERSHEY_SIMPLEX, 0.9 * s, {255, 220, 120}, 2, cv::LINE_AA);
  for (size_t i = 0; i < lines.size(); ++i)
    cv::putText(rgb, lines[i], {12, static_cast<int>((78 + 34 * static_cast<double>(i)) * s)}, cv::FONT_HERSHEY_SIMPLEX, 0.7 * s,
                {255, 255, 255}, 2, cv::LINE_AA);
  return from_mat(rgb);
}

render::ImagePtr palette_card(const std::string& title, const std::vector<render::Rgba8>& colours, int width, int height) {
  cv::Mat3b rgb(height, width, cv::Vec3b(25, 30, 45));
  const int top = height * 3 / 10;
  cv::putText(rgb, title, {10, top - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.0045 * height * 1.2, {255, 255, 255}, 2, cv::LINE_AA);
  const int n = std::max<int>(1, static_cast<int>(colours.size()));
  for (int k = 0; k < n && k < static_cast<int>(colours.size()); ++k) {
    const int x0 = k * width / n + 4, x1 = (k + 1) * width / n - 4;
    cv::rectangle(rgb, {x0, top + 4}, {x1, height - 6}, {static_cast<double>(colours[k].r), static_cast<double>(colours[k].g), static_cast<double>(colours[k].b)},
                  cv::FILLED);
  }
  cv::rectangle(rgb, {0, 0}, {width - 1, height - 1}, {255, 255, 255}, 3);
  return from_mat(rgb);
}

}  // namespace flowput::apps
