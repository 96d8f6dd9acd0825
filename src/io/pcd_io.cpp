#include "io/pcd_io.hpp"

#include <pcl/PCLPointCloud2.h>
#include <pcl/io/pcd_io.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "core/error.hpp"

namespace flowput {
namespace {

const pcl::PCLPointField* find_field(const pcl::PCLPointCloud2& cloud, const char* name) {
  for (const auto& f : cloud.fields)
    if (f.name == name) return &f;
  return nullptr;
}

// Reads one scalar of any PCD numeric type as double.
double read_scalar(const std::uint8_t* p, std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: { std::int8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::UINT8: { std::uint8_t v; std::memcpy(&v, p, 1); return v; }
    case pcl::PCLPointField::INT16: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::UINT16: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case pcl::PCLPointField::INT32: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::UINT32: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT32: { float v; std::memcpy(&v, p, 4); return v; }
    case pcl::PCLPointField::FLOAT64: { double v; std::memcpy(&v, p, 8); return v; }
    default: return 0;
  }
}

// Bytes of one scalar of a PCD datatype, 0 for an unknown one.
size_t scalar_bytes(std::uint8_t datatype) {
  switch (datatype) {
    case pcl::PCLPointField::INT8: case pcl::PCLPointField::UINT8: return 1;
    case pcl::PCLPointField::INT16: case pcl::PCLPointField::UINT16: return 2;
    case pcl::PCLPointField::INT32: case pcl::PCLPointField::UINT32: case pcl::PCLPointField::FLOAT32: return 4;
    case pcl::PCLPointField::FLOAT64: return 8;
    default: return 0;
  }
}

// A field FlowPut reads must be a known scalar type (of `bytes` bytes when given) inside the point.
void check_field(const pcl::PCLPointField* f, size_t point_step, const std::string& path, size_t bytes = 0) {
  if (!f) return;
  const size_t b = scalar_bytes(f->datatype);
  if (b == 0 || (bytes && b != bytes) || f->offset + b > point_step)
    throw InputError(path, "PCD field '" + f->name + "' has an unsupported size or type" +
                               (bytes ? " (it must be " + std::to_string(bytes) + " bytes)" : std::string()));
}

// PCL 1.13's PCDReader::read dereferences a null pointer on headers it cannot parse (an empty
// file, an unknown or garbled line, no DATA line): the header is checked here first. Lines up to
// DATA are comments (#) or one of PCD's keys; FIELDS, SIZE, TYPE and COUNT (when given) list as
// many entries each; WIDTH, HEIGHT, POINTS and DATA are present.
// A header entry that must be a whole number in [lo, hi].
long long header_int(const std::string& w, long long lo, long long hi, const std::string& key, const std::string& path) {
  long long v = 0;
  const auto [ptr, ec] = std::from_chars(w.data(), w.data() + w.size(), v);
  if (ec != std::errc() || ptr != w.data() + w.size() || v < lo || v > hi)
    throw InputError(path, "PCD header: " + key + " entry '" + w + "' must be a whole number in " + std::to_string(lo) + ".." +
                               std::to_string(hi));
  return v;
}

// PCL 1.13's header parser does not stop at DATA: it reads on while a line is empty, a comment or
// starts with one of the keys (by prefix: "COLUMNS0.5" counts as COLUMNS), and such a line in the
// data redefines the fields (a COUNT of 0 there made it ask for 100 TB, or read past its buffer).
// In ascii data a comment line is read as a point (the last point is lost). `in` is just after
// the DATA line; a line PCL would take for a header line, and in ascii data a comment, is refused.
void check_after_data(std::istream& in, bool ascii, const std::string& path) {
  static const char* const kPrefixes[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  std::string line;
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    if (line.empty()) continue;  // PCL reads on past an empty line
    std::istringstream ws(line);
    std::string first;
    if (!(ws >> first)) return;
    if (first[0] == '#') {
      if (ascii) throw InputError(path, "PCD data line " + std::to_string(n + 1) + " is a comment: PCL would read it as a point");
      continue;
    }
    for (const char* k : kPrefixes)
      if (first.rfind(k, 0) == 0) {
        std::string shown = line.substr(0, 40);
        for (char& c : shown) c = std::isprint(static_cast<unsigned char>(c)) ? c : '?';
        throw InputError(path, "PCD data line " + std::to_string(n + 1) + " starts with the header key " + k + " ('" + shown +
                                   "'): PCL would read it as part of the header");
      }
    return;  // the first data line: PCL's header ends here
  }
}

void check_header(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::map<std::string, std::vector<std::string>> words;  // key -> entries after it
  for (int n = 0; n < 1000 && std::getline(in, line); ++n) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) throw InputError(path, "PCD header: an empty line");  // PCL 1.13 crashes on it
    if (line[0] == '#') continue;
    std::istringstream ws(line);
    std::string key, w;
    ws >> key;
    std::vector<std::string> rest;
    while (ws >> w) rest.push_back(w);
    static const char* const kKeys[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    if (std::find(std::begin(kKeys), std::end(kKeys), key) == std::end(kKeys))
      throw InputError(path, "PCD header: unknown line '" + line.substr(0, 60) + "'");
    if (rest.empty()) throw InputError(path, "PCD header: '" + key + "' without a value");
    const std::string name = key == "COLUMNS" ? "FIELDS" : key;
    if (words.count(name)) throw InputError(path, "PCD header: '" + key + "' given twice");
    if ((name == "SIZE" || name == "TYPE" || name == "COUNT") && !words.count("FIELDS"))
      throw InputError(path, "PCD header: '" + key + "' before FIELDS");
    words[name] = rest;
    if (key != "DATA") continue;
    if (rest[0] != "ascii" && rest[0] != "binary" && rest[0] != "binary_compressed")
      throw InputError(path, "PCD header: DATA must be ascii, binary or binary_compressed, got '" + rest[0] + "'");
    for (const char* k : {"FIELDS", "SIZE", "TYPE", "WIDTH", "HEIGHT", "POINTS"})
      if (!words.count(k)) throw InputError(path, std::string("PCD header: no ") + k + " line before DATA");
    const size_t f = words["FIELDS"].size();
    if (words["SIZE"].size() != f || words["TYPE"].size() != f || (words.count("COUNT") && words["COUNT"].size() != f))
      throw InputError(path, "PCD header: FIELDS, SIZE, TYPE and COUNT list different numbers of entries");
    // PCL 1.13 reads past its buffer on sizes, counts or point counts that do not add up.
    long long point_bytes = 0;
    for (size_t i = 0; i < f; ++i) {
      const long long size = header_int(words["SIZE"][i], 1, 8, "SIZE", path);
      if (size != 1 && size != 2 && size != 4 && size != 8) throw InputError(path, "PCD header: SIZE entries must be 1, 2, 4 or 8");
      const long long count = words.count("COUNT") ? header_int(words["COUNT"][i], 1, 1 << 20, "COUNT", path) : 1;
      point_bytes += size * count;
    }
    const long long width = header_int(words["WIDTH"][0], 0, 1LL << 31, "WIDTH", path);
    const long long height = header_int(words["HEIGHT"][0], 0, 1LL << 31, "HEIGHT", path);
    const long long points = header_int(words["POINTS"][0], 0, 1LL << 40, "POINTS", path);
    if (width * height != points) throw InputError(path, "PCD header: WIDTH x HEIGHT is not POINTS");
    if (rest[0] == "binary") {
      const auto body = static_cast<long long>(std::filesystem::file_size(path)) - static_cast<long long>(in.tellg());
      if (in.tellg() < 0 || body < points * point_bytes)
        throw InputError(path, "PCD binary data is shorter than its header says (" + std::to_string(points) + " points of " +
                                   std::to_string(point_bytes) + " bytes)");
    }
    check_after_data(in, rest[0] == "ascii", path);
    return;
  }
  throw InputError(path, "PCD header without a DATA line (empty, truncated or not a PCD file)");
}

}  // namespace

