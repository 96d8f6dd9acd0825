#include "io/mesh_io.hpp"

#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <unordered_map>

#include "core/error.hpp"

namespace flowput {
namespace {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

// Plausible model sizes (bounding box diagonal, metres): tangible objects on a table.
constexpr double kMinDiagonal = 1e-3;
constexpr double kMaxDiagonal = 10.0;

// A triangle soup as a parser delivers it, in file units.
struct RawMesh {
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector2f> uv;  // empty or positions.size()
  std::vector<Eigen::Vector3i> triangles;
  std::size_t other_primitives = 0;  // points and lines, ignored
};

// ---------------------------------------------------------------------------------------------
// PLY

enum class PlyType { i8, u8, i16, u16, i32, u32, f32, f64 };

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::f32;
  bool is_list = false;
  PlyType count_type = PlyType::u8;
};

struct PlyElement {
  std::string name;
  std::size_t count = 0;
  std::vector<PlyProperty> properties;
};

std::size_t ply_size(PlyType t) {
  switch (t) {
    case PlyType::i8: case PlyType::u8: return 1;
    case PlyType::i16: case PlyType::u16: return 2;
    case PlyType::i32: case PlyType::u32: case PlyType::f32: return 4;
    case PlyType::f64: return 8;
  }
  return 0;
}

bool parse_ply_type(const std::string& s, PlyType& t) {
  static const std::pair<const char*, PlyType> names[] = {
      {"char", PlyType::i8},    {"int8", PlyType::i8},     {"uchar", PlyType::u8},   {"uint8", PlyType::u8},
      {"short", PlyType::i16},  {"int16", PlyType::i16},   {"ushort", PlyType::u16}, {"uint16", PlyType::u16},
      {"int", PlyType::i32},    {"int32", PlyType::i32},   {"uint", PlyType::u32},   {"uint32", PlyType::u32},
      {"float", PlyType::f32},  {"float32", PlyType::f32}, {"double", PlyType::f64}, {"float64", PlyType::f64}};
  for (const auto& [name, type] : names)
    if (s == name) {
      t = type;
      return true;
    }
  return false;
}

// Reads the values of a PLY body one at a time, ascii or binary, and says where it failed.
class PlyBody {
 public:
  enum class Format { ascii, binary_le, binary_be };
  PlyBody(const std::string& path, const std::string& data, std::size_t pos, Format format)
      : path_(path), data_(data), pos_(pos), format_(format) {}

  void set_context(const std::string& element, std::size_t item, std::size_t count) {
    element_ = element;
    item_ = item;
    count_ = count;
  }

  double read(PlyType t) {
    if (format_ == Format::ascii) return read_ascii();
    const std::size_t n = ply_size(t);
    if (data_.size() - pos_ < n) fail("the file ends early (truncated?)");
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool swap = (format_ == Format::binary_le) != (std::endian::native == std::endian::little);
    if (swap) std::reverse(b, b + n);
    switch (t) {
      case PlyType::i8: return static_cast<double>(static_cast<std::int8_t>(b[0]));
      case PlyType::u8: return b[0];
      case PlyType::i16: return get<std::int16_t>(b);
      case PlyType::u16: return get<std::uint16_t>(b);
      case PlyType::i32: return get<std::int32_t>(b);
      case PlyType::u32: return get<std::uint32_t>(b);
      case PlyType::f32: return get<float>(b);
      case PlyType::f64: return get<double>(b);
    }
    return 0;
  }

  // Bytes (binary) or characters (ascii) not yet read, other than whitespace.
  bool only_whitespace_left() const {
    return std::all_of(data_.begin() + static_cast<std::ptrdiff_t>(pos_), data_.end(),
                       [](char c) { return c == ' ' || c == '\n' || c == '\r' || c == '\t' || c == '\0'; });
  }
  std::size_t remaining() const { return data_.size() - pos_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(path_, "malformed PLY: " + what + " in element '" + element_ + "' (item " +
                                std::to_string(item_ + 1) + " of " + std::to_string(count_) + ")");
  }

 private:
  template <typename T>
  static double get(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return static_cast<double>(v);
  }

