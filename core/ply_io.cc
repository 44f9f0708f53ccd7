#include "core/ply_io.h"

#include <algorithm>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace fr {

Status WritePly(const std::string& path, const PointCloud& cloud) {
  if (!cloud.IsConsistent()) return InvalidArgumentError(path + ": inconsistent point cloud");
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return IoError(path + ": cannot open for writing");
  out << "ply\nformat binary_little_endian 1.0\ncomment written by foveated_remote\n"
      << "element vertex " << cloud.size() << "\n"
      << "property float x\nproperty float y\nproperty float z\n";
  if (cloud.has_normals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
  out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (cloud.has_radii()) out << "property float radius\n";
  out << "end_header\n";
  std::vector<char> buf;
  buf.reserve(cloud.size() * 32);
  auto put = [&buf](const void* p, std::size_t n) {
    buf.insert(buf.end(), static_cast<const char*>(p), static_cast<const char*>(p) + n);
  };
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    put(cloud.positions[i].data(), 12);
    if (cloud.has_normals()) put(cloud.normals[i].data(), 12);
    put(cloud.colours_rgb[i].data(), 3);
    if (cloud.has_radii()) put(&cloud.radii_m[i], 4);
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) return IoError(path + ": write failed");
  return Status::Ok();
}

StatusOr<PointCloud> ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(path + ": cannot open");
  std::string line;
  std::getline(in, line);
  if (line != "ply") return MalformedError(path + ": not a PLY file (no 'ply' magic)");
  std::size_t count = 0;
  std::vector<std::string> props;
  bool binary_le = false;
  for (int line_no = 2; std::getline(in, line); ++line_no) {
    std::istringstream ls(line);
    std::string word;
    ls >> word;
    if (word == "format") {
      std::string fmt;
      ls >> fmt;
      binary_le = fmt == "binary_little_endian";
    } else if (word == "element") {
      std::string name;
      ls >> name >> count;
      if (name != "vertex") {
        return MalformedError(path + ":" + std::to_string(line_no) + ": unsupported element '" +
                              name + "'");
      }
    } else if (word == "property") {
      std::string type, name;
      ls >> type >> name;
      props.push_back(type + " " + name);
    } else if (word == "end_header") {
      break;
    }
  }
  if (!binary_le) return MalformedError(path + ": only binary_little_endian PLY is supported");
  // Exactly the layout WritePly writes (the reader below depends on the order).
  const bool normals = std::find(props.begin(), props.end(), "float nx") != props.end();
  const bool radius = std::find(props.begin(), props.end(), "float radius") != props.end();
  std::vector<std::string> layout = {"float x", "float y", "float z"};
  if (normals) layout.insert(layout.end(), {"float nx", "float ny", "float nz"});
  layout.insert(layout.end(), {"uchar red", "uchar green", "uchar blue"});
  if (radius) layout.push_back("float radius");
  if (props != layout) {
    return MalformedError(path +
                          ": unsupported vertex properties (x y z [nx ny nz] red green "
                          "blue [radius] expected)");
  }
  const std::size_t stride = 15 + (normals ? 12 : 0) + (radius ? 4 : 0);
  // The data must be in the file before anything is allocated for it.
  const std::streamoff header_end = in.tellg();
  in.seekg(0, std::ios::end);
  const std::streamoff file_end = in.tellg();
  in.seekg(header_end);
  if (header_end < 0 || file_end < header_end ||
      count > static_cast<std::size_t>(file_end - header_end) / stride) {
    return MalformedError(path + ": truncated vertex data (" + std::to_string(count) +
                          " vertices declared, " +
                          std::to_string(std::max<std::streamoff>(0, file_end - header_end)) +
                          " bytes follow the header)");
  }
  std::vector<char> data(count * stride);
  if (!in.read(data.data(), static_cast<std::streamsize>(data.size()))) {
    return MalformedError(path + ": truncated vertex data (" + std::to_string(count) +
                          " vertices declared)");
  }
  PointCloud cloud;
  cloud.positions.resize(count);
  cloud.colours_rgb.resize(count);
  if (normals) cloud.normals.resize(count);
  if (radius) cloud.radii_m.resize(count);
  for (std::size_t i = 0; i < count; ++i) {
    const char* p = data.data() + i * stride;
    std::memcpy(cloud.positions[i].data(), p, 12), p += 12;
    if (normals) std::memcpy(cloud.normals[i].data(), p, 12), p += 12;
    std::memcpy(cloud.colours_rgb[i].data(), p, 3), p += 3;
    if (radius) std::memcpy(&cloud.radii_m[i], p, 4);
  }
  return cloud;
}

}  // namespace fr
