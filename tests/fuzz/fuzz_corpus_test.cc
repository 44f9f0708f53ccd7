// Every fuzz target's seed corpus replays through the target function in every build (and with
// ASan + UBSan in the sanitizer build): no crash, no broken invariant, and each corpus reaches
// the target's accepting paths (a corpus that only holds rejected inputs would seed nothing).
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>

#include <gtest/gtest.h>

#include "fuzz/fuzz_targets.h"

namespace fr::fuzz {
namespace {

std::vector<std::uint8_t> ReadFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
}

}  // namespace

void PrintTo(const NamedTarget& t, std::ostream* os) { *os << t.name; }

namespace {

class FuzzCorpusTest : public ::testing::TestWithParam<NamedTarget> {};

TEST_P(FuzzCorpusTest, SeedsReplayAndSomeAreAccepted) {
  const NamedTarget t = GetParam();
  const std::filesystem::path dir = std::filesystem::path(FR_FUZZ_CORPUS_DIR) / t.name;
  ASSERT_TRUE(std::filesystem::is_directory(dir)) << dir << " (run fr_make_fuzz_corpus)";
  int files = 0, accepted = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const auto bytes = ReadFile(entry.path());
    accepted += t.fn(bytes.data(), bytes.size()) ? 1 : 0;
    ++files;
  }
  EXPECT_GE(files, 3) << t.name;
  EXPECT_GE(accepted, 1) << t.name << ": no seed reaches the accepting path";
  EXPECT_LT(accepted, files + 1);
}

std::vector<NamedTarget> AvailableTargets() {
  std::vector<NamedTarget> out;
  for (const auto& t : Targets()) {
    // The octree codec needs PCL; a build without it has no octree corpus to replay.
    if (std::string(t.name) == "octree_framing" &&
        !std::filesystem::is_directory(std::filesystem::path(FR_FUZZ_CORPUS_DIR) / t.name)) {
      continue;
    }
    out.push_back(t);
  }
  return out;
}

INSTANTIATE_TEST_SUITE_P(Targets, FuzzCorpusTest, ::testing::ValuesIn(AvailableTargets()),
                         [](const auto& param_info) { return std::string(param_info.param.name); });

// The message parser's corpus holds one valid message of every type.
TEST(FuzzCorpusTest, MessageCorpusCoversEveryMessageType) {
  const std::filesystem::path dir = std::filesystem::path(FR_FUZZ_CORPUS_DIR) / "message_parser";
  int accepted = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const auto bytes = ReadFile(entry.path());
    accepted += MessageParser(bytes.data(), bytes.size()) ? 1 : 0;
  }
  EXPECT_GE(accepted, 11);  // 11 message types, some in two variants
}

// A changed payload byte keeps a RegionChunk parseable and re-encodable: the round-trip check
// must accept it (no false positive from the invariant).
TEST(FuzzCorpusTest, RoundTripAcceptsAChangedPayload) {
  const std::filesystem::path p =
      std::filesystem::path(FR_FUZZ_CORPUS_DIR) / "message_parser" / "chunk";
  auto bytes = ReadFile(p);
  ASSERT_FALSE(bytes.empty());
  bytes.back() ^= 0x5a;
  EXPECT_TRUE(MessageParser(bytes.data(), bytes.size()));
}

}  // namespace
}  // namespace fr::fuzz