  double read_ascii() {
    while (pos_ < data_.size() && std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    if (pos_ == data_.size()) fail("the file ends early (truncated?)");
    std::size_t end = pos_;
    while (end < data_.size() && !std::isspace(static_cast<unsigned char>(data_[end]))) ++end;
    double v = 0;
    const char* first = data_.data() + pos_;
    const auto [ptr, ec] = std::from_chars(first, data_.data() + end, v);
    if (ec != std::errc() || ptr != data_.data() + end)
      fail("'" + std::string(first, data_.data() + end) + "' is not a number");
    pos_ = end;
    return v;
  }

  const std::string& path_;
  const std::string& data_;
  std::size_t pos_;
  Format format_;
  std::string element_;
  std::size_t item_ = 0, count_ = 0;
};

RawMesh read_ply(const std::string& path, const std::string& data) {
  auto bad = [&](const std::string& what) { return InputError(path, "malformed PLY: " + what); };
  // Header: text lines up to "end_header".
  std::size_t pos = 0;
  std::vector<PlyElement> elements;
  PlyBody::Format format = PlyBody::Format::ascii;
  bool have_format = false, first = true, ended = false;
  while (pos < data.size() && !ended) {
    std::size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = data.size();
    std::string line = data.substr(pos, eol - pos);
    pos = std::min(eol + 1, data.size());
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream in(line);
    std::string key;
    in >> key;
    if (first) {
      if (key != "ply") throw bad("the file does not start with 'ply'");
      first = false;
    } else if (key == "format") {
      std::string f;
      in >> f;
      if (f == "ascii") format = PlyBody::Format::ascii;
      else if (f == "binary_little_endian") format = PlyBody::Format::binary_le;
      else if (f == "binary_big_endian") format = PlyBody::Format::binary_be;
      else throw bad("unknown format '" + f + "'");
      have_format = true;
    } else if (key == "element") {
      PlyElement e;
      long long count = -1;
      in >> e.name >> count;
      if (!in || count < 0) throw bad("bad element line '" + line + "'");
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (key == "property") {
      if (elements.empty()) throw bad("property before any element: '" + line + "'");
      PlyProperty p;
      std::string t;
      in >> t;
      if (t == "list") {
        std::string ct, it;
        in >> ct >> it;
        p.is_list = true;
        if (!parse_ply_type(ct, p.count_type) || !parse_ply_type(it, p.type)) throw bad("bad list property '" + line + "'");
      } else if (!parse_ply_type(t, p.type)) {
        throw bad("unknown property type in '" + line + "'");
      }
      in >> p.name;
      if (!in) throw bad("bad property line '" + line + "'");
      elements.back().properties.push_back(p);
    } else if (key == "end_header") {
      ended = true;
    } else if (key != "comment" && key != "obj_info" && !key.empty()) {
      throw bad("unknown header line '" + line + "'");
    }
  }
  if (first) throw bad("the file is empty");
  if (!ended) throw bad("the header has no 'end_header' (truncated?)");
  if (!have_format) throw bad("the header has no 'format' line");

  RawMesh raw;
  PlyBody body(path, data, pos, format);
  bool have_vertices = false;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    const bool is_face = e.name == "face";
    int ix = -1, iy = -1, iz = -1, iu = -1, iv = -1, iidx = -1;
    for (int k = 0; k < static_cast<int>(e.properties.size()); ++k) {
      const std::string& n = e.properties[static_cast<std::size_t>(k)].name;
      const bool list = e.properties[static_cast<std::size_t>(k)].is_list;
      if (is_vertex && !list) {
        if (n == "x") ix = k;
        if (n == "y") iy = k;
        if (n == "z") iz = k;
        if (n == "u" || n == "s" || n == "texture_u" || n == "texture_s") iu = k;
        if (n == "v" || n == "t" || n == "texture_v" || n == "texture_t") iv = k;
      }
      if (is_face && list && (n == "vertex_indices" || n == "vertex_index")) iidx = k;
    }
    if (is_vertex) {
      if (ix < 0 || iy < 0 || iz < 0) throw bad("element 'vertex' has no x, y and z properties");
      if (have_vertices) throw bad("two 'vertex' elements");
      have_vertices = true;
    }
    const bool with_uv = is_vertex && iu >= 0 && iv >= 0;
    // Don't trust the header's count for memory: a binary item takes at least one byte.
    const std::size_t reserve = std::min(e.count, body.remaining());
    if (is_vertex) raw.positions.reserve(reserve);
    if (with_uv) raw.uv.reserve(reserve);
    // Items without properties take no bytes: a count there is nothing to read, and a large one
    // would only spin (fuzz_ply: "element face 766349667" with its property on the same line).
    if (e.properties.empty() && e.count > 0) throw bad("element '" + e.name + "' has " + std::to_string(e.count) + " items but no properties");
    std::vector<double> values(e.properties.size());
    std::vector<int> polygon;
    for (std::size_t item = 0; item < e.count; ++item) {
      body.set_context(e.name, item, e.count);
      for (std::size_t k = 0; k < e.properties.size(); ++k) {
        const PlyProperty& p = e.properties[k];
        if (!p.is_list) {
          values[k] = body.read(p.type);
          continue;
        }
        const double n = body.read(p.count_type);
        if (!(n >= 0) || n != std::floor(n) || n > 1e6) body.fail("bad list length " + std::to_string(n));
        const bool keep = static_cast<int>(k) == iidx;
        if (keep) polygon.clear();
        for (std::size_t j = 0; j < static_cast<std::size_t>(n); ++j) {
          const double idx = body.read(p.type);
          if (!keep) continue;
          if (!(idx >= 0) || idx != std::floor(idx) || idx >= static_cast<double>(raw.positions.size()))
            body.fail("vertex index " + std::to_string(idx) + " out of range (" +
                      std::to_string(raw.positions.size()) + " vertices)");
          polygon.push_back(static_cast<int>(idx));
        }
      }
      if (is_vertex) {
        raw.positions.emplace_back(static_cast<float>(values[static_cast<std::size_t>(ix)]),
                                   static_cast<float>(values[static_cast<std::size_t>(iy)]),
                                   static_cast<float>(values[static_cast<std::size_t>(iz)]));
        if (with_uv)
          raw.uv.emplace_back(static_cast<float>(values[static_cast<std::size_t>(iu)]),
                              static_cast<float>(values[static_cast<std::size_t>(iv)]));
      }
      if (is_face && iidx >= 0) {
        if (polygon.size() < 3) ++raw.other_primitives;
        // Fan triangulation: PLY polygons are convex in practice (almost always triangles).
        for (std::size_t j = 2; j < polygon.size(); ++j) raw.triangles.emplace_back(polygon[0], polygon[j - 1], polygon[j]);
      }
    }
  }
  if (!body.only_whitespace_left())
    throw bad(std::to_string(body.remaining()) + " bytes of data after the last element (header and data disagree)");
  return raw;
}

// ---------------------------------------------------------------------------------------------
// STL and OBJ through assimp

RawMesh read_with_assimp(const std::string& path) {
  Assimp::Importer importer;
  // No JoinIdenticalVertices: it compares normals too; FlowPut joins by position (and UV) itself.
  const aiScene* scene = importer.ReadFile(path, aiProcess_Triangulate);
  if (scene == nullptr) throw InputError(path, std::string("cannot read the mesh: ") + importer.GetErrorString());
  if (scene->mRootNode == nullptr) throw InputError(path, "cannot read the mesh: the file has no scene");

  RawMesh raw;
  bool all_uv = true;
  std::vector<Eigen::Vector2f> uv;
  std::function<void(const aiNode&, const aiMatrix4x4&)> visit = [&](const aiNode& node, const aiMatrix4x4& T_parent) {
    const aiMatrix4x4 T = T_parent * node.mTransformation;
    const bool identity = T == aiMatrix4x4();
    for (unsigned m = 0; m < node.mNumMeshes; ++m) {
      if (node.mMeshes[m] >= scene->mNumMeshes) throw InputError(path, "malformed scene: a node refers to a missing mesh");
      const aiMesh& mesh = *scene->mMeshes[node.mMeshes[m]];
      const int offset = static_cast<int>(raw.positions.size());
      const bool has_uv = mesh.HasTextureCoords(0);
      all_uv = all_uv && has_uv;
      for (unsigned i = 0; i < mesh.mNumVertices; ++i) {
        const aiVector3D p = identity ? mesh.mVertices[i] : T * mesh.mVertices[i];
        raw.positions.emplace_back(p.x, p.y, p.z);
        if (has_uv) uv.emplace_back(mesh.mTextureCoords[0][i].x, mesh.mTextureCoords[0][i].y);
      }
      for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
        const aiFace& face = mesh.mFaces[f];
        for (unsigned k = 0; k < face.mNumIndices; ++k)
          if (face.mIndices[k] >= mesh.mNumVertices) throw InputError(path, "malformed mesh: a face index is out of range");
        if (face.mNumIndices != 3) {
          ++raw.other_primitives;
          continue;
        }
        raw.triangles.emplace_back(offset + static_cast<int>(face.mIndices[0]), offset + static_cast<int>(face.mIndices[1]),
                                   offset + static_cast<int>(face.mIndices[2]));
      }
    }
    for (unsigned c = 0; c < node.mNumChildren; ++c) visit(*node.mChildren[c], T);
  };
  visit(*scene->mRootNode, aiMatrix4x4());
  if (all_uv && uv.size() == raw.positions.size()) raw.uv = std::move(uv);
  return raw;
}

// ---------------------------------------------------------------------------------------------
// Cleaning and orientation

// Joins vertices with bit-identical keys (position, and UV when given); returns the new index of
// every input vertex that triangles use, in order of first use, -1 for unused ones.
template <int N>
std::vector<int> weld(const std::vector<Eigen::Vector3i>& triangles, const std::function<std::array<float, N>(int)>& key_of,
                      std::size_t num_vertices, int& num_unique) {
  struct Hash {
    std::size_t operator()(const std::array<std::uint32_t, N>& k) const {
      std::size_t h = 1469598103934665603ull;
      for (std::uint32_t v : k) h = (h ^ v) * 1099511628211ull;
      return h;
    }
  };
  std::unordered_map<std::array<std::uint32_t, N>, int, Hash> ids;
  std::vector<int> remap(num_vertices, -1);
  num_unique = 0;
  for (const auto& t : triangles)
    for (int c = 0; c < 3; ++c) {
      const int v = t[c];
      if (remap[static_cast<std::size_t>(v)] >= 0) continue;
      std::array<std::uint32_t, N> bits;
      const std::array<float, N> key = key_of(v);
      for (int k = 0; k < N; ++k) bits[static_cast<std::size_t>(k)] = std::bit_cast<std::uint32_t>(key[static_cast<std::size_t>(k)] + 0.0f);  // -0 → +0
      const auto [it, inserted] = ids.try_emplace(bits, num_unique);
      if (inserted) ++num_unique;
      remap[static_cast<std::size_t>(v)] = it->second;
    }
  return remap;
}

// Consistent outward winding for every closed, orientable connected part (see the header).
// `position_id[v]` identifies the position of vertex v (UV seams share a position).
void orient_closed_parts(TriangleMesh& mesh, const std::vector<int>& position_id) {
  const std::size_t T = mesh.triangles.size();
  struct EdgeUse {
    std::uint64_t key;
    std::uint32_t tri;
    bool forward;  // wound from the smaller to the larger position id
  };
  std::vector<EdgeUse> uses;
  uses.reserve(3 * T);
  for (std::size_t t = 0; t < T; ++t)
    for (int c = 0; c < 3; ++c) {
      const auto a = static_cast<std::uint64_t>(position_id[static_cast<std::size_t>(mesh.triangles[t][c])]);
      const auto b = static_cast<std::uint64_t>(position_id[static_cast<std::size_t>(mesh.triangles[t][(c + 1) % 3])]);
      uses.push_back({std::min(a, b) << 32 | std::max(a, b), static_cast<std::uint32_t>(t), a < b});
    }
  std::sort(uses.begin(), uses.end(), [](const EdgeUse& x, const EdgeUse& y) { return x.key != y.key ? x.key < y.key : x.tri < y.tri; });

  // Neighbours across manifold edges; `same` = both wind the edge the same way (inconsistent).
  struct Link {
    std::uint32_t other;
    bool same;
  };
  std::vector<std::vector<Link>> links(T);
  std::vector<bool> on_open_edge(T, false);
  for (std::size_t i = 0; i < uses.size();) {
    std::size_t j = i;
    while (j < uses.size() && uses[j].key == uses[i].key) ++j;
    if (j - i == 2) {
      const bool same = uses[i].forward == uses[i + 1].forward;
      links[uses[i].tri].push_back({uses[i + 1].tri, same});
      links[uses[i + 1].tri].push_back({uses[i].tri, same});
    } else {
      for (std::size_t k = i; k < j; ++k) on_open_edge[uses[k].tri] = true;
    }
    i = j;
  }

  std::vector<int> flip(T, -1);  // -1 unvisited, else 0/1
  std::vector<std::uint32_t> part;
  for (std::size_t seed = 0; seed < T; ++seed) {
    if (flip[seed] >= 0) continue;
    part.assign(1, static_cast<std::uint32_t>(seed));
    flip[seed] = 0;
    bool closed = true, orientable = true;
    for (std::size_t q = 0; q < part.size(); ++q) {
      const std::uint32_t t = part[q];
      closed = closed && !on_open_edge[t];
      for (const Link& l : links[t]) {
        const int want = flip[t] ^ (l.same ? 1 : 0);
        if (flip[l.other] < 0) {
          flip[l.other] = want;
          part.push_back(l.other);
        } else if (flip[l.other] != want) {
          orientable = false;
        }
      }
    }
    if (!closed || !orientable) {
      for (std::uint32_t t : part) flip[t] = 0;  // open or non-orientable: keep the file's winding
      continue;
    }
    double volume6 = 0;
    for (std::uint32_t t : part) {
      const Eigen::Vector3d a = mesh.vertex(t, 0).cast<double>(), b = mesh.vertex(t, 1).cast<double>(),
                            c = mesh.vertex(t, 2).cast<double>();
      volume6 += (flip[t] ? -1.0 : 1.0) * a.dot(b.cross(c));
    }
    if (volume6 < 0)
      for (std::uint32_t t : part) flip[t] ^= 1;
  }
  for (std::size_t t = 0; t < T; ++t)
    if (flip[t] == 1) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
}

std::string format_length(double metres) {
  std::ostringstream s;
  s.precision(3);
  if (metres >= 1) s << metres << " m";
  else if (metres >= 0.01) s << metres * 100 << " cm";
  else if (metres >= 1e-3) s << metres * 1000 << " mm";
  else s << metres * 1e6 << " µm";
  return s.str();
}

// "is 150 m across (bounding box diagonal) in unit m: is it in millimetres? use unit mm".
std::string size_message(double diagonal_m, LengthUnit unit) {
  static const std::pair<LengthUnit, const char*> names[] = {
      {LengthUnit::mm, "millimetres"}, {LengthUnit::cm, "centimetres"}, {LengthUnit::inch, "inches"}, {LengthUnit::m, "metres"}};
  std::string msg = "is " + format_length(diagonal_m) + " across (bounding box diagonal) read in unit " + to_string(unit) +
                    "; models must be between 1 mm and 10 m";
  // Suggest the unit that brings the diagonal closest (in log scale) to a hand-sized 20 cm.
  const double in_file_units = diagonal_m / metres_per_unit(unit);
  double best = 1e300;
  const char* best_name = nullptr;
  LengthUnit best_unit = unit;
  for (const auto& [u, name] : names) {
    const double d = in_file_units * metres_per_unit(u);
    if (u == unit || d < kMinDiagonal || d > kMaxDiagonal) continue;
    const double score = std::abs(std::log(d / 0.2));
    if (score < best) {
      best = score;
      best_name = name;
      best_unit = u;
    }
  }
  if (best_name != nullptr)
    msg += ": is it in " + std::string(best_name) + "? use unit " + to_string(best_unit) + " (--unit " + to_string(best_unit) + ")";
  else
    msg += ": check the file and its unit (--unit)";
  return msg;
}

TriangleMesh finish(RawMesh raw, const std::string& path, const MeshLoadOptions& options) {
  if (raw.triangles.empty())
    throw InputError(path, raw.other_primitives > 0 ? "no triangles (only " + std::to_string(raw.other_primitives) + " points or lines)"
                                                    : std::string("no triangles (no faces in the file)"));
  for (const auto& t : raw.triangles)
    for (int c = 0; c < 3; ++c) {
      const Eigen::Vector3f& p = raw.positions[static_cast<std::size_t>(t[c])];
      if (!p.allFinite()) {
        std::ostringstream s;
        s << "a vertex is not finite: (" << p.x() << ", " << p.y() << ", " << p.z() << ")";
        throw InputError(path, s.str());
      }
    }
  const bool with_uv = raw.uv.size() == raw.positions.size();

  // Join identical vertices, then map to metres.
  int num_vertices = 0, num_positions = 0;
  std::vector<int> remap;
  if (with_uv)
    remap = weld<5>(raw.triangles, [&](int v) {
      const auto& p = raw.positions[static_cast<std::size_t>(v)];
      const auto& t = raw.uv[static_cast<std::size_t>(v)];
      return std::array<float, 5>{p.x(), p.y(), p.z(), t.x(), t.y()};
    }, raw.positions.size(), num_vertices);
  else
    remap = weld<3>(raw.triangles, [&](int v) {
      const auto& p = raw.positions[static_cast<std::size_t>(v)];
      return std::array<float, 3>{p.x(), p.y(), p.z()};
    }, raw.positions.size(), num_vertices);
  const std::vector<int> position_remap = weld<3>(raw.triangles, [&](int v) {
    const auto& p = raw.positions[static_cast<std::size_t>(v)];
    return std::array<float, 3>{p.x(), p.y(), p.z()};
  }, raw.positions.size(), num_positions);

  TriangleMesh mesh;
  mesh.name = fs::path(path).stem().string();
  mesh.vertices.resize(static_cast<std::size_t>(num_vertices));
  if (with_uv) mesh.uv.resize(static_cast<std::size_t>(num_vertices));
  std::vector<int> position_id(static_cast<std::size_t>(num_vertices));
  const double scale = metres_per_unit(options.unit);
  for (std::size_t v = 0; v < raw.positions.size(); ++v) {
    const int w = remap[v];
    if (w < 0) continue;
    const auto i = static_cast<std::size_t>(w);
    mesh.vertices[i] = scale == 1.0 ? raw.positions[v] : (raw.positions[v].cast<double>() * scale).cast<float>();
    if (with_uv) mesh.uv[i] = raw.uv[v];
    position_id[i] = position_remap[v];
  }
  mesh.triangles.reserve(raw.triangles.size());
  for (const auto& t : raw.triangles) {
    const Eigen::Vector3i w(remap[static_cast<std::size_t>(t[0])], remap[static_cast<std::size_t>(t[1])],
                            remap[static_cast<std::size_t>(t[2])]);
    const int a = position_id[static_cast<std::size_t>(w[0])], b = position_id[static_cast<std::size_t>(w[1])],
              c = position_id[static_cast<std::size_t>(w[2])];
    if (a != b && b != c && a != c) mesh.triangles.push_back(w);  // collapsed triangles are no triangles
  }
  // Vertices only used by collapsed triangles stay (they don't change the surface).

  bool any_area = false;
  for (std::size_t t = 0; t < mesh.triangles.size() && !any_area; ++t) any_area = mesh.triangle_area(t) > 0;
  if (!any_area)
    throw InputError(path, "all " + std::to_string(raw.triangles.size()) + " triangles are degenerate (zero area)");

  Aabb box;
  for (const auto& t : mesh.triangles)
    for (int c = 0; c < 3; ++c) box.extend(mesh.vertices[static_cast<std::size_t>(t[c])]);
  const double diagonal = box.size().cast<double>().norm();
  if (diagonal < kMinDiagonal || diagonal > kMaxDiagonal) throw InputError(path, size_message(diagonal, options.unit));

  orient_closed_parts(mesh, position_id);
  return mesh;
}

// The same missing/unreadable errors for every format (assimp's are vaguer).
std::ifstream open_for_reading(const std::string& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, "file not found");
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "not a regular file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the file for reading");
  return in;
}

