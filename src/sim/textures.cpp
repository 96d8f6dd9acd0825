#include "sim/textures.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <stdexcept>

#include "core/angles.hpp"

namespace flowput::sim {
namespace {

std::uint64_t mix(std::uint64_t z) {  // splitmix64 finaliser
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

std::uint64_t hash(std::uint64_t seed, std::int64_t a, std::int64_t b = 0) {
  return mix(seed * 0x9E3779B97F4A7C15ull + mix(static_cast<std::uint64_t>(a) * 0xD6E8FEB86659FD93ull +
                                                static_cast<std::uint64_t>(b)));
}

float unit(std::uint64_t h) { return static_cast<float>(static_cast<double>(h >> 11) * 0x1.0p-53); }  // [0, 1)

// Smooth value noise in [0, 1] on a unit lattice.
float value_noise(std::uint64_t seed, float x, float y) {
  const float fx = std::floor(x), fy = std::floor(y);
  const auto ix = static_cast<std::int64_t>(fx), iy = static_cast<std::int64_t>(fy);
  float tx = x - fx, ty = y - fy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const float a = unit(hash(seed, ix, iy)), b = unit(hash(seed, ix + 1, iy));
  const float c = unit(hash(seed, ix, iy + 1)), d = unit(hash(seed, ix + 1, iy + 1));
  return (a + (b - a) * tx) + ((c + (d - c) * tx) - (a + (b - a) * tx)) * ty;
}

std::uint8_t to_u8(float v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); }

Rgb8 rgb(float r, float g, float b) { return {to_u8(r), to_u8(g), to_u8(b)}; }

SurfaceTexture blank(float size_x, float size_y, float mpp, Rgb8 colour, std::uint8_t ir) {
  if (!(size_x > 0) || !(size_y > 0)) throw std::invalid_argument("table texture: size_x and size_y must be > 0");
  if (!(mpp > 0)) throw std::invalid_argument("table texture: metres_per_pixel must be > 0");
  SurfaceTexture t;
  const int w = std::max(1, static_cast<int>(std::lround(size_x / mpp)));
  const int h = std::max(1, static_cast<int>(std::lround(size_y / mpp)));
  t.albedo = ColorImage(w, h, colour);
  t.ir_albedo = Image<std::uint8_t>(w, h, ir);
  t.metres_per_pixel = mpp;
  t.origin = Eigen::Vector2f(-size_x / 2 + mpp / 2, -size_y / 2 + mpp / 2);
  return t;
}

// What a pasted item looks like at a point of its own frame (u right, v down the page, metres
// from its top-left corner).
struct Sample {
  float r, g, b, ir;
};

// Pastes a rectangle of `size` at `centre`, turned by `angle`, coloured by `shade(u, v)`; 4 × 4
// samples a pixel give anti-aliased edges and ink.
void paste(SurfaceTexture& t, const Eigen::Vector2f& centre, float angle, const Eigen::Vector2f& size,
           const std::function<Sample(float, float)>& shade,
           const std::function<bool(float, float)>& inside) {
  const float c = std::cos(angle), s = std::sin(angle), mpp = t.metres_per_pixel;
  const float reach = 0.5f * size.norm() + mpp;
  const int i0 = std::max(0, static_cast<int>(std::floor((centre.x() - reach - t.origin.x()) / mpp)));
  const int i1 = std::min(t.albedo.width - 1, static_cast<int>(std::ceil((centre.x() + reach - t.origin.x()) / mpp)));
  const int j0 = std::max(0, static_cast<int>(std::floor((centre.y() - reach - t.origin.y()) / mpp)));
  const int j1 = std::min(t.albedo.height - 1, static_cast<int>(std::ceil((centre.y() + reach - t.origin.y()) / mpp)));
  constexpr int n = 4;
  for (int j = j0; j <= j1; ++j) {
    for (int i = i0; i <= i1; ++i) {
      float r = 0, g = 0, b = 0, ir = 0;
      int hits = 0;
      for (int sj = 0; sj < n; ++sj) {
        for (int si = 0; si < n; ++si) {
          const float x = t.origin.x() + mpp * (static_cast<float>(i) + (static_cast<float>(si) + 0.5f) / n - 0.5f) - centre.x();
          const float y = t.origin.y() + mpp * (static_cast<float>(j) + (static_cast<float>(sj) + 0.5f) / n - 0.5f) - centre.y();
          const float u = c * x + s * y + size.x() / 2;     // R(angle)ᵀ · (p − centre)
          const float v = size.y() / 2 - (-s * x + c * y);  // page top at the item's +y
          if (u < 0 || v < 0 || u > size.x() || v > size.y() || !inside(u, v)) continue;
          const Sample p = shade(u, v);
          r += p.r, g += p.g, b += p.b, ir += p.ir;
          ++hits;
        }
      }
      if (hits == 0) continue;
      const float alpha = static_cast<float>(hits) / (n * n);
      Rgb8& dst = t.albedo.at(i, j);
      std::uint8_t& dst_ir = t.ir_albedo.at(i, j);
      const float k = 1.0f / static_cast<float>(hits);
      dst = rgb(dst.r + alpha * (r * k - dst.r), dst.g + alpha * (g * k - dst.g), dst.b + alpha * (b * k - dst.b));
      dst_ir = to_u8(dst_ir + alpha * (ir * k - dst_ir));
    }
  }
}

// One printed glyph: a 3 × 5 bit pattern in a box on a text line.
struct Glyph {
  float u0, u1;
  std::uint32_t bits;
  bool tall;  // ascender: extends above the x-height
};

struct TextLine {
  float v_base;  // baseline, metres from the page top
  float height;  // x-height
  std::vector<Glyph> glyphs;
};

}  // namespace

Rgb8 SurfaceTexture::sample(float x, float y) const {
  const float fx = std::clamp((x - origin.x()) / metres_per_pixel, 0.0f, static_cast<float>(albedo.width - 1));
  const float fy = std::clamp((y - origin.y()) / metres_per_pixel, 0.0f, static_cast<float>(albedo.height - 1));
  const int i = std::min(static_cast<int>(fx), albedo.width - 2 < 0 ? 0 : albedo.width - 2);
  const int j = std::min(static_cast<int>(fy), albedo.height - 2 < 0 ? 0 : albedo.height - 2);
  const int i1 = std::min(i + 1, albedo.width - 1), j1 = std::min(j + 1, albedo.height - 1);
  const float tx = fx - static_cast<float>(i), ty = fy - static_cast<float>(j);
  auto lerp2 = [&](std::uint8_t Rgb8::*ch) {
    const float a = albedo.at(i, j).*ch, b = albedo.at(i1, j).*ch, c = albedo.at(i, j1).*ch, d = albedo.at(i1, j1).*ch;
    return (a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty;
  };
  return rgb(lerp2(&Rgb8::r), lerp2(&Rgb8::g), lerp2(&Rgb8::b));
}

std::uint8_t SurfaceTexture::sample_ir(float x, float y) const {
  const float fx = std::clamp((x - origin.x()) / metres_per_pixel, 0.0f, static_cast<float>(ir_albedo.width - 1));
  const float fy = std::clamp((y - origin.y()) / metres_per_pixel, 0.0f, static_cast<float>(ir_albedo.height - 1));
  const int i = std::min(static_cast<int>(fx), std::max(0, ir_albedo.width - 2));
  const int j = std::min(static_cast<int>(fy), std::max(0, ir_albedo.height - 2));
  const int i1 = std::min(i + 1, ir_albedo.width - 1), j1 = std::min(j + 1, ir_albedo.height - 1);
  const float tx = fx - static_cast<float>(i), ty = fy - static_cast<float>(j);
  const float a = ir_albedo.at(i, j), b = ir_albedo.at(i1, j), c = ir_albedo.at(i, j1), d = ir_albedo.at(i1, j1);
  return to_u8((a + (b - a) * tx) * (1 - ty) + (c + (d - c) * tx) * ty);
}

SurfaceTexture wood_table(float size_x, float size_y, float mpp, std::uint64_t seed) {
  SurfaceTexture t = blank(size_x, size_y, mpp, {}, 0);
  constexpr float plank = 0.20f;  // plank width across y, metres
  for (int j = 0; j < t.albedo.height; ++j) {
    for (int i = 0; i < t.albedo.width; ++i) {
      const float x = t.origin.x() + mpp * static_cast<float>(i), y = t.origin.y() + mpp * static_cast<float>(j);
      const float py = (y + size_y / 2) / plank;
      const auto k = static_cast<std::int64_t>(std::floor(py));
      const float within = (py - std::floor(py)) * plank;  // metres across this plank
      const std::uint64_t ps = hash(seed, k, 17);
      const float tone = 0.94f + 0.10f * unit(ps);      // plank-to-plank brightness
      const float shift = 10.0f * unit(hash(seed, k, 3));  // plank-to-plank grain offset (m of x)
      // Growth rings: bands across y that meander slowly along x (warp by low-frequency noise).
      const float warp = 0.012f * value_noise(ps, (x + shift) * 6.0f, within * 20.0f) +
                         0.004f * value_noise(ps + 1, (x + shift) * 25.0f, within * 60.0f);
      const float ring = 0.5f + 0.5f * std::sin(2 * kPi * (within + warp) / 0.0045f);
      const float band = std::pow(ring, 3.0f);  // thin darker latewood lines
      const float fibre = value_noise(ps + 2, (x + shift) * 300.0f, within * 3000.0f);  // fine streaks
      float shade = tone * (1.0f - 0.10f * band - 0.04f * fibre);
      if (within < 0.0015f) shade *= 0.75f;  // seam between planks
      t.albedo.at(i, j) = rgb(218 * shade, 182 * shade, 138 * shade);
      t.ir_albedo.at(i, j) = to_u8(205 * (1.0f - 0.02f * band) * (within < 0.0015f ? 0.9f : 1.0f));
    }
  }
  return t;
}

SurfaceTexture white_table(float size_x, float size_y, float mpp) {
  return blank(size_x, size_y, mpp, {236, 236, 232}, 225);
}

void paste_document(SurfaceTexture& texture, const Eigen::Vector2f& centre, float angle,
                    const Eigen::Vector2f& size, std::uint64_t seed) {
  if (!(size.x() > 0) || !(size.y() > 0)) throw std::invalid_argument("paste_document: size must be > 0");
  const float margin = std::min(0.02f, 0.12f * size.minCoeff());
  const float line_pitch = 0.006f, x_height = 0.0025f;
  const float text_w = size.x() - 2 * margin;
  // Optional figure: a framed bar chart across the text column.
  const bool figure = unit(hash(seed, 1)) < 0.75f && size.y() > 0.12f;
  const float fig_h = 0.28f * size.y();
  const float fig_v0 = margin + 0.012f + (size.y() - 2 * margin - fig_h - 0.02f) * unit(hash(seed, 2));
  const float fig_v1 = fig_v0 + fig_h;
  // Lay out the lines: a title, then paragraphs whose last line is short.
  std::vector<TextLine> lines;
  int word_in_para = 0;
  for (float v = margin + 0.006f; v < size.y() - margin; v += line_pitch) {
    const bool title = lines.empty();
    const float h = title ? 2 * x_height : x_height;
    if (figure && v + 0.004f > fig_v0 && v - h - 0.004f < fig_v1) continue;
    TextLine line{v, h, {}};
    const std::uint64_t ls = hash(seed, static_cast<std::int64_t>(std::lround(v * 1e4)), 5);
    const bool para_end = !title && unit(ls) < 0.18f;
    const bool blank_line = !title && unit(hash(ls, 9)) < 0.06f;
    const float end = title ? margin + 0.5f * text_w : (para_end ? margin + text_w * (0.2f + 0.6f * unit(hash(ls, 4))) : margin + text_w);
    float u = margin + (word_in_para == 0 && !title ? 0.006f : 0.0f);  // indent a paragraph's first line
    int g = 0;
    while (!blank_line) {
      const int letters = 1 + static_cast<int>(9 * unit(hash(ls, g, 1)));
      const float glyph_w = h * (title ? 0.7f : 0.75f);
      if (u + letters * glyph_w * 1.2f > end) break;
      for (int l = 0; l < letters; ++l, ++g) {
        const std::uint64_t gh = hash(ls, g, 2);
        std::uint32_t bits = static_cast<std::uint32_t>(gh & 0x7FFF);
        bits |= 1u << (3 * static_cast<int>((gh >> 20) % 5));  // at least one stem row
        const float w = glyph_w * (0.7f + 0.5f * unit(hash(ls, g, 3)));
        line.glyphs.push_back({u, u + w, bits, !title && ((gh >> 30) % 4 == 0)});
        u += w + 0.25f * h;
      }
      u += 0.9f * h;  // word gap
    }
    word_in_para = para_end ? 0 : word_in_para + 1;
    lines.push_back(std::move(line));
  }
  const int bars = 4 + static_cast<int>(4 * unit(hash(seed, 3)));
  auto ink = [&](float u, float v) -> float {  // 0 = paper, 1 = black toner
    if (figure && v >= fig_v0 && v <= fig_v1 && u >= margin && u <= margin + text_w) {
      constexpr float frame = 0.0006f;
      if (v - fig_v0 < frame || fig_v1 - v < frame || u - margin < frame || margin + text_w - u < frame) return 1.0f;
      const float fu = (u - margin) / text_w, fv = (fig_v1 - v) / fig_h;  // fv: 0 at the chart's bottom
      const int bar = static_cast<int>(fu * (2 * bars + 1));
      if (bar % 2 == 1 && fv > 0.08f) {
        const float top = 0.15f + 0.75f * unit(hash(seed, bar, 7));
        if (fv - 0.08f < top) return 0.55f;  // grey bars
      }
      return 0.0f;
    }
    // Text: find the line whose glyph band contains v, then the glyph under u.
    for (const auto& line : lines) {
      const float top = line.v_base - line.height * 1.45f;
      if (v > line.v_base || v < top) continue;
      auto it = std::upper_bound(line.glyphs.begin(), line.glyphs.end(), u,
                                 [](float uu, const Glyph& gl) { return uu < gl.u0; });
      if (it == line.glyphs.begin()) return 0.0f;
      const Glyph& gl = *(it - 1);
      if (u > gl.u1) return 0.0f;
      const float gh = gl.tall ? line.height * 1.45f : line.height;
      const float fv = (line.v_base - v) / gh;  // 0 at the baseline, 1 at the glyph top
      if (fv > 1.0f) return 0.0f;
      const int col = std::min(2, static_cast<int>(3 * (u - gl.u0) / (gl.u1 - gl.u0)));
      const int row = std::min(4, static_cast<int>(5 * fv));
      return (gl.bits >> (3 * row + col)) & 1u ? 1.0f : 0.0f;
    }
    return 0.0f;
  };
  const float paper_tint = 3.0f * unit(hash(seed, 11));
  paste(texture, centre, angle, size,
        [&](float u, float v) {
          const float k = ink(u, v);
          const float paper = 246.0f - paper_tint;
          const float r = paper + k * (28.0f - paper), gb = paper - 2.0f + k * (28.0f - paper);
          return Sample{r, r, gb, 235.0f + k * (22.0f - 235.0f)};
        },
        [](float, float) { return true; });
}

void paste_notebook(SurfaceTexture& texture, const Eigen::Vector2f& centre, float angle,
                    const Eigen::Vector2f& size, std::uint64_t seed) {
  if (!(size.x() > 0) || !(size.y() > 0)) throw std::invalid_argument("paste_notebook: size must be > 0");
  const float corner = std::min(0.005f, 0.5f * size.minCoeff());
  const float hue = unit(hash(seed, 1));  // from near-black to dark navy
  const float base_r = 26.0f, base_g = 28.0f, base_b = 34.0f + 14.0f * hue;
  paste(texture, centre, angle, size,
        [&](float u, float v) {
          // A faint, smooth shading across the cover (a slightly lighter spine along u = 0).
          const float spine = 4.0f * std::exp(-u / 0.012f);
          const float grain = 2.0f * value_noise(seed, u * 150.0f, v * 150.0f) - 1.0f;  // ±1 level
          return Sample{base_r + spine + grain, base_g + spine + grain, base_b + spine + grain, 30.0f + spine};
        },
        [&](float u, float v) {
          const float du = std::max({corner - u, u - (size.x() - corner), 0.0f});
          const float dv = std::max({corner - v, v - (size.y() - corner), 0.0f});
          return du * du + dv * dv <= corner * corner;
        });
}

SurfaceTexture make_table_texture(const TableTextureSpec& spec) {
  SurfaceTexture t;
  if (spec.base == "wood") t = wood_table(spec.size_x, spec.size_y, spec.metres_per_pixel, spec.seed);
  else if (spec.base == "white") t = white_table(spec.size_x, spec.size_y, spec.metres_per_pixel);
  else throw std::invalid_argument("TableTextureSpec.base: unknown '" + spec.base + "' (known: wood, white)");
  for (size_t k = 0; k < spec.items.size(); ++k) {
    const auto& item = spec.items[k];
    if (item.moves()) continue;
    const std::uint64_t item_seed = hash(spec.seed, static_cast<std::int64_t>(k), 101);
    if (item.kind == "document") paste_document(t, item.centre, item.angle, item.size, item_seed);
    else if (item.kind == "notebook") paste_notebook(t, item.centre, item.angle, item.size, item_seed);
    else
      throw std::invalid_argument("TableTextureSpec.items[" + std::to_string(k) + "].kind: unknown '" + item.kind +
                                  "' (known: document, notebook)");
  }
  return t;
}

SurfaceTexture make_item_texture(const TableTextureSpec& spec, size_t k) {
  if (k >= spec.items.size()) throw std::invalid_argument("make_item_texture: no item " + std::to_string(k));
  const auto& item = spec.items[k];
  if (!(item.size.x() > 0) || !(item.size.y() > 0)) throw std::invalid_argument("TableTextureSpec.items[" + std::to_string(k) + "].size must be > 0");
  SurfaceTexture t = white_table(item.size.x(), item.size.y(), spec.metres_per_pixel);
  const std::uint64_t item_seed = hash(spec.seed, static_cast<std::int64_t>(k), 101);
  if (item.kind == "document") paste_document(t, Eigen::Vector2f::Zero(), 0, item.size, item_seed);
  else if (item.kind == "notebook") paste_notebook(t, Eigen::Vector2f::Zero(), 0, item.size, item_seed);
  else
    throw std::invalid_argument("TableTextureSpec.items[" + std::to_string(k) + "].kind: unknown '" + item.kind +
                                "' (known: document, notebook)");
  return t;
}

bool item_covers(const TableTextureSpec::Item& item, const Eigen::Vector2f& local) {
  const float hx = 0.5f * item.size.x(), hy = 0.5f * item.size.y();
  if (std::abs(local.x()) > hx || std::abs(local.y()) > hy) return false;
  if (item.kind != "notebook") return true;
  const float corner = std::min(0.005f, 0.5f * item.size.minCoeff());  // as paste_notebook
  const float du = std::max(std::abs(local.x()) - (hx - corner), 0.0f), dv = std::max(std::abs(local.y()) - (hy - corner), 0.0f);
  return du * du + dv * dv <= corner * corner;
}

}  // namespace flowput::sim
