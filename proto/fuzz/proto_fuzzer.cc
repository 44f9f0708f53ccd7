// libFuzzer entry point: arbitrary bytes through the stream parser. Every input must either
// yield messages or an error; never a crash, a hang or an out-of-bounds read. The corpus in
// proto/fuzz/corpus/ is replayed by tests/proto/fuzz_corpus_test.cc in every build.
#include <cstddef>
#include <cstdint>

#include "proto/messages.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  fr::proto::MessageParser parser(1u << 20);
  parser.Append(data, size);
  for (int i = 0; i < 64; ++i) {
    auto m = parser.Next();
    if (!m.ok()) break;
    std::vector<std::uint8_t> again;
    fr::proto::EncodeMessage(*m, &again);  // what decodes must re-encode
  }
  return 0;
}
