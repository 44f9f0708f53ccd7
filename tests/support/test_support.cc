#include "tests/support/test_support.h"

#include <atomic>
#include <cstdlib>
#include <filesystem>

#include <unistd.h>

namespace fr::testing {
namespace fs = std::filesystem;

std::string DatasetsDir() {
  const char* env = std::getenv("FR_DATASETS_DIR");
  const std::string dir = env != nullptr ? env : FR_DATASETS_DIR;
  std::error_code ec;
  return fs::is_directory(dir, ec) ? dir : std::string();
}

std::string DatasetPath(const std::string& name) {
  const std::string root = DatasetsDir();
  if (root.empty()) return {};
  const fs::path p = fs::path(root) / name;
  std::error_code ec;
  return fs::is_directory(p, ec) ? p.string() : std::string();
}

std::string ModelPath(const std::string& name) {
  const std::string root = DatasetsDir();
  if (root.empty()) return {};
  const fs::path p = fs::path(root).parent_path() / "models" / name;
  std::error_code ec;
  return fs::is_directory(p, ec) ? p.string() : std::string();
}

std::string MakeScratchDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  const fs::path p =
      fs::temp_directory_path() /
      ("fr_test_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

}  // namespace fr::testing