std::string read_file(const std::string& path) {
  std::ifstream in = open_for_reading(path);
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw InputError(path, "error while reading the file");
  return s.str();
}

template <typename T>
void put_le(std::string& out, T value) {
  using U = std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint8_t>;
  const U bits = std::bit_cast<U>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xff));
}

}  // namespace

LengthUnit parse_length_unit(const std::string& text) {
  const std::string s = lower(text);
  if (s == "m") return LengthUnit::m;
  if (s == "cm") return LengthUnit::cm;
  if (s == "mm") return LengthUnit::mm;
  if (s == "inch" || s == "in") return LengthUnit::inch;
  throw InputError("unit", "unknown length unit '" + text + "' (expected m, cm, mm or inch)");
}

std::string to_string(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::m: return "m";
    case LengthUnit::cm: return "cm";
    case LengthUnit::mm: return "mm";
    case LengthUnit::inch: return "inch";
  }
  return "?";
}

double metres_per_unit(LengthUnit unit) {
  switch (unit) {
    case LengthUnit::m: return 1.0;
    case LengthUnit::cm: return 0.01;
    case LengthUnit::mm: return 0.001;
    case LengthUnit::inch: return 0.0254;
  }
  throw std::invalid_argument("metres_per_unit: invalid LengthUnit");
}

