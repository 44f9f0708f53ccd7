// Shared test helpers: where the real datasets are, and scratch directories.
#pragma once

#include <string>

namespace fr::testing {

// ../shared/datasets (or $FR_DATASETS_DIR); empty when absent.
std::string DatasetsDir();
// Path of a dataset sub-directory, or empty when it is absent (callers GTEST_SKIP with a message).
std::string DatasetPath(const std::string& name);
std::string ModelPath(const std::string& name);
// A fresh, empty directory under the system temp dir, unique per call.
std::string MakeScratchDir(const std::string& tag);

}  // namespace fr::testing

// ../shared/models/<name> (beside the datasets directory), or empty.
#define FR_REQUIRE_MODEL(var, name)                                                      \
  const std::string var = ::fr::testing::ModelPath(name);                                \
  if (var.empty()) {                                                                     \
    GTEST_SKIP() << "model '" << name << "' not found under ../shared/models; skipping"; \
  }

#define FR_REQUIRE_DATASET(var, name)                                              \
  const std::string var = ::fr::testing::DatasetPath(name);                        \
  if (var.empty()) {                                                               \
    GTEST_SKIP() << "dataset '" << name << "' not found under ../shared/datasets " \
                 << "(set FR_DATASETS_DIR); skipping";                             \
  }