PointSet load_pcd(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path, "no such file");
  check_header(path);
  pcl::PCLPointCloud2 cloud;
  pcl::PCDReader reader;
  // PCL prints its own complaint to stderr as well; ours names the file and is what callers see.
  int read = -1;
  try {
    read = reader.read(path, cloud);
  } catch (const std::exception& e) {  // PCL's header parser throws std::out_of_range on short key lines
    throw InputError(path, std::string("PCL could not read this PCD file: ") + e.what());
  }
  if (read < 0) throw InputError(path, "PCL could not read this PCD file (malformed or truncated)");
  const size_t n = static_cast<size_t>(cloud.width) * cloud.height;
  if (cloud.data.size() < n * cloud.point_step)
    throw InputError(path, "PCD data is shorter than its header says (" + std::to_string(cloud.data.size()) + " bytes for " +
                               std::to_string(n) + " points of " + std::to_string(cloud.point_step) + " bytes)");
  const auto* fx = find_field(cloud, "x");
  const auto* fy = find_field(cloud, "y");
  const auto* fz = find_field(cloud, "z");
  if (!fx || !fy || !fz) throw InputError(path, "PCD file has no x, y, z fields");
  const auto* nx = find_field(cloud, "normal_x");
  const auto* ny = find_field(cloud, "normal_y");
  const auto* nz = find_field(cloud, "normal_z");
  const auto* rgb = find_field(cloud, "rgb");
  if (!rgb) rgb = find_field(cloud, "rgba");
  const auto* label = find_field(cloud, "label");
  for (const auto* f : {fx, fy, fz, nx, ny, nz, label}) check_field(f, cloud.point_step, path);
  check_field(rgb, cloud.point_step, path, 4);  // packed 0x00RRGGBB

  PointSet out;
  out.width = static_cast<int>(cloud.width);
  out.height = static_cast<int>(cloud.height);
  out.points.resize(n);
  if (nx && ny && nz) out.normals.resize(n);
  if (rgb) out.colors.resize(n);
  if (label) out.labels.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const std::uint8_t* p = cloud.data.data() + i * cloud.point_step;
    out.points[i] = Eigen::Vector3f(static_cast<float>(read_scalar(p + fx->offset, fx->datatype)),
                                    static_cast<float>(read_scalar(p + fy->offset, fy->datatype)),
                                    static_cast<float>(read_scalar(p + fz->offset, fz->datatype)));
    if (!out.normals.empty())
      out.normals[i] = Eigen::Vector3f(static_cast<float>(read_scalar(p + nx->offset, nx->datatype)),
                                       static_cast<float>(read_scalar(p + ny->offset, ny->datatype)),
                                       static_cast<float>(read_scalar(p + nz->offset, nz->datatype)));
    if (rgb) {
      // PCL packs colour as 0x00RRGGBB in a 4-byte field (float or uint32 by convention).
      std::uint32_t packed;
      std::memcpy(&packed, p + rgb->offset, 4);
      out.colors[i] = {static_cast<std::uint8_t>((packed >> 16) & 0xff), static_cast<std::uint8_t>((packed >> 8) & 0xff),
                       static_cast<std::uint8_t>(packed & 0xff)};
    }
    if (label) out.labels[i] = static_cast<std::uint32_t>(read_scalar(p + label->offset, label->datatype));
  }
  return out;
}

}  // namespace flowput
