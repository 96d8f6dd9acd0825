#include "io/cloud_io.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "core/error.hpp"

namespace flowput {
namespace {

enum class Format { ascii, le, be };

struct Property {
  std::string name, type;        // scalar type, or the list's item type
  std::string count_type;        // non-empty for a list property
};

struct Element {
  std::string name;
  std::size_t count = 0;
  std::vector<Property> props;
};

std::size_t type_size(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

// One binary scalar of type t at p, in the file's byte order.
double read_binary(const char* p, const std::string& t, bool swap) {
  unsigned char b[8];
  const std::size_t n = type_size(t);
  std::memcpy(b, p, n);
  if (swap)
    for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
  auto as = [&](auto v) {
    std::memcpy(&v, b, sizeof v);
    return static_cast<double>(v);
  };
  if (t == "char" || t == "int8") return as(std::int8_t{});
  if (t == "uchar" || t == "uint8") return as(std::uint8_t{});
  if (t == "short" || t == "int16") return as(std::int16_t{});
  if (t == "ushort" || t == "uint16") return as(std::uint16_t{});
  if (t == "int" || t == "int32") return as(std::int32_t{});
  if (t == "uint" || t == "uint32") return as(std::uint32_t{});
  if (t == "float" || t == "float32") return as(float{});
  return as(double{});
}

}  // namespace

PlyCloud load_ply_cloud(const std::string& path, LengthUnit unit) {
  if (!std::filesystem::exists(path)) throw InputError(path, "no such file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, "cannot open the file");
  std::string line;
  std::getline(in, line);
  if (line.rfind("ply", 0) != 0) throw InputError(path, "not a PLY file (no 'ply' magic)");
  Format format = Format::ascii;
  std::vector<Element> elements;
  int line_no = 1;
  bool header_done = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream s(line);
    std::string word;
    s >> word;
    const std::string where = path + ":" + std::to_string(line_no);
    if (word == "format") {
      std::string f;
      s >> f;
      if (f == "ascii") format = Format::ascii;
      else if (f == "binary_little_endian") format = Format::le;
      else if (f == "binary_big_endian") format = Format::be;
      else throw InputError(where, "unknown PLY format '" + f + "'");
    } else if (word == "element") {
      Element e;
      long long count = -1;  // read signed: an unsigned read takes "-2" as 2^64 - 2
      s >> e.name >> count;
      if (!s || count < 0) throw InputError(where, "malformed element line '" + line + "' (a name and a count >= 0)");
      e.count = static_cast<std::size_t>(count);
      elements.push_back(e);
    } else if (word == "property") {
      if (elements.empty()) throw InputError(where, "property before any element");
      Property p;
      std::string t;
      s >> t;
      if (t == "list") s >> p.count_type >> p.type >> p.name;
      else p.type = t, s >> p.name;
      if (!s || type_size(p.type) == 0 || (!p.count_type.empty() && type_size(p.count_type) == 0))
        throw InputError(where, "malformed property line '" + line + "'");
      if (p.count_type == "float" || p.count_type == "float32" || p.count_type == "double" || p.count_type == "float64")
        throw InputError(where, "property line '" + line + "': a list's count must be an integer type, not " + p.count_type);
      elements.back().props.push_back(p);
    } else if (word == "end_header") {
      header_done = true;
      break;
    }
  }
  if (!header_done) throw InputError(path, "the PLY header has no end_header");

  PlyCloud out;
  const float scale = static_cast<float>(metres_per_unit(unit));
  const bool swap = (format == Format::le) != (std::endian::native == std::endian::little);
  bool have_vertices = false;
  for (const Element& e : elements) {
    // Items without properties take no bytes: a count there would only spin.
    if (e.props.empty() && e.count > 0) throw InputError(path, "element '" + e.name + "' has " + std::to_string(e.count) + " items but no properties");
    if (e.name == "face") out.faces = e.count;
    if (e.name != "vertex") {
      // Elements before the vertices must be skipped; ascii: one line per item, binary: by size.
      if (have_vertices) continue;
      for (std::size_t k = 0; k < e.count && in; ++k) {  // a count beyond the file stops at its end
        if (format == Format::ascii) {
          std::getline(in, line);
          continue;
        }
        for (const Property& p : e.props) {
          if (p.count_type.empty()) {
            in.ignore(static_cast<std::streamsize>(type_size(p.type)));
          } else {
            char buf[8];
            in.read(buf, static_cast<std::streamsize>(type_size(p.count_type)));
            const double n = read_binary(buf, p.count_type, swap);  // an integer type's value
            if (n < 0) throw InputError(path, "element '" + e.name + "' has a list of " + std::to_string(static_cast<long long>(n)) + " items");
            in.ignore(static_cast<std::streamsize>(static_cast<std::size_t>(n) * type_size(p.type)));
          }
        }
      }
      if (!in) throw InputError(path, "the file ends inside element '" + e.name + "'");
      continue;
    }
    have_vertices = true;
    int ix = -1, iy = -1, iz = -1, inx = -1, iny = -1, inz = -1;
    for (int k = 0; k < static_cast<int>(e.props.size()); ++k) {
      const std::string& n = e.props[static_cast<size_t>(k)].name;
      if (!e.props[static_cast<size_t>(k)].count_type.empty()) throw InputError(path, "list property '" + n + "' in element 'vertex'");
      if (n == "x") ix = k;
      else if (n == "y") iy = k;
      else if (n == "z") iz = k;
      else if (n == "nx" || n == "normal_x") inx = k;
      else if (n == "ny" || n == "normal_y") iny = k;
      else if (n == "nz" || n == "normal_z") inz = k;
    }
    if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, "element 'vertex' has no x, y and z properties");
    const bool normals = inx >= 0 && iny >= 0 && inz >= 0;
    std::vector<double> v(e.props.size());
    std::vector<std::size_t> offset(e.props.size());
    std::size_t stride = 0;
    for (std::size_t k = 0; k < e.props.size(); ++k) offset[k] = stride, stride += type_size(e.props[k].type);
    std::vector<char> buf(stride);
    // Not the header's count for memory: each vertex takes at least one byte of the file
    // (fuzz_ply: 405 million vertices declared in a few bytes asked for 4.8 GB).
    std::error_code size_ec;
    const auto file_bytes = std::filesystem::file_size(path, size_ec);
    out.points.points.reserve(size_ec ? 0 : std::min<std::size_t>(e.count, file_bytes));
    for (std::size_t i = 0; i < e.count; ++i) {
      if (format == Format::ascii) {
        if (!std::getline(in, line)) throw InputError(path, "the file ends after " + std::to_string(i) + " of " + std::to_string(e.count) + " vertices");
        std::istringstream s(line);
        for (auto& x : v) s >> x;
        if (!s) throw InputError(path, "vertex " + std::to_string(i) + " is malformed: '" + line + "'");
      } else {
        if (!in.read(buf.data(), static_cast<std::streamsize>(stride)))
          throw InputError(path, "the file ends after " + std::to_string(i) + " of " + std::to_string(e.count) + " vertices");
        for (std::size_t k = 0; k < v.size(); ++k) v[k] = read_binary(buf.data() + offset[k], e.props[k].type, swap);
      }
      const Eigen::Vector3f p(static_cast<float>(v[static_cast<size_t>(ix)]), static_cast<float>(v[static_cast<size_t>(iy)]),
                              static_cast<float>(v[static_cast<size_t>(iz)]));
      if (!p.allFinite()) continue;
      out.points.points.push_back(p * scale);
      if (normals) {
        Eigen::Vector3f n(static_cast<float>(v[static_cast<size_t>(inx)]), static_cast<float>(v[static_cast<size_t>(iny)]),
                          static_cast<float>(v[static_cast<size_t>(inz)]));
        out.points.normals.push_back(n.allFinite() && n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::Zero());
      }
    }
  }
  if (!have_vertices) throw InputError(path, "the PLY file has no 'vertex' element");
  if (out.points.points.empty()) throw InputError(path, "the PLY file has no finite vertex");
  out.points.width = static_cast<int>(out.points.points.size());
  out.points.height = 1;
  return out;
}

void save_ply_cloud(const std::string& path, const PointSet& cloud, LengthUnit unit) {
  if (cloud.points.empty()) throw std::invalid_argument("save_ply_cloud: empty point set for " + path);
  const bool normals = cloud.has_normals();
  if (normals && cloud.normals.size() != cloud.points.size())
    throw std::invalid_argument("save_ply_cloud: " + std::to_string(cloud.normals.size()) + " normals for " + std::to_string(cloud.points.size()) +
                                " points");
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path, "cannot open the file for writing");
  out << "ply\nformat binary_little_endian 1.0\ncomment FlowPut point cloud, unit " << to_string(unit) << "\nelement vertex "
      << cloud.points.size() << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (normals) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "end_header\n";
  const float scale = static_cast<float>(1.0 / metres_per_unit(unit));
  std::vector<float> row;
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    row.clear();
    for (int k = 0; k < 3; ++k) row.push_back(cloud.points[i][k] * scale);
    if (normals)
      for (int k = 0; k < 3; ++k) row.push_back(cloud.normals[i][k]);
    if constexpr (std::endian::native != std::endian::little) {
      for (float& f : row) {
        std::uint32_t u;
        std::memcpy(&u, &f, 4);
        u = __builtin_bswap32(u);
        std::memcpy(&f, &u, 4);
      }
    }
    out.write(reinterpret_cast<const char*>(row.data()), static_cast<std::streamsize>(row.size() * sizeof(float)));
  }
  if (!out) throw InputError(path, "writing the file failed");
}

}  // namespace flowput
