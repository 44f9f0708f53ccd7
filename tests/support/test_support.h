// Shared test helpers: where the real datasets are, and scratch directories.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include "core/status.h"

namespace fr::testing {

// For helpers that must return a value: a failed StatusOr ends the test binary with its status
// (dereferencing it would be undefined behaviour). In TEST bodies use ASSERT_TRUE(x.ok()).
template <typename T>
T ValueOrDie(StatusOr<T> result, const char* what) {
  if (!result.ok()) {
    std::fprintf(stderr, "FATAL %s: %s\n", what, result.status().ToString().c_str());
    std::abort();
  }
  return std::move(result).value();
}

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
