#include "core/files.h"

#include <filesystem>
#include <system_error>

namespace fr {

Status MakeDirectories(const std::string& dir, const std::string& what) {
  if (dir.empty()) return Status::Ok();
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(what + " " + dir + ": " + ec.message());
  return Status::Ok();
}

}  // namespace fr