TriangleMesh load_mesh(const std::string& path, const MeshLoadOptions& options) {
  const std::string ext = lower(fs::path(path).extension().string());
  if (ext != ".ply" && ext != ".stl" && ext != ".obj")
    throw InputError(path, "unsupported mesh format '" + ext + "' (FlowPut reads .ply, .stl and .obj)");
  if (ext == ".ply") return finish(read_ply(path, read_file(path)), path, options);
  open_for_reading(path);
  return finish(read_with_assimp(path), path, options);
}

void save_ply(const std::string& path, const TriangleMesh& mesh, LengthUnit unit) {
  const bool with_uv = !mesh.uv.empty();
  if (with_uv && mesh.uv.size() != mesh.vertices.size())
    throw std::invalid_argument("save_ply: mesh '" + mesh.name + "' has " + std::to_string(mesh.uv.size()) + " uv for " +
                                std::to_string(mesh.vertices.size()) + " vertices");
  for (const auto& t : mesh.triangles)
    if ((t.array() < 0).any() || (t.array() >= static_cast<int>(mesh.vertices.size())).any())
      throw std::invalid_argument("save_ply: mesh '" + mesh.name + "' has a triangle index out of range");

  std::string out = "ply\nformat binary_little_endian 1.0\ncomment FlowPut mesh '" + mesh.name + "', unit " + to_string(unit) +
                    "\nelement vertex " + std::to_string(mesh.vertices.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\n";
  if (with_uv) out += "property float texture_u\nproperty float texture_v\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  out.reserve(out.size() + mesh.vertices.size() * 20 + mesh.triangles.size() * 13);
  const double scale = 1.0 / metres_per_unit(unit);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k)
      put_le(out, unit == LengthUnit::m ? mesh.vertices[v][k] : static_cast<float>(mesh.vertices[v][k] * scale));
    if (with_uv) {
      put_le(out, mesh.uv[v].x());
      put_le(out, mesh.uv[v].y());
    }
  }
  for (const auto& t : mesh.triangles) {
    put_le(out, std::uint8_t{3});
    for (int k = 0; k < 3; ++k) put_le(out, static_cast<std::int32_t>(t[k]));
  }
  std::ofstream file(path, std::ios::binary | std::ios::trunc);
  if (!file) throw InputError(path, "cannot open the file for writing");
  file.write(out.data(), static_cast<std::streamsize>(out.size()));
  file.close();
  if (!file) throw InputError(path, "error while writing the file");
}

}  // namespace flowput
